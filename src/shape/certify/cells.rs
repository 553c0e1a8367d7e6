//! The cells of the branch and bound: squares of gnomonic coordinates on the six faces of the
//! cube sphere, their centres and covering radii, and the depth-first queue with its arena of
//! active items.

use super::*;

/// A cell of the cube sphere: the square [a0, a0 + size] × [b0, b0 + size] of gnomonic
/// coordinates on `face`, its centre direction and covering radius, and the range of its
/// active items (pairs or degrees still to pass) in the queue's arena.
#[derive(Clone, Copy)]
pub(super) struct Cell {
    pub(super) face: u8,
    pub(super) a0: f64,
    pub(super) b0: f64,
    pub(super) size: f64,
    pub(super) centre: [f64; 3],
    pub(super) delta: f64,
    pub(super) act_start: u32,
    pub(super) act_len: u32,
}

pub(super) const FACES: [([f64; 3], [f64; 3], [f64; 3]); 6] = [
    ([1., 0., 0.], [0., 1., 0.], [0., 0., 1.]),
    ([-1., 0., 0.], [0., 0., 1.], [0., 1., 0.]),
    ([0., 1., 0.], [0., 0., 1.], [1., 0., 0.]),
    ([0., -1., 0.], [1., 0., 0.], [0., 0., 1.]),
    ([0., 0., 1.], [1., 0., 0.], [0., 1., 0.]),
    ([0., 0., -1.], [0., 1., 0.], [1., 0., 0.]),
];

#[inline]
pub(super) fn face_point(face: u8, a: f64, b: f64) -> [f64; 3] {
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
pub(super) fn covering_radius(y: [f64; 3], corners: [[f64; 3]; 4]) -> f64 {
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
pub(super) struct CellQueue {
    pub(super) cells: Vec<Cell>,
    pub(super) arena: Vec<u32>,
}

/// A batch of cells popped from a [`CellQueue`], with a copy of their active items.
pub(super) struct CellBatch {
    pub(super) cells: Vec<Cell>,
    pub(super) items: Vec<u32>,
    /// Start of each cell's items in `items` (one more entry than cells).
    pub(super) starts: Vec<usize>,
}

impl CellBatch {
    pub(super) fn with_capacity(n: usize) -> Self {
        CellBatch {
            cells: Vec::with_capacity(n),
            items: Vec::new(),
            starts: Vec::with_capacity(n + 1),
        }
    }

    pub(super) fn len(&self) -> usize {
        self.cells.len()
    }

    /// Active items of the lane-th cell.
    pub(super) fn active(&self, lane: usize) -> &[u32] {
        &self.items[self.starts[lane]..self.starts[lane + 1]]
    }

    /// Centres as lane directions, and the highest degree any active item (`degree_of`) needs.
    pub(super) fn directions(
        &self,
        degree_of: impl Fn(u32) -> usize,
    ) -> ([[f64; 3]; LANES], usize) {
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
    pub(super) fn initial(per_face: usize, n_items: usize) -> Self {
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
    pub(super) fn push(
        &mut self,
        face: u8,
        a0: f64,
        b0: f64,
        size: f64,
        y: [f64; 3],
        d: f64,
        act: &[u32],
    ) {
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

    pub(super) fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Pops up to [`LANES`] cells into `batch` (copying their items) and frees their arena.
    pub(super) fn pop_batch(&mut self, batch: &mut CellBatch) {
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
    pub(super) fn split(&mut self, c: &Cell, active: &[u32]) {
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
