//! A bounding-volume hierarchy over the triangles of a mesh (f64, median split on the longest
//! centroid axis), with a two-sided Möller–Trumbore ray test that returns *all* crossings and a
//! closest-point query.
//!
//! Why our own: rays cast from the interior of a closed, outward-oriented mesh hit only back
//! faces, and back-face culling ray tests (such as the `bvh` crate's) miss every one of them.

use super::{TriMesh, V3};

const LEAF: usize = 4;

#[derive(Debug, Clone, Copy)]
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    /// Leaf: first triangle; inner: index of the right child (left child is `self + 1`).
    a: u32,
    /// Leaf: number of triangles; inner: 0.
    n: u32,
}

/// Precomputed triangle: corner, two edges, original face index.
#[derive(Debug, Clone, Copy)]
struct Tri {
    p0: V3,
    e1: V3,
    e2: V3,
    face: u32,
}

/// One ray–surface crossing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// Distance along the (unit) ray direction.
    pub t: f64,
    /// Face index in the original mesh.
    pub face: u32,
}

/// BVH over a mesh's triangles.
#[derive(Debug, Clone)]
pub struct Bvh {
    nodes: Vec<Node>,
    tris: Vec<Tri>,
    /// Length scale (bbox diagonal) for relative tolerances.
    pub scale: f64,
}

impl Bvh {
    /// Build the hierarchy. O(F log F).
    pub fn build(mesh: &TriMesh) -> Bvh {
        let mut tris: Vec<Tri> = (0..mesh.faces.len())
            .map(|f| {
                let [a, b, c] = mesh.tri(f);
                Tri {
                    p0: a,
                    e1: b - a,
                    e2: c - a,
                    face: f as u32,
                }
            })
            .collect();
        let cent: Vec<V3> = tris.iter().map(|t| t.p0 + (t.e1 + t.e2) / 3.0).collect();
        let mut idx: Vec<u32> = (0..tris.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * tris.len() / LEAF + 1);
        if !tris.is_empty() {
            build_rec(&mut nodes, &mut idx, 0, &tris, &cent);
        }
        tris = idx.iter().map(|&i| tris[i as usize]).collect();
        Bvh {
            nodes,
            tris,
            scale: mesh.diameter(),
        }
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.tris.len()
    }

    /// Whether there are no triangles.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    /// All crossings of the ray `o + t d` (d unit) with t > `tmin`, sorted by t, with crossings
    /// closer than `merge` (absolute) merged (a ray through a shared edge or vertex hits several
    /// triangles at the same point). Results are appended to `out` after clearing it.
    pub fn ray_all(&self, o: V3, d: V3, tmin: f64, merge: f64, out: &mut Vec<RayHit>) {
        out.clear();
        if self.nodes.is_empty() {
            return;
        }
        let inv = V3::new(1.0 / d.x, 1.0 / d.y, 1.0 / d.z);
        let mut stack = [0u32; 96];
        let mut sp = 1usize;
        stack[0] = 0;
        while sp > 0 {
            sp -= 1;
            let ni = stack[sp] as usize;
            let node = &self.nodes[ni];
            if !slab(node, &o, &inv) {
                continue;
            }
            if node.n > 0 {
                let s = node.a as usize;
                for tri in &self.tris[s..s + node.n as usize] {
                    if let Some(t) = moller_trumbore(tri, &o, &d)
                        && t > tmin
                    {
                        out.push(RayHit { t, face: tri.face });
                    }
                }
            } else if sp + 2 <= stack.len() {
                stack[sp] = node.a;
                stack[sp + 1] = ni as u32 + 1;
                sp += 2;
            }
        }
        out.sort_unstable_by(|a, b| a.t.total_cmp(&b.t));
        out.dedup_by(|b, a| (b.t - a.t).abs() <= merge);
    }

    /// Closest point of the surface to `p`: (squared distance, point, face).
    pub fn closest(&self, p: V3) -> Option<(f64, V3, u32)> {
        if self.nodes.is_empty() {
            return None;
        }
        let mut best = (f64::INFINITY, p, 0u32);
        let mut stack = [0u32; 96];
        let mut sp = 1usize;
        stack[0] = 0;
        while sp > 0 {
            sp -= 1;
            let ni = stack[sp] as usize;
            let node = &self.nodes[ni];
            if box_dist2(node, &p) >= best.0 {
                continue;
            }
            if node.n > 0 {
                let s = node.a as usize;
                for tri in &self.tris[s..s + node.n as usize] {
                    let q = closest_on_tri(&p, tri);
                    let d2 = (q - p).norm_squared();
                    if d2 < best.0 {
                        best = (d2, q, tri.face);
                    }
                }
            } else if sp + 2 <= stack.len() {
                let l = ni + 1;
                let r = node.a as usize;
                let dl = box_dist2(&self.nodes[l], &p);
                let dr = box_dist2(&self.nodes[r], &p);
                // push the farther first so the nearer is popped first
                if dl < dr {
                    stack[sp] = r as u32;
                    stack[sp + 1] = l as u32;
                } else {
                    stack[sp] = l as u32;
                    stack[sp + 1] = r as u32;
                }
                sp += 2;
            }
        }
        Some(best)
    }
}

fn build_rec(nodes: &mut Vec<Node>, idx: &mut [u32], start: u32, tris: &[Tri], cent: &[V3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut clo = [f64::INFINITY; 3];
    let mut chi = [f64::NEG_INFINITY; 3];
    for &i in idx.iter() {
        let t = &tris[i as usize];
        for p in [t.p0, t.p0 + t.e1, t.p0 + t.e2] {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let c = cent[i as usize];
        for k in 0..3 {
            clo[k] = clo[k].min(c[k]);
            chi[k] = chi[k].max(c[k]);
        }
    }
    let me = nodes.len();
    nodes.push(Node {
        lo,
        hi,
        a: start,
        n: idx.len() as u32,
    });
    if idx.len() <= LEAF {
        return;
    }
    let axis = (0..3)
        .max_by(|&a, &b| (chi[a] - clo[a]).total_cmp(&(chi[b] - clo[b])))
        .unwrap_or(0);
    if chi[axis] - clo[axis] <= 0.0 {
        return; // all centroids coincide: keep as a (large) leaf
    }
    let mid = idx.len() / 2;
    idx.select_nth_unstable_by(mid, |&a, &b| {
        cent[a as usize][axis].total_cmp(&cent[b as usize][axis])
    });
    let (l, r) = idx.split_at_mut(mid);
    build_rec(nodes, l, start, tris, cent);
    let right = nodes.len() as u32;
    build_rec(nodes, r, start + mid as u32, tris, cent);
    nodes[me].a = right;
    nodes[me].n = 0;
}

#[inline]
fn slab(n: &Node, o: &V3, inv: &V3) -> bool {
    let mut t0 = 0.0f64;
    let mut t1 = f64::INFINITY;
    for k in 0..3 {
        if inv[k].is_infinite() {
            // ray parallel to this slab (direction component exactly 0): inside or miss;
            // (lo − o)·inf would give NaN when the origin lies on the slab's face
            if o[k] < n.lo[k] || o[k] > n.hi[k] {
                return false;
            }
            continue;
        }
        let a = (n.lo[k] - o[k]) * inv[k];
        let b = (n.hi[k] - o[k]) * inv[k];
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
    }
    t1 >= t0
}

#[inline]
fn box_dist2(n: &Node, p: &V3) -> f64 {
    let mut d2 = 0.0;
    for k in 0..3 {
        let v = p[k];
        let e = if v < n.lo[k] {
            n.lo[k] - v
        } else if v > n.hi[k] {
            v - n.hi[k]
        } else {
            0.0
        };
        d2 += e * e;
    }
    d2
}

/// Two-sided Möller–Trumbore; returns t for any hit (either face side), with a small tolerance
/// on the barycentric bounds so that rays through edges are not lost between two triangles.
#[inline]
fn moller_trumbore(tri: &Tri, o: &V3, d: &V3) -> Option<f64> {
    const EPS_BARY: f64 = 1e-10;
    let p = d.cross(&tri.e2);
    let det = tri.e1.dot(&p);
    let scale = tri.e1.norm_squared().max(tri.e2.norm_squared());
    if det.abs() <= 1e-15 * scale || !det.is_finite() {
        return None; // ray parallel to the plane, or degenerate triangle
    }
    let inv = 1.0 / det;
    let s = o - tri.p0;
    let u = s.dot(&p) * inv;
    if !(-EPS_BARY..=1.0 + EPS_BARY).contains(&u) {
        return None;
    }
    let q = s.cross(&tri.e1);
    let v = d.dot(&q) * inv;
    if v < -EPS_BARY || u + v > 1.0 + EPS_BARY {
        return None;
    }
    Some(tri.e2.dot(&q) * inv)
}

/// Closest point on a triangle (Ericson, Real-Time Collision Detection §5.1.5).
fn closest_on_tri(p: &V3, t: &Tri) -> V3 {
    let a = t.p0;
    let ab = t.e1;
    let ac = t.e2;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let b = a + ab;
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return a + ab * v;
    }
    let c = a + ac;
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return a + ac * w;
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return b + (c - b) * w;
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    a + ab * v + ac * w
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> TriMesh {
        let v: Vec<V3> = (0..8)
            .map(|i| {
                V3::new(
                    (i & 1) as f64 * 2.0 - 1.0,
                    ((i >> 1) & 1) as f64 * 2.0 - 1.0,
                    ((i >> 2) & 1) as f64 * 2.0 - 1.0,
                )
            })
            .collect();
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let mut f = Vec::new();
        for q in quads {
            f.push([q[0], q[1], q[2]]);
            f.push([q[0], q[2], q[3]]);
        }
        TriMesh::new(v, f)
    }

    #[test]
    fn inside_rays_hit_once_two_sided() {
        let m = cube();
        let b = Bvh::build(&m);
        let mut hits = Vec::new();
        for d in [
            V3::new(1.0, 0.0, 0.0),
            V3::new(1.0, 1.0, 1.0).normalize(), // through a corner
            V3::new(1.0, 1.0, 0.0).normalize(), // through an edge
            V3::new(0.3, -0.2, 0.9).normalize(),
        ] {
            b.ray_all(V3::zeros(), d, 0.0, 1e-9, &mut hits);
            assert_eq!(hits.len(), 1, "{d:?}: {hits:?}");
        }
        assert!((crate::mesh::mass_properties::signed_volume(&m) - 8.0).abs() < 1e-12);
        // direction components exactly 0 with the origin on a box face
        for d in [
            V3::new(0.0, 0.0, 1.0),
            V3::new(0.6, 0.0, -0.8),
            V3::new(0.0, -1.0, 0.0),
        ] {
            b.ray_all(V3::zeros(), d, 0.0, 1e-9, &mut hits);
            assert_eq!(hits.len(), 1, "{d:?}");
            b.ray_all(V3::new(-1.0, 0.0, 0.0), d, 1e-12, 1e-9, &mut hits);
            assert!(!hits.is_empty(), "from a face, {d:?}");
        }
        let (d2, _, _) = b.closest(V3::new(3.0, 0.0, 0.0)).unwrap();
        assert!((d2 - 4.0).abs() < 1e-12);
        let (d2, _, _) = b.closest(V3::new(0.0, 0.5, 0.0)).unwrap();
        assert!((d2 - 0.25).abs() < 1e-12);
    }
}
