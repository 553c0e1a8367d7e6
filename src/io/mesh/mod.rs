//! Mesh and point-cloud files: PLY (ascii, binary either endianness, any line ending in the
//! header), STL (ascii, binary — including binary files whose header starts with "solid"),
//! OBJ (via tobj), XYZ/CSV text point clouds; writers for PLY/STL/OBJ with normals.

mod obj;
mod ply;
mod stl;
mod write;
mod xyz;

pub use write::{MeshFormat, MeshWriteError, create_file, encode, write_mesh};

use crate::mesh::{BadIndex, TriMesh, V3, check_face_indices, first_non_finite};
use std::path::{Path, PathBuf};

/// A scattered set of surface points (optionally with normals).
#[derive(Debug, Clone, Default)]
pub struct PointCloud {
    pub points: Vec<V3>,
    pub normals: Option<Vec<V3>>,
}

/// What a file held.
#[derive(Debug, Clone)]
pub enum Loaded {
    Mesh(TriMesh),
    Points(PointCloud),
}

impl Loaded {
    /// Vertex or point positions.
    pub fn points(&self) -> &[V3] {
        match self {
            Loaded::Mesh(m) => &m.vertices,
            Loaded::Points(p) => &p.points,
        }
    }
    /// Mutable positions.
    pub fn points_mut(&mut self) -> &mut Vec<V3> {
        match self {
            Loaded::Mesh(m) => &mut m.vertices,
            Loaded::Points(p) => &mut p.points,
        }
    }
}

/// Why a file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadErrorKind {
    #[error("cannot read the file: {0}")]
    Io(#[from] std::io::Error),
    #[error("the file is empty")]
    Empty,
    #[error("not a mesh or point-cloud file ({0})")]
    NotAMesh(String),
    #[error("PLY {}: {msg}", line.map(|l| format!("line {l}")).unwrap_or_else(|| "body".into()))]
    Ply { line: Option<usize>, msg: String },
    #[error("STL line {line}: {msg}")]
    AsciiStl { line: usize, msg: String },
    #[error(
        "truncated or corrupt binary STL (or not an STL file): the header declares {triangles} triangles ({expected} bytes) but the file has {actual} bytes"
    )]
    TruncatedStl {
        triangles: u64,
        expected: u64,
        actual: u64,
    },
    #[error("OBJ: {0}")]
    Obj(String),
    #[error("point cloud line {line}: {msg}")]
    Text { line: usize, msg: String },
    #[error("vertex {index} is not finite ({value}); clean the scan before fitting")]
    NonFinite { index: usize, value: String },
    #[error(transparent)]
    BadIndex(#[from] BadIndex),
    #[error("the file holds no vertices")]
    NoVertices,
}

/// A read error with the file it came from.
#[derive(Debug, thiserror::Error)]
#[error("{}: {kind}", path.display())]
pub struct MeshReadError {
    pub path: PathBuf,
    pub kind: ReadErrorKind,
}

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
