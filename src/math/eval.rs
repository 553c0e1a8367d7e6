//! Pointwise evaluation of r(θ, φ) = Σ P̄_n^m(cos θ)(a cos mφ + b sin mφ) and its derivatives at
//! arbitrary directions — what contact detection, normals and areas need.
//!
//! [`PointEvaluator::new`] packs, once per shape, one stream per order m with the recurrence
//! coefficients and the expansion folded together; a batch call runs [`LANES`] directions at a
//! time (vectorised, run-time ISA dispatch in [`super::simd`]) and allocates nothing.
//! Directions can be given as unit vectors (no trigonometry: cos θ = z, sin θ = √(x² + y²)) or
//! as angles (lane sine and cosine of [`super::trig`]).
//!
//! Up to degree [`CHEB_MAX_DEGREE`] the batch kernels use Chebyshev streams: per order m the
//! polynomial Σ_n a_nm P̄_n^m / sin^m θ is stored once as a series in Chebyshev polynomials of
//! the second kind U_k(cos θ), so that Clenshaw's recurrence needs one fused multiply-add and
//! one subtraction per term and no per-term recurrence coefficient; the orders are combined by
//! Horner's rule in z = sin θ e^{iφ} (values) or by rotating sin^(m−1) θ e^{imφ} (gradient).
//!
//! Above that degree, and in the scalar paths, each order is summed by Clenshaw's recurrence
//! on a rescaled basis: with
//! P̄_n^m = sin^m θ · F_m · s_n · U_n, s_m = s_{m+1} = 1 and s_n = β_nm s_{n−2}, the U_n satisfy
//! U_n = ã_n cos θ U_{n−1} − U_{n−2} (ã_n = α_nm s_{n−1}/s_n), and Σ_n c_n U_n is
//! b_m for b_n = c_n + ã_{n+1} cos θ b_{n+1} − b_{n+2}: one multiply, and per sum one fused
//! multiply-add and one subtraction per term (the factors s_n, F_m go into the coefficients once).
//! For m ≥ 1 the θ-derivative uses Q_n^m = P̄_n^m / sin θ, finite at the poles:
//! dP̄_n^m/dθ = n cos θ Q_n^m − e_nm Q_{n−1}^m, and dP̄_n^0/dθ = −sqrt(n(n+1)/2) P̄_n^1.
//! sin^m θ below 1e-290 is flushed to zero (that order and all higher ones contribute nothing);
//! for degrees ≤ [`FAST_PATH_MAX_DEGREE`] that cannot change a result (a dropped seed would need
//! n ≳ 668·e ≈ 1800 to grow back above 1e-16). Above it, seeds are carried in extended range
//! ([`super::extended_range`]). The coefficients are scaled by a power of two so that the largest is below
//! one (exact), which keeps every Clenshaw sum finite.

// Lane loops index several fixed-size arrays at once; that is what the vectoriser wants.
#![allow(clippy::needless_range_loop)]

use super::coeffs::ShCoeffs;
use super::extended_range::XNum;
use super::legendre::{FLUSH_BELOW, P00, alpha, beta, deriv_e, sectoral_factor};
use super::simd::MulAdd;
use super::trig;
use super::vector::Vf;

/// Largest degree handled by the vectorised path; higher degrees use extended-range seeds.
pub const FAST_PATH_MAX_DEGREE: usize = 1500;
/// Directions per batch call of the kernels.
pub const LANES: usize = 8;
const W: usize = LANES;
/// Lanes of the gradient kernel (two passes per batch: its seven sums fill the registers).
const WG: usize = 4;

/// r and its first derivatives at one direction.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RGrad {
    /// r (length unit).
    pub r: f64,
    /// ∂r/∂θ.
    pub dr_dtheta: f64,
    /// ∂r/∂φ (not divided by sin θ).
    pub dr_dphi: f64,
}

/// r with first and second derivatives in (θ, φ).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Derivs2 {
    /// r.
    pub r: f64,
    /// ∂r/∂θ.
    pub r_t: f64,
    /// ∂r/∂φ.
    pub r_p: f64,
    /// ∂²r/∂θ².
    pub r_tt: f64,
    /// ∂²r/∂θ∂φ.
    pub r_tp: f64,
    /// ∂²r/∂φ².
    pub r_pp: f64,
}

/// The surface at one direction ([`PointEvaluator::eval_surface_dirs`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SurfacePoint {
    /// r (length unit).
    pub r: f64,
    /// r·û (body frame).
    pub point: [f64; 3],
    /// Outward unit normal (body frame).
    pub normal: [f64; 3],
    /// |∇_S r| = √(r_θ² + (r_φ / sin θ)²).
    pub grad_norm: f64,
    /// sin θ of the direction (0 at a pole, where `grad_norm` and `normal` omit r_φ).
    pub sin_theta: f64,
}

/// One (n, m) term of the scalar (ascending n) stream.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C)]
struct Term {
    al: f64,
    be: f64,
    a: f64,
    b: f64,
}

/// One (n, m) term of a Clenshaw stream (descending n within an order); every coefficient is
/// multiplied by F_m · s_n and the evaluator's power-of-two scale.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
struct CTerm {
    /// ã_{n+1} (zero for n = degree).
    t: f64,
    a: f64,
    b: f64,
    /// n·a, n·b.
    na: f64,
    nb: f64,
    /// e_{n+1,m}·a_{n+1}, e_{n+1,m}·b_{n+1} (times F_m s_n): the e·Q_{n−1} terms of
    /// dP̄/dθ regrouped by Q_n.
    ea: f64,
    eb: f64,
    /// m = 1 only: −a_n^0 sqrt(n(n+1)/2), the zonal derivative through P̄_n^1.
    z: f64,
}

/// Largest degree evaluated through the Chebyshev streams (above it the Legendre Clenshaw
/// kernels run). The U-series of Q_n^m loses accuracy as the range of Q_n^m between the poles
/// and the equator grows with n and m: measured against the Legendre kernels (differences
/// relative to Σ|c|), 9e-16 at degree 20, 6e-15 at 25, 3e-14 at 31, 1.5e-12 at 40.
pub const CHEB_MAX_DEGREE: usize = 32;

/// Every order m of the expansion in Chebyshev polynomials of the second kind: with
/// Q_n^m(x) = P̄_n^m(cos θ)/sin^m θ (a polynomial of degree n − m in x = cos θ),
/// Σ_n a_nm Q_n^m(x) = Σ_k α_mk U_k(x) and likewise β_mk for the b_nm. Every U-series is
/// summed by Clenshaw's recurrence b_k = c_k + 2x b_{k+1} − b_{k+2} (value b_0): one fused
/// multiply-add and one subtraction per term, no per-term recurrence coefficient.
#[derive(Debug, Clone)]
struct ChebStreams {
    /// (α_mk, β_mk), k descending, order m at `off[m]..off[m + 1]`.
    v: Vec<[f64; 2]>,
    off: Vec<usize>,
    /// m ≥ 1: (α_mk, β_mk, δα_mk, δβ_mk), k descending from N − m + 1 (α, β zero there), with
    /// Σ δα_mk U_k = m x A_m − (1 − x²) A'_m (so Σ_n a_nm dP̄_n^m/dθ = sin^(m−1) θ Σ δα_mk U_k);
    /// order m at `goff[m]..goff[m + 1]` (`goff[0] = goff[1]`).
    g: Vec<[f64; 4]>,
    goff: Vec<usize>,
    /// m = 0 for the gradient: (α_0k, ζ_k), with Σ ζ_k U_k = −Σ_n a_n0 sqrt(n(n+1)/2) Q_n^1
    /// (dP̄_n^0/dθ = −sqrt(n(n+1)/2) sin θ Q_n^1), k descending from N.
    g0: Vec<[f64; 2]>,
}

impl ChebStreams {
    /// The streams of `c` (every coefficient times `scale`).
    fn new(c: &ShCoeffs, scale: f64) -> Self {
        let l = c.degree();
        let (mut v, mut off, mut g, mut goff) = (vec![], vec![], vec![], vec![]);
        let mut zeta = vec![0.0; l + 1];
        let mut alpha0 = vec![];
        let mut fm = P00;
        for m in 0..=l {
            fm = next_sectoral(fm, m);
            off.push(v.len());
            goff.push(g.len());
            let len = l - m + 1;
            // U-coefficients of Q_n^m for n = m, m + 1, …: Q_m^m = F_m, Q_n = α x Q_{n−1} − β Q_{n−2},
            // with x U_0 = U_1/2 and x U_k = (U_{k+1} + U_{k−1})/2
            let (mut prev, mut cur) = (vec![0.0; len + 1], vec![0.0; len + 1]);
            cur[0] = fm * scale;
            let (mut da, mut db) = (vec![0.0; len], vec![0.0; len]);
            for k in 0..len {
                let n = m + k;
                if k > 0 {
                    let (al, be) = (alpha(n, m), beta(n, m));
                    let mut next = vec![0.0; len + 1];
                    for j in 0..k {
                        next[j + 1] += 0.5 * al * cur[j];
                        if j > 0 {
                            next[j - 1] += 0.5 * al * cur[j];
                        }
                    }
                    for j in 0..=k {
                        next[j] -= be * prev[j];
                    }
                    prev = std::mem::replace(&mut cur, next);
                }
                let (a, b) = (c.a(n, m), c.b(n, m));
                let z = if m == 1 {
                    -c.a(n, 0) * ((n * (n + 1)) as f64 / 2.0).sqrt()
                } else {
                    0.0
                };
                for j in 0..=k {
                    da[j] += a * cur[j];
                    db[j] += b * cur[j];
                    zeta[j] += z * cur[j];
                }
            }
            for j in (0..len).rev() {
                v.push([da[j], db[j]]);
            }
            if m == 0 {
                alpha0 = da;
            } else {
                let (ta, tb) = (theta_series(&da, m), theta_series(&db, m));
                for j in (0..=len).rev() {
                    let (a, b) = if j < len { (da[j], db[j]) } else { (0.0, 0.0) };
                    g.push([a, b, ta[j], tb[j]]);
                }
            }
        }
        off.push(v.len());
        goff.push(g.len());
        let g0 = (0..=l).rev().map(|j| [alpha0[j], zeta[j]]).collect();
        ChebStreams {
            v,
            off,
            g,
            goff,
            g0,
        }
    }
}

/// F_m of Q_m^m = P̄_m^m / sin^m θ from F_{m−1} (F_0 = P̄_0^0; `prev` is ignored for m = 0).
fn next_sectoral(prev: f64, m: usize) -> f64 {
    match m {
        0 => P00,
        1 => P00 * sectoral_factor(1),
        _ => prev * sectoral_factor(m),
    }
}

/// U-coefficients (one more than `d`) of m x S − (1 − x²) S' for S = Σ d_k U_k, from
/// (1 − x²) U_k' = (k + 1) U_{k−1} − k x U_k and x U_k = (U_{k+1} + U_{k−1})/2: term k gives
/// (m + k)/2 to U_{k+1} and (m − k − 2)/2 to U_{k−1}.
fn theta_series(d: &[f64], m: usize) -> Vec<f64> {
    let mut e = vec![0.0; d.len() + 1];
    for (k, &dk) in d.iter().enumerate() {
        e[k + 1] += dk * (m + k) as f64 / 2.0;
        if k > 0 {
            e[k - 1] += dk * (m as f64 - k as f64 - 2.0) / 2.0;
        }
    }
    e
}

/// Evaluates one expansion at many directions.
#[derive(Debug, Clone)]
pub struct PointEvaluator {
    degree: usize,
    terms: Vec<Term>,
    offsets: Vec<usize>,
    /// −a_n^0 · sqrt(n(n+1)/2), aligned with the m = 1 stream (k = n − 1).
    zonal_d: Vec<f64>,
    /// Clenshaw streams, order m at `offsets[m]..offsets[m + 1]` (same lengths as `terms`).
    clen: Vec<CTerm>,
    /// Chebyshev streams for degrees ≤ [`CHEB_MAX_DEGREE`] (the batch kernels' fast path).
    cheb: Option<ChebStreams>,
    /// 1 / the power-of-two scale folded into `clen` and `cheb`.
    unscale: f64,
    /// Smallest |sin θ| with sin^degree θ ≥ [`FLUSH_BELOW`] (with a margin).
    s_min: f64,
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

/// Lane geometry of one batch.
#[derive(Debug, Clone, Copy)]
struct Lanes<const N: usize> {
    x: [f64; N],
    s: [f64; N],
    cp: [f64; N],
    sp: [f64; N],
}

impl<const N: usize> Lanes<N> {
    const POLE: Self = Lanes {
        x: [1.0; N],
        s: [0.0; N],
        cp: [1.0; N],
        sp: [0.0; N],
    };

    fn set(&mut self, k: usize, t: Trig) {
        self.x[k] = t.x;
        self.s[k] = t.s;
        self.cp[k] = t.cp;
        self.sp[k] = t.sp;
    }

    fn get(&self, k: usize) -> Trig {
        Trig {
            x: self.x[k],
            s: self.s[k],
            cp: self.cp[k],
            sp: self.sp[k],
        }
    }

    fn half(&self, h: usize) -> Lanes<WG> {
        let mut l = Lanes::<WG>::POLE;
        l.x.copy_from_slice(&self.x[h * WG..(h + 1) * WG]);
        l.s.copy_from_slice(&self.s[h * WG..(h + 1) * WG]);
        l.cp.copy_from_slice(&self.cp[h * WG..(h + 1) * WG]);
        l.sp.copy_from_slice(&self.sp[h * WG..(h + 1) * WG]);
        l
    }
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
    trig_from_unit(x, y, z, x.hypot(y))
}

/// The direction of the unit vector (x, y, z) with s = sqrt(x² + y²) (the pole when s = 0).
#[inline(always)]
fn trig_from_unit(x: f64, y: f64, z: f64, s: f64) -> Trig {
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

/// Lane geometry of [`LANES`] angle pairs (lane sine and cosine when every angle is within
/// the reduction's range, libm otherwise).
#[inline(always)]
#[allow(clippy::extra_unused_type_parameters)] // the dispatch macro passes one
fn lanes_from_angles_impl<F: MulAdd>(theta: &[f64; W], phi: &[f64; W], out: &mut Lanes<W>) {
    if trig::in_range(theta) && trig::in_range(phi) {
        trig::sin_cos_lanes(theta, &mut out.s, &mut out.x);
        trig::sin_cos_lanes(phi, &mut out.sp, &mut out.cp);
    } else {
        for k in 0..W {
            let (x, s, cp, sp) = {
                let t = trig_from_angles(theta[k], phi[k]);
                (t.x, t.s, t.cp, t.sp)
            };
            out.x[k] = x;
            out.s[k] = s;
            out.cp[k] = cp;
            out.sp[k] = sp;
        }
    }
}

crate::dispatch_kernel!(fn lanes_from_angles(theta: &[f64; W], phi: &[f64; W], out: &mut Lanes<W>) => lanes_from_angles_impl);

impl PointEvaluator {
    /// Packs the recurrence coefficients with the expansion `c` once (per-order Clenshaw streams).
    pub fn new(c: &ShCoeffs) -> Self {
        let l = c.degree();
        let mut terms = Vec::with_capacity((l + 1) * (l + 2) / 2);
        let mut offsets = Vec::with_capacity(l + 2);
        for m in 0..=l {
            offsets.push(terms.len());
            for n in m..=l {
                terms.push(Term {
                    al: if n == m { 0.0 } else { alpha(n, m) },
                    be: beta(n, m),
                    a: c.a(n, m),
                    b: c.b(n, m),
                });
            }
        }
        offsets.push(terms.len());
        let zonal_d: Vec<f64> = (1..=l.max(1))
            .map(|n| {
                if n <= l {
                    -c.a(n, 0) * ((n * (n + 1)) as f64 / 2.0).sqrt()
                } else {
                    0.0
                }
            })
            .collect();
        let cmax = terms
            .iter()
            .map(|t| t.a.abs().max(t.b.abs()))
            .chain(zonal_d.iter().map(|z| z.abs()))
            .fold(0.0, f64::max);
        // 2^−e with 2^(e−1) ≤ cmax < 2^e: exact scaling, largest coefficient in [0.5, 1)
        let (scale, unscale) = if cmax > 0.0 && cmax.is_finite() {
            let e = cmax.log2().floor() as i32 + 1;
            (2f64.powi(-e), 2f64.powi(e))
        } else {
            (1.0, 1.0)
        };
        let mut clen = vec![CTerm::default(); terms.len()];
        let mut sn = vec![0.0; l + 2];
        // F_m: Q_m^m = F_m sin^(m−1) θ for m ≥ 1, P̄_0^0 = F_0
        let mut fm = P00;
        for m in 0..=l {
            fm = next_sectoral(fm, m);
            let len = l - m + 1;
            for k in 0..len {
                let n = m + k;
                sn[k] = if k < 2 { 1.0 } else { beta(n, m) * sn[k - 2] };
            }
            let at = |k: usize| -> f64 {
                // ã_{m+k} = α s_{n−1}/s_n
                let n = m + k;
                alpha(n, m) * sn[k - 1] / sn[k]
            };
            let base = offsets[m];
            for k in 0..len {
                let n = m + k;
                let f = fm * sn[k] * scale;
                let (a, b) = (c.a(n, m), c.b(n, m));
                let (a1, b1, e1) = if n < l {
                    (c.a(n + 1, m), c.b(n + 1, m), deriv_e(n + 1, m))
                } else {
                    (0.0, 0.0, 0.0)
                };
                let nf = n as f64;
                clen[base + (len - 1 - k)] = CTerm {
                    t: if n < l { at(k + 1) } else { 0.0 },
                    a: a * f,
                    b: b * f,
                    na: nf * a * f,
                    nb: nf * b * f,
                    ea: e1 * a1 * f,
                    eb: e1 * b1 * f,
                    z: if m == 1 { zonal_d[k] * f } else { 0.0 },
                };
            }
        }
        PointEvaluator {
            degree: l,
            cheb: (l <= CHEB_MAX_DEGREE).then(|| ChebStreams::new(c, scale)),
            terms,
            offsets,
            zonal_d,
            clen,
            unscale,
            s_min: if l == 0 {
                0.0
            } else {
                (FLUSH_BELOW.ln() / l as f64).exp() * 1.01
            },
            coeffs: c.clone(),
        }
    }

    /// The same evaluator without the Chebyshev streams: the batch calls run the Legendre
    /// Clenshaw kernels at every degree (for benchmarks and cross-checks of the two forms).
    #[doc(hidden)]
    pub fn legendre_only(mut self) -> Self {
        self.cheb = None;
        self
    }

    /// Degree N of the expansion.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// The expansion evaluated.
    pub fn coeffs(&self) -> &ShCoeffs {
        &self.coeffs
    }

    /// r(θ, φ).
    pub fn eval(&self, theta: f64, phi: f64) -> f64 {
        let mut out = [0.0];
        self.eval_batch(&[(theta, phi)], &mut out);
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
        self.eval_dirs(&[v], &mut out);
        out[0]
    }

    /// r at many (θ, φ).
    pub fn eval_batch(&self, dirs: &[(f64, f64)], out: &mut [f64]) {
        for_batches(dirs, out, angle_lanes, |l, o| self.value_lanes(l, o));
    }

    /// r at many direction vectors (body frame; need not be normalised).
    pub fn eval_dirs(&self, dirs: &[[f64; 3]], out: &mut [f64]) {
        for_batches(dirs, out, vector_lanes, |l, o| self.value_lanes(l, o));
    }

    /// r and gradient at many (θ, φ).
    pub fn eval_grad_batch(&self, dirs: &[(f64, f64)], out: &mut [RGrad]) {
        for_batches(dirs, out, angle_lanes, |l, o| self.grad_lanes(l, o));
    }

    /// r and gradient (∂/∂θ, ∂/∂φ) at many direction vectors (body frame; need not be
    /// normalised).
    pub fn eval_grad_dirs(&self, dirs: &[[f64; 3]], out: &mut [RGrad]) {
        for_batches(dirs, out, vector_lanes, |l, o| self.grad_lanes(l, o));
    }

    /// Values at up to [`LANES`] lanes (`out.len()` of them).
    fn value_lanes(&self, lanes: &Lanes<W>, out: &mut [f64]) {
        let n = out.len();
        if let Some(ch) = &self.cheb {
            let mut r = [0.0; W];
            cheb_value(self.degree, ch, lanes, &mut r);
            for k in 0..n {
                out[k] = r[k] * self.unscale;
            }
        } else if self.degree <= FAST_PATH_MAX_DEGREE {
            let mut r = [0.0; W];
            let flush = !self.no_flush(&lanes.s);
            clenshaw_value(self.degree, &self.clen, &self.offsets, lanes, flush, &mut r);
            for k in 0..n {
                out[k] = r[k] * self.unscale;
            }
        } else {
            for k in 0..n {
                out[k] = self.eval_extended(lanes.get(k)).r;
            }
        }
    }

    /// True when sin^degree θ ≥ [`FLUSH_BELOW`] in every lane (nothing to flush).
    #[inline]
    fn no_flush<const N: usize>(&self, s: &[f64; N]) -> bool {
        s.iter().all(|&v| v.abs() >= self.s_min)
    }

    /// Values and gradients at up to [`LANES`] lanes (`out.len()` of them).
    fn grad_lanes(&self, lanes: &Lanes<W>, out: &mut [RGrad]) {
        let (r, dt, dp) = self.grad_arrays(lanes, out.len());
        for k in 0..out.len() {
            out[k] = RGrad {
                r: r[k],
                dr_dtheta: dt[k],
                dr_dphi: dp[k],
            };
        }
    }

    /// (r, ∂r/∂θ, ∂r/∂φ) at the first `n` lanes (unscaled; the other lanes are unspecified).
    #[inline]
    fn grad_arrays(&self, lanes: &Lanes<W>, n: usize) -> ([f64; W], [f64; W], [f64; W]) {
        let (mut r, mut dt, mut dp) = ([0.0; W], [0.0; W], [0.0; W]);
        if let Some(ch) = &self.cheb {
            cheb_grad(self.degree, ch, lanes, &mut r, &mut dt, &mut dp);
        } else if self.degree <= FAST_PATH_MAX_DEGREE {
            for h in 0..n.div_ceil(WG) {
                let half = lanes.half(h);
                let (mut hr, mut ht, mut hp) = ([0.0; WG], [0.0; WG], [0.0; WG]);
                let kernel = if self.no_flush(&half.s) {
                    clenshaw_grad_plain
                } else {
                    clenshaw_grad_flush
                };
                kernel(
                    self.degree,
                    &self.clen,
                    &self.offsets,
                    &half,
                    &mut hr,
                    &mut ht,
                    &mut hp,
                );
                r[h * WG..(h + 1) * WG].copy_from_slice(&hr);
                dt[h * WG..(h + 1) * WG].copy_from_slice(&ht);
                dp[h * WG..(h + 1) * WG].copy_from_slice(&hp);
            }
        } else {
            for k in 0..n {
                let g = self.eval_extended(lanes.get(k));
                (r[k], dt[k], dp[k]) = (g.r, g.dr_dtheta, g.dr_dphi);
            }
            return (r, dt, dp);
        }
        for k in 0..W {
            r[k] *= self.unscale;
            dt[k] *= self.unscale;
            dp[k] *= self.unscale;
        }
        (r, dt, dp)
    }

    /// The surface at many direction vectors (body frame, any length): r, the point r·û, the
    /// outward unit normal (r û − ∇_S r)/|r û − ∇_S r| with ∇_S r = r_θ θ̂ + (r_φ / sin θ) φ̂, and
    /// |∇_S r|, from the same lane geometry as the values (one pass of divisions and square
    /// roots per batch, vectorised). At a pole (`sin_theta` = 0) ∇_S r is taken as r_θ θ̂ only
    /// (r_φ/sin θ undefined): callers that need the pole's gradient evaluate it there apart.
    pub fn eval_surface_dirs(&self, dirs: &[[f64; 3]], out: &mut [SurfacePoint]) {
        for_batches(dirs, out, vector_lanes, |l, o| {
            let (r, dt, dp) = self.grad_arrays(l, o.len());
            let mut sf = SurfaceLanes::default();
            surface_lanes(l, &r, &dt, &dp, &mut sf);
            for k in 0..o.len() {
                o[k] = SurfacePoint {
                    r: r[k],
                    point: [sf.px[k], sf.py[k], sf.pz[k]],
                    normal: [sf.nx[k], sf.ny[k], sf.nz[k]],
                    grad_norm: sf.gn[k],
                    sin_theta: l.s[k],
                };
            }
        });
    }

    /// The same sums by the forward recurrence of `terms` (the layout the scalar paths use),
    /// one direction at a time: an independent check of the Clenshaw kernels.
    pub fn eval_grad_forward(&self, theta: f64, phi: f64) -> RGrad {
        let t = trig_from_angles(theta, phi);
        let (x, s) = (t.x, t.s);
        let (mut r, mut dth, mut dph) = (0.0, 0.0, 0.0);
        self.walk_scalar(t, |m, k, tm, cur, prev, cm, sm| {
            let (va, vb) = (cm * tm.a + sm * tm.b, -sm * tm.a + cm * tm.b);
            if m == 0 {
                r += tm.a * cur;
            } else {
                let n = m + k;
                r += s * cur * va;
                dth += (n as f64 * x * cur - deriv_e(n, m) * prev) * va;
                dph += m as f64 * s * cur * vb;
                if m == 1 {
                    dth += s * self.zonal_d[k] * cur;
                }
            }
        });
        RGrad {
            r,
            dr_dtheta: dth,
            dr_dphi: dph,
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
                let n = m + k;
                let (nf, e) = (n as f64, deriv_e(n, m));
                let q = cur.to_f64();
                let qp = prev.to_f64();
                sa += tm.a * q;
                sb += tm.b * q;
                na += nf * tm.a * q;
                nb += nf * tm.b * q;
                ea += e * tm.a * qp;
                eb += e * tm.b * qp;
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

/// Every basis function Ȳ_n^m at the direction `d` (any length), in the degree-ordered layout
/// `out[n² + n + m]` (m < 0: the sin function of order |m|), with `table` of the degree wanted
/// and `p` its scratch of `tri_len(degree)` values: the rows of least-squares fits.
pub fn basis_values(table: &super::LegendreTable, d: [f64; 3], p: &mut [f64], out: &mut [f64]) {
    use super::coeffs::tri_index;
    let n = table.lmax();
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let rho = (d[0] * d[0] + d[1] * d[1]).sqrt();
    table.compute_values(d[2] / len, rho / len, p);
    let phi = d[1].atan2(d[0]);
    let (s1, c1) = phi.sin_cos();
    let (mut c, mut s) = (1.0, 0.0);
    for m in 0..=n {
        for l in m..=n {
            let pv = p[tri_index(l, m)];
            out[l * l + l + m] = pv * c;
            if m > 0 {
                out[l * l + l - m] = pv * s;
            }
        }
        let nc = c * c1 - s * s1;
        s = s * c1 + c * s1;
        c = nc;
    }
}

/// `kernel` over `dirs` in batches of [`LANES`] (lanes made by `lanes_of`), one output per
/// direction.
#[inline(always)]
fn for_batches<D, T>(
    dirs: &[D],
    out: &mut [T],
    lanes_of: fn(&[D], &mut Lanes<W>),
    mut kernel: impl FnMut(&Lanes<W>, &mut [T]),
) {
    assert_eq!(dirs.len(), out.len(), "one output per direction");
    let mut lanes = Lanes::<W>::POLE;
    for (cd, co) in dirs.chunks(W).zip(out.chunks_mut(W)) {
        lanes_of(cd, &mut lanes);
        kernel(&lanes, co);
    }
}

/// Point, normal and |∇_S r| of every lane, struct of arrays.
#[derive(Default)]
struct SurfaceLanes {
    px: [f64; W],
    py: [f64; W],
    pz: [f64; W],
    nx: [f64; W],
    ny: [f64; W],
    nz: [f64; W],
    gn: [f64; W],
}

/// Surface point r û, normal ∝ r û − ∇_S r and |∇_S r| from r, r_θ, r_φ at every lane, with
/// û = (s cos φ, s sin φ, cos θ), θ̂ = (cos θ cos φ, cos θ sin φ, −s), φ̂ = (−sin φ, cos φ, 0)
/// (s = sin θ; r_φ is dropped where s = 0). Vectorised over the lanes; the rare lane whose
/// |∇_S r|² or normal length² lies outside [1e-290, 1e290] is redone by `hypot`.
#[inline(always)]
#[allow(clippy::extra_unused_type_parameters)] // the dispatch macro passes one
fn surface_lanes_impl<F: MulAdd>(
    g: &Lanes<W>,
    r: &[f64; W],
    dt: &[f64; W],
    dp: &[f64; W],
    o: &mut SurfaceLanes,
) {
    let mut ok = true;
    for k in 0..W {
        let (s, ct, cp, sp) = (g.s[k], g.x[k], g.cp[k], g.sp[k]);
        let u = [s * cp, s * sp, ct];
        let gp = if s > 0.0 { dp[k] / s } else { 0.0 };
        let t = dt[k];
        let grad = [t * (ct * cp) - gp * sp, t * (ct * sp) + gp * cp, -(t * s)];
        let g2 = t * t + gp * gp;
        let rr = r[k];
        let n = [
            rr * u[0] - grad[0],
            rr * u[1] - grad[1],
            rr * u[2] - grad[2],
        ];
        let l2 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
        ok &= (g2 == 0.0 || (1e-290..=1e290).contains(&g2)) && (1e-290..=1e290).contains(&l2);
        let l = l2.sqrt();
        o.px[k] = rr * u[0];
        o.py[k] = rr * u[1];
        o.pz[k] = rr * u[2];
        o.nx[k] = n[0] / l;
        o.ny[k] = n[1] / l;
        o.nz[k] = n[2] / l;
        o.gn[k] = g2.sqrt();
    }
    if !ok {
        for k in 0..W {
            let (s, ct, cp, sp) = (g.s[k], g.x[k], g.cp[k], g.sp[k]);
            let gp = if s > 0.0 { dp[k] / s } else { 0.0 };
            let t = dt[k];
            let grad = [t * (ct * cp) - gp * sp, t * (ct * sp) + gp * cp, -(t * s)];
            let n = [
                r[k] * s * cp - grad[0],
                r[k] * s * sp - grad[1],
                r[k] * ct - grad[2],
            ];
            let l = n[0].hypot(n[1]).hypot(n[2]);
            o.nx[k] = n[0] / l;
            o.ny[k] = n[1] / l;
            o.nz[k] = n[2] / l;
            o.gn[k] = t.hypot(gp);
        }
    }
}

crate::dispatch_kernel!(fn surface_lanes(g: &Lanes<W>, r: &[f64; W], dt: &[f64; W], dp: &[f64; W], o: &mut SurfaceLanes) => surface_lanes_impl);

/// Lane geometry of up to [`LANES`] direction vectors (unused lanes at the pole), all lanes at
/// once (vectorised: the same operations as [`trig_from_unit`] per lane, so the same bits).
/// Squared norms in [1e-290, 1e290] go through plain square roots (no libm call); others, and
/// NaN, through [`trig_from_vector`]'s `hypot`.
#[inline(always)]
#[allow(clippy::extra_unused_type_parameters)] // the dispatch macro passes one
fn vector_lanes_impl<F: MulAdd>(dirs: &[[f64; 3]], lanes: &mut Lanes<W>) {
    let (mut vx, mut vy, mut vz) = ([0.0; W], [0.0; W], [1.0; W]);
    for (k, d) in dirs.iter().take(W).enumerate() {
        vx[k] = d[0];
        vy[k] = d[1];
        vz[k] = d[2];
    }
    let mut ok = true;
    for k in 0..W {
        let n2 = vx[k] * vx[k] + vy[k] * vy[k] + vz[k] * vz[k];
        ok &= (1e-290..=1e290).contains(&n2);
        let inv = 1.0 / n2.sqrt();
        let (x, y, z) = (vx[k] * inv, vy[k] * inv, vz[k] * inv);
        let s = (x * x + y * y).sqrt();
        let pos = s > 0.0;
        lanes.x[k] = if pos { z } else { 1f64.copysign(z) };
        lanes.s[k] = if pos { s } else { 0.0 };
        lanes.cp[k] = if pos { x / s } else { 1.0 };
        lanes.sp[k] = if pos { y / s } else { 0.0 };
    }
    if !ok {
        for (k, d) in dirs.iter().take(W).enumerate() {
            let n2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            if !(1e-290..=1e290).contains(&n2) {
                lanes.set(k, trig_from_vector(*d));
            }
        }
    }
}

crate::dispatch_kernel!(fn vector_lanes(dirs: &[[f64; 3]], lanes: &mut Lanes<W>) => vector_lanes_impl);

/// Angle pairs into lane geometry (padding lanes sit at the pole; every lane is written).
#[inline]
fn angle_lanes(dirs: &[(f64, f64)], lanes: &mut Lanes<W>) {
    let (mut th, mut ph) = ([0.0; W], [0.0; W]);
    for (k, d) in dirs.iter().enumerate() {
        th[k] = d.0;
        ph[k] = d.1;
    }
    lanes_from_angles(&th, &ph, lanes);
}

/// sin^m θ for the next order: `p *= s`, flushed to zero below [`FLUSH_BELOW`]; false when every
/// lane is zero (then so are all higher orders).
#[inline(always)]
fn next_power<const N: usize>(p: &mut [f64; N], s: &[f64; N]) -> bool {
    let mut any = false;
    for k in 0..N {
        let v = p[k] * s[k];
        let keep = v.abs() >= FLUSH_BELOW;
        p[k] = if keep { v } else { 0.0 };
        any |= keep;
    }
    any
}

/// cos (m+1)φ, sin (m+1)φ from cos mφ, sin mφ.
#[inline(always)]
fn rotate<const N: usize>(cm: &mut [f64; N], sm: &mut [f64; N], cp: &[f64; N], sp: &[f64; N]) {
    for k in 0..N {
        let c2 = cm[k] * cp[k] - sm[k] * sp[k];
        sm[k] = sm[k] * cp[k] + cm[k] * sp[k];
        cm[k] = c2;
    }
}

/// `w · v`, or 0 where the weight `w` was flushed to zero (v may then be infinite).
#[inline(always)]
fn weighted(w: f64, v: f64) -> f64 {
    if w == 0.0 { 0.0 } else { w * v }
}

/// Clenshaw sums Σ_n c_n U_n of one order for `C` coefficient sets at once (`C` = 1: the
/// a-sums, 2: a and b): `b_n = c_n + ã_{n+1} x b_{n+1} − b_{n+2}`, two terms per trip so that
/// the running pair changes roles instead of being copied.
#[inline(always)]
fn clenshaw_sums<F: MulAdd, const N: usize, const C: usize>(
    tm: &[CTerm],
    x: &[f64; N],
) -> [[f64; N]; C] {
    let coef = |t: &CTerm, i: usize| if i == 0 { t.a } else { t.b };
    let mut u = [[0.0; N]; C];
    let mut v = [[0.0; N]; C];
    for i in 0..C {
        u[i] = [coef(&tm[0], i); N];
    }
    // u = b_{n+1}, v = b_{n+2}
    let rest = &tm[1..];
    let mut pairs = rest.chunks_exact(2);
    for p in &mut pairs {
        let (t0, t1) = (&p[0], &p[1]);
        for k in 0..N {
            let tx = t0.t * x[k];
            for i in 0..C {
                v[i][k] = F::fma(tx, u[i][k], coef(t0, i) - v[i][k]);
            }
            let tx = t1.t * x[k];
            for i in 0..C {
                u[i][k] = F::fma(tx, v[i][k], coef(t1, i) - u[i][k]);
            }
        }
    }
    if let [t0] = pairs.remainder() {
        for k in 0..N {
            let tx = t0.t * x[k];
            for i in 0..C {
                let nb = F::fma(tx, u[i][k], coef(t0, i) - v[i][k]);
                u[i][k] = nb;
            }
        }
    }
    u
}

/// Σ_m sin^m θ (cos mφ A_m + sin mφ B_m) with A_m, B_m by Clenshaw over each order's stream.
/// `FLUSH`: sin^m θ may fall below [`FLUSH_BELOW`] in some lane (flushed, with an early stop);
/// without it sin^m θ cos mφ and sin^m θ sin mφ are rotated together.
#[inline(always)]
fn clenshaw_value_impl<F: MulAdd, const FLUSH: bool>(
    l: usize,
    terms: &[CTerm],
    offsets: &[usize],
    g: &Lanes<W>,
    r: &mut [f64; W],
) {
    let x = &g.x;
    let [mut acc] = clenshaw_sums::<F, W, 1>(&terms[offsets[0]..offsets[1]], x);
    let (mut sc, mut ss) = ([0.0; W], [0.0; W]);
    for k in 0..W {
        sc[k] = g.s[k] * g.cp[k];
        ss[k] = g.s[k] * g.sp[k];
    }
    // FLUSH: cos mφ, sin mφ and p = sin^m θ; else sin^m θ cos mφ, sin^m θ sin mφ
    let (mut cm, mut sm) = if FLUSH { (g.cp, g.sp) } else { (sc, ss) };
    let mut p = g.s;
    for m in 1..=l {
        if m > 1 {
            if FLUSH {
                if !next_power(&mut p, &g.s) {
                    break;
                }
                rotate(&mut cm, &mut sm, &g.cp, &g.sp);
            } else {
                rotate(&mut cm, &mut sm, &sc, &ss);
            }
        }
        let [a, b] = clenshaw_sums::<F, W, 2>(&terms[offsets[m]..offsets[m + 1]], x);
        for k in 0..W {
            if FLUSH {
                acc[k] += weighted(p[k], F::fma(cm[k], a[k], sm[k] * b[k]));
            } else {
                acc[k] = F::fma(cm[k], a[k], F::fma(sm[k], b[k], acc[k]));
            }
        }
    }
    *r = acc;
}

/// [`clenshaw_value_impl`] with or without flushing (`flush`, decided per batch).
#[inline(always)]
fn clenshaw_value_any_impl<F: MulAdd>(
    l: usize,
    terms: &[CTerm],
    offsets: &[usize],
    g: &Lanes<W>,
    flush: bool,
    r: &mut [f64; W],
) {
    if flush {
        clenshaw_value_impl::<F, true>(l, terms, offsets, g, r)
    } else {
        clenshaw_value_impl::<F, false>(l, terms, offsets, g, r)
    }
}

/// Values and (∂/∂θ, ∂/∂φ) at [`WG`] lanes, any sin θ (flushing): per order the sums A, B of
/// the values and DA, DB of dQ/dθ (coefficient x·n·c_n − e_{n+1} c_{n+1} per lane), and for
/// m = 1 the zonal derivative Z.
#[inline(always)]
fn clenshaw_grad_flush_impl<F: MulAdd>(
    l: usize,
    terms: &[CTerm],
    offsets: &[usize],
    g: &Lanes<WG>,
    r: &mut [f64; WG],
    dt: &mut [f64; WG],
    dp: &mut [f64; WG],
) {
    const N: usize = WG;
    let x = &g.x;
    let [a0] = clenshaw_sums::<F, N, 1>(&terms[offsets[0]..offsets[1]], x);
    let (mut ar, mut at, mut ap) = (a0, [0.0; N], [0.0; N]);
    let (mut cm, mut sm) = (g.cp, g.sp);
    // q = sin^(m−1) θ (weight of the Q sums), p = sin^m θ
    let mut q = [1.0; N];
    let mut p = g.s;
    for m in 1..=l {
        if m > 1 {
            q = p;
            if !next_power(&mut p, &g.s) && q.iter().all(|&v| v == 0.0) {
                break;
            }
            rotate(&mut cm, &mut sm, &g.cp, &g.sp);
        }
        let tm = &terms[offsets[m]..offsets[m + 1]];
        let [a1, b1, da1, db1, z1] = if m == 1 {
            grad_column::<F, true>(tm, x)
        } else {
            grad_column::<F, false>(tm, x)
        };
        let mf = m as f64;
        for k in 0..N {
            ar[k] += weighted(p[k], F::fma(cm[k], a1[k], sm[k] * b1[k]));
            at[k] += weighted(q[k], F::fma(cm[k], da1[k], sm[k] * db1[k]));
            ap[k] += weighted(p[k], mf * F::fma(cm[k], b1[k], -(sm[k] * a1[k])));
            if m == 1 {
                at[k] += weighted(p[k], z1[k]);
            }
        }
    }
    *r = ar;
    *dt = at;
    *dp = ap;
}

/// One Clenshaw step of the gradient kernel's five sums: `v ← ã x u + c − v`, with c = a, b
/// (values), x·n·a − e·a, x·n·b − e·b (dQ/dθ) and z (zonal, when `ZONAL`).
#[inline(always)]
fn grad_step<F: MulAdd, const ZONAL: bool>(
    t: &CTerm,
    x: &[f64; WG],
    u: &[[f64; WG]; 5],
    v: &mut [[f64; WG]; 5],
) {
    for k in 0..WG {
        let tx = t.t * x[k];
        let ca = F::fma(x[k], t.na, -t.ea);
        let cb = F::fma(x[k], t.nb, -t.eb);
        v[0][k] = F::fma(tx, u[0][k], t.a - v[0][k]);
        v[1][k] = F::fma(tx, u[1][k], t.b - v[1][k]);
        v[2][k] = F::fma(tx, u[2][k], ca - v[2][k]);
        v[3][k] = F::fma(tx, u[3][k], cb - v[3][k]);
        if ZONAL {
            v[4][k] = F::fma(tx, u[4][k], t.z - v[4][k]);
        }
    }
}

/// The Clenshaw sums of one order for the gradient kernel: [A, B, DA, DB, Z] (Z only when
/// `ZONAL`, the m = 1 order).
#[inline(always)]
fn grad_column<F: MulAdd, const ZONAL: bool>(tm: &[CTerm], x: &[f64; WG]) -> [[f64; WG]; 5] {
    let t0 = &tm[0];
    let mut u = [[t0.a; WG], [t0.b; WG], [0.0; WG], [0.0; WG], [t0.z; WG]];
    for k in 0..WG {
        u[2][k] = F::fma(x[k], t0.na, -t0.ea);
        u[3][k] = F::fma(x[k], t0.nb, -t0.eb);
    }
    let mut v = [[0.0; WG]; 5];
    let mut pairs = tm[1..].chunks_exact(2);
    for p in &mut pairs {
        grad_step::<F, ZONAL>(&p[0], x, &u, &mut v);
        grad_step::<F, ZONAL>(&p[1], x, &v, &mut u);
    }
    if let [t] = pairs.remainder() {
        grad_step::<F, ZONAL>(t, x, &u, &mut v);
        return v;
    }
    u
}

/// One Clenshaw step for `C` sums and their x-derivatives: `v ← ã x u + c − v` and
/// `v' ← ã x u' + ã u − v'` (the recurrence differentiated in x).
#[inline(always)]
fn clenshaw_step_d<F: MulAdd, const N: usize, const C: usize>(
    t: &CTerm,
    x: &[f64; N],
    u: &[[f64; N]; C],
    ud: &[[f64; N]; C],
    v: &mut [[f64; N]; C],
    vd: &mut [[f64; N]; C],
) {
    for k in 0..N {
        let tx = t.t * x[k];
        for i in 0..C {
            let c = if i == 0 { t.a } else { t.b };
            vd[i][k] = F::fma(tx, ud[i][k], F::fma(t.t, u[i][k], -vd[i][k]));
            v[i][k] = F::fma(tx, u[i][k], c - v[i][k]);
        }
    }
}

/// Clenshaw sums S = Σ c_n U_n of one order and their derivatives dS/dx, for `C` coefficient
/// sets (1: a, 2: a and b).
#[inline(always)]
fn clenshaw_sums_d<F: MulAdd, const N: usize, const C: usize>(
    tm: &[CTerm],
    x: &[f64; N],
) -> ([[f64; N]; C], [[f64; N]; C]) {
    let mut u = [[0.0; N]; C];
    for i in 0..C {
        u[i] = [if i == 0 { tm[0].a } else { tm[0].b }; N];
    }
    let (mut ud, mut v, mut vd) = ([[0.0; N]; C], [[0.0; N]; C], [[0.0; N]; C]);
    let mut pairs = tm[1..].chunks_exact(2);
    for p in &mut pairs {
        clenshaw_step_d::<F, N, C>(&p[0], x, &u, &ud, &mut v, &mut vd);
        clenshaw_step_d::<F, N, C>(&p[1], x, &v, &vd, &mut u, &mut ud);
    }
    if let [t] = pairs.remainder() {
        clenshaw_step_d::<F, N, C>(t, x, &u, &ud, &mut v, &mut vd);
        return (v, vd);
    }
    (u, ud)
}

/// Values and gradients at [`WG`] lanes where nothing is flushed. With P̄_n^m = sin^m θ F_m
/// s_n U_n(cos θ) and S = Σ c_n U_n: Σ c_n dP̄_n^m/dθ = sin^(m−1) θ (m cos θ S − sin²θ dS/dx)
/// (the factors F_m s_n are in the coefficients); q cos mφ, q sin mφ with q = sin^(m−1) θ are
/// rotated together.
#[inline(always)]
fn clenshaw_grad_plain_impl<F: MulAdd>(
    l: usize,
    terms: &[CTerm],
    offsets: &[usize],
    g: &Lanes<WG>,
    r: &mut [f64; WG],
    dt: &mut [f64; WG],
    dp: &mut [f64; WG],
) {
    const N: usize = WG;
    let x = &g.x;
    let ([s0], [d0]) = clenshaw_sums_d::<F, N, 1>(&terms[offsets[0]..offsets[1]], x);
    let (mut ar, mut at, mut ap) = (s0, [0.0; N], [0.0; N]);
    let (mut sc, mut ss, mut s2) = ([0.0; N], [0.0; N], [0.0; N]);
    for k in 0..N {
        at[k] = -g.s[k] * d0[k];
        sc[k] = g.s[k] * g.cp[k];
        ss[k] = g.s[k] * g.sp[k];
        s2[k] = g.s[k] * g.s[k];
    }
    let (mut cq, mut sq) = (g.cp, g.sp);
    for m in 1..=l {
        if m > 1 {
            rotate(&mut cq, &mut sq, &sc, &ss);
        }
        let ([a, b], [da, db]) = clenshaw_sums_d::<F, N, 2>(&terms[offsets[m]..offsets[m + 1]], x);
        let mf = m as f64;
        for k in 0..N {
            let s = g.s[k];
            let v = F::fma(cq[k], a[k], sq[k] * b[k]);
            let d = F::fma(cq[k], da[k], sq[k] * db[k]);
            ar[k] = F::fma(s, v, ar[k]);
            at[k] = F::fma(mf * x[k], v, F::fma(-s2[k], d, at[k]));
            ap[k] = F::fma(mf * s, F::fma(cq[k], b[k], -(sq[k] * a[k])), ap[k]);
        }
    }
    *r = ar;
    *dt = at;
    *dp = ap;
}

crate::dispatch_kernel!(fn clenshaw_value(l: usize, terms: &[CTerm], offsets: &[usize], g: &Lanes<W>, flush: bool, r: &mut [f64; W]) => clenshaw_value_any_impl);
crate::dispatch_kernel!(fn clenshaw_grad_plain(l: usize, terms: &[CTerm], offsets: &[usize], g: &Lanes<WG>, r: &mut [f64; WG], dt: &mut [f64; WG], dp: &mut [f64; WG]) => clenshaw_grad_plain_impl);
crate::dispatch_kernel!(fn clenshaw_grad_flush(l: usize, terms: &[CTerm], offsets: &[usize], g: &Lanes<WG>, r: &mut [f64; WG], dt: &mut [f64; WG], dp: &mut [f64; WG]) => clenshaw_grad_flush_impl);

/// Clenshaw sums of `C` U-series at once (coefficients `tm`, k descending) at the lanes of
/// `y` = 2 cos θ: b_k = c_k + y b_{k+1} − b_{k+2}, two terms per trip (the running pair swaps
/// roles).
#[inline(always)]
fn cheb_sums<V: Vf, const NV: usize, const C: usize>(tm: &[[f64; C]], y: &[V; NV]) -> [[V; NV]; C] {
    let mut u = [[V::splat(0.0); NV]; C];
    let mut v = u;
    for i in 0..C {
        u[i] = [V::splat(tm[0][i]); NV];
    }
    let mut pairs = tm[1..].chunks_exact(2);
    for p in &mut pairs {
        for i in 0..C {
            let c = V::splat(p[0][i]);
            for j in 0..NV {
                v[i][j] = y[j].fma(u[i][j], c.sub(v[i][j]));
            }
        }
        for i in 0..C {
            let c = V::splat(p[1][i]);
            for j in 0..NV {
                u[i][j] = y[j].fma(v[i][j], c.sub(u[i][j]));
            }
        }
    }
    if let [t] = pairs.remainder() {
        for i in 0..C {
            let c = V::splat(t[i]);
            for j in 0..NV {
                u[i][j] = y[j].fma(u[i][j], c.sub(v[i][j]));
            }
        }
    }
    u
}

/// r at `NV · V::LANES` lanes from the Chebyshev streams: with A_m, B_m the U-sums of order m
/// and z = sin θ e^{iφ}, r = Re Σ_m (A_m − i B_m) z^m, summed by Horner's rule in z from the
/// highest order down (sin^m θ cos mφ and sin^m θ sin mφ never formed; tiny sin θ underflows
/// harmlessly since every A_m, B_m is a bounded polynomial value).
#[inline(always)]
fn cheb_value_impl<V: Vf, const NV: usize>(
    l: usize,
    ch: &ChebStreams,
    g: &Lanes<W>,
    r: &mut [f64; W],
) {
    let w = V::LANES;
    let zero = [V::splat(0.0); NV];
    let (mut y, mut zr, mut zi) = (zero, zero, zero);
    for j in 0..NV {
        let x = V::load(&g.x[j * w..]);
        let s = V::load(&g.s[j * w..]);
        y[j] = x.add(x);
        zr[j] = s.mul(V::load(&g.cp[j * w..]));
        zi[j] = s.mul(V::load(&g.sp[j * w..]));
    }
    let (mut wr, mut wi) = (zero, zero);
    for m in (1..=l).rev() {
        let [a, b] = cheb_sums::<V, NV, 2>(&ch.v[ch.off[m]..ch.off[m + 1]], &y);
        for j in 0..NV {
            let re = wr[j].fma(zr[j], a[j].sub(wi[j].mul(zi[j])));
            wi[j] = wr[j].fma(zi[j], wi[j].mul(zr[j]).sub(b[j]));
            wr[j] = re;
        }
    }
    let [a0, _] = cheb_sums::<V, NV, 2>(&ch.v[ch.off[0]..ch.off[1]], &y);
    for j in 0..NV {
        wr[j]
            .fma(zr[j], a0[j].sub(wi[j].mul(zi[j])))
            .store(&mut r[j * w..]);
    }
}

/// r and (∂r/∂θ, ∂r/∂φ) at the [`LANES`] lanes, `NV · V::LANES` at a time, from the Chebyshev
/// streams: per order the U-sums of the values (A, B) and of the θ-derivative polynomials
/// m x S − sin²θ S' (Σ_n c_n dP̄_n^m/dθ = sin^(m−1) θ times that); q cos mφ, q sin mφ with
/// q = sin^(m−1) θ are rotated together.
#[inline(always)]
fn cheb_grad_impl<V: Vf, const NV: usize>(
    l: usize,
    ch: &ChebStreams,
    g: &Lanes<W>,
    r: &mut [f64; W],
    dt: &mut [f64; W],
    dp: &mut [f64; W],
) {
    let w = V::LANES;
    let zero = [V::splat(0.0); NV];
    // NV vectors per group (the four sums of a group fill the registers), groups one after another
    for h in 0..W / (NV * w) {
        let o = h * NV * w;
        let (mut y, mut s) = (zero, zero);
        let (mut sc, mut ss, mut cq, mut sq) = (zero, zero, zero, zero);
        for j in 0..NV {
            let at = o + j * w;
            let x = V::load(&g.x[at..]);
            y[j] = x.add(x);
            s[j] = V::load(&g.s[at..]);
            cq[j] = V::load(&g.cp[at..]);
            sq[j] = V::load(&g.sp[at..]);
            sc[j] = s[j].mul(cq[j]);
            ss[j] = s[j].mul(sq[j]);
        }
        let [a0, z0] = cheb_sums::<V, NV, 2>(&ch.g0, &y);
        let (mut ar, mut at, mut ap) = (a0, zero, zero);
        for j in 0..NV {
            at[j] = s[j].mul(z0[j]);
        }
        for m in 1..=l {
            if m > 1 {
                for j in 0..NV {
                    let c2 = cq[j].mul(sc[j]).sub(sq[j].mul(ss[j]));
                    sq[j] = sq[j].fma(sc[j], cq[j].mul(ss[j]));
                    cq[j] = c2;
                }
            }
            let [a, b, da, db] = cheb_sums::<V, NV, 4>(&ch.g[ch.goff[m]..ch.goff[m + 1]], &y);
            let mf = V::splat(m as f64);
            for j in 0..NV {
                let v = cq[j].fma(a[j], sq[j].mul(b[j]));
                ar[j] = s[j].fma(v, ar[j]);
                at[j] = cq[j].fma(da[j], sq[j].fma(db[j], at[j]));
                let u = cq[j].mul(b[j]).sub(sq[j].mul(a[j]));
                ap[j] = mf.mul(s[j]).fma(u, ap[j]);
            }
        }
        for j in 0..NV {
            let at_ = o + j * w;
            ar[j].store(&mut r[at_..]);
            at[j].store(&mut dt[at_..]);
            ap[j].store(&mut dp[at_..]);
        }
    }
}

/// Runs a Chebyshev kernel with the vectors of the kernel path ([`super::simd::isa`]): 256-bit
/// FMA vectors on AVX2 and AVX-512, plain 4-lane arrays on the portable path; `$nv` vectors of
/// four lanes per group.
macro_rules! cheb_dispatch {
    (fn $name:ident($($arg:ident : $ty:ty),*) => $imp:ident, $nv:expr) => {
        fn $name($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            {
                use super::vector::A2;
                #[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
                fn k512($($arg: $ty),*) { $imp::<A2, $nv>($($arg),*) }
                #[target_feature(enable = "avx2,fma")]
                fn k256($($arg: $ty),*) { $imp::<A2, $nv>($($arg),*) }
                match super::simd::isa() {
                    // SAFETY: the CPU was checked for these features at run time.
                    super::simd::Isa::Avx512 => return unsafe { k512($($arg),*) },
                    super::simd::Isa::Avx2Fma => return unsafe { k256($($arg),*) },
                    super::simd::Isa::Portable => {}
                }
            }
            $imp::<super::vector::P4, $nv>($($arg),*)
        }
    };
}

cheb_dispatch!(fn cheb_value(l: usize, ch: &ChebStreams, g: &Lanes<W>, r: &mut [f64; W]) => cheb_value_impl, 2);
cheb_dispatch!(fn cheb_grad(l: usize, ch: &ChebStreams, g: &Lanes<W>, r: &mut [f64; W], dt: &mut [f64; W], dp: &mut [f64; W]) => cheb_grad_impl, 1);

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

    /// The Clenshaw lane kernels against the forward recurrence (one direction at a time), at
    /// degrees where the rescaled basis spans a wide range, next to both poles and with
    /// coefficients far from one (the power-of-two scaling).
    #[test]
    fn clenshaw_kernels_match_forward_recurrence() {
        for (l, mag) in [(20, 1.0), (300, 1e-200), (1000, 1e250)] {
            let mut c = test_coeffs(l);
            for n in 0..=l {
                for m in -(n as i64)..=n as i64 {
                    let v = c.get(n, m).unwrap();
                    c.set(n, m, v * mag / (1.0 + n as f64)).unwrap();
                }
            }
            let ev = PointEvaluator::new(&c);
            let dirs: Vec<(f64, f64)> = (0..37)
                .map(|i| {
                    let u = (i as f64 + 0.5) / 37.0;
                    (u * std::f64::consts::PI, 6.1 * u + 0.3)
                })
                .chain([(1e-7, 1.0), (std::f64::consts::PI - 1e-9, 2.0), (0.0, 0.5)])
                .collect();
            let mut got = vec![RGrad::default(); dirs.len()];
            let mut vals = vec![0.0; dirs.len()];
            ev.eval_grad_batch(&dirs, &mut got);
            ev.eval_batch(&dirs, &mut vals);
            let scale: f64 = mag * 10.0;
            for (i, &(t, p)) in dirs.iter().enumerate() {
                let want = ev.eval_grad_forward(t, p);
                let tol = 1e-13 * scale * (l as f64).sqrt();
                assert!(
                    (got[i].r - want.r).abs() < tol,
                    "r l={l} {t},{p}: {} {}",
                    got[i].r,
                    want.r
                );
                assert!((vals[i] - want.r).abs() < tol, "value l={l} {t},{p}");
                let tol_d = tol * l as f64;
                assert!(
                    (got[i].dr_dtheta - want.dr_dtheta).abs() < tol_d,
                    "dθ l={l} {t},{p}: {} {}",
                    got[i].dr_dtheta,
                    want.dr_dtheta
                );
                assert!(
                    (got[i].dr_dphi - want.dr_dphi).abs() < tol_d,
                    "dφ l={l} {t},{p}"
                );
            }
        }
    }

    /// The Chebyshev streams against the Legendre Clenshaw kernels (independent forms of the
    /// same sums) at every degree they serve, including both poles and tiny sin θ.
    #[test]
    fn chebyshev_streams_match_legendre_kernels() {
        let mut worst = (0.0f64, 0.0f64);
        for l in [0, 1, 2, 3, 7, 20, 31, 32, 33] {
            let c = test_coeffs(l);
            let ev = PointEvaluator::new(&c);
            assert_eq!(ev.cheb.is_some(), l <= CHEB_MAX_DEGREE);
            let old = ev.clone().legendre_only();
            let dirs: Vec<(f64, f64)> = (0..61)
                .map(|i| {
                    let u = (i as f64 + 0.5) / 61.0;
                    (u * std::f64::consts::PI, 6.1 * u + 0.3)
                })
                .chain([
                    (0.0, 0.5),
                    (1e-12, 1.0),
                    (std::f64::consts::PI, 2.0),
                    (1e-300, 3.0),
                ])
                .collect();
            let (mut a, mut b) = (vec![0.0; dirs.len()], vec![0.0; dirs.len()]);
            let (mut ga, mut gb) = (
                vec![RGrad::default(); dirs.len()],
                vec![RGrad::default(); dirs.len()],
            );
            ev.eval_batch(&dirs, &mut a);
            old.eval_batch(&dirs, &mut b);
            ev.eval_grad_batch(&dirs, &mut ga);
            old.eval_grad_batch(&dirs, &mut gb);
            let norm = c.l1_norm();
            for i in 0..dirs.len() {
                let er = (a[i] - b[i]).abs().max((ga[i].r - b[i]).abs()) / norm;
                let eg = (ga[i].dr_dtheta - gb[i].dr_dtheta)
                    .abs()
                    .max((ga[i].dr_dphi - gb[i].dr_dphi).abs())
                    / (norm * (l.max(1) as f64));
                assert!(er.is_finite() && eg.is_finite(), "l={l} {:?}", dirs[i]);
                worst = (worst.0.max(er), worst.1.max(eg));
            }
        }
        // rounding: ≈ 3e-14 Σ|c| at degree 31 (the Chebyshev form's growth, see CHEB_MAX_DEGREE)
        assert!(
            worst.0 < 1e-13 && worst.1 < 1e-13,
            "worst relative differences {worst:?}"
        );
    }

    /// Random unit-ish directions (lengths 0.3–3) plus both poles, the equator and near-pole
    /// directions with x, y ≈ 1e-13.
    fn batch_test_dirs() -> Vec<[f64; 3]> {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut d: Vec<[f64; 3]> = (0..197)
            .map(|_| {
                let v = [next(), next(), next()];
                let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-3);
                let len = 1.65 + 1.35 * next();
                v.map(|c| c * len / n)
            })
            .collect();
        d.extend([
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -2.0],
            [1e-13, -1e-13, 1.0],
            [-1e-13, 2e-13, -0.5],
            [1.0, 0.0, 0.0],
            [0.3, -0.4, 0.0],
            [0.0, -1.0, 1e-14],
        ]);
        d
    }

    /// The batch calls on direction vectors (vectorised lane geometry, Chebyshev or Legendre
    /// kernels) against the scalar second-derivative path `eval_d2` at the same (θ, φ), on
    /// every kernel path of this CPU, degree 0..=20; and the lane geometry against the
    /// per-lane `trig_from_unit` it replaces (same bits). Differences relative to Σ|c|
    /// (derivatives: to N·Σ|c|).
    #[test]
    fn vector_batches_match_scalar_second_derivative_path() {
        let dirs = batch_test_dirs();
        for isa in crate::math::simd::supported_isas() {
            crate::math::simd::with_isa(isa, || {
                for chunk in dirs.chunks(W) {
                    let mut got = Lanes::<W>::POLE;
                    vector_lanes(chunk, &mut got);
                    for (k, d) in chunk.iter().enumerate() {
                        let inv = 1.0 / (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                        let (x, y, z) = (d[0] * inv, d[1] * inv, d[2] * inv);
                        let want = trig_from_unit(x, y, z, (x * x + y * y).sqrt());
                        let g = got.get(k);
                        assert_eq!(
                            [g.x, g.s, g.cp, g.sp].map(f64::to_bits),
                            [want.x, want.s, want.cp, want.sp].map(f64::to_bits),
                            "{isa:?} lane geometry of {d:?}"
                        );
                    }
                }
                let mut worst = [0.0f64; 4];
                for l in 0..=20 {
                    let c = test_coeffs(l);
                    let ev = PointEvaluator::new(&c);
                    let (mut v, mut g) =
                        (vec![0.0; dirs.len()], vec![RGrad::default(); dirs.len()]);
                    let mut sp = vec![SurfacePoint::default(); dirs.len()];
                    ev.eval_dirs(&dirs, &mut v);
                    ev.eval_grad_dirs(&dirs, &mut g);
                    ev.eval_surface_dirs(&dirs, &mut sp);
                    let norm = c.l1_norm();
                    let dnorm = norm * l.max(1) as f64;
                    for (i, d) in dirs.iter().enumerate() {
                        let (t, p) = (d[0].hypot(d[1]).atan2(d[2]), d[1].atan2(d[0]));
                        let w = ev.eval_d2(t, p);
                        let e = [
                            (v[i] - w.r).abs().max((g[i].r - w.r).abs()) / norm,
                            (g[i].dr_dtheta - w.r_t).abs() / dnorm,
                            (g[i].dr_dphi - w.r_p).abs() / dnorm,
                            (sp[i].r - w.r).abs() / norm,
                        ];
                        for j in 0..4 {
                            assert!(e[j].is_finite(), "{isa:?} l={l} {d:?}");
                            worst[j] = worst[j].max(e[j]);
                        }
                        // the surface against the scalar conversion of the same gradient
                        let s = t.sin();
                        if s > 1e-12 {
                            let (pt, nr, gn) =
                                crate::dem::nodes::surface_from_grad(t, p, g[i], None);
                            let scale = norm * (1.0 + l as f64);
                            for a in 0..3 {
                                assert!(
                                    (sp[i].point[a] - pt[a]).abs() < 1e-13 * scale
                                        && (sp[i].normal[a] - nr[a]).abs() < 1e-13 * scale,
                                    "{isa:?} l={l} {d:?}: {:?} vs {pt:?} {nr:?}",
                                    sp[i]
                                );
                            }
                            assert!((sp[i].grad_norm - gn).abs() < 1e-13 * scale);
                            assert!((sp[i].sin_theta - s).abs() < 1e-15);
                        } else {
                            assert!(sp[i].sin_theta <= 1e-12, "{d:?}");
                        }
                    }
                }
                eprintln!("{isa:?} worst {worst:?}");
                assert!(worst.iter().all(|&e| e <= 1e-13), "{isa:?} worst {worst:?}");
            })
            .unwrap();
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
