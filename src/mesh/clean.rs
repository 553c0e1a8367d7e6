//! Welding of duplicate vertices and removal of degenerate faces.

use super::{TriMesh, V3};
use std::collections::HashMap;

/// What [`weld`] changed.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct CleanStats {
    pub vertices_in: usize,
    pub vertices_out: usize,
    pub faces_in: usize,
    /// Faces removed because two corners welded together.
    pub degenerate_faces_removed: usize,
    /// Faces removed because they repeat another face (same three vertices).
    pub duplicate_faces_removed: usize,
}

/// Merge vertices closer than `tol` (absolute, in mesh units; use a tiny multiple of the
/// diameter), drop faces that collapse, drop repeated faces and unreferenced vertices.
///
/// Vertices are snapped to a grid of cell `tol` and merged with any vertex in the same or a
/// neighbouring cell within `tol`, so the result does not depend on where the grid falls.
pub fn weld(mesh: &TriMesh, tol: f64) -> (TriMesh, CleanStats) {
    let tol = if tol > 0.0 { tol } else { f64::MIN_POSITIVE };
    let inv = 1.0 / tol;
    let key = |v: &V3| -> [i64; 3] {
        [
            (v.x * inv).floor() as i64,
            (v.y * inv).floor() as i64,
            (v.z * inv).floor() as i64,
        ]
    };
    let mut cells: HashMap<[i64; 3], Vec<u32>> = HashMap::with_capacity(mesh.vertices.len());
    let mut remap = vec![0u32; mesh.vertices.len()];
    let mut out_v: Vec<V3> = Vec::with_capacity(mesh.vertices.len() / 2 + 1);
    let tol2 = tol * tol;
    for (i, v) in mesh.vertices.iter().enumerate() {
        let k = key(v);
        let mut found = None;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(list) = cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                        for &j in list {
                            if (out_v[j as usize] - v).norm_squared() <= tol2 {
                                found = Some(j);
                                break 'search;
                            }
                        }
                    }
                }
            }
        }
        let j = match found {
            Some(j) => j,
            None => {
                let j = out_v.len() as u32;
                out_v.push(*v);
                cells.entry(k).or_default().push(j);
                j
            }
        };
        remap[i] = j;
    }
    let mut stats = CleanStats {
        vertices_in: mesh.vertices.len(),
        faces_in: mesh.faces.len(),
        ..Default::default()
    };
    let mut seen: HashMap<[u32; 3], ()> = HashMap::with_capacity(mesh.faces.len());
    let mut faces = Vec::with_capacity(mesh.faces.len());
    for f in &mesh.faces {
        let g = [
            remap[f[0] as usize],
            remap[f[1] as usize],
            remap[f[2] as usize],
        ];
        if g[0] == g[1] || g[1] == g[2] || g[0] == g[2] {
            stats.degenerate_faces_removed += 1;
            continue;
        }
        let mut s = g;
        s.sort_unstable();
        if seen.insert(s, ()).is_some() {
            stats.duplicate_faces_removed += 1;
            continue;
        }
        faces.push(g);
    }
    let out = compact(&TriMesh::new(out_v, faces));
    stats.vertices_out = out.vertices.len();
    (out, stats)
}

/// Remove vertices no face refers to.
pub fn compact(mesh: &TriMesh) -> TriMesh {
    let mut map = vec![u32::MAX; mesh.vertices.len()];
    let mut verts = Vec::new();
    let mut faces = Vec::with_capacity(mesh.faces.len());
    for f in &mesh.faces {
        let mut g = [0u32; 3];
        for k in 0..3 {
            let v = f[k] as usize;
            if map[v] == u32::MAX {
                map[v] = verts.len() as u32;
                verts.push(mesh.vertices[v]);
            }
            g[k] = map[v];
        }
        faces.push(g);
    }
    TriMesh::new(verts, faces)
}
