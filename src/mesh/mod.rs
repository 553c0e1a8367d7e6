//! Triangle meshes and point clouds: cleaning, components, topology, BVH, ray casting,
//! star-shapedness and SH-surface meshing.

pub mod bvh;
pub mod clean;
pub mod components;
pub mod coverage;
pub mod mass_properties;
pub mod scan;
pub mod shsurface;
pub mod star;
pub mod topology;

pub use bvh::{Bvh, RayHit};
pub use scan::{Loaded, PointCloud};
pub use star::{StarReport, star_report};
pub use topology::Topology;

use nalgebra::Vector3;

/// 3-vector of f64 used throughout the geometry layer.
pub type V3 = Vector3<f64>;

/// Errors of the geometry layer.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// No vertices.
    #[error("the mesh has no vertices")]
    NoVertices,
    /// Vertices but no faces.
    #[error(
        "the mesh has no faces (a point cloud cannot go through the mesh path; use --method lsq)"
    )]
    NoFaces,
    /// A vertex coordinate is NaN or infinite.
    #[error("vertex {index} is not finite ({x}, {y}, {z})")]
    NonFiniteVertex {
        /// 0-based vertex index.
        index: usize,
        /// Its x coordinate.
        x: f64,
        /// Its y coordinate.
        y: f64,
        /// Its z coordinate.
        z: f64,
    },
    /// A face uses a vertex that does not exist.
    #[error(transparent)]
    BadIndex(#[from] BadIndex),
    /// Every face has zero area.
    #[error("all faces are degenerate (zero area)")]
    Degenerate,
}

/// A face corner that points past the end of the vertex list.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error(
    "face {face} uses vertex {vertex}, but there are only {count} vertices (numbered from 0): the face list does not match the vertex list; re-export the mesh, or repair it (e.g. remove faces that use missing vertices)"
)]
pub struct BadIndex {
    /// 0-based face index.
    pub face: usize,
    /// The vertex index it uses.
    pub vertex: usize,
    /// Number of vertices.
    pub count: usize,
}

/// Every face corner of `faces` must index one of `count` vertices: the first that does not.
pub fn check_face_indices(faces: &[[u32; 3]], count: usize) -> Result<(), BadIndex> {
    for (face, f) in faces.iter().enumerate() {
        for &v in f {
            if v as usize >= count {
                return Err(BadIndex {
                    face,
                    vertex: v as usize,
                    count,
                });
            }
        }
    }
    Ok(())
}

/// An indexed triangle mesh in f64.
#[derive(Debug, Clone, Default)]
pub struct TriMesh {
    /// Vertex positions.
    pub vertices: Vec<V3>,
    /// Triangles as vertex indices, counter-clockwise seen from outside.
    pub faces: Vec<[u32; 3]>,
    /// Optional per-vertex normals (only used by writers).
    pub normals: Option<Vec<V3>>,
}

impl TriMesh {
    /// A mesh without normals.
    pub fn new(vertices: Vec<V3>, faces: Vec<[u32; 3]>) -> Self {
        TriMesh {
            vertices,
            faces,
            normals: None,
        }
    }

    /// Check indices and finiteness; `NoFaces` if the mesh has no faces.
    pub fn validate(&self) -> Result<(), MeshError> {
        if self.vertices.is_empty() {
            return Err(MeshError::NoVertices);
        }
        validate_points(&self.vertices)?;
        if self.faces.is_empty() {
            return Err(MeshError::NoFaces);
        }
        check_face_indices(&self.faces, self.vertices.len())?;
        Ok(())
    }

    /// The three corner positions of face `f`.
    #[inline]
    pub fn tri(&self, f: usize) -> [V3; 3] {
        let [a, b, c] = self.faces[f];
        [
            self.vertices[a as usize],
            self.vertices[b as usize],
            self.vertices[c as usize],
        ]
    }

    /// Multiply every coordinate by `s`.
    pub fn scale(&mut self, s: f64) {
        for v in &mut self.vertices {
            *v *= s;
        }
    }

    /// Translate by `-c`.
    pub fn translate(&mut self, d: V3) {
        for v in &mut self.vertices {
            *v += d;
        }
    }

    /// Axis-aligned bounding box (min, max).
    pub fn bbox(&self) -> (V3, V3) {
        bbox(&self.vertices)
    }

    /// Length of the bounding-box diagonal.
    pub fn diameter(&self) -> f64 {
        let (lo, hi) = self.bbox();
        (hi - lo).norm()
    }

    /// Flip the orientation of every face.
    pub fn flip(&mut self) {
        for f in &mut self.faces {
            f.swap(1, 2);
        }
        if let Some(n) = &mut self.normals {
            for v in n {
                *v = -*v;
            }
        }
    }
}

/// Axis-aligned bounding box of a set of points.
pub fn bbox(p: &[V3]) -> (V3, V3) {
    let mut lo = V3::repeat(f64::INFINITY);
    let mut hi = V3::repeat(f64::NEG_INFINITY);
    for v in p {
        lo = lo.inf(v);
        hi = hi.sup(v);
    }
    (lo, hi)
}

/// The index of the first point with a non-finite coordinate.
pub fn first_non_finite(p: &[V3]) -> Option<usize> {
    p.iter()
        .position(|v| !(v.x.is_finite() && v.y.is_finite() && v.z.is_finite()))
}

/// Fail on non-finite coordinates.
pub fn validate_points(p: &[V3]) -> Result<(), MeshError> {
    match first_non_finite(p) {
        Some(index) => {
            let v = p[index];
            Err(MeshError::NonFiniteVertex {
                index,
                x: v.x,
                y: v.y,
                z: v.z,
            })
        }
        None => Ok(()),
    }
}
