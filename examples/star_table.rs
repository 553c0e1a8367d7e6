//! Star-shapedness of scans from their centre, 2000 Fibonacci rays (as in the scans' README),
//! whole mesh and largest component: `cargo run --release --example star_table -- FILES…`.
use shtool::api::fit_file as fit_path;
use shtool::fit::FitOptions;

fn main() {
    for p in std::env::args().skip(1) {
        let path = std::path::Path::new(&p);
        let mut line = format!("{p}:");
        for largest in [false, true] {
            let o = FitOptions {
                degree: 4,
                largest_component: largest,
                ..Default::default()
            };
            match fit_path(path, &o) {
                Ok(f) => {
                    let s = f.meta.star_uniform.unwrap();
                    let m = f.meta.mesh.unwrap();
                    line += &format!(
                        "  [{}] bodies {} watertight {} >1 crossing {:.1} % no hit {:.1} %",
                        if largest { "largest" } else { "all" },
                        m.components_in,
                        m.topology.watertight,
                        100.0 * s.multi_crossing_fraction,
                        100.0 * s.no_hit_fraction
                    );
                }
                Err(e) => line += &format!("  error: {e}"),
            }
        }
        println!("{line}");
    }
}
