//! One dense step of the settled bed (`examples/dem/throughput-settled.toml`): the grains of
//! the 1000-grain bed whose SH origins lie in the column x, y ∈ [8, 24] mm (about 160 grains,
//! every interior grain in contact with its neighbours), degree 10, contact geometry at degree
//! 4, floor wall, 2 threads. Criterion times `Simulation::advance` (wall time of one step,
//! detection caches warm after the warm-up); docs/simulation.md has the CPU-time figures of the
//! whole bed.
//!
//! `cargo bench --bench dense_step`

use criterion::{Criterion, criterion_group, criterion_main};
use shtool::dem::pipeline::scene::Scene;
use shtool::dem::pipeline::setup::{Loaded, build, parse_final_csv};
use shtool::shape::Particle;
use shtool::stats::fingerprint::Fingerprint;
use shtool::stats::sample::{SampleOptions, Source, sample};
use std::path::PathBuf;
use std::time::Duration;

const SCENE: &str = r#"
[simulation]
dt = 7.949303941964213e-5
steps = 1000
output_every = 1000
frame_every = 0
seed = 1
threads = 2
gravity = [0.0, 0.0, -9.81]
allow_initial_overlap = true

[contact]
law = "hertz"
levels = [0, 4, 10]

[[material]]
name = "sand"
density = 2650.0
youngs_modulus = 1.0e5
poisson = 0.25
restitution = 0.5
friction = 0.5

[[particles]]
fingerprint = "ma165-fingerprint.json"
count = COUNT
degree = 10
size_scale = 1.0e-4
material = "sand"
poses = "final.csv"

[[walls]]
plane = { point = [0.0, 0.0, 0.0], normal = [0.0, 0.0, 1.0] }
material = "sand"

[domain]
box = [[0.0, 0.0, 0.0], [0.08, 0.08, 0.08]]

[fidelity]
default = 4
every = 100
"#;

fn bench(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let fp_text = std::fs::read_to_string(root.join("data/ma165-fingerprint.json")).unwrap();
    let fp = Fingerprint::from_json(&fp_text).unwrap();
    let rows_text =
        std::fs::read_to_string(root.join("examples/dem/settle-final/final.csv")).unwrap();
    let rows = parse_final_csv(&rows_text).unwrap();
    // the bed's draws: the scene's fingerprint, seed 1 + entry 0, 1000 draws, randomly turned
    // (the scene default)
    let opts = SampleOptions {
        count: rows.len(),
        seed: 1,
        random_orientation: true,
        max_attempts: 1000,
        threads: 2,
    };
    let (drawn, _) = sample(&Source::Fingerprint(&fp), &opts).unwrap();
    let inside = |p: &[f64; 3]| (0.008..=0.024).contains(&p[0]) && (0.008..=0.024).contains(&p[1]);
    let (mut ps, mut poses) = (vec![], vec![]);
    for (d, r) in drawn.into_iter().zip(rows) {
        if inside(&r.position) {
            ps.push(Particle::new(d.coeffs, [0.0; 3]).unwrap());
            poses.push(r);
        }
    }
    let text = SCENE.replace("COUNT", &ps.len().to_string());
    let scene = Scene::from_toml(&text, "dense_step").unwrap();
    let n = ps.len();
    let (mut sim, _) = build(&scene, vec![Loaded::Posed(ps, poses)]).unwrap();
    let mut g = c.benchmark_group("dense_step");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(2))
        .measurement_time(Duration::from_secs(8));
    g.bench_function(format!("settled_bed_{n}_grains_degree_10"), |b| {
        b.iter(|| sim.advance().unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
