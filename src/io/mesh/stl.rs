//! STL reader (own parser, f64 for ascii). A file is binary when its size is exactly
//! 84 + 50·n for the triangle count n at byte 80 — even if its 80-byte header starts with
//! "solid" (stl_io 0.11 misreads those as ascii). Returns a triangle soup; welding is done by
//! the preparation step.

use super::ReadErrorKind;
use crate::mesh::{TriMesh, V3};

/// Whether the size is exactly that of a binary STL with the triangle count at byte 80.
pub fn looks_binary(b: &[u8]) -> bool {
    b.len() >= 84 && {
        let n = u32::from_le_bytes([b[80], b[81], b[82], b[83]]) as u64;
        84 + 50 * n == b.len() as u64
    }
}

/// Whether the file starts with `solid` and its first 4 kB are ascii.
pub fn looks_ascii(b: &[u8]) -> bool {
    let s = b.iter().position(|c| !c.is_ascii_whitespace()).unwrap_or(0);
    b[s..].starts_with(b"solid") && b.iter().take(4096).all(|c| c.is_ascii())
}

/// An STL file (binary or ascii) as a triangle soup.
pub fn read(b: &[u8]) -> Result<TriMesh, ReadErrorKind> {
    if looks_binary(b) {
        return Ok(read_binary(b));
    }
    if looks_ascii(b) {
        return read_ascii(b);
    }
    if b.len() < 84 {
        return Err(ReadErrorKind::TruncatedStl {
            triangles: 0,
            expected: 84,
            actual: b.len() as u64,
        });
    }
    let n = u32::from_le_bytes([b[80], b[81], b[82], b[83]]) as u64;
    Err(ReadErrorKind::TruncatedStl {
        triangles: n,
        expected: 84 + 50 * n,
        actual: b.len() as u64,
    })
}

fn read_binary(b: &[u8]) -> TriMesh {
    let n = u32::from_le_bytes([b[80], b[81], b[82], b[83]]) as usize;
    let mut v = Vec::with_capacity(3 * n);
    let mut f = Vec::with_capacity(n);
    let rd = |o: usize| f32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]) as f64;
    for t in 0..n {
        let o = 84 + 50 * t + 12;
        for k in 0..3 {
            let p = o + 12 * k;
            v.push(V3::new(rd(p), rd(p + 4), rd(p + 8)));
        }
        let i = 3 * t as u32;
        f.push([i, i + 1, i + 2]);
    }
    TriMesh::new(v, f)
}

fn read_ascii(b: &[u8]) -> Result<TriMesh, ReadErrorKind> {
    let text = std::str::from_utf8(b).map_err(|_| ReadErrorKind::AsciiStl {
        line: 1,
        msg: "not valid text".into(),
    })?;
    let mut v = Vec::new();
    let mut f = Vec::new();
    let mut corner = 0usize;
    let mut in_loop = false;
    let mut last_line = 0;
    for (i, line) in text.lines().enumerate() {
        let ln = i + 1;
        last_line = ln;
        let mut t = line.split_ascii_whitespace();
        let err = |msg: String| ReadErrorKind::AsciiStl { line: ln, msg };
        match t.next() {
            Some("vertex") => {
                if !in_loop {
                    return Err(err("\"vertex\" outside \"outer loop\"".into()));
                }
                let mut c = [0.0; 3];
                for x in &mut c {
                    let s = t
                        .next()
                        .ok_or_else(|| err("vertex needs three coordinates".into()))?;
                    *x = s
                        .parse()
                        .map_err(|_| err(format!("coordinate is not a number: {s:?}")))?;
                }
                v.push(V3::new(c[0], c[1], c[2]));
                corner += 1;
            }
            Some("outer") => {
                in_loop = true;
                corner = 0;
            }
            Some("endloop") => {
                if corner < 3 {
                    return Err(err(format!("a facet has {corner} vertices, needs 3")));
                }
                // polygon loops: fan-triangulate
                let base = (v.len() - corner) as u32;
                for k in 1..corner as u32 - 1 {
                    f.push([base, base + k, base + k + 1]);
                }
                in_loop = false;
            }
            Some("solid") | Some("facet") | Some("endfacet") | Some("endsolid") | None => {}
            Some(other) => return Err(err(format!("unexpected keyword {other:?}"))),
        }
    }
    if in_loop {
        return Err(ReadErrorKind::AsciiStl {
            line: last_line,
            msg: "the file ends inside a facet (truncated)".into(),
        });
    }
    if f.is_empty() {
        return Err(ReadErrorKind::AsciiStl {
            line: last_line,
            msg: "no facets".into(),
        });
    }
    Ok(TriMesh::new(v, f))
}
