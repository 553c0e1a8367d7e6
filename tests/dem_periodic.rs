//! Periodic boundaries and the moving walls' work, on real MA165 grains (../shared/data):
//! a grain leaving through one face re-enters through the other with the same velocity; a
//! collision across the boundary gives the force history of the same collision in the middle
//! of the box; linear momentum is conserved in a periodic box with many grains; a run
//! restarted across a wrap repeats the uninterrupted run bit for bit; inconsistent periodic
//! scenes are clear errors; in a rotating drum `total − wall_work` is constant.

use shtool::dem::pipeline::SimError;
use shtool::dem::pipeline::scene::Scene;
use shtool::dem::pipeline::setup::{Loaded, build};
use shtool::dem::pipeline::sim::Simulation;
use shtool::shape::Particle;
use std::path::{Path, PathBuf};

mod common;
use common::sim::{Table, rows_from, simulate_ok};

const SCALE: f64 = 1.0e-4;

fn root() -> PathBuf {
    let r = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/sh/nist");
    assert!(
        r.join("ma165").exists(),
        "missing test data {} (the shared data folder beside the repository)",
        r.display()
    );
    r
}

fn grain(i: usize, degree: usize) -> Particle {
    shtool::dem::reference::nist_particle(&root(), "ma165", i, degree)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn grain_file(i: usize) -> PathBuf {
    root().join(format!("ma165/ma165-anm-{i:05}.dat"))
}

/// Bounding radius of grain `i` at `degree` after the test's size scale.
fn outer_radius(i: usize, degree: usize) -> f64 {
    let p = grain(i, degree).scaled(SCALE);
    shtool::dem::RigidShape::plan(&p, &Default::default())
        .unwrap()
        .outer_radius()
}

struct Body {
    grain: usize,
    position: [f64; 3],
    velocity: [f64; 3],
    spin: [f64; 3],
}

fn header(steps: u64, contact: &str, extra: &str) -> String {
    format!(
        r#"[simulation]
dt = "auto"
steps = {steps}
output_every = 10
frame_every = 0
threads = 2
safety = 0.1
{extra}

[contact]
{contact}

[[material]]
name = "sand"
density = 2650.0
youngs_modulus = 1.0e7
poisson = 0.25
restitution = 0.5
friction = 0.5
"#
    )
}

fn particles(bodies: &[Body], degree: usize, with_files: bool) -> String {
    let mut s = String::new();
    for b in bodies {
        let shape = if with_files {
            grain_file(b.grain).display().to_string()
        } else {
            format!("ma165-{}", b.grain)
        };
        s.push_str(&format!(
            "\n[[particles]]\nshape = \"{shape}\"\ndegree = {degree}\nsize_scale = {SCALE:e}\nmaterial = \"sand\"\nposition = {:?}\nvelocity = {:?}\nangular_velocity = {:?}\n",
            b.position, b.velocity, b.spin
        ));
    }
    s
}

fn domain(lo: [f64; 3], hi: [f64; 3], periodic: [bool; 3]) -> String {
    format!("\n[domain]\nbox = [{lo:?}, {hi:?}]\nperiodic = {periodic:?}\n")
}

fn sim_of(text: &str, bodies: &[Body], degree: usize) -> Result<Simulation, SimError> {
    let scene = Scene::from_toml(text, "test.toml")?;
    let loaded = bodies
        .iter()
        .map(|b| Loaded::One(grain(b.grain, degree)))
        .collect();
    build(&scene, loaded).map(|(s, _)| s)
}

#[test]
fn a_grain_leaving_through_a_face_reenters_through_the_other() {
    let r = outer_radius(3, 8);
    let l = 5.0 * r;
    let v = [0.45, -0.2, 0.05];
    let body = |_: ()| Body {
        grain: 3,
        position: [0.5 * l, 0.5 * l, 0.5 * l],
        velocity: v,
        spin: [20.0, -35.0, 50.0],
    };
    let head = header(1000, "law = \"hertz\"", "");
    let text = head.clone()
        + &particles(&[body(())], 8, false)
        + &domain([0.0; 3], [l, l, l], [true, true, false]);
    let free_text = head + &particles(&[body(())], 8, false);
    let mut per = sim_of(&text, &[body(())], 8).unwrap();
    let mut free = sim_of(&free_text, &[body(())], 8).unwrap();
    let dt = per.settings.dt;
    assert_eq!(dt, free.settings.dt);
    let steps = (2.2 * l / v[0].abs() / dt).ceil() as u64;
    let mut wraps = [0i64; 3];
    let mut last = per.bodies[0].state.position;
    for _ in 0..steps {
        per.advance().unwrap();
        free.advance().unwrap();
        let (a, b) = (&per.bodies[0].state, &free.bodies[0].state);
        // the same velocity, spin and orientation bits: a wrap only moves the centroid
        assert_eq!(a.velocity, v);
        assert_eq!(a.velocity, b.velocity);
        assert_eq!(a.q, b.q);
        assert_eq!(a.angular_momentum, b.angular_momentum);
        for k in 0..3 {
            if (a.position[k] - last[k]).abs() > 0.5 * l {
                wraps[k] += if a.position[k] < last[k] { 1 } else { -1 };
            }
            if k < 2 {
                assert!(
                    a.position[k] >= 0.0 && a.position[k] < l,
                    "{:?}",
                    a.position
                );
            }
            // the free flight, shifted by whole periods
            let d = b.position[k] - a.position[k] - wraps[k] as f64 * l;
            assert!(d.abs() <= 1e-12 * l, "axis {k}: {d:e}");
        }
        last = a.position;
    }
    // two wraps through the x faces (+x), one through the y faces (−y), none along z
    assert_eq!(wraps, [2, -1, 0], "{wraps:?}");
    let row = per.row();
    assert_eq!(row.outside, 0);
}

/// Grain 1 thrown with spin at grain 2 (nearly at rest), a glancing impact so that friction
/// acts; positions shifted by `shift` along x.
fn pair(l: f64, gap: f64, shift: f64) -> Vec<Body> {
    let c = 0.5 * l + shift;
    vec![
        Body {
            grain: 1,
            position: [c - gap, -0.3 * gap, 0.0],
            velocity: [0.6, 0.02, 0.0],
            spin: [0.0, 40.0, 60.0],
        },
        Body {
            grain: 2,
            position: [c + gap, 0.3 * gap, 0.0],
            velocity: [0.0, -0.01, 0.01],
            spin: [25.0, 0.0, -30.0],
        },
    ]
}

/// One step of a pair: forces and torques of both grains, contact patches, x of both centroids.
struct PairStep {
    ft: [f64; 12],
    contacts: u64,
    x: [f64; 2],
}

fn run_pair(sim: &mut Simulation, steps: Option<u64>) -> Vec<PairStep> {
    let mut out: Vec<PairStep> = vec![];
    loop {
        sim.advance().unwrap();
        let mut ft = [0.0; 12];
        for b in 0..2 {
            for k in 0..3 {
                ft[6 * b + k] = sim.bodies[b].force[k];
                ft[6 * b + 3 + k] = sim.bodies[b].torque[k];
            }
        }
        let x = [
            sim.bodies[0].state.position[0],
            sim.bodies[1].state.position[0],
        ];
        out.push(PairStep {
            ft,
            contacts: sim.ledger.contacts,
            x,
        });
        let n = out.len() as u64;
        let done = match steps {
            Some(s) => n >= s,
            // 20 steps after the contact ends
            None => {
                n > 20
                    && out[..out.len() - 20].iter().any(|p| p.contacts > 0)
                    && out[out.len() - 20..].iter().all(|p| p.contacts == 0)
            }
        };
        assert!(n < 100_000, "no collision");
        if done {
            return out;
        }
    }
}

fn pair_text(l: f64, bodies: &[Body], files: bool) -> String {
    header(1, "law = \"hertz\"", "").replace("steps = 1\n", "steps = 100000\n")
        + &particles(bodies, 10, files)
        + &domain([0.0, -l, -l], [l, l, l], [true, false, false])
}

/// The pair in the middle of the box, and the shift that puts grain 2's centroid on the
/// x faces half-way through the contact: (box, gap, shift, history in the middle).
fn crossing_pair() -> (f64, f64, f64, Vec<PairStep>) {
    let r = outer_radius(1, 10).max(outer_radius(2, 10));
    let l = 6.0 * r;
    let gap = 1.15 * r;
    let mid = pair(l, gap, 0.0);
    let mut sim = sim_of(&pair_text(l, &mid, false), &mid, 10).unwrap();
    let h = run_pair(&mut sim, None);
    let touching: Vec<usize> = (0..h.len()).filter(|&k| h[k].contacts > 0).collect();
    let k = touching[touching.len() / 2];
    (l, gap, l - h[k].x[1], h)
}

fn max_rel_diff(a: &[PairStep], b: &[PairStep]) -> (f64, f64) {
    let scale = |r: std::ops::Range<usize>| {
        a.iter()
            .flat_map(|p| {
                p.ft[r.clone()]
                    .iter()
                    .chain(p.ft[r.start + 6..r.end + 6].iter())
            })
            .map(|v| v.abs())
            .fold(0.0, f64::max)
    };
    let (fmax, tmax) = (scale(0..3), scale(3..6));
    let (mut ef, mut et) = (0.0f64, 0.0f64);
    for (x, y) in a.iter().zip(b.iter()) {
        for g in 0..2 {
            for k in 0..3 {
                ef = ef.max((x.ft[6 * g + k] - y.ft[6 * g + k]).abs() / fmax);
                et = et.max((x.ft[6 * g + 3 + k] - y.ft[6 * g + 3 + k]).abs() / tmax);
            }
        }
    }
    (ef, et)
}

#[test]
fn a_collision_across_the_boundary_matches_the_same_collision_inside() {
    let (l, gap, shift, mid) = crossing_pair();
    let steps = mid.len() as u64;
    let edge = pair(l, gap, shift);
    let mut sim = sim_of(&pair_text(l, &edge, false), &edge, 10).unwrap();
    let across = run_pair(&mut sim, Some(steps));
    // control: the same collision translated inside the box, without crossing a face
    let inside = pair(l, gap, -0.1 * l);
    let mut sim = sim_of(&pair_text(l, &inside, false), &inside, 10).unwrap();
    let moved = run_pair(&mut sim, Some(steps));
    let touching: Vec<usize> = (0..mid.len()).filter(|&k| mid[k].contacts > 0).collect();
    assert!(touching.len() > 15, "{} steps in contact", touching.len());
    // grain 2 wraps from x ≈ L to x ≈ 0 while the grains touch, grain 1 stays near x = L
    let (first, last) = (touching[0], *touching.last().unwrap());
    assert!(across[first].x[1] > 0.5 * l && across[last].x[1] < 0.5 * l);
    assert!(across[first].x[0] > 0.5 * l);
    assert!((first..=last).all(|k| across[k].contacts == mid[k].contacts));
    let (ef, et) = max_rel_diff(&mid, &across);
    let (cf, ct) = max_rel_diff(&mid, &moved);
    eprintln!(
        "{} steps, {} in contact; across the faces vs inside: force {ef:.2e}, torque {et:.2e} (relative to the largest); translated inside: force {cf:.2e}, torque {ct:.2e}",
        steps,
        touching.len()
    );
    // round-off of positions one period apart, through the contact's iterative solves
    assert!(ef <= 1e-7 && et <= 1e-7, "force {ef:e}, torque {et:e}");
    // and no larger than the contact's own sensitivity to a translation
    assert!(ef <= 10.0 * cf.max(1e-13) && et <= 10.0 * ct.max(1e-13));
}

#[test]
fn momentum_is_conserved_in_a_periodic_box() {
    // 8 grains on a 2 × 2 × 2 lattice in a box periodic on all axes (every neighbour is also
    // one across a face), random velocities and spins, with damping and friction.
    let degree = 6;
    let ids: Vec<usize> = (1..=8).collect();
    let r = ids
        .iter()
        .map(|&i| outer_radius(i, degree))
        .fold(0.0, f64::max);
    let cell = 2.1 * r;
    let l = 2.0 * cell;
    let mut s = 0x9e3779b97f4a7c15u64;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut bodies = vec![];
    for (n, &g) in ids.iter().enumerate() {
        let (a, b, c) = (n % 2, (n / 2) % 2, n / 4);
        bodies.push(Body {
            grain: g,
            position: [
                (a as f64 + 0.5) * cell,
                (b as f64 + 0.5) * cell,
                (c as f64 + 0.5) * cell,
            ],
            velocity: [rnd(), rnd(), rnd()],
            spin: [300.0 * rnd(), 300.0 * rnd(), 300.0 * rnd()],
        });
    }
    let text = header(1, "law = \"hertz\"", "")
        .replace("steps = 1\n", &format!("duration = {:e}\n", cell / 0.3))
        .replace("safety = 0.1", "safety = 0.25")
        + &particles(&bodies, degree, false)
        + &domain([0.0; 3], [l, l, l], [true, true, true]);
    let mut sim = sim_of(&text, &bodies, degree).unwrap();
    let r0 = sim.row();
    let pscale: f64 = sim
        .bodies
        .iter()
        .map(|b| b.mass.mass * b.state.velocity.iter().map(|v| v * v).sum::<f64>().sqrt())
        .sum();
    let e0 = r0.kinetic_translational + r0.kinetic_rotational;
    let mut across = 0usize;
    let (mut contacts, mut wraps, mut worst, mut ledger) = (0u64, 0usize, 0.0f64, 0.0f64);
    let steps = sim.settings.steps;
    let mut last: Vec<[f64; 3]> = sim.bodies.iter().map(|b| b.state.position).collect();
    for _ in 0..steps {
        sim.advance().unwrap();
        let row = sim.row();
        contacts = contacts.max(row.contacts);
        // one pair touching: is it touching through a face (centroids over L/2 apart)?
        let pushed: Vec<usize> = (0..sim.bodies.len())
            .filter(|&i| sim.bodies[i].force.iter().any(|&f| f != 0.0))
            .collect();
        if let [i, j] = pushed[..] {
            let (a, b) = (sim.bodies[i].state.position, sim.bodies[j].state.position);
            if (0..3).any(|k| (a[k] - b[k]).abs() > 0.5 * l) {
                across += 1;
            }
        }
        for k in 0..3 {
            worst = worst.max((row.p[k] - r0.p[k]).abs() / pscale);
        }
        ledger = ledger.max((row.total - r0.total).abs() / e0);
        for (b, x) in sim.bodies.iter().zip(last.iter_mut()) {
            if (0..3).any(|k| (b.state.position[k] - x[k]).abs() > 0.5 * l) {
                wraps += 1;
            }
            *x = b.state.position;
            assert!((0..3).all(|k| b.state.position[k] >= 0.0 && b.state.position[k] < l));
        }
    }
    let r1 = sim.row();
    eprintln!(
        "8 grains, {steps} steps: max contacts {contacts}, wraps {wraps}, steps touching through a face {across}, |ΔP|/Σm|v| {worst:.2e}, |Δtotal|/E_kin0 {ledger:.2e}, E_kin {e0:.3e} -> {:.3e}, dissipated {:.3e}",
        r1.kinetic_translational + r1.kinetic_rotational,
        r1.dissipated
    );
    assert!(
        contacts >= 1 && wraps >= 3 && across >= 10,
        "contacts {contacts}, wraps {wraps}, across {across}"
    );
    assert!(r1.dissipated > 0.02 * e0, "too few collisions to test");
    assert!(worst <= 1e-12, "momentum changed by {worst:e}");
    // a pair missed across a face would appear deep inside and jump the ledger
    assert!(ledger <= 1e-2, "ledger {ledger:e}");
}

fn tmp(name: &str) -> PathBuf {
    common::tmpdir(&format!("periodic-{name}"))
}

#[test]
fn restart_across_a_wrap_is_bit_identical() {
    let (l, gap, shift, mid) = crossing_pair();
    let touching: Vec<usize> = (0..mid.len()).filter(|&k| mid[k].contacts > 0).collect();
    // restart while the grains touch, before grain 2 wraps; the run ends well after
    let restart_at = (touching[0] as u64 + 1) / 10 * 10 + 10;
    let steps = mid.len() as u64 + 200;
    let bodies = pair(l, gap, shift);
    let text = pair_text(l, &bodies, true).replace("steps = 100000", &format!("steps = {steps}"));
    let d = tmp("restart");
    let sc = d.join("scene.toml");
    std::fs::write(&sc, &text).unwrap();
    let (full, half, cont) = (d.join("full"), d.join("half"), d.join("cont"));
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let at = restart_at.to_string();
    simulate_ok(&[&s(&sc), "--out", &s(&full)]);
    simulate_ok(&[
        &s(&sc),
        "--out",
        &s(&half),
        "--restart-every",
        &at,
        "--stop-at",
        &at,
    ]);
    simulate_ok(&[
        "--restart",
        &s(&half.join(format!("restart-{restart_at:09}.json"))),
        "--out",
        &s(&cont),
    ]);
    let read = |p: PathBuf| std::fs::read_to_string(p).unwrap();
    assert_eq!(read(full.join("final.csv")), read(cont.join("final.csv")));
    let (a, b) = (
        rows_from(&read(full.join("series.csv")), restart_at),
        rows_from(&read(cont.join("series.csv")), restart_at),
    );
    assert!(a.len() > 10);
    assert_eq!(a, b);
    // grain 2 was near x = L at the restart and ends near x = 0: final.csv holds the SH
    // origins of centroids in the box
    let (x_mid, x_end) = (
        Table::final_state(&half).column("x"),
        Table::final_state(&full).column("x"),
    );
    assert!(
        x_mid[1] > 0.5 * l && x_end[1] < 0.5 * l,
        "{x_mid:?} {x_end:?}"
    );
    for x in x_end {
        assert!(x > -0.5 * l && x < 1.5 * l, "{x}");
    }
}

fn scene_error(text: &str) -> String {
    match Scene::from_toml(text, "test.toml") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn inconsistent_periodic_scenes_are_clear_errors() {
    let one = [Body {
        grain: 1,
        position: [0.0025, 0.0025, 0.003],
        velocity: [0.0; 3],
        spin: [0.0; 3],
    }];
    let base = header(10, "law = \"hertz\"", "") + &particles(&one, 6, false);
    let dom = domain([0.0; 3], [0.005, 0.005, 0.01], [true, true, false]);
    let floor = "\n[[walls]]\nplane = { point = [0.0, 0.0, 0.0], normal = [0.0, 0.0, 1.0] }\nmaterial = \"sand\"\n";
    // a floor is fine with x and y periodic
    Scene::from_toml(&(base.clone() + floor + &dom), "t").unwrap();
    let e =
        scene_error(&(base.clone() + &floor.replace("0.0, 0.0, 1.0]", "0.1, 0.0, 1.0]") + &dom));
    assert!(
        e.contains("walls[0].plane.normal") && e.contains("periodic axis"),
        "{e}"
    );
    let drum = "\n[[walls]]\ncylinder = { point = [0.0, 0.0, 0.0], axis = [0.0, 1.0, 0.0], radius = 0.004, angular_velocity = 3.0 }\nmaterial = \"sand\"\n";
    let e = scene_error(&(base.clone() + drum + &dom));
    assert!(
        e.contains("walls[0].cylinder.axis") && e.contains("own axis"),
        "{e}"
    );
    // a drum periodic along its own axis is fine
    let ydom = domain(
        [-0.005, 0.0, -0.005],
        [0.005, 0.005, 0.005],
        [false, true, false],
    );
    Scene::from_toml(&(base.clone() + drum + &ydom), "t").unwrap();
    // an insertion region outside the box along a periodic axis
    let fp = "\n[[particles]]\nfingerprint = \"f.json\"\ncount = 4\nmaterial = \"sand\"\nregion = { box = [[0.0, 0.0, 0.0], [0.006, 0.005, 0.01]] }\n";
    let e = scene_error(&(base.clone() + fp + &dom));
    assert!(
        e.contains("particles[1].region") && e.contains("periodic axis x"),
        "{e}"
    );
    // tiled copies longer than the period
    let tiled =
        fp.replace("0.006", "0.0025") + "tile = [3, 1, 1]\ntile_period = [0.0025, 0.0, 0.0]\n";
    let e = scene_error(&(base.clone() + &tiled + &dom));
    assert!(e.contains("particles[1].tile_period"), "{e}");
    let tiled_ok =
        fp.replace("0.006", "0.0025") + "tile = [2, 1, 1]\ntile_period = [0.0025, 0.0, 0.0]\n";
    Scene::from_toml(&(base.clone() + &tiled_ok + &dom), "t").unwrap();
    // a box shorter than two bounding diameters along a periodic axis (at set-up)
    let r = outer_radius(1, 6);
    let small = domain([0.0; 3], [3.5 * r, 0.005, 0.01], [true, false, false]);
    let text = base.replace("0.0025, 0.0025", &format!("{:e}, 0.0025", 1.75 * r)) + &small;
    match sim_of(&text, &one, 6) {
        Ok(_) => panic!("a box of 3.5 r accepted"),
        Err(e) => {
            let e = e.to_string();
            assert!(
                e.contains("domain.box") && e.contains("two bounding diameters"),
                "{e}"
            );
        }
    }
}

#[test]
fn total_minus_wall_work_is_constant_in_a_rotating_drum() {
    // One grain dropped into a drum turning at 20 rad/s: it lands, slides and is dragged up by
    // friction; the drum's work is what the grain gains. On every step where the set of wall
    // contacts does not change, `total − wall_work` keeps its value (`total` alone does not);
    // the steps where the contact switches on or off are reported apart.
    let r = outer_radius(4, 8);
    let body = [Body {
        grain: 4,
        position: [0.0, 0.0, -1.5 * r],
        velocity: [0.2, 0.0, -0.1],
        spin: [0.0, 0.0, 0.0],
    }];
    let walls = "\n[[walls]]\ncylinder = { point = [0.0, 0.0, 0.0], axis = [0.0, 1.0, 0.0], radius = RADIUS, angular_velocity = 20.0 }\nmaterial = \"sand\"\n"
        .replace("RADIUS", &format!("{:e}", 4.0 * r));
    let text = header(1, "law = \"hertz\"", "gravity = [0.0, 0.0, -9.81]")
        .replace("steps = 1\n", "duration = 0.12\n")
        .replace("safety = 0.1", "safety = 0.05")
        .replace("youngs_modulus = 1.0e7", "youngs_modulus = 1.0e5")
        + &particles(&body, 8, false)
        + &walls;
    let mut sim = sim_of(&text, &body, 8).unwrap();
    let r0 = sim.row();
    let mut prev = r0;
    let mut steady_abs = 0.0f64;
    let (mut steady, mut steady_total, mut events, mut event_sum) = (0.0f64, 0.0f64, 0, 0.0f64);
    let (mut contact_steps, mut event_max) = (0, 0.0f64);
    for _ in 0..sim.settings.steps {
        sim.advance().unwrap();
        let row = sim.row();
        let d = (row.total - row.wall_work) - (prev.total - prev.wall_work);
        if row.contacts > 0 {
            contact_steps += 1;
        }
        if row.contacts == prev.contacts {
            steady += d;
            steady_abs += d.abs();
            steady_total += (row.total - prev.total).abs();
        } else {
            events += 1;
            event_sum += d;
            event_max = event_max.max(d.abs());
        }
        prev = row;
    }
    let r1 = sim.row();
    eprintln!(
        "drum: {} steps, {contact_steps} in contact, wall_work {:.4e} J, dissipated {:.4e} J; steps with the same patches: ΣΔ(total − wall_work) {steady:.3e} J (Σ|Δ| {steady_abs:.3e} J), Σ|Δtotal| {steady_total:.3e} J; {events} patch events, Σ Δ {event_sum:.3e} J, max |Δ| {event_max:.3e} J",
        sim.settings.steps, r1.wall_work, r1.dissipated
    );
    assert!(contact_steps > 500);
    assert!(r1.wall_work > 0.0 && r1.dissipated > 0.0);
    assert!(
        steady.abs() <= 1e-3 * r1.wall_work,
        "{steady:e} vs {:e}",
        r1.wall_work
    );
    assert!(steady_total >= 0.5 * r1.wall_work);
    // the steps where the contact switches on or off: the wall contact is one energy U(V) of
    // the overlap volume (session 9), so no patch appears or vanishes at depth (session 8,
    // per-maximum patches: 7.0e-10 J = 7.5e-4 of the drum's work on one step; now 1.4e-10 J)
    assert!(event_max <= 5e-4 * r1.wall_work, "{event_max:e}");
    // end to end: 7.4e-4 of the drum's work (session 8: 1.9e-3, a maximum vanishing at δ > 0)
    let end = (r1.total - r1.wall_work) - (r0.total - r0.wall_work);
    eprintln!("drum: end to end Δ(total − wall_work) {end:.3e} J");
    assert!(end.abs() <= 1e-3 * r1.wall_work, "{end:e}");
}
