//! Connected components (faces sharing a vertex) and the largest component.

use super::{TriMesh, clean::compact};

fn find(p: &mut [u32], mut x: u32) -> u32 {
    while p[x as usize] != x {
        let up = p[p[x as usize] as usize];
        p[x as usize] = up;
        x = up;
    }
    x
}

/// Component label of every face (labels 0..n, sorted by decreasing area), and the count.
pub fn face_components(mesh: &TriMesh) -> (Vec<u32>, usize) {
    let nv = mesh.vertices.len();
    let mut parent: Vec<u32> = (0..nv as u32).collect();
    for f in &mesh.faces {
        let a = find(&mut parent, f[0]);
        for &v in &f[1..] {
            let b = find(&mut parent, v);
            if a != b {
                parent[b as usize] = a;
            }
        }
    }
    let mut root_label = vec![u32::MAX; nv];
    let mut areas: Vec<f64> = Vec::new();
    let mut labels = Vec::with_capacity(mesh.faces.len());
    for (fi, f) in mesh.faces.iter().enumerate() {
        let r = find(&mut parent, f[0]) as usize;
        if root_label[r] == u32::MAX {
            root_label[r] = areas.len() as u32;
            areas.push(0.0);
        }
        let l = root_label[r];
        let [a, b, c] = mesh.tri(fi);
        areas[l as usize] += 0.5 * (b - a).cross(&(c - a)).norm();
        labels.push(l);
    }
    // Relabel by decreasing area.
    let mut order: Vec<usize> = (0..areas.len()).collect();
    order.sort_by(|&i, &j| areas[j].total_cmp(&areas[i]));
    let mut rank = vec![0u32; areas.len()];
    for (r, &i) in order.iter().enumerate() {
        rank[i] = r as u32;
    }
    for l in &mut labels {
        *l = rank[*l as usize];
    }
    (labels, areas.len())
}

/// Number of connected components.
pub fn count_components(mesh: &TriMesh) -> usize {
    face_components(mesh).1
}

/// The component with the largest surface area, and the number of components in the input.
pub fn largest_component(mesh: &TriMesh) -> (TriMesh, usize) {
    let (labels, n) = face_components(mesh);
    if n <= 1 {
        return (mesh.clone(), n);
    }
    let faces = mesh
        .faces
        .iter()
        .zip(&labels)
        .filter(|(_, l)| **l == 0)
        .map(|(f, _)| *f)
        .collect();
    (compact(&TriMesh::new(mesh.vertices.clone(), faces)), n)
}
