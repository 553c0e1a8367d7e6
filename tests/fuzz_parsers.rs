//! Mutation fuzzing of every file parser: seeds cut from the real files in `../shared/data/`
//! (and, for formats the data does not hold, written from them by shtool's own writers) are
//! mutated by a deterministic generator — bit flips, byte and token replacements (huge counts,
//! NaN, inf, negative numbers), truncations, deletions, duplications, line swaps and splices of
//! other seeds — and each parser must return `Ok` or `Err` for every input: no panic, no input
//! slower than [`SLOW_INPUT`], no single allocation above [`MAX_ALLOCATION`].
//!
//! The normal suite runs [`QUICK_INPUTS`] inputs per parser. The full run (10⁶ per parser, see
//! `docs/fuzzing.md`):
//!
//! ```text
//! cargo test --profile fuzz --test fuzz_parsers -- --ignored --nocapture --test-threads 2
//! ```
//!
//! `SHTOOL_FUZZ_INPUTS` changes the count of the full run. Inputs that fail are written to
//! `target/fuzz-failures/` for replay.

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use shtool::io::{CoeffFile, CoeffFormat, ReadOptions};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// Inputs per parser in the normal suite.
const QUICK_INPUTS: usize = 3_000;
/// Inputs per parser in the full (ignored) run unless `SHTOOL_FUZZ_INPUTS` says otherwise.
const FULL_INPUTS: usize = 1_000_000;
/// An input that takes longer than this is reported as a hang.
const SLOW_INPUT: Duration = Duration::from_secs(2);
/// No single allocation may exceed this (the seeds are at most a few tens of kB).
const MAX_ALLOCATION: usize = 64 << 20;

// ---- the largest single allocation of the current thread -------------------------------------

struct Tracking;

thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

fn note(size: usize) {
    let _ = LARGEST.try_with(|c| {
        if size > c.get() {
            c.set(size)
        }
    });
}

unsafe impl GlobalAlloc for Tracking {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        note(l.size());
        unsafe { System.alloc(l) }
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        note(l.size());
        unsafe { System.alloc_zeroed(l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        note(new);
        unsafe { System.realloc(p, l, new) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static GLOBAL: Tracking = Tracking;

// ---- seeds -------------------------------------------------------------------------------------

fn shared(rel: &str) -> PathBuf {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .join(rel);
    assert!(
        p.exists(),
        "{} is missing: the fuzz seeds are cut from the shared data (../shared/data beside the repository)",
        p.display()
    );
    p
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The header of a PLY file and its first `keep` body lines, with the counts patched.
fn cut_ascii_ply(bytes: &[u8], vertices: usize) -> Vec<u8> {
    let text = std::str::from_utf8(bytes).expect("ascii PLY");
    let (head, body) = text.split_once("end_header\n").expect("PLY header");
    let mut out = String::new();
    for l in head.lines() {
        if l.starts_with("element vertex") {
            out.push_str(&format!("element vertex {vertices}\n"));
        } else if l.starts_with("element face") {
            out.push_str("element face 0\n");
        } else {
            out.push_str(l);
            out.push('\n');
        }
    }
    out.push_str("end_header\n");
    for l in body.lines().take(vertices) {
        out.push_str(l);
        out.push('\n');
    }
    out.into_bytes()
}

/// The first `n` facets of an ascii STL file.
fn cut_ascii_stl(bytes: &[u8], n: usize) -> Vec<u8> {
    let text = std::str::from_utf8(bytes).expect("ascii STL");
    let mut out = String::new();
    let mut facets = 0;
    for l in text.lines() {
        out.push_str(l);
        out.push('\n');
        if l.trim() == "endfacet" {
            facets += 1;
            if facets == n {
                break;
            }
        }
    }
    out.push_str("endsolid\n");
    out.into_bytes()
}

/// The first `n` triangles of a binary STL file, with the count patched.
fn cut_binary_stl(bytes: &[u8], n: usize) -> Vec<u8> {
    let mut out = bytes[..84 + 50 * n].to_vec();
    out[80..84].copy_from_slice(&(n as u32).to_le_bytes());
    out
}

/// The first `n` faces of a mesh with the vertices they use, renumbered.
fn first_faces(m: &shtool::mesh::TriMesh, n: usize) -> shtool::mesh::TriMesh {
    let mut map = std::collections::HashMap::new();
    let mut v = Vec::new();
    let f = m.faces[..n]
        .iter()
        .map(|f| {
            f.map(|i| {
                *map.entry(i).or_insert_with(|| {
                    v.push(m.vertices[i as usize]);
                    (v.len() - 1) as u32
                })
            })
        })
        .collect();
    shtool::mesh::TriMesh::new(v, f)
}

/// The first `lines` lines of a text file.
fn first_lines(bytes: &[u8], lines: usize) -> Vec<u8> {
    let text = std::str::from_utf8(bytes).expect("text");
    let mut out = String::new();
    for l in text.lines().take(lines) {
        out.push_str(l);
        out.push('\n');
    }
    out.into_bytes()
}

struct Seeds {
    mesh_any: Vec<Vec<u8>>,
    anm: Vec<Vec<u8>>,
    shtools: Vec<Vec<u8>>,
    json: Vec<Vec<u8>>,
    ply_ascii: Vec<Vec<u8>>,
    ply_binary: Vec<Vec<u8>>,
    stl_ascii: Vec<Vec<u8>>,
    stl_binary: Vec<Vec<u8>>,
    obj: Vec<Vec<u8>>,
    xyz: Vec<Vec<u8>>,
    directions: Vec<Vec<u8>>,
    scene: Vec<Vec<u8>>,
}

fn seeds() -> &'static Seeds {
    static S: OnceLock<Seeds> = OnceLock::new();
    S.get_or_init(|| {
        let anm_full = read(&shared("sh/nist/ma165/ma165-anm-00001.dat"));
        let anm_box = read(&shared("sh/nist/box/box-anm-00001.dat"));
        // degree 5 (36 lines) and degree 3 (16 lines) of real particles
        let anm = vec![first_lines(&anm_full, 36), first_lines(&anm_box, 16)];
        let particle = |bytes: &[u8]| {
            CoeffFile::from_bytes(
                bytes,
                Path::new("seed.anm"),
                ReadOptions {
                    max_degree: None,
                    format: Some(CoeffFormat::Anm),
                },
            )
            .expect("the anm seeds parse")
        };
        let coeffs: Vec<CoeffFile> = anm.iter().map(|b| particle(b)).collect();
        let shtools = coeffs
            .iter()
            .map(|c| c.to_shtools().expect("SHTOOLS text").into_bytes())
            .collect();
        let json = coeffs.iter().map(|c| c.to_json().into_bytes()).collect();

        let stone0 = read(&shared("scans/stones-ibois/stone_0.ply"));
        let cloud = read(&shared("scans/stones-eesd/stone_11_pointcloud.ply"));
        let ply_ascii = vec![stone0.clone(), cut_ascii_ply(&cloud, 40)];
        let a0 = read(&shared("scans/stones-ibois/remeshed_high_res_A0.ply"));
        let mesh = match shtool::io::mesh::read_bytes(&stone0, "ply").expect("stone_0.ply reads") {
            shtool::io::mesh::Loaded::Mesh(m) => m,
            _ => panic!("stone_0.ply is a mesh"),
        };
        let ply_binary = vec![
            a0,
            shtool::io::mesh::encode(&mesh, shtool::io::mesh::MeshFormat::Ply),
        ];
        let sand = read(&shared("scans/sand-grain/sand.stl"));
        let stl_ascii = vec![cut_ascii_stl(&sand, 40)];
        let lidar = read(&shared("scans/device-compare/iphone_lidar.stl"));
        let stl_binary = vec![
            cut_binary_stl(&lidar, 60),
            shtool::io::mesh::encode(&mesh, shtool::io::mesh::MeshFormat::Stl),
        ];
        let obj = vec![shtool::io::mesh::encode(
            &first_faces(&mesh, 60),
            shtool::io::mesh::MeshFormat::Obj,
        )];
        let cloud_text = std::str::from_utf8(&cloud).expect("ascii PLY");
        let body = cloud_text.split_once("end_header\n").expect("header").1;
        let xyz = vec![
            first_lines(body.as_bytes(), 150),
            format!(
                "x,y,z,nx,ny,nz,r,g,b\n{}",
                body.lines()
                    .take(60)
                    .map(|l| l.split(' ').collect::<Vec<_>>().join(",") + "\n")
                    .collect::<String>()
            )
            .into_bytes(),
        ];
        let directions = vec![read(
            &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/directions.csv"),
        )];
        // the scene files shipped with the examples
        let scene = ["two-particles", "drop-one", "settle-1000", "main-job"]
            .iter()
            .map(|n| {
                read(
                    &PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                        .join("examples/dem")
                        .join(format!("{n}.toml")),
                )
            })
            .collect();
        let mesh_any = [&ply_ascii, &ply_binary, &stl_ascii, &stl_binary, &obj, &xyz]
            .iter()
            .flat_map(|v| v.iter().cloned())
            .collect();
        Seeds {
            mesh_any,
            anm,
            shtools,
            json,
            ply_ascii,
            ply_binary,
            stl_ascii,
            stl_binary,
            obj,
            xyz,
            directions,
            scene,
        }
    })
}

// ---- mutations ---------------------------------------------------------------------------------

const TOKENS: &[&str] = &[
    "0",
    "1",
    "-1",
    "2",
    "3",
    "255",
    "256",
    "65535",
    "2147483647",
    "-2147483648",
    "4294967295",
    "4294967296",
    "9223372036854775807",
    "18446744073709551615",
    "18446744073709551616",
    "99999999999999999999999",
    "10000",
    "10001",
    "1e9",
    "1e308",
    "-1e308",
    "1e309",
    "4.9e-324",
    "NaN",
    "nan",
    "-nan",
    "inf",
    "-inf",
    "Infinity",
    "0.5",
    "-0",
    "0x10",
    "",
    "\u{0}",
    "é",
];

const BYTES: &[u8] = b"\0\xff\x80\n\r\t ,;-+.eE0123456789#{}[]\"";

const WORDS: &[u32] = &[
    0,
    1,
    2,
    3,
    0x7f,
    0xff,
    0x7fff_ffff,
    0x8000_0000,
    0xffff_ffff,
];

struct Mutator {
    rng: Xoshiro256PlusPlus,
}

impl Mutator {
    fn pos(&mut self, len: usize) -> usize {
        if len == 0 {
            0
        } else {
            self.rng.random_range(0..len)
        }
    }

    /// The span of the token (run of bytes that are not separators) around `at`.
    fn token(b: &[u8], at: usize) -> (usize, usize) {
        let sep = |c: u8| {
            c.is_ascii_whitespace()
                || matches!(c, b',' | b';' | b'[' | b']' | b'{' | b'}' | b':' | b'"')
        };
        let mut lo = at.min(b.len());
        while lo > 0 && !sep(b[lo - 1]) {
            lo -= 1;
        }
        let mut hi = at.min(b.len());
        while hi < b.len() && !sep(b[hi]) {
            hi += 1;
        }
        (lo, hi)
    }

    fn line_spans(b: &[u8]) -> Vec<(usize, usize)> {
        let mut v = Vec::new();
        let mut s = 0;
        for (i, &c) in b.iter().enumerate() {
            if c == b'\n' {
                v.push((s, i + 1));
                s = i + 1;
            }
        }
        if s < b.len() {
            v.push((s, b.len()));
        }
        v
    }

    fn mutate(&mut self, seed: &[u8], others: &[Vec<u8>], out: &mut Vec<u8>) {
        out.clear();
        out.extend_from_slice(seed);
        let ops = 1 + self.rng.random_range(0..4);
        for _ in 0..ops {
            let len = out.len();
            match self.rng.random_range(0..12) {
                0 => {
                    if len > 0 {
                        let p = self.pos(len);
                        out[p] ^= 1 << self.rng.random_range(0..8);
                    }
                }
                1 => {
                    if len > 0 {
                        let p = self.pos(len);
                        out[p] = BYTES[self.rng.random_range(0..BYTES.len())];
                    }
                }
                2 => {
                    let p = self.pos(len + 1);
                    out.truncate(p);
                }
                3 => {
                    let p = self.pos(len);
                    let n = self.rng.random_range(1..65).min(len - p.min(len));
                    out.drain(p..p + n);
                }
                4 => {
                    if len > 0 {
                        let p = self.pos(len);
                        let n = self.rng.random_range(1..129).min(len - p);
                        let chunk = out[p..p + n].to_vec();
                        let q = self.pos(len + 1);
                        out.splice(q..q, chunk);
                    }
                }
                5 => {
                    let o = &others[self.rng.random_range(0..others.len())];
                    if !o.is_empty() {
                        let p = self.pos(o.len());
                        let n = self.rng.random_range(1..257).min(o.len() - p);
                        let q = self.pos(len + 1);
                        out.splice(q..q, o[p..p + n].iter().copied());
                    }
                }
                6..=8 => {
                    // replace a token (a number, a keyword, a count) by an interesting one
                    let p = self.pos(len);
                    let (lo, hi) = Self::token(out, p);
                    let t = TOKENS[self.rng.random_range(0..TOKENS.len())];
                    out.splice(lo..hi, t.bytes());
                }
                9 => {
                    // duplicate, delete or swap lines
                    let lines = Self::line_spans(out);
                    if lines.len() >= 2 {
                        let a = lines[self.rng.random_range(0..lines.len())];
                        let b = lines[self.rng.random_range(0..lines.len())];
                        match self.rng.random_range(0..3) {
                            0 => {
                                let l = out[a.0..a.1].to_vec();
                                out.splice(b.0..b.0, l);
                            }
                            1 => {
                                out.drain(a.0..a.1);
                            }
                            _ => {
                                let (x, y) = if a.0 <= b.0 { (a, b) } else { (b, a) };
                                if x.1 <= y.0 {
                                    let lx = out[x.0..x.1].to_vec();
                                    let ly = out[y.0..y.1].to_vec();
                                    out.splice(y.0..y.1, lx);
                                    out.splice(x.0..x.1, ly);
                                }
                            }
                        }
                    }
                }
                10 => {
                    // a 4-byte word of a binary body (counts, list lengths, indices, floats)
                    if len >= 4 {
                        let p = self.pos(len - 3);
                        let w = if self.rng.random_range(0..3) == 0 {
                            [f32::NAN, f32::INFINITY, -f32::INFINITY, 1e38]
                                [self.rng.random_range(0..4)]
                            .to_bits()
                        } else {
                            WORDS[self.rng.random_range(0..WORDS.len())]
                        };
                        let bytes = if self.rng.random() {
                            w.to_le_bytes()
                        } else {
                            w.to_be_bytes()
                        };
                        out[p..p + 4].copy_from_slice(&bytes);
                    }
                }
                _ => {
                    // a random byte string
                    let p = self.pos(len + 1);
                    let n = self.rng.random_range(1..17);
                    let r: Vec<u8> = (0..n).map(|_| self.rng.random::<u8>()).collect();
                    out.splice(p..p, r);
                }
            }
        }
    }
}

// ---- the run -----------------------------------------------------------------------------------

struct Failure {
    input: usize,
    what: String,
    file: PathBuf,
}

fn panic_message(e: &(dyn std::any::Any + Send)) -> String {
    e.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| e.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "non-string panic".into())
}

/// Run `parse` on the seeds unmodified, then on `count` mutations; panic listing the failures.
fn fuzz(name: &str, seeds: &[Vec<u8>], all: &[Vec<u8>], count: usize, parse: fn(&[u8])) {
    for (i, s) in seeds.iter().enumerate() {
        assert!(!s.is_empty(), "{name}: seed {i} is empty");
    }
    // silence the default hook's output for the caught panics
    static HOOK: OnceLock<()> = OnceLock::new();
    HOOK.get_or_init(|| std::panic::set_hook(Box::new(|_| {})));
    let mut m = Mutator {
        rng: Xoshiro256PlusPlus::seed_from_u64(
            name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
                (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
            }),
        ),
    };
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/fuzz-failures");
    let mut failures: Vec<Failure> = Vec::new();
    let mut input = Vec::new();
    let (mut slowest, mut largest) = (Duration::ZERO, 0usize);
    let mut bytes_total = 0usize;
    let t0 = Instant::now();
    for i in 0..count + seeds.len() {
        if i < seeds.len() {
            input.clear();
            input.extend_from_slice(&seeds[i]);
        } else {
            let s = &seeds[m.rng.random_range(0..seeds.len())];
            m.mutate(s, all, &mut input);
        }
        bytes_total += input.len();
        LARGEST.with(|c| c.set(0));
        let t = Instant::now();
        let r = std::panic::catch_unwind(|| parse(&input));
        let dt = t.elapsed();
        let alloc = LARGEST.with(|c| c.get());
        slowest = slowest.max(dt);
        largest = largest.max(alloc);
        let what = match &r {
            Err(e) => Some(format!("panic: {}", panic_message(e.as_ref()))),
            Ok(_) if dt > SLOW_INPUT => Some(format!("took {dt:?}")),
            Ok(_) if alloc > MAX_ALLOCATION => Some(format!("allocated {alloc} bytes at once")),
            Ok(()) => None,
        };
        if let Some(what) = what {
            let _ = std::fs::create_dir_all(&dir);
            let file = dir.join(format!("{name}-{i}.bin"));
            let _ = std::fs::write(&file, &input);
            failures.push(Failure {
                input: i,
                what,
                file,
            });
            if failures.len() >= 20 {
                break;
            }
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    println!(
        "fuzz {name}: {} inputs ({} seeds) in {secs:.1} s, mean {:.0} bytes, slowest {:.2} ms, largest allocation {} bytes, {} failures",
        count + seeds.len(),
        seeds.len(),
        bytes_total as f64 / (count + seeds.len()) as f64,
        slowest.as_secs_f64() * 1e3,
        largest,
        failures.len()
    );
    if !failures.is_empty() {
        let list: Vec<String> = failures
            .iter()
            .map(|f| format!("  input {}: {} ({})", f.input, f.what, f.file.display()))
            .collect();
        panic!(
            "{name}: {} failing inputs:\n{}",
            failures.len(),
            list.join("\n")
        );
    }
}

// ---- the parsers -------------------------------------------------------------------------------

// the same checks as the cargo-fuzz targets under fuzz/
#[path = "../fuzz/src/lib.rs"]
mod checks;

fn parse_anm(b: &[u8]) {
    checks::coeff(b, CoeffFormat::Anm)
}
fn parse_shtools(b: &[u8]) {
    checks::coeff(b, CoeffFormat::Shtools)
}
fn parse_json(b: &[u8]) {
    checks::coeff(b, CoeffFormat::Json)
}
fn parse_ply(b: &[u8]) {
    checks::mesh(b, "ply")
}
fn parse_stl(b: &[u8]) {
    checks::mesh(b, "stl")
}
fn parse_obj(b: &[u8]) {
    checks::mesh(b, "obj")
}
fn parse_xyz(b: &[u8]) {
    checks::mesh(b, "xyz")
}
fn parse_unknown_mesh(b: &[u8]) {
    checks::mesh(b, "")
}
fn parse_directions(b: &[u8]) {
    checks::directions(b)
}
fn parse_scene(b: &[u8]) {
    checks::scene(b)
}

fn all_seeds() -> Vec<Vec<u8>> {
    let s = seeds();
    [
        &s.anm,
        &s.shtools,
        &s.json,
        &s.ply_ascii,
        &s.ply_binary,
        &s.stl_ascii,
        &s.stl_binary,
        &s.obj,
        &s.xyz,
        &s.directions,
        &s.scene,
    ]
    .iter()
    .flat_map(|v| v.iter().cloned())
    .collect()
}

type Target = (&'static str, fn(&Seeds) -> &Vec<Vec<u8>>, fn(&[u8]));

const TARGETS: &[Target] = &[
    ("anm", |s| &s.anm, parse_anm),
    ("shtools", |s| &s.shtools, parse_shtools),
    ("json", |s| &s.json, parse_json),
    ("ply-ascii", |s| &s.ply_ascii, parse_ply),
    ("ply-binary", |s| &s.ply_binary, parse_ply),
    ("stl-ascii", |s| &s.stl_ascii, parse_stl),
    ("stl-binary", |s| &s.stl_binary, parse_stl),
    ("obj", |s| &s.obj, parse_obj),
    ("xyz", |s| &s.xyz, parse_xyz),
    ("mesh-by-content", |s| &s.mesh_any, parse_unknown_mesh),
    ("directions", |s| &s.directions, parse_directions),
    ("scene", |s| &s.scene, parse_scene),
];

fn run(name: &str, count: usize) {
    let t = TARGETS
        .iter()
        .find(|t| t.0 == name)
        .unwrap_or_else(|| panic!("no fuzz target {name}"));
    fuzz(t.0, (t.1)(seeds()), &all_seeds(), count, t.2);
}

fn full_count() -> usize {
    std::env::var("SHTOOL_FUZZ_INPUTS")
        .ok()
        .map(|v| v.parse().expect("SHTOOL_FUZZ_INPUTS is a count"))
        .unwrap_or(FULL_INPUTS)
}

macro_rules! targets {
    ($($quick:ident, $full:ident, $name:literal;)*) => {$(
        #[test]
        fn $quick() {
            run($name, QUICK_INPUTS);
        }
        #[test]
        #[ignore = "the full fuzz run (10⁶ inputs per parser): see docs/fuzzing.md"]
        fn $full() {
            run($name, full_count());
        }
    )*};
}

targets! {
    anm_quick, anm_full, "anm";
    shtools_quick, shtools_full, "shtools";
    json_quick, json_full, "json";
    ply_ascii_quick, ply_ascii_full, "ply-ascii";
    ply_binary_quick, ply_binary_full, "ply-binary";
    stl_ascii_quick, stl_ascii_full, "stl-ascii";
    stl_binary_quick, stl_binary_full, "stl-binary";
    obj_quick, obj_full, "obj";
    xyz_quick, xyz_full, "xyz";
    mesh_by_content_quick, mesh_by_content_full, "mesh-by-content";
    directions_quick, directions_full, "directions";
    scene_quick, scene_full, "scene";
}

#[test]
fn the_mutator_changes_inputs_and_is_deterministic() {
    let s = seeds();
    let all = all_seeds();
    let mut a = Mutator {
        rng: Xoshiro256PlusPlus::seed_from_u64(7),
    };
    let mut b = Mutator {
        rng: Xoshiro256PlusPlus::seed_from_u64(7),
    };
    let (mut x, mut y) = (Vec::new(), Vec::new());
    let mut changed = 0;
    for _ in 0..200 {
        a.mutate(&s.anm[0], &all, &mut x);
        b.mutate(&s.anm[0], &all, &mut y);
        assert_eq!(x, y);
        changed += (x != s.anm[0]) as usize;
    }
    assert!(
        changed > 180,
        "only {changed} of 200 mutations changed the input"
    );
    // the seeds themselves parse
    for t in TARGETS {
        for (i, seed) in (t.1)(s).iter().enumerate() {
            let ok = match t.0 {
                "anm" | "shtools" | "json" => {
                    let fmt = match t.0 {
                        "anm" => CoeffFormat::Anm,
                        "shtools" => CoeffFormat::Shtools,
                        _ => CoeffFormat::Json,
                    };
                    CoeffFile::from_bytes(
                        seed,
                        Path::new("seed"),
                        ReadOptions {
                            max_degree: None,
                            format: Some(fmt),
                        },
                    )
                    .is_ok()
                }
                "directions" => {
                    shtool::io::directions::parse_directions_csv(seed, Path::new("seed")).is_ok()
                }
                "scene" => shtool::dem::pipeline::scene::Scene::from_toml(
                    std::str::from_utf8(seed).expect("the scene seeds are UTF-8"),
                    "seed.toml",
                )
                .is_ok(),
                name => {
                    let ext = match name {
                        "ply-ascii" | "ply-binary" => "ply",
                        "stl-ascii" | "stl-binary" => "stl",
                        "obj" => "obj",
                        "xyz" => "xyz",
                        _ => "",
                    };
                    shtool::io::mesh::read_bytes(seed, ext).is_ok()
                }
            };
            assert!(ok, "seed {i} of {} does not parse", t.0);
        }
    }
}

/// The seed corpora of the cargo-fuzz targets: each target's seeds as files under
/// `fuzz/corpus/<target>/` (run before `cargo fuzz run`, see docs/fuzzing.md).
#[test]
#[ignore = "writes fuzz/corpus for cargo-fuzz: see docs/fuzzing.md"]
fn write_cargo_fuzz_corpora() {
    let s = seeds();
    let sets: [(&str, Vec<&Vec<Vec<u8>>>); 10] = [
        ("anm", vec![&s.anm]),
        ("shtools", vec![&s.shtools]),
        ("json", vec![&s.json]),
        ("ply", vec![&s.ply_ascii, &s.ply_binary]),
        ("stl", vec![&s.stl_ascii, &s.stl_binary]),
        ("obj", vec![&s.obj]),
        ("xyz", vec![&s.xyz]),
        ("mesh_by_content", vec![&s.mesh_any]),
        ("directions", vec![&s.directions]),
        ("scene", vec![&s.scene]),
    ];
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus");
    for (name, set) in sets {
        let d = root.join(name);
        std::fs::create_dir_all(&d).unwrap();
        for (i, seed) in set.into_iter().flatten().enumerate() {
            std::fs::write(d.join(format!("seed-{i}")), seed).unwrap();
        }
    }
}
