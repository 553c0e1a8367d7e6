//! Drawing particles from a fingerprint (or from the paper's Fig. 1 uniform recipe), each one
//! checked: finite coefficients and r > 0 **everywhere** on the sphere, certified.
//!
//! Certificate. For a spherical polynomial f of degree N, Bernstein's inequality on the sphere
//! gives |∇_S f| ≤ N · max|f|. Apply it to g = f − c (c = midpoint of the grid values, same
//! gradient): if every point of the sphere is within angular distance h of a grid node, then
//! M = max|g| ≤ G/(1 − N h) with G the largest |g| at the nodes (when N h < 1), and also
//! M ≤ |ā − c| + Σ_{n≥1} √((2n+1)/4π) √S_n (ā the mean of f; addition theorem and
//! Cauchy–Schwarz per degree); the smaller is used, and min f ≥ (grid min) − N h M. If that lower bound is > 0 the draw is certified; if a node has
//! r ≤ 0 it is certainly invalid. If the first-order bound fails, a second-order one is tried:
//! along any great circle f is a trigonometric polynomial of degree ≤ N, so its second derivative
//! is bounded by N²M, and for the node y nearest to x (distance d ≤ h)
//! f(x) ≥ f(y) − |∇f(y)| h − ½ N² M h², with |∇f|² = ½Δ(f²) − fΔf computed exactly at the nodes.
//! This converges quadratically near a shallow minimum. Otherwise the grid is refined (band
//! limit ×2, up to 32N) and a draw that is still not certified is rejected.
//! A cheap first test skips the grids: |f − a_0^0 Ȳ_0^0| ≤ Σ_{n≥1} √((2n+1)/4π) √S_n.
//!
//! Reproducibility: sample i uses its own stream ([`super::rng::Stream::new`]`(seed, i)`) for its
//! redraws, size and orientation, so the output is identical whatever the number of threads.

use super::StatsError;
use super::descriptors::{GridMeasurer, ShapeMeasurer};
use super::fingerprint::Fingerprint;
use super::models::{Drawer, from_vec};
use super::normalise::{Rotator, random_rotation};
use super::rng::Stream;
use crate::math::coeffs::tri_index;
use crate::math::{GlGeometry, ShCoeffs, ShtPlan};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::sync::Arc;

/// Where the coefficients come from.
#[derive(Debug, Clone)]
pub enum Source<'a> {
    /// Draw from a fingerprint.
    Fingerprint(&'a Fingerprint),
    /// Paper Fig. 1: every a_n^m, b_n^m (b_n^0 = 0) uniform in [lo, hi], times (n + 1)^(−decay),
    /// in shtool's real orthonormal basis.
    Uniform {
        /// Lower end of the uniform range.
        lo: f64,
        /// Upper end.
        hi: f64,
        /// Degree N.
        degree: usize,
        /// Decay exponent P of (n + 1)^(−P).
        decay: f64,
    },
}

impl Source<'_> {
    /// Degree N of the particles drawn.
    pub fn degree(&self) -> usize {
        match self {
            Source::Fingerprint(f) => f.degree,
            Source::Uniform { degree, .. } => *degree,
        }
    }
}

/// Options of [`sample`].
#[derive(Debug, Clone, Copy)]
pub struct SampleOptions {
    /// Number of particles.
    pub count: usize,
    /// Seed; sample i uses stream (seed, i).
    pub seed: u64,
    /// Turn every particle by a uniform random rotation.
    pub random_orientation: bool,
    /// Draws allowed per sample before giving up.
    pub max_attempts: usize,
    /// Worker threads (0: rayon's default).
    pub threads: usize,
}

/// Why a draw was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reject {
    /// A coefficient is not finite.
    NonFinite,
    /// r ≤ 0 at a grid node: certainly not a valid star-shaped particle.
    NotPositive,
    /// r > 0 at every node of the finest grid but positivity could not be certified.
    Uncertified,
}

/// One accepted particle.
#[derive(Debug, Clone)]
pub struct Drawn {
    /// Index of the sample (0-based).
    pub index: usize,
    /// Its coefficients (sized, in the principal frame unless turned).
    pub coeffs: ShCoeffs,
    /// Draws it took (1 if the first was valid).
    pub attempts: usize,
    /// Rejected draws by reason: non-finite, r ≤ 0, uncertified.
    pub rejected: [usize; 3],
    /// The random rotation applied, if any (body = R · drawn).
    pub rotation: Option<[[f64; 3]; 3]>,
    /// Lower bound on min r proved by the certificate.
    pub certified_min: f64,
}

/// What happened, for the summary file (no timings: it must be reproducible).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleSummary {
    /// What was sampled (the fingerprint label or the uniform recipe).
    pub source: String,
    /// Degree N.
    pub degree: usize,
    /// Seed.
    pub seed: u64,
    /// Particles asked for.
    pub requested: usize,
    /// Particles written.
    pub produced: usize,
    /// Draws made (accepted and rejected).
    pub draws: usize,
    /// Draws rejected.
    pub invalid_draws: usize,
    /// invalid_draws / draws.
    pub invalid_rate: f64,
    /// Draws rejected for non-finite coefficients.
    pub rejected_non_finite: usize,
    /// Draws rejected for r ≤ 0 at a grid node.
    pub rejected_not_positive: usize,
    /// Draws whose positivity could not be certified.
    pub rejected_uncertified: usize,
    /// Whether the particles were turned at random.
    pub random_orientation: bool,
    /// How sizes were drawn.
    pub size: String,
    /// How positivity was certified.
    pub certificate: String,
}

/// Positivity certificate on a ladder of grids.
pub struct Certifier {
    degree: usize,
    /// (plan of degree N, plan of degree 2N, covering radius) on each grid.
    levels: Vec<(ShtPlan, ShtPlan, f64)>,
}

fn laplacian_scaled(c: &ShCoeffs, s: f64) -> ShCoeffs {
    let mut out = c.clone();
    let deg = c.degree();
    let (a, b) = out.slices_mut();
    for n in 0..=deg {
        let f = -((n * (n + 1)) as f64) * s;
        for m in 0..=n {
            a[tri_index(n, m)] *= f;
            b[tri_index(n, m)] *= f;
        }
    }
    out
}

/// An upper bound on the largest angular distance from any point of the sphere to the nearest
/// node of `g`. A point in the band between rings i and i + 1 is within Δθ/2 of one of them and
/// within Δφ/2 of a node's meridian; the straight path in (θ, φ) to that node has length
/// ≤ √((Δθ/2)² + (s Δφ/2)²), s the largest sin θ on the band, and bounds the geodesic distance.
pub fn covering_radius(g: &GlGeometry) -> f64 {
    let dphi = 2.0 * PI / g.nlon as f64;
    let th = &g.gl.theta;
    let st = &g.gl.sin_theta;
    let n = th.len();
    let cell = |dt: f64, s: f64| (dt * dt + (s * dphi / 2.0).powi(2)).sqrt();
    let mut h = cell(th[0], st[0]).max(cell(PI - th[n - 1], st[n - 1]));
    for i in 0..n.saturating_sub(1) {
        let s = if th[i] <= PI / 2.0 && th[i + 1] >= PI / 2.0 {
            1.0
        } else {
            st[i].max(st[i + 1])
        };
        h = h.max(cell((th[i + 1] - th[i]) / 2.0, s));
    }
    h
}

impl Certifier {
    /// Plan the grid ladder for degree `degree`.
    pub fn new(degree: usize) -> Result<Self, StatsError> {
        let mut levels = Vec::new();
        let mut l = (4 * degree).max(16);
        while l <= (32 * degree).max(64) {
            let geom = Arc::new(GlGeometry::for_band_limit(l));
            let h = covering_radius(&geom);
            levels.push((
                ShtPlan::with_geometry(degree, geom.clone(), 1)?,
                ShtPlan::with_geometry(2 * degree, geom, 1)?,
                h,
            ));
            l *= 2;
        }
        Ok(Certifier { degree, levels })
    }

    /// Ok(lower bound on min r) or the reason for rejection.
    pub fn certify(&self, c: &ShCoeffs) -> Result<f64, Reject> {
        if c.check_finite().is_err() {
            return Err(Reject::NonFinite);
        }
        let p = c.power_per_degree();
        let mean = c.mean();
        let fluct: f64 = (1..p.len())
            .map(|n| ((2 * n + 1) as f64 / (4.0 * PI)).sqrt() * p[n].sqrt())
            .sum();
        if mean - fluct > 0.0 {
            return Ok(mean - fluct);
        }
        if mean <= 0.0 {
            return Err(Reject::NotPositive);
        }
        let nf = self.degree as f64;
        for (plan, plan2, h) in &self.levels {
            let g = plan.synthesis(c).map_err(|_| Reject::NonFinite)?;
            let (gmin, gmax) = (g.min(), g.max());
            if !(gmin.is_finite() && gmax.is_finite()) {
                return Err(Reject::NonFinite);
            }
            if gmin <= 0.0 {
                return Err(Reject::NotPositive);
            }
            let nh = nf * h;
            // M ≥ max|f − c|, c the grid midpoint: from the grid (if N h < 1) or from the
            // coefficients (|f − mean| ≤ Σ_{n≥1} √((2n+1)/4π) √S_n everywhere), whichever is smaller.
            let c0 = 0.5 * (gmax + gmin);
            let m_coef = (mean - c0).abs() + fluct;
            let m_grid = if nh < 1.0 {
                0.5 * (gmax - gmin) / (1.0 - nh)
            } else {
                f64::INFINITY
            };
            let m = m_coef.min(m_grid);
            {
                let lower = gmin - nh * m;
                if lower > 0.0 {
                    return Ok(lower);
                }
                // Second order: f(x) ≥ f(y) − |∇f(y)| h − ½ N² M h².
                let mut g2 = g.clone();
                for v in &mut g2.values {
                    *v *= *v;
                }
                let c2 = plan2.analysis(&g2).map_err(|_| Reject::NonFinite)?;
                let half_lap_f2 = plan2
                    .synthesis(&laplacian_scaled(&c2, 0.5))
                    .map_err(|_| Reject::NonFinite)?;
                let lap_f = plan
                    .synthesis(&laplacian_scaled(c, 1.0))
                    .map_err(|_| Reject::NonFinite)?;
                let quad = 0.5 * nf * nf * m * h * h;
                let lower = (0..g.values.len())
                    .map(|k| {
                        let f = g.values[k];
                        let grad = (half_lap_f2.values[k] - f * lap_f.values[k])
                            .max(0.0)
                            .sqrt();
                        f - grad * h - quad
                    })
                    .fold(f64::INFINITY, f64::min);
                if lower > 0.0 {
                    return Ok(lower);
                }
            }
        }
        Err(Reject::Uncertified)
    }
}

/// Draw `opts.count` particles. Errors if a sample needs more than `max_attempts` draws.
pub fn sample(
    source: &Source,
    opts: &SampleOptions,
) -> Result<(Vec<Drawn>, SampleSummary), StatsError> {
    if opts.count == 0 {
        return Err(StatsError::Invalid(
            "-n 0: nothing to sample; ask for at least one particle".into(),
        ));
    }
    if opts.max_attempts == 0 {
        return Err(StatsError::Invalid(
            "--max-attempts must be at least 1".into(),
        ));
    }
    let degree = source.degree();
    if let Source::Uniform { lo, hi, decay, .. } = source
        && !(lo.is_finite() && hi.is_finite() && lo < hi && decay.is_finite())
    {
        return Err(StatsError::Invalid(format!(
            "uniform range [{lo}, {hi}] with decay {decay}: need finite lo < hi"
        )));
    }
    let cert = Certifier::new(degree)?;
    let measurer = GridMeasurer::new(degree)?;
    let rotator = Rotator::new(degree)?;
    let drawer = match source {
        Source::Fingerprint(fp) => Some(fp.model.drawer()?),
        Source::Uniform { .. } => None,
    };
    let one = |i: usize| -> Result<Drawn, StatsError> {
        let mut st = Stream::new(opts.seed, i as u64);
        let mut rejected = [0usize; 3];
        for attempt in 1..=opts.max_attempts {
            let (c, log_radius) = draw_once(source, drawer.as_ref(), &mut st)?;
            match cert.certify(&c) {
                Ok(lower) => {
                    let mut c = c;
                    let mut certified_min = lower;
                    if let Source::Fingerprint(fp) = source {
                        let req = (3.0 * measurer.volume(&c)? / (4.0 * PI)).cbrt();
                        let r = match log_radius {
                            Some(lr) => lr.exp(),
                            None => fp.size.draw(st.uniform()),
                        };
                        let s = r / req;
                        c = c.scaled(s);
                        certified_min *= s;
                    }
                    let rotation = if opts.random_orientation {
                        let r = random_rotation(&mut st);
                        c = rotator.rotate(&c, &r)?;
                        Some(r)
                    } else {
                        None
                    };
                    return Ok(Drawn {
                        index: i,
                        coeffs: c,
                        attempts: attempt,
                        rejected,
                        rotation,
                        certified_min,
                    });
                }
                Err(r) => rejected[r as usize] += 1,
            }
        }
        let reason = [
            "non-finite coefficients",
            "r <= 0 somewhere",
            "positivity not certifiable",
        ][(0..3).max_by_key(|&k| rejected[k]).unwrap_or(0)];
        Err(StatsError::TooManyInvalid {
            index: i + 1,
            attempts: opts.max_attempts,
            invalid: rejected.iter().sum(),
            reason: reason.into(),
        })
    };
    let run = || (0..opts.count).into_par_iter().map(one).collect::<Vec<_>>();
    let results = if opts.threads > 0 {
        rayon::ThreadPoolBuilder::new()
            .num_threads(opts.threads)
            .build()
            .map_err(|e| {
                StatsError::Invalid(format!("cannot start {} threads: {e}", opts.threads))
            })?
            .install(run)
    } else {
        run()
    };
    let mut out = Vec::with_capacity(opts.count);
    for r in results {
        out.push(r?);
    }
    let draws: usize = out.iter().map(|d| d.attempts).sum();
    let rej = |k: usize| out.iter().map(|d| d.rejected[k]).sum::<usize>();
    let summary = SampleSummary {
        source: match source {
            Source::Fingerprint(f) => format!("fingerprint, model {}, {} particles of degree {}", f.model.name(), f.count, f.degree),
            Source::Uniform { lo, hi, degree, decay } => format!(
                "uniform: a_n^m, b_n^m ~ U[{lo}, {hi}] x (n+1)^-{decay}, degree {degree}, real orthonormal basis without Condon-Shortley phase (b_n^0 = 0)"
            ),
        },
        degree,
        seed: opts.seed,
        requested: opts.count,
        produced: out.len(),
        draws,
        invalid_draws: draws - out.len(),
        invalid_rate: (draws - out.len()) as f64 / draws as f64,
        rejected_non_finite: rej(0),
        rejected_not_positive: rej(1),
        rejected_uncertified: rej(2),
        random_orientation: opts.random_orientation,
        size: match source {
            Source::Fingerprint(f) => match &f.model {
                crate::stats::models::Model::Copula(m) if m.size_variable => "each shape rescaled to an equivalent radius drawn jointly with it (ln R_eq a copula variable)".into(),
                _ => "each shape rescaled to an equivalent radius drawn from the fingerprint's size distribution, independently of the shape".into(),
            },
            Source::Uniform { .. } => "as drawn (no size normalisation)".into(),
        },
        certificate: "r > 0 everywhere: Bernstein bound |grad f| <= N max|f - c| on Gauss-Legendre grids refined up to band limit 32N".into(),
    };
    Ok((out, summary))
}

fn draw_once(
    source: &Source,
    drawer: Option<&Drawer>,
    st: &mut Stream,
) -> Result<(ShCoeffs, Option<f64>), StatsError> {
    match source {
        Source::Fingerprint(fp) => {
            let drawer = drawer.ok_or_else(|| StatsError::Invalid("no drawer".into()))?;
            let (v, log_radius) = fp.model.draw(drawer, st)?;
            Ok((from_vec(fp.degree, &v)?, log_radius))
        }
        Source::Uniform {
            lo,
            hi,
            degree,
            decay,
        } => {
            let mut c = ShCoeffs::zeros(*degree);
            let (a, b) = c.slices_mut();
            for n in 0..=*degree {
                let f = ((n + 1) as f64).powf(-decay);
                for m in 0..=n {
                    a[tri_index(n, m)] = f * st.uniform_in(*lo, *hi);
                    if m > 0 {
                        b[tri_index(n, m)] = f * st.uniform_in(*lo, *hi);
                    }
                }
            }
            Ok((c, None))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn certificate_accepts_and_rejects() {
        let cert = Certifier::new(8).unwrap();
        let mut c = ShCoeffs::sphere(1.0, 8);
        c.set(8, 3, 0.2).unwrap();
        assert!(cert.certify(&c).is_ok());
        let mut bad = ShCoeffs::sphere(1.0, 8);
        bad.set(2, 0, 4.0).unwrap();
        assert_eq!(cert.certify(&bad), Err(Reject::NotPositive));
        // Thin but positive waist (min r = 1 − 3·sqrt(5/4π)/2 ≈ 0.054): needs the second order.
        let mut thin = ShCoeffs::sphere(1.0, 8);
        thin.set(2, 0, 3.0).unwrap();
        let lower = cert.certify(&thin).unwrap();
        let true_min = 1.0 - 1.5 * (5.0 / (4.0 * PI)).sqrt();
        assert!(lower > 0.0 && lower <= true_min, "{lower} {true_min}");
        // A deep but positive dimple: needs the grid, still certified.
        let mut d = ShCoeffs::sphere(1.0, 4);
        d.set(1, 0, 1.7).unwrap();
        let cert4 = Certifier::new(4).unwrap();
        let lower = cert4.certify(&d).unwrap();
        // True minimum at the south pole: 1 − 1.7·sqrt(3/4π)... r = P00·sqrt(4π) − 1.7·sqrt(3/(4π)).
        let true_min = 1.0 - 1.7 * (3.0 / (4.0 * PI)).sqrt();
        assert!(
            lower > 0.0 && lower <= true_min + 1e-12,
            "{lower} {true_min}"
        );
    }
}
