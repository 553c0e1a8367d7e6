//! Text point clouds: one point per line, x y z first, separated by spaces, tabs, commas or
//! semicolons; further columns (normals, colours) are ignored except nx ny nz when a header
//! names them. Lines starting with '#' or '//' are comments; one non-numeric header line is
//! allowed.

use super::{PointCloud, ReadErrorKind};
use crate::mesh::V3;

/// A text point cloud.
pub fn read(b: &[u8]) -> Result<PointCloud, ReadErrorKind> {
    let text = std::str::from_utf8(b)
        .map_err(|_| ReadErrorKind::NotAMesh("binary data in a text point-cloud file".into()))?;
    let mut pts = Vec::new();
    let mut normals: Vec<V3> = Vec::new();
    let mut ncols: Option<[usize; 3]> = None;
    let mut xyz = [0usize, 1, 2];
    let mut seen_data = false;
    for (i, line) in text.lines().enumerate() {
        let ln = i + 1;
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') || l.starts_with("//") {
            continue;
        }
        let cols: Vec<&str> = l
            .split([' ', '\t', ',', ';'])
            .filter(|s| !s.is_empty())
            .collect();
        let nums: Vec<Option<f64>> = cols.iter().map(|s| s.parse::<f64>().ok()).collect();
        if !seen_data && nums.iter().any(|x| x.is_none()) {
            // header line: find columns by name
            let pos = |n: &str| cols.iter().position(|c| c.eq_ignore_ascii_case(n));
            if let (Some(x), Some(y), Some(z)) = (pos("x"), pos("y"), pos("z")) {
                xyz = [x, y, z];
            }
            if let (Some(x), Some(y), Some(z)) = (pos("nx"), pos("ny"), pos("nz")) {
                ncols = Some([x, y, z]);
            }
            seen_data = true; // only one header line
            continue;
        }
        seen_data = true;
        let get = |k: usize| -> Result<f64, ReadErrorKind> {
            match nums.get(k) {
                Some(Some(x)) => Ok(*x),
                Some(None) => Err(ReadErrorKind::Text {
                    line: ln,
                    msg: format!("column {} is not a number: {:?}", k + 1, cols[k]),
                }),
                None => Err(ReadErrorKind::Text {
                    line: ln,
                    msg: format!("expected at least {} columns, found {}", k + 1, cols.len()),
                }),
            }
        };
        pts.push(V3::new(get(xyz[0])?, get(xyz[1])?, get(xyz[2])?));
        if let Some(n) = ncols {
            normals.push(V3::new(get(n[0])?, get(n[1])?, get(n[2])?));
        }
    }
    if pts.is_empty() {
        return Err(ReadErrorKind::NoVertices);
    }
    let normals = (ncols.is_some()).then_some(normals);
    Ok(PointCloud {
        points: pts,
        normals,
    })
}
