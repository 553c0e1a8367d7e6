//! Edge topology: boundary edges, holes, non-manifold edges, orientation consistency.

use super::TriMesh;

/// Edge statistics of a mesh.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct Topology {
    /// Distinct edges.
    pub edges: usize,
    /// Edges used by exactly one face.
    pub boundary_edges: usize,
    /// Closed loops of boundary edges (holes).
    pub holes: usize,
    /// Edges used by more than two faces.
    pub non_manifold_edges: usize,
    /// Interior edges whose two faces traverse them in the same direction.
    pub inconsistent_edges: usize,
    /// No boundary and no non-manifold edge.
    pub watertight: bool,
}

/// Compute the edge topology (sort-based, O(F log F)).
pub fn topology(mesh: &TriMesh) -> Topology {
    // key = (min << 32 | max), dir = +1 if the face goes min->max
    let mut e: Vec<(u64, i8)> = Vec::with_capacity(mesh.faces.len() * 3);
    for f in &mesh.faces {
        for k in 0..3 {
            let a = f[k];
            let b = f[(k + 1) % 3];
            let (lo, hi, d) = if a < b { (a, b, 1) } else { (b, a, -1) };
            e.push((((lo as u64) << 32) | hi as u64, d));
        }
    }
    e.sort_unstable_by_key(|x| x.0);
    let mut t = Topology::default();
    let mut boundary: Vec<(u32, u32)> = Vec::new();
    let mut i = 0;
    while i < e.len() {
        let mut j = i;
        let mut dsum = 0i32;
        while j < e.len() && e[j].0 == e[i].0 {
            dsum += e[j].1 as i32;
            j += 1;
        }
        let n = j - i;
        t.edges += 1;
        match n {
            1 => {
                t.boundary_edges += 1;
                boundary.push(((e[i].0 >> 32) as u32, e[i].0 as u32));
            }
            2 => {
                if dsum != 0 {
                    t.inconsistent_edges += 1;
                }
            }
            _ => t.non_manifold_edges += 1,
        }
        i = j;
    }
    t.holes = count_loops(&boundary, mesh.vertices.len());
    t.watertight = t.boundary_edges == 0 && t.non_manifold_edges == 0;
    t
}

fn count_loops(edges: &[(u32, u32)], nv: usize) -> usize {
    if edges.is_empty() {
        return 0;
    }
    let mut parent: Vec<u32> = (0..nv as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            let up = p[p[x as usize] as usize];
            p[x as usize] = up;
            x = up;
        }
        x
    }
    let mut used = vec![false; nv];
    for &(a, b) in edges {
        used[a as usize] = true;
        used[b as usize] = true;
        let ra = find(&mut parent, a);
        let rb = find(&mut parent, b);
        if ra != rb {
            parent[rb as usize] = ra;
        }
    }
    (0..nv as u32)
        .filter(|&v| used[v as usize] && find(&mut parent, v) == v)
        .count()
}
