//! Mesh writers: binary little-endian PLY (double coordinates, float normals), binary STL
//! (f32, facet normals), OBJ (ascii, with vertex normals). Existing files are never replaced
//! unless `force` is set.

use crate::mesh::{TriMesh, V3};
use std::io::Write;
use std::path::Path;

/// Output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    /// Binary little-endian PLY.
    Ply,
    /// Binary STL.
    Stl,
    /// ascii OBJ with vertex normals.
    Obj,
}

impl MeshFormat {
    /// From the path's extension.
    pub fn from_path(p: &Path) -> Option<MeshFormat> {
        match p.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "ply" => Some(MeshFormat::Ply),
            "stl" => Some(MeshFormat::Stl),
            "obj" => Some(MeshFormat::Obj),
            _ => None,
        }
    }
}

/// Errors of the writers.
#[derive(Debug, thiserror::Error)]
pub enum MeshWriteError {
    /// The output exists and `force` was not set.
    #[error("{0}: the file exists (use --force to replace it)")]
    Exists(String),
    /// The extension is not .ply, .stl or .obj.
    #[error("{0}: unknown mesh extension (use .ply, .stl or .obj)")]
    UnknownFormat(String),
    /// Writing failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The operating system's error.
        source: std::io::Error,
    },
}

/// Open `path` for writing, refusing to replace an existing file unless `force`.
pub fn create_file(path: &Path, force: bool) -> Result<std::fs::File, MeshWriteError> {
    let mut o = std::fs::OpenOptions::new();
    o.write(true);
    if force {
        o.create(true).truncate(true);
    } else {
        o.create_new(true);
    }
    o.open(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::AlreadyExists {
            MeshWriteError::Exists(path.display().to_string())
        } else {
            MeshWriteError::Io {
                path: path.display().to_string(),
                source: e,
            }
        }
    })
}

/// Write `mesh` in the format given by the extension of `path`.
pub fn write_mesh(path: &Path, mesh: &TriMesh, force: bool) -> Result<(), MeshWriteError> {
    let fmt = MeshFormat::from_path(path)
        .ok_or_else(|| MeshWriteError::UnknownFormat(path.display().to_string()))?;
    let bytes = encode(mesh, fmt);
    let mut f = create_file(path, force)?;
    f.write_all(&bytes).map_err(|e| MeshWriteError::Io {
        path: path.display().to_string(),
        source: e,
    })
}

fn face_normal(m: &TriMesh, f: usize) -> V3 {
    let [a, b, c] = m.tri(f);
    (b - a)
        .cross(&(c - a))
        .try_normalize(0.0)
        .unwrap_or_else(V3::zeros)
}

/// Encode into bytes.
pub fn encode(m: &TriMesh, fmt: MeshFormat) -> Vec<u8> {
    let mut out = Vec::new();
    match fmt {
        MeshFormat::Ply => {
            let has_n = m.normals.is_some();
            let mut h = format!(
                "ply\nformat binary_little_endian 1.0\ncomment written by shtool\nelement vertex {}\nproperty double x\nproperty double y\nproperty double z\n",
                m.vertices.len()
            );
            if has_n {
                h.push_str("property float nx\nproperty float ny\nproperty float nz\n");
            }
            h.push_str(&format!(
                "element face {}\nproperty list uchar int vertex_indices\nend_header\n",
                m.faces.len()
            ));
            out.extend_from_slice(h.as_bytes());
            for (i, v) in m.vertices.iter().enumerate() {
                for x in v.iter() {
                    out.extend_from_slice(&x.to_le_bytes());
                }
                if let Some(n) = &m.normals {
                    for x in n[i].iter() {
                        out.extend_from_slice(&(*x as f32).to_le_bytes());
                    }
                }
            }
            for f in &m.faces {
                out.push(3);
                for &i in f {
                    out.extend_from_slice(&(i as i32).to_le_bytes());
                }
            }
        }
        MeshFormat::Stl => {
            let mut h = [b' '; 80];
            let s = b"binary STL written by shtool";
            h[..s.len()].copy_from_slice(s);
            out.extend_from_slice(&h);
            out.extend_from_slice(&(m.faces.len() as u32).to_le_bytes());
            for f in 0..m.faces.len() {
                let n = face_normal(m, f);
                for k in 0..3 {
                    out.extend_from_slice(&(n[k] as f32).to_le_bytes());
                }
                for p in m.tri(f) {
                    for k in 0..3 {
                        out.extend_from_slice(&(p[k] as f32).to_le_bytes());
                    }
                }
                out.extend_from_slice(&[0, 0]);
            }
        }
        MeshFormat::Obj => {
            let mut s = String::from("# written by shtool\n");
            use std::fmt::Write as _;
            for v in &m.vertices {
                let _ = writeln!(s, "v {:.17e} {:.17e} {:.17e}", v.x, v.y, v.z);
            }
            if let Some(n) = &m.normals {
                for v in n {
                    let _ = writeln!(s, "vn {:.9} {:.9} {:.9}", v.x, v.y, v.z);
                }
                for f in &m.faces {
                    let _ = writeln!(
                        s,
                        "f {0}//{0} {1}//{1} {2}//{2}",
                        f[0] + 1,
                        f[1] + 1,
                        f[2] + 1
                    );
                }
            } else {
                for f in &m.faces {
                    let _ = writeln!(s, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1);
                }
            }
            out = s.into_bytes();
        }
    }
    out
}
