use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "shtool", version, about = "Spherical-harmonic particle shapes")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Build a statistical model (fingerprint) of a particle population.
    Fingerprint(shtool::cli::fingerprint::FingerprintArgs),
    /// Draw new particles from a fingerprint or from uniform coefficients.
    Sample(shtool::cli::sample::SampleArgs),
    /// Compare the descriptor distributions of two populations (KS tests, histograms).
    ComparePopulations(shtool::cli::compare::CompareArgs),
}

fn main() {
    let cli = Cli::parse();
    let r = match cli.cmd {
        Cmd::Fingerprint(a) => shtool::cli::fingerprint::run(a),
        Cmd::Sample(a) => shtool::cli::sample::run(a),
        Cmd::ComparePopulations(a) => shtool::cli::compare::run(a),
    };
    if let Err(e) = r {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
