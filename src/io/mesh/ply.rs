//! PLY reader (own parser, not ply-rs-bw): header lines may end in LF, CRLF or a lone CR (one
//! real scanner file does that); ascii and binary little/big endian bodies; any extra vertex
//! properties and extra elements are skipped; polygon faces are fan-triangulated. Mismatches
//! between the header counts and the body are errors with the line (ascii) or byte offset.

use super::{Loaded, PointCloud, ReadErrorKind};
use crate::mesh::{TriMesh, V3};

#[derive(Debug, Clone, Copy, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

#[derive(Debug, Clone)]
enum Prop {
    Scalar(String, Scalar),
    List(String, Scalar, Scalar),
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Prop>,
    line: usize,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Format {
    Ascii,
    Le,
    Be,
}

fn perr(line: usize, msg: impl Into<String>) -> ReadErrorKind {
    ReadErrorKind::Ply {
        line: Some(line),
        msg: msg.into(),
    }
}

fn berr(msg: impl Into<String>) -> ReadErrorKind {
    ReadErrorKind::Ply {
        line: None,
        msg: msg.into(),
    }
}

/// Split off the header; returns (header lines, body offset).
fn split_header(b: &[u8]) -> Result<(Vec<String>, usize), ReadErrorKind> {
    // The line terminator is fixed by the first line: "ply\n", "ply\r\n" or "ply\r".
    let term: &[u8] = if b.starts_with(b"ply\r\n") {
        b"\r\n"
    } else if b.starts_with(b"ply\n") {
        b"\n"
    } else if b.starts_with(b"ply\r") {
        b"\r"
    } else {
        return Err(perr(1, "the first line must be exactly \"ply\""));
    };
    let mut lines = Vec::new();
    let mut pos = 0;
    loop {
        let rest = &b[pos..];
        let Some(k) = rest.windows(term.len()).position(|w| w == term) else {
            return Err(perr(
                lines.len() + 1,
                "no \"end_header\" line: the header is incomplete",
            ));
        };
        let line = String::from_utf8_lossy(&rest[..k]).trim().to_string();
        pos += k + term.len();
        let done = line == "end_header";
        lines.push(line);
        if done {
            return Ok((lines, pos));
        }
        if lines.len() > 100_000 {
            return Err(perr(lines.len(), "header too long"));
        }
    }
}

fn parse_header(lines: &[String]) -> Result<(Format, Vec<Element>), ReadErrorKind> {
    let mut format = None;
    let mut elems: Vec<Element> = Vec::new();
    for (i, l) in lines.iter().enumerate().skip(1) {
        let ln = i + 1;
        let t: Vec<&str> = l.split_whitespace().collect();
        match t.first().copied() {
            None | Some("comment") | Some("obj_info") | Some("end_header") => {}
            Some("format") => {
                format = Some(match t.get(1).copied() {
                    Some("ascii") => Format::Ascii,
                    Some("binary_little_endian") => Format::Le,
                    Some("binary_big_endian") => Format::Be,
                    other => return Err(perr(ln, format!("unknown format {other:?}"))),
                })
            }
            Some("element") => {
                if t.len() != 3 {
                    return Err(perr(ln, "expected \"element NAME COUNT\""));
                }
                let count = t[2]
                    .parse::<usize>()
                    .map_err(|_| perr(ln, format!("bad element count {:?}", t[2])))?;
                elems.push(Element {
                    name: t[1].to_string(),
                    count,
                    props: Vec::new(),
                    line: ln,
                });
            }
            Some("property") => {
                let e = elems
                    .last_mut()
                    .ok_or_else(|| perr(ln, "property before any element"))?;
                let p = if t.get(1) == Some(&"list") {
                    if t.len() != 5 {
                        return Err(perr(ln, "expected \"property list COUNT_T ITEM_T NAME\""));
                    }
                    let c = Scalar::parse(t[2])
                        .ok_or_else(|| perr(ln, format!("unknown type {:?}", t[2])))?;
                    let it = Scalar::parse(t[3])
                        .ok_or_else(|| perr(ln, format!("unknown type {:?}", t[3])))?;
                    Prop::List(t[4].to_string(), c, it)
                } else {
                    if t.len() != 3 {
                        return Err(perr(ln, "expected \"property TYPE NAME\""));
                    }
                    let s = Scalar::parse(t[1])
                        .ok_or_else(|| perr(ln, format!("unknown type {:?}", t[1])))?;
                    Prop::Scalar(t[2].to_string(), s)
                };
                e.props.push(p);
            }
            Some(other) => return Err(perr(ln, format!("unknown header keyword {other:?}"))),
        }
    }
    let format = format.ok_or_else(|| perr(2, "missing \"format\" line"))?;
    Ok((format, elems))
}

/// Positions of x, y, z (and nx, ny, nz) among the vertex's scalar properties.
struct VertexLayout {
    xyz: [usize; 3],
    n: Option<[usize; 3]>,
}

fn vertex_layout(e: &Element) -> Result<VertexLayout, ReadErrorKind> {
    let find = |name: &str| {
        e.props
            .iter()
            .position(|p| matches!(p, Prop::Scalar(n, _) if n == name))
    };
    let (Some(x), Some(y), Some(z)) = (find("x"), find("y"), find("z")) else {
        return Err(perr(e.line, "the vertex element has no x, y, z properties"));
    };
    let n = match (find("nx"), find("ny"), find("nz")) {
        (Some(a), Some(b), Some(c)) => Some([a, b, c]),
        _ => None,
    };
    Ok(VertexLayout { xyz: [x, y, z], n })
}

fn face_prop(e: &Element) -> Result<usize, ReadErrorKind> {
    e.props
        .iter()
        .position(
            |p| matches!(p, Prop::List(n, _, _) if n == "vertex_indices" || n == "vertex_index"),
        )
        .ok_or_else(|| perr(e.line, "the face element has no vertex_indices list"))
}

struct Out {
    v: Vec<V3>,
    n: Vec<V3>,
    f: Vec<[u32; 3]>,
}

/// One vertex (and its normal, if the layout has one) from the element's property values.
fn push_vertex(out: &mut Out, vl: &VertexLayout, vals: &[f64]) {
    out.v
        .push(V3::new(vals[vl.xyz[0]], vals[vl.xyz[1]], vals[vl.xyz[2]]));
    if let Some(n) = vl.n {
        out.n.push(V3::new(vals[n[0]], vals[n[1]], vals[n[2]]));
    }
}

fn push_poly(
    out: &mut Out,
    idx: &[i64],
    where_: &dyn Fn() -> ReadErrorKind,
) -> Result<(), ReadErrorKind> {
    if idx.len() < 3 {
        return Ok(()); // points/edges in a face list: ignore
    }
    for &i in idx {
        if i < 0 || i > u32::MAX as i64 {
            return Err(where_());
        }
    }
    for k in 1..idx.len() - 1 {
        out.f
            .push([idx[0] as u32, idx[k] as u32, idx[k + 1] as u32]);
    }
    Ok(())
}

/// A PLY file (ascii or binary, either byte order): a mesh, or a point cloud without faces.
pub fn read(b: &[u8]) -> Result<Loaded, ReadErrorKind> {
    let (lines, body) = split_header(b)?;
    let (format, elems) = parse_header(&lines)?;
    let vi = elems
        .iter()
        .position(|e| e.name == "vertex")
        .ok_or_else(|| perr(lines.len(), "no \"element vertex\" in the header"))?;
    let vl = vertex_layout(&elems[vi])?;
    let fi = elems.iter().position(|e| e.name == "face");
    let fprop = match fi {
        Some(i) if elems[i].count > 0 => Some(face_prop(&elems[i])?),
        _ => None,
    };
    let cap = |n: usize| n.min(b.len() / 4 + 1); // never preallocate from untrusted counts
    let mut out = Out {
        v: Vec::with_capacity(cap(elems[vi].count)),
        n: Vec::new(),
        f: Vec::with_capacity(cap(fi.map_or(0, |i| elems[i].count).saturating_mul(2))),
    };
    match format {
        Format::Ascii => read_ascii(
            &b[body..],
            lines.len(),
            &elems,
            vi,
            fi,
            &vl,
            fprop,
            &mut out,
        )?,
        _ => read_binary(
            &b[body..],
            format == Format::Le,
            &elems,
            vi,
            fi,
            &vl,
            fprop,
            &mut out,
        )?,
    }
    let normals = (vl.n.is_some() && out.n.len() == out.v.len()).then_some(out.n);
    if fi.is_none() || out.f.is_empty() {
        Ok(Loaded::Points(PointCloud {
            points: out.v,
            normals,
        }))
    } else {
        let mut m = TriMesh::new(out.v, out.f);
        m.normals = normals;
        Ok(Loaded::Mesh(m))
    }
}

#[allow(clippy::too_many_arguments)]
fn read_ascii(
    body: &[u8],
    header_lines: usize,
    elems: &[Element],
    vi: usize,
    fi: Option<usize>,
    vl: &VertexLayout,
    fprop: Option<usize>,
    out: &mut Out,
) -> Result<(), ReadErrorKind> {
    let text = std::str::from_utf8(body).map_err(|_| berr("ascii body is not text"))?;
    // One element instance per line (blank lines skipped).
    let mut lines = text
        .split(['\n', '\r'])
        .enumerate()
        .map(|(i, l)| (i + header_lines + 1, l))
        .filter(|(_, l)| !l.trim().is_empty());
    let mut vals: Vec<f64> = Vec::new();
    let mut idx: Vec<i64> = Vec::new();
    for (ei, e) in elems.iter().enumerate() {
        for k in 0..e.count {
            let Some((ln, line)) = lines.next() else {
                return Err(berr(format!(
                    "the header declares {} {} elements but the file ends after {k}",
                    e.count, e.name
                )));
            };
            let mut tok = line.split_ascii_whitespace();
            let mut next = |what: &str| -> Result<f64, ReadErrorKind> {
                let t = tok
                    .next()
                    .ok_or_else(|| perr(ln, format!("{} {k}: missing {what}", e.name)))?;
                t.parse::<f64>()
                    .map_err(|_| perr(ln, format!("{} {k}: {what} is not a number: {t:?}", e.name)))
            };
            vals.clear();
            idx.clear();
            for (pi, p) in e.props.iter().enumerate() {
                match p {
                    Prop::Scalar(name, _) => vals.push(next(name)?),
                    Prop::List(name, _, _) => {
                        let n = next(name)?;
                        if n < 0.0 || n.fract() != 0.0 {
                            return Err(perr(ln, format!("bad list length {n}")));
                        }
                        let is_face = Some(ei) == fi && Some(pi) == fprop;
                        for _ in 0..n as usize {
                            let x = next(name)?;
                            if is_face {
                                idx.push(x as i64);
                            }
                        }
                        vals.push(f64::NAN);
                    }
                }
            }
            if ei == vi {
                push_vertex(out, vl, &vals);
            } else if Some(ei) == fi {
                push_poly(out, &idx, &|| {
                    perr(ln, format!("face {k}: negative or huge vertex index"))
                })?;
            }
            if tok.next().is_some() {
                return Err(perr(
                    ln,
                    format!("{} {k} has more values than the header declares", e.name),
                ));
            }
        }
    }
    if let Some((ln, _)) = lines.next() {
        return Err(perr(
            ln,
            "data after the last element: the header counts do not match the body",
        ));
    }
    Ok(())
}

struct Cur<'a> {
    b: &'a [u8],
    pos: usize,
    le: bool,
}

impl Cur<'_> {
    #[inline]
    fn take<const N: usize>(&mut self) -> Option<[u8; N]> {
        let s = self.b.get(self.pos..self.pos + N)?;
        self.pos += N;
        let mut a: [u8; N] = s.try_into().ok()?;
        if !self.le {
            a.reverse();
        }
        Some(a)
    }
    #[inline]
    fn get(&mut self, t: Scalar) -> Option<f64> {
        Some(match t {
            Scalar::I8 => i8::from_le_bytes(self.take::<1>()?) as f64,
            Scalar::U8 => u8::from_le_bytes(self.take::<1>()?) as f64,
            Scalar::I16 => i16::from_le_bytes(self.take::<2>()?) as f64,
            Scalar::U16 => u16::from_le_bytes(self.take::<2>()?) as f64,
            Scalar::I32 => i32::from_le_bytes(self.take::<4>()?) as f64,
            Scalar::U32 => u32::from_le_bytes(self.take::<4>()?) as f64,
            Scalar::F32 => f32::from_le_bytes(self.take::<4>()?) as f64,
            Scalar::F64 => f64::from_le_bytes(self.take::<8>()?),
        })
    }
}

#[allow(clippy::too_many_arguments)]
fn read_binary(
    body: &[u8],
    le: bool,
    elems: &[Element],
    vi: usize,
    fi: Option<usize>,
    vl: &VertexLayout,
    fprop: Option<usize>,
    out: &mut Out,
) -> Result<(), ReadErrorKind> {
    let mut c = Cur {
        b: body,
        pos: 0,
        le,
    };
    let mut vals: Vec<f64> = Vec::new();
    let mut idx: Vec<i64> = Vec::new();
    for (ei, e) in elems.iter().enumerate() {
        if e.props.is_empty() {
            // instances of an element without properties take no bytes
            continue;
        }
        for k in 0..e.count {
            let short = |c: &Cur| {
                berr(format!(
                    "binary body ends inside {} {k} of {} (byte {} of {}): the file is truncated or the header counts are wrong",
                    e.name,
                    e.count,
                    c.pos,
                    body.len()
                ))
            };
            vals.clear();
            idx.clear();
            for (pi, p) in e.props.iter().enumerate() {
                match p {
                    Prop::Scalar(_, t) => vals.push(c.get(*t).ok_or_else(|| short(&c))?),
                    Prop::List(_, ct, it) => {
                        let n = c.get(*ct).ok_or_else(|| short(&c))?;
                        if n < 0.0 {
                            return Err(berr(format!("{} {k}: negative list length", e.name)));
                        }
                        let n = n as usize;
                        if Some(ei) == fi && Some(pi) == fprop {
                            for _ in 0..n {
                                idx.push(c.get(*it).ok_or_else(|| short(&c))? as i64);
                            }
                        } else {
                            match n.checked_mul(it.size()).and_then(|k| k.checked_add(c.pos)) {
                                Some(end) if end <= body.len() => c.pos = end,
                                _ => return Err(short(&c)),
                            }
                        }
                        vals.push(f64::NAN);
                    }
                }
            }
            if ei == vi {
                push_vertex(out, vl, &vals);
            } else if Some(ei) == fi {
                push_poly(out, &idx, &|| {
                    berr(format!("face {k}: negative or huge vertex index"))
                })?;
            }
        }
    }
    let rest = &body[c.pos..];
    if !rest.iter().all(|b| b.is_ascii_whitespace() || *b == 0) {
        return Err(berr(format!(
            "{} bytes after the last element: the header counts do not match the body",
            rest.len()
        )));
    }
    Ok(())
}
