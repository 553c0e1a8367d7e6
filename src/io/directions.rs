//! Direction tables: CSV with a header naming `theta` and `phi` columns (radians).

use super::FormatError;
use std::path::Path;

/// Read (θ, φ) pairs from a CSV file whose header has `theta` and `phi` columns.
pub fn read_directions_csv(path: &Path) -> Result<Vec<(f64, f64)>, FormatError> {
    let bytes = std::fs::read(path).map_err(|source| FormatError::Io {
        path: path.into(),
        source,
    })?;
    parse_directions_csv(&bytes, path)
}

/// [`read_directions_csv`] on bytes held in memory (`path` names them in error messages).
pub fn parse_directions_csv(bytes: &[u8], path: &Path) -> Result<Vec<(f64, f64)>, FormatError> {
    let text = super::text_of(bytes, path)?;
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(false)
        .from_reader(text.as_bytes());
    let headers = rdr
        .headers()
        .map_err(|e| FormatError::line(path, 1, format!("cannot read the header: {e}")))?
        .clone();
    let col = |name: &str| headers.iter().position(|h| h.eq_ignore_ascii_case(name));
    let (it, ip) = match (col("theta"), col("phi")) {
        (Some(a), Some(b)) => (a, b),
        _ => {
            return Err(FormatError::line(
                path,
                1,
                format!(
                    "the header must name the columns `theta` and `phi` (radians); found {:?}",
                    headers.iter().collect::<Vec<_>>()
                ),
            ));
        }
    };
    let mut out = Vec::new();
    for (i, rec) in rdr.records().enumerate() {
        let line = i + 2;
        let rec = rec.map_err(|e| FormatError::line(path, line, format!("{e}")))?;
        let get = |k: usize, name: &str| -> Result<f64, FormatError> {
            let s = rec.get(k).unwrap_or("");
            let v: f64 = s.parse().map_err(|_| {
                FormatError::line(path, line, format!("{name} = {s:?} is not a number"))
            })?;
            if !v.is_finite() {
                return Err(FormatError::line(
                    path,
                    line,
                    format!("{name} = {s} is not finite"),
                ));
            }
            Ok(v)
        };
        let t = get(it, "theta")?;
        let p = get(ip, "phi")?;
        if !(0.0..=std::f64::consts::PI).contains(&t) {
            return Err(FormatError::line(
                path,
                line,
                format!("theta = {t} is outside [0, π] (radians, polar angle from +z)"),
            ));
        }
        out.push((t, p));
    }
    Ok(out)
}
