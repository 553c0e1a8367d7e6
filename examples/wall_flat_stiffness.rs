//! The normal stiffness of the U(V) wall law (Hertz) for real grains pressed onto a plane,
//! against the auto step's design stiffness (docs/simulation.md, "Session 11: flat faces").
//! For the MA165 grains 3, 5, 7 of `tests/dem_wall.rs` (degree 10, size_scale 1e-4,
//! density 2650) and landing directions u (a Fibonacci set, plus the test's landing
//! direction): the grain translated along −z with u down, F(d) = U'(V)|∂V/∂x| of the law
//! (`ContactModel::wall_elastic`), its secant stiffness over steps of δ_s/120 up to the depth
//! where U = ½ m v_ref², and the largest of it over d against `design_stiffness` (the
//! sphere of R* at v_ref, the auto step's k). No dynamics: the stiffness a step must resolve.
//!
//!     cargo run --release --example wall_flat_stiffness -- [YOUNGS] [V_REF] [DIRECTIONS]
//!
//! (defaults 1e5 Pa, 1 m/s — the flat test's reference speed, twice its 0.5 m/s — and 300).

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use shtool::dem::law::{PatchInput, hertz_radius};
use shtool::dem::pipeline::sim::design_stiffness;
use shtool::dem::query::wall::{Wall, WallQuadrature};
use shtool::dem::{ContactModel, NormalLaw, RigidShape, RigidShapeOptions};
use std::path::PathBuf;

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("numbers: YOUNGS V_REF DIRECTIONS"))
        .collect();
    let youngs = args.first().copied().unwrap_or(1e5);
    let vref = args.get(1).copied().unwrap_or(1.0);
    let ndir = args.get(2).copied().unwrap_or(300.0) as usize;
    let model = ContactModel {
        normal: NormalLaw::Hertz {
            youngs,
            poisson: 0.25,
        },
        ..Default::default()
    };
    let floor = Wall::Plane {
        point: Vector3::zeros(),
        normal: Vector3::z(),
    };
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/sh/nist");
    let tilts = [
        ([1.0, 0.0, 0.0], 0.03),
        ([0.0, 1.0, 0.0], -0.05),
        ([1.0, 1.0, 0.0], 0.02),
    ];
    println!("E = {youngs:e} Pa, v_ref = {vref} m/s, {ndir} directions");
    for (g, (ax, ang)) in [3usize, 5, 7].into_iter().zip(tilts) {
        let p = shtool::dem::reference::nist_particle(&root, "ma165", g, 10)
            .unwrap_or_else(|e| panic!("{e}"))
            .scaled(1e-4);
        let s = RigidShape::plan(&p, &RigidShapeOptions::default()).expect("plan");
        let q = WallQuadrature::of(&s);
        let m = s.mass(2650.0);
        let r = hertz_radius(s.mean_radius(), f64::INFINITY, 0.0);
        let kd = design_stiffness(&model, m, r, vref);
        let es = NormalLaw::effective_modulus(youngs, 0.25);
        let ds = (15.0 * m * vref * vref / (16.0 * es * r.sqrt())).powf(0.4);
        let e_impact = 0.5 * m * vref * vref;
        // the largest secant stiffness of F(d) with the body rotated by `rot` (body → world)
        let stiffest = |rot: &Matrix3<f64>| -> (f64, f64) {
            let z0 = floor.overlap(&q, &Vector3::zeros(), rot).max_depth;
            let (n, step) = (2000usize, ds / 120.0);
            let (mut kmax, mut at, mut f0) = (0.0f64, 0.0, 0.0);
            for j in 1..n {
                let d = step * j as f64;
                let o = floor.overlap(&q, &Vector3::new(0.0, 0.0, z0 - d), rot);
                let (f, _, u, _) = model.wall_elastic(&PatchInput {
                    penetration: (o.volume.max(0.0) / (std::f64::consts::PI * r)).sqrt(),
                    radius: r,
                    volume: o.volume,
                    volume_gradient: o.grad_x.norm(),
                    effective_mass: m,
                    wall_volume: true,
                    ..Default::default()
                });
                if (f - f0) / step > kmax {
                    (kmax, at) = ((f - f0) / step, d);
                }
                f0 = f;
                if u >= e_impact {
                    break;
                }
            }
            (kmax, at)
        };
        let tilt =
            UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(Vector3::from(ax)), ang);
        let (k_test, d_test) = stiffest(tilt.to_rotation_matrix().matrix());
        let mut ratios = Vec::with_capacity(ndir);
        for i in 0..ndir {
            // Fibonacci directions u (body frame), turned to point down
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / ndir as f64;
            let phi = 2.399_963_229_728_653 * i as f64;
            let u = Vector3::new(
                (1.0 - z * z).sqrt() * phi.cos(),
                (1.0 - z * z).sqrt() * phi.sin(),
                z,
            );
            let rot = UnitQuaternion::rotation_between(&u, &(-Vector3::z()))
                .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 1.0e-9));
            ratios.push(stiffest(rot.to_rotation_matrix().matrix()).0 / kd);
        }
        ratios.sort_by(f64::total_cmp);
        println!(
            "grain {g}: m {m:.3e} kg, R* {r:.3e} m, δ_s/R* {:.3}, k_d {kd:.3e} N/m; the test's landing: K_max/k_d {:.2} at d/R* {:.3}; over the directions: median {:.2}, 90 % {:.2}, max {:.2}",
            ds / r,
            k_test / kd,
            d_test / r,
            ratios[ndir / 2],
            ratios[ndir * 9 / 10],
            ratios[ndir - 1]
        );
    }
}
