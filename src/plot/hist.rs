//! Side-by-side histograms as a self-contained SVG (no dependencies): one panel per descriptor,
//! two populations overlaid (A filled blue, B outlined orange), each normalised to a density so
//! populations of different sizes compare directly.

use std::fmt::Write as _;

/// One panel.
pub struct HistPanel {
    /// Panel title (the descriptor's name).
    pub title: String,
    /// Extra line under the title (e.g. the KS result).
    pub note: String,
    /// Values of population A.
    pub a: Vec<f64>,
    /// Values of population B.
    pub b: Vec<f64>,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn fmt_num(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e4).contains(&a) {
        format!("{v:.2e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

/// The SVG document: `cols` panels per row.
pub fn histograms_svg(
    title: &str,
    label_a: &str,
    label_b: &str,
    panels: &[HistPanel],
    cols: usize,
) -> String {
    let cols = cols.max(1);
    let (pw, ph) = (300.0, 220.0);
    let rows = panels.len().div_ceil(cols).max(1);
    let (w, h) = (pw * cols as f64 + 20.0, ph * rows as f64 + 70.0);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="11">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="10" y="20" font-size="15" font-weight="bold">{}</text>"#,
        esc(title)
    );
    let _ = writeln!(
        s,
        r##"<rect x="10" y="32" width="14" height="10" fill="#1f77b4" fill-opacity="0.45" stroke="#1f77b4"/><text x="30" y="41">{}</text>"##,
        esc(label_a)
    );
    let _ = writeln!(
        s,
        r##"<rect x="{}" y="32" width="14" height="10" fill="none" stroke="#ff7f0e" stroke-width="2"/><text x="{}" y="41">{}</text>"##,
        w / 2.0,
        w / 2.0 + 20.0,
        esc(label_b)
    );
    for (k, p) in panels.iter().enumerate() {
        let (ox, oy) = (10.0 + pw * (k % cols) as f64, 55.0 + ph * (k / cols) as f64);
        let (x0, x1, y0, y1) = (ox + 45.0, ox + pw - 15.0, oy + ph - 35.0, oy + 44.0);
        let all = p.a.iter().chain(&p.b).copied().filter(|v| v.is_finite());
        let (mut lo, mut hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(v), h.max(v))
        });
        if !lo.is_finite() {
            continue;
        }
        if hi <= lo {
            hi = lo + 1.0;
            lo -= 1.0;
        }
        let nb = 24usize;
        let bw = (hi - lo) / nb as f64;
        let dens = |x: &[f64]| -> Vec<f64> {
            let mut c = vec![0.0; nb];
            let n = x.iter().filter(|v| v.is_finite()).count().max(1) as f64;
            for &v in x.iter().filter(|v| v.is_finite()) {
                let i = (((v - lo) / bw) as usize).min(nb - 1);
                c[i] += 1.0 / (n * bw);
            }
            c
        };
        let (da, db) = (dens(&p.a), dens(&p.b));
        let ymax = da
            .iter()
            .chain(&db)
            .copied()
            .fold(0.0, f64::max)
            .max(1e-300)
            * 1.08;
        let sx = |v: f64| x0 + (v - lo) / (hi - lo) * (x1 - x0);
        let sy = |d: f64| y0 - d / ymax * (y0 - y1);
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" font-weight="bold">{}</text>"#,
            ox + 5.0,
            oy + 14.0,
            esc(&p.title)
        );
        let _ = writeln!(
            s,
            r##"<text x="{}" y="{}" fill="#444">{}</text>"##,
            ox + 5.0,
            oy + 28.0,
            esc(&p.note)
        );
        let _ = writeln!(
            s,
            r#"<line x1="{x0}" y1="{y0}" x2="{x1}" y2="{y0}" stroke="black"/><line x1="{x0}" y1="{y0}" x2="{x0}" y2="{y1}" stroke="black"/>"#
        );
        for t in 0..=4 {
            let v = lo + (hi - lo) * t as f64 / 4.0;
            let x = sx(v);
            let _ = writeln!(
                s,
                r#"<line x1="{x}" y1="{y0}" x2="{x}" y2="{}" stroke="black"/><text x="{x}" y="{}" text-anchor="middle">{}</text>"#,
                y0 + 4.0,
                y0 + 15.0,
                fmt_num(v)
            );
            let d = ymax * t as f64 / 4.0;
            let y = sy(d);
            let _ = writeln!(
                s,
                r#"<line x1="{}" y1="{y}" x2="{x0}" y2="{y}" stroke="black"/><text x="{}" y="{}" text-anchor="end" font-size="9">{}</text>"#,
                x0 - 4.0,
                x0 - 6.0,
                y + 3.0,
                fmt_num(d)
            );
        }
        let step = |d: &[f64]| -> String {
            let mut path = format!("M{:.2},{:.2}", sx(lo), sy(0.0));
            for (i, &v) in d.iter().enumerate() {
                let (xa, xb) = (sx(lo + bw * i as f64), sx(lo + bw * (i + 1) as f64));
                let _ = write!(path, " L{xa:.2},{:.2} L{xb:.2},{:.2}", sy(v), sy(v));
            }
            let _ = write!(path, " L{:.2},{:.2}", sx(hi), sy(0.0));
            path
        };
        let _ = writeln!(
            s,
            r##"<path d="{} Z" fill="#1f77b4" fill-opacity="0.45" stroke="#1f77b4"/>"##,
            step(&da)
        );
        let _ = writeln!(
            s,
            r##"<path d="{}" fill="none" stroke="#ff7f0e" stroke-width="2"/>"##,
            step(&db)
        );
    }
    s.push_str("</svg>\n");
    s
}
