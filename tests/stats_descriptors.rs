//! The statistics' own descriptors against independent numbers: NIST's table of volume and area
//! for cement141 (computed from the series cut at degree Nnn, column 13) and closed forms.

mod common;
use shtool::io::{CoeffFile, ReadOptions};
use shtool::math::ShCoeffs;
use shtool::stats::descriptors::{GridMeasurer, ShapeMeasurer, describe};

#[test]
fn volume_and_area_match_the_nist_table() {
    let dir = common::nist_dir("cement141");
    let table = std::fs::read_to_string(dir.join("cement141-geom.csv"))
        .unwrap_or_else(|e| panic!("{}/cement141-geom.csv: {e}", dir.display()));
    let mut checked = 0;
    for line in table.lines().take(20) {
        let f: Vec<&str> = line.split(',').collect();
        let (vol, area): (f64, f64) = (f[7].parse().unwrap(), f[8].parse().unwrap());
        let nnn: usize = f[12].parse().unwrap();
        let c = CoeffFile::read(
            &dir.join(f[0]),
            ReadOptions {
                max_degree: Some(nnn),
                format: None,
            },
        )
        .unwrap()
        .coeffs;
        let m = GridMeasurer::new(nnn).unwrap().measure(&c).unwrap();
        assert!(
            (m.volume - vol).abs() < 1e-6 * vol,
            "{}: V {} vs {}",
            f[0],
            m.volume,
            vol
        );
        assert!(
            (m.area - area).abs() < 2e-4 * area,
            "{}: A {} vs {}",
            f[0],
            m.area,
            area
        );
        checked += 1;
    }
    assert_eq!(checked, 20);
}

#[test]
fn ellipsoid_like_shape_has_consistent_axes_and_ratios() {
    // r = 1 + ε P̄_2^0-ish: prolate along z. Long axis must come out as e1 = ±z.
    let mut c = ShCoeffs::sphere(1.0, 8);
    c.set(2, 0, 0.4).unwrap();
    c.set(2, 2, 0.1).unwrap();
    let m = GridMeasurer::new(8).unwrap();
    let d = describe(&m, &c).unwrap();
    let ms = &d.measures;
    assert!(ms.axes[0][2].abs() > 0.999, "{:?}", ms.axes);
    assert!(ms.extents[0] >= ms.extents[1] && ms.extents[1] >= ms.extents[2]);
    // Proper rotation.
    let a = ms.axes;
    let det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
        - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    assert!((det - 1.0).abs() < 1e-12);
    let (psi, sav) = (
        d.get("sphericity").unwrap(),
        d.get("area_volume_ratio").unwrap(),
    );
    assert!(psi < 1.0 && (psi * sav - 1.0).abs() < 1e-12);
    assert!((m.volume(&c).unwrap() - ms.volume).abs() < 1e-12 * ms.volume);
}

#[test]
fn agrees_with_the_shape_module() {
    // The statistics' own measurer against src/shape on real particles.
    let dir = common::ma165_dir();
    let files = common::ma165_files(&dir);
    let mine = GridMeasurer::new(30).unwrap();
    let opts = shtool::shape::MeasureOptions {
        dimensions: false,
        certify_radii: false,
        ..Default::default()
    };
    for f in files.iter().take(5) {
        let cf = CoeffFile::read(f, ReadOptions::default()).unwrap();
        let m = mine.measure(&cf.coeffs).unwrap();
        let p = shtool::shape::particle::Particle::new(cf.coeffs.clone(), [0.0; 3]).unwrap();
        let s = shtool::shape::measure(&p, None, &opts).unwrap();
        assert!(
            (m.volume - s.volume).abs() < 1e-10 * s.volume,
            "{}: V {} vs {}",
            f.display(),
            m.volume,
            s.volume
        );
        assert!(
            (m.area - s.area).abs() < 1e-5 * s.area,
            "{}: A {} vs {}",
            f.display(),
            m.area,
            s.area
        );
        for k in 0..3 {
            assert!((m.centroid[k] - s.centroid[k]).abs() < 1e-9 * m.equivalent_radius());
        }
    }
}
