//! Broad phase: a cell list on certified bounding spheres. Cells are cubes of side at least
//! the largest sphere diameter (plus margin), so every pair whose spheres overlap lies in the
//! same or a neighbouring cell; building and querying cost O(n) for bounded density. The pair
//! list comes out sorted by (i, j), so the result does not depend on the thread count.

/// Reusable buffers of the cell list (no allocation once warmed up).
#[derive(Debug, Default, Clone)]
pub struct CellList {
    cell_of: Vec<usize>,
    start: Vec<usize>,
    order: Vec<usize>,
    pairs: Vec<(u32, u32)>,
}

impl CellList {
    /// An empty cell list.
    pub fn new() -> Self {
        Self::default()
    }

    /// Pairs i < j with |x_i − x_j| ≤ r_i + r_j + margin, sorted by (i, j).
    pub fn pairs(&mut self, centres: &[[f64; 3]], radii: &[f64], margin: f64) -> &[(u32, u32)] {
        let n = centres.len();
        self.pairs.clear();
        if n < 2 {
            return &self.pairs;
        }
        let rmax = radii.iter().cloned().fold(0.0, f64::max);
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for c in centres {
            for k in 0..3 {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
        }
        let mut side = (2.0 * rmax + margin).max(f64::MIN_POSITIVE);
        // At most about 4n cells: a sparse scene gets larger cells, never more memory.
        let mut dims = [1usize; 3];
        loop {
            let mut total = 1usize;
            for k in 0..3 {
                dims[k] = (((hi[k] - lo[k]) / side).floor() as usize + 1).max(1);
                total = total.saturating_mul(dims[k]);
            }
            if total <= 4 * n + 64 {
                break;
            }
            side *= 1.5;
        }
        let ncell = dims[0] * dims[1] * dims[2];
        let cell3 = |c: &[f64; 3]| -> [usize; 3] {
            let mut ijk = [0usize; 3];
            for k in 0..3 {
                ijk[k] = (((c[k] - lo[k]) / side) as usize).min(dims[k] - 1);
            }
            ijk
        };
        let flat = |ijk: [usize; 3]| (ijk[2] * dims[1] + ijk[1]) * dims[0] + ijk[0];
        self.cell_of.clear();
        self.cell_of.extend(centres.iter().map(|c| flat(cell3(c))));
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
        {
            // Counting sort keeps particles of one cell in ascending index order.
            let mut fill = self.start.clone();
            for (i, &c) in self.cell_of.iter().enumerate() {
                self.order[fill[c]] = i;
                fill[c] += 1;
            }
        }
        for i in 0..n {
            let ijk = cell3(&centres[i]);
            for dz in -1i64..=1 {
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let q = [ijk[0] as i64 + dx, ijk[1] as i64 + dy, ijk[2] as i64 + dz];
                        if (0..3).any(|k| q[k] < 0 || q[k] >= dims[k] as i64) {
                            continue;
                        }
                        let c = flat([q[0] as usize, q[1] as usize, q[2] as usize]);
                        for &j in &self.order[self.start[c]..self.start[c + 1]] {
                            if j <= i {
                                continue;
                            }
                            let d = [
                                centres[j][0] - centres[i][0],
                                centres[j][1] - centres[i][1],
                                centres[j][2] - centres[i][2],
                            ];
                            let reach = radii[i] + radii[j] + margin;
                            if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= reach * reach {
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

    #[test]
    fn matches_all_pairs() {
        let mut s = 12345u64;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let n = 400;
        let c: Vec<[f64; 3]> = (0..n).map(|_| [rnd(), rnd(), 0.3 * rnd()]).collect();
        let r: Vec<f64> = (0..n).map(|_| 0.01 + 0.04 * rnd()).collect();
        let mut brute = vec![];
        for i in 0..n {
            for j in i + 1..n {
                let d: f64 = (0..3)
                    .map(|k| (c[i][k] - c[j][k]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                if d <= r[i] + r[j] + 0.001 {
                    brute.push((i as u32, j as u32));
                }
            }
        }
        let mut cl = CellList::new();
        assert_eq!(cl.pairs(&c, &r, 0.001), &brute[..]);
        assert!(!brute.is_empty());
    }
}
