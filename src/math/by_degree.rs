//! Per-degree evaluation: for a batch of directions, r_n(θ, φ) = Σ_m P̄_n^m(cos θ)(a cos mφ +
//! b sin mφ) for **each degree n separately**, with its surface gradient and, optionally, its
//! covariant Hessian — what certified bounds on truncations (r_k = Σ_{n ≤ k} r_n) and
//! areas of every truncation at once need.
//!
//! Conventions: real orthonormal basis (docs/conventions.md); gradients in the orthonormal
//! frame (θ̂, φ̂): `gt` = ∂r_n/∂θ, `gp` = (1/sin θ) ∂r_n/∂φ; the Hessian is the covariant one
//! in the same frame (`htt`, `htp`, `hpp`), so the second derivative along a great circle of
//! unit tangent (cos β) θ̂ + (sin β) φ̂ is cos²β htt + 2 cos β sin β htp + sin²β hpp.
//!
//! [`ByDegreeEvaluator::new`] packs the recurrence coefficients with the expansion once; a call
//! runs [`LANES`] directions at a time through the recurrences (run-time ISA dispatch,
//! vectorised over the lanes) and allocates nothing. For m ≥ 1 the recurrences run on
//! Q_n^m = P̄_n^m / sin θ, so gradients are finite at the poles; dP̄_n^0/dθ comes from the m = 1
//! column (−sqrt(n(n+1)/2) P̄_n^1). Values of P̄ below 1e-290 are flushed to zero, which cannot
//! change a result for degrees ≤ [`super::eval::FAST_PATH_MAX_DEGREE`] (see `math::eval`).

// Lane loops index several fixed-size arrays at once; that is what the vectoriser wants.
#![allow(clippy::needless_range_loop)]

use super::coeffs::ShCoeffs;
use super::legendre::{P00, alpha, beta, deriv_e, sectoral_factor, sectoral_step_lanes};
use super::simd::MulAdd;

/// Directions per batch.
pub const LANES: usize = 8;

/// One degree's contribution at [`LANES`] directions (lane k = direction k of the batch).
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
pub struct DegreeLanes {
    /// r_n.
    pub v: [f64; LANES],
    /// ∂r_n/∂θ.
    pub gt: [f64; LANES],
    /// (1/sin θ) ∂r_n/∂φ.
    pub gp: [f64; LANES],
    /// Covariant Hessian in (θ̂, φ̂) (zero unless asked for).
    pub htt: [f64; LANES],
    /// Covariant Hessian, mixed component (θ̂, φ̂).
    pub htp: [f64; LANES],
    /// Covariant Hessian, (φ̂, φ̂) component.
    pub hpp: [f64; LANES],
}

/// What [`ByDegreeEvaluator::eval`] computes besides the values r_n.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Derivatives {
    /// r_n only (gradient and Hessian fields left zero).
    ValueOnly,
    /// r_n and its gradient.
    Gradient,
    /// r_n, gradient and covariant Hessian.
    Hessian,
}

/// Lane geometry of one batch.
#[derive(Debug, Clone, Copy)]
struct LaneTrig {
    c: [f64; LANES],
    s: [f64; LANES],
    cp: [f64; LANES],
    sp: [f64; LANES],
    /// cot θ, 1/sin θ where the Hessian is defined, else 0.
    cot: [f64; LANES],
    inv_s: [f64; LANES],
}

/// One (n, m) term of the packed stream (m-major, n ascending within an order).
#[derive(Debug, Clone, Copy, Default)]
#[repr(C)]
struct Term {
    al: f64,
    be: f64,
    e: f64,
    a: f64,
    b: f64,
    /// m a, m b.
    ma: f64,
    mb: f64,
    /// m = 1 stream only: −a_n^0 sqrt(n(n+1)/2), the zonal derivative factor.
    zonal: f64,
}

/// Evaluates every degree of one expansion separately at batches of directions.
#[derive(Debug, Clone)]
pub struct ByDegreeEvaluator {
    degree: usize,
    terms: Vec<Term>,
    /// Start of order m's stream; `offsets[m + 1] − offsets[m] = degree − m + 1`.
    offsets: Vec<usize>,
    /// sectoral_factor(m): Q_m^m = sectoral_factor(m) sin θ Q_{m−1}^{m−1}.
    sectoral: Vec<f64>,
}

impl ByDegreeEvaluator {
    /// Packs the expansion `c` (any degree; flushing makes degrees above
    /// [`super::eval::FAST_PATH_MAX_DEGREE`] lose accuracy, callers there should refuse).
    pub fn new(c: &ShCoeffs) -> Self {
        let l = c.degree();
        let mut terms = Vec::with_capacity((l + 1) * (l + 2) / 2);
        let mut offsets = Vec::with_capacity(l + 2);
        for m in 0..=l {
            offsets.push(terms.len());
            for n in m..=l {
                let nf = n as f64;
                terms.push(Term {
                    al: if n == m { 0.0 } else { alpha(n, m) },
                    be: if n == m { 0.0 } else { beta(n, m) },
                    e: if m == 0 { 0.0 } else { deriv_e(n, m) },
                    a: c.a(n, m),
                    b: c.b(n, m),
                    ma: m as f64 * c.a(n, m),
                    mb: m as f64 * c.b(n, m),
                    zonal: if m == 1 {
                        -c.a(n, 0) * (nf * (nf + 1.0) / 2.0).sqrt()
                    } else {
                        0.0
                    },
                });
            }
        }
        offsets.push(terms.len());
        ByDegreeEvaluator {
            degree: l,
            terms,
            offsets,
            sectoral: (0..=l.max(1)).map(sectoral_factor).collect(),
        }
    }

    /// Degree N of the packed expansion.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// r_n and the `what` derivatives for n = 0..=`kmax` at up to [`LANES`]
    /// unit vectors `dirs` (lane k ↔ `dirs[k]`; unused lanes are zero). `out` needs
    /// `kmax + 1` entries. Returns, per lane, whether the Hessian is valid there: it is not
    /// within `pole_guard` (in sin θ) of a pole, where the (θ̂, φ̂) frame is singular.
    pub fn eval(
        &self,
        dirs: &[[f64; 3]],
        kmax: usize,
        what: Derivatives,
        pole_guard: f64,
        out: &mut [DegreeLanes],
    ) -> [bool; LANES] {
        assert!(dirs.len() <= LANES, "at most {LANES} directions per call");
        let kmax = kmax.min(self.degree);
        assert!(out.len() > kmax, "out needs kmax + 1 entries");
        let mut t = LaneTrig {
            c: [1.0; LANES],
            s: [0.0; LANES],
            cp: [1.0; LANES],
            sp: [0.0; LANES],
            cot: [0.0; LANES],
            inv_s: [0.0; LANES],
        };
        let hessian = what == Derivatives::Hessian;
        let mut valid = [false; LANES];
        for (k, d) in dirs.iter().enumerate() {
            let nrm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let (x, y, z) = (d[0] / nrm, d[1] / nrm, d[2] / nrm);
            let s = x.hypot(y);
            t.c[k] = z;
            t.s[k] = s;
            if s > 0.0 {
                t.cp[k] = x / s;
                t.sp[k] = y / s;
            } else {
                t.c[k] = z.signum();
            }
            if hessian && s > pole_guard {
                valid[k] = true;
                t.cot[k] = t.c[k] / s;
                t.inv_s[k] = 1.0 / s;
            }
        }
        for o in out[..=kmax].iter_mut() {
            *o = DegreeLanes::default();
        }
        let kernel = match what {
            Derivatives::Hessian => by_degree_hess,
            Derivatives::Gradient => by_degree_grad,
            Derivatives::ValueOnly => by_degree_value,
        };
        kernel(
            &self.terms,
            &self.offsets,
            &self.sectoral,
            kmax,
            &t,
            &mut out[..=kmax],
        );
        if hessian {
            finish_hessian(&t, &mut out[..=kmax]);
        }
        valid
    }
}

/// The covariant Hessian of every degree from the kernel's partial sums, which hold in `htt`
/// W'_n = Σ_m m² Q_n^m f_m and in `htp` X_n = Σ_m m ∂θP̄_n^m g_m (Q = P̄ / sin θ,
/// f_m = a cos mφ + b sin mφ, g_m = b cos mφ − a sin mφ). From d²P̄/dθ² = −cot θ dP̄/dθ −
/// (n(n+1) − m²/sin²θ) P̄: htt = −cot θ gt − n(n+1) v + W'/sin θ; from ∂θ(P̄/sin θ) =
/// (∂θP̄ − cot θ P̄)/sin θ: htp = (X − cos θ gp)/sin θ; and, r_n being a degree-n harmonic
/// (Δ_S r_n = −n(n+1) r_n), hpp = −n(n+1) v − htt. Lanes without a valid Hessian
/// (cot = 1/sin = 0) get finite values.
fn finish_hessian(t: &LaneTrig, out: &mut [DegreeLanes]) {
    for (n, o) in out.iter_mut().enumerate() {
        let nn1 = (n * (n + 1)) as f64;
        for k in 0..LANES {
            let htt = -t.cot[k] * o.gt[k] - nn1 * o.v[k] + t.inv_s[k] * o.htt[k];
            o.htp[k] = t.inv_s[k] * (o.htp[k] - t.c[k] * o.gp[k]);
            o.htt[k] = htt;
            o.hpp[k] = -nn1 * o.v[k] - htt;
        }
    }
}

/// The lanes h0 .. h0 + W of `x`.
#[inline(always)]
fn part<const W: usize>(x: &[f64; LANES], h0: usize) -> [f64; W] {
    x[h0..h0 + W].try_into().expect("lane part")
}

/// The lanes h0 .. h0 + W of `x`, in place.
#[inline(always)]
fn part_mut<const W: usize>(x: &mut [f64; LANES], h0: usize) -> &mut [f64; W] {
    (&mut x[h0..h0 + W]).try_into().expect("lane part")
}

/// Zonal column (m = 0), run after the orders m ≥ 1: v ← sin θ · v + a_n^0 P̄_n^0 with `SCALE`
/// (the derivative kernels leave Σ_m Q_n^m f_m in `v`, Q = P̄ / sin θ), else v ← v + a_n^0 P̄_n^0.
#[inline(always)]
fn zonal_column<F: MulAdd, const W: usize, const SCALE: bool>(
    tm: &[Term],
    kmax: usize,
    t: &LaneTrig,
    h0: usize,
    out: &mut [DegreeLanes],
) {
    let (c, s) = (part::<W>(&t.c, h0), part::<W>(&t.s, h0));
    let (mut prev, mut cur) = ([0.0; W], [P00; W]);
    for (n, term) in tm[..=kmax].iter().enumerate() {
        if n > 0 {
            for k in 0..W {
                let nx = F::fma(term.al * c[k], cur[k], -(term.be * prev[k]));
                prev[k] = cur[k];
                cur[k] = nx;
            }
        }
        let v = part_mut::<W>(&mut out[n].v, h0);
        for k in 0..W {
            let acc = if SCALE { s[k] * v[k] } else { v[k] };
            v[k] = F::fma(term.a, cur[k], acc);
        }
    }
}

/// Order m ≥ 1 on lanes h0 .. h0 + W, seeded with Q_m^m = P̄_m^m / sin θ. Adds to `v`
/// Σ Q f, to `gt` Σ ∂θP̄ f, to `gp` Σ m Q g and, with `HESS`, to `htt` W' = Σ m² Q f and to
/// `htp` X = Σ m ∂θP̄ g (f = a cos mφ + b sin mφ, g = b cos mφ − a sin mφ; see
/// [`finish_hessian`]). `ZONAL` (m = 1 only) also adds the m = 0 derivative terms, which are
/// multiples of P̄_n^1.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn order_column<
    F: MulAdd,
    const W: usize,
    const GRAD: bool,
    const HESS: bool,
    const ZONAL: bool,
>(
    m: usize,
    tm: &[Term],
    kmax: usize,
    t: &LaneTrig,
    h0: usize,
    seed: &[f64; W],
    cm: &[f64; W],
    sm: &[f64; W],
    out: &mut [DegreeLanes],
) {
    let m2 = (m * m) as f64;
    let (c, s) = (part::<W>(&t.c, h0), part::<W>(&t.s, h0));
    let (mut prev, mut cur) = ([0.0; W], *seed);
    // n cos θ, advanced by one cos θ per degree
    let mut nc = [0.0; W];
    for k in 0..W {
        nc[k] = m as f64 * c[k];
    }
    for (i, (term, o)) in tm[..=kmax - m]
        .iter()
        .zip(out[m..=kmax].iter_mut())
        .enumerate()
    {
        if i > 0 {
            for k in 0..W {
                let nx = F::fma(term.al * c[k], cur[k], -(term.be * prev[k]));
                prev[k] = cur[k];
                cur[k] = nx;
                nc[k] += c[k];
            }
        }
        // cur = Q_n^m, prev = Q_{n−1}^m
        if !GRAD {
            // values only: P̄ = sin θ · Q here, so the zonal column adds without scaling
            let v = part_mut::<W>(&mut o.v, h0);
            for k in 0..W {
                let p = s[k] * cur[k];
                let f = F::fma(term.a, cm[k], term.b * sm[k]);
                v[k] = F::fma(p, f, v[k]);
            }
            continue;
        }
        let mut f = [0.0; W];
        for k in 0..W {
            f[k] = F::fma(term.a, cm[k], term.b * sm[k]);
        }
        let (mut dp, mut g) = ([0.0; W], [0.0; W]);
        for k in 0..W {
            // ∂θP̄_n^m = n cos θ Q_n − e Q_{n−1}; g carries the factor m (Term::ma, mb)
            dp[k] = F::fma(nc[k], cur[k], -(term.e * prev[k]));
            g[k] = F::fma(term.mb, cm[k], -(term.ma * sm[k]));
        }
        if HESS {
            let (v, tt) = (part_mut::<W>(&mut o.v, h0), part_mut::<W>(&mut o.htt, h0));
            for k in 0..W {
                let cf = cur[k] * f[k];
                v[k] += cf;
                tt[k] = F::fma(m2, cf, tt[k]);
            }
            let tp = part_mut::<W>(&mut o.htp, h0);
            for k in 0..W {
                tp[k] = F::fma(dp[k], g[k], tp[k]);
            }
        } else {
            let v = part_mut::<W>(&mut o.v, h0);
            for k in 0..W {
                v[k] = F::fma(cur[k], f[k], v[k]);
            }
        }
        let (gt, gp) = (part_mut::<W>(&mut o.gt, h0), part_mut::<W>(&mut o.gp, h0));
        for k in 0..W {
            gt[k] = F::fma(dp[k], f[k], gt[k]);
            gp[k] = F::fma(cur[k], g[k], gp[k]);
        }
        if ZONAL {
            // a_n^0 dP̄_n^0/dθ = zonal · P̄_n^1 = zonal · sin θ · Q_n^1
            for k in 0..W {
                gt[k] = F::fma(term.zonal * s[k], cur[k], gt[k]);
            }
        }
    }
}

#[inline(always)]
fn by_degree_impl<F: MulAdd, const GRAD: bool, const HESS: bool>(
    terms: &[Term],
    offsets: &[usize],
    sectoral: &[f64],
    kmax: usize,
    t: &LaneTrig,
    out: &mut [DegreeLanes],
) {
    // 8 lanes in AVX-512's 32 registers and for values only; the derivative kernels run two
    // passes of 4 lanes with 16 registers
    if F::WIDE || !GRAD {
        by_degree_part::<F, LANES, GRAD, HESS>(terms, offsets, sectoral, kmax, t, 0, out);
    } else {
        for h0 in [0, LANES / 2] {
            by_degree_part::<F, { LANES / 2 }, GRAD, HESS>(
                terms, offsets, sectoral, kmax, t, h0, out,
            );
        }
    }
}

#[inline(always)]
fn by_degree_part<F: MulAdd, const W: usize, const GRAD: bool, const HESS: bool>(
    terms: &[Term],
    offsets: &[usize],
    sectoral: &[f64],
    kmax: usize,
    t: &LaneTrig,
    h0: usize,
    out: &mut [DegreeLanes],
) {
    let (s, cp, sp) = (
        part::<W>(&t.s, h0),
        part::<W>(&t.cp, h0),
        part::<W>(&t.sp, h0),
    );
    let mut seed = [P00 * sectoral[1]; W];
    let (mut cm, mut sm) = (cp, sp);
    for m in 1..=kmax {
        if m > 1 {
            if !sectoral_step_lanes(&mut seed, sectoral[m], &s) {
                break;
            }
            for k in 0..W {
                let c2 = cm[k] * cp[k] - sm[k] * sp[k];
                sm[k] = sm[k] * cp[k] + cm[k] * sp[k];
                cm[k] = c2;
            }
        }
        let tm = &terms[offsets[m]..offsets[m + 1]];
        if m == 1 {
            order_column::<F, W, GRAD, HESS, true>(m, tm, kmax, t, h0, &seed, &cm, &sm, out);
        } else {
            order_column::<F, W, GRAD, HESS, false>(m, tm, kmax, t, h0, &seed, &cm, &sm, out);
        }
    }
    zonal_column::<F, W, GRAD>(&terms[offsets[0]..offsets[1]], kmax, t, h0, out);
}

/// One dispatched kernel per derivative level: `$name` runs `by_degree_impl` with the given
/// GRAD and HESS flags, compiled for each ISA.
macro_rules! level_kernel {
    ($name:ident, $imp:ident, $grad:literal, $hess:literal) => {
        #[inline(always)]
        fn $imp<F: MulAdd>(
            terms: &[Term],
            offsets: &[usize],
            sectoral: &[f64],
            kmax: usize,
            t: &LaneTrig,
            out: &mut [DegreeLanes],
        ) {
            by_degree_impl::<F, $grad, $hess>(terms, offsets, sectoral, kmax, t, out)
        }
        crate::dispatch_kernel!(fn $name(terms: &[Term], offsets: &[usize], sectoral: &[f64], kmax: usize, t: &LaneTrig, out: &mut [DegreeLanes]) => $imp);
    };
}

level_kernel!(by_degree_value, by_degree_value_impl, false, false);
level_kernel!(by_degree_grad, by_degree_grad_impl, true, false);
level_kernel!(by_degree_hess, by_degree_hess_impl, true, true);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::legendre::{dpbar_dtheta, pbar};

    fn test_coeffs(l: usize) -> ShCoeffs {
        let mut c = ShCoeffs::zeros(l);
        for n in 0..=l {
            for m in 0..=n as i64 {
                c.set(n, m, ((n * 7 + m as usize * 3) % 11) as f64 / 11.0 - 0.4)
                    .unwrap();
                if m > 0 {
                    c.set(n, -m, ((n * 5 + m as usize) % 7) as f64 / 7.0 - 0.5)
                        .unwrap();
                }
            }
        }
        c
    }

    fn dir(t: f64, p: f64) -> [f64; 3] {
        [t.sin() * p.cos(), t.sin() * p.sin(), t.cos()]
    }

    /// Values and gradients per degree against the scalar reference functions.
    #[test]
    fn per_degree_values_and_gradients_match_direct_sums() {
        let l = 24;
        let c = test_coeffs(l);
        let ev = ByDegreeEvaluator::new(&c);
        let pts = [
            (0.7, 1.1),
            (2.2, 4.0),
            (1.5, 0.2),
            (1e-3, 2.0),
            (3.1, 5.5),
            (0.3, 3.0),
            (1.0, 6.0),
        ];
        let dirs: Vec<[f64; 3]> = pts.iter().map(|&(t, p)| dir(t, p)).collect();
        let mut out = vec![DegreeLanes::default(); l + 1];
        for what in [Derivatives::Gradient, Derivatives::Hessian] {
            ev.eval(&dirs, l, what, 0.01, &mut out);
            for (k, &(t, p)) in pts.iter().enumerate() {
                for n in 0..=l {
                    let (mut v, mut gt, mut gp) = (0.0, 0.0, 0.0);
                    for m in 0..=n {
                        let (cm, sm) = ((m as f64 * p).cos(), (m as f64 * p).sin());
                        let (a, b) = (c.a(n, m), c.b(n, m));
                        v += pbar(n, m, t) * (a * cm + b * sm);
                        gt += dpbar_dtheta(n, m, t) * (a * cm + b * sm);
                        gp += pbar(n, m, t) * m as f64 * (b * cm - a * sm) / t.sin();
                    }
                    let o = &out[n];
                    let tol = 1e-12 * (1.0 + v.abs() + gt.abs() + gp.abs());
                    assert!((o.v[k] - v).abs() < tol, "v n={n} t={t}");
                    assert!((o.gt[k] - gt).abs() < tol * 10.0, "gt n={n} t={t}");
                    assert!((o.gp[k] - gp).abs() < tol * 10.0, "gp n={n} t={t}");
                }
            }
        }
    }

    /// The covariant Hessian against second differences along great circles.
    #[test]
    fn hessian_matches_great_circle_second_difference() {
        let l = 12;
        let c = test_coeffs(l);
        let ev = ByDegreeEvaluator::new(&c);
        let total = |d: [f64; 3]| {
            let mut o = vec![DegreeLanes::default(); l + 1];
            ev.eval(&[d], l, Derivatives::ValueOnly, 0.0, &mut o);
            o.iter().map(|x| x.v[0]).sum::<f64>()
        };
        let mut out = vec![DegreeLanes::default(); l + 1];
        for &(t, p) in &[(0.7f64, 1.1f64), (2.2, 4.0), (1.5, 0.2), (0.1, 3.3)] {
            let y = dir(t, p);
            let valid = ev.eval(&[y], l, Derivatives::Hessian, 0.01, &mut out);
            assert!(valid[0]);
            let sum = out.iter().fold([0.0; 5], |a, h| {
                [
                    a[0] + h.gt[0],
                    a[1] + h.gp[0],
                    a[2] + h.htt[0],
                    a[3] + h.htp[0],
                    a[4] + h.hpp[0],
                ]
            });
            let th = [t.cos() * p.cos(), t.cos() * p.sin(), -t.sin()];
            let ph = [-p.sin(), p.cos(), 0.0];
            for beta in [0.0f64, 0.6, 1.3, 2.5] {
                let w: Vec<f64> = (0..3)
                    .map(|i| beta.cos() * th[i] + beta.sin() * ph[i])
                    .collect();
                let at = |x: f64| {
                    total([
                        y[0] * x.cos() + w[0] * x.sin(),
                        y[1] * x.cos() + w[1] * x.sin(),
                        y[2] * x.cos() + w[2] * x.sin(),
                    ])
                };
                let h = 1e-4;
                let fd2 = (at(h) - 2.0 * at(0.0) + at(-h)) / (h * h);
                let fd1 = (at(h) - at(-h)) / (2.0 * h);
                let (cb, sb) = (beta.cos(), beta.sin());
                let want2 = cb * cb * sum[2] + 2.0 * cb * sb * sum[3] + sb * sb * sum[4];
                let want1 = cb * sum[0] + sb * sum[1];
                assert!(
                    (fd1 - want1).abs() < 1e-6 * (1.0 + want1.abs()),
                    "{fd1} {want1}"
                );
                assert!(
                    (fd2 - want2).abs() < 1e-4 * (1.0 + want2.abs()),
                    "{fd2} {want2}"
                );
            }
        }
    }

    /// Near a pole the Hessian is flagged invalid, values stay finite and right.
    #[test]
    fn poles_are_finite_and_flagged() {
        let l = 10;
        let c = test_coeffs(l);
        let ev = ByDegreeEvaluator::new(&c);
        let mut out = vec![DegreeLanes::default(); l + 1];
        let valid = ev.eval(
            &[[0.0, 0.0, 1.0], [0.0, 0.0, -2.0]],
            l,
            Derivatives::Hessian,
            0.05,
            &mut out,
        );
        assert_eq!(&valid[..2], &[false, false]);
        for (k, t) in [0.0, std::f64::consts::PI].into_iter().enumerate() {
            let v: f64 = out.iter().map(|o| o.v[k]).sum();
            let want: f64 = (0..=l).map(|n| pbar(n, 0, t) * c.a(n, 0)).sum();
            assert!((v - want).abs() < 1e-12, "{v} {want}");
            assert!(
                out.iter()
                    .all(|o| o.htt[k].is_finite() && o.gp[k].is_finite())
            );
        }
    }
}
