//! Certified maxima over the whole sphere of ratios r_num / r_den of truncations of one
//! expansion (r_k = Σ_{n ≤ k} r_n), and certified positivity, by branch and bound on the
//! cube sphere.
//!
//! **Argument.** Let h = r_num − v·r_den, a spherical polynomial, and write h = Σ_n α_n r_n with
//! α_n = [n ≤ num] − v[n ≤ den]. Let y be the centre of a cell and δ the largest geodesic
//! distance from y to a point of the cell (attained at a corner: the cells are spherical
//! quadrilaterals bounded by great-circle arcs). Any x of the cell lies on a great circle
//! through y at arc length t ≤ δ: x = y cos t + w sin t. Along that circle each r_n is a
//! trigonometric polynomial of degree ≤ n, so by Bernstein's inequality |d²r_n/dt²| ≤ n²·‖r_n‖∞,
//! and ‖r_n‖∞ ≤ ‖c_n‖₂ sqrt((2n + 1)/4π) (addition theorem). Taylor's theorem then gives
//!
//!   h(x) ≤ h(y) + δ |∇_S h(y)| + ½ δ² Σ_n n² |α_n| ‖r_n‖∞.
//!
//! If the right-hand side is < 0 for a cell, r_num < v·r_den on the whole cell, and where
//! r_den > 0 (certified first) the ratio is < v there. Cells that fail are split in four. The
//! candidate v is kept at L(1 + ε), L the largest ratio seen at any cell centre (a value the
//! function attains): v only grows, so cells passed earlier stay passed. When no cell is left,
//! L ≤ max ≤ v ≤ (1 + ε)·max. If cells shrink below `min_delta` without passing, ε is doubled
//! (up to `max_rel_tol`), else the bound is reported as not certifiable.

use super::ShapeError;
use super::truncations::angles_of;
use crate::math::by_degree::{ByDegreeEvaluator, DegreeLanes, Derivatives, LANES};

mod ascent;
mod bounds;
mod cells;

use ascent::*;
use bounds::*;
use cells::*;

/// Within this distance of a pole (in sin θ) the (θ̂, φ̂) frame of the Hessian is singular: cells
/// there use the second-order (gradient) bound only, and Newton steps stop.
const HESSIAN_POLE_GUARD: f64 = 0.05;

/// max over the sphere of r_num / r_den.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RatioPair {
    /// Degree of the numerator truncation r_num.
    pub num: usize,
    /// Degree of the denominator truncation r_den (must be positive everywhere).
    pub den: usize,
}

/// Result for one pair.
#[derive(Debug, Clone, Copy)]
pub struct CertifiedMax {
    /// Certified: the ratio is ≤ this everywhere.
    pub upper: f64,
    /// Attained: the ratio at `argmax` (≤ the true maximum).
    pub lower: f64,
    /// Unit direction where `lower` is attained.
    pub argmax: [f64; 3],
}

/// Tolerances and limits of the branch and bound on the cube sphere.
#[derive(Debug, Clone, Copy)]
pub struct CertifyOptions {
    /// Target relative gap upper/lower − 1.
    pub rel_tol: f64,
    /// Give up beyond this gap.
    pub max_rel_tol: f64,
    /// Smallest cell radius (radians) before the gap is widened.
    pub min_delta: f64,
    /// Cells per cube face edge at the start (0: from the degree).
    pub init_per_face: usize,
    /// Hard limit on evaluated cells.
    pub max_cells: usize,
}

impl Default for CertifyOptions {
    fn default() -> Self {
        CertifyOptions {
            rel_tol: 2e-6,
            max_rel_tol: 1e-4,
            min_delta: 1e-7,
            init_per_face: 0,
            max_cells: 20_000_000,
        }
    }
}

/// Cells per cube-face edge at the start: about one per degree, the scale on which a degree-N
/// ratio varies. Measured on 50 real degree-30 particles: 0.5–1.4 per degree cost
/// the same within noise, 2 per degree twice as much; a coarser first pass of cell centres
/// (every 3rd to 9th) made the tree 25–80 % larger.
fn default_per_face(degree: usize) -> usize {
    degree.clamp(4, 64)
}

fn not_positive(y: [f64; 3], degree: usize, value: f64) -> ShapeError {
    let (c, s, phi) = angles_of(y);
    ShapeError::NotPositive {
        degree,
        theta: s.atan2(c),
        phi,
        value,
    }
}

/// Certified maxima of r_num / r_den for all `pairs` (denominators must be positive: certify
/// that first with [`certify_positive`], or together with [`certify_ratios_and_positivity`]).
/// One evaluation per cell serves all pairs; cells are evaluated [`LANES`] at a time.
pub fn certify_ratios(
    ev: &ByDegreeEvaluator,
    sup: &[f64],
    pairs: &[RatioPair],
    opts: &CertifyOptions,
) -> Result<Vec<CertifiedMax>, ShapeError> {
    Ok(certify_ratios_and_positivity(ev, sup, pairs, &[], opts)?.0)
}

/// [`certify_ratios`] and [`certify_positive`] for `positive` in one branch and bound: the
/// positivity items ride along in the cells the pairs need anyway (the test of each item is
/// that of its own function). Returns the maxima and, per positive degree, a certified lower
/// bound of min r_k (> 0).
pub fn certify_ratios_and_positivity(
    ev: &ByDegreeEvaluator,
    sup: &[f64],
    pairs: &[RatioPair],
    positive: &[usize],
    opts: &CertifyOptions,
) -> Result<(Vec<CertifiedMax>, Vec<f64>), ShapeError> {
    let deg = ev.degree();
    if let Some(&k) = positive.iter().find(|&&k| k > deg) {
        return Err(ShapeError::Invalid(format!(
            "positivity of r_{k} needs degree {k} but the expansion has degree {deg}"
        )));
    }
    let pos_bounds: Vec<PositivityBounds> = positive
        .iter()
        .map(|&k| PositivityBounds::new(sup, k))
        .collect();
    let mut lowest = vec![f64::INFINITY; positive.len()];
    for p in pairs {
        if p.num > deg || p.den > deg {
            return Err(ShapeError::Invalid(format!(
                "ratio r_{}/r_{} needs degree {} but the expansion has degree {deg}",
                p.num,
                p.den,
                p.num.max(p.den)
            )));
        }
    }
    let np = pairs.len();
    let top_all = pairs.iter().map(|p| p.num.max(p.den)).max().unwrap_or(0);
    let mut lower = vec![f64::NEG_INFINITY; np];
    let mut argmax = vec![[0.0, 0.0, 1.0]; np];
    let mut eps = vec![opts.rel_tol; np];
    let mut v = vec![f64::INFINITY; np];
    let mut cbound = vec![0.0; np];
    let mut c3bound = vec![0.0; np];
    let mut buf = vec![DegreeLanes::default(); deg + 1];
    let per_face = if opts.init_per_face > 0 {
        opts.init_per_face
    } else {
        default_per_face(deg)
    };
    // First pass: centres of the initial cells set the lower bounds before any test, and
    // the three best centres per pair seed a local ascent.
    // items 0..np are the pairs, np.. the positivity degrees
    let mut pending = CellQueue::initial(per_face, np + positive.len());
    let mut top: Vec<Vec<(f64, [f64; 3])>> = vec![Vec::new(); np];
    let first_pass = if np > 0 { &pending.cells[..] } else { &[] };
    for chunk in first_pass.chunks(LANES) {
        let mut dirs = [[0.0; 3]; LANES];
        for (d, c) in dirs.iter_mut().zip(chunk) {
            *d = c.centre;
        }
        eval_truncations(
            ev,
            &dirs[..chunk.len()],
            top_all,
            Derivatives::ValueOnly,
            &mut buf,
        );
        for (lane, cell) in chunk.iter().enumerate() {
            let y = &cell.centre;
            let pre = Lane { b: &buf, k: lane };
            for (i, p) in pairs.iter().enumerate() {
                if pre.v(p.den) <= 0.0 {
                    return Err(not_positive(*y, p.den, pre.v(p.den)));
                }
                let r = pre.v(p.num) / pre.v(p.den);
                if r > lower[i] {
                    lower[i] = r;
                    argmax[i] = *y;
                }
                let t = &mut top[i];
                if t.len() < 3 || r > t[t.len() - 1].0 {
                    t.push((r, *y));
                    t.sort_by(|a, b| b.0.total_cmp(&a.0));
                    t.truncate(3);
                }
            }
        }
    }
    let tasks: Vec<(RatioPair, [f64; 3])> = pairs
        .iter()
        .zip(&top)
        .flat_map(|(p, t)| t.iter().map(move |&(_, y0)| (*p, y0)))
        .collect();
    let owners: Vec<usize> = top
        .iter()
        .enumerate()
        .flat_map(|(i, t)| std::iter::repeat_n(i, t.len()))
        .collect();
    for ((r, y), &i) in refine_max(ev, &mut buf, &tasks).into_iter().zip(&owners) {
        if r > lower[i] {
            lower[i] = r;
            argmax[i] = y;
        }
    }
    for i in 0..np {
        v[i] = lower[i] * (1.0 + eps[i]);
        cbound[i] = second_bound(sup, pairs[i], v[i]);
        c3bound[i] = third_bound(sup, pairs[i], v[i]);
    }
    let mut evaluated = 0usize;
    let dbg = std::env::var("SHAPE_DEBUG").is_ok();
    let mut hist: Vec<usize> = Vec::new();

    let mut batch = CellBatch::with_capacity(LANES);
    let mut failed: Vec<u32> = Vec::new();
    while !pending.is_empty() {
        pending.pop_batch(&mut batch);
        evaluated += batch.len();
        if evaluated > opts.max_cells {
            return Err(ShapeError::NotCertified(format!(
                "the bound did not converge within {} cells",
                opts.max_cells
            )));
        }
        let (dirs, kmax) = batch.directions(|i| match pairs.get(i as usize) {
            Some(p) => p.num.max(p.den),
            None => positive[i as usize - np],
        });
        // positivity alone: values and gradients first, the Hessians only where the cheap
        // bound fails somewhere (with ratio pairs that is rare enough that the Hessians are
        // evaluated at once: measured on degree-30 particles)
        if np == 0 {
            eval_truncations(
                ev,
                &dirs[..batch.len()],
                kmax,
                Derivatives::Gradient,
                &mut buf,
            );
        }
        let cheap_passes = np == 0
            && batch.cells.iter().enumerate().all(|(lane, cell)| {
                let pre = Lane { b: &buf, k: lane };
                let delta = cell.delta;
                batch.active(lane).iter().all(|&i| {
                    let iu = i as usize;
                    match pairs.get(iu) {
                        None => pos_bounds[iu - np].passes_without_hessian(
                            &pre,
                            positive[iu - np],
                            delta,
                        ),
                        Some(&p) => {
                            let (a, b) = (pre.v(p.num), pre.v(p.den));
                            let vi = v[iu];
                            let gt = pre.t(p.num) - vi * pre.t(p.den);
                            let gp = pre.p(p.num) - vi * pre.p(p.den);
                            let gn = (gt * gt + gp * gp).sqrt();
                            let slack = 1e-13 * (a.abs() + vi * b.abs());
                            b > 0.0
                                && a / b <= lower[iu]
                                && a - vi * b
                                    + delta * gn
                                    + 0.5 * delta * delta * cbound[iu]
                                    + slack
                                    < 0.0
                        }
                    }
                })
            });
        let has_h = if cheap_passes {
            [false; LANES]
        } else {
            eval_truncations(
                ev,
                &dirs[..batch.len()],
                kmax,
                Derivatives::Hessian,
                &mut buf,
            )
        };
        for (lane, cell) in batch.cells.iter().enumerate() {
            let (y, delta) = (cell.centre, cell.delta);
            if dbg {
                let lvl = (per_face as f64 * cell.size / 2.0).log2().round().abs() as usize;
                if hist.len() <= lvl {
                    hist.resize(lvl + 1, 0);
                }
                hist[lvl] += 1;
            }
            let pre = Lane { b: &buf, k: lane };
            failed.clear();
            for &i in batch.active(lane) {
                let iu = i as usize;
                if iu >= np {
                    let d = iu - np;
                    let cell_at = (y, delta, has_h[lane]);
                    match pos_bounds[d].check(&pre, positive[d], cell_at, opts.min_delta)? {
                        Some(lb) => lowest[d] = lowest[d].min(lb),
                        None => failed.push(i),
                    }
                    continue;
                }
                let p = pairs[iu];
                let (a, b) = (pre.v(p.num), pre.v(p.den));
                if b <= 0.0 {
                    return Err(not_positive(y, p.den, b));
                }
                let r = a / b;
                if r > lower[iu] {
                    lower[iu] = r;
                    argmax[iu] = y;
                    let nv = r * (1.0 + eps[iu]);
                    if nv > v[iu] {
                        v[iu] = nv;
                        cbound[iu] = second_bound(sup, p, nv);
                        c3bound[iu] = third_bound(sup, p, nv);
                    }
                }
                let vi = v[iu];
                let h = a - vi * b;
                let gt = pre.t(p.num) - vi * pre.t(p.den);
                let gp = pre.p(p.num) - vi * pre.p(p.den);
                let gn = (gt * gt + gp * gp).sqrt();
                let slack = 1e-13 * (a.abs() + vi * b.abs());
                let mut bound = h + delta * gn + 0.5 * delta * delta * cbound[iu];
                // the Hessian bound only where the cheap one does not already pass
                if has_h[lane] && bound + slack >= 0.0 {
                    let ht = pre.htt(p.num) - vi * pre.htt(p.den);
                    let hm = pre.htp(p.num) - vi * pre.htp(p.den);
                    let hp = pre.hpp(p.num) - vi * pre.hpp(p.den);
                    let lam = 0.5 * (ht + hp) + (0.25 * (ht - hp) * (ht - hp) + hm * hm).sqrt();
                    bound = bound.min(h + cubic_max(gn, lam, c3bound[iu], delta));
                }

                if bound + slack >= 0.0 {
                    if delta < opts.min_delta {
                        // widen this pair's gap: v grows, earlier passes stay valid
                        eps[iu] *= 2.0;
                        if eps[iu] > opts.max_rel_tol {
                            return Err(ShapeError::NotCertified(format!(
                                "max of r_{}/r_{} could not be bounded within relative {:e} (does r_{} come close to zero?)",
                                p.num, p.den, opts.max_rel_tol, p.den
                            )));
                        }
                        v[iu] = lower[iu] * (1.0 + eps[iu]);
                        cbound[iu] = second_bound(sup, p, v[iu]);
                        c3bound[iu] = third_bound(sup, p, v[iu]);
                    }
                    failed.push(i);
                }
            }
            if !failed.is_empty() {
                pending.split(cell, &failed);
            }
        }
    }
    if dbg {
        eprintln!(
            "certify_ratios: {} pairs, {} cells, levels {:?}\n eps {:?}\n gap {:?}",
            np,
            evaluated,
            hist,
            eps,
            (0..np).map(|i| v[i] / lower[i] - 1.0).collect::<Vec<_>>()
        );
    }
    let maxima = (0..np)
        .map(|i| CertifiedMax {
            upper: v[i],
            lower: lower[i],
            argmax: argmax[i],
        })
        .collect();
    Ok((maxima, lowest))
}

/// Certified positivity of r_k for each k in `degrees`: returns a certified lower bound of
/// min r_k (> 0), or [`ShapeError::NotPositive`] with a direction where r_k ≤ 0 (the branch and
/// bound of [`certify_ratios_and_positivity`] without ratio pairs).
pub fn certify_positive(
    ev: &ByDegreeEvaluator,
    sup: &[f64],
    degrees: &[usize],
    opts: &CertifyOptions,
) -> Result<Vec<f64>, ShapeError> {
    Ok(certify_ratios_and_positivity(ev, sup, &[], degrees, opts)?.1)
}
