//! The bounding hierarchy of Eq. 5–6: for levels q_1 < … < q_L = N,
//! v_{q_j} = max over the sphere of r_SH(q_{j+1}) / r_SH(q_j) (certified, see
//! [`super::certify`]), S_{q_L} = 1, S_{q_j} = Π_{i ≥ j} v_{q_i}, so that
//! S_{q_j} r_SH(q_j) ≥ S_{q_i} r_SH(q_i) everywhere for j < i (each scaled level bounds every
//! finer one and the particle itself).

use super::ShapeError;
use super::certify::{CertifyOptions, RatioPair, certify_ratios_and_positivity};
use super::particle::Particle;
use super::truncations::degree_sup_bounds;
use crate::math::ByDegreeEvaluator;
use serde::Serialize;

/// One level of the hierarchy of Eq. 5–6: degree q_j and its certified scale S_{q_j}.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct HierarchyLevel {
    /// Degree q_j of the level.
    pub degree: usize,
    /// S_K: multiplies the expansion truncated at `degree`.
    pub scale: f64,
    /// Certified v_{q_j} (≥ the true maximum ratio to the next level); None for the top level.
    pub ratio_bound: Option<f64>,
    /// Largest ratio to the next level actually attained at a point (≤ the true maximum).
    pub ratio_attained: Option<f64>,
    /// Direction (unit vector) where `ratio_attained` occurs.
    pub ratio_argmax: Option<[f64; 3]>,
    /// Certified lower bound of min r_SH(q_j) (> 0): min r_N / (v_{q_j} ⋯ v_{q_{L−1}}).
    pub min_radius_bound: f64,
}

/// The certified nested levels of one particle, coarsest first.
#[derive(Debug, Clone, Serialize)]
pub struct Hierarchy {
    /// The levels in the order of the requested degrees.
    pub levels: Vec<HierarchyLevel>,
}

impl Hierarchy {
    /// The scaled level shape S_K r_SH(K) of level `j`.
    pub fn level_shape(&self, p: &Particle, j: usize) -> Result<Particle, ShapeError> {
        let l = self
            .levels
            .get(j)
            .ok_or_else(|| ShapeError::BadLevels(format!("level index {j} out of range")))?;
        p.scaled_truncation(l.degree, l.scale)
    }
}

/// Check a level list against degree `n`: non-empty, strictly increasing, ≤ n. If the last
/// level is below n, n is appended (the top level is the particle itself, S = 1).
pub fn validate_levels(levels: &[usize], n: usize) -> Result<Vec<usize>, ShapeError> {
    if levels.is_empty() {
        return Err(ShapeError::BadLevels("no levels given".into()));
    }
    for w in levels.windows(2) {
        if w[1] <= w[0] {
            return Err(ShapeError::BadLevels(format!(
                "levels must be strictly increasing, but {} is followed by {}",
                w[0], w[1]
            )));
        }
    }
    let last = *levels.last().unwrap_or(&0);
    if last > n {
        return Err(ShapeError::BadLevels(format!(
            "level {last} is above the degree {n} of the expansion"
        )));
    }
    let mut v = levels.to_vec();
    if last < n {
        v.push(n);
    }
    Ok(v)
}

/// Eq. 5–6 for `levels` (see [`validate_levels`]).
pub fn hierarchy(
    p: &Particle,
    levels: &[usize],
    opts: &CertifyOptions,
) -> Result<Hierarchy, ShapeError> {
    opts.validate()?;
    let q = validate_levels(levels, p.degree())?;
    let c = p.coeffs().truncated(*q.last().unwrap_or(&0))?;
    let ev = ByDegreeEvaluator::new(&c);
    let sup = degree_sup_bounds(&c);
    // r_N > 0 certified; then r_{q_j} > r_{q_{j+1}} / v_j > 0 down the chain.
    let top = *q.last().unwrap_or(&0);
    let pairs: Vec<RatioPair> = q
        .windows(2)
        .map(|w| RatioPair {
            num: w[1],
            den: w[0],
        })
        .collect();
    let (res, min_top) = certify_ratios_and_positivity(&ev, &sup, &pairs, &[top], opts)?;
    let min_top = min_top[0];
    let l = q.len();
    let mut scale = vec![1.0; l];
    let mut mins = vec![min_top; l];
    for j in (0..l - 1).rev() {
        scale[j] = scale[j + 1] * res[j].upper;
        mins[j] = mins[j + 1] / res[j].upper;
    }
    Ok(Hierarchy {
        levels: (0..l)
            .map(|j| HierarchyLevel {
                degree: q[j],
                scale: scale[j],
                ratio_bound: res.get(j).map(|r| r.upper),
                ratio_attained: res.get(j).map(|r| r.lower),
                ratio_argmax: res.get(j).map(|r| r.argmax),
                min_radius_bound: mins[j],
            })
            .collect(),
    })
}
