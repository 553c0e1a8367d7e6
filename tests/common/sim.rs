//! `shtool simulate` from the tests, and what it writes: a scene run into a folder with the
//! binary cargo built for the tests, `series.csv` and `final.csv` read as tables of numbers
//! with their columns looked up by name, and the energy ledger's worst drift.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// `shtool simulate` of the test build of the binary, to add arguments (or environment) to.
pub fn command() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_shtool"));
    c.arg("simulate");
    c
}

/// `shtool simulate ARGS…` with the test build of the binary.
pub fn simulate(args: &[&str]) -> Output {
    command().args(args).output().expect("run shtool simulate")
}

/// Panics with the command's stderr unless it succeeded.
pub fn assert_ok(out: &Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// [`simulate`] that must succeed.
pub fn simulate_ok(args: &[&str]) {
    assert_ok(&simulate(args));
}

/// Writes `text` to `dir/scene.toml` and runs `shtool simulate dir/scene.toml ARGS…`.
pub fn run_scene_with(dir: &Path, text: &str, args: &[&str]) -> Output {
    let sc = dir.join("scene.toml");
    std::fs::write(&sc, text).unwrap();
    let mut all = vec![sc.to_str().unwrap()];
    all.extend_from_slice(args);
    simulate(&all)
}

/// Runs the scene `text` (written to `dir/scene.toml`) into `dir/out`, with `args` after
/// `--out dir/out`: the command's output.
pub fn run_scene(dir: &Path, text: &str, args: &[&str]) -> Output {
    let out = dir.join("out");
    let mut all = vec!["--out", out.to_str().unwrap()];
    all.extend_from_slice(args);
    run_scene_with(dir, text, &all)
}

/// [`run_scene`] that must succeed: the output folder `dir/out`.
pub fn run_scene_ok(dir: &Path, text: &str, args: &[&str]) -> PathBuf {
    assert_ok(&run_scene(dir, text, args));
    dir.join("out")
}

/// A CSV file of numbers with a header line (`series.csv`, `final.csv`).
pub struct Table {
    /// Column names.
    pub head: Vec<String>,
    /// One vector of numbers a row.
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    /// Reads `path`; panics naming it when it is missing or holds a field that is no number.
    pub fn read(path: &Path) -> Table {
        let text = std::fs::read_to_string(path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        let mut lines = text.lines();
        let head = lines
            .next()
            .unwrap_or_else(|| panic!("{} is empty", path.display()))
            .split(',')
            .map(String::from)
            .collect();
        let rows = lines
            .map(|l| {
                l.split(',')
                    .map(|v| {
                        v.parse::<f64>().unwrap_or_else(|e| {
                            panic!("{}: `{v}` is no number ({e})", path.display())
                        })
                    })
                    .collect()
            })
            .collect();
        Table { head, rows }
    }

    /// `series.csv` of the output folder `out`.
    pub fn series(out: &Path) -> Table {
        Table::read(&out.join("series.csv"))
    }

    /// `final.csv` of the output folder `out`.
    pub fn final_state(out: &Path) -> Table {
        Table::read(&out.join("final.csv"))
    }

    /// Index of the column `name`; panics naming it when there is none.
    pub fn col(&self, name: &str) -> usize {
        self.head
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column `{name}` in {:?}", self.head))
    }

    /// The column `name`, one value a row.
    pub fn column(&self, name: &str) -> Vec<f64> {
        let c = self.col(name);
        self.rows.iter().map(|r| r[c]).collect()
    }

    /// Row `row`, column `name`.
    pub fn at(&self, row: usize, name: &str) -> f64 {
        self.rows[row][self.col(name)]
    }

    /// max over the rows from `from` on of |x − x_from| / `scale` for the column `name`.
    pub fn drift(&self, name: &str, from: usize, scale: f64) -> f64 {
        let c = self.col(name);
        let x0 = self.rows[from][c];
        self.rows[from..]
            .iter()
            .map(|r| (r[c] - x0).abs() / scale)
            .fold(0.0, f64::max)
    }

    /// The ledger's worst relative drift: max |total − total₀| / |total₀| over the rows.
    pub fn ledger_drift(&self) -> f64 {
        self.drift("total", 0, self.at(0, "total").abs())
    }
}

/// The rows of `series.csv` text from step `from` on, as lines (byte comparison of a restart).
pub fn rows_from(series: &str, from: u64) -> Vec<String> {
    series
        .lines()
        .skip(1)
        .filter(|l| l.split(',').next().unwrap().parse::<u64>().unwrap() >= from)
        .map(String::from)
        .collect()
}

/// `examples/dem/collision.toml` (two MA165 grains at degree 20, elastic, no gravity) with its
/// data path pointed at `../shared/data`, `steps` steps and a row every step; panics naming the
/// grain files when the shared data is missing.
pub fn collision_scene(steps: usize) -> String {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let data = root.join("../shared/data/sh/nist/ma165");
    for i in [1, 2] {
        let f = data.join(format!("ma165-anm-{i:05}.dat"));
        assert!(f.exists(), "real data missing: {}", f.display());
    }
    let text = std::fs::read_to_string(root.join("examples/dem/collision.toml"))
        .expect("examples/dem/collision.toml");
    assert!(text.contains("steps = 10000") && text.contains("output_every = 5"));
    text.replace(
        "../../../shared/data",
        &root.join("../shared/data").to_string_lossy(),
    )
    .replace("steps = 10000", &format!("steps = {steps}"))
    .replace("output_every = 5", "output_every = 1")
}
