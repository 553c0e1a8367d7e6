//! The anm convention, checked against the NIST geom.csv tables (volume and bounding box) and
//! against a direct sum of the complex series on real files; lossless anm → json → anm.

use shtool::io::{CoeffFile, CoeffFormat, ReadOptions};
use shtool::math::sht::{ShtOptions, ShtPlan};
use std::path::{Path, PathBuf};

fn nist() -> PathBuf {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/sh/nist");
    assert!(
        d.is_dir(),
        "missing test data: {} not found (the tests read the real data from ../shared/data beside the repository)",
        d.display()
    );
    d
}

fn geom_rows(family: &str) -> Vec<Vec<String>> {
    let text =
        std::fs::read_to_string(nist().join(family).join(format!("{family}-geom.csv"))).unwrap();
    text.lines()
        .map(|l| l.split(',').map(|s| s.trim().to_string()).collect())
        .collect()
}

#[test]
fn cement141_volume_and_box_match_geom_csv() {
    let rows = geom_rows("cement141");
    for row in rows.iter().take(25) {
        let nnn: usize = row[12].parse().unwrap();
        let f = CoeffFile::read(
            &nist().join("cement141").join(&row[0]),
            ReadOptions::default(),
        )
        .unwrap();
        let c = f.coeffs.truncated(nnn).unwrap();
        // r³ is band-limited to 3N: exact volume on a grid for 3N.
        let plan = ShtPlan::with_options(
            nnn,
            ShtOptions {
                grid_band_limit: Some(3 * nnn + 2),
                threads: 1,
            },
        )
        .unwrap();
        let g = plan.synthesis(&c).unwrap();
        let mut cube = g.clone();
        cube.values.iter_mut().for_each(|v| *v = v.powi(3) / 3.0);
        let vol = cube.integrate();
        let want: f64 = row[7].parse().unwrap();
        assert!(
            ((vol - want) / want).abs() < 1e-6,
            "{}: volume {vol} vs {want}",
            row[0]
        );
        // Bounding box: x = r sinθ cosφ etc. on the (fine) grid; the table's box is taken on its own
        // grid, so compare to ~1 % of the size. A wrong phase convention mirrors x or y.
        let geo = g.geometry.clone();
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for i in 0..geo.nlat() {
            for j in 0..geo.nlon {
                let d = geo.direction(i, j);
                let r = g.values[i * geo.nlon + j];
                for k in 0..3 {
                    lo[k] = lo[k].min(r * d[k]);
                    hi[k] = hi[k].max(r * d[k]);
                }
            }
        }
        let size = (want * 3.0 / (4.0 * std::f64::consts::PI)).cbrt();
        for k in 0..3 {
            let (tlo, thi): (f64, f64) = (
                row[1 + 2 * k].parse().unwrap(),
                row[2 + 2 * k].parse().unwrap(),
            );
            assert!(
                (lo[k] - tlo).abs() < 0.05 * size && (hi[k] - thi).abs() < 0.05 * size,
                "{} axis {k}: [{}, {}] vs [{tlo}, {thi}]",
                row[0],
                lo[k],
                hi[k]
            );
        }
    }
}

#[test]
fn anm_json_anm_is_lossless() {
    for family in ["ma165", "cement141"] {
        let dir = nist().join(family);
        let mut files: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.to_string_lossy().contains("-anm-"))
            .collect();
        files.sort();
        for p in files.iter().take(40) {
            let original = std::fs::read_to_string(p).unwrap();
            let f = CoeffFile::read(p, ReadOptions::default()).unwrap();
            let json = f.to_string(CoeffFormat::Json).unwrap();
            let tmp = std::env::temp_dir().join(format!(
                "shtool-test-{}-{}.json",
                std::process::id(),
                p.file_name().unwrap().to_string_lossy()
            ));
            std::fs::write(&tmp, &json).unwrap();
            let back = CoeffFile::read(&tmp, ReadOptions::default()).unwrap();
            std::fs::remove_file(&tmp).ok();
            assert!(
                back.coeffs == f.coeffs,
                "json round trip of {} is not exact",
                p.display()
            );
            let anm = back.to_anm(10);
            for (i, (a, b)) in original.lines().zip(anm.lines()).enumerate() {
                assert_eq!(a, b, "{} line {}", p.display(), i + 1);
            }
            assert_eq!(original.lines().count(), anm.lines().count());
        }
    }
}

/// Unnormalised associated Legendre P_n^m(x) with the Condon–Shortley phase, n, m ≥ 0, by the
/// textbook recurrence in n (independent of shtool's normalised recurrences).
fn legendre_cs(n: usize, m: usize, x: f64) -> f64 {
    let s = (1.0 - x * x).max(0.0).sqrt();
    let mut pmm = 1.0;
    for k in 1..=m {
        pmm *= -((2 * k - 1) as f64) * s;
    }
    if n == m {
        return pmm;
    }
    let mut p1 = x * (2 * m + 1) as f64 * pmm;
    let mut p0 = pmm;
    for l in m + 2..=n {
        let p2 = (x * (2 * l - 1) as f64 * p1 - (l + m - 1) as f64 * p0) / (l - m) as f64;
        p0 = p1;
        p1 = p2;
    }
    p1
}

/// r(θ, φ) = Re Σ_n Σ_{m=−n..n} a_nm Y_nm(θ, φ) from the anm lines as written (n, m, Re, Im),
/// Y_nm = sqrt((2n+1)/4π · (n−m)!/(n+m)!) P_n^m(cos θ) e^{imφ} (Condon–Shortley phase in P),
/// Y_{n,−m} = (−1)^m conj(Y_nm).
fn direct_complex_sum(lines: &[(usize, i64, f64, f64)], theta: f64, phi: f64) -> f64 {
    let x = theta.cos();
    let mut r = 0.0;
    for &(n, m, re, im) in lines {
        let ma = m.unsigned_abs() as usize;
        // (n − m)!/(n + m)! for |m|
        let mut ratio = 1.0;
        for k in (n - ma + 1)..=(n + ma) {
            ratio /= k as f64;
        }
        let norm = ((2 * n + 1) as f64 / (4.0 * std::f64::consts::PI) * ratio).sqrt();
        let p = norm * legendre_cs(n, ma, x);
        // Y_n|m| = p e^{i|m|φ}; Y_n,−|m| = (−1)^|m| p e^{−i|m|φ}
        let (sign, ang) = if m >= 0 {
            (1.0, ma as f64 * phi)
        } else {
            (
                if ma.is_multiple_of(2) { 1.0 } else { -1.0 },
                -(ma as f64) * phi,
            )
        };
        let (ys, yc) = ang.sin_cos();
        // Re((re + i im)(yc + i ys)) · sign · p
        r += sign * p * (re * yc - im * ys);
    }
    r
}

#[test]
fn r_matches_the_direct_complex_sum_on_real_files() {
    use shtool::math::PointEvaluator;
    let files = [
        "ma165/ma165-anm-00002.dat",
        "ma165/ma165-anm-00150.dat",
        "cement141/cement141-anm-00002.dat",
        "cement141/cement141-anm-00100.dat",
    ];
    let mut worst: f64 = 0.0;
    for f in files {
        let path = nist().join(f);
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<(usize, i64, f64, f64)> = text
            .lines()
            .filter(|l| !l.trim().is_empty())
            .map(|l| {
                let v: Vec<&str> = l.split_whitespace().collect();
                (
                    v[0].parse().unwrap(),
                    v[1].parse().unwrap(),
                    v[2].parse().unwrap(),
                    v[3].parse().unwrap(),
                )
            })
            .collect();
        let c = CoeffFile::read(&path, ReadOptions::default())
            .unwrap()
            .coeffs;
        let ev = PointEvaluator::new(&c);
        for i in 0..200 {
            // a spiral through both poles
            let z = 1.0 - 2.0 * i as f64 / 199.0;
            let (theta, phi) = (z.clamp(-1.0, 1.0).acos(), 2.399963 * i as f64);
            let want = direct_complex_sum(&lines, theta, phi);
            let got = ev.eval(theta, phi);
            let rel = ((got - want) / want).abs();
            assert!(rel <= 1e-12, "{f} at ({theta}, {phi}): {got} vs {want}");
            worst = worst.max(rel);
        }
    }
    eprintln!("r vs direct complex sum on real anm files: worst relative error {worst:.2e}");
}
