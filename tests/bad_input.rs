//! Bad input → clear, typed errors (never a panic), and the CLI exits non-zero.

mod common;
use common::{scan, tmpdir};
use shtool::api::fit_file as fit_path;
use shtool::fit::{FitError, FitMethod, FitOptions};
use shtool::io::mesh::{Loaded, ReadErrorKind, read, read_bytes};
use std::path::Path;

fn kind(p: &Path) -> ReadErrorKind {
    match read(p) {
        Err(e) => {
            eprintln!("{e}");
            e.kind
        }
        Ok(_) => panic!("{} read without error", p.display()),
    }
}

fn binary_stl(header: &[u8], tris: &[[[f32; 3]; 3]]) -> Vec<u8> {
    let mut b = vec![b' '; 80];
    b[..header.len()].copy_from_slice(header);
    b.extend_from_slice(&(tris.len() as u32).to_le_bytes());
    for t in tris {
        b.extend_from_slice(&[0u8; 12]);
        for v in t {
            for x in v {
                b.extend_from_slice(&x.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0, 0]);
    }
    b
}

const TET: [[[f32; 3]; 3]; 4] = [
    [[0., 0., 0.], [0., 1., 0.], [1., 0., 0.]],
    [[0., 0., 0.], [1., 0., 0.], [0., 0., 1.]],
    [[0., 0., 0.], [0., 0., 1.], [0., 1., 0.]],
    [[1., 0., 0.], [0., 1., 0.], [0., 0., 1.]],
];

#[test]
fn binary_stl_whose_header_starts_with_solid_reads_as_binary() {
    let b = binary_stl(b"solid SolidWorks export", &TET);
    let Loaded::Mesh(m) = read_bytes(&b, "stl").unwrap() else {
        panic!()
    };
    assert_eq!(m.faces.len(), 4);
    // truncated: one byte short
    let e = read_bytes(&b[..b.len() - 1], "stl").unwrap_err();
    assert!(
        matches!(e, ReadErrorKind::TruncatedStl { triangles: 4, .. }),
        "{e}"
    );
}

#[test]
fn truncated_real_binary_stl() {
    let p = scan("stones-eesd/S01.stl");
    let b = std::fs::read(&p).unwrap();
    let d = tmpdir("trunc");
    let q = d.join("cut.stl");
    std::fs::write(&q, &b[..b.len() / 2]).unwrap();
    let k = kind(&q);
    assert!(matches!(k, ReadErrorKind::TruncatedStl { .. }), "{k}");
    assert!(k.to_string().contains("truncated"));
}

#[test]
fn ply_header_count_mismatch_ascii_and_binary() {
    let d = tmpdir("plycount");
    // ascii: header says 5 vertices, body has 4
    let a = "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n";
    let p = d.join("a.ply");
    std::fs::write(&p, a).unwrap();
    let k = kind(&p);
    assert!(
        matches!(k, ReadErrorKind::Ply { line: Some(14), .. }),
        "{k}"
    );
    // ascii: more data than declared
    let a2 = a.replace("element vertex 5", "element vertex 3");
    std::fs::write(&p, a2).unwrap();
    let k = kind(&p);
    assert!(
        k.to_string().contains("do not match") || k.to_string().contains("more values"),
        "{k}"
    );
    // binary: header says 1000 faces, body shorter
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1000\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    for v in [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.]] {
        for x in v {
            b.extend_from_slice(&x.to_le_bytes());
        }
    }
    b.push(3);
    for i in [0i32, 1, 2] {
        b.extend_from_slice(&i.to_le_bytes());
    }
    let q = d.join("b.ply");
    std::fs::write(&q, &b).unwrap();
    let k = kind(&q);
    assert!(k.to_string().contains("truncated"), "{k}");
}

#[test]
fn lone_cr_binary_ply_and_big_endian() {
    {
        let p = scan("stones-ibois/073ac15d-8ad2-4758-9c8c-5f8339b97edb_Mesh.ply");
        let Loaded::Mesh(m) = read(&p).unwrap() else {
            panic!()
        };
        assert_eq!((m.vertices.len(), m.faces.len()), (13491, 26978));
    }
    let mut b = b"ply\rformat binary_big_endian 1.0\relement vertex 3\rproperty double x\rproperty double y\rproperty double z\rproperty uchar red\relement face 1\rproperty list uchar uint vertex_indices\rend_header\r".to_vec();
    for v in [[0f64, 0., 0.], [1., 0., 0.], [0., 1., 0.]] {
        for x in v {
            b.extend_from_slice(&x.to_be_bytes());
        }
        b.push(200);
    }
    b.push(3);
    for i in [0u32, 1, 2] {
        b.extend_from_slice(&i.to_be_bytes());
    }
    let Loaded::Mesh(m) = read_bytes(&b, "ply").unwrap() else {
        panic!()
    };
    assert_eq!(m.faces, vec![[0, 1, 2]]);
    assert_eq!(m.vertices[1].x, 1.0);
}

#[test]
fn empty_nan_not_a_mesh_and_no_faces() {
    let d = tmpdir("bad");
    let e = d.join("empty.stl");
    std::fs::write(&e, b"").unwrap();
    assert!(matches!(kind(&e), ReadErrorKind::Empty));
    let e = d.join("empty.ply");
    std::fs::write(&e, b"\n").unwrap();
    assert!(matches!(kind(&e), ReadErrorKind::Empty));

    let n = d.join("nan.ply");
    std::fs::write(&n, "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n").unwrap();
    assert!(matches!(
        kind(&n),
        ReadErrorKind::NonFinite { index: 1, .. }
    ));
    let n2 = d.join("nan.stl");
    std::fs::write(
        &n2,
        binary_stl(b"x", &[[[0., 0., 0.], [f32::NAN, 0., 0.], [0., 1., 0.]]]),
    )
    .unwrap();
    assert!(matches!(kind(&n2), ReadErrorKind::NonFinite { .. }));

    // not a mesh at all
    let j = d.join("photo.stl");
    let mut junk = b"\x89PNG\r\n\x1a\n".to_vec();
    junk.extend((0..500u32).map(|i| (i * 37 % 251) as u8));
    std::fs::write(&j, &junk).unwrap();
    assert!(matches!(kind(&j), ReadErrorKind::TruncatedStl { .. }));
    let t = d.join("notes.ply");
    std::fs::write(&t, "hello world\n").unwrap();
    assert!(matches!(kind(&t), ReadErrorKind::NotAMesh(_)));
    let t = d.join("notes.xyz");
    std::fs::write(&t, "x y z\n1 2 3\n4 five 6\n").unwrap();
    assert!(matches!(kind(&t), ReadErrorKind::Text { line: 3, .. }));
    let t = d.join("bad.stl");
    std::fs::write(
        &t,
        "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0\n",
    )
    .unwrap();
    assert!(matches!(kind(&t), ReadErrorKind::AsciiStl { line: 5, .. }));

    // a point cloud (no faces) on the mesh path
    let pc = d.join("pc.xyz");
    std::fs::write(&pc, "0 0 1\n0 1 0\n1 0 0\n").unwrap();
    let o = FitOptions {
        method: Some(FitMethod::Quadrature),
        ..Default::default()
    };
    let err = fit_path(&pc, &o).unwrap_err();
    assert!(
        matches!(err, FitError::Mesh(shtool::mesh::MeshError::NoFaces)),
        "{err}"
    );
    // and too few points for least squares
    let err = fit_path(&pc, &FitOptions::default()).unwrap_err();
    assert!(err.to_string().contains("cannot determine"), "{err}");
}

/// The CLI (when `fit`/`mesh` are wired into the binary): non-zero exit, no panic.
#[test]
fn cli_exits_non_zero_without_panicking() {
    let exe = env!("CARGO_BIN_EXE_shtool");
    let help = std::process::Command::new(exe)
        .args(["fit", "--help"])
        .output()
        .unwrap();
    assert!(
        help.status.success() && String::from_utf8_lossy(&help.stdout).contains("--degree"),
        "`shtool fit --help` failed: {}",
        String::from_utf8_lossy(&help.stderr)
    );
    let d = tmpdir("cli");
    let e = d.join("empty.stl");
    std::fs::write(&e, b"").unwrap();
    let junk = d.join("junk.ply");
    std::fs::write(&junk, b"\x00\x01garbage").unwrap();
    for args in [
        vec!["fit".to_string(), e.display().to_string()],
        vec!["fit".to_string(), junk.display().to_string()],
        vec![
            "fit".to_string(),
            d.join("missing.stl").display().to_string(),
        ],
        vec![
            "mesh".to_string(),
            e.display().to_string(),
            "-o".into(),
            d.join("x.ply").display().to_string(),
        ],
    ] {
        let out = std::process::Command::new(exe)
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        eprintln!("{args:?} → {:?}: {err}", out.status.code());
        // 3: invalid input data; 1: I/O failure (missing file)
        let want = if args[1].contains("missing") { 1 } else { 3 };
        assert_eq!(out.status.code(), Some(want), "{args:?}");
        assert!(!err.contains("panicked"), "{err}");
    }
    // never overwrite silently
    let tet = d.join("tet.stl");
    std::fs::write(&tet, binary_stl(b"t", &TET)).unwrap();
    let out = d.join("tet.json");
    std::fs::write(&out, "keep").unwrap();
    let r = std::process::Command::new(exe)
        .args([
            "fit",
            tet.to_str().unwrap(),
            "--degree",
            "2",
            "-o",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(5), "would overwrite");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "keep");
    // non-star-shaped with --strict: a failed check (4), with the advice in the message
    {
        let s04 = scan("stones-eesd/S04.stl");
        let r = std::process::Command::new(exe)
            .args(["fit", s04.to_str().unwrap(), "--strict", "-o"])
            .arg(d.join("s04.json"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        eprintln!("{err}");
        assert_eq!(r.status.code(), Some(4));
        assert!(err.contains("--largest-component"), "{err}");
    }
}
