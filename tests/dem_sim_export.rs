//! `shtool export lammps` on the two-particle example: the written files are parsed back and
//! compared with the scene read independently (the original anm files from ../shared/data,
//! truncated and scaled as the scene says): r at random world directions (shape and pose
//! together), masses (density × volume), SH-origin positions; a second export into the same
//! folder is refused with exit 5.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use shtool::io::{CoeffFile, ReadOptions};
use shtool::math::eval::PointEvaluator;
use std::f64::consts::FRAC_1_SQRT_2;
use std::path::{Path, PathBuf};
use std::process::Command;

fn data(name: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/sh/nist/ma165")
        .join(name);
    assert!(
        p.exists(),
        "missing test data {} (the shared data folder beside the repository)",
        p.display()
    );
    p
}

fn quat(w: f64, x: f64, y: f64, z: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
}

#[test]
fn lammps_export_reads_back() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/dem/two-particles.toml");
    let out = std::env::temp_dir().join(format!("shtool-lammps-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = || {
        Command::new(env!("CARGO_BIN_EXE_shtool"))
            .args(["export", "lammps", scene.to_str().unwrap(), "-o"])
            .arg(&out)
            .output()
            .unwrap()
    };
    let o = run();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // the scene, independently: files, degree 20, size_scale 1e-4, SH-origin poses
    let truth = [
        (
            "ma165-anm-00001.dat",
            [-0.0018, 0.0, 0.0],
            quat(1.0, 0.0, 0.0, 0.0),
        ),
        (
            "ma165-anm-00002.dat",
            [0.0018, 0.0, 0.0001],
            quat(FRAC_1_SQRT_2, 0.0, FRAC_1_SQRT_2, 0.0),
        ),
    ];
    let density = 2650.0;
    let text = std::fs::read_to_string(out.join("data.shdem")).unwrap();
    let atoms: Vec<Vec<f64>> = text
        .split("Atoms # shdem")
        .nth(1)
        .expect("an Atoms # shdem section")
        .split("Velocities")
        .next()
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(atoms.len(), 2);
    let script = std::fs::read_to_string(out.join("in.shdem")).unwrap();
    assert!(script.contains("atom_style shdem 20 30 shape-001.anm shape-002.anm"));
    assert!(script.contains("pair_style shdem") && script.contains("fix 1 all nve/sh"));
    let mut worst_r: f64 = 0.0;
    for (k, (file, pos, q)) in truth.iter().enumerate() {
        let a = &atoms[k];
        assert_eq!(a.len(), 11, "columns id type shtype density quat x");
        assert_eq!(
            (a[0], a[1], a[2]),
            ((k + 1) as f64, (k + 1) as f64, (k + 1) as f64)
        );
        assert_eq!(a[3], density);
        for i in 0..3 {
            assert!((a[8 + i] - pos[i]).abs() <= 1e-15, "position {a:?}");
        }
        let ql = quat(a[4], a[5], a[6], a[7]);
        assert!((ql.quaternion().norm() - 1.0).abs() < 1e-14);
        let orig = CoeffFile::read(&data(file), ReadOptions::default())
            .unwrap()
            .coeffs
            .truncated(20)
            .unwrap()
            .scaled(1e-4);
        let exported = CoeffFile::read(
            &out.join(format!("shape-{:03}.anm", k + 1)),
            ReadOptions::default(),
        )
        .unwrap()
        .coeffs;
        assert_eq!(exported.degree(), 20);
        // mass: the package multiplies the density by the shape's volume
        let (m0, m1) = (
            density * shtool::shape::volume(&orig),
            density * shtool::shape::volume(&exported),
        );
        assert!((m1 - m0).abs() <= 1e-9 * m0, "mass {m1} vs {m0}");
        // r about the SH origin along world directions: exported shape under its quaternion
        // against the original under the scene's
        let (eo, ee) = (PointEvaluator::new(&orig), PointEvaluator::new(&exported));
        let mean = orig.a(0, 0) * 0.5 / std::f64::consts::PI.sqrt();
        for i in 0..300 {
            let t = (i as f64 + 0.5) / 300.0;
            let z = 1.0 - 2.0 * t;
            let ph = i as f64 * 2.399963229728653;
            let s = (1.0 - z * z).sqrt();
            let w = Vector3::new(s * ph.cos(), s * ph.sin(), z);
            let u0 = q.inverse() * w;
            let u1 = ql.inverse() * w;
            let r0 = eo.eval_dir([u0.x, u0.y, u0.z]);
            let r1 = ee.eval_dir([u1.x, u1.y, u1.z]);
            worst_r = worst_r.max((r1 - r0).abs() / mean);
        }
    }
    eprintln!("lammps export: worst |Δr|/r̄ over 600 world directions {worst_r:.2e}");
    assert!(worst_r < 1e-9, "shapes or orientations differ: {worst_r}");
    // a second export into the same folder is refused
    let o = run();
    assert_eq!(
        o.status.code(),
        Some(5),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let _ = std::fs::remove_dir_all(&out);
}
