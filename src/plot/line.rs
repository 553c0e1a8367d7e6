//! A small line-plot writer (SVG by hand): one or more stacked panels sharing the x axis,
//! each with labelled axes (units in the labels), "nice" ticks, a legend, several series and
//! an optional second y axis on the right.

use std::fmt::Write as _;

/// The y axis a series is drawn against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// The panel's main axis, on the left.
    Left,
    /// The second axis, on the right.
    Right,
}

/// One line of a panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// (x, y) points, drawn in order; non-finite points are skipped.
    pub points: Vec<(f64, f64)>,
    /// SVG colour (e.g. `#1f77b4`).
    pub color: String,
    /// The y axis it uses.
    pub axis: Axis,
    /// Draw a marker at each point.
    pub markers: bool,
    /// Draw the line dashed.
    pub dashed: bool,
}

impl Series {
    /// A solid series with markers on the left axis.
    pub fn new(
        label: impl Into<String>,
        points: Vec<(f64, f64)>,
        color: impl Into<String>,
    ) -> Self {
        Series {
            label: label.into(),
            points,
            color: color.into(),
            axis: Axis::Left,
            markers: true,
            dashed: false,
        }
    }
    /// The same series on the right axis.
    pub fn right(mut self) -> Self {
        self.axis = Axis::Right;
        self
    }
    /// The same series dashed.
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
}

/// One panel: a plot area with its own y axes, sharing the figure's x axis.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Title above the panel.
    pub title: Option<String>,
    /// Left axis label, with units.
    pub y_label: String,
    /// Right axis label (only with series on the right axis).
    pub y2_label: Option<String>,
    /// The lines.
    pub series: Vec<Series>,
    /// Draw a horizontal line at y = 0 (left axis) when it is in range.
    pub zero_line: bool,
    /// Legend in the top-left corner instead of the top-right.
    pub legend_left: bool,
}

/// A figure of stacked panels.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Title above the first panel.
    pub title: String,
    /// x axis label, with units.
    pub x_label: String,
    /// Panels, top to bottom.
    pub panels: Vec<Panel>,
    /// Width in SVG user units (pixels).
    pub width: f64,
    /// Height of each panel in SVG user units.
    pub panel_height: f64,
    /// Reverse the x axis (for example degree decreasing left to right).
    pub x_reversed: bool,
}

/// Ticks at 1, 2, 5 × 10^k covering [lo, hi] with about `n` intervals.
pub fn nice_ticks(lo: f64, hi: f64, n: usize) -> (f64, f64, Vec<f64>) {
    let (lo, hi) = if (hi - lo).abs() < 1e-300 {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.05 };
        (lo - d, hi + d)
    } else {
        (lo, hi)
    };
    let raw = (hi - lo) / n.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|f| f * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let a = (lo / step).floor() * step;
    let b = (hi / step).ceil() * step;
    let mut t = Vec::new();
    let mut x = a;
    while x <= b + step * 1e-9 {
        t.push(if x.abs() < step * 1e-9 { 0.0 } else { x });
        x += step;
    }
    (a, b, t)
}

fn fmt_tick(v: f64, step: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.1e}");
    }
    let dec = (-(step.log10().floor())).max(0.0) as usize;
    format!("{v:.dec$}")
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn range(series: &[&Series]) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for s in series {
        for &(_, y) in &s.points {
            if y.is_finite() {
                lo = lo.min(y);
                hi = hi.max(y);
            }
        }
    }
    (lo <= hi).then_some((lo, hi))
}

impl Figure {
    /// The figure as a self-contained SVG document.
    pub fn to_svg(&self) -> String {
        let (ml, mr, mt, mb) = (80.0, 80.0, 72.0, 56.0);
        let gap = 48.0;
        let np = self.panels.len().max(1) as f64;
        let height = mt + mb + np * self.panel_height + (np - 1.0) * gap;
        let w = self.width;
        let pw = w - ml - mr;
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{height}" viewBox="0 0 {w} {height}" font-family="Helvetica, Arial, sans-serif" font-size="13">"#
        );
        let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
        let _ = writeln!(
            s,
            r#"<text x="{}" y="26" text-anchor="middle" font-size="16" font-weight="bold">{}</text>"#,
            w / 2.0,
            esc(&self.title)
        );
        // shared x range
        let mut xlo = f64::INFINITY;
        let mut xhi = f64::NEG_INFINITY;
        for p in &self.panels {
            for se in &p.series {
                for &(x, _) in &se.points {
                    xlo = xlo.min(x);
                    xhi = xhi.max(x);
                }
            }
        }
        if xlo > xhi {
            xlo = 0.0;
            xhi = 1.0;
        }
        let (xa, xb, xt) = nice_ticks(xlo, xhi, 10);
        let xstep = if xt.len() > 1 { xt[1] - xt[0] } else { 1.0 };
        let xmap = |x: f64| {
            let f = (x - xa) / (xb - xa);
            ml + pw * if self.x_reversed { 1.0 - f } else { f }
        };
        for (pi, p) in self.panels.iter().enumerate() {
            let top = mt + pi as f64 * (self.panel_height + gap);
            let bot = top + self.panel_height;
            let left: Vec<&Series> = p.series.iter().filter(|x| x.axis == Axis::Left).collect();
            let right: Vec<&Series> = p.series.iter().filter(|x| x.axis == Axis::Right).collect();
            let _ = writeln!(
                s,
                r##"<rect x="{ml}" y="{top}" width="{pw}" height="{}" fill="none" stroke="#333"/>"##,
                self.panel_height
            );
            if let Some(t) = &p.title {
                let _ = writeln!(
                    s,
                    r#"<text x="{}" y="{}" text-anchor="middle" font-weight="bold">{}</text>"#,
                    ml + pw / 2.0,
                    top - 8.0,
                    esc(t)
                );
            }
            // x ticks
            for &t in &xt {
                let x = xmap(t);
                let _ = writeln!(
                    s,
                    r##"<line x1="{x}" y1="{top}" x2="{x}" y2="{bot}" stroke="#ddd"/><line x1="{x}" y1="{bot}" x2="{x}" y2="{}" stroke="#333"/>"##,
                    bot + 5.0
                );
                if pi + 1 == self.panels.len() {
                    let _ = writeln!(
                        s,
                        r#"<text x="{x}" y="{}" text-anchor="middle">{}</text>"#,
                        bot + 20.0,
                        fmt_tick(t, xstep)
                    );
                }
            }
            let draw_axis = |series: &[&Series], right_side: bool, label: &str, s: &mut String| {
                let (lo, hi) = range(series)?;
                let (ya, yb, yt) = nice_ticks(lo, hi, 6);
                let ystep = if yt.len() > 1 { yt[1] - yt[0] } else { 1.0 };
                let ymap = move |y: f64| bot - (y - ya) / (yb - ya) * (bot - top);
                let ax = if right_side { ml + pw } else { ml };
                let dir = if right_side { 1.0 } else { -1.0 };
                for &t in &yt {
                    let y = ymap(t);
                    if !right_side {
                        let _ = writeln!(
                            s,
                            r##"<line x1="{ml}" y1="{y}" x2="{}" y2="{y}" stroke="#eee"/>"##,
                            ml + pw
                        );
                    }
                    let _ = writeln!(
                        s,
                        r##"<line x1="{ax}" y1="{y}" x2="{}" y2="{y}" stroke="#333"/><text x="{}" y="{}" text-anchor="{}">{}</text>"##,
                        ax + 5.0 * dir,
                        ax + 8.0 * dir,
                        y + 4.0,
                        if right_side { "start" } else { "end" },
                        fmt_tick(t, ystep)
                    );
                }
                let lx = if right_side { w - 14.0 } else { 18.0 };
                let ly = (top + bot) / 2.0;
                let _ = writeln!(
                    s,
                    r#"<text x="{lx}" y="{ly}" text-anchor="middle" transform="rotate({} {lx} {ly})">{}</text>"#,
                    if right_side { 90 } else { -90 },
                    esc(label)
                );
                Some(ymap)
            };
            let lmap = draw_axis(&left, false, &p.y_label, &mut s);
            let rmap = draw_axis(&right, true, p.y2_label.as_deref().unwrap_or(""), &mut s);
            if p.zero_line
                && let Some(m) = &lmap
            {
                let y0 = m(0.0);
                if y0 > top && y0 < bot {
                    let _ = writeln!(
                        s,
                        r##"<line x1="{ml}" y1="{y0}" x2="{}" y2="{y0}" stroke="#888" stroke-dasharray="2,3"/>"##,
                        ml + pw
                    );
                }
            }
            for se in &p.series {
                let map = match se.axis {
                    Axis::Left => lmap.as_ref(),
                    Axis::Right => rmap.as_ref(),
                };
                let Some(map) = map else { continue };
                let pts: Vec<String> = se
                    .points
                    .iter()
                    .filter(|(_, y)| y.is_finite())
                    .map(|&(x, y)| format!("{:.2},{:.2}", xmap(x), map(y)))
                    .collect();
                let dash = if se.dashed {
                    r#" stroke-dasharray="6,4""#
                } else {
                    ""
                };
                let _ = writeln!(
                    s,
                    r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="2"{dash}/>"#,
                    pts.join(" "),
                    se.color
                );
                if se.markers {
                    for &(x, y) in se.points.iter().filter(|(_, y)| y.is_finite()) {
                        let _ = writeln!(
                            s,
                            r#"<circle cx="{:.2}" cy="{:.2}" r="2.8" fill="{}"/>"#,
                            xmap(x),
                            map(y),
                            se.color
                        );
                    }
                }
            }
            // legend (top-right inside the panel)
            let lw = 10.0
                + 8.0
                    * p.series
                        .iter()
                        .map(|x| x.label.chars().count())
                        .max()
                        .unwrap_or(0) as f64
                + 34.0;
            let lx = if p.legend_left {
                ml + 8.0
            } else {
                ml + pw - lw - 8.0
            };
            let ly = top + 8.0;
            let _ = writeln!(
                s,
                r##"<rect x="{lx}" y="{ly}" width="{lw}" height="{}" fill="white" fill-opacity="0.85" stroke="#aaa"/>"##,
                8.0 + 18.0 * p.series.len() as f64
            );
            for (k, se) in p.series.iter().enumerate() {
                let y = ly + 16.0 + 18.0 * k as f64;
                let dash = if se.dashed {
                    r#" stroke-dasharray="6,4""#
                } else {
                    ""
                };
                let _ = writeln!(
                    s,
                    r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="{}" stroke-width="2"{dash}/><text x="{}" y="{}">{}</text>"#,
                    lx + 8.0,
                    y - 4.0,
                    lx + 32.0,
                    y - 4.0,
                    se.color,
                    lx + 38.0,
                    y,
                    esc(&se.label)
                );
            }
        }
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
            ml + pw / 2.0,
            height - 14.0,
            esc(&self.x_label)
        );
        s.push_str("</svg>\n");
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_nice_and_cover() {
        let (a, b, t) = nice_ticks(0.13, 9.7, 5);
        assert!(a <= 0.13 && b >= 9.7);
        assert_eq!(t[0], 0.0);
        assert!(t.len() >= 4 && t.len() <= 12);
    }

    #[test]
    fn svg_has_axes_labels_and_legend() {
        let f = Figure {
            title: "T".into(),
            x_label: "degree K".into(),
            panels: vec![Panel {
                title: None,
                y_label: "V (mm³)".into(),
                y2_label: Some("A".into()),
                series: vec![
                    Series::new("V_K", vec![(0.0, 1.0), (1.0, 2.0)], "#1f77b4"),
                    Series::new("A_K", vec![(0.0, 3.0), (1.0, 1.0)], "#d62728").right(),
                ],
                zero_line: false,
                legend_left: false,
            }],
            width: 600.0,
            panel_height: 200.0,
            x_reversed: false,
        };
        let s = f.to_svg();
        assert!(s.starts_with("<svg") && s.ends_with("</svg>\n"));
        assert!(s.contains("degree K") && s.contains("V (mm³)") && s.contains("A_K"));
    }
}
