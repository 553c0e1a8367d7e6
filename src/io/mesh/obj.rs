//! OBJ via tobj (triangulated; all models merged). An OBJ with vertices but no faces is a point
//! cloud.

use super::{Loaded, PointCloud, ReadErrorKind};
use crate::mesh::{TriMesh, V3};

/// Whether the bytes look like OBJ (ascii with `v ` or `f ` lines near the start).
pub fn looks_obj(b: &[u8]) -> bool {
    b.is_ascii()
        && b.split(|c| *c == b'\n')
            .take(200)
            .any(|l| l.starts_with(b"v ") || l.starts_with(b"f "))
}

/// An OBJ mesh, or a point cloud when it has vertices but no faces.
pub fn read(b: &[u8]) -> Result<Loaded, ReadErrorKind> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let mut r = std::io::Cursor::new(b);
    let (models, _) = tobj::load_obj_buf(&mut r, &opts, |_| {
        Err(tobj::LoadError::OpenFileFailed) // materials are not needed
    })
    .map_err(|e| ReadErrorKind::Obj(e.to_string()))?;
    let mut v: Vec<V3> = Vec::new();
    let mut f: Vec<[u32; 3]> = Vec::new();
    for m in &models {
        let base = v.len() as u32;
        let p = &m.mesh.positions;
        v.extend(p.chunks_exact(3).map(|c| V3::new(c[0], c[1], c[2])));
        f.extend(
            m.mesh
                .indices
                .chunks_exact(3)
                .map(|c| [base + c[0], base + c[1], base + c[2]]),
        );
    }
    if v.is_empty() {
        return Err(ReadErrorKind::NoVertices);
    }
    if f.is_empty() {
        return Ok(Loaded::Points(PointCloud {
            points: v,
            normals: None,
        }));
    }
    Ok(Loaded::Mesh(TriMesh::new(v, f)))
}
