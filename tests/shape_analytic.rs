//! Sphere (exact) and the 1, 2, 5 ellipsoid (convergence to the analytic V and A as N grows).

use shtool::math::ShCoeffs;
use shtool::shape::abrasion::{AbrasionOptions, abrasion_curve};
use shtool::shape::analytic::{ellipsoid_area, ellipsoid_coeffs};
use shtool::shape::certify::CertifyOptions;
use shtool::shape::{MeasureOptions, Particle, hierarchy, measure};
use std::f64::consts::PI;

#[test]
fn elliptic_area_formula_is_right() {
    // sphere limit and a prolate spheroid closed form
    assert!((ellipsoid_area(1.0, 1.0 - 1e-9, 1.0 - 2e-9) - 4.0 * PI).abs() < 1e-6);
    let (a, c) = (3.0f64, 1.0f64);
    let e = (1.0 - c * c / (a * a)).sqrt();
    let prolate = 2.0 * PI * c * c * (1.0 + a / (c * e) * e.asin());
    assert!((ellipsoid_area(a, 1.0 + 1e-12, c) - prolate).abs() < 1e-8 * prolate);
}

#[test]
fn sphere_is_exact() {
    for &(r, deg) in &[(1.0, 0usize), (2.5, 6), (7.0, 30)] {
        let p = Particle::new(ShCoeffs::sphere(r, deg), [0.0; 3]).unwrap();
        let opts = MeasureOptions {
            curvature_abs_tol: Some(1e-9),
            ..Default::default()
        };
        let m = measure(&p, None, &opts).unwrap();
        let v = 4.0 / 3.0 * PI * r * r * r;
        let a = 4.0 * PI * r * r;
        assert!(((m.volume - v) / v).abs() < 1e-12, "V {} vs {v}", m.volume);
        assert!(((m.area - a) / a).abs() < 1e-12, "A {} vs {a}", m.area);
        let k = m.gauss_curvature_integral.unwrap();
        assert!(
            ((k - 4.0 * PI) / (4.0 * PI)).abs() < 1e-12,
            "K {k} r {r} deg {deg}"
        );
        assert!(((m.mean_curvature_integral - 4.0 * PI * r) / (4.0 * PI * r)).abs() < 1e-12);
        assert!(((m.equivalent_diameter - 2.0 * r) / r).abs() < 1e-12);
        assert!((m.sphericity - 1.0).abs() < 1e-12);
        assert!(((m.r_min - r) / r).abs() < 1e-9 && ((m.r_max - r) / r).abs() < 1e-9);
        for i in 0..3 {
            assert!((m.principal_moments[i] - 0.4 * v * r * r).abs() < 1e-11 * v * r * r);
            assert!(m.centroid[i].abs() < 1e-12 * r);
        }
        assert!(((m.length - 2.0 * r) / r).abs() < 2e-3, "L {}", m.length);
    }
}

#[test]
fn sphere_hierarchy_and_abrasion_are_trivial() {
    let p = Particle::new(ShCoeffs::sphere(2.0, 10), [0.0; 3]).unwrap();
    let h = hierarchy(&p, &[0, 4, 10], &CertifyOptions::default()).unwrap();
    for l in &h.levels {
        assert!((l.scale - 1.0).abs() < 1e-5, "{l:?}");
        assert!(l.scale >= 1.0);
    }
    let c = abrasion_curve(&p, Some(0.1), &AbrasionOptions::default()).unwrap();
    assert_eq!(c.rows.len(), 11);
    for r in &c.rows {
        assert!(r.scale <= 1.0 && r.scale > 1.0 - 1e-4);
    }
}

#[test]
fn ellipsoid_converges_to_analytic_values() {
    let (ax, ay, az) = (1.0, 2.0, 5.0);
    let v_exact = 4.0 / 3.0 * PI * ax * ay * az;
    let a_exact = ellipsoid_area(az, ay, ax);
    let mut last = (f64::INFINITY, f64::INFINITY);
    for n in [8usize, 16, 32, 64] {
        let p = Particle::new(ellipsoid_coeffs(n, ax, ay, az).unwrap(), [0.0; 3]).unwrap();
        let m = measure(
            &p,
            None,
            &MeasureOptions {
                dimensions: n == 64,
                curvature_abs_tol: (n == 64).then_some(1e-6),
                ..Default::default()
            },
        )
        .unwrap();
        let ev = ((m.volume - v_exact) / v_exact).abs();
        let ea = ((m.area - a_exact) / a_exact).abs();
        assert!(
            ev < last.0 && ea < last.1,
            "N={n}: errors must fall ({ev:e}, {ea:e}) vs {last:?}"
        );
        last = (ev, ea);
        if n == 64 {
            assert!(ev < 1e-6 && ea < 1e-6, "N=64: {ev:e} {ea:e}");
            // L, W, T of the ellipsoid are its axes
            assert!((m.length - 10.0).abs() < 1e-2, "{}", m.length);
            assert!((m.width - 4.0).abs() < 1e-2, "{}", m.width);
            assert!((m.thickness - 2.0).abs() < 1e-2, "{}", m.thickness);
            // inertia about the centroid: V/5 (b² + c²), …
            let want = [
                v_exact / 5.0 * (ay * ay + az * az),
                v_exact / 5.0 * (ax * ax + az * az),
                v_exact / 5.0 * (ax * ax + ay * ay),
            ];
            let mut w = want;
            w.sort_by(f64::total_cmp);
            for i in 0..3 {
                assert!(
                    ((m.principal_moments[i] - w[i]) / w[i]).abs() < 1e-5,
                    "{:?} {w:?}",
                    m.principal_moments
                );
            }
            assert!((m.gauss_curvature_integral.unwrap() - 4.0 * PI).abs() < 1e-6);
        }
    }
}

#[test]
fn particle_inside_outside_and_normal() {
    let p = Particle::new(
        ellipsoid_coeffs(32, 1.0, 2.0, 5.0).unwrap(),
        [1.0, -2.0, 0.5],
    )
    .unwrap();
    assert!(p.contains([1.0, -2.0, 0.5 + 4.9]));
    assert!(!p.contains([1.0, -2.0, 0.5 + 5.1]));
    assert!(p.contains([1.0 + 0.9, -2.0, 0.5]));
    assert!(!p.contains([1.0 + 1.1, -2.0, 0.5]));
    // normal of the ellipsoid at direction d: ∝ (x/a², y/b², z/c²)
    let (t, ph) = (0.8f64, 0.6f64);
    let n = p.normal(t, ph);
    let r = p.radius(t, ph);
    let x = [r * t.sin() * ph.cos(), r * t.sin() * ph.sin(), r * t.cos()];
    let g = [x[0], x[1] / 4.0, x[2] / 25.0];
    let gl = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    for i in 0..3 {
        assert!((n[i] - g[i] / gl).abs() < 1e-3, "{n:?} vs {g:?}");
    }
    // at the pole too
    let np = p.normal(0.0, 0.0);
    assert!((np[2] - 1.0).abs() < 1e-6, "{np:?}");
}
