//! Periodic boundaries: the box, wrapping, minimum images and a cell list whose cells wrap
//! around the periodic axes.
//!
//! Conventions. Along a periodic axis k the box [lo_k, lo_k + L_k) is one period: a body's
//! centroid is kept in it (wrapped after every drift), and a pair (i, j) interacts through the
//! image of j nearest to i, x_j + s with s = −L_k round((x_j − x_i)_k / L_k) on each periodic
//! axis (the minimum image). A box at least two bounding diameters long on every periodic
//! axis (L_k ≥ 4 r_max, checked at set-up and at every force evaluation) makes this image
//! unique for every pair in reach and keeps a body away from its own images.
//!
//! Contact history is relative (points in A's body frame, the A → B map of the detection
//! cache), so it stays valid across a wrap: the image is the same body seen one period away.

/// The periodic part of the domain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodicBox {
    /// Lower corner of the box (m).
    pub lo: [f64; 3],
    /// Edge lengths L_k (m).
    pub len: [f64; 3],
    /// Which axes are periodic.
    pub periodic: [bool; 3],
}

impl PeriodicBox {
    /// The box `[lo, hi]` with the given periodic axes; `None` when no axis is periodic.
    pub fn new(aabb: [[f64; 3]; 2], periodic: [bool; 3]) -> Option<Self> {
        periodic.iter().any(|&p| p).then(|| PeriodicBox {
            lo: aabb[0],
            len: [
                aabb[1][0] - aabb[0][0],
                aabb[1][1] - aabb[0][1],
                aabb[1][2] - aabb[0][2],
            ],
            periodic,
        })
    }

    /// `x` wrapped into [lo, lo + L) on the periodic axes.
    #[inline]
    pub fn wrapped(&self, mut x: [f64; 3]) -> [f64; 3] {
        for (k, xk) in x.iter_mut().enumerate() {
            if self.periodic[k] {
                let (lo, len) = (self.lo[k], self.len[k]);
                let n = ((*xk - lo) / len).floor();
                if n != 0.0 {
                    *xk -= n * len;
                }
                // round-off of the subtraction can leave x a hair outside
                if *xk >= lo + len {
                    *xk -= len;
                }
                if *xk < lo {
                    *xk = lo;
                }
            }
        }
        x
    }

    /// Shift s (a sum of periods) that takes `xj` to its image nearest to `xi`.
    #[inline]
    pub fn image_shift(&self, xi: &[f64; 3], xj: &[f64; 3]) -> [f64; 3] {
        let mut s = [0.0; 3];
        for k in 0..3 {
            if self.periodic[k] {
                s[k] = -self.len[k] * ((xj[k] - xi[k]) / self.len[k]).round();
            }
        }
        s
    }

    /// Smallest edge over the periodic axes.
    pub fn min_period(&self) -> f64 {
        (0..3)
            .filter(|&k| self.periodic[k])
            .map(|k| self.len[k])
            .fold(f64::INFINITY, f64::min)
    }
}

/// Reusable buffers of the periodic cell list (no allocation once warmed up).
#[derive(Debug, Default, Clone)]
pub struct PeriodicCells {
    cell_of: Vec<usize>,
    ijk: Vec<[usize; 3]>,
    start: Vec<usize>,
    fill: Vec<usize>,
    order: Vec<usize>,
    pairs: Vec<(u32, u32)>,
}

impl PeriodicCells {
    /// An empty cell list.
    pub fn new() -> Self {
        Self::default()
    }

    /// Pairs i < j whose minimum-image distance is at most r_i + r_j + margin, sorted by
    /// (i, j). Along a periodic axis the cells tile the period exactly (side L_k / n_k ≥ the
    /// largest reach) and neighbours wrap; along the others the cells cover the centres'
    /// range as in [`super::broad::CellList`].
    pub fn pairs(
        &mut self,
        pbox: &PeriodicBox,
        centres: &[[f64; 3]],
        radii: &[f64],
        margin: f64,
    ) -> &[(u32, u32)] {
        let n = centres.len();
        self.pairs.clear();
        if n < 2 {
            return &self.pairs;
        }
        let rmax = radii.iter().cloned().fold(0.0, f64::max);
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for c in centres {
            let c = pbox.wrapped(*c);
            for k in 0..3 {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
        }
        for k in 0..3 {
            if pbox.periodic[k] {
                lo[k] = pbox.lo[k];
                hi[k] = pbox.lo[k] + pbox.len[k];
            }
        }
        let mut reach = (2.0 * rmax + margin).max(f64::MIN_POSITIVE);
        let mut dims = [1usize; 3];
        let mut side = [reach; 3];
        loop {
            let mut total = 1usize;
            for k in 0..3 {
                if pbox.periodic[k] {
                    dims[k] = ((pbox.len[k] / reach).floor() as usize).max(1);
                    side[k] = pbox.len[k] / dims[k] as f64;
                } else {
                    dims[k] = (((hi[k] - lo[k]) / reach).floor() as usize + 1).max(1);
                    side[k] = reach;
                }
                total = total.saturating_mul(dims[k]);
            }
            if total <= 4 * n + 64 {
                break;
            }
            reach *= 1.5;
        }
        let ncell = dims[0] * dims[1] * dims[2];
        let flat = |ijk: [usize; 3]| (ijk[2] * dims[1] + ijk[1]) * dims[0] + ijk[0];
        self.ijk.clear();
        self.ijk.extend(centres.iter().map(|c| {
            let c = pbox.wrapped(*c);
            let mut ijk = [0usize; 3];
            for k in 0..3 {
                ijk[k] = (((c[k] - lo[k]) / side[k]).max(0.0) as usize).min(dims[k] - 1);
            }
            ijk
        }));
        self.cell_of.clear();
        self.cell_of.extend(self.ijk.iter().map(|&q| flat(q)));
        self.start.clear();
        self.start.resize(ncell + 1, 0);
        for &c in &self.cell_of {
            self.start[c + 1] += 1;
        }
        for c in 0..ncell {
            self.start[c + 1] += self.start[c];
        }
        self.order.clear();
        self.order.resize(n, 0);
        self.fill.clear();
        self.fill.extend_from_slice(&self.start);
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.order[self.fill[c]] = i;
            self.fill[c] += 1;
        }
        // Neighbour offsets per axis: on a periodic axis with fewer than 3 cells the wrapped
        // offsets coincide and are visited once.
        let offsets = |k: usize| -> ([i64; 3], usize) {
            if pbox.periodic[k] && dims[k] < 3 {
                if dims[k] == 1 {
                    ([0, 0, 0], 1)
                } else {
                    ([0, 1, 0], 2)
                }
            } else {
                ([-1, 0, 1], 3)
            }
        };
        let (ox, nx) = offsets(0);
        let (oy, ny) = offsets(1);
        let (oz, nz) = offsets(2);
        for i in 0..n {
            let ijk = self.ijk[i];
            for &dz in &oz[..nz] {
                for &dy in &oy[..ny] {
                    for &dx in &ox[..nx] {
                        let d3 = [dx, dy, dz];
                        let mut q = [0usize; 3];
                        let mut skip = false;
                        for k in 0..3 {
                            let v = ijk[k] as i64 + d3[k];
                            let m = dims[k] as i64;
                            if pbox.periodic[k] {
                                q[k] = v.rem_euclid(m) as usize;
                            } else if v < 0 || v >= m {
                                skip = true;
                            } else {
                                q[k] = v as usize;
                            }
                        }
                        if skip {
                            continue;
                        }
                        let c = flat(q);
                        for &j in &self.order[self.start[c]..self.start[c + 1]] {
                            if j <= i {
                                continue;
                            }
                            let s = pbox.image_shift(&centres[i], &centres[j]);
                            let d = [
                                centres[j][0] + s[0] - centres[i][0],
                                centres[j][1] + s[1] - centres[i][1],
                                centres[j][2] + s[2] - centres[i][2],
                            ];
                            let r = radii[i] + radii[j] + margin;
                            if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= r * r {
                                self.pairs.push((i as u32, j as u32));
                            }
                        }
                    }
                }
            }
        }
        self.pairs.sort_unstable();
        &self.pairs
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rng(mut s: u64) -> impl FnMut() -> f64 {
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// Brute force over all pairs and all 27 images.
    fn brute(pb: &PeriodicBox, c: &[[f64; 3]], r: &[f64], margin: f64) -> Vec<(u32, u32)> {
        let mut out = vec![];
        for i in 0..c.len() {
            for j in i + 1..c.len() {
                let mut best = f64::INFINITY;
                for a in -1i32..=1 {
                    for b in -1i32..=1 {
                        for e in -1i32..=1 {
                            let m = [a, b, e];
                            if (0..3).any(|k| m[k] != 0 && !pb.periodic[k]) {
                                continue;
                            }
                            let d: f64 = (0..3)
                                .map(|k| (c[j][k] + m[k] as f64 * pb.len[k] - c[i][k]).powi(2))
                                .sum::<f64>()
                                .sqrt();
                            best = best.min(d);
                        }
                    }
                }
                if best <= r[i] + r[j] + margin {
                    out.push((i as u32, j as u32));
                }
            }
        }
        out
    }

    #[test]
    fn matches_brute_force_images() {
        for (periodic, n, rscale) in [
            ([true, true, false], 400, 0.04),
            ([true, false, false], 300, 0.05),
            ([true, true, true], 500, 0.03),
            // few cells per period: wrapped neighbours coincide and must be visited once
            ([true, true, true], 60, 0.2),
            ([false, true, false], 50, 0.22),
        ] {
            let mut rnd = rng(99 + n as u64);
            let pb = PeriodicBox::new([[0.0, -0.5, 0.0], [1.0, 0.5, 0.8]], periodic).unwrap();
            let c: Vec<[f64; 3]> = (0..n)
                .map(|_| pb.wrapped([rnd(), rnd() - 0.5, 0.8 * rnd()]))
                .collect();
            let r: Vec<f64> = (0..n).map(|_| rscale * (0.3 + 0.7 * rnd())).collect();
            let want = brute(&pb, &c, &r, 0.001);
            assert!(!want.is_empty());
            let mut cl = PeriodicCells::new();
            assert_eq!(cl.pairs(&pb, &c, &r, 0.001), &want[..], "{periodic:?}");
        }
    }

    #[test]
    fn wrap_and_image() {
        let pb = PeriodicBox::new([[0.0, 0.0, 0.0], [2.0, 1.0, 1.0]], [true, false, true]).unwrap();
        assert_eq!(pb.wrapped([2.5, 3.0, -0.25]), [0.5, 3.0, 0.75]);
        assert_eq!(pb.wrapped([-4.0, 0.0, 1.0]), [0.0, 0.0, 0.0]);
        let s = pb.image_shift(&[0.1, 0.0, 0.9], &[1.9, 0.5, 0.05]);
        assert_eq!(s, [-2.0, 0.0, 1.0]);
        assert_eq!(pb.min_period(), 1.0);
    }
}
