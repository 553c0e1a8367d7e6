//! The wall contact as a potential (`dem::query::wall`): the overlap volume V_h of a particle
//! with a wall's outside against the analytic cap of a sphere on a plane and inside a drum,
//! the divergence check (a particle fully behind the wall → its volume), the force and torque
//! against finite differences of V_h(pose) on real MA165 grains (../shared/data), and the
//! energy ledger of grains landing flat on a plane.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use shtool::dem::query::wall::{Wall, WallCache, WallQuadrature};
use shtool::dem::{ContactModel, NormalLaw, RigidShape};
use shtool::math::ShCoeffs;
use shtool::shape::Particle;
use std::f64::consts::PI;
use std::path::PathBuf;
use std::sync::Arc;

mod common;
use common::dem::plan;

fn grain(i: usize, degree: usize) -> Particle {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/sh/nist");
    shtool::dem::reference::nist_particle(&root, "ma165", i, degree)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn sphere(r: f64) -> Arc<RigidShape> {
    plan(&Particle::new(ShCoeffs::sphere(r, 0), [0.3, -0.2, 0.1]).unwrap())
}

fn rot(axis: [f64; 3], angle: f64) -> Matrix3<f64> {
    *UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(Vector3::from(axis)), angle)
        .to_rotation_matrix()
        .matrix()
}

fn floor() -> Wall {
    Wall::Plane {
        point: Vector3::zeros(),
        normal: Vector3::z(),
    }
}

/// The rotations (body → world) that put the cap of a body lying on the floor z = 0 at its
/// wall quadrature's south pole, north pole and on its equator (the grid is fixed in the SH
/// frame; `sh_to_body` turns it into the body frame), and 16 more spread over the sphere.
fn grid_orientations(s: &RigidShape) -> [Vec<Matrix3<f64>>; 3] {
    let m = s.sh_to_body().transpose();
    let poles = vec![m, rot([1.0, 0.0, 0.0], PI) * m];
    let equator = vec![
        rot([1.0, 0.0, 0.0], PI / 2.0) * m,
        rot([0.0, 1.0, 0.0], PI / 2.0) * m,
    ];
    // Fibonacci axes, golden-ratio angles
    let others = (0..16)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / 16.0;
            let ph = 2.399_963_229_728_653 * i as f64;
            let sz = (1.0 - z * z).sqrt();
            rot(
                [sz * ph.cos(), sz * ph.sin(), z],
                0.3 + 2.0 * PI * ((0.618_034 * i as f64) % 1.0),
            )
        })
        .collect();
    [poles, equator, others]
}

/// A sphere of radius 1 on a plane with its cap at a pole of the wall quadrature (both poles:
/// the grid's worst case), on its equator, and in 16 other orientations: V_h against the cap
/// π δ² (R − δ/3), and the Hertz force through δ_eq against 4/3 E* √R δ^{3/2}.
#[test]
fn sphere_on_a_plane_is_the_cap() {
    let s = sphere(1.0);
    let q = WallQuadrature::of(&s);
    let v0 = 4.0 / 3.0 * PI;
    let dv = (q.enclosed_volume() - v0).abs() / v0;
    eprintln!(
        "grid {:?}, {} elements: enclosed volume error {dv:.1e}",
        q.grid,
        q.len()
    );
    assert!(dv <= 1e-12, "{dv:e}");
    let groups = grid_orientations(&s);
    let model = ContactModel {
        normal: NormalLaw::Hertz {
            youngs: 1e6,
            poisson: 0.25,
        },
        ..Default::default()
    };
    let es = NormalLaw::effective_modulus(1e6, 0.25);
    eprintln!(
        "δ/R | worst |V_h − cap|/cap: poles, equator, 16 others | worst Hertz force error: the same"
    );
    let mut fails = vec![];
    for delta in [1e-3, 2e-3, 3e-3, 5e-3, 1e-2, 3e-2, 0.1, 0.3] {
        let exact = PI * delta * delta * (1.0 - delta / 3.0);
        let x = Vector3::new(0.0, 0.0, 1.0 - delta);
        let (mut worst, mut fe) = ([0.0f64; 3], [0.0f64; 3]);
        let hertz = 4.0 / 3.0 * es * delta.powf(1.5);
        for (g, rs) in groups.iter().enumerate() {
            for r in rs {
                let o = floor().overlap(&q, &x, r);
                worst[g] = worst[g].max((o.volume - exact).abs() / exact);
                // Hertz through δ_eq = sqrt(V/(π R)): the force of a sphere on a plane to O(δ/R)
                let c = floor().contact(
                    &s,
                    &q,
                    &x,
                    r,
                    &Vector3::zeros(),
                    &Vector3::zeros(),
                    1.0,
                    &model,
                    1e-4,
                    &mut WallCache::default(),
                );
                fe[g] = fe[g].max((c.force.z - hertz).abs() / hertz);
            }
        }
        eprintln!(
            "{delta:.0e} | {:.2e} {:.2e} {:.2e} | {:.2e} {:.2e} {:.2e}",
            worst[0], worst[1], worst[2], fe[0], fe[1], fe[2]
        );
        // the cap of angular radius √(2δ) is 1.0 / 1.3 elements across at δ/R = 1e-3 / 2e-3
        // (2e-3 is a new point: 1.6e-2 on the equator, 0.16 on the pole on 31f7a40)
        let bound = if delta < 2e-3 {
            0.15
        } else if delta < 3e-3 {
            6e-2
        } else {
            1.5e-2
        };
        for g in 0..3 {
            let name = ["pole", "equator", "others"][g];
            if worst[g] > bound {
                fails.push(format!("δ/R = {delta}, {name}: V {:e}", worst[g]));
            }
            if fe[g] > 3.0 * bound + 0.6 * delta {
                fails.push(format!("δ/R = {delta}, {name}: force {:e}", fe[g]));
            }
        }
    }
    assert!(fails.is_empty(), "{fails:#?}");
}

/// V_h(pose) of a real grain near a wall by central differences against the reported
/// ∂V/∂x and ∂V/∂θ (the same discrete sum): a plane and the inside of a drum, degree 10
/// and 20, poses with the wall across a face, an edge and the cut band.
#[test]
fn force_and_torque_are_the_gradient_of_the_wall_volume() {
    let mut worst = [0.0f64; 2];
    for (gi, degree) in [(3usize, 10usize), (7, 20)] {
        let s = plan(&grain(gi, degree).scaled(1e-4));
        let q = WallQuadrature::of(&s);
        let rb = s.outer_radius();
        let drum = Wall::Cylinder {
            point: Vector3::zeros(),
            axis: Vector3::new(0.0, 1.0, 0.0),
            radius: 4.0 * rb,
            omega: 3.0,
        };
        let plane = Wall::Plane {
            point: Vector3::new(0.0, 0.0, -0.3 * rb),
            normal: Vector3::new(0.1, -0.2, 1.0).normalize(),
        };
        for (wall, x, depth) in [
            (plane, Vector3::new(0.1, 0.2, 0.3) * rb, 0.02),
            (plane, Vector3::new(-0.1, 0.0, 0.5) * rb, 0.2),
            (drum, Vector3::new(0.4, 0.1, -3.4) * rb, 0.05),
            (drum, Vector3::new(2.9, -0.3, -1.9) * rb, 0.3),
        ] {
            for (ax, ang) in [
                ([1.0, 0.2, 0.0], 0.3),
                ([0.0, 1.0, 1.0], 2.1),
                ([0.5, -1.0, 0.3], 4.0),
            ] {
                let r0 = rot(ax, ang);
                // move the grain along the wall's normal until its deepest sample is at `depth` rb
                let mut x = x;
                for _ in 0..4 {
                    let d = wall.overlap(&q, &x, &r0).max_depth;
                    let (_, n) = wall.gap(&x);
                    x += n * (d - depth * rb);
                }
                let o = wall.overlap(&q, &x, &r0);
                assert!(o.volume > 0.0, "{o:?}");
                let h = 1e-6 * rb;
                let mut fdx = Vector3::zeros();
                let mut fdt = Vector3::zeros();
                for k in 0..3 {
                    let e = Vector3::ith(k, 1.0);
                    let vp = wall.overlap(&q, &(x + e * h), &r0).volume;
                    let vm = wall.overlap(&q, &(x - e * h), &r0).volume;
                    fdx[k] = (vp - vm) / (2.0 * h);
                    let th = 1e-6;
                    let rp = rot(e.into(), th) * r0;
                    let rm = rot(e.into(), -th) * r0;
                    fdt[k] = (wall.overlap(&q, &x, &rp).volume - wall.overlap(&q, &x, &rm).volume)
                        / (2.0 * th);
                }
                worst[0] = worst[0].max((fdx - o.grad_x).norm() / o.grad_x.norm());
                worst[1] = worst[1].max((fdt - o.grad_theta).norm() / (o.grad_x.norm() * rb));
            }
        }
    }
    eprintln!(
        "wall volume gradient against central differences: ∂V/∂x {:.1e}, ∂V/∂θ {:.1e} (of |∂V/∂x| R)",
        worst[0], worst[1]
    );
    assert!(worst[0] <= 1e-7 && worst[1] <= 1e-7, "{worst:?}");
}

/// A grain fully behind the wall: V_h is its volume (the divergence theorem on the elements),
/// behind a plane and outside a drum, at degree 12 and 20; clear of the wall: 0.
#[test]
fn fully_behind_the_wall_is_the_volume() {
    for (gi, degree) in [(5usize, 12usize), (7, 20)] {
        let s = plan(&grain(gi, degree).scaled(1e-4));
        let q = WallQuadrature::of(&s);
        let rb = s.outer_radius();
        let r0 = rot([0.2, 0.4, -1.0], 0.7);
        let vol = s.volume();
        let behind = floor().overlap(&q, &Vector3::new(0.0, 0.0, -1.5 * rb), &r0);
        let drum = Wall::Cylinder {
            point: Vector3::zeros(),
            axis: Vector3::new(0.0, 0.0, 1.0),
            radius: 3.0 * rb,
            omega: 0.0,
        };
        let outside = drum.overlap(&q, &Vector3::new(4.5 * rb, 0.0, 0.0), &r0);
        let clear = floor().overlap(&q, &Vector3::new(0.0, 0.0, 1.01 * rb), &r0);
        let e = [
            (behind.volume - vol).abs() / vol,
            (outside.volume - vol).abs() / vol,
        ];
        eprintln!(
            "grain {gi} degree {degree}: behind the plane {:.1e}, outside the drum {:.1e} (grid {:?}, {} elements)",
            e[0],
            e[1],
            q.grid,
            q.len()
        );
        assert!(e[0] <= 1e-9 && e[1] <= 1e-9, "{e:?}");
        assert_eq!(clear.volume, 0.0);
        // fully behind: no section of the wall, so no push along its normal
        assert!(behind.grad_x.norm() <= 1e-9 * vol / rb);
    }
}

/// One run of [`grains_landing_flat_on_a_plane_close_the_ledger`]'s scene: (steps, steps with
/// wall contacts, total₀, dissipated at the end, worst |Δtotal|, largest one-step |Δtotal|).
/// `spheres`: each grain replaced by the sphere of its mean radius, its lowest point at the
/// grain's height, the same speed (the control).
fn flat_landing(spheres: bool, safety: &str) -> (u64, u32, f64, f64, f64, f64) {
    use shtool::dem::pipeline::scene::Scene;
    use shtool::dem::pipeline::setup::{Loaded, build};
    let grains = [3usize, 5, 7];
    let tilts = [
        ([1.0, 0.0, 0.0], 0.03),
        ([0.0, 1.0, 0.0], -0.05),
        ([1.0, 1.0, 0.0], 0.02),
    ];
    let mut text = String::from(
        r#"[simulation]
dt = "auto"
duration = 0.06
output_every = 1
frame_every = 0
threads = 1
safety = SAFETY
wall_stiffness_directions = SWEEP
gravity = [0.0, 0.0, -9.81]

[contact]
law = "hertz"
wall_onset = ONSET

[[material]]
name = "sand"
density = 2650.0
youngs_modulus = 1.0e5
poisson = 0.25
restitution = 0.5
friction = 0.5

[[walls]]
plane = { point = [0.0, 0.0, 0.0], normal = [0.0, 0.0, 1.0] }
material = "sand"
"#,
    );
    let mut loaded = vec![];
    for (k, (&g, &(ax, ang))) in grains.iter().zip(&tilts).enumerate() {
        let p = grain(g, 10).scaled(1e-4);
        let s = plan(&p);
        let q = WallQuadrature::of(&s);
        let tilt =
            UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(Vector3::from(ax)), ang);
        let r = *tilt.to_rotation_matrix().matrix();
        let rb = s.outer_radius();
        // the session-9 pose: the centroid lowered from z = r_b by the deepest sample's depth
        // there plus 0.2 r_b
        let mut x = Vector3::new(3.0 * rb * k as f64, 0.0, rb);
        x.z -= floor().overlap(&q, &x, &r).max_depth + 0.2 * rb;
        let (s, shape) = if spheres {
            let rm = s.mean_radius();
            // the grain's lowest sample is −max_depth above the floor
            x.z = rm - floor().overlap(&q, &x, &r).max_depth;
            let sp = Particle::new(ShCoeffs::sphere(rm / 1e-4, 10), [0.0; 3]).unwrap();
            (plan(&sp.scaled(1e-4)), sp)
        } else {
            (s, grain(g, 10))
        };
        let file_rot = tilt * s.file_to_body();
        let fp = x + r * s.sh_origin_body();
        text.push_str(&format!(
            "\n[[particles]]\nshape = \"ma165-{g}\"\ndegree = 10\nsize_scale = 1e-4\nmaterial = \"sand\"\nposition = [{:e}, {:e}, {:e}]\norientation = [{:e}, {:e}, {:e}, {:e}]\nvelocity = [0.0, 0.0, -0.5]\n",
            fp.x, fp.y, fp.z, file_rot.w, file_rot.i, file_rot.j, file_rot.k
        ));
        // the scene scales the loaded shape by its size_scale
        loaded.push(Loaded::One(shape));
    }
    // study knobs of this test: WALL_SWEEP=N and WALL_ONSET=ε set the scene keys
    // `simulation.wall_stiffness_directions` and `contact.wall_onset` (both off by default)
    let sweep = std::env::var("WALL_SWEEP").unwrap_or("0".into());
    let onset = std::env::var("WALL_ONSET").unwrap_or("0.0".into());
    let text = text
        .replace("SAFETY", safety)
        .replace("SWEEP", &sweep)
        .replace("ONSET", &onset);
    if let Some(path) = std::env::var_os("WALL_SCENE").filter(|_| !spheres) {
        // the same scene for `shtool simulate` (shape files instead of the loaded grains)
        let mut t = text.clone();
        for &g in &grains {
            let f = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join(format!("../shared/data/sh/nist/ma165/ma165-anm-{g:05}.dat"));
            t = t.replace(&format!("\"ma165-{g}\""), &format!("\"{}\"", f.display()));
        }
        std::fs::write(path, t).unwrap();
    }
    let scene = Scene::from_toml(&text, "flat.toml").unwrap();
    let (mut sim, _) = build(&scene, loaded).unwrap();
    let r0 = sim.row();
    let (mut worst, mut jump, mut prev) = (0.0f64, 0.0f64, r0.total);
    let mut in_contact = 0;
    for _ in 0..sim.settings.steps {
        sim.advance().unwrap();
        let row = sim.row();
        worst = worst.max((row.total - r0.total).abs());
        jump = jump.max((row.total - prev).abs());
        if std::env::var_os("WALL_ROWS").is_some() {
            eprintln!(
                "ROW {} c {} el {:.4e} ke {:.4e} diss {:.4e} dtot {:+.3e}",
                row.step,
                row.contacts,
                row.elastic,
                row.kinetic_translational + row.kinetic_rotational,
                row.dissipated,
                (row.total - prev) / r0.total
            );
        }
        prev = row.total;
        in_contact += (row.contacts > 0) as u32;
    }
    let end = sim.row();
    (
        sim.settings.steps,
        in_contact,
        r0.total,
        end.dissipated,
        worst,
        jump,
    )
}

/// The ledger of three MA165 grains (degree 10, E = 1e5 Pa as in `settle-60.toml`, friction
/// 0.5, restitution 0.5) thrown flat onto a plane (their shortest principal axis nearly
/// vertical) at 0.5 m/s, rows every step, safety 0.05 (`WALL_SAFETY` overrides it; the
/// error is Verlet's and falls as dt², docs/simulation.md): `total` stays within 1e-3 of
/// total₀ and no step changes it by more than 2e-4 of it. The per-maximum wall law of
/// session 8 fails this (maxima born and dying at full depth on a face nearly parallel to the
/// wall). Control (session 11): spheres of the grains' mean radii landing the same way; the
/// flat faces may cost at most 1.5× their ledger error. The spheres land on their wall
/// quadrature's pole; with the pole resolved (session 12, the reduced 72 × 144 grid) grains
/// 3.26e-4, spheres 2.32e-4 at 0.05 (1.41×; 64 × 128 full, session 11: 3.21e-4 / 2.37e-4,
/// 1.35×); the ratio moves with the grid (1.64–1.70× on reduced grids of 48, 64, 80, 96, 128
/// rings: docs/contact.md "Walls").
#[test]
fn grains_landing_flat_on_a_plane_close_the_ledger() {
    let safety = std::env::var("WALL_SAFETY").unwrap_or("0.05".into());
    let (steps, in_contact, total0, dissipated, worst, jump) = flat_landing(false, &safety);
    let (_, s_contact, s_total0, s_dissipated, s_worst, _) = flat_landing(true, &safety);
    eprintln!(
        "flat landing: {steps} steps, {in_contact} with wall contacts, total₀ {total0:.4e} J, dissipated {dissipated:.3e} J; worst |Δtotal|/total₀ {:.2e}, largest one-step |Δtotal|/total₀ {:.2e}; spheres: {s_contact} with contacts, total₀ {s_total0:.4e} J, dissipated {s_dissipated:.3e} J, worst {:.2e} (grains/spheres {:.2})",
        worst / total0,
        jump / total0,
        s_worst / s_total0,
        (worst / total0) / (s_worst / s_total0)
    );
    assert!(in_contact > 100 && dissipated > 0.3 * total0);
    assert!(s_contact > 100 && s_dissipated > 0.3 * s_total0);
    assert!(worst <= 1e-3 * total0, "ledger {:e}", worst / total0);
    assert!(jump <= 2e-4 * total0, "one step {:e}", jump / total0);
    assert!(
        worst / total0 <= 1.5 * s_worst / s_total0,
        "flat faces {:e} against spheres {:e}",
        worst / total0,
        s_worst / s_total0
    );
}

/// The onset quartic of the wall's power law (`dem::law::onset`, a study option): for
/// exponents 1 to 1.9 it is the pure k V^m at and above V₀ (the same bits), meets it with U,
/// U', U'' at V₀, starts at U = U' = 0, has U' = dU/dV and U'' = dU'/dV (central differences),
/// stays repulsive, and its U'' is bounded by `onset_max_curvature` (reached on the grid)
/// where the pure law's is not. A flat face V = A d: F = U'(A d) A = dU/dd.
#[test]
fn onset_quartic_is_a_c2_continuation_with_bounded_curvature() {
    use shtool::dem::law::onset::{
        onset_coefficients, onset_max_curvature, onset_volume, power_law,
    };
    let (a, b, c) = onset_coefficients(1.25);
    assert!((a - 77.0 / 32.0).abs() < 1e-15 && (b + 33.0 / 16.0).abs() < 1e-15);
    assert!((c - 21.0 / 32.0).abs() < 1e-15);
    let k = 3.7e5;
    for m in [1.0, 1.25, 1.5, 1.9] {
        let v0 = 2.0e-12;
        for v in [v0, 1.5 * v0, 10.0 * v0, 1e3 * v0] {
            assert_eq!(
                power_law(k, m, v, v0),
                power_law(k, m, v, 0.0),
                "m {m} V {v:e}"
            );
        }
        let pure = power_law(k, m, v0, 0.0);
        let below = power_law(k, m, v0 * (1.0 - 1e-12), v0);
        let jumps = [
            (below.0 - pure.0).abs() / pure.0,
            (below.1 - pure.1).abs() / pure.1,
            (below.2 - pure.2).abs() / pure.2.max(k * v0.powf(m - 2.0)),
        ];
        assert!(jumps.iter().all(|j| *j <= 1e-9), "m {m}: {jumps:?}");
        assert_eq!(power_law(k, m, 0.0, v0).0, 0.0);
        assert_eq!(power_law(k, m, 0.0, v0).1, 0.0);
        let bound = onset_max_curvature(k, m, v0);
        let (mut top, mut worst) = (0.0f64, [0.0f64; 3]);
        let area = 3.0e-7;
        for i in 1..1000 {
            let v = v0 * i as f64 / 1000.0;
            let (u, u1, u2) = power_law(k, m, v, v0);
            let h = 1e-5 * v0;
            let (up, um) = (power_law(k, m, v + h, v0), power_law(k, m, v - h, v0));
            worst[0] = worst[0].max(((up.0 - um.0) / (2.0 * h) - u1).abs() / (m * u / v));
            worst[1] = worst[1].max(((up.1 - um.1) / (2.0 * h) - u2).abs() / bound);
            // the flat face: U(A d) against F = U'(A d) A
            let (d, hd) = (v / area, h / area);
            let fd = (power_law(k, m, area * (d + hd), v0).0
                - power_law(k, m, area * (d - hd), v0).0)
                / (2.0 * hd);
            worst[2] = worst[2].max((fd - u1 * area).abs() / (u1 * area));
            assert!(u > 0.0 && u1 > 0.0, "m {m} V {v:e}: U {u:e} U' {u1:e}");
            assert!(u2 <= bound * (1.0 + 1e-12), "m {m}: U'' {u2:e} > {bound:e}");
            top = top.max(u2);
        }
        eprintln!(
            "m = {m}: U'' ≤ {:.3} k V₀^(m−2) (on the grid {:.3}); dU/dV, dU'/dV, dU/dd against central differences {:.1e} {:.1e} {:.1e}",
            bound / (k * v0.powf(m - 2.0)),
            top / (k * v0.powf(m - 2.0)),
            worst[0],
            worst[1],
            worst[2]
        );
        assert!(worst.iter().all(|w| *w <= 1e-6), "m {m}: {worst:?}");
        assert!(top >= 0.99 * bound);
        if m > 1.0 && m <= 1.5 {
            assert!(power_law(k, m, 1e-4 * v0, 0.0).2 > 10.0 * bound);
        }
        // V₀ of an energy
        let e = 4.2e-9;
        assert!((k * onset_volume(k, m, e).powf(m) - e).abs() <= 1e-12 * e);
    }
    assert_eq!(onset_volume(k, 2.0, 1.0), 0.0);
    assert_eq!(onset_volume(k, 1.25, 0.0), 0.0);
}

/// `ContactModel::wall_elastic` with the onset on (Hertz): V₀ is where the pure law
/// U = 8/15 E* π^{−5/4} R*^{−3/4} V^{5/4} has the energy m e₀; at and above it the force,
/// stiffness and energy are those of the pure law (the same bits); below, the quartic's.
#[test]
fn wall_hertz_onset_changes_nothing_above_its_volume() {
    use shtool::dem::law::PatchInput;
    use shtool::dem::law::onset::power_law;
    let (youngs, poisson, r, mass): (f64, f64, f64, f64) = (1.0e7, 0.25, 1.0e-3, 3.7e-5);
    let pure = ContactModel {
        normal: NormalLaw::Hertz { youngs, poisson },
        restitution: 0.5,
        ..Default::default()
    };
    let on = ContactModel {
        wall_onset: 1e-3 * 0.5,
        ..pure
    };
    let es = NormalLaw::effective_modulus(youngs, poisson);
    let k = 8.0 / 15.0 * es * PI.powf(-1.25) * r.powf(-0.75);
    let v0 = (mass * on.wall_onset / k).powf(0.8);
    let input = |v: f64| PatchInput {
        penetration: (v / (PI * r)).sqrt(),
        radius: r,
        volume: v,
        volume_gradient: 2.0 * PI * r * (v / (PI * r)).sqrt(),
        effective_mass: mass,
        wall_volume: true,
        ..Default::default()
    };
    for v in [v0, 2.0 * v0, 1e3 * v0] {
        assert_eq!(on.wall_elastic(&input(v)), pure.wall_elastic(&input(v)));
    }
    // the pure law is Hertz through δ_eq: energy 8/15 E* √R δ^{5/2}
    let d = (v0 / (PI * r)).sqrt();
    let u = pure.wall_elastic(&input(v0)).2;
    assert!((u - 8.0 / 15.0 * es * r.sqrt() * d.powf(2.5)).abs() <= 1e-12 * u);
    assert!((u - mass * on.wall_onset).abs() <= 1e-9 * u);
    for v in [1e-3 * v0, 0.3 * v0, 0.999 * v0] {
        let (f, _, e, _) = on.wall_elastic(&input(v));
        let (u, u1, _) = power_law(k, 1.25, v, v0);
        assert!(
            (e - u).abs() <= 1e-12 * u && (f - u1 * input(v).volume_gradient).abs() <= 1e-12 * f
        );
    }
    // near touch the quartic's force is far below the pure law's (F ∝ V, not V^{1/4})
    let v = 1e-3 * v0;
    assert!(on.wall_elastic(&input(v)).0 < 0.1 * pure.wall_elastic(&input(v)).0);
}

/// `query::wall::max_wall_stiffness` (the scene key `simulation.wall_stiffness_directions`): for a sphere at a
/// shallow design overlap (E = 1e7 Pa, δ_s/R ≈ 0.09) it is the design stiffness the auto step
/// uses (Hertz at the impact, 2 E* sqrt(R δ_s)) to the mapping's O(δ/R); for MA165 grain 3 at
/// E = 1e5 (the flat test's stiffest) it exceeds it, as the smoothed-cut sweep of
/// `examples/wall_flat_stiffness.rs` finds (2.78 × over 300 directions).
#[test]
fn wall_stiffness_sweep_is_the_design_for_a_sphere_and_more_for_a_grain() {
    use shtool::dem::law::hertz_radius;
    use shtool::dem::pipeline::sim::design_stiffness;
    use shtool::dem::query::wall::max_wall_stiffness;
    let model = |youngs: f64| ContactModel {
        normal: NormalLaw::Hertz {
            youngs,
            poisson: 0.25,
        },
        ..Default::default()
    };
    let mut ratios = vec![];
    for (s, youngs, nd) in [
        (sphere(1.4e-3), 1e7, 60),
        (plan(&grain(3, 10).scaled(1e-4)), 1e5, 100),
    ] {
        let q = WallQuadrature::of(&s);
        let m = s.mass(2650.0);
        let r = hertz_radius(s.mean_radius(), f64::INFINITY, 0.0);
        let k = max_wall_stiffness(&q, &model(youngs), m, r, 1.0, nd);
        ratios.push(k / design_stiffness(&model(youngs), m, r, 1.0));
    }
    eprintln!(
        "wall stiffness sweep / design stiffness: sphere {:.3}, grain 3 {:.2}",
        ratios[0], ratios[1]
    );
    assert!((ratios[0] - 1.0).abs() <= 0.05, "{ratios:?}");
    assert!(ratios[1] >= 2.0, "{ratios:?}");
}

/// `max_wall_stiffness` (elements sorted by the depth they enter the band, directions in
/// parallel) against the brute force it replaced: a full serial `Wall::overlap` per depth
/// step, δ_s of Hertz in closed form (15 m v²/(16 E* √R*))^{2/5}, on MA165 grain 3
/// (degree 10, E = 1e5, the flat test's stiffest) and a sphere, 24 directions.
#[test]
fn wall_stiffness_sweep_matches_the_brute_force() {
    use shtool::dem::law::hertz_radius;
    use shtool::dem::query::wall::{max_wall_stiffness, sweep_rotation, wall_law};
    let (youngs, speed, nd) = (1e5, 1.0, 24);
    let model = ContactModel {
        normal: NormalLaw::Hertz {
            youngs,
            poisson: 0.25,
        },
        ..Default::default()
    };
    for s in [plan(&grain(3, 10).scaled(1e-4)), sphere(1.4e-3)] {
        let q = WallQuadrature::of(&s);
        let m = s.mass(2650.0);
        let r = hertz_radius(s.mean_radius(), f64::INFINITY, 0.0);
        let t0 = std::time::Instant::now();
        let fast = max_wall_stiffness(&q, &model, m, r, speed, nd);
        let t_fast = t0.elapsed().as_secs_f64();
        let es = NormalLaw::effective_modulus(youngs, 0.25);
        let ds = (15.0 * m * speed * speed / (16.0 * es * r.sqrt())).powf(0.4);
        let (step, e_imp) = (ds / 30.0, 0.5 * m * speed * speed);
        let reach = 2.0 * q.points.iter().map(|p| p.norm()).fold(0.0, f64::max);
        let t0 = std::time::Instant::now();
        let mut brute = 0.0f64;
        for i in 0..nd {
            let rot = sweep_rotation(i, nd);
            let z0 = floor().overlap(&q, &Vector3::zeros(), &rot).max_depth;
            let mut f0 = 0.0;
            for j in 1.. {
                let d = step * j as f64;
                let o = floor().overlap(&q, &Vector3::new(0.0, 0.0, z0 - d), &rot);
                let (f, u) = wall_law(&model, m, r, o.volume, o.grad_x.norm());
                brute = brute.max((f - f0) / step);
                f0 = f;
                if u >= e_imp || d >= reach {
                    break;
                }
            }
        }
        let t_brute = t0.elapsed().as_secs_f64();
        let rel = (fast - brute).abs() / brute;
        eprintln!(
            "sweep {fast:.6e} N/m, brute force {brute:.6e} (rel {rel:.1e}); wall time {t_fast:.3} s against {t_brute:.3} s ({} elements, {nd} directions)",
            q.len()
        );
        assert!(rel <= 1e-9, "{fast:e} vs {brute:e}");
    }
}
