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

/// Within this distance of a pole (in sin θ) the (θ̂, φ̂) frame of the Hessian is singular: cells
/// there use the second-order (gradient) bound only, and Newton steps stop.
const HESSIAN_POLE_GUARD: f64 = 0.05;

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

/// A cell of the cube sphere: the square [a0, a0 + size] × [b0, b0 + size] of gnomonic
/// coordinates on `face`, its centre direction and covering radius, and the range of its
/// active items (pairs or degrees still to pass) in the queue's arena.
#[derive(Clone, Copy)]
struct Cell {
    face: u8,
    a0: f64,
    b0: f64,
    size: f64,
    centre: [f64; 3],
    delta: f64,
    act_start: u32,
    act_len: u32,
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
    let inv = 1.0 / (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    [p[0] * inv, p[1] * inv, p[2] * inv]
}

/// Covering radius of a cell from its centre `y` and its corners: the largest geodesic
/// distance, 2 asin(chord/2) of the longest chord (monotone in the chord), padded for rounding.
fn covering_radius(y: [f64; 3], corners: [[f64; 3]; 4]) -> f64 {
    let mut chord2: f64 = 0.0;
    for q in corners {
        let d = [q[0] - y[0], q[1] - y[1], q[2] - y[2]];
        chord2 = chord2.max(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    }
    let d = 2.0 * (0.5 * chord2.sqrt()).min(1.0).asin();
    d * (1.0 + 1e-9) + 1e-15
}

/// The cells still to test (a stack: depth first) and the arena of their active items. Cells
/// are pushed with their items appended to the arena, so the stack order is the arena order
/// and popping a batch frees the arena's tail: the arena never outgrows the stack.
struct CellQueue {
    cells: Vec<Cell>,
    arena: Vec<u32>,
}

/// A batch of cells popped from a [`CellQueue`], with a copy of their active items.
struct CellBatch {
    cells: Vec<Cell>,
    items: Vec<u32>,
    /// Start of each cell's items in `items` (one more entry than cells).
    starts: Vec<usize>,
}

impl CellBatch {
    fn with_capacity(n: usize) -> Self {
        CellBatch {
            cells: Vec::with_capacity(n),
            items: Vec::new(),
            starts: Vec::with_capacity(n + 1),
        }
    }

    fn len(&self) -> usize {
        self.cells.len()
    }

    /// Active items of the lane-th cell.
    fn active(&self, lane: usize) -> &[u32] {
        &self.items[self.starts[lane]..self.starts[lane + 1]]
    }

    /// Centres as lane directions, and the highest degree any active item (`degree_of`) needs.
    fn directions(&self, degree_of: impl Fn(u32) -> usize) -> ([[f64; 3]; LANES], usize) {
        let mut dirs = [[0.0; 3]; LANES];
        for (d, c) in dirs.iter_mut().zip(&self.cells) {
            *d = c.centre;
        }
        let kmax = self.items.iter().map(|&i| degree_of(i)).max().unwrap_or(0);
        (dirs, kmax)
    }
}

impl CellQueue {
    /// `per_face`² cells on each face of the cube, each with items 0..n_items active.
    fn initial(per_face: usize, n_items: usize) -> Self {
        let size = 2.0 / per_face as f64;
        let n_cells = 6 * per_face * per_face;
        let mut q = CellQueue {
            cells: Vec::with_capacity(n_cells),
            arena: Vec::with_capacity(n_cells * n_items),
        };
        let items: Vec<u32> = (0..n_items as u32).collect();
        // lattice of corners, one face at a time, shared by neighbouring cells
        let np = per_face + 1;
        let mut lattice = vec![[0.0; 3]; np * np];
        for face in 0..6u8 {
            for i in 0..np {
                for j in 0..np {
                    lattice[i * np + j] =
                        face_point(face, -1.0 + i as f64 * size, -1.0 + j as f64 * size);
                }
            }
            for i in 0..per_face {
                for j in 0..per_face {
                    let (a0, b0) = (-1.0 + i as f64 * size, -1.0 + j as f64 * size);
                    let y = face_point(face, a0 + 0.5 * size, b0 + 0.5 * size);
                    let corners = [
                        lattice[i * np + j],
                        lattice[(i + 1) * np + j],
                        lattice[i * np + j + 1],
                        lattice[(i + 1) * np + j + 1],
                    ];
                    q.push(face, a0, b0, size, y, covering_radius(y, corners), &items);
                }
            }
        }
        q
    }

    #[allow(clippy::too_many_arguments)]
    fn push(&mut self, face: u8, a0: f64, b0: f64, size: f64, y: [f64; 3], d: f64, act: &[u32]) {
        self.cells.push(Cell {
            face,
            a0,
            b0,
            size,
            centre: y,
            delta: d,
            act_start: self.arena.len() as u32,
            act_len: act.len() as u32,
        });
        self.arena.extend_from_slice(act);
    }

    fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Pops up to [`LANES`] cells into `batch` (copying their items) and frees their arena.
    fn pop_batch(&mut self, batch: &mut CellBatch) {
        batch.cells.clear();
        batch.items.clear();
        batch.starts.clear();
        let keep = self.cells.len().saturating_sub(LANES);
        let popped = self.cells.len() - keep;
        let mut arena_end = self.arena.len();
        for _ in 0..popped {
            let c = self.cells.pop().expect("counted above");
            batch.starts.push(batch.items.len());
            let (s, l) = (c.act_start as usize, c.act_len as usize);
            batch.items.extend_from_slice(&self.arena[s..s + l]);
            arena_end = arena_end.min(s);
            batch.cells.push(c);
        }
        batch.starts.push(batch.items.len());
        self.arena.truncate(arena_end);
    }

    /// Splits `c` in four, each child carrying the items still `active`. The children's nine
    /// corners are shared.
    fn split(&mut self, c: &Cell, active: &[u32]) {
        let h = 0.5 * c.size;
        let mut lat = [[[0.0; 3]; 3]; 3];
        for (i, row) in lat.iter_mut().enumerate() {
            for (j, p) in row.iter_mut().enumerate() {
                *p = face_point(c.face, c.a0 + i as f64 * h, c.b0 + j as f64 * h);
            }
        }
        for (i, j) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let (a0, b0) = (c.a0 + i as f64 * h, c.b0 + j as f64 * h);
            let y = face_point(c.face, a0 + 0.5 * h, b0 + 0.5 * h);
            let corners = [lat[i][j], lat[i + 1][j], lat[i][j + 1], lat[i + 1][j + 1]];
            self.push(c.face, a0, b0, h, y, covering_radius(y, corners), active);
        }
    }
}

/// One lane of a batch whose per-degree output was summed in place over degrees
/// ([`cumulate`]): r_k and its gradient and covariant Hessian for every truncation k.
#[derive(Clone, Copy)]
struct Lane<'a> {
    b: &'a [DegreeLanes],
    k: usize,
}

impl Lane<'_> {
    fn v(&self, i: usize) -> f64 {
        self.b[i].v[self.k]
    }
    fn t(&self, i: usize) -> f64 {
        self.b[i].gt[self.k]
    }
    fn p(&self, i: usize) -> f64 {
        self.b[i].gp[self.k]
    }
    fn htt(&self, i: usize) -> f64 {
        self.b[i].htt[self.k]
    }
    fn htp(&self, i: usize) -> f64 {
        self.b[i].htp[self.k]
    }
    fn hpp(&self, i: usize) -> f64 {
        self.b[i].hpp[self.k]
    }
}

/// Per-degree contributions → truncations: out[k] ← Σ_{n ≤ k} out[n], all lanes at once.
fn cumulate(out: &mut [DegreeLanes], hessian: bool) {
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
fn eval_truncations(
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
/// definite) of g = r_num/r_den, one task (pair, start) per lane, [`LANES`] tasks in lock
/// step. Returns the best (g, y) seen per task.
fn refine_max(
    ev: &ByDegreeEvaluator,
    buf: &mut [DegreeLanes],
    tasks: &[(RatioPair, [f64; 3])],
) -> Vec<(f64, [f64; 3])> {
    let mut result = Vec::with_capacity(tasks.len());
    for chunk in tasks.chunks(LANES) {
        let nl = chunk.len();
        let top = chunk
            .iter()
            .map(|(p, _)| p.num.max(p.den))
            .max()
            .unwrap_or(0);
        let mut y = [[0.0, 0.0, 1.0]; LANES];
        let mut ny = [[0.0, 0.0, 1.0]; LANES];
        let mut best = [f64::NEG_INFINITY; LANES];
        let mut g = [0.0; LANES];
        let mut len = [0.0; LANES];
        let mut step_cap = [0.05; LANES];
        let mut live = [false; LANES];
        for (k, (_, y0)) in chunk.iter().enumerate() {
            y[k] = *y0;
            live[k] = true;
        }
        for _ in 0..25 {
            if !live.iter().any(|&l| l) {
                break;
            }
            let valid = eval_truncations(ev, &y[..nl], top, Derivatives::Hessian, buf);
            for k in 0..nl {
                if !live[k] {
                    continue;
                }
                if !valid[k] {
                    live[k] = false;
                    continue;
                }
                let pre = Lane { b: buf, k };
                let (a, b) = (chunk[k].0.num, chunk[k].0.den);
                let den = pre.v(b);
                g[k] = pre.v(a) / den;
                if g[k] < best[k] {
                    live[k] = false;
                    continue;
                }
                best[k] = g[k];
                let gk = g[k];
                let gr = [
                    (pre.t(a) - gk * pre.t(b)) / den,
                    (pre.p(a) - gk * pre.p(b)) / den,
                ];
                let h = [
                    (pre.htt(a) - gk * pre.htt(b)) / den,
                    (pre.htp(a) - gk * pre.htp(b)) / den,
                    (pre.hpp(a) - gk * pre.hpp(b)) / den,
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
                len[k] = st[0].hypot(st[1]);
                if len[k] < 1e-12 {
                    live[k] = false;
                    continue;
                }
                if len[k] > step_cap[k] {
                    st = [st[0] * step_cap[k] / len[k], st[1] * step_cap[k] / len[k]];
                }
                let (c, s, phi) = angles_of(y[k]);
                let (sp, cp) = phi.sin_cos();
                let th = [c * cp, c * sp, -s];
                let ph = [-sp, cp, 0.0];
                let mut q = [
                    y[k][0] + st[0] * th[0] + st[1] * ph[0],
                    y[k][1] + st[0] * th[1] + st[1] * ph[1],
                    y[k][2] + st[0] * th[2] + st[1] * ph[2],
                ];
                let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
                q = [q[0] / n, q[1] / n, q[2] / n];
                ny[k] = q;
            }
            // accept only improvements (checked at the next iteration); keep the old point otherwise
            eval_truncations(ev, &ny[..nl], top, Derivatives::ValueOnly, buf);
            for k in 0..nl {
                if !live[k] {
                    continue;
                }
                let (a, b) = (chunk[k].0.num, chunk[k].0.den);
                let (an, bn) = (buf[a].v[k], buf[b].v[k]);
                if an / bn > g[k] {
                    y[k] = ny[k];
                } else {
                    step_cap[k] = len[k] * 0.25;
                    if step_cap[k] < 1e-12 {
                        live[k] = false;
                    }
                }
            }
        }
        for k in 0..nl {
            result.push((best[k], y[k]));
        }
    }
    result
}

/// Cells per cube-face edge at the start: about one per degree, the scale on which a degree-N
/// ratio varies. Measured on 50 real degree-30 particles (session 3): 0.5–1.4 per degree cost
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
        // values and gradients first; the Hessians only where the cheap bound fails somewhere
        eval_truncations(
            ev,
            &dirs[..batch.len()],
            kmax,
            Derivatives::Gradient,
            &mut buf,
        );
        let cheap_passes = batch.cells.iter().enumerate().all(|(lane, cell)| {
            let pre = Lane { b: &buf, k: lane };
            let delta = cell.delta;
            batch.active(lane).iter().all(|&i| {
                let iu = i as usize;
                match pairs.get(iu) {
                    None => {
                        pos_bounds[iu - np].passes_without_hessian(&pre, positive[iu - np], delta)
                    }
                    Some(&p) => {
                        let (a, b) = (pre.v(p.num), pre.v(p.den));
                        let vi = v[iu];
                        let gt = pre.t(p.num) - vi * pre.t(p.den);
                        let gp = pre.p(p.num) - vi * pre.p(p.den);
                        let gn = (gt * gt + gp * gp).sqrt();
                        let slack = 1e-13 * (a.abs() + vi * b.abs());
                        b > 0.0
                            && a / b <= lower[iu]
                            && a - vi * b + delta * gn + 0.5 * delta * delta * cbound[iu] + slack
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

/// Bernstein bounds of the second and third derivatives of r_k along great circles, for the
/// positivity test of a cell.
struct PositivityBounds {
    second: f64,
    third: f64,
}

impl PositivityBounds {
    fn new(sup: &[f64], k: usize) -> Self {
        PositivityBounds {
            second: (1..=k).map(|n| (n * n) as f64 * sup[n]).sum(),
            third: (1..=k).map(|n| (n * n * n) as f64 * sup[n]).sum(),
        }
    }

    /// r(x) ≥ r(y) − δ|∇r| − ½δ²·second, or with the Hessian at y (smallest eigenvalue λ):
    /// r(x) ≥ r(y) − max_t (|∇r| t − ½λ t² + third·t³/6), t ≤ δ. The cell passes when that
    /// lower bound exceeds r(y)/2; returns the bound then.
    fn test(&self, pre: &Lane, k: usize, delta: f64, hessian: bool) -> Option<f64> {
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
    fn check(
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
    fn passes_without_hessian(&self, pre: &Lane, k: usize, delta: f64) -> bool {
        let r = pre.v(k);
        let gn = (pre.t(k) * pre.t(k) + pre.p(k) * pre.p(k)).sqrt();
        r - delta * gn - 0.5 * delta * delta * self.second > 0.5 * r
    }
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
