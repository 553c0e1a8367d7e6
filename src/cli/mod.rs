//! The `shtool` command line. Each subcommand lives in its own file with its clap `Args` and a
//! `run` function; this file only lists them.

pub mod abrade;
pub mod analytic;
pub mod bench;
pub mod common;
pub mod compare;
pub mod contact;
pub mod contact_lj;
pub mod convert;
pub mod directions;
pub mod eval;
pub mod exit;
pub mod export;
pub mod fingerprint;
pub mod fit;
pub mod hierarchy;
pub mod info;
pub mod measure;
pub mod mesh;
pub mod population;
pub mod sample;
pub mod shape_common;
pub mod simulate;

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
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Degree, convention, power per degree, r min and max of coefficient files.
    #[command(after_help = "Example:\n  shtool info data/ellipsoid-1-2-5.json --json")]
    Info(info::InfoArgs),
    /// Convert coefficients between json, anm and shtools formats.
    #[command(
        after_help = "Examples:\n  shtool convert ma165-anm-00001.dat p1.json\n  shtool convert p1.json p1.sh --to shtools\n  shtool convert bad.dat ok.json --max-degree 28\n  shtool convert ../shared/data/sh/nist/ma165 -o ma165-json/\n  shtool convert a.dat b.dat out/ --to shtools"
    )]
    Convert(convert::ConvertArgs),
    /// r and its gradient at directions given in a CSV file.
    #[command(
        after_help = "Examples:\n  shtool eval data/ellipsoid-1-2-5.json --directions data/directions.csv -o r.csv\n  shtool eval data/ellipsoid-1-2-5.json --directions data/directions.csv --curvature -o geometry.csv\n  shtool eval samples/ --directions data/directions.csv -o radii/\n\nDIRS.csv has a header `theta,phi` (radians); OUT.csv has `theta,phi,r,dr_dtheta,dr_dphi` (with --curvature also `x,y,z,nx,ny,nz,mean_curvature,gauss_curvature,k1,k2`), one row per input row."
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
    /// Contact between two particles at given poses: detection, patches, overlap, forces.
    #[command(
        after_help = "Examples:\n  shtool contact p1.anm p2.anm --pose-a 0,0,0,1,0,0,0 --pose-b 45,0,0,1,0,0,0 --json\n  shtool contact p1.json p2.json --pose-a 0,0,0,1,0,0,0 --pose-b 40,5,0,0.7071,0,0.7071,0 --law hertz --youngs 1e6 --poisson 0.25\n  shtool contact p1.json p2.json --pose-a 0,0,0,1,0,0,0 --pose-b 45,0,0,1,0,0,0 --levels 0,8,20 --density 64 --brute-force\n  shtool contact p1.json p2.json --pose-a 0,0,0,1,0,0,0 --pose-b 45,0,0,1,0,0,0 -o contact.json --force\n\nA pose is the world position of the particle's SH origin and the unit quaternion (w first) turning the file's axes into world axes. Torques are about each particle's SH origin. Exit codes: 0 ok, 2 bad arguments (pose not 7 numbers, zero or NaN quaternion, unknown law, non-positive stiffness or density), 3 unusable input (unreadable file, levels not ending at the file's degree, shape not star-shaped), 5 the --output file exists (give --force to replace it)."
    )]
    Contact(contact::ContactArgs),
    /// Fit SH coefficients to scans: triangle meshes (PLY, STL, OBJ) and point clouds.
    #[command(
        after_help = "Examples:\n  shtool fit scan.stl --degree 20 -o scan.json --report report.json\n  shtool fit scan.stl --degree 30 -o scan.json --report-degrees 5,10,20,30 --plot fit-error.svg\n  shtool fit scans/ --largest-component --out-dir fitted/\n  shtool fit cloud.ply --method lsq --degree 15 -o cloud.json"
    )]
    Fit(fit::FitArgs),
    /// Write a closed triangle mesh (PLY, STL, OBJ) of an SH surface.
    #[command(
        after_help = "Examples:\n  shtool mesh particle.json -o particle.ply\n  shtool mesh particle.json --tolerance 1e-5 -o particle.stl\n  shtool mesh particle.json --resolution 64 -o preview.obj\n  shtool mesh samples/ -o meshes/ --to stl"
    )]
    Mesh(mesh::MeshArgs),
    /// Volume, area, centroid, inertia, dimensions, sphericity, curvature of each particle.
    #[command(
        after_help = "Examples:\n  shtool measure data/ellipsoid-1-2-5.json --json\n  shtool measure ../shared/data/sh/nist/cement141 --degree 20 --json\n  shtool measure particle.anm --gauss-bonnet"
    )]
    Measure(measure::Args),
    /// Bounding hierarchy S_K (Eq. 5-6) for a list of levels, certified on the whole sphere.
    #[command(after_help = "Example:\n  shtool hierarchy particle.anm --levels 0,8,20,30 --json")]
    Hierarchy(hierarchy::Args),
    /// Abrasion curve (Eq. 12-16): s_K, V_K, A_K, relative changes, mass loss, distance.
    #[command(
        after_help = "Examples:\n  shtool abrade-curve particle.anm --k 0.01 -o curve.csv --plot curve.svg\n  shtool abrade-curve particle.anm --plot curve.png"
    )]
    AbradeCurve(abrade::Args),
    /// Build a statistical model (fingerprint) of a particle population.
    #[command(
        after_help = "Examples:\n  shtool fingerprint ../shared/data/sh/nist/ma165 -o ma165-fingerprint.json\n  shtool fingerprint p*.json --model pca --variance-fraction 0.95 -o fp.json\n  shtool fingerprint ../shared/data/sh/nist/cement141 --degree 20 -o fp.json --report"
    )]
    Fingerprint(fingerprint::FingerprintArgs),
    /// Draw new particles from a fingerprint, or from uniform coefficients (paper Fig. 1).
    #[command(
        after_help = "Examples:\n  shtool sample --fingerprint data/ma165-fingerprint.json -n 100 --seed 1 -o samples/\n  shtool sample --uniform -0.2,0.8 --degree 20 --decay 2 -n 10 -o fig1/"
    )]
    Sample(sample::SampleArgs),
    /// Compare two populations: KS per descriptor, energy test on all, perfect-model reference.
    #[command(
        after_help = "Example:\n  shtool compare-populations samples/ --against ../shared/data/sh/nist/ma165 --plot compare.svg"
    )]
    ComparePopulations(compare::CompareArgs),
    /// Run a DEM simulation of SH particles described by a scene file (TOML).
    #[command(
        after_help = "Examples:\n  shtool simulate examples/dem/two-particles.toml --out run/\n  shtool simulate examples/dem/settle-1000.toml --out settle/ --restart-every 5000\n  shtool simulate --restart settle/restart-000005000.json --out settle2/\n\nScene format: docs/scenes.md. Outputs: series.csv (energy ledger), frames.pvd + frame-*.vtu (ParaView), final.csv, restart-*.json. A --out folder that already holds any of these files (an earlier run) is refused with exit 5 unless --force; other files in it are left alone."
    )]
    Simulate(simulate::SimulateArgs),
    /// Export a scene for another code: `lammps` writes shapes, data file and input script
    /// for the LAMMPS SH-DEM package.
    #[command(
        after_help = "Examples:\n  shtool export lammps examples/dem/two-particles.toml -o lammps-run/\n  shtool export lammps examples/dem/settle-1000.toml -o big/ --nquad 30 --force\n\nFiles: shape-NNN.anm (principal frame), data.shdem (Atoms # shdem, Velocities), in.shdem, README.txt (parameter mapping, what does not carry over). Existing files are not replaced without --force (exit 5)."
    )]
    Export(export::ExportArgs),
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Info(a) => info::run(a),
        Command::Convert(a) => convert::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Contact(a) => contact::run(a),
        Command::Analytic(a) => analytic::run(a),
        Command::Directions(a) => directions::run(a),
        Command::Fit(a) => fit::run(a),
        Command::Mesh(a) => mesh::run(a),
        Command::Measure(a) => measure::run(a),
        Command::Hierarchy(a) => hierarchy::run(a),
        Command::AbradeCurve(a) => abrade::run(a),
        Command::Fingerprint(a) => fingerprint::run(a),
        Command::Sample(a) => sample::run(a),
        Command::ComparePopulations(a) => compare::run(a),
        Command::Simulate(a) => simulate::run_cli(a),
        Command::Export(a) => export::run(a),
    }
}
