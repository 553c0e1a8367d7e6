//! Time the stages of reading and fitting one mesh (single-threaded):
//! `cargo run --release --example fit_timing -- FILE [DEGREE] [REPEATS]`.
use shtool::fit::{prepare, quadrature};
use shtool::io::mesh::{self, Loaded};
use std::time::Instant;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let path = std::path::Path::new(&a[1]);
    let n: usize = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(20);
    let reps: usize = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(11);
    let mut tot = Vec::new();
    for _ in 0..reps {
        let t0 = Instant::now();
        let Loaded::Mesh(m) = mesh::read(path).unwrap() else {
            panic!("not a mesh")
        };
        let t1 = Instant::now();
        let p = prepare::prepare(m, false).unwrap();
        let t2 = Instant::now();
        let (c, s) = quadrature::fit(&p.bvh, n, 2.0).expect("rays hit");
        let t3 = Instant::now();
        std::hint::black_box((&c, &s));
        println!(
            "read {:.4} prepare {:.4} fit {:.4} total {:.4}  (faces {}, rays {})",
            (t1 - t0).as_secs_f64(),
            (t2 - t1).as_secs_f64(),
            (t3 - t2).as_secs_f64(),
            (t3 - t0).as_secs_f64(),
            p.facts.faces,
            s.grid.len()
        );
        tot.push((t3 - t0).as_secs_f64());
    }
    tot.sort_by(f64::total_cmp);
    println!("median total {:.4} s", tot[tot.len() / 2]);
}
