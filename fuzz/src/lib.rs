//! The checks each fuzz target runs on one input: the parser returns `Ok` or `Err`, never
//! panics, and an `Ok` result holds only finite values (and, for meshes, face indices below the
//! vertex count; for scenes, a scene that passes its own validation).

use shtool::io::{CoeffFile, CoeffFormat, ReadOptions};
use std::path::Path;

/// A coefficient file in format `fmt`.
pub fn coeff(bytes: &[u8], fmt: CoeffFormat) {
    let opts = ReadOptions {
        max_degree: None,
        format: Some(fmt),
    };
    if let Ok(f) = CoeffFile::from_bytes(bytes, Path::new("fuzz"), opts) {
        f.coeffs
            .check_finite()
            .expect("a parsed file holds finite coefficients");
    }
}

/// A mesh or point cloud with the extension `ext` (empty: the format is sniffed).
pub fn mesh(bytes: &[u8], ext: &str) {
    if let Ok(l) = shtool::io::mesh::read_bytes(bytes, ext) {
        assert!(l.points().iter().all(|p| p.iter().all(|v| v.is_finite())));
        if let shtool::io::mesh::Loaded::Mesh(m) = &l {
            let n = m.vertices.len() as u32;
            assert!(m.faces.iter().flatten().all(|&i| i < n));
        }
    }
}

/// A direction table (CSV with `theta` and `phi` columns).
pub fn directions(bytes: &[u8]) {
    if let Ok(d) = shtool::io::directions::parse_directions_csv(bytes, Path::new("fuzz.csv")) {
        assert!(d.iter().all(|(t, p)| t.is_finite() && p.is_finite()));
    }
}

/// A DEM scene (TOML); bytes that are not UTF-8 are replaced as a text reader would.
pub fn scene(bytes: &[u8]) {
    let text = String::from_utf8_lossy(bytes);
    if let Ok(s) = shtool::dem::pipeline::scene::Scene::from_toml(&text, "fuzz.toml") {
        s.validate()
            .expect("a parsed scene passes its own validation");
    }
}
