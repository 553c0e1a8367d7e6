//! Round trip: SH particle → `shtool mesh` (PLY) → fit → coefficients and volume.

use shtool::api::fit_file as fit_path;
use shtool::fit::FitOptions;
use shtool::fit::report::sh_mesh;
use shtool::fit::sh::ShCoeffs;
use shtool::io::mesh::write_mesh;

/// A deterministic, star-shaped degree-20 particle (unit sphere plus decaying bumps).
pub fn particle() -> ShCoeffs {
    let mut c = ShCoeffs::sphere(1.0, 20);
    let mut s: u64 = 12345;
    let mut rnd = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    for n in 1..=20usize {
        let amp = 0.25 / (n as f64).powf(1.6);
        for m in -(n as i64)..=(n as i64) {
            c.set(n, m, amp * rnd()).unwrap();
        }
    }
    c
}

fn max_coeff_err(a: &ShCoeffs, b: &ShCoeffs) -> f64 {
    a.a_slice()
        .iter()
        .zip(b.a_slice())
        .chain(a.b_slice().iter().zip(b.b_slice()))
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn mesh_then_fit_recovers_degree_20_particle() {
    let c = particle();
    let v_true = shtool::shape::volume(&c);
    let dir = std::env::temp_dir().join(format!("shtool-rt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut errs = Vec::new();
    for rings in [128usize, 256] {
        let m = sh_mesh(&c, rings);
        let p = dir.join(format!("p{rings}.ply"));
        write_mesh(&p, &m, true).unwrap();
        let o = FitOptions {
            degree: 20,
            centre: Some([0.0; 3]),
            ..Default::default()
        };
        let f = fit_path(&p, &o).unwrap();
        let st = f.meta.star.unwrap();
        assert_eq!((st.multi_crossing_fraction, st.no_hit_fraction), (0.0, 0.0));
        // fitted about the origin (the particle's own centre), not its volume centroid
        let dv = (f.meta.volume_sh - v_true).abs() / v_true;
        let centre = nalgebra::Vector3::from(f.meta.centre).norm();
        let e = max_coeff_err(&f.coeffs, &c);
        eprintln!(
            "rings {rings}: faces {}, volume rel err {dv:.3e}, centre offset {centre:.3e}, max coeff err {e:.3e}",
            m.faces.len()
        );
        errs.push((dv, e, centre));
    }
    std::fs::remove_dir_all(&dir).ok();
    // the error is the chord error of the mesh (∝ h², h = π / rings): halving h divides it by ~4
    assert!(errs[1].0 <= 1e-4, "volume error {}", errs[1].0);
    assert!(errs[1].1 <= 1e-4, "coefficient error {}", errs[1].1);
    assert!(
        errs[0].1 / errs[1].1 > 3.0,
        "error does not fall as h²: {errs:?}"
    );
}

#[test]
fn sh_mesh_is_closed_outward_with_matching_normals_in_every_format() {
    use shtool::io::mesh::{Loaded, read};
    use shtool::mesh::{mass_properties, topology::topology};
    let c = particle();
    let m = sh_mesh(&c, 64);
    let t = topology(&m);
    assert!(t.watertight && t.inconsistent_edges == 0, "{t:?}");
    let v = mass_properties::signed_volume(&m);
    assert!(
        v > 0.0 && (v - shtool::shape::volume(&c)).abs() / v < 5e-3,
        "{v}"
    );
    let n = m.normals.as_ref().unwrap();
    let mut bad = 0;
    for (fi, f) in m.faces.iter().enumerate() {
        let [a, b, cc] = m.tri(fi);
        let fnrm = (b - a).cross(&(cc - a));
        for &i in f {
            if fnrm.dot(&n[i as usize]) <= 0.0 {
                bad += 1;
            }
        }
    }
    assert_eq!(bad, 0, "vertex normals disagree with face orientation");
    let dir = std::env::temp_dir().join(format!("shtool-fmt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for ext in ["ply", "stl", "obj"] {
        let p = dir.join(format!("m.{ext}"));
        write_mesh(&p, &m, false).unwrap();
        // never overwrite silently
        assert!(write_mesh(&p, &m, false).is_err());
        let Loaded::Mesh(r) = read(&p).unwrap() else {
            panic!("{ext}")
        };
        assert_eq!(r.faces.len(), m.faces.len(), "{ext}");
        let (w, _) = shtool::mesh::clean::weld(&r, 1e-9);
        let vr = mass_properties::signed_volume(&w);
        assert!((vr - v).abs() / v < 1e-6, "{ext}: {vr} vs {v}");
        assert!(topology(&w).watertight, "{ext}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn aligned_fit_of_an_ellipsoid_finds_its_axes() {
    use shtool::io::{CoeffFile, ReadOptions};
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/ellipsoid-1-2-5.json");
    let c = CoeffFile::read(&p, ReadOptions::default()).unwrap().coeffs;
    let m = sh_mesh(&c, 48);
    let dir = std::env::temp_dir().join(format!("shtool-ell-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("e.ply");
    write_mesh(&f, &m, true).unwrap();
    let o = FitOptions {
        align: true,
        ..Default::default()
    };
    let out = fit_path(&f, &o).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    let r = out.meta.alignment.unwrap().rotation;
    // semi-axes 1 (x), 2 (y), 5 (z): new x = long axis = input z, new z = short axis = input x
    assert!(r[0][2].abs() > 0.999999, "{r:?}");
    assert!(r[1][1].abs() > 0.999999, "{r:?}");
    assert!(r[2][0].abs() > 0.999999, "{r:?}");
    let det = nalgebra::Matrix3::from_fn(|i, j| r[i][j]).determinant();
    assert!((det - 1.0).abs() < 1e-12);
}
