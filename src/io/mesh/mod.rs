//! Mesh and point-cloud files: PLY (ascii, binary either endianness, any line ending in the
//! header), STL (ascii, binary — including binary files whose header starts with "solid"),
//! OBJ (via tobj), XYZ/CSV text point clouds; writers for PLY/STL/OBJ with normals.

mod obj;
mod ply;
mod stl;
mod write;
mod xyz;

pub use write::{MeshFormat, MeshWriteError, create_file, encode, write_mesh};

pub use crate::mesh::scan::{Loaded, MeshReadError, PointCloud, ReadErrorKind};

use crate::mesh::{check_face_indices, first_non_finite};
use std::path::Path;

/// Read a mesh or point cloud; the format is chosen by content where possible (PLY magic, STL
/// size check), else by extension.
pub fn read(path: &Path) -> Result<Loaded, MeshReadError> {
    let err = |kind| MeshReadError {
        path: path.to_path_buf(),
        kind,
    };
    let bytes = std::fs::read(path).map_err(|e| err(ReadErrorKind::Io(e)))?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    read_bytes(&bytes, &ext).map_err(err)
}

/// Read from memory; `ext` is the lower-case extension hint ("ply", "stl", "obj", "xyz", ...).
pub fn read_bytes(bytes: &[u8], ext: &str) -> Result<Loaded, ReadErrorKind> {
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(ReadErrorKind::Empty);
    }
    let loaded = if bytes.starts_with(b"ply") {
        ply::read(bytes)?
    } else {
        match ext {
            "ply" => {
                return Err(ReadErrorKind::NotAMesh(
                    "a .ply file must start with the line \"ply\"".into(),
                ));
            }
            "stl" => Loaded::Mesh(stl::read(bytes)?),
            "obj" => obj::read(bytes)?,
            "xyz" | "csv" | "txt" | "pts" | "asc" => Loaded::Points(xyz::read(bytes)?),
            _ => {
                if stl::looks_binary(bytes) || stl::looks_ascii(bytes) {
                    Loaded::Mesh(stl::read(bytes)?)
                } else if obj::looks_obj(bytes) {
                    obj::read(bytes)?
                } else if bytes.is_ascii() {
                    Loaded::Points(xyz::read(bytes)?)
                } else {
                    return Err(ReadErrorKind::NotAMesh(format!(
                        "unknown extension {ext:?} and the content is not PLY, STL, OBJ or XYZ"
                    )));
                }
            }
        }
    };
    check(&loaded)?;
    Ok(loaded)
}

fn check(l: &Loaded) -> Result<(), ReadErrorKind> {
    let pts = l.points();
    if pts.is_empty() {
        return Err(ReadErrorKind::NoVertices);
    }
    if let Some(index) = first_non_finite(pts) {
        let v = pts[index];
        return Err(ReadErrorKind::NonFinite {
            index,
            value: format!("{} {} {}", v.x, v.y, v.z),
        });
    }
    if let Loaded::Mesh(m) = l {
        check_face_indices(&m.faces, m.vertices.len())?;
    }
    Ok(())
}
