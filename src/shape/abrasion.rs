//! Abrasion by chipping (Sec. 5): u_i = max r_SH(i)/r_SH(i + 1) (certified), s_N = 1,
//! s_K = Π_{i=K}^{N−1} 1/u_i (Eq. 12), so r^s(K) = s_K r_SH(K) ≤ r^s(K + 1) everywhere; the
//! abrasion curve V_K, A_K, V_K^r, A_K^r (Sec. 5), mass fraction M/M0 = V_K/V_N (uniform
//! density), volume lost V_N − V_K, the travel distance x = −ln(M/M0)/k of Eq. 13 and Archard's
//! Q = W F_n l_t (Eq. 16) mapped to the degree reached.

use super::ShapeError;
use super::certify::{CertifyOptions, RatioPair, certify_ratios};
use super::mass_properties::volume_area_by_degree;
use super::particle::Particle;
use super::truncations::degree_sup_bounds;
use crate::math::ByDegreeEvaluator;
use serde::Serialize;

/// Options of [`abrasion_curve`].
#[derive(Debug, Clone, Copy)]
pub struct AbrasionOptions {
    /// Certification of the scale factors u_i (Eq. 12).
    pub certify: CertifyOptions,
    /// Relative change of each A_K between two successive grids at which it counts as converged.
    pub area_rel_tol: f64,
    /// Largest number of Gauss–Legendre rings tried for the areas.
    pub max_nlat: usize,
}

impl Default for AbrasionOptions {
    fn default() -> Self {
        AbrasionOptions {
            certify: CertifyOptions::default(),
            area_rel_tol: 1e-5,
            max_nlat: 2048,
        }
    }
}

/// The scale factors of the abrasion chain.
#[derive(Debug, Clone, Serialize)]
pub struct AbrasionScales {
    /// u_i certified (≥ true max of r_i/r_{i+1}), i = 0..N−1.
    pub u: Vec<f64>,
    /// Attained values of r_i/r_{i+1} (≤ true max).
    pub u_attained: Vec<f64>,
    /// Directions where `u_attained` occur.
    pub argmax: Vec<[f64; 3]>,
    /// s_K, K = 0..=N.
    pub s: Vec<f64>,
}

/// u_i and s_K for K = N…0. Every truncation r_SH(i) must be positive everywhere.
pub fn abrasion_scales(p: &Particle, opts: &CertifyOptions) -> Result<AbrasionScales, ShapeError> {
    opts.validate()?;
    let c = p.coeffs();
    let n = c.degree();
    let ev = ByDegreeEvaluator::new(c);
    let sup = degree_sup_bounds(c);
    // Positivity of every r_i follows from the certified chain: r_0 = mean > 0 and
    // r_{i+1} > r_i / u_i > 0 (a zero of r_{i+1} makes the chain fail with an error).
    if c.mean() <= 0.0 {
        return Err(ShapeError::NotPositive {
            degree: 0,
            theta: 0.0,
            phi: 0.0,
            value: c.mean(),
        });
    }
    let pairs: Vec<RatioPair> = (0..n).map(|i| RatioPair { num: i, den: i + 1 }).collect();
    let res = certify_ratios(&ev, &sup, &pairs, opts)?;
    let mut s = vec![1.0; n + 1];
    for k in (0..n).rev() {
        s[k] = s[k + 1] / res[k].upper;
    }
    Ok(AbrasionScales {
        u: res.iter().map(|r| r.upper).collect(),
        u_attained: res.iter().map(|r| r.lower).collect(),
        argmax: res.iter().map(|r| r.argmax).collect(),
        s,
    })
}

/// One row of the abrasion curve.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct AbrasionRow {
    /// Degree K of the row.
    pub degree: usize,
    /// s_K.
    pub scale: f64,
    /// V_K of r^s(K).
    pub volume: f64,
    /// A_K of r^s(K).
    pub area: f64,
    /// V_K^r = (V_K − V_{K−1}) / ((V_K + V_{K−1})/2); None at K = 0.
    pub rel_volume_change: Option<f64>,
    /// A_K^r likewise.
    pub rel_area_change: Option<f64>,
    /// M/M0 = V_K/V_N.
    pub mass_fraction: f64,
    /// V_N − V_K.
    pub volume_lost: f64,
    /// x = −ln(M/M0)/k (Eq. 13), when k is given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distance: Option<f64>,
}

/// The abrasion curve of one particle (Sec. 5) with its scale factors.
#[derive(Debug, Clone, Serialize)]
pub struct AbrasionCurve {
    /// K = N, N−1, …, 0.
    pub rows: Vec<AbrasionRow>,
    /// Largest relative change of any A_K between its last two quadrature grids.
    #[serde(skip)]
    pub area_convergence: f64,
    /// u_i and s_K behind the rows.
    #[serde(skip)]
    pub scales: AbrasionScales,
}

/// The abrasion curve of `p`; `k` = wear coefficient of Eq. 13 (1/length), if known.
pub fn abrasion_curve(
    p: &Particle,
    k: Option<f64>,
    opts: &AbrasionOptions,
) -> Result<AbrasionCurve, ShapeError> {
    opts.validate()?;
    if let Some(kv) = k {
        super::options::check_wear_coefficient(kv)?;
    }
    // The certified scales and the unscaled V_K, A_K are independent: run them side by side.
    let (scales, sums) = rayon::join(
        || abrasion_scales(p, &opts.certify),
        || volume_area_by_degree(p.coeffs(), opts.area_rel_tol, opts.max_nlat),
    );
    let scales = scales?;
    let (v0, a0, conv) = sums?;
    let n = p.degree();
    let vol: Vec<f64> = (0..=n).map(|i| scales.s[i].powi(3) * v0[i]).collect();
    let area: Vec<f64> = (0..=n).map(|i| scales.s[i].powi(2) * a0[i]).collect();
    let vn = vol[n];
    let rel = |x: &[f64], i: usize| {
        if i == 0 {
            None
        } else {
            Some((x[i] - x[i - 1]) / (0.5 * (x[i] + x[i - 1])))
        }
    };
    let rows = (0..=n)
        .rev()
        .map(|i| {
            let mf = vol[i] / vn;
            AbrasionRow {
                degree: i,
                scale: scales.s[i],
                volume: vol[i],
                area: area[i],
                rel_volume_change: rel(&vol, i),
                rel_area_change: rel(&area, i),
                mass_fraction: mf,
                volume_lost: vn - vol[i],
                distance: k.map(|kv| if mf >= 1.0 { 0.0 } else { -mf.ln() / kv }),
            }
        })
        .collect();
    Ok(AbrasionCurve {
        rows,
        area_convergence: conv,
        scales,
    })
}

/// Archard's law (Eq. 16): volume removed Q = W F_n l_t.
pub fn archard_volume(w: f64, normal_load: f64, sliding_distance: f64) -> f64 {
    w * normal_load * sliding_distance
}

impl AbrasionCurve {
    /// The degree a particle has been abraded to once it has lost volume `q` (for example
    /// Archard's Q): the lowest K whose volume lost V_N − V_K does not exceed q.
    pub fn degree_for_volume_lost(&self, q: f64) -> usize {
        self.rows
            .iter()
            .filter(|r| r.volume_lost <= q)
            .map(|r| r.degree)
            .min()
            .unwrap_or_else(|| self.rows.first().map(|r| r.degree).unwrap_or(0))
    }

    /// The row of degree K.
    pub fn row(&self, k: usize) -> Option<&AbrasionRow> {
        self.rows.iter().find(|r| r.degree == k)
    }
}
