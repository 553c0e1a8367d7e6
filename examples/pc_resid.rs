//! Residual percentiles of a point-cloud fit: `cargo run --release --example pc_resid -- FILE`.
use shtool::fit::{FitOptions, fit_loaded};
use shtool::io::mesh::{self, Loaded};
fn main() {
    let p = std::env::args().nth(1).unwrap();
    let l = mesh::read(std::path::Path::new(&p)).unwrap();
    let Loaded::Points(pc) = l.clone() else {
        panic!()
    };
    let o = FitOptions {
        degree: 12,
        ..Default::default()
    };
    let f = fit_loaded(l, &p, &o).unwrap();
    let c = nalgebra::Vector3::from(f.meta.centre);
    let ev = shtool::math::PointEvaluator::new(&f.coeffs);
    let mut e: Vec<f64> = pc
        .points
        .iter()
        .map(|q| {
            let d = q - c;
            ev.eval_dir([d.x, d.y, d.z]) - d.norm()
        })
        .collect();
    e.sort_by(f64::total_cmp);
    let n = e.len();
    for q in [
        0.0, 0.001, 0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99, 0.999, 1.0,
    ] {
        print!("{q}: {:.2e}  ", e[((n - 1) as f64 * q) as usize]);
    }
    println!();
}
