//! The `shtool` command line. Each subcommand lives in its own file with its clap `Args` and a
//! `run` function; this file only lists them.

pub mod analytic;
pub mod bench;
pub mod common;
pub mod convert;
pub mod directions;
pub mod eval;
pub mod exit;
pub mod info;

use clap::{Parser, Subcommand};

const EXAMPLES: &str = "\
Examples:
  shtool info data/ellipsoid-1-2-5.json
  shtool convert particle.anm particle.json
  shtool eval particle.json --directions dirs.csv -o r.csv
  shtool bench sht --degrees 20,50,100 --threads 1 --json

Conventions: real orthonormal spherical harmonics, no Condon-Shortley phase; theta is the polar
angle from +z in [0, pi], phi the azimuth from +x in [0, 2pi) (radians). See docs/conventions.md.
Exit codes: 0 ok, 1 failure, 2 usage, 3 invalid input data, 4 failed check, 5 would overwrite.";

/// Spherical-harmonic particle shapes: fit scans, measure, bound, abrade, fingerprint, sample.
#[derive(Debug, Parser)]
#[command(name = "shtool", version, about, after_help = EXAMPLES)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Degree, convention, power per degree, r min and max of coefficient files.
    #[command(after_help = "Example:\n  shtool info data/ellipsoid-1-2-5.json --json")]
    Info(info::InfoArgs),
    /// Convert coefficients between json, anm and shtools formats.
    #[command(
        after_help = "Examples:\n  shtool convert ma165-anm-00001.dat p1.json\n  shtool convert p1.json p1.sh --to shtools\n  shtool convert bad.dat ok.json --max-degree 28"
    )]
    Convert(convert::ConvertArgs),
    /// r and its gradient at directions given in a CSV file.
    #[command(
        after_help = "Example:\n  shtool eval data/ellipsoid-1-2-5.json --directions data/directions.csv -o r.csv\n\nDIRS.csv has a header `theta,phi` (radians); OUT.csv has `theta,phi,r,dr_dtheta,dr_dphi`, one row per input row."
    )]
    Eval(eval::EvalArgs),
    /// Expand an analytic shape (sphere, ellipsoid, superellipsoid) into coefficients.
    #[command(
        after_help = "Example:\n  shtool analytic ellipsoid --axes 1,2,5 --degree 20 -o ellipsoid.json"
    )]
    Analytic(analytic::AnalyticArgs),
    /// Write a CSV table of directions (theta, phi) for `shtool eval`.
    #[command(after_help = "Example:\n  shtool directions -n 100 -o dirs.csv")]
    Directions(directions::DirectionsArgs),
    /// Time the engine on this machine.
    #[command(
        after_help = "Example:\n  shtool bench sht --degrees 20,50,100,200 --threads 1 --json"
    )]
    Bench(bench::BenchArgs),
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Info(a) => info::run(a),
        Command::Convert(a) => convert::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Analytic(a) => analytic::run(a),
        Command::Directions(a) => directions::run(a),
    }
}
