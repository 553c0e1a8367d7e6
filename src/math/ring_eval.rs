//! r and its first and second (θ, φ) derivatives on a grid of rings × equally spaced
//! longitudes, a ring at a time: per ring one Legendre recurrence and the Fourier coefficients
//! in φ of r, ∂θr and ∂θθr (O(N²)), then every longitude by a sum over the orders with
//! trigonometric tables planned once per (longitudes, degree) and shared (O(N) per point,
//! instead of the O(N²) Clenshaw sum per point of [`super::PointEvaluator`]). The same
//! quantities as [`super::PointEvaluator::eval_grad`] and [`super::PointEvaluator::eval_d2`]
//! to round-off (unit test below). ∂θθ uses the Legendre equation
//! ([`LegendreTable::second_derivative`]): sin θ > 0 on every ring.

use super::ShCoeffs;
use super::coeffs::{tri_index, tri_len};
use super::legendre_table::LegendreTable;
use super::simd::MulAdd;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::sync::{Arc, Mutex, OnceLock};

/// Planned longitudes φ_j = φ₀ + (j + ½)·2π/n (φ₀ = 0 or −π), with cos(mφ_j), sin(mφ_j)
/// for m ≤ `lmax`, m-major.
#[derive(Debug)]
pub struct Longitudes {
    n: usize,
    lmax: usize,
    from_minus_pi: bool,
    cos: Vec<f64>,
    sin: Vec<f64>,
}

impl Longitudes {
    /// `n` longitudes (≥ 1) centred in their 2π/n bins from φ₀ = −π (`from_minus_pi`) or 0;
    /// tables up to order `lmax`. Planned once per process for each (n, lmax, φ₀) and shared.
    pub fn centred(n: usize, lmax: usize, from_minus_pi: bool) -> Arc<Longitudes> {
        type Cache = Mutex<HashMap<(usize, usize, bool), Arc<Longitudes>>>;
        static CACHE: OnceLock<Cache> = OnceLock::new();
        let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
        let key = (n.max(1), lmax, from_minus_pi);
        if let Some(l) = cache.lock().ok().and_then(|m| m.get(&key).cloned()) {
            return l;
        }
        let l = Arc::new(Self::plan(key.0, lmax, from_minus_pi));
        if let Ok(mut m) = cache.lock() {
            if m.len() > 64 {
                m.clear();
            }
            m.insert(key, l.clone());
        }
        l
    }

    fn plan(n: usize, lmax: usize, from_minus_pi: bool) -> Self {
        // m φ_j = π (m (2j + 1) + m n [φ₀ = −π]) / n, reduced mod 2π in integers
        let mut cos = vec![0.0; n * (lmax + 1)];
        let mut sin = vec![0.0; n * (lmax + 1)];
        let n2 = 2 * n as u64;
        for m in 0..=lmax as u64 {
            for j in 0..n as u64 {
                let mut k = (m * (2 * j + 1)) % n2;
                if from_minus_pi {
                    k = (k + n2 - (m * n as u64) % n2) % n2;
                }
                let (s, c) = (PI * k as f64 / n as f64).sin_cos();
                cos[m as usize * n + j as usize] = c;
                sin[m as usize * n + j as usize] = s;
            }
        }
        Longitudes {
            n,
            lmax,
            from_minus_pi,
            cos,
            sin,
        }
    }

    /// Number of longitudes.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there are none (never: n ≥ 1).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// φ_j in [φ₀, φ₀ + 2π).
    pub fn phi(&self, j: usize) -> f64 {
        let p0 = if self.from_minus_pi { -PI } else { 0.0 };
        p0 + (j as f64 + 0.5) * (2.0 * PI / self.n as f64)
    }
}

/// r and its derivatives at the longitudes of one ring (index j).
#[derive(Debug, Clone, Default)]
pub struct RingValues {
    /// r.
    pub r: Vec<f64>,
    /// ∂r/∂θ.
    pub r_t: Vec<f64>,
    /// ∂r/∂φ (not divided by sin θ).
    pub r_p: Vec<f64>,
    /// ∂²r/∂θ² (empty unless second derivatives were asked for).
    pub r_tt: Vec<f64>,
    /// ∂²r/∂θ∂φ (idem).
    pub r_tp: Vec<f64>,
    /// ∂²r/∂φ² (idem).
    pub r_pp: Vec<f64>,
}

/// The Legendre table of degree `l`, planned once per process and shared.
fn legendre_table(l: usize) -> Arc<LegendreTable> {
    static CACHE: OnceLock<Mutex<HashMap<usize, Arc<LegendreTable>>>> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(t) = cache.lock().ok().and_then(|m| m.get(&l).cloned()) {
        return t;
    }
    let t = Arc::new(LegendreTable::new(l));
    if let Ok(mut m) = cache.lock() {
        if m.len() > 64 {
            m.clear();
        }
        m.insert(l, t.clone());
    }
    t
}

/// Ring-at-a-time evaluator of one expansion (its scratch is reused from ring to ring).
#[derive(Debug, Clone)]
pub struct RingEvaluator {
    coeffs: ShCoeffs,
    table: Arc<LegendreTable>,
    p: Vec<f64>,
    dp: Vec<f64>,
    q: Vec<f64>,
    d2p: Vec<f64>,
    /// Per order m: Σ_n (a, b)·P̄, (a, b)·dP̄/dθ, (a, b)·d²P̄/dθ².
    fm: Vec<[f64; 6]>,
}

impl RingEvaluator {
    /// The evaluator of `c`.
    pub fn new(c: &ShCoeffs) -> Self {
        let l = c.degree();
        let n = tri_len(l);
        RingEvaluator {
            coeffs: c.clone(),
            table: legendre_table(l),
            p: vec![0.0; n],
            dp: vec![0.0; n],
            q: vec![0.0; n],
            d2p: vec![0.0; n],
            fm: vec![[0.0; 6]; l + 1],
        }
    }

    /// Degree of the expansion.
    pub fn degree(&self) -> usize {
        self.coeffs.degree()
    }

    /// The ring at colatitude θ (`ct`, `st` = cos θ, sin θ; sin θ > 0 when `second`) at the
    /// longitudes `lon` (planned for at least this degree) into `out`; `second`: also the
    /// second derivatives.
    pub fn ring(&mut self, ct: f64, st: f64, lon: &Longitudes, second: bool, out: &mut RingValues) {
        let l = self.coeffs.degree();
        assert!(lon.lmax >= l, "longitude tables below the degree");
        self.table
            .compute(ct, st, &mut self.p, &mut self.dp, &mut self.q);
        if second {
            self.table
                .second_derivative(ct, st, &self.p, &self.dp, &mut self.d2p);
        }
        let (a, b) = (self.coeffs.a_slice(), self.coeffs.b_slice());
        for (m, f) in self.fm.iter_mut().enumerate() {
            let mut acc = [0.0; 6];
            for nn in m..=l {
                let k = tri_index(nn, m);
                acc[0] += a[k] * self.p[k];
                acc[1] += b[k] * self.p[k];
                acc[2] += a[k] * self.dp[k];
                acc[3] += b[k] * self.dp[k];
                if second {
                    acc[4] += a[k] * self.d2p[k];
                    acc[5] += b[k] * self.d2p[k];
                }
            }
            *f = acc;
        }
        let n = lon.n;
        for v in [&mut out.r, &mut out.r_t, &mut out.r_p] {
            v.clear();
            v.resize(n, 0.0);
        }
        for v in [&mut out.r_tt, &mut out.r_tp, &mut out.r_pp] {
            v.clear();
            if second {
                v.resize(n, 0.0);
            }
        }
        ring_sums(&self.fm, lon, second, out);
    }
}

fn ring_sums_impl<F: MulAdd>(
    fm: &[[f64; 6]],
    lon: &Longitudes,
    second: bool,
    out: &mut RingValues,
) {
    let n = lon.n;
    for (m, f) in fm.iter().enumerate() {
        let c = &lon.cos[m * n..(m + 1) * n];
        let s = &lon.sin[m * n..(m + 1) * n];
        let mf = m as f64;
        let m2 = mf * mf;
        let (r, rt, rp) = (&mut out.r[..n], &mut out.r_t[..n], &mut out.r_p[..n]);
        for j in 0..n {
            r[j] = F::fma(f[0], c[j], F::fma(f[1], s[j], r[j]));
            rt[j] = F::fma(f[2], c[j], F::fma(f[3], s[j], rt[j]));
            rp[j] = F::fma(mf * f[1], c[j], F::fma(-mf * f[0], s[j], rp[j]));
        }
        if second {
            let (rtt, rtp, rpp) = (&mut out.r_tt[..n], &mut out.r_tp[..n], &mut out.r_pp[..n]);
            for j in 0..n {
                rtt[j] = F::fma(f[4], c[j], F::fma(f[5], s[j], rtt[j]));
                rtp[j] = F::fma(mf * f[3], c[j], F::fma(-mf * f[2], s[j], rtp[j]));
                rpp[j] = F::fma(-m2 * f[0], c[j], F::fma(-m2 * f[1], s[j], rpp[j]));
            }
        }
    }
}

crate::dispatch_kernel!(fn ring_sums(fm: &[[f64; 6]], lon: &Longitudes, second: bool, out: &mut RingValues) => ring_sums_impl);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::PointEvaluator;
    use crate::shape::Particle;

    /// Worst |batched − scalar| over a grid, over the largest |scalar| of each quantity.
    fn worst(c: &ShCoeffs, rings: usize, nlon: usize, from_minus_pi: bool) -> [f64; 6] {
        let ev = PointEvaluator::new(c);
        let mut re = RingEvaluator::new(c);
        let lon = Longitudes::centred(nlon, c.degree(), from_minus_pi);
        let mut out = RingValues::default();
        let mut err = [0.0f64; 6];
        let mut scale = [0.0f64; 6];
        for i in 0..rings {
            let t = (i as f64 + 0.5) * PI / rings as f64;
            let (st, ct) = t.sin_cos();
            re.ring(ct, st, &lon, true, &mut out);
            for j in 0..nlon {
                let d = ev.eval_d2(t, lon.phi(j));
                let g = ev.eval_grad(t, lon.phi(j));
                let want = [d.r, d.r_t, d.r_p, d.r_tt, d.r_tp, d.r_pp];
                let got = [
                    out.r[j],
                    out.r_t[j],
                    out.r_p[j],
                    out.r_tt[j],
                    out.r_tp[j],
                    out.r_pp[j],
                ];
                for q in 0..6 {
                    err[q] = err[q].max((got[q] - want[q]).abs());
                    scale[q] = scale[q].max(want[q].abs());
                }
                // the gradient kernel agrees with eval_d2's first derivatives as well
                assert!((g.dr_dtheta - out.r_t[j]).abs() <= 1e-12 * scale[1].max(1e-300));
            }
        }
        std::array::from_fn(|q| err[q] / scale[q])
    }

    #[test]
    fn rings_match_the_scalar_second_derivatives_on_real_shapes() {
        // drawn sample shapes of degree 30 and their truncations to 10 and 20, on the wall
        // quadrature's kind of grid (φ₀ = 0) and the radial map's (φ₀ = −π)
        for f in ["sample-00001.json", "sample-00003.json"] {
            let p = Particle::read(format!("data/samples/{f}")).unwrap();
            for k in [10usize, 20, 30] {
                let c = p.coeffs().truncated(k).unwrap();
                for (rings, nlon, flip) in [(33usize, 64usize, false), (40, 90, true)] {
                    let w = worst(&c, rings, nlon, flip);
                    eprintln!(
                        "{f} degree {k} {rings}x{nlon}: {:?}",
                        w.map(|e| format!("{e:.1e}"))
                    );
                    assert!(w.iter().all(|&e| e <= 1e-12), "{f} degree {k}: {w:?}");
                }
            }
        }
    }

    #[test]
    fn longitude_tables_are_the_angles_they_say() {
        let lon = Longitudes::centred(12, 5, true);
        for m in 0..=5 {
            for j in 0..12 {
                let a = m as f64 * lon.phi(j);
                assert!((lon.cos[m * 12 + j] - a.cos()).abs() < 1e-14);
                assert!((lon.sin[m * 12 + j] - a.sin()).abs() < 1e-14);
            }
        }
    }
}
