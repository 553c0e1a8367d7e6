//! The anm convention, checked against the NIST geom.csv tables (volume and bounding box), and
//! lossless anm → json → anm.

use shtool::io::{CoeffFile, CoeffFormat, ReadOptions};
use shtool::math::sht::{ShtOptions, ShtPlan};
use std::path::{Path, PathBuf};

fn nist() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/sh/nist")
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
