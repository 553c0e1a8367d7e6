//! What a scan file holds once read: a triangle mesh or a point cloud ([`Loaded`]), and why a
//! file could not be read ([`MeshReadError`]). The readers are in `io::mesh`; the fitting
//! pipeline takes these plain types.

use super::{BadIndex, TriMesh, V3};
use std::path::PathBuf;

/// A scattered set of surface points (optionally with normals).
#[derive(Debug, Clone, Default)]
pub struct PointCloud {
    /// Point positions.
    pub points: Vec<V3>,
    /// Per-point normals, when the file has them.
    pub normals: Option<Vec<V3>>,
}

/// What a file held.
#[derive(Debug, Clone)]
pub enum Loaded {
    /// A triangle mesh.
    Mesh(TriMesh),
    /// Points without faces.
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
    /// The operating system could not read the file.
    #[error("cannot read the file: {0}")]
    Io(#[from] std::io::Error),
    /// The file is empty or whitespace only.
    #[error("the file is empty")]
    Empty,
    /// The format could not be recognised.
    #[error("not a mesh or point-cloud file ({0})")]
    NotAMesh(String),
    /// A malformed PLY header or body.
    #[error("PLY {}: {msg}", line.map(|l| format!("line {l}")).unwrap_or_else(|| "body".into()))]
    Ply {
        /// 1-based header line (`None`: in the body).
        line: Option<usize>,
        /// What is wrong.
        msg: String,
    },
    /// A malformed ascii STL line.
    #[error("STL line {line}: {msg}")]
    AsciiStl {
        /// 1-based line.
        line: usize,
        /// What is wrong.
        msg: String,
    },
    /// A binary STL whose size does not match its triangle count.
    #[error(
        "truncated or corrupt binary STL (or not an STL file): the header declares {triangles} triangles ({expected} bytes) but the file has {actual} bytes"
    )]
    TruncatedStl {
        /// Triangle count in the header.
        triangles: u64,
        /// File size that count implies, bytes.
        expected: u64,
        /// Actual file size, bytes.
        actual: u64,
    },
    /// The OBJ reader refused the file.
    #[error("OBJ: {0}")]
    Obj(String),
    /// A malformed line of a text point cloud.
    #[error("point cloud line {line}: {msg}")]
    Text {
        /// 1-based line.
        line: usize,
        /// What is wrong.
        msg: String,
    },
    /// A vertex coordinate is NaN or infinite.
    #[error("vertex {index} is not finite ({value}); clean the scan before fitting")]
    NonFinite {
        /// 0-based vertex index.
        index: usize,
        /// The coordinates as read.
        value: String,
    },
    /// A face uses a vertex that does not exist.
    #[error(transparent)]
    BadIndex(#[from] BadIndex),
    /// No vertices in the file.
    #[error("the file holds no vertices")]
    NoVertices,
}

/// A read error with the file it came from.
#[derive(Debug, thiserror::Error)]
#[error("{}: {kind}", path.display())]
pub struct MeshReadError {
    /// The file.
    pub path: PathBuf,
    /// What went wrong.
    pub kind: ReadErrorKind,
}
