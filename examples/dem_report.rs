//! Figures and numbers of a `shtool simulate` output folder (docs/simulation.md):
//!
//! `cargo run --release --example dem_report -- settle OUT_DIR... FIG.svg BOX_X BOX_Y`
//!   kinetic energy against time (log scale) of one or more consecutive series.csv files, the
//!   worst relative change of `total`, NaN and out-of-box checks of the last final.csv, and
//!   the packing fraction below 80 % of the bed height (the highest SH origin).
//! `cargo run --release --example dem_report -- drum OUT_DIR FIG.svg`
//!   particle mass against time beside the least-squares fit of Eq. 13, M = M_0 e^{−k t}
//!   (fitted to ln M from the first mass loss on), with k and the rms relative residual.

use shtool::plot::{Figure, Panel, Series};

fn rows(dir: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(format!("{dir}/series.csv"))
        .unwrap_or_else(|e| panic!("{dir}/series.csv: {e}"));
    let mut lines = text.lines();
    let head: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|s| s.to_string())
        .collect();
    let r = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (head, r)
}

fn col(head: &[String], name: &str) -> usize {
    head.iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

fn figure(title: &str, panel: Panel) -> Figure {
    Figure {
        title: title.into(),
        x_label: "time (s)".into(),
        panels: vec![panel],
        width: 720.0,
        panel_height: 320.0,
        x_reversed: false,
    }
}

fn settle(dirs: &[String], fig: &str, bx: f64, by: f64) {
    let mut all: Vec<Vec<f64>> = vec![];
    let mut head = vec![];
    for d in dirs {
        let (h, r) = rows(d);
        head = h;
        for row in r {
            if all.last().is_none_or(|l| row[0] > l[0]) {
                all.push(row);
            }
        }
    }
    let (t, kt, kr, tot) = (
        col(&head, "time"),
        col(&head, "kinetic_translational"),
        col(&head, "kinetic_rotational"),
        col(&head, "total"),
    );
    let nan = all.iter().any(|r| r.iter().any(|v| !v.is_finite()));
    let t0 = all[0][tot];
    let worst = all
        .iter()
        .map(|r| ((r[tot] - t0) / t0).abs())
        .fold(0.0, f64::max);
    let ke: Vec<(f64, f64)> = all
        .iter()
        .map(|r| (r[t], (r[kt] + r[kr]).max(1e-300).log10()))
        .collect();
    let diss = col(&head, "dissipated");
    let last = all.last().unwrap();
    println!(
        "rows {} steps {}..{} t {:.4}..{:.4} s; NaN in series: {nan}; worst |total - total0|/total0 = {worst:.3e}; dissipated {:.4e} J of total {:.4e} J; last KE {:.3e} J (max KE {:.3e} J); outside {}",
        all.len(),
        all[0][0],
        last[0],
        all[0][t],
        last[t],
        last[diss],
        t0,
        last[kt] + last[kr],
        all.iter().map(|r| r[kt] + r[kr]).fold(0.0, f64::max),
        last[col(&head, "outside")]
    );
    let fin =
        std::fs::read_to_string(format!("{}/final.csv", dirs.last().unwrap())).expect("final.csv");
    let mut pts = vec![];
    for l in fin.lines().skip(1) {
        let v: Vec<f64> = l
            .split(',')
            .map(|x| x.parse::<f64>().unwrap_or(f64::NAN))
            .collect();
        pts.push((v[1], v[2], v[3], v[15], v.iter().all(|x| x.is_finite())));
    }
    let finite = pts.iter().all(|p| p.4);
    let out = pts
        .iter()
        .filter(|p| p.0 < 0.0 || p.0 > bx || p.1 < 0.0 || p.1 > by || p.2 < 0.0)
        .count();
    let hmax = pts.iter().map(|p| p.2).fold(0.0, f64::max);
    let h = 0.8 * hmax;
    let vol: f64 = pts.iter().filter(|p| p.2 < h).map(|p| p.3).sum();
    println!(
        "final.csv: {} particles, all finite: {finite}, SH origins outside the box: {out}, highest SH origin {hmax:.4e} m, packing fraction below H = 0.8 x that ({h:.4e} m): {:.4}",
        pts.len(),
        vol / (bx * by * h)
    );
    let f = figure(
        "1000 MA165 grains settling in a box: kinetic energy",
        Panel {
            title: Some("translational + rotational kinetic energy".into()),
            y_label: "log10 kinetic energy (J)".into(),
            y2_label: None,
            series: vec![Series::new("kinetic energy", ke, "#1f77b4")],
            zero_line: false,
            legend_left: false,
        },
    );
    std::fs::write(fig, f.to_svg()).unwrap();
}

/// `from`: fit Eq. 13 from this time on instead of from the first loss.
fn drum(dir: &str, fig: &str, from: Option<f64>) {
    let (head, all) = rows(dir);
    let (t, pv, fv) = (
        col(&head, "time"),
        col(&head, "particle_volume"),
        col(&head, "fines_volume"),
    );
    let v0 = all[0][pv];
    let mono = all.windows(2).all(|w| w[1][pv] <= w[0][pv]);
    let worst = all
        .iter()
        .map(|r| ((v0 - r[pv]) - r[fv]).abs() / v0)
        .fold(0.0, f64::max);
    // Eq. 13 on ln M from the first loss on (mass ∝ volume, one density)
    let first_loss = all.iter().position(|r| r[pv] < v0).unwrap_or(0);
    let start = match from {
        Some(t0) => all.iter().position(|r| r[t] >= t0).unwrap_or(first_loss) + 1,
        None => first_loss,
    };
    let pts: Vec<(f64, f64)> = all[start.saturating_sub(1)..]
        .iter()
        .map(|r| (r[t], (r[pv] / v0).ln()))
        .collect();
    let n = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (mx, my) = (sx / n, sy / n);
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let slope = sxy / sxx;
    let icpt = my - slope * mx;
    let rms = (pts
        .iter()
        .map(|p| ((icpt + slope * p.0).exp() / p.1.exp() - 1.0).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    println!(
        "drum: rows {}, V0 {v0:.6e}, final V {:.6e} ({:.3} % lost), monotone: {mono}, worst |lost - fines|/V0 = {worst:.2e}; Eq. 13 fit from t = {:.4} s: k = {:.4} 1/s, M0_fit/M0 = {:.5}, rms relative residual {rms:.2e}",
        all.len(),
        all.last().unwrap()[pv],
        100.0 * (1.0 - all.last().unwrap()[pv] / v0),
        pts[0].0,
        -slope,
        icpt.exp()
    );
    let m: Vec<(f64, f64)> = all.iter().map(|r| (r[t], r[pv] / v0)).collect();
    let fit: Vec<(f64, f64)> = all[start.saturating_sub(1)..]
        .iter()
        .map(|r| (r[t], (icpt + slope * r[t]).exp()))
        .collect();
    let f = figure(
        "Rotating drum with abrasion: particle mass against time",
        Panel {
            title: Some(format!(
                "M/M_0 (simulation) and Eq. 13 fit M = M_0' e^(-k t), k = {:.3} 1/s",
                -slope
            )),
            y_label: "M / M_0".into(),
            y2_label: None,
            series: vec![
                Series::new("simulation", m, "#1f77b4"),
                Series::new("Eq. 13 fit", fit, "#d62728").dashed(),
            ],
            zero_line: false,
            legend_left: false,
        },
    );
    std::fs::write(fig, f.to_svg()).unwrap();
}

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    match a.first().map(|s| s.as_str()) {
        Some("settle") if a.len() >= 5 => {
            let k = a.len();
            let bx: f64 = a[k - 2].parse().unwrap();
            let by: f64 = a[k - 1].parse().unwrap();
            settle(&a[1..k - 3], &a[k - 3], bx, by);
        }
        Some("drum") if a.len() == 3 => drum(&a[1], &a[2], None),
        Some("drum") if a.len() == 5 && a[3] == "--from" => drum(
            &a[1],
            &a[2],
            Some(a[4].parse().expect("--from T: a time in s")),
        ),
        _ => {
            eprintln!(
                "usage: dem_report settle OUT_DIR... FIG.svg BOX_X BOX_Y | dem_report drum OUT_DIR FIG.svg [--from T]"
            );
            std::process::exit(2);
        }
    }
}
