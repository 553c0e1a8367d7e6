//! `shtool directions`: write a table of directions (θ, φ) for `shtool eval`.

use anyhow::Result;
use clap::Args;
use rand::{RngExt, SeedableRng};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `shtool directions`.
#[derive(Debug, Args)]
pub struct DirectionsArgs {
    /// How many directions.
    #[arg(short = 'n', long, default_value_t = 100)]
    pub count: usize,
    /// Random uniform directions with this seed instead of a Fibonacci spiral.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output CSV (header `theta,phi`, radians).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Replace an existing output file.
    #[arg(long)]
    pub force: bool,
}

/// Runs `shtool directions`.
pub fn run(a: DirectionsArgs) -> Result<()> {
    if a.count == 0 {
        anyhow::bail!(super::exit::Usage("--count must be at least 1".into()));
    }
    let mut s = String::from("theta,phi\n");
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(a.seed.unwrap_or(0));
    for i in 0..a.count {
        let (t, p) = match a.seed {
            Some(_) => (
                (1.0 - 2.0 * rng.random::<f64>()).acos(),
                2.0 * std::f64::consts::PI * rng.random::<f64>(),
            ),
            None => crate::math::directions::fibonacci_angles_at(i, a.count),
        };
        let _ = writeln!(s, "{t:?},{p:?}");
    }
    crate::io::write_new(&a.output, s.as_bytes(), a.force)?;
    Ok(())
}
