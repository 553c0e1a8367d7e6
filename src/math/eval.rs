//! Pointwise evaluation of r(θ, φ) = Σ P̄_n^m(cos θ)(a cos mφ + b sin mφ) and its derivatives at
//! arbitrary directions — what contact detection, normals and areas need.
//!
//! [`PointEvaluator::new`] packs, once per shape, the recurrence coefficients and the coefficients
//! pre-multiplied by the factors of the derivative relation into one stream per order; a batch
//! call then runs 8 directions at a time through the recurrences (vectorised with run-time
//! ISA dispatch) and allocates nothing. Directions can be given as unit vectors (no
//! trigonometry: cos θ = z, sin θ = √(x² + y²)) or as angles.
//!
//! For m ≥ 1 the recurrences run on Q_n^m = P̄_n^m / sin θ, so ∂r/∂θ is finite and exact at the
//! poles: dP̄_n^m/dθ = n cos θ Q_n^m − e_nm Q_{n−1}^m, and dP̄_n^0/dθ = −sqrt(n(n+1)/2) P̄_n^1.
//! Values of P̄ below 1e-290 are flushed to zero; for degrees ≤ [`FAST_PATH_MAX_DEGREE`]
//! that cannot change a result (a dropped seed would need n ≳ 668·e ≈ 1800 to grow back above
//! 1e-16). Above it, seeds are carried in extended range ([`super::xnum`]).

// Lane loops index several fixed-size arrays at once; that is what the vectoriser wants.
#![allow(clippy::needless_range_loop)]

use super::coeffs::ShCoeffs;
use super::legendre::{
    FLUSH_BELOW, P00, alpha, beta, deriv_e, sectoral_factor, sectoral_step_lanes,
};
use super::simd::MulAdd;
use super::xnum::XNum;

/// Largest degree handled by the vectorised path; higher degrees use extended-range seeds.
pub const FAST_PATH_MAX_DEGREE: usize = 1500;
const W: usize = 8;

/// r and its first derivatives at one direction.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RGrad {
    pub r: f64,
    pub dr_dtheta: f64,
    pub dr_dphi: f64,
}

/// r with first and second derivatives in (θ, φ).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Derivs2 {
    pub r: f64,
    pub r_t: f64,
    pub r_p: f64,
    pub r_tt: f64,
    pub r_tp: f64,
    pub r_pp: f64,
}

/// One (n, m) term of the packed stream.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C)]
struct Term {
    al: f64,
    be: f64,
    a: f64,
    b: f64,
    /// n·a, n·b
    na: f64,
    nb: f64,
    /// e_nm·a, e_nm·b (multiply Q_{n−1})
    ea: f64,
    eb: f64,
}

/// Evaluates one expansion at many directions.
#[derive(Debug, Clone)]
pub struct PointEvaluator {
    degree: usize,
    terms: Vec<Term>,
    offsets: Vec<usize>,
    /// −a_n^0 · sqrt(n(n+1)/2), aligned with the m = 1 stream (k = n − 1).
    zonal_d: Vec<f64>,
    coeffs: ShCoeffs,
}

/// Direction as (cos θ, sin θ, cos φ, sin φ).
#[derive(Debug, Clone, Copy)]
struct Trig {
    x: f64,
    s: f64,
    cp: f64,
    sp: f64,
}

#[inline(always)]
fn trig_from_angles(theta: f64, phi: f64) -> Trig {
    let (c, s) = super::legendre::cos_sin_accurate(theta);
    let (sp, cp) = phi.sin_cos();
    Trig { x: c, s, cp, sp }
}

#[inline(always)]
fn trig_from_vector(v: [f64; 3]) -> Trig {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let (x, y, z) = (v[0] / n, v[1] / n, v[2] / n);
    let s = x.hypot(y);
    if s > 0.0 {
        Trig {
            x: z,
            s,
            cp: x / s,
            sp: y / s,
        }
    } else {
        Trig {
            x: z.signum(),
            s: 0.0,
            cp: 1.0,
            sp: 0.0,
        }
    }
}

impl PointEvaluator {
    pub fn new(c: &ShCoeffs) -> Self {
        let l = c.degree();
        let mut terms = Vec::with_capacity((l + 1) * (l + 2) / 2);
        let mut offsets = Vec::with_capacity(l + 2);
        for m in 0..=l {
            offsets.push(terms.len());
            for n in m..=l {
                let (a, b) = (c.a(n, m), c.b(n, m));
                let e = deriv_e(n, m);
                let nf = n as f64;
                terms.push(Term {
                    al: if n == m { 0.0 } else { alpha(n, m) },
                    be: beta(n, m),
                    a,
                    b,
                    na: nf * a,
                    nb: nf * b,
                    ea: e * a,
                    eb: e * b,
                });
            }
        }
        offsets.push(terms.len());
        let zonal_d = (1..=l.max(1))
            .map(|n| {
                if n <= l {
                    -c.a(n, 0) * ((n * (n + 1)) as f64 / 2.0).sqrt()
                } else {
                    0.0
                }
            })
            .collect();
        PointEvaluator {
            degree: l,
            terms,
            offsets,
            zonal_d,
            coeffs: c.clone(),
        }
    }

    pub fn degree(&self) -> usize {
        self.degree
    }

    pub fn coeffs(&self) -> &ShCoeffs {
        &self.coeffs
    }

    /// r(θ, φ).
    pub fn eval(&self, theta: f64, phi: f64) -> f64 {
        let mut out = [0.0];
        self.eval_trig_batch::<false>(&[trig_from_angles(theta, phi)], &mut out, None);
        out[0]
    }

    /// r and (∂r/∂θ, ∂r/∂φ) at (θ, φ).
    pub fn eval_grad(&self, theta: f64, phi: f64) -> RGrad {
        let mut out = [RGrad::default()];
        self.eval_grad_batch(&[(theta, phi)], &mut out);
        out[0]
    }

    /// r along the direction of a (not necessarily unit) vector in the body frame.
    pub fn eval_dir(&self, v: [f64; 3]) -> f64 {
        let mut out = [0.0];
        self.eval_trig_batch::<false>(&[trig_from_vector(v)], &mut out, None);
        out[0]
    }

    /// r at many (θ, φ).
    pub fn eval_batch(&self, dirs: &[(f64, f64)], out: &mut [f64]) {
        assert_eq!(dirs.len(), out.len(), "one output per direction");
        self.run_chunks(
            dirs.len(),
            |i| trig_from_angles(dirs[i].0, dirs[i].1),
            out,
            None,
        );
    }

    /// r at many direction vectors (body frame; need not be normalised).
    pub fn eval_dirs(&self, dirs: &[[f64; 3]], out: &mut [f64]) {
        assert_eq!(dirs.len(), out.len(), "one output per direction");
        self.run_chunks(dirs.len(), |i| trig_from_vector(dirs[i]), out, None);
    }

    /// r and gradient at many (θ, φ).
    pub fn eval_grad_batch(&self, dirs: &[(f64, f64)], out: &mut [RGrad]) {
        assert_eq!(dirs.len(), out.len(), "one output per direction");
        let mut r = [0.0; W];
        let mut g = [[0.0; W]; 2];
        for (cd, co) in dirs.chunks(W).zip(out.chunks_mut(W)) {
            let mut t = [Trig {
                x: 0.0,
                s: 1.0,
                cp: 1.0,
                sp: 0.0,
            }; W];
            for (k, d) in cd.iter().enumerate() {
                t[k] = trig_from_angles(d.0, d.1);
            }
            self.eval_trig_batch::<true>(&t[..cd.len()], &mut r[..cd.len()], Some(&mut g));
            for (k, o) in co.iter_mut().enumerate() {
                *o = RGrad {
                    r: r[k],
                    dr_dtheta: g[0][k],
                    dr_dphi: g[1][k],
                };
            }
        }
    }

    fn run_chunks(
        &self,
        len: usize,
        trig: impl Fn(usize) -> Trig,
        out: &mut [f64],
        _g: Option<()>,
    ) {
        let mut t = [Trig {
            x: 0.0,
            s: 1.0,
            cp: 1.0,
            sp: 0.0,
        }; W];
        for (ci, co) in out.chunks_mut(W).enumerate() {
            let base = ci * W;
            let n = co.len().min(len - base);
            for (k, tk) in t.iter_mut().enumerate().take(n) {
                *tk = trig(base + k);
            }
            self.eval_trig_batch::<false>(&t[..n], co, None);
        }
    }

    /// Up to W directions at once.
    fn eval_trig_batch<const GRAD: bool>(
        &self,
        t: &[Trig],
        out: &mut [f64],
        grad: Option<&mut [[f64; W]; 2]>,
    ) {
        let n = t.len();
        debug_assert!(n <= W);
        let mut x = [0.0; W];
        let mut s = [1.0; W];
        let mut cp = [1.0; W];
        let mut sp = [0.0; W];
        for k in 0..n {
            x[k] = t[k].x;
            s[k] = t[k].s;
            cp[k] = t[k].cp;
            sp[k] = t[k].sp;
        }
        let mut r = [0.0; W];
        let mut dt = [0.0; W];
        let mut dp = [0.0; W];
        if self.degree <= FAST_PATH_MAX_DEGREE {
            if GRAD {
                eval_lanes_grad(
                    self.degree,
                    &self.terms,
                    &self.offsets,
                    &self.zonal_d,
                    &x,
                    &s,
                    &cp,
                    &sp,
                    &mut r,
                    &mut dt,
                    &mut dp,
                );
            } else {
                eval_lanes_value(
                    self.degree,
                    &self.terms,
                    &self.offsets,
                    &x,
                    &s,
                    &cp,
                    &sp,
                    &mut r,
                );
            }
        } else {
            for k in 0..n {
                let d = self.eval_extended(t[k]);
                r[k] = d.r;
                dt[k] = d.dr_dtheta;
                dp[k] = d.dr_dphi;
            }
        }
        out[..n].copy_from_slice(&r[..n]);
        if let Some(g) = grad {
            g[0] = dt;
            g[1] = dp;
        }
    }

    /// Scalar path with extended-range seeds, for any degree.
    fn eval_extended(&self, t: Trig) -> RGrad {
        let l = self.degree;
        let (x, s) = (t.x, t.s);
        let (mut r, mut dth, mut dph) = (0.0, 0.0, 0.0);
        let (mut cm, mut sm) = (1.0, 0.0);
        let mut seed = XNum::new(P00);
        for m in 0..=l {
            if m == 1 {
                seed = XNum::new(P00 * sectoral_factor(1));
            } else if m > 1 {
                seed = seed.mul_f64(sectoral_factor(m) * s);
            }
            let terms = &self.terms[self.offsets[m]..self.offsets[m + 1]];
            let (mut prev, mut cur) = (XNum::ZERO, seed);
            let (mut sa, mut sb, mut na, mut nb, mut ea, mut eb, mut z) =
                (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
            for (k, tm) in terms.iter().enumerate() {
                if k > 0 {
                    let nx = XNum::lin2(tm.al * x, cur, -tm.be, prev);
                    prev = cur;
                    cur = nx;
                }
                let q = cur.to_f64();
                let qp = prev.to_f64();
                sa += tm.a * q;
                sb += tm.b * q;
                na += tm.na * q;
                nb += tm.nb * q;
                ea += tm.ea * qp;
                eb += tm.eb * qp;
                if m == 1 {
                    z += self.zonal_d[k] * q;
                }
            }
            if m == 0 {
                r += sa;
            } else {
                let mf = m as f64;
                r += s * (cm * sa + sm * sb);
                dth += cm * (x * na - ea) + sm * (x * nb - eb);
                dph += mf * s * (-sm * sa + cm * sb);
                if m == 1 {
                    dth += s * z;
                }
            }
            let c2 = cm * t.cp - sm * t.sp;
            sm = sm * t.cp + cm * t.sp;
            cm = c2;
        }
        RGrad {
            r,
            dr_dtheta: dth,
            dr_dphi: dph,
        }
    }

    /// Contribution of each degree n (r_n and its gradient) at (θ, φ): `out[n]` for n ≤ degree.
    /// Prefix sums over n give r_K and ∇r_K for every truncation K at the cost of one evaluation.
    pub fn eval_grad_by_degree(&self, theta: f64, phi: f64, out: &mut [RGrad]) {
        assert!(out.len() > self.degree, "need one slot per degree");
        let t = trig_from_angles(theta, phi);
        let (x, s) = (t.x, t.s);
        out.iter_mut().for_each(|o| *o = RGrad::default());
        self.walk_scalar(t, |m, k, tm, cur, prev, cm, sm| {
            let mf = m as f64;
            let o = &mut out[m + k];
            if m == 0 {
                o.r += tm.a * cur;
            } else {
                let (va, vb) = (cm * tm.a + sm * tm.b, -sm * tm.a + cm * tm.b);
                o.r += s * cur * va;
                // dP̄/dθ = n x Q_n − e Q_{n−1}
                let dq = (m + k) as f64 * x * cur - deriv_e(m + k, m) * prev;
                o.dr_dtheta += dq * va;
                o.dr_dphi += mf * s * cur * vb;
                if m == 1 {
                    o.dr_dtheta += s * self.zonal_d[k] * cur;
                }
            }
        });
    }

    /// r with first and second derivatives (scalar; for curvature). Second θ-derivatives use
    /// the Legendre equation d²P̄/dθ² = −cot θ dP̄/dθ − (n(n+1) − m²/sin²θ) P̄, written with Q so
    /// that only m = 1 keeps a 1/sin θ (exact cancellation in exact arithmetic; rounding error
    /// ~ε/sin θ next to the poles).
    pub fn eval_d2(&self, theta: f64, phi: f64) -> Derivs2 {
        let t = trig_from_angles(theta, phi);
        let (x, s) = (t.x, t.s);
        let mut d = Derivs2::default();
        self.walk_scalar(t, |m, k, tm, cur, prev, cm, sm| {
            let mf = m as f64;
            let n = m + k;
            let nf = n as f64;
            let nn1 = nf * (nf + 1.0);
            let (va, vb) = (cm * tm.a + sm * tm.b, -sm * tm.a + cm * tm.b);
            if m == 0 {
                // zonal: dP̄_n^0/dθ = −g s Q_n^1 and d²P̄_n^0/dθ² = x g Q_n^1 − n(n+1) P̄_n^0,
                // g = sqrt(n(n+1)/2); the Q_n^1 terms are added with the m = 1 column below
                d.r += tm.a * cur;
                d.r_tt -= nn1 * tm.a * cur;
            } else {
                if m == 1 {
                    // zonal_d[k] = −a_n^0 g for n = 1 + k
                    d.r_t += self.zonal_d[k] * s * cur;
                    d.r_tt -= self.zonal_d[k] * x * cur;
                }
                let q = cur;
                let p = s * q;
                let dq = nf * x * q - deriv_e(n, m) * prev;
                // P_tt = (−x D + m² Q)/s − n(n+1) s Q
                let dpp = if s > 0.0 {
                    (-x * dq + mf * mf * q) / s - nn1 * p
                } else {
                    0.0
                };
                d.r += p * va;
                d.r_t += dq * va;
                d.r_tt += dpp * va;
                d.r_p += mf * p * vb;
                d.r_tp += mf * dq * vb;
                d.r_pp += -mf * mf * p * va;
            }
        });
        d
    }

    /// The scalar f64 recurrence of the column m, seeded with Q_m^m = `seed`:
    /// `f(k, term, Q_{m+k}^m, Q_{m+k−1}^m)` for k = 0..=degree − m (Q_{m−1}^m = 0).
    #[inline(always)]
    fn column_scalar(
        &self,
        m: usize,
        seed: f64,
        x: f64,
        mut f: impl FnMut(usize, &Term, f64, f64),
    ) {
        let terms = &self.terms[self.offsets[m]..self.offsets[m + 1]];
        let (mut prev, mut cur) = (0.0, seed);
        for (k, tm) in terms.iter().enumerate() {
            if k > 0 {
                let nx = tm.al * x * cur - tm.be * prev;
                prev = cur;
                cur = nx;
            }
            f(k, tm, cur, prev);
        }
    }

    /// Every column m = 0..=degree of the scalar f64 recurrence at `t` (sectoral seeds flushed
    /// to zero below [`FLUSH_BELOW`]): `f(m, k, term, Q_{m+k}^m, Q_{m+k−1}^m, cos mφ, sin mφ)`.
    #[inline(always)]
    fn walk_scalar(&self, t: Trig, mut f: impl FnMut(usize, usize, &Term, f64, f64, f64, f64)) {
        let (mut cm, mut sm) = (1.0, 0.0);
        let mut seed = P00;
        for m in 0..=self.degree {
            if m == 1 {
                seed = P00 * sectoral_factor(1);
            } else if m > 1 {
                seed *= sectoral_factor(m) * t.s;
                if seed.abs() < FLUSH_BELOW {
                    seed = 0.0;
                }
            }
            self.column_scalar(m, seed, t.x, |k, tm, cur, prev| {
                f(m, k, tm, cur, prev, cm, sm)
            });
            let c2 = cm * t.cp - sm * t.sp;
            sm = sm * t.cp + cm * t.sp;
            cm = c2;
        }
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn eval_lanes_value_impl<F: MulAdd>(
    l: usize,
    terms: &[Term],
    offsets: &[usize],
    x: &[f64; W],
    s: &[f64; W],
    cp: &[f64; W],
    sp: &[f64; W],
    r: &mut [f64; W],
) {
    let mut cm = [1.0; W];
    let mut sm = [0.0; W];
    let mut seed = [P00; W];
    let mut acc = [0.0; W];
    for m in 0..=l {
        if m == 1 {
            seed = [P00 * sectoral_factor(1); W];
        } else if m > 1 && !sectoral_step_lanes(&mut seed, sectoral_factor(m), s) {
            break;
        }
        let tm = &terms[offsets[m]..offsets[m + 1]];
        let (mut prev, mut cur) = ([0.0; W], seed);
        let (mut sa, mut sb) = ([0.0; W], [0.0; W]);
        for k in 0..W {
            sa[k] = tm[0].a * cur[k];
            sb[k] = tm[0].b * cur[k];
        }
        for t in &tm[1..] {
            for k in 0..W {
                let nx = F::fma(t.al * x[k], cur[k], -(t.be * prev[k]));
                prev[k] = cur[k];
                cur[k] = nx;
                sa[k] = F::fma(t.a, nx, sa[k]);
                sb[k] = F::fma(t.b, nx, sb[k]);
            }
        }
        for k in 0..W {
            if m == 0 {
                acc[k] += sa[k];
            } else {
                acc[k] += s[k] * (cm[k] * sa[k] + sm[k] * sb[k]);
            }
            let c2 = cm[k] * cp[k] - sm[k] * sp[k];
            sm[k] = sm[k] * cp[k] + cm[k] * sp[k];
            cm[k] = c2;
        }
    }
    *r = acc;
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn eval_lanes_grad_impl<F: MulAdd>(
    l: usize,
    terms: &[Term],
    offsets: &[usize],
    zonal_d: &[f64],
    x: &[f64; W],
    s: &[f64; W],
    cp: &[f64; W],
    sp: &[f64; W],
    r: &mut [f64; W],
    dt: &mut [f64; W],
    dp: &mut [f64; W],
) {
    let mut cm = [1.0; W];
    let mut sm = [0.0; W];
    let mut seed = [P00; W];
    let (mut ar, mut at, mut ap) = ([0.0; W], [0.0; W], [0.0; W]);
    for m in 0..=l {
        if m == 1 {
            seed = [P00 * sectoral_factor(1); W];
        } else if m > 1 && !sectoral_step_lanes(&mut seed, sectoral_factor(m), s) {
            break;
        }
        let tm = &terms[offsets[m]..offsets[m + 1]];
        let (mut prev, mut cur) = ([0.0; W], seed);
        let (mut sa, mut sb, mut na, mut nb, mut ea, mut eb) =
            ([0.0; W], [0.0; W], [0.0; W], [0.0; W], [0.0; W], [0.0; W]);
        let mut z = [0.0; W];
        for k in 0..W {
            sa[k] = tm[0].a * cur[k];
            sb[k] = tm[0].b * cur[k];
            na[k] = tm[0].na * cur[k];
            nb[k] = tm[0].nb * cur[k];
        }
        if m == 1 {
            for (i, t) in tm.iter().enumerate() {
                if i > 0 {
                    grad_step::<F>(
                        t, x, &mut prev, &mut cur, &mut sa, &mut sb, &mut na, &mut nb, &mut ea,
                        &mut eb,
                    );
                }
                for k in 0..W {
                    z[k] += zonal_d[i] * cur[k];
                }
            }
        } else {
            for t in &tm[1..] {
                grad_step::<F>(
                    t, x, &mut prev, &mut cur, &mut sa, &mut sb, &mut na, &mut nb, &mut ea, &mut eb,
                );
            }
        }
        let mf = m as f64;
        for k in 0..W {
            if m == 0 {
                ar[k] += sa[k];
            } else {
                ar[k] += s[k] * (cm[k] * sa[k] + sm[k] * sb[k]);
                at[k] += cm[k] * (x[k] * na[k] - ea[k]) + sm[k] * (x[k] * nb[k] - eb[k]);
                ap[k] += mf * s[k] * (-sm[k] * sa[k] + cm[k] * sb[k]);
                if m == 1 {
                    at[k] += s[k] * z[k];
                }
            }
            let c2 = cm[k] * cp[k] - sm[k] * sp[k];
            sm[k] = sm[k] * cp[k] + cm[k] * sp[k];
            cm[k] = c2;
        }
    }
    *r = ar;
    *dt = at;
    *dp = ap;
}

/// One step n − 1 → n of the gradient kernel's column recurrence in every lane: `prev`, `cur`
/// advance; the sums take a·Q_n, b·Q_n, n·a·Q_n, n·b·Q_n and e·a·Q_{n−1}, e·b·Q_{n−1}.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn grad_step<F: MulAdd>(
    t: &Term,
    x: &[f64; W],
    prev: &mut [f64; W],
    cur: &mut [f64; W],
    sa: &mut [f64; W],
    sb: &mut [f64; W],
    na: &mut [f64; W],
    nb: &mut [f64; W],
    ea: &mut [f64; W],
    eb: &mut [f64; W],
) {
    for k in 0..W {
        let nx = F::fma(t.al * x[k], cur[k], -(t.be * prev[k]));
        ea[k] = F::fma(t.ea, cur[k], ea[k]);
        eb[k] = F::fma(t.eb, cur[k], eb[k]);
        prev[k] = cur[k];
        cur[k] = nx;
        sa[k] = F::fma(t.a, nx, sa[k]);
        sb[k] = F::fma(t.b, nx, sb[k]);
        na[k] = F::fma(t.na, nx, na[k]);
        nb[k] = F::fma(t.nb, nx, nb[k]);
    }
}

crate::dispatch_kernel!(fn eval_lanes_value(l: usize, terms: &[Term], offsets: &[usize], x: &[f64; W], s: &[f64; W], cp: &[f64; W], sp: &[f64; W], r: &mut [f64; W]) => eval_lanes_value_impl);
crate::dispatch_kernel!(fn eval_lanes_grad(l: usize, terms: &[Term], offsets: &[usize], zonal_d: &[f64], x: &[f64; W], s: &[f64; W], cp: &[f64; W], sp: &[f64; W], r: &mut [f64; W], dt: &mut [f64; W], dp: &mut [f64; W]) => eval_lanes_grad_impl);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::legendre::{dpbar_dtheta, pbar};

    fn test_coeffs(l: usize) -> ShCoeffs {
        let mut c = ShCoeffs::zeros(l);
        for n in 0..=l {
            for m in 0..=n {
                c.set(n, m as i64, ((n * 31 + m * 7) % 13) as f64 / 13.0 - 0.4)
                    .unwrap();
                if m > 0 {
                    c.set(n, -(m as i64), ((n * 17 + m * 3) % 11) as f64 / 11.0 - 0.5)
                        .unwrap();
                }
            }
        }
        c
    }

    fn direct(c: &ShCoeffs, t: f64, p: f64) -> RGrad {
        let mut g = RGrad::default();
        for n in 0..=c.degree() {
            for m in 0..=n {
                let (cm, sm) = ((m as f64 * p).cos(), (m as f64 * p).sin());
                let (a, b) = (c.a(n, m), c.b(n, m));
                g.r += pbar(n, m, t) * (a * cm + b * sm);
                g.dr_dtheta += dpbar_dtheta(n, m, t) * (a * cm + b * sm);
                g.dr_dphi += pbar(n, m, t) * m as f64 * (-a * sm + b * cm);
            }
        }
        g
    }

    #[test]
    fn matches_direct_summation_including_poles() {
        let c = test_coeffs(25);
        let ev = PointEvaluator::new(&c);
        let pts = [
            (0.0, 0.3),
            (1e-9, 2.0),
            (0.4, 1.1),
            (1.57, 5.0),
            (3.0, 0.2),
            (std::f64::consts::PI, 1.0),
        ];
        for &(t, p) in &pts {
            let want = direct(&c, t, p);
            let got = ev.eval_grad(t, p);
            let scale = 10.0;
            assert!(
                (got.r - want.r).abs() < 1e-12 * scale,
                "r at {t},{p}: {} vs {}",
                got.r,
                want.r
            );
            assert!(
                (got.dr_dtheta - want.dr_dtheta).abs() < 1e-11 * scale,
                "dθ at {t},{p}: {} vs {}",
                got.dr_dtheta,
                want.dr_dtheta
            );
            assert!(
                (got.dr_dphi - want.dr_dphi).abs() < 1e-11 * scale,
                "dφ at {t},{p}"
            );
            assert!((ev.eval(t, p) - want.r).abs() < 1e-12 * scale);
            let v = [t.sin() * p.cos(), t.sin() * p.sin(), t.cos()];
            assert!((ev.eval_dir(v) - want.r).abs() < 1e-12 * scale);
            let mut by = vec![RGrad::default(); 26];
            ev.eval_grad_by_degree(t, p, &mut by);
            let s: f64 = by.iter().map(|g| g.r).sum();
            let st: f64 = by.iter().map(|g| g.dr_dtheta).sum();
            assert!(
                (s - want.r).abs() < 1e-12 * scale && (st - want.dr_dtheta).abs() < 1e-11 * scale
            );
            let d2 = ev.eval_d2(t, p);
            assert!(
                (d2.r - want.r).abs() < 1e-12 * scale
                    && (d2.r_t - want.dr_dtheta).abs() < 1e-11 * scale
            );
        }
    }

    #[test]
    fn extended_path_agrees_with_fast_path() {
        let c = test_coeffs(40);
        let ev = PointEvaluator::new(&c);
        for &(t, p) in &[(0.2, 0.1), (2.5, 4.0)] {
            let a = ev.eval_grad(t, p);
            let b = ev.eval_extended(trig_from_angles(t, p));
            assert!((a.r - b.r).abs() < 1e-11 && (a.dr_dtheta - b.dr_dtheta).abs() < 1e-10);
        }
    }

    #[test]
    fn second_derivatives_match_finite_differences() {
        let c = test_coeffs(12);
        let ev = PointEvaluator::new(&c);
        let h = 1e-5;
        for &(t, p) in &[(0.3, 0.7), (1.9, 3.3), (0.05, 1.0)] {
            let d = ev.eval_d2(t, p);
            let rtt = (ev.eval(t + h, p) - 2.0 * ev.eval(t, p) + ev.eval(t - h, p)) / (h * h);
            let rpp = (ev.eval(t, p + h) - 2.0 * ev.eval(t, p) + ev.eval(t, p - h)) / (h * h);
            let rtp = (ev.eval(t + h, p + h) - ev.eval(t + h, p - h) - ev.eval(t - h, p + h)
                + ev.eval(t - h, p - h))
                / (4.0 * h * h);
            assert!(
                (d.r_tt - rtt).abs() < 1e-3 * (1.0 + rtt.abs()),
                "r_tt {} vs {rtt}",
                d.r_tt
            );
            assert!((d.r_pp - rpp).abs() < 1e-3 * (1.0 + rpp.abs()), "r_pp");
            assert!((d.r_tp - rtp).abs() < 1e-3 * (1.0 + rtp.abs()), "r_tp");
        }
    }
}
