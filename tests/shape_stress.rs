//! Numerical stress of the shape layer: high degree, a thin needle, a narrow spike and a radius
//! that comes within 1e-3 of zero. Every certified bound is checked against dense independent
//! sampling (the scalar `math::eval::PointEvaluator`, not the branch-and-bound kernels), every
//! measure against a closed form or a conservation law (Gauss–Bonnet).

use shtool::math::ShCoeffs;
use shtool::math::eval::PointEvaluator;
use shtool::shape::abrasion::{AbrasionOptions, abrasion_curve};
use shtool::shape::analytic::{ellipsoid_area, ellipsoid_coeffs, ellipsoid_volume, expand};
use shtool::shape::certify::CertifyOptions;
use shtool::shape::{MeasureOptions, Measures, Particle, hierarchy, measure};
use std::f64::consts::PI;

/// The ellipsoid at degree `n` and its measures, ∫K dA by adaptive quadrature (to 1e-6).
fn measured_ellipsoid(n: usize, ax: f64, ay: f64, az: f64) -> (Particle, Measures) {
    let p = Particle::new(ellipsoid_coeffs(n, ax, ay, az).unwrap(), [0.0; 3]).unwrap();
    let opts = MeasureOptions {
        curvature_abs_tol: Some(1e-6),
        ..Default::default()
    };
    let m = measure(&p, None, &opts).unwrap();
    (p, m)
}

/// Deterministic directions: `n` uniform on the sphere, plus `n` within `cap` radians of `pole`.
fn directions(n: usize, pole: [f64; 3], cap: f64) -> Vec<[f64; 3]> {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut uniform = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut out = Vec::with_capacity(2 * n);
    for _ in 0..n {
        let z = 2.0 * uniform() - 1.0;
        let ph = 2.0 * PI * uniform();
        let s = (1.0 - z * z).sqrt();
        out.push([s * ph.cos(), s * ph.sin(), z]);
    }
    // a frame around the pole
    let e = if pole[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let u = normalize(cross(pole, e));
    let v = cross(pole, u);
    for _ in 0..n {
        let t = cap * uniform().sqrt();
        let ph = 2.0 * PI * uniform();
        let (st, ct) = t.sin_cos();
        let d = [0, 1, 2].map(|i| ct * pole[i] + st * (ph.cos() * u[i] + ph.sin() * v[i]));
        out.push(d);
    }
    out
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Local maximum of `f` on the sphere near `d` by pattern search in the tangent plane (steps
/// halved down to 1e-10 rad): an independent reference for a certified maximum.
fn refine_max(f: impl Fn([f64; 3]) -> f64, mut d: [f64; 3]) -> f64 {
    let mut best = f(d);
    let mut step = 0.01;
    while step > 1e-10 {
        let e = if d[0].abs() < 0.9 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        let u = normalize(cross(d, e));
        let v = cross(d, u);
        let mut moved = false;
        for (a, b) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
            let q = normalize([0, 1, 2].map(|i| d[i] + step * (a * u[i] + b * v[i])));
            let fq = f(q);
            if fq > best {
                best = fq;
                d = q;
                moved = true;
                break;
            }
        }
        if !moved {
            step *= 0.5;
        }
    }
    best
}

fn normalize(a: [f64; 3]) -> [f64; 3] {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    [a[0] / n, a[1] / n, a[2] / n]
}

/// Checks a hierarchy of `p` at `dirs`: S_j r_{q_j} ≥ S_{j+1} r_{q_{j+1}} everywhere (beyond
/// 1e-12 relative); the attained ratio reproduced by the scalar evaluator at its direction, the
/// certified bound within the default tolerance 2e-6 of it and above every sample and of the
/// local maximum refined from the best sample (both within 2e-6 of the bound); the bound within
/// `tight` of the largest sampled ratio. Returns the worst relative gap bound/sampled − 1.
fn check_hierarchy(p: &Particle, levels: &[usize], dirs: &[[f64; 3]], tight: f64) -> f64 {
    let h = hierarchy(p, levels, &CertifyOptions::default()).unwrap();
    let evs: Vec<PointEvaluator> = h
        .levels
        .iter()
        .map(|l| PointEvaluator::new(&p.coeffs().truncated(l.degree).unwrap()))
        .collect();
    let mut worst_gap: f64 = 0.0;
    for j in 0..h.levels.len() - 1 {
        let (lo, hi) = (&h.levels[j], &h.levels[j + 1]);
        let bound = lo.ratio_bound.unwrap();
        let (mut sampled, mut best): (f64, [f64; 3]) = (0.0, dirs[0]);
        for &d in dirs {
            let (r_lo, r_hi) = (evs[j].eval_dir(d), evs[j + 1].eval_dir(d));
            assert!(r_lo > 0.0 && r_hi > 0.0, "level not positive at {d:?}");
            if r_hi / r_lo > sampled {
                sampled = r_hi / r_lo;
                best = d;
            }
            let (outer, inner) = (lo.scale * r_lo, hi.scale * r_hi);
            assert!(
                outer >= inner * (1.0 - 1e-12),
                "level {} does not bound level {} at {d:?}: {outer} < {inner}",
                lo.degree,
                hi.degree
            );
        }
        assert!(
            bound >= sampled,
            "bound {bound} below a sampled ratio {sampled}"
        );
        let attained = lo.ratio_attained.unwrap();
        let at = lo.ratio_argmax.unwrap();
        let again = evs[j + 1].eval_dir(at) / evs[j].eval_dir(at);
        assert!(
            (again / attained - 1.0).abs() < 1e-12,
            "attained ratio {attained} not reproduced at its direction: {again}"
        );
        assert!(
            attained <= bound && bound / attained - 1.0 <= 2e-6 * (1.0 + 1e-9),
            "certified gap {:e} above the tolerance 2e-6",
            bound / attained - 1.0
        );
        let refined =
            refine_max(|d| evs[j + 1].eval_dir(d) / evs[j].eval_dir(d), best).max(attained);
        assert!(
            refined <= bound * (1.0 + 1e-12) && bound / refined - 1.0 <= 2e-6 * (1.0 + 1e-9),
            "levels {}→{}: bound {bound}, refined local maximum {refined}",
            lo.degree,
            hi.degree
        );
        let gap = bound / sampled - 1.0;
        assert!(
            gap <= tight,
            "levels {}→{}: gap {gap:e}",
            lo.degree,
            hi.degree
        );
        worst_gap = worst_gap.max(gap);
    }
    worst_gap
}

#[test]
fn high_degree_ellipsoid_measures_hierarchy_and_abrasion() {
    let (ax, ay, az) = (1.0, 2.0, 5.0);
    let n = 80;
    let (p, m) = measured_ellipsoid(n, ax, ay, az);
    let ev = (m.volume / ellipsoid_volume(ax, ay, az) - 1.0).abs();
    let ea = (m.area / ellipsoid_area(az, ay, ax) - 1.0).abs();
    eprintln!("N = {n}: volume error {ev:e}, area error {ea:e}");
    // truncation error of the expansion at N = 80: 3e-16 and 3e-10 when written
    assert!(ev < 1e-12 && ea < 1e-8, "V {ev:e} A {ea:e}");
    assert!((m.gauss_curvature_integral.unwrap() / (4.0 * PI) - 1.0).abs() < 1e-6);

    let dirs = directions(100_000, [0.0, 0.0, 1.0], 0.3);
    let gap = check_hierarchy(&p, &[0, 20, 50, 80], &dirs, 1e-4);
    eprintln!("N = {n}: hierarchy worst gap {gap:e}");

    let curve = abrasion_curve(&p, None, &AbrasionOptions::default()).unwrap();
    assert_eq!(curve.rows.len(), n + 1);
    for w in curve.rows.windows(2) {
        // K descends: every abraded shape is inside the previous one
        assert!(w[1].volume <= w[0].volume * (1.0 + 1e-12), "{:?}", w[1]);
        assert!(w[1].mass_fraction <= w[0].mass_fraction * (1.0 + 1e-12));
    }
}

#[test]
fn thin_needle_measures_and_gauss_bonnet() {
    // prolate 1 : 1 : 8, whose expansion converges slowly
    let (ax, ay, az) = (0.25, 0.25, 2.0);
    let mut last = f64::INFINITY;
    for n in [24usize, 48] {
        let (_, m) = measured_ellipsoid(n, ax, ay, az);
        let ev = (m.volume / ellipsoid_volume(ax, ay, az) - 1.0).abs();
        let gb = (m.gauss_curvature_integral.unwrap() / (4.0 * PI) - 1.0).abs();
        eprintln!("needle N = {n}: volume error {ev:e}, Gauss–Bonnet {gb:e}");
        assert!(gb < 1e-6, "Gauss–Bonnet {gb:e} at N = {n}");
        assert!(ev < last, "volume error does not fall with N");
        last = ev;
        assert!(m.r_min > 0.0 && m.r_max > m.r_min);
        assert!((m.r_max / az - 1.0).abs() < 0.05 && (m.r_min / ax - 1.0).abs() < 0.2);
    }
}

#[test]
fn narrow_spike_is_bounded_at_its_tip() {
    // unit sphere with a bump of height 0.6 and width 0.15 rad around `tip`
    let tip = normalize([0.3, -0.5, 0.8]);
    let r = |t: f64, p: f64| {
        let (s, c) = t.sin_cos();
        let d = [s * p.cos(), s * p.sin(), c];
        let cosang = (d[0] * tip[0] + d[1] * tip[1] + d[2] * tip[2]).clamp(-1.0, 1.0);
        1.0 + 0.6 * (-(cosang.acos() / 0.15).powi(2)).exp()
    };
    let p = Particle::new(expand(40, r).unwrap(), [0.0; 3]).unwrap();
    let dirs = directions(100_000, tip, 0.4);
    let gap = check_hierarchy(&p, &[0, 10, 20, 40], &dirs, 1e-4);
    eprintln!("spike: hierarchy worst gap {gap:e}");
    let m = measure(&p, None, &MeasureOptions::default()).unwrap();
    let ev = PointEvaluator::new(p.coeffs());
    let best = dirs
        .iter()
        .copied()
        .max_by(|&a, &b| ev.eval_dir(a).total_cmp(&ev.eval_dir(b)))
        .unwrap();
    let sampled_max = ev.eval_dir(best);
    let refined = refine_max(|d| ev.eval_dir(d), best);
    eprintln!(
        "spike: r_max {} vs refined local maximum {refined} (largest sample {sampled_max})",
        m.r_max
    );
    // the reported r_max is the attained value of a bound certified to 1e-7: within 1e-7 of
    // the true maximum, which the refined local maximum approaches from below
    assert!(
        m.r_max >= sampled_max * (1.0 - 1e-12),
        "{} < {sampled_max}",
        m.r_max
    );
    assert!(
        (m.r_max / refined - 1.0).abs() <= 1e-7,
        "r_max {} vs refined maximum {refined}",
        m.r_max
    );
}

#[test]
fn radius_close_to_zero_is_certified_or_refused_clearly() {
    // r = 1 − (1 − ε) cos θ: exactly degree 1, r_min = ε at the north pole
    for eps in [1e-1, 1e-2, 1e-3] {
        let mut c = ShCoeffs::zeros(1);
        let y00 = (1.0 / (4.0 * PI)).sqrt();
        let y10 = (3.0 / (4.0 * PI)).sqrt();
        c.set(0, 0, 1.0 / y00).unwrap();
        c.set(1, 0, -(1.0 - eps) / y10).unwrap();
        let p = Particle::new(c, [0.0; 3]).unwrap();
        // every ε here is within reach of the certifier: a refusal is a failure
        let m = measure(&p, None, &MeasureOptions::default())
            .unwrap_or_else(|e| panic!("eps {eps:e}: refused: {e}"));
        eprintln!("eps {eps:e}: r_min {:e}, r_max {}", m.r_min, m.r_max);
        assert!(
            (m.r_min / eps - 1.0).abs() < 1e-7,
            "r_min {} vs {eps}",
            m.r_min
        );
        assert!((m.r_max / (2.0 - eps) - 1.0).abs() < 1e-7);
        // hierarchy 0 → 1: max r_1 / r_0 = 2 − ε at the south pole
        let h = hierarchy(&p, &[0, 1], &CertifyOptions::default()).unwrap();
        let b = h.levels[0].ratio_bound.unwrap();
        assert!(
            b >= 2.0 - eps && b <= (2.0 - eps) * (1.0 + 2e-6),
            "bound {b}: above the certification tolerance 2e-6"
        );
    }
}
