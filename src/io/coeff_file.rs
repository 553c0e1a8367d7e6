//! Coefficient files.
//!
//! * **shtool JSON** (`.json`): self-describing, see [`JSON_FORMAT_NAME`]; coefficients in the
//!   internal convention unless the file says otherwise.
//! * **anm** (`.anm`, `.dat`; the NIST/VCCTL particle files): one line per (n, m),
//!   n = 0…N, m = n…−n: `n m Re(a_nm) Im(a_nm)`, complex orthonormal with Condon–Shortley phase,
//!   r = Re Σ a_nm Y_nm. Written as `%4d%4d%20.10f%20.10f` like the originals.
//! * **SHTOOLS text** (`.sh`, `.shtools`): lines `l m C_lm S_lm` (m = 0…l, whitespace or commas),
//!   4π-normalised real, no Condon–Shortley phase (SHTOOLS' defaults); `#` lines are comments.

use super::FormatError;
use crate::math::ShCoeffs;
use crate::math::normalization::{CsPhase, Normalization, RealConvention};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

/// The `format` field of shtool's coefficient JSON.
pub const JSON_FORMAT_NAME: &str = "shtool-coefficients";
/// The `version` of that JSON layout written by this build.
pub const JSON_FORMAT_VERSION: u32 = 1;

/// File formats for coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CoeffFormat {
    /// shtool's own JSON: coefficients, centre, units, provenance, conventions.
    Json,
    /// NIST/VCCTL `anm`: `n m Re Im` per line, complex coefficients with the Condon–Shortley phase.
    Anm,
    /// SHTOOLS text: `n m cos sin` per line, 4π-normalised real coefficients.
    Shtools,
}

impl CoeffFormat {
    /// From a file extension: `.json`, `.anm`/`.dat`, `.sh`/`.shtools`/`.shc`.
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "json" => Some(CoeffFormat::Json),
            "anm" | "dat" => Some(CoeffFormat::Anm),
            "sh" | "shtools" | "shc" => Some(CoeffFormat::Shtools),
            _ => None,
        }
    }

    /// From a format name: `json`, `anm` or `shtools` (any case).
    pub fn from_name(name: &str) -> Option<Self> {
        match name.to_ascii_lowercase().as_str() {
            "json" => Some(CoeffFormat::Json),
            "anm" | "dat" => Some(CoeffFormat::Anm),
            "shtools" | "sh" => Some(CoeffFormat::Shtools),
            _ => None,
        }
    }
}

/// How to read.
#[derive(Debug, Clone, Copy, Default)]
pub struct ReadOptions {
    /// Read only degrees n ≤ this (lines above it are skipped unparsed beyond n), so files whose
    /// top-degree terms are NaN stay usable on purpose.
    pub max_degree: Option<usize>,
    /// Format; `None`: from the extension, then by sniffing the content.
    pub format: Option<CoeffFormat>,
}

/// Where a particle's coefficients came from and what they mean.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CoeffMeta {
    /// Origin of r(θ, φ) in the input's frame (the particle's centre).
    #[serde(default)]
    pub centre: [f64; 3],
    /// Length unit of r (e.g. "voxel", "mm", "m"); `None`: unknown.
    #[serde(default)]
    pub units: Option<String>,
    /// Free-form history: source file, fitting method, conversions.
    #[serde(default)]
    pub provenance: Vec<String>,
    /// Rotation applied before expansion (row-major 3×3, body = R · input), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation: Option<[[f64; 3]; 3]>,
}

impl Default for CoeffMeta {
    fn default() -> Self {
        CoeffMeta {
            centre: [0.0; 3],
            units: None,
            provenance: Vec::new(),
            rotation: None,
        }
    }
}

/// Coefficients with their metadata.
#[derive(Debug, Clone, PartialEq)]
pub struct CoeffFile {
    /// The coefficients in the crate's convention (real orthonormal, no Condon–Shortley phase).
    pub coeffs: ShCoeffs,
    /// Centre, units and provenance.
    pub meta: CoeffMeta,
}

impl crate::shape::Particle {
    /// The particle of a coefficient file: its coefficients about `meta.centre`.
    pub fn from_file(f: &CoeffFile) -> Result<Self, crate::shape::ShapeError> {
        Self::new(f.coeffs.clone(), f.meta.centre)
    }
}

#[derive(Serialize, Deserialize)]
struct JsonDoc {
    format: String,
    version: u32,
    degree: usize,
    normalization: Normalization,
    cs_phase: CsPhase,
    #[serde(default)]
    convention: String,
    #[serde(flatten)]
    meta: CoeffMeta,
    /// Rows `[n, m, a_n^m, b_n^m]`, m = 0…n.
    coefficients: Vec<[f64; 4]>,
}

const CONVENTION_TEXT: &str = "r(theta,phi) = sum_n sum_{m=0..n} Pbar_n^m(cos theta) (a cos(m phi) + b sin(m phi)); Pbar real orthonormal (integral of Y^2 over the sphere = 1), no Condon-Shortley phase; theta polar angle from +z in [0,pi], phi azimuth from +x in [0,2pi)";

impl CoeffFile {
    /// Coefficients with empty metadata (centre at the origin, no units).
    pub fn new(coeffs: ShCoeffs) -> Self {
        CoeffFile {
            coeffs,
            meta: CoeffMeta::default(),
        }
    }

    /// Read any supported format.
    pub fn read(path: &Path, opts: ReadOptions) -> Result<Self, FormatError> {
        let bytes = std::fs::read(path).map_err(|source| FormatError::Io {
            path: path.into(),
            source,
        })?;
        Self::from_bytes(&bytes, path, opts)
    }

    /// Parse the bytes of a coefficient file held in memory. `path` names the file in error
    /// messages and gives the format by its extension when `opts.format` is `None`.
    pub fn from_bytes(bytes: &[u8], path: &Path, opts: ReadOptions) -> Result<Self, FormatError> {
        let text = super::text_of(bytes, path)?;
        let fmt = opts.format.or_else(|| CoeffFormat::from_path(path)).or_else(|| sniff(text)).ok_or_else(|| {
            FormatError::file(path, "cannot tell the coefficient format from the extension or content; use --format json|anm|shtools")
        })?;
        let mut f = match fmt {
            CoeffFormat::Json => parse_json(path, text, opts.max_degree)?,
            CoeffFormat::Anm => parse_table(path, text, TableKind::Anm, opts.max_degree)?,
            CoeffFormat::Shtools => parse_table(path, text, TableKind::Shtools, opts.max_degree)?,
        };
        if fmt != CoeffFormat::Json {
            f.meta
                .provenance
                .push(format!("read from {} ({fmt:?})", path.display()));
        }
        Ok(f)
    }

    /// Serialise in `fmt`.
    pub fn to_string(&self, fmt: CoeffFormat) -> Result<String, FormatError> {
        match fmt {
            CoeffFormat::Json => Ok(self.to_json()),
            CoeffFormat::Anm => Ok(self.to_anm(10)),
            CoeffFormat::Shtools => self.to_shtools(),
        }
    }

    /// Write, refusing to overwrite unless `force`. Format from `fmt` or the extension.
    pub fn write(
        &self,
        path: &Path,
        fmt: Option<CoeffFormat>,
        force: bool,
    ) -> Result<(), FormatError> {
        let fmt = fmt
            .or_else(|| CoeffFormat::from_path(path))
            .ok_or_else(|| {
                FormatError::file(
                    path,
                    "unknown output format: use a .json, .anm or .sh extension, or --to",
                )
            })?;
        let text = self.to_string(fmt)?;
        super::write_new(path, text.as_bytes(), force)
    }

    /// The shtool JSON text of this file.
    pub fn to_json(&self) -> String {
        let c = &self.coeffs;
        let mut rows = Vec::new();
        for n in 0..=c.degree() {
            for m in 0..=n {
                rows.push([n as f64, m as f64, c.a(n, m), c.b(n, m)]);
            }
        }
        let doc = JsonDoc {
            format: JSON_FORMAT_NAME.into(),
            version: JSON_FORMAT_VERSION,
            degree: c.degree(),
            normalization: Normalization::Orthonormal,
            cs_phase: CsPhase::Excluded,
            convention: CONVENTION_TEXT.into(),
            meta: self.meta.clone(),
            coefficients: rows,
        };
        // One row per line keeps files diff-able.
        let mut s = serde_json::to_string_pretty(&doc).expect("serialisable");
        s = compact_rows(&s);
        s.push('\n');
        s
    }

    /// anm text with `decimals` digits after the point.
    pub fn to_anm(&self, decimals: usize) -> String {
        let c = &self.coeffs;
        let mut s = String::with_capacity((c.degree() + 1).pow(2) * 48);
        for n in 0..=c.degree() {
            for m in (-(n as i64)..=n as i64).rev() {
                let (re, im) = c.complex_cs(n, m);
                let _ = writeln!(
                    s,
                    "{:4}{:4}{:20.*}{:20.*}",
                    n,
                    m,
                    decimals,
                    clean_zero(re),
                    decimals,
                    clean_zero(im)
                );
            }
        }
        s
    }

    /// SHTOOLS text (4π-normalised, no Condon–Shortley phase); the metadata go into comment lines.
    pub fn to_shtools(&self) -> Result<String, FormatError> {
        let (cos, sin) = self
            .coeffs
            .to_convention(RealConvention::SHTOOLS_DEFAULT)
            .map_err(|e| FormatError::file("<output>", e.to_string()))?;
        let mut s = String::new();
        for n in 0..=self.coeffs.degree() {
            for m in 0..=n {
                let k = crate::math::coeffs::tri_index(n, m);
                let _ = writeln!(s, "{n} {m} {:e} {:e}", cos[k], sin[k]);
            }
        }
        Ok(s)
    }
}

fn clean_zero(v: f64) -> f64 {
    if v == 0.0 { 0.0 } else { v }
}

/// Put each `[n, m, a, b]` row of pretty JSON on one line.
fn compact_rows(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut lines = s.lines().peekable();
    let mut in_coeffs = false;
    while let Some(line) = lines.next() {
        if line.trim_start().starts_with("\"coefficients\"") {
            in_coeffs = true;
            out.push_str(line);
            out.push('\n');
            continue;
        }
        if in_coeffs && line.trim() == "[" {
            let indent = &line[..line.len() - line.trim_start().len()];
            let mut row = String::from(indent);
            row.push('[');
            for inner in lines.by_ref() {
                let t = inner.trim();
                if t.starts_with(']') {
                    row.push(']');
                    if t.ends_with(',') {
                        row.push(',');
                    }
                    break;
                }
                row.push_str(t);
                if t.ends_with(',') {
                    row.push(' ');
                }
            }
            out.push_str(&row);
            out.push('\n');
            continue;
        }
        if in_coeffs && line.trim_start().starts_with(']') {
            in_coeffs = false;
        }
        out.push_str(line);
        out.push('\n');
    }
    out.pop();
    out
}

fn sniff(text: &str) -> Option<CoeffFormat> {
    let t = text.trim_start();
    if t.starts_with('{') {
        return Some(CoeffFormat::Json);
    }
    // anm lists m from n down to −n: a line "1 1 …" then "1 0 …" then "1 -1 …".
    if t.lines().any(|l| {
        l.split_whitespace()
            .nth(1)
            .is_some_and(|m| m.starts_with('-'))
    }) {
        return Some(CoeffFormat::Anm);
    }
    if t.lines().next().is_some() {
        Some(CoeffFormat::Shtools)
    } else {
        None
    }
}

fn parse_json(
    path: &Path,
    text: &str,
    max_degree: Option<usize>,
) -> Result<CoeffFile, FormatError> {
    let doc: JsonDoc = serde_json::from_str(text).map_err(|e| {
        FormatError::line(
            path,
            e.line(),
            format!("not a valid shtool coefficient JSON file: {e}"),
        )
    })?;
    if doc.format != JSON_FORMAT_NAME {
        return Err(FormatError::file(
            path,
            format!("format is {:?}, expected {JSON_FORMAT_NAME:?}", doc.format),
        ));
    }
    if doc.version != JSON_FORMAT_VERSION {
        return Err(FormatError::file(
            path,
            format!(
                "format version {} is not supported (this shtool reads version {JSON_FORMAT_VERSION}); convert it with the shtool that wrote it",
                doc.version
            ),
        ));
    }
    crate::math::check_degree(doc.degree).map_err(|e| FormatError::file(path, e.to_string()))?;
    let degree = max_degree.map_or(doc.degree, |k| k.min(doc.degree));
    let len = crate::math::coeffs::tri_len(degree);
    if doc.coefficients.len() < len {
        return Err(FormatError::file(
            path,
            format!(
                "{} coefficient rows cannot hold degree {degree}, which needs {len} rows (n = 0…{degree}, m = 0…n)",
                doc.coefficients.len()
            ),
        ));
    }
    let mut cos = vec![f64::NAN; len];
    let mut sin = vec![f64::NAN; len];
    for (i, row) in doc.coefficients.iter().enumerate() {
        let [n, m, a, b] = *row;
        let where_ = format!("coefficient row {} ({:?})", i + 1, row);
        if n.fract() != 0.0 || m.fract() != 0.0 || n < 0.0 || m < 0.0 {
            return Err(FormatError::file(
                path,
                format!("{where_}: n and m must be non-negative integers"),
            ));
        }
        let (n, m) = (n as usize, m as usize);
        if n > doc.degree {
            return Err(FormatError::file(
                path,
                format!(
                    "{where_}: n = {n} is above the declared degree {}",
                    doc.degree
                ),
            ));
        }
        if m > n {
            return Err(FormatError::file(
                path,
                format!("{where_}: m = {m} is outside [0, {n}]"),
            ));
        }
        if n > degree {
            continue;
        }
        if !a.is_finite() || !b.is_finite() {
            return Err(FormatError::file(
                path,
                format!("{where_}: non-finite value; read up to a lower degree with --max-degree"),
            ));
        }
        let k = crate::math::coeffs::tri_index(n, m);
        if !cos[k].is_nan() {
            return Err(FormatError::file(
                path,
                format!("{where_}: duplicate (n={n}, m={m})"),
            ));
        }
        cos[k] = a;
        sin[k] = if m == 0 { 0.0 } else { b };
    }
    if let Some(k) = cos.iter().position(|v| v.is_nan()) {
        let n = ((((8 * k + 1) as f64).sqrt() - 1.0) / 2.0).floor() as usize;
        return Err(FormatError::file(
            path,
            format!("missing coefficient (n={n}, m={})", k - n * (n + 1) / 2),
        ));
    }
    let conv = RealConvention {
        normalization: doc.normalization,
        cs_phase: doc.cs_phase,
    };
    let coeffs = ShCoeffs::from_convention(degree, conv, &cos, &sin)
        .map_err(|e| FormatError::file(path, e.to_string()))?;
    Ok(CoeffFile {
        coeffs,
        meta: doc.meta,
    })
}

#[derive(Clone, Copy, PartialEq)]
enum TableKind {
    Anm,
    Shtools,
}

fn parse_table(
    path: &Path,
    text: &str,
    kind: TableKind,
    max_degree: Option<usize>,
) -> Result<CoeffFile, FormatError> {
    if text.trim().is_empty() {
        return Err(FormatError::file(
            path,
            "the file is empty: expected lines `n m value value`",
        ));
    }
    let mut values: HashMap<(usize, i64), (f64, f64, usize)> = HashMap::new();
    let mut nmax_seen = 0usize;
    let nlines = text.lines().count();
    let ends_with_newline = text.ends_with('\n');
    for (i, raw) in text.lines().enumerate() {
        let lineno = i + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') || line.starts_with('%') {
            continue;
        }
        let fields: Vec<&str> = line
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|s| !s.is_empty())
            .collect();
        let last = lineno == nlines;
        if fields.len() != 4 {
            let truncated = last && !ends_with_newline && fields.len() < 4;
            let msg = if truncated {
                format!(
                    "truncated last line: {} of 4 fields (`n m value value`); the file was probably cut off",
                    fields.len()
                )
            } else {
                format!(
                    "expected 4 fields `n m value value`, found {}",
                    fields.len()
                )
            };
            // A header line in a SHTOOLS file (first line, non-numeric) is allowed.
            if kind == TableKind::Shtools
                && values.is_empty()
                && fields.first().is_some_and(|f| f.parse::<f64>().is_err())
            {
                continue;
            }
            return Err(FormatError::line(path, lineno, msg));
        }
        let n: usize = fields[0].parse().map_err(|_| {
            FormatError::line(
                path,
                lineno,
                format!("degree n = {:?} is not a non-negative integer", fields[0]),
            )
        })?;
        let m: i64 = fields[1].parse().map_err(|_| {
            FormatError::line(
                path,
                lineno,
                format!("order m = {:?} is not an integer", fields[1]),
            )
        })?;
        if n > crate::math::MAX_DEGREE {
            return Err(FormatError::line(
                path,
                lineno,
                format!(
                    "degree {n} is above the supported maximum {}",
                    crate::math::MAX_DEGREE
                ),
            ));
        }
        let mlo = if kind == TableKind::Anm {
            -(n as i64)
        } else {
            0
        };
        if m < mlo || m > n as i64 {
            return Err(FormatError::line(
                path,
                lineno,
                format!("order m = {m} is outside [{mlo}, {n}] for degree n = {n}"),
            ));
        }
        if max_degree.is_some_and(|k| n > k) {
            continue;
        }
        let parse = |s: &str, what: &str| -> Result<f64, FormatError> {
            let v: f64 = s.parse().map_err(|_| {
                FormatError::line(path, lineno, format!("{what} {s:?} is not a number"))
            })?;
            if !v.is_finite() {
                return Err(FormatError::line(
                    path,
                    lineno,
                    format!(
                        "{what} is {s} for (n={n}, m={m}); read the file up to a lower degree on purpose with --max-degree {}",
                        n.saturating_sub(1)
                    ),
                ));
            }
            Ok(v)
        };
        let x = parse(fields[2], "value")?;
        let y = parse(fields[3], "value")?;
        if let Some(&(_, _, first)) = values.get(&(n, m)) {
            return Err(FormatError::line(
                path,
                lineno,
                format!("duplicate (n={n}, m={m}); first given on line {first}"),
            ));
        }
        values.insert((n, m), (x, y, lineno));
        nmax_seen = nmax_seen.max(n);
    }
    if values.is_empty() {
        return Err(FormatError::file(path, "no coefficient lines found"));
    }
    for n in 0..=nmax_seen {
        let mlo = if kind == TableKind::Anm {
            -(n as i64)
        } else {
            0
        };
        for m in mlo..=n as i64 {
            if !values.contains_key(&(n, m)) {
                return Err(FormatError::file(
                    path,
                    format!(
                        "missing coefficient (n={n}, m={m}); every (n, m) up to the highest degree {nmax_seen} must be present"
                    ),
                ));
            }
        }
    }
    let degree = nmax_seen;
    let coeffs = match kind {
        TableKind::Anm => ShCoeffs::from_complex_cs(degree, |n, m| {
            let v = values[&(n, m)];
            (v.0, v.1)
        }),
        TableKind::Shtools => {
            let len = crate::math::coeffs::tri_len(degree);
            let mut cos = vec![0.0; len];
            let mut sin = vec![0.0; len];
            for (&(n, m), &(x, y, _)) in &values {
                let k = crate::math::coeffs::tri_index(n, m as usize);
                cos[k] = x;
                sin[k] = if m == 0 { 0.0 } else { y };
            }
            ShCoeffs::from_convention(degree, RealConvention::SHTOOLS_DEFAULT, &cos, &sin)
        }
    }
    .map_err(|e| FormatError::file(path, e.to_string()))?;
    Ok(CoeffFile {
        coeffs,
        meta: CoeffMeta::default(),
    })
}
