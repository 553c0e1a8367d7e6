//! What a scan file holds once read: a triangle mesh or a point cloud ([`Loaded`]), and why a
//! file could not be read ([`MeshReadError`]). The readers are in `io::mesh`; the fitting
//! pipeline takes these plain types.

use super::{BadIndex, TriMesh, V3};
use std::path::PathBuf;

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
