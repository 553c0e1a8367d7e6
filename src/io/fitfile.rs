//! Coefficient files written by `shtool fit` and read by `shtool mesh`:
//! * `.json`: `{"format": "shtool-sh", "convention": ..., "coefficients": {"degree", "a", "b"},
//!   "fit": {...}}` — internal real orthonormal convention without Condon–Shortley phase,
//!   a = cos terms, b = sin terms, triangular index n(n+1)/2 + m; a bare `{"degree","a","b"}`
//!   is accepted too.
//! * `.anm` / `.dat` (NIST/VCCTL): one line per (n, m), m from n down to −n: `n m Re Im`,
//!   complex orthonormal harmonics with the Condon–Shortley phase; r = Re Σ a_nm Y_nm.

use crate::math::ShCoeffs;
use serde::Serialize;
use std::path::Path;

pub const CONVENTION: &str = "real orthonormal (integral of Y^2 over the sphere = 1), no Condon-Shortley phase: r = sum_n sum_{m<=n} Pbar_n^m(cos theta) (a_nm cos m phi + b_nm sin m phi); index n(n+1)/2+m";

/// Errors reading coefficient files.
#[derive(Debug, thiserror::Error)]
pub enum CoeffFileError {
    #[error("{path}: {msg}")]
    Bad { path: String, msg: String },
    #[error("{path}: line {line}: {msg}")]
    Line {
        path: String,
        line: usize,
        msg: String,
    },
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
}

#[derive(Serialize)]
struct Doc<'a, M: Serialize> {
    format: &'static str,
    convention: &'static str,
    coefficients: &'a ShCoeffs,
    fit: &'a M,
}

/// JSON text of a fit.
pub fn to_json<M: Serialize>(c: &ShCoeffs, meta: &M) -> String {
    serde_json::to_string_pretty(&Doc {
        format: "shtool-sh",
        convention: CONVENTION,
        coefficients: c,
        fit: meta,
    })
    .expect("serialisable")
}

/// NIST `anm` text.
pub fn to_anm(c: &ShCoeffs) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    for n in 0..=c.degree() {
        for m in (-(n as i64)..=n as i64).rev() {
            let (re, im) = c.complex_cs(n, m);
            let _ = writeln!(s, "{n} {m} {re:.17e} {im:.17e}");
        }
    }
    s
}

/// Read coefficients from JSON (ours or bare) or `anm` text, by extension then content.
pub fn read(path: &Path) -> Result<ShCoeffs, CoeffFileError> {
    let p = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| CoeffFileError::Io {
        path: p.clone(),
        source: e,
    })?;
    if text.trim().is_empty() {
        return Err(CoeffFileError::Bad {
            path: p,
            msg: "the file is empty".into(),
        });
    }
    if text.trim_start().starts_with('{') {
        let v: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| CoeffFileError::Bad {
                path: p.clone(),
                msg: format!("invalid JSON: {e}"),
            })?;
        let c = v.get("coefficients").cloned().unwrap_or(v);
        let c: ShCoeffs = serde_json::from_value(c).map_err(|e| CoeffFileError::Bad {
            path: p.clone(),
            msg: format!("no coefficients: {e}"),
        })?;
        let c = ShCoeffs::from_arrays(c.degree(), c.a_slice().to_vec(), c.b_slice().to_vec())
            .map_err(|e| CoeffFileError::Bad {
                path: p,
                msg: e.to_string(),
            })?;
        return Ok(c);
    }
    read_anm(&text, &p)
}

fn read_anm(text: &str, p: &str) -> Result<ShCoeffs, CoeffFileError> {
    let mut terms = std::collections::HashMap::new();
    let mut nmax = 0usize;
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let err = |msg: String| CoeffFileError::Line {
            path: p.to_string(),
            line: i + 1,
            msg,
        };
        let t: Vec<&str> = l.split_whitespace().collect();
        if t.len() < 4 {
            return Err(err(format!("expected `n m Re Im`, found {l:?}")));
        }
        let n: usize = t[0]
            .parse()
            .map_err(|_| err(format!("bad degree {:?}", t[0])))?;
        let m: i64 = t[1]
            .parse()
            .map_err(|_| err(format!("bad order {:?}", t[1])))?;
        let re: f64 = t[2]
            .parse()
            .map_err(|_| err(format!("bad number {:?}", t[2])))?;
        let im: f64 = t[3]
            .parse()
            .map_err(|_| err(format!("bad number {:?}", t[3])))?;
        if m.unsigned_abs() as usize > n {
            return Err(err(format!("order {m} outside [-{n}, {n}]")));
        }
        if !re.is_finite() || !im.is_finite() {
            return Err(err(format!(
                "coefficient (n={n}, m={m}) is not finite; truncate the file below degree {n}"
            )));
        }
        nmax = nmax.max(n);
        terms.insert((n, m), (re, im));
    }
    if terms.is_empty() {
        return Err(CoeffFileError::Bad {
            path: p.to_string(),
            msg: "no coefficient lines".into(),
        });
    }
    ShCoeffs::from_complex_cs(nmax, |n, m| {
        terms.get(&(n, m)).copied().unwrap_or((0.0, 0.0))
    })
    .map_err(|e| CoeffFileError::Bad {
        path: p.to_string(),
        msg: e.to_string(),
    })
}
