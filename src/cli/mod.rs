//! The command line (wiring owned by the lead; shape commands below).

pub mod abrade;
pub mod hierarchy;
pub mod measure;
pub mod shape_common;

#[derive(Debug, clap::Parser)]
#[command(name = "shtool", version, about = "Spherical-harmonic particle shapes")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, clap::Subcommand)]
pub enum Command {
    /// Volume, area, inertia, dimensions, curvature of each particle.
    Measure(measure::Args),
    /// Bounding hierarchy S_K (Eq. 5–6) for a list of levels.
    Hierarchy(hierarchy::Args),
    /// Abrasion curve (Eq. 12–16).
    AbradeCurve(abrade::Args),
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Measure(a) => measure::run(a),
        Command::Hierarchy(a) => hierarchy::run(a),
        Command::AbradeCurve(a) => abrade::run(a),
    }
}
