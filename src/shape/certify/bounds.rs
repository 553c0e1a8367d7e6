//! The bounds a cell is tested with: truncations and their derivatives at the cell centres,
//! the Bernstein bounds of the second and third derivatives along great circles, and the
//! positivity test.

use super::*;

/// One lane of a batch whose per-degree output was summed in place over degrees
/// ([`cumulate`]): r_k and its gradient and covariant Hessian for every truncation k.
#[derive(Clone, Copy)]
pub(super) struct Lane<'a> {
    pub(super) b: &'a [DegreeLanes],
    pub(super) k: usize,
}

impl Lane<'_> {
    pub(super) fn v(&self, i: usize) -> f64 {
        self.b[i].v[self.k]
    }
    pub(super) fn t(&self, i: usize) -> f64 {
        self.b[i].gt[self.k]
    }
    pub(super) fn p(&self, i: usize) -> f64 {
        self.b[i].gp[self.k]
    }
    pub(super) fn htt(&self, i: usize) -> f64 {
        self.b[i].htt[self.k]
    }
    pub(super) fn htp(&self, i: usize) -> f64 {
        self.b[i].htp[self.k]
    }
    pub(super) fn hpp(&self, i: usize) -> f64 {
        self.b[i].hpp[self.k]
    }
}

/// Per-degree contributions → truncations: out[k] ← Σ_{n ≤ k} out[n], all lanes at once.
pub(super) fn cumulate(out: &mut [DegreeLanes], hessian: bool) {
    for n in 1..out.len() {
        let (done, rest) = out.split_at_mut(n);
        let (p, o) = (&done[n - 1], &mut rest[0]);
        for k in 0..LANES {
            o.v[k] += p.v[k];
            o.gt[k] += p.gt[k];
            o.gp[k] += p.gp[k];
            if hessian {
                o.htt[k] += p.htt[k];
                o.htp[k] += p.htp[k];
                o.hpp[k] += p.hpp[k];
            }
        }
    }
}

/// [`ByDegreeEvaluator::eval`] followed by [`cumulate`]: truncations r_k (and their derivatives)
/// for k ≤ `kmax` at up to [`LANES`] directions; returns the per-lane Hessian validity (false
/// within [`HESSIAN_POLE_GUARD`] of a pole).
pub(super) fn eval_truncations(
    ev: &ByDegreeEvaluator,
    dirs: &[[f64; 3]],
    kmax: usize,
    what: Derivatives,
    buf: &mut [DegreeLanes],
) -> [bool; LANES] {
    let valid = ev.eval(dirs, kmax, what, HESSIAN_POLE_GUARD, buf);
    cumulate(&mut buf[..=kmax], what == Derivatives::Hessian);
    valid
}

/// Σ_n n² |α_n| sup_n for h = r_num − v r_den.
pub(super) fn second_bound(sup: &[f64], pair: RatioPair, v: f64) -> f64 {
    let top = pair.num.max(pair.den);
    (1..=top)
        .map(|n| {
            let a = (if n <= pair.num { 1.0 } else { 0.0 })
                - v * (if n <= pair.den { 1.0 } else { 0.0 });
            (n * n) as f64 * a.abs() * sup[n]
        })
        .sum()
}

/// Σ_n n³ |α_n| sup_n: Bernstein bound of the third derivative along great circles.
pub(super) fn third_bound(sup: &[f64], pair: RatioPair, v: f64) -> f64 {
    let top = pair.num.max(pair.den);
    (1..=top)
        .map(|n| {
            let a = (if n <= pair.num { 1.0 } else { 0.0 })
                - v * (if n <= pair.den { 1.0 } else { 0.0 });
            (n * n * n) as f64 * a.abs() * sup[n]
        })
        .sum()
}

/// max over t ∈ [0, δ] of g t + ½ λ t² + (c3/6) t³ (g, c3 ≥ 0).
pub(super) fn cubic_max(g: f64, lam: f64, c3: f64, delta: f64) -> f64 {
    let phi = |t: f64| t * (g + t * (0.5 * lam + t * c3 / 6.0));
    let mut best = phi(delta).max(0.0);
    // φ'(t) = g + λ t + (c3/2) t²
    let (a, b, c) = (0.5 * c3, lam, g);
    if a > 0.0 {
        let disc = b * b - 4.0 * a * c;
        if disc >= 0.0 {
            let sq = disc.sqrt();
            for t in [(-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)] {
                if t > 0.0 && t < delta {
                    best = best.max(phi(t));
                }
            }
        }
    } else if b < 0.0 {
        let t = -c / b;
        if t > 0.0 && t < delta {
            best = best.max(phi(t));
        }
    }
    best
}

/// Bernstein bounds of the second and third derivatives of r_k along great circles, for the
/// positivity test of a cell.
pub(super) struct PositivityBounds {
    pub(super) second: f64,
    pub(super) third: f64,
}

impl PositivityBounds {
    pub(super) fn new(sup: &[f64], k: usize) -> Self {
        PositivityBounds {
            second: (1..=k).map(|n| (n * n) as f64 * sup[n]).sum(),
            third: (1..=k).map(|n| (n * n * n) as f64 * sup[n]).sum(),
        }
    }

    /// r(x) ≥ r(y) − δ|∇r| − ½δ²·second, or with the Hessian at y (smallest eigenvalue λ):
    /// r(x) ≥ r(y) − max_t (|∇r| t − ½λ t² + third·t³/6), t ≤ δ. The cell passes when that
    /// lower bound exceeds r(y)/2; returns the bound then.
    pub(super) fn test(&self, pre: &Lane, k: usize, delta: f64, hessian: bool) -> Option<f64> {
        let r = pre.v(k);
        let gn = (pre.t(k) * pre.t(k) + pre.p(k) * pre.p(k)).sqrt();
        let mut lb = r - delta * gn - 0.5 * delta * delta * self.second;
        if hessian {
            let (a, b, c) = (pre.htt(k), pre.htp(k), pre.hpp(k));
            let lam_min = 0.5 * (a + c) - (0.25 * (a - c) * (a - c) + b * b).sqrt();
            lb = lb.max(r - cubic_max(gn, -lam_min, self.third, delta));
        }
        (r > 0.0 && lb > 0.5 * r).then_some(lb)
    }

    /// [`Self::test`] for the cell at (centre `y`, radius δ, Hessian valid): `Some(bound)` if
    /// it passes, `None` to split it, an error where r_k ≤ 0 at the centre or the cell is
    /// already below `min_delta`.
    pub(super) fn check(
        &self,
        pre: &Lane,
        k: usize,
        (y, delta, hessian): ([f64; 3], f64, bool),
        min_delta: f64,
    ) -> Result<Option<f64>, ShapeError> {
        let r = pre.v(k);
        if r <= 0.0 {
            return Err(not_positive(y, k, r));
        }
        match self.test(pre, k, delta, hessian) {
            Some(lb) => Ok(Some(lb)),
            None if delta < min_delta => Err(ShapeError::NotCertified(format!(
                "r_{k} comes within {r:e} of zero; positivity cannot be certified"
            ))),
            None => Ok(None),
        }
    }

    /// The cheap test only (value and gradient at the centre).
    pub(super) fn passes_without_hessian(&self, pre: &Lane, k: usize, delta: f64) -> bool {
        let r = pre.v(k);
        let gn = (pre.t(k) * pre.t(k) + pre.p(k) * pre.p(k)).sqrt();
        r - delta * gn - 0.5 * delta * delta * self.second > 0.5 * r
    }
}
