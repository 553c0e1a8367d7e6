//! Numbers for docs/hierarchy-abrasion.md: the ellipsoid convergence table and speed medians.
//! `cargo run --release --example shape_tables -- ellipsoid|speed PATH`

use shtool::io::{CoeffFile, ReadOptions};
use shtool::shape::abrasion::{AbrasionOptions, abrasion_curve};
use shtool::shape::analytic::{ellipsoid_area, ellipsoid_coeffs, ellipsoid_volume};
use shtool::shape::{MeasureOptions, Particle, measure};
use std::path::Path;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    match args.get(1).map(String::as_str) {
        Some("ellipsoid") => {
            let (ax, ay, az) = (1.0, 2.0, 5.0);
            let (ve, ae) = (ellipsoid_volume(ax, ay, az), ellipsoid_area(ax, ay, az));
            println!("| N | rel. error V | rel. error A | time (expand + measure) |");
            println!("|---|---|---|---|");
            for n in [4usize, 8, 12, 16, 24, 32, 48, 64, 96] {
                let t = Instant::now();
                let c = ellipsoid_coeffs(n, ax, ay, az).unwrap();
                let p = Particle::new(c, [0.0; 3]).unwrap();
                let m = measure(
                    &p,
                    None,
                    &MeasureOptions {
                        dimensions: false,
                        certify_radii: false,
                        ..Default::default()
                    },
                )
                .unwrap();
                let dt = t.elapsed().as_secs_f64();
                println!(
                    "| {n} | {:.2e} | {:.2e} | {:.1} ms |",
                    ((m.volume - ve) / ve).abs(),
                    ((m.area - ae) / ae).abs(),
                    dt * 1e3
                );
            }
        }
        Some("speed") => {
            let f = CoeffFile::read(Path::new(&args[2]), ReadOptions::default()).unwrap();
            let p = Particle::from_file(&f).unwrap();
            for tol in [1e-6, 1e-4] {
                let opts = AbrasionOptions {
                    area_rel_tol: tol,
                    ..Default::default()
                };
                let mut ts = Vec::new();
                for _ in 0..9 {
                    let t = Instant::now();
                    let c = abrasion_curve(&p, Some(0.01), &opts).unwrap();
                    std::hint::black_box(c);
                    ts.push(t.elapsed().as_secs_f64() * 1e3);
                }
                println!(
                    "abrade-curve (area tol {tol:e}): median {:.1} ms over 9 runs, single thread",
                    median(ts)
                );
            }
            let mut ts = Vec::new();
            for _ in 0..9 {
                let t = Instant::now();
                std::hint::black_box(
                    shtool::shape::abrasion::abrasion_scales(&p, &Default::default()).unwrap(),
                );
                ts.push(t.elapsed().as_secs_f64() * 1e3);
            }
            println!("certified s_K chain only: median {:.1} ms", median(ts));
        }
        _ => eprintln!("usage: shape_tables ellipsoid | speed FILE"),
    }
}
