//! Real scans from ../shared/data/scans (see its README for which are star-shaped).

mod common;
use common::scan;
use shtool::api::fit_file as fit_path;
use shtool::fit::{FitError, FitMethod, FitOptions};

/// Star-shaped scans (README), fitted with --largest-component at N = 20.
const STAR: &[&str] = &[
    "stones-eesd/Stone.stl",
    "stones-eesd/S01.stl",
    "stones-eesd/S02.stl",
    "stones-eesd/S03.stl",
    "stones-eesd/S05.stl",
    "stones-eesd/stone_2.stl",
    "stones-eesd/stone_3.stl",
    "stones-eesd/stone_4.stl",
    "stones-eesd/stone_5.stl",
    "stones-eesd/stone_7.stl",
    "stones-eesd/stone_8.stl",
    "stones-eesd/stone_9.stl",
    "stones-eesd/stone_10.stl",
    "stones-ibois/073ac15d-8ad2-4758-9c8c-5f8339b97edb_Mesh.ply",
    "stones-ibois/low_res_AAA.ply",
    "stones-ibois/low_res_E22.ply",
    "stones-ibois/low_res_E34.ply",
    "stones-ibois/remeshed_high_res_A0.ply",
    "stones-ibois/stone_0.ply",
    "sand-grain/sand.stl",
    "sand-grain/sand_middle.stl",
    "sand-grain/sand_finer.stl",
];

fn opts(largest: bool, strict: bool) -> FitOptions {
    FitOptions {
        degree: 20,
        largest_component: largest,
        strict,
        ..Default::default()
    }
}

#[test]
fn star_shaped_scans_fit_at_degree_20_with_volume_within_one_percent() {
    for rel in STAR {
        let p = scan(rel);
        let f = fit_path(&p, &opts(true, true)).unwrap_or_else(|e| panic!("{rel}: {e}"));
        let facts = f.meta.mesh.as_ref().unwrap();
        let star = f.meta.star.unwrap();
        let dv = (f.meta.volume_sh - facts.volume) / facts.volume;
        eprintln!(
            "{rel}: watertight {} multi {:.4} nohit {:.4} rms {:.3e} dV/V {dv:.2e}",
            facts.topology.watertight,
            star.multi_crossing_fraction,
            star.no_hit_fraction,
            f.meta.residuals.rms
        );
        assert!(star.multi_crossing_fraction <= 0.01, "{rel}");
        assert!(f.meta.residuals.rms.is_finite());
        if facts.topology.watertight {
            assert!(dv.abs() < 0.01, "{rel}: volume off by {dv}");
        }
    }
}

#[test]
fn report_table_has_every_degree() {
    let p = scan("stones-eesd/Stone.stl");
    let o = FitOptions {
        report_degrees: vec![5, 10, 20],
        ..opts(false, false)
    };
    let f = fit_path(&p, &o).unwrap();
    let r = f.report.unwrap();
    assert_eq!(r.rows.len(), 3);
    // error falls with degree
    assert!(r.rows[0].rms_radial > r.rows[2].rms_radial);
    let s = r.rows[2].symmetric_mean_distance.unwrap();
    assert!(s > 0.0 && s < 0.01 * r.equivalent_radius, "{s}");
    assert!(r.rows[2].volume_rel_error.unwrap().abs() < 1e-3);
}

#[test]
fn non_star_shaped_and_broken_scans_warn_or_fail_under_strict() {
    let cases = [
        ("stones-eesd/S04.stl", true),
        ("stones-eesd/stone_1.stl", true),
        ("device-compare/scanner.stl", true),
        ("device-compare/iphone_lidar.stl", false),
        ("device-compare/iphone_truedepth.stl", false),
    ];
    for (rel, many_bodies) in cases {
        let p = scan(rel);
        let f = fit_path(&p, &opts(false, false)).unwrap();
        assert!(
            f.meta
                .warnings
                .iter()
                .any(|w| w.contains("not star-shaped")),
            "{rel}: {:?}",
            f.meta.warnings
        );
        match fit_path(&p, &opts(false, true)) {
            Err(FitError::NotStarShaped { what, advice }) => {
                eprintln!("{rel}: {what} / {advice}");
                assert_eq!(advice.contains("--largest-component"), many_bodies, "{rel}");
            }
            other => panic!("{rel}: expected NotStarShaped, got {other:?}"),
        }
    }
    // S04 stays non-star-shaped as its largest body
    let p = scan("stones-eesd/S04.stl");
    assert!(matches!(
        fit_path(&p, &opts(true, true)),
        Err(FitError::NotStarShaped { .. })
    ));
}

#[test]
fn point_clouds_fit_by_least_squares() {
    for rel in [
        "stones-eesd/stone_6_pointcloud.ply",
        "stones-eesd/stone_11_pointcloud.ply",
    ] {
        let p = scan(rel);
        let o = FitOptions {
            degree: 12,
            select_degrees: Some(vec![4, 8, 12]),
            ..Default::default()
        };
        let f = fit_path(&p, &o).unwrap();
        assert_eq!(f.meta.method, FitMethod::Lsq);
        let r = f.meta.residuals;
        eprintln!(
            "{rel}: degree {} rms {:.3e} max {:.3e}",
            f.meta.degree, r.rms, r.max
        );
        assert!(r.rms.is_finite() && r.rms > 0.0);
        let eq = (3.0 * f.meta.volume_sh / (4.0 * std::f64::consts::PI)).cbrt();
        assert!(r.rms < 0.2 * eq, "{rel}: rms {} vs radius {eq}", r.rms);
        // Huber IRLS: the typical (median) residual improves
        let rb = FitOptions {
            degree: 8,
            robust_iters: 3,
            ..Default::default()
        };
        let plain = FitOptions {
            degree: 8,
            ..Default::default()
        };
        let (a, b) = (
            fit_path(&p, &plain).unwrap().meta.residuals,
            fit_path(&p, &rb).unwrap().meta.residuals,
        );
        eprintln!(
            "{rel}: median |e| plain {:.3e}, robust {:.3e}",
            a.median_abs, b.median_abs
        );
        assert!(b.median_abs < a.median_abs);
        // a point cloud has no faces: the quadrature (mesh) path refuses it
        let q = FitOptions {
            method: Some(FitMethod::Quadrature),
            ..Default::default()
        };
        let e = fit_path(&p, &q).unwrap_err();
        assert!(e.to_string().contains("no faces"), "{e}");
    }
}

#[test]
fn partial_point_cloud_warns_and_fails_under_strict() {
    let p = scan("stones-ibois/A46_point_cloud.ply");
    let o = FitOptions {
        degree: 4,
        ..Default::default()
    };
    let f = fit_path(&p, &o).unwrap();
    let cov = f.meta.coverage.unwrap();
    eprintln!("A46: {cov:?}");
    assert!(cov.empty_fraction > 0.4);
    assert!(f.meta.warnings.iter().any(|w| w.contains("partial scan")));
    let s = FitOptions { strict: true, ..o };
    assert!(matches!(
        fit_path(&p, &s),
        Err(FitError::PartialScan { .. })
    ));
    // the closed stones' clouds are not called partial
    for rel in [
        "stones-eesd/stone_6_pointcloud.ply",
        "stones-eesd/stone_11_pointcloud.ply",
    ] {
        let p = scan(rel);
        let f = fit_path(&p, &s).unwrap();
        assert!(f.meta.coverage.unwrap().empty_fraction < 0.05, "{rel}");
    }
}

#[test]
fn alignment_is_recorded_and_pose_independent() {
    let p = scan("stones-eesd/Stone.stl");
    let o = FitOptions {
        align: true,
        ..opts(false, false)
    };
    let f = fit_path(&p, &o).unwrap();
    let a = f.meta.alignment.clone().unwrap();
    let r = a.matrix();
    assert!((r.determinant() - 1.0).abs() < 1e-12);
    assert!(a.moments[0] <= a.moments[1] && a.moments[1] <= a.moments[2]);
    // rotate the mesh, fit again aligned: same coefficients
    let shtool::io::mesh::Loaded::Mesh(mut m) = shtool::io::mesh::read(&p).unwrap() else {
        panic!()
    };
    let rot = nalgebra::Rotation3::from_euler_angles(0.3, -1.1, 2.0);
    for v in &mut m.vertices {
        *v = rot * *v;
    }
    let g = shtool::fit::fit_loaded(shtool::io::mesh::Loaded::Mesh(m), "rotated", &o).unwrap();
    let d = f
        .coeffs
        .a_slice()
        .iter()
        .zip(g.coeffs.a_slice())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    let scale = f.coeffs.a(0, 0);
    eprintln!("pose independence: max |Δa| = {d:.3e} (a00 = {scale:.3})");
    assert!(d < 2e-3 * scale, "{d}");
}
