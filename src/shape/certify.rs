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
use super::sheval::{DegreeEvaluator, DegreeGrad, DegreeHess};

/// max over the sphere of r_num / r_den.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RatioPair {
    pub num: usize,
    pub den: usize,
}

/// Result for one pair.
#[derive(Debug, Clone, Copy)]
pub struct CertifiedMax {
    /// Certified: the ratio is ≤ this everywhere.
    pub upper: f64,
    /// Attained: the ratio at `argmax` (≤ the true maximum).
    pub lower: f64,
    pub argmax: [f64; 3],
}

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

#[derive(Clone)]
struct Cell {
    face: u8,
    a0: f64,
    b0: f64,
    size: f64,
    active: Vec<u32>,
}

const FACES: [([f64; 3], [f64; 3], [f64; 3]); 6] = [
    ([1., 0., 0.], [0., 1., 0.], [0., 0., 1.]),
    ([-1., 0., 0.], [0., 0., 1.], [0., 1., 0.]),
    ([0., 1., 0.], [0., 0., 1.], [1., 0., 0.]),
    ([0., -1., 0.], [1., 0., 0.], [0., 0., 1.]),
    ([0., 0., 1.], [1., 0., 0.], [0., 1., 0.]),
    ([0., 0., -1.], [0., 1., 0.], [1., 0., 0.]),
];

#[inline]
fn face_point(face: u8, a: f64, b: f64) -> [f64; 3] {
    let (e, s, t) = FACES[face as usize];
    let p = [
        e[0] + a * s[0] + b * t[0],
        e[1] + a * s[1] + b * t[1],
        e[2] + a * s[2] + b * t[2],
    ];
    let n = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    [p[0] / n, p[1] / n, p[2] / n]
}

#[inline]
fn angle(u: [f64; 3], w: [f64; 3]) -> f64 {
    let c = [
        u[1] * w[2] - u[2] * w[1],
        u[2] * w[0] - u[0] * w[2],
        u[0] * w[1] - u[1] * w[0],
    ];
    let cr = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    let d = u[0] * w[0] + u[1] * w[1] + u[2] * w[2];
    cr.atan2(d)
}

/// Centre and covering radius of a cell.
fn cell_geometry(c: &Cell) -> ([f64; 3], f64) {
    let h = 0.5 * c.size;
    let y = face_point(c.face, c.a0 + h, c.b0 + h);
    let mut d: f64 = 0.0;
    for (da, db) in [(0.0, 0.0), (c.size, 0.0), (0.0, c.size), (c.size, c.size)] {
        d = d.max(angle(y, face_point(c.face, c.a0 + da, c.b0 + db)));
    }
    (y, d * (1.0 + 1e-9) + 1e-15)
}

fn initial_cells(per_face: usize, npairs: usize) -> Vec<Cell> {
    let size = 2.0 / per_face as f64;
    let active: Vec<u32> = (0..npairs as u32).collect();
    let mut v = Vec::with_capacity(6 * per_face * per_face);
    for face in 0..6u8 {
        for i in 0..per_face {
            for j in 0..per_face {
                v.push(Cell {
                    face,
                    a0: -1.0 + i as f64 * size,
                    b0: -1.0 + j as f64 * size,
                    size,
                    active: active.clone(),
                });
            }
        }
    }
    v
}

fn split(c: &Cell, active: Vec<u32>, out: &mut Vec<Cell>) {
    let h = 0.5 * c.size;
    for (da, db) in [(0.0, 0.0), (h, 0.0), (0.0, h), (h, h)] {
        out.push(Cell {
            face: c.face,
            a0: c.a0 + da,
            b0: c.b0 + db,
            size: h,
            active: active.clone(),
        });
    }
}

/// Prefix sums of the per-degree output: value, θ-gradient, φ-gradient of r_k for every k.
fn prefix(g: &[DegreeGrad], pv: &mut [f64], pt: &mut [f64], pp: &mut [f64]) {
    let (mut v, mut t, mut p) = (0.0, 0.0, 0.0);
    for (k, d) in g.iter().enumerate() {
        v += d.v;
        t += d.gt;
        p += d.gp;
        pv[k] = v;
        pt[k] = t;
        pp[k] = p;
    }
}

/// Σ_n n² |α_n| sup_n for h = r_num − v r_den.
fn second_bound(sup: &[f64], pair: RatioPair, v: f64) -> f64 {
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
fn third_bound(sup: &[f64], pair: RatioPair, v: f64) -> f64 {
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
fn cubic_max(g: f64, lam: f64, c3: f64, delta: f64) -> f64 {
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

/// Local ascent (Newton on the sphere, gradient steps where the Hessian is not negative
/// definite) of g = r_num/r_den from `y0`. Returns the best (g, y) seen.
fn refine_max(
    ev: &mut DegreeEvaluator,
    hs: &mut [DegreeHess],
    pair: RatioPair,
    y0: [f64; 3],
) -> (f64, [f64; 3]) {
    let sums = |hs: &[DegreeHess], k: usize| {
        let mut a = [0.0; 6];
        for d in &hs[..=k] {
            a[0] += d.v;
            a[1] += d.gt;
            a[2] += d.gp;
            a[3] += d.htt;
            a[4] += d.htp;
            a[5] += d.hpp;
        }
        a
    };
    let mut y = y0;
    let mut best = f64::NEG_INFINITY;
    let mut step_cap = 0.05;
    for _ in 0..25 {
        if !ev.eval_hess_by_degree(y, hs, 0.05) {
            break;
        }
        let a = sums(hs, pair.num);
        let b = sums(hs, pair.den);
        let g = a[0] / b[0];
        if g < best {
            break;
        }
        best = g;
        let gr = [(a[1] - g * b[1]) / b[0], (a[2] - g * b[2]) / b[0]];
        let h = [
            (a[3] - g * b[3]) / b[0],
            (a[4] - g * b[4]) / b[0],
            (a[5] - g * b[5]) / b[0],
        ];
        let det = h[0] * h[2] - h[1] * h[1];
        let mut st = if h[0] < 0.0 && det > 0.0 {
            [
                -(h[2] * gr[0] - h[1] * gr[1]) / det,
                -(-h[1] * gr[0] + h[0] * gr[1]) / det,
            ]
        } else {
            [gr[0] * 0.01, gr[1] * 0.01]
        };
        let len = st[0].hypot(st[1]);
        if len < 1e-12 {
            break;
        }
        if len > step_cap {
            st = [st[0] * step_cap / len, st[1] * step_cap / len];
        }
        let (c, s, phi) = super::sheval::angles_of(y);
        let (sp, cp) = phi.sin_cos();
        let th = [c * cp, c * sp, -s];
        let ph = [-sp, cp, 0.0];
        let mut ny = [
            y[0] + st[0] * th[0] + st[1] * ph[0],
            y[1] + st[0] * th[1] + st[1] * ph[1],
            y[2] + st[0] * th[2] + st[1] * ph[2],
        ];
        let n = (ny[0] * ny[0] + ny[1] * ny[1] + ny[2] * ny[2]).sqrt();
        ny = [ny[0] / n, ny[1] / n, ny[2] / n];
        // accept only improvements (checked at the next iteration); keep the old point otherwise
        let mut vals = vec![DegreeGrad::default(); hs.len()];
        ev.eval_grad_by_degree(ny, &mut vals);
        let an: f64 = vals[..=pair.num].iter().map(|d| d.v).sum();
        let bn: f64 = vals[..=pair.den].iter().map(|d| d.v).sum();
        if an / bn > g {
            y = ny;
        } else {
            step_cap = len * 0.25;
            if step_cap < 1e-12 {
                break;
            }
        }
    }
    (best, y)
}

fn default_per_face(degree: usize) -> usize {
    degree.clamp(4, 64)
}

/// Certified maxima of r_num / r_den for all `pairs` (denominators must be positive: certify
/// that first with [`certify_positive`]). One evaluation per cell serves all pairs.
pub fn certify_ratios(
    ev: &mut DegreeEvaluator,
    sup: &[f64],
    pairs: &[RatioPair],
    opts: &CertifyOptions,
) -> Result<Vec<CertifiedMax>, ShapeError> {
    let deg = ev.degree();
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
    let mut lower = vec![f64::NEG_INFINITY; np];
    let mut argmax = vec![[0.0, 0.0, 1.0]; np];
    let mut eps = vec![opts.rel_tol; np];
    let mut v = vec![f64::INFINITY; np];
    let mut cbound = vec![0.0; np];
    let mut c3bound = vec![0.0; np];
    let mut hs = vec![DegreeHess::default(); deg + 1];
    let mut ph = [vec![0.0; deg + 1], vec![0.0; deg + 1], vec![0.0; deg + 1]];
    let mut g = vec![DegreeGrad::default(); deg + 1];
    let (mut pv, mut pt, mut pp) = (vec![0.0; deg + 1], vec![0.0; deg + 1], vec![0.0; deg + 1]);
    let per_face = if opts.init_per_face > 0 {
        opts.init_per_face
    } else {
        default_per_face(deg)
    };
    // First pass: centres of the initial cells set the lower bounds before any test.
    let mut stack = initial_cells(per_face, np);
    let mut geo: Vec<([f64; 3], f64)> = stack.iter().map(cell_geometry).collect();
    for (y, _) in &geo {
        ev.eval_grad_by_degree(*y, &mut g);
        prefix(&g, &mut pv, &mut pt, &mut pp);
        for (i, p) in pairs.iter().enumerate() {
            if pv[p.den] <= 0.0 {
                let (c, s, phi) = super::sheval::angles_of(*y);
                return Err(ShapeError::NotPositive {
                    degree: p.den,
                    theta: s.atan2(c),
                    phi,
                    value: pv[p.den],
                });
            }
            let r = pv[p.num] / pv[p.den];
            if r > lower[i] {
                lower[i] = r;
                argmax[i] = *y;
            }
        }
    }
    // polish the lower bounds by local ascent from the best initial centres
    {
        let mut top: Vec<Vec<(f64, [f64; 3])>> = vec![Vec::new(); np];
        for (y, _) in &geo {
            ev.eval_grad_by_degree(*y, &mut g);
            prefix(&g, &mut pv, &mut pt, &mut pp);
            for (i, p) in pairs.iter().enumerate() {
                let r = pv[p.num] / pv[p.den];
                let t = &mut top[i];
                if t.len() < 3 || r > t[t.len() - 1].0 {
                    t.push((r, *y));
                    t.sort_by(|a, b| b.0.total_cmp(&a.0));
                    t.truncate(3);
                }
            }
        }
        for (i, p) in pairs.iter().enumerate() {
            for &(_, y0) in &top[i] {
                let (r, y) = refine_max(ev, &mut hs, *p, y0);
                if r > lower[i] {
                    lower[i] = r;
                    argmax[i] = y;
                }
            }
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
    let mut deep = vec![0usize; np];

    let mut pending: Vec<(Cell, [f64; 3], f64)> = stack
        .drain(..)
        .zip(geo.drain(..))
        .map(|(c, (y, d))| (c, y, d))
        .collect();
    let mut children = Vec::new();
    while let Some((cell, y, delta)) = pending.pop() {
        evaluated += 1;
        if dbg {
            let lvl = (per_face as f64 * cell.size / 2.0).log2().round().abs() as usize;
            if hist.len() <= lvl {
                hist.resize(lvl + 1, 0);
            }
            hist[lvl] += 1;
            if lvl >= 9 {
                for &i in &cell.active {
                    deep[i as usize] += 1;
                }
            }
        }
        if evaluated > opts.max_cells {
            return Err(ShapeError::NotCertified(format!(
                "the bound did not converge within {} cells",
                opts.max_cells
            )));
        }
        let kmax = cell
            .active
            .iter()
            .map(|&i| pairs[i as usize].num.max(pairs[i as usize].den))
            .max()
            .unwrap_or(0);
        let has_h = ev.eval_hess_upto(y, &mut hs, kmax, 0.05);
        {
            let (mut acc, mut hh) = ([0.0; 3], [0.0; 3]);
            for (k, d) in hs[..=kmax].iter().enumerate() {
                acc[0] += d.v;
                acc[1] += d.gt;
                acc[2] += d.gp;
                hh[0] += d.htt;
                hh[1] += d.htp;
                hh[2] += d.hpp;
                pv[k] = acc[0];
                pt[k] = acc[1];
                pp[k] = acc[2];
                ph[0][k] = hh[0];
                ph[1][k] = hh[1];
                ph[2][k] = hh[2];
            }
        }
        let mut failed: Vec<u32> = Vec::new();
        for &i in &cell.active {
            let iu = i as usize;
            let p = pairs[iu];
            let (a, b) = (pv[p.num], pv[p.den]);
            if b <= 0.0 {
                let (c, s, phi) = super::sheval::angles_of(y);
                return Err(ShapeError::NotPositive {
                    degree: p.den,
                    theta: s.atan2(c),
                    phi,
                    value: b,
                });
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
            let gt = pt[p.num] - vi * pt[p.den];
            let gp = pp[p.num] - vi * pp[p.den];
            let gn = gt.hypot(gp);
            let mut bound = h + delta * gn + 0.5 * delta * delta * cbound[iu];
            if has_h {
                let a = ph[0][p.num] - vi * ph[0][p.den];
                let b = ph[1][p.num] - vi * ph[1][p.den];
                let c = ph[2][p.num] - vi * ph[2][p.den];
                let lam = 0.5 * (a + c) + (0.25 * (a - c) * (a - c) + b * b).sqrt();
                bound = bound.min(h + cubic_max(gn, lam, c3bound[iu], delta));
            }
            let slack = 1e-13 * (a.abs() + vi * b.abs());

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
            children.clear();
            split(&cell, failed, &mut children);
            for c in children.drain(..) {
                let (yc, dc) = cell_geometry(&c);
                pending.push((c, yc, dc));
            }
        }
    }
    if std::env::var("SHAPE_DEBUG").is_ok() {
        eprintln!(
            "certify_ratios: {} pairs, {} cells, eps {:?} levels {:?}\n deep {:?}\n eps {:?}\n gap {:?}",
            np,
            evaluated,
            &eps[..np.min(4)],
            hist,
            deep,
            eps,
            (0..np).map(|i| v[i] / lower[i] - 1.0).collect::<Vec<_>>()
        );
    }
    Ok((0..np)
        .map(|i| CertifiedMax {
            upper: v[i],
            lower: lower[i],
            argmax: argmax[i],
        })
        .collect())
}

/// Certified positivity of r_k for each k in `degrees`: returns a certified lower bound of
/// min r_k (> 0), or [`ShapeError::NotPositive`] with a direction where r_k ≤ 0.
pub fn certify_positive(
    ev: &mut DegreeEvaluator,
    sup: &[f64],
    degrees: &[usize],
    opts: &CertifyOptions,
) -> Result<Vec<f64>, ShapeError> {
    let deg = ev.degree();
    let nd = degrees.len();
    let cb: Vec<f64> = degrees
        .iter()
        .map(|&k| (1..=k).map(|n| (n * n) as f64 * sup[n]).sum())
        .collect();
    let mut lowest = vec![f64::INFINITY; nd];
    let mut g = vec![DegreeGrad::default(); deg + 1];
    let (mut pv, mut pt, mut pp) = (vec![0.0; deg + 1], vec![0.0; deg + 1], vec![0.0; deg + 1]);
    let per_face = if opts.init_per_face > 0 {
        opts.init_per_face
    } else {
        default_per_face(deg)
    };
    let mut pending: Vec<Cell> = initial_cells(per_face, nd);
    let mut evaluated = 0usize;
    let mut children = Vec::new();
    while let Some(cell) = pending.pop() {
        evaluated += 1;
        if evaluated > opts.max_cells {
            return Err(ShapeError::NotCertified(
                "positivity check did not converge".into(),
            ));
        }
        let (y, delta) = cell_geometry(&cell);
        ev.eval_grad_by_degree(y, &mut g);
        prefix(&g, &mut pv, &mut pt, &mut pp);
        let mut failed = Vec::new();
        for &i in &cell.active {
            let iu = i as usize;
            let k = degrees[iu];
            let r = pv[k];
            if r <= 0.0 {
                let (c, s, phi) = super::sheval::angles_of(y);
                return Err(ShapeError::NotPositive {
                    degree: k,
                    theta: s.atan2(c),
                    phi,
                    value: r,
                });
            }
            let lb = r - delta * pt[k].hypot(pp[k]) - 0.5 * delta * delta * cb[iu];
            if lb > 0.5 * r {
                lowest[iu] = lowest[iu].min(lb);
            } else {
                if delta < opts.min_delta {
                    return Err(ShapeError::NotCertified(format!(
                        "r_{k} comes within {:e} of zero; positivity cannot be certified",
                        r
                    )));
                }
                failed.push(i);
            }
        }
        if !failed.is_empty() {
            children.clear();
            split(&cell, failed, &mut children);
            pending.append(&mut children);
        }
    }
    if std::env::var("SHAPE_DEBUG").is_ok() {
        eprintln!("certify_positive: {} degrees, {} cells", nd, evaluated);
    }
    Ok(lowest)
}
