//! Welding of duplicate vertices and removal of degenerate faces.

use super::{TriMesh, V3};
use std::collections::HashMap;

/// What [`weld`] changed.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct CleanStats {
    /// Vertices before welding.
    pub vertices_in: usize,
    /// Vertices after welding.
    pub vertices_out: usize,
    /// Faces before cleaning.
    pub faces_in: usize,
    /// Faces removed because two corners welded together.
    pub degenerate_faces_removed: usize,
    /// Faces removed because they repeat another face (same three vertices).
    pub duplicate_faces_removed: usize,
}

/// Merge vertices that fall in the same cell of a grid of size `tol` (absolute, in mesh units;
/// use a tiny multiple of the diameter — bit-identical duplicates, as in STL triangle soups,
/// always merge), drop faces that collapse, drop repeated faces and unreferenced vertices.
///
/// One hash lookup per vertex: two near-duplicates that straddle a cell boundary stay apart,
/// which is harmless for scans (their duplicates are bit-identical).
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
    let mut cells: HashMap<[i64; 3], u32> = HashMap::with_capacity(mesh.vertices.len());
    let mut remap = vec![0u32; mesh.vertices.len()];
    let mut out_v: Vec<V3> = Vec::with_capacity(mesh.vertices.len() / 2 + 1);
    for (i, v) in mesh.vertices.iter().enumerate() {
        let next = out_v.len() as u32;
        let j = *cells.entry(key(v)).or_insert(next);
        if j == next {
            out_v.push(*v);
        }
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
