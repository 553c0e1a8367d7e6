//! The onset of the wall's power law U = k V^m (Hertz through δ_eq: m = 5/4; the volume law):
//! with V ≈ A d on a flat face, U''(V) A² ∝ d^{m−2} is unbounded at first touch for m < 2.
//! Below an onset volume V₀ the energy continues as the quartic U₀ (a s² + b s³ + c s⁴),
//! s = V/V₀, U₀ = k V₀^m, that meets k V^m with U, U', U'' at V₀ and has U(0) = U'(0) = 0:
//! a C² potential of V whose U'' is at most max(2a, m(m − 1)) U₀/V₀² (docs/contact.md,
//! "Walls: the onset").

/// The quartic's coefficients (a, b, c) for exponent m: a + b + c = 1, 2a + 3b + 4c = m,
/// 2a + 6b + 12c = m(m − 1), i.e. c = (m − 2)(m − 3)/2, b = (m − 2)(4 − m), a = 1 − b − c
/// (m = 5/4: 77/32, −33/16, 21/32; m = 2: U = k V² itself).
pub fn onset_coefficients(m: f64) -> (f64, f64, f64) {
    let c = 0.5 * (m - 2.0) * (m - 3.0);
    let b = (m - 2.0) * (4.0 - m);
    (1.0 - b - c, b, c)
}

/// The onset volume V₀ where k V₀^m = `energy` (0 for no onset).
pub fn onset_volume(k: f64, m: f64, energy: f64) -> f64 {
    if energy > 0.0 && k > 0.0 && m < 2.0 {
        (energy / k).powf(1.0 / m)
    } else {
        0.0
    }
}

/// (U, U', U'') at V ≥ 0 of k V^m continued below `v0` by the quartic (none if `v0` ≤ 0).
/// U' > 0 on (0, V₀] for 1 ≤ m ≤ 2 (the quartic's U'/s is convex with its minimum m U₀/V₀
/// at s = 1), so the force stays repulsive.
pub fn power_law(k: f64, m: f64, v: f64, v0: f64) -> (f64, f64, f64) {
    let v = v.max(0.0);
    if v >= v0 || v0 <= 0.0 {
        let d2 = if m != 1.0 && v > 0.0 {
            k * m * (m - 1.0) * v.powf(m - 2.0)
        } else {
            0.0
        };
        return (k * v.powf(m), k * m * v.powf(m - 1.0), d2);
    }
    let (a, b, c) = onset_coefficients(m);
    let u0 = k * v0.powf(m);
    let s = v / v0;
    (
        u0 * s * s * (a + s * (b + s * c)),
        u0 / v0 * s * (2.0 * a + s * (3.0 * b + s * 4.0 * c)),
        u0 / (v0 * v0) * (2.0 * a + s * (6.0 * b + s * 12.0 * c)),
    )
}

/// The largest U'' of [`power_law`] below V₀, max(2a, m(m − 1)) k V₀^{m−2}: a face of area A
/// landing flat has at most this times A² (plus U' ∂A/∂d) as its normal stiffness there.
pub fn onset_max_curvature(k: f64, m: f64, v0: f64) -> f64 {
    let (a, _, _) = onset_coefficients(m);
    (2.0 * a).max(m * (m - 1.0)) * k * v0.powf(m - 2.0)
}
