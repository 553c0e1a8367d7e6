//! Real particles (NIST/VCCTL set in ../shared/data/sh/nist): reference volumes and areas,
//! Gauss–Bonnet, and nestedness of the hierarchy and abrasion chains at 10⁶ random
//! directions per particle. Heavy: run in release (CI runs `cargo test --release`).

use rayon::prelude::*;
use shtool::io::{CoeffFile, ReadOptions};
use shtool::math::LegendreTable;
use shtool::math::ShCoeffs;
use shtool::math::coeffs::tri_index;
use shtool::shape::abrasion::abrasion_scales;
use shtool::shape::certify::CertifyOptions;
use shtool::shape::truncations::DegreeEvaluator;
use shtool::shape::{MeasureOptions, Particle, hierarchy, measure};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// The suite's Gauss–Bonnet test takes every GB_STRIDE-th particle of each family.
const GB_STRIDE: usize = 4;
/// The suite's nestedness test takes every NEST_STRIDE-th ma165 particle.
const NEST_STRIDE: usize = 10;

fn nist() -> PathBuf {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/sh/nist");
    assert!(
        d.is_dir(),
        "missing test data: {} not found (the tests read the real data from ../shared/data beside the repository)",
        d.display()
    );
    d
}

fn geom(family: &str) -> Vec<Vec<String>> {
    let text =
        std::fs::read_to_string(nist().join(family).join(format!("{family}-geom.csv"))).unwrap();
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split(',').map(|s| s.trim().to_string()).collect())
        .collect()
}

fn load(family: &str, name: &str) -> Particle {
    let f = CoeffFile::read(&nist().join(family).join(name), ReadOptions::default()).unwrap();
    Particle::from_file(&f).unwrap()
}

#[test]
#[cfg_attr(debug_assertions, ignore = "heavy: run with --release")]
fn cement141_volume_and_area_match_geom_csv() {
    let rows = geom("cement141");
    assert_eq!(rows.len(), 150);
    let worst: Vec<(String, f64, f64)> = rows
        .par_iter()
        .map(|r| {
            let p = load("cement141", &r[0]);
            let nnn: usize = r[12].parse().unwrap();
            let m = measure(
                &p,
                Some(nnn),
                &MeasureOptions {
                    dimensions: false,
                    certify_radii: false,
                    ..Default::default()
                },
            )
            .unwrap();
            let v: f64 = r[7].parse().unwrap();
            let a: f64 = r[8].parse().unwrap();
            (
                r[0].clone(),
                ((m.volume - v) / v).abs(),
                ((m.area - a) / a).abs(),
            )
        })
        .collect();
    let mv = worst.iter().map(|w| w.1).fold(0.0, f64::max);
    let ma = worst.iter().map(|w| w.2).fold(0.0, f64::max);
    eprintln!("cement141: max rel volume error {mv:.3e}, max rel area error {ma:.3e}");
    for (n, ev, ea) in &worst {
        assert!(*ev <= 1e-6, "{n}: volume error {ev:e}");
        assert!(*ea <= 2e-4, "{n}: area error {ea:e}");
    }
}

/// Gauss–Bonnet (∫K dA by adaptive quadrature to 1e-6) for every `stride`-th particle of each
/// NIST family (all 730 with stride 1). The area and ∫H dA are not checked here, so their grid
/// refinement stops at its loosest tolerance; ∫K dA does not depend on that grid.
fn gauss_bonnet_holds(stride: usize) {
    let mut files = Vec::new();
    let mut total = 0;
    for fam in ["ma165", "cement141", "box", "ellipsoid"] {
        let rows = geom(fam);
        total += rows.len();
        for (i, r) in rows.into_iter().enumerate() {
            if i % stride == 0 {
                files.push((fam, r[0].clone()));
            }
        }
    }
    assert_eq!(total, 730);
    assert!(files.len() >= 730 / stride, "{} particles", files.len());
    let errs: Vec<(String, f64)> = files
        .par_iter()
        .map(|(fam, name)| {
            let p = load(fam, name);
            let m = measure(
                &p,
                None,
                &MeasureOptions {
                    area_rel_tol: 1e-2,
                    mean_curvature_rel_tol: 1e-2,
                    curvature_abs_tol: Some(1e-6),
                    dimensions: false,
                    certify_radii: false,
                    ..Default::default()
                },
            );
            match m {
                Ok(m) => (
                    name.clone(),
                    m.gauss_bonnet_error
                        .expect("computed with curvature_abs_tol"),
                ),
                Err(e) => {
                    // only an expansion that is not positive (not star-shaped) may be refused
                    let msg = e.to_string();
                    assert!(
                        msg.contains("not positive")
                            || msg.contains("positivity cannot be certified"),
                        "{name}: {msg}"
                    );
                    eprintln!("{name}: refused: {msg}");
                    (name.clone(), f64::NAN)
                }
            }
        })
        .collect();
    let refused: Vec<&String> = errs.iter().filter(|e| e.1.is_nan()).map(|e| &e.0).collect();
    let worst = errs
        .iter()
        .filter(|e| !e.1.is_nan())
        .map(|e| e.1)
        .fold(0.0, f64::max);
    eprintln!(
        "Gauss-Bonnet: worst |∫K dA/4π − 1| over {} star-shaped particles = {worst:.3e}; refused as not positive: {refused:?}",
        errs.len() - refused.len()
    );
    // the five thinnest degree-10 boxes ring below zero (Gibbs); every other expansion is valid
    assert!(
        refused.len() <= 5 && refused.iter().all(|n| n.starts_with("box-")),
        "{refused:?}"
    );
    for (n, e) in &errs {
        assert!(e.is_nan() || *e <= 1e-6, "{n}: Gauss-Bonnet error {e:e}");
    }
}

/// Every GB_STRIDE-th particle of each family in the suite.
#[test]
#[cfg_attr(debug_assertions, ignore = "heavy: run with --release")]
fn gauss_bonnet_holds_for_nist_particles() {
    gauss_bonnet_holds(GB_STRIDE);
}

/// All 730 particles (results in docs/shape-analysis.md).
#[test]
#[ignore = "the full set: run with --release -- --ignored"]
fn gauss_bonnet_holds_for_every_nist_particle() {
    gauss_bonnet_holds(1);
}

/// xorshift64*: reproducible uniform numbers in [0, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Prefix sums r_k (k = 0..=N) at `rings` random latitudes (cos θ uniform) × `per_ring`
/// random longitudes: rings·per_ring uniformly distributed random directions.
fn for_random_directions(
    c: &ShCoeffs,
    rings: usize,
    per_ring: usize,
    seed: u64,
    mut f: impl FnMut([f64; 3], &[f64]),
) {
    let n = c.degree();
    let rec = LegendreTable::new(n);
    let mut p = vec![0.0; (n + 1) * (n + 2) / 2];
    let mut rng = Rng(seed | 1);
    let (a, b) = (c.a_slice(), c.b_slice());
    let mut pref = vec![0.0; n + 1];
    let (mut cm, mut sm) = (vec![0.0; n + 1], vec![0.0; n + 1]);
    for _ in 0..rings {
        let z = 2.0 * rng.next() - 1.0;
        let s = (1.0 - z * z).max(0.0).sqrt();
        rec.compute_values(z, s, &mut p);
        for _ in 0..per_ring {
            let phi = 2.0 * PI * rng.next();
            let (s1, c1) = phi.sin_cos();
            let (mut cc, mut ss) = (1.0, 0.0);
            for m in 0..=n {
                cm[m] = cc;
                sm[m] = ss;
                let t = cc * c1 - ss * s1;
                ss = ss * c1 + cc * s1;
                cc = t;
            }
            let mut acc = 0.0;
            #[allow(clippy::needless_range_loop)]
            for nn in 0..=n {
                let base = tri_index(nn, 0);
                for m in 0..=nn {
                    let k = base + m;
                    acc += p[k] * (a[k] * cm[m] + b[k] * sm[m]);
                }
                pref[nn] = acc;
            }
            f([s * c1, s * s1, z], &pref);
        }
    }
}

/// Max of r_num/r_den on a small tangent-plane patch around y (two passes, finer the second).
fn polish(ev: &mut DegreeEvaluator, y: [f64; 3], num: usize, den: usize) -> f64 {
    let mut out = vec![0.0; ev.degree() + 1];
    let mut ratio = |d: [f64; 3], out: &mut Vec<f64>| {
        ev.eval_by_degree(d, out);
        let a: f64 = out[..=num].iter().sum();
        let b: f64 = out[..=den].iter().sum();
        a / b
    };
    let mut best = (ratio(y, &mut out), y);
    for h in [4e-4, 2e-5] {
        let c = best.1;
        let t1 = if c[2].abs() < 0.9 {
            [-c[1], c[0], 0.0]
        } else {
            [0.0, -c[2], c[1]]
        };
        let l = (t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]).sqrt();
        let t1 = [t1[0] / l, t1[1] / l, t1[2] / l];
        let t2 = [
            c[1] * t1[2] - c[2] * t1[1],
            c[2] * t1[0] - c[0] * t1[2],
            c[0] * t1[1] - c[1] * t1[0],
        ];
        for i in -10i32..=10 {
            for j in -10i32..=10 {
                let (u, v) = (i as f64 * h, j as f64 * h);
                let d = [
                    c[0] + u * t1[0] + v * t2[0],
                    c[1] + u * t1[1] + v * t2[1],
                    c[2] + u * t1[2] + v * t2[2],
                ];
                let r = ratio(d, &mut out);
                if r > best.0 {
                    best = (r, d);
                }
            }
        }
    }
    best.0
}

/// The hierarchy (levels 0, 8, 20, 30) and the abrasion chain of every `stride`-th ma165
/// particle (all 200 with stride 1): nested at 10⁶ random directions, and each certified ratio
/// bound at most 1e-4 above its densely sampled maximum.
fn ma165_nested_at_a_million_directions(stride: usize) {
    let rows = geom("ma165");
    assert_eq!(rows.len(), 200);
    let opts = CertifyOptions::default();
    let stats: Vec<(String, usize, f64, f64)> = rows
        .par_iter()
        .enumerate()
        .filter(|(idx, _)| idx % stride == 0)
        .map(|(idx, r)| {
            let p = load("ma165", &r[0]);
            let n = p.degree();
            assert_eq!(n, 30);
            let h = hierarchy(&p, &[0, 8, 20, 30], &opts).unwrap();
            let sc = abrasion_scales(&p, &opts).unwrap();
            let q: Vec<usize> = h.levels.iter().map(|l| l.degree).collect();
            let big_s: Vec<f64> = h.levels.iter().map(|l| l.scale).collect();
            let nl = q.len();
            // sampled maxima of each ratio, with the direction where they occur
            let mut hmax = vec![(f64::NEG_INFINITY, [0.0; 3]); nl - 1];
            let mut amax = vec![(f64::NEG_INFINITY, [0.0; 3]); n];
            let mut violations = 0usize;
            for_random_directions(p.coeffs(), 1000, 1000, 0x9E37_79B9 + idx as u64, |d, r| {
                for j in 0..nl - 1 {
                    let (lo, hi) = (big_s[j] * r[q[j]], big_s[j + 1] * r[q[j + 1]]);
                    if hi - lo > 1e-12 * lo.abs() {
                        violations += 1;
                    }
                    let g = r[q[j + 1]] / r[q[j]];
                    if g > hmax[j].0 {
                        hmax[j] = (g, d);
                    }
                }
                for k in 0..n {
                    let (lo, hi) = (sc.s[k] * r[k], sc.s[k + 1] * r[k + 1]);
                    if lo - hi > 1e-12 * hi.abs() {
                        violations += 1;
                    }
                    let g = r[k] / r[k + 1];
                    if g > amax[k].0 {
                        amax[k] = (g, d);
                    }
                }
            });
            // densely sampled maxima: random samples polished on fine patches
            let mut ev = p.evaluator();
            let mut worst_gap: f64 = 0.0;
            let mut worst_chain: f64 = 0.0;
            let mut s_sampled = 1.0;
            for j in (0..nl - 1).rev() {
                // dense patches around the best random sample and around the certified argmax
                let m = polish(&mut ev, hmax[j].1, q[j + 1], q[j])
                    .max(polish(
                        &mut ev,
                        h.levels[j].ratio_argmax.unwrap(),
                        q[j + 1],
                        q[j],
                    ))
                    .max(hmax[j].0);
                let v = h.levels[j].ratio_bound.unwrap();
                assert!(v >= m, "{}: certified v {v} below sampled max {m}", r[0]);
                worst_gap = worst_gap.max(v / m - 1.0);
                s_sampled *= m;
                worst_chain = worst_chain.max(big_s[j] / s_sampled - 1.0);
            }
            let mut s_samp = 1.0;
            for k in (0..n).rev() {
                let m = polish(&mut ev, amax[k].1, k, k + 1)
                    .max(polish(&mut ev, sc.argmax[k], k, k + 1))
                    .max(amax[k].0);
                let u = sc.u[k];
                assert!(
                    u >= m,
                    "{}: certified u_{k} {u} below sampled max {m}",
                    r[0]
                );
                worst_gap = worst_gap.max(u / m - 1.0);
                s_samp /= m;
                worst_chain = worst_chain.max(s_samp / sc.s[k] - 1.0);
            }
            (r[0].clone(), violations, worst_gap, worst_chain)
        })
        .collect();
    let tot: usize = stats.iter().map(|s| s.1).sum();
    let gap = stats.iter().map(|s| s.2).fold(0.0, f64::max);
    let chain = stats.iter().map(|s| s.3).fold(0.0, f64::max);
    eprintln!(
        "ma165: {} particles × 10^6 directions: {tot} violations; worst certified/sampled − 1: per ratio {gap:.3e}, S_K and s_K products {chain:.3e}",
        stats.len()
    );
    for (nme, v, g, c) in &stats {
        assert_eq!(*v, 0, "{nme}: {v} nestedness violations");
        assert!(*g <= 1e-4 && *c <= 1e-4, "{nme}: gap {g:e}, chain {c:e}");
    }
}

/// Every NEST_STRIDE-th ma165 particle in the suite.
#[test]
#[cfg_attr(debug_assertions, ignore = "heavy: run with --release")]
fn ma165_hierarchy_and_abrasion_are_nested_at_a_million_directions() {
    ma165_nested_at_a_million_directions(NEST_STRIDE);
}

/// All 200 ma165 particles (results in docs/shape-analysis.md).
#[test]
#[ignore = "the full set: run with --release -- --ignored"]
fn every_ma165_hierarchy_and_abrasion_is_nested_at_a_million_directions() {
    ma165_nested_at_a_million_directions(1);
}
