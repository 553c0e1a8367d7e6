//! `shtool export lammps SCENE -o DIR`: the scene's particles as input for the LAMMPS SH-DEM
//! package (atom style `shdem`), so that a large sample can run under MPI.
//!
//! Written files: `shape-NNN.anm` (one per shape family, `n m Re Im` lines, orthonormal complex
//! harmonics with the Condon–Shortley phase, the coefficients rotated into the shape's
//! principal frame), `data.shdem` (section `Atoms # shdem`: `id type shtype density quatw
//! quati quatj quatk x y z`, section `Velocities`: `id vx vy vz wx wy wz Lx Ly Lz`), `in.shdem`
//! (the input script) and `README.txt` (the parameter mapping and what does not carry over).
//! Positions are those of the SH origins (where each shape's r is measured from); quaternions
//! turn the principal frame into the world. One atom type per shape family.

use super::exit::BadInput;
use super::simulate::{load, sim_error};
use crate::dem::law::{NormalLaw, hertz_radius};
use crate::dem::pipeline::scene::Scene;
use crate::dem::pipeline::setup::build;
use crate::dem::pipeline::sim::Simulation;
use crate::dem::pipeline::wall::Wall;
use crate::io::{CoeffFile, write_new};
use crate::stats::normalise::Rotator;
use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Export formats.
#[derive(Debug, Subcommand)]
pub enum ExportWhat {
    /// Shapes, data file and input script for the LAMMPS SH-DEM package.
    Lammps(LammpsArgs),
}

/// Arguments of `shtool export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// What to export.
    #[command(subcommand)]
    pub what: ExportWhat,
}

/// Arguments of `shtool export lammps`.
#[derive(Debug, Args)]
pub struct LammpsArgs {
    /// Scene file (TOML, docs/scenes.md).
    pub scene: PathBuf,
    /// Output folder (created; existing files are not replaced without --force).
    #[arg(long, short = 'o', alias = "out")]
    pub output: PathBuf,
    /// Quadrature rings L of the package's overlap integration (`pair_coeff * * k m L`).
    #[arg(long, default_value_t = 30)]
    pub nquad: usize,
    /// Replace existing files in the output folder.
    #[arg(long)]
    pub force: bool,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Run `shtool export`.
pub fn run(a: ExportArgs) -> Result<()> {
    match a.what {
        ExportWhat::Lammps(l) => run_lammps(l),
    }
}

/// Feng's volume law W = k V^m equivalent to the scene's normal law for a pair of effective
/// radius `r` (two spheres: V ≈ π R* δ², so Hooke's ½ k_h δ² is k = k_h / (2π R*), m = 1, and
/// Hertz's 8/15 E* √R* δ^{5/2} is k = 8/15 E* √R* / (π R*)^{5/4}, m = 5/4).
fn volume_law(normal: &NormalLaw, r: f64) -> Option<(f64, f64)> {
    use std::f64::consts::PI;
    match *normal {
        NormalLaw::Hooke { stiffness } => Some((stiffness / (2.0 * PI * r), 1.0)),
        NormalLaw::Hertz { youngs, poisson } => {
            let es = NormalLaw::effective_modulus(youngs, poisson);
            Some((8.0 / 15.0 * es * r.sqrt() / (PI * r).powf(1.25), 1.25))
        }
        NormalLaw::Volume {
            stiffness,
            exponent,
        } => Some((stiffness, exponent)),
        NormalLaw::LennardJones { .. } => None,
    }
}

fn run_lammps(a: LammpsArgs) -> Result<()> {
    let text = std::fs::read_to_string(&a.scene)
        .map_err(|e| BadInput(format!("cannot read scene {}: {e}", a.scene.display())))?;
    let dir = a
        .scene
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf();
    let scene = Scene::from_toml(&text, &a.scene.display().to_string()).map_err(sim_error)?;
    let loaded = load(&scene, &dir)?;
    let (sim, report) = build(&scene, loaded).map_err(sim_error)?;
    let files = lammps_files(&sim, &scene, a.nquad, report.dt, report.steps)?;
    // refuse before writing anything
    for (name, _) in &files {
        super::population::refuse_overwrite(&a.output.join(name), a.force)?;
    }
    for (name, body) in &files {
        write_new(&a.output.join(name), body.as_bytes(), a.force)
            .with_context(|| format!("writing {}", a.output.join(name).display()))?;
    }
    let names: Vec<&str> = files.iter().map(|f| f.0.as_str()).collect();
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "particles": sim.bodies.len(),
                "shapes": sim.families.len(),
                "files": names,
                "out": a.output.display().to_string(),
            }))?
        );
    } else {
        eprintln!(
            "{} particles, {} shapes → {} ({})",
            sim.bodies.len(),
            sim.families.len(),
            a.output.display(),
            names.join(", ")
        );
    }
    Ok(())
}

/// The files of the export: (file name, content).
fn lammps_files(
    sim: &Simulation,
    scene: &Scene,
    nquad: usize,
    dt: f64,
    steps: u64,
) -> Result<Vec<(String, String)>> {
    let mut files = vec![];
    let mut nmax = 0;
    let mut mean_r = 0.0;
    let mut notes = String::new();
    for (k, fam) in sim.families.iter().enumerate() {
        let shape = &sim
            .bodies
            .iter()
            .find(|b| b.family == k)
            .context("a shape family without particles")?
            .phys
            .shape;
        let m = shape.sh_to_body();
        let rot = [
            [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
            [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
            [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
        ];
        let c = shape.coeffs();
        let rotator = Rotator::new(c.degree())?;
        let turned = rotator.rotate(c, &rot)?;
        nmax = nmax.max(c.degree());
        mean_r += shape.mean_radius() / sim.families.len() as f64;
        let mut body = format!(
            "# shape {} of the scene, degree {}, rotated into its principal frame by shtool export lammps\n",
            k + 1,
            c.degree()
        );
        body.push_str(&CoeffFile::new(turned).to_anm(15));
        files.push((format!("shape-{:03}.anm", k + 1), body));
        let off = shape.sh_origin_body().norm();
        let _ = writeln!(
            notes,
            "  shape-{:03}.anm: degree {}, volume {:.6e} m^3, centroid {:.3e} m from the SH origin ({:.2} % of the mean radius)",
            k + 1,
            fam.degree(),
            shape.volume(),
            off,
            100.0 * off / shape.mean_radius()
        );
    }
    // data file
    let dom = scene.domain.as_ref().map(|d| d.aabb);
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut atoms = String::new();
    let mut vels = String::new();
    for (i, b) in sim.bodies.iter().enumerate() {
        let (x, _) = sim.file_pose(i);
        let q = b.state.q;
        let density = sim.settings.densities[b.material];
        let _ = writeln!(
            atoms,
            "{} {} {} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e}",
            i + 1,
            b.family + 1,
            b.family + 1,
            density,
            q[0],
            q[1],
            q[2],
            q[3],
            x[0],
            x[1],
            x[2]
        );
        let w = sim.angular_velocity(i);
        let l = b.state.angular_momentum();
        let v = b.state.velocity;
        let _ = writeln!(
            vels,
            "{} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e}",
            i + 1,
            v[0],
            v[1],
            v[2],
            w[0],
            w[1],
            w[2],
            l[0],
            l[1],
            l[2]
        );
        let r = b.phys.shape.max_radius_about_origin();
        for k in 0..3 {
            lo[k] = lo[k].min(x[k] - r);
            hi[k] = hi[k].max(x[k] + r);
        }
    }
    let (lo, hi) = match dom {
        Some(d) => (d[0], d[1]),
        None => (lo, hi),
    };
    let ntypes = sim.families.len();
    let mut data = format!(
        "LAMMPS data file for the SH-DEM package, written by shtool export lammps\n\n{} atoms\n{} atom types\n\n",
        sim.bodies.len(),
        ntypes
    );
    for (k, ax) in ["x", "y", "z"].iter().enumerate() {
        let _ = writeln!(data, "{:.17e} {:.17e} {ax}lo {ax}hi", lo[k], hi[k]);
    }
    let _ = write!(data, "\nAtoms # shdem\n\n{atoms}\nVelocities\n\n{vels}");
    files.push(("data.shdem".into(), data));
    // input script
    if sim.settings.lj_pair.is_some() {
        return Err(BadInput(
            "the lj-pair law has no counterpart in the SH-DEM package; use hooke, hertz or volume"
                .into(),
        )
        .into());
    }
    let model = &sim.settings.models[0];
    let rp = hertz_radius(mean_r, mean_r, 0.0);
    let rw = hertz_radius(mean_r, f64::INFINITY, 0.0);
    let (kp, mp) = volume_law(&model.normal, rp).ok_or_else(|| {
        BadInput(
            "the lennard-jones law has no counterpart in the SH-DEM package; use hooke, hertz or volume"
                .into(),
        )
    })?;
    let (kw, mw) = volume_law(&model.normal, rw).expect("same law");
    let shapes: Vec<String> = (1..=ntypes).map(|k| format!("shape-{k:03}.anm")).collect();
    let mut inp = String::new();
    let _ = writeln!(
        inp,
        "# LAMMPS SH-DEM input written by shtool export lammps (parameter mapping: README.txt)"
    );
    // periodic axes of the scene are periodic in LAMMPS too (its box is the scene's domain)
    let per = scene.domain.as_ref().map_or([false; 3], |d| d.periodic);
    let bc: Vec<&str> = per.iter().map(|&p| if p { "p" } else { "f" }).collect();
    let _ = writeln!(inp, "units si\ndimension 3\nboundary {}", bc.join(" "));
    let _ = writeln!(inp, "atom_style shdem {nmax} {nquad} {}", shapes.join(" "));
    let _ = writeln!(inp, "read_data data.shdem");
    for k in 1..=ntypes {
        let _ = writeln!(inp, "set type {k} sh/shape {k}");
    }
    let _ = writeln!(inp, "pair_style shdem");
    let _ = writeln!(inp, "pair_coeff * * {kp:.10e} {mp} {nquad}");
    let g = sim.settings.gravity;
    let gn = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    let _ = writeln!(inp, "fix 1 all nve/sh");
    if gn > 0.0 {
        let _ = writeln!(
            inp,
            "fix 2 all gravity {gn:.10e} vector {:.10e} {:.10e} {:.10e}",
            g[0] / gn,
            g[1] / gn,
            g[2] / gn
        );
    }
    let mut skipped = vec![];
    for (wi, (w, wm)) in sim.settings.walls.iter().enumerate() {
        let mu = sim.settings.models
            [sim.bodies.first().map_or(0, |b| b.material) * sim.settings.nmat + wm]
            .friction;
        let spec = match *w {
            Wall::Plane { point, normal } => {
                let axis = (0..3).find(|&k| (normal[k].abs() - 1.0).abs() < 1e-12);
                axis.map(|k| {
                    let name = ["xplane", "yplane", "zplane"][k];
                    if normal[k] > 0.0 {
                        format!("{name} {:.10e} NULL", point[k])
                    } else {
                        format!("{name} NULL {:.10e}", point[k])
                    }
                })
            }
            Wall::Cylinder {
                point,
                axis,
                radius,
                omega,
            } => ((axis.z.abs() - 1.0).abs() < 1e-12
                && point.x == 0.0
                && point.y == 0.0
                && omega == 0.0)
                .then(|| format!("zcylinder {radius:.10e}")),
        };
        match spec {
            Some(s) => {
                let _ = writeln!(
                    inp,
                    "fix w{} all wall/shdem {kw:.10e} {mw} {nquad} {mu} {s}",
                    wi + 1
                );
            }
            None => skipped.push(wi + 1),
        }
    }
    let _ = writeln!(inp, "compute erot all erotate/shdem");
    let _ = writeln!(inp, "thermo_style custom step ke c_erot pe");
    let _ = writeln!(inp, "thermo {}", scene.simulation.output_every.max(1));
    let _ = writeln!(inp, "timestep {dt:.10e}\nrun {steps}");
    files.push(("in.shdem".into(), inp));
    let mut readme = String::new();
    let _ = writeln!(
        readme,
        "Exported by shtool export lammps for the LAMMPS SH-DEM package (atom_style shdem).\n"
    );
    let _ = writeln!(
        readme,
        "Shapes (orthonormal complex harmonics with the Condon-Shortley phase, n m Re Im, rotated into the principal frame):\n{notes}"
    );
    let _ = writeln!(
        readme,
        "Mapping of the parameters:
  positions x y z      world position of each SH origin (where the shape's r is measured from)
  quatw quati quatj quatk  principal frame -> world (the shapes are written in that frame)
  density              the material's density; the package multiplies it by the shape's volume
  pair_coeff * * k m L Feng's W = k V^m of the overlap volume; shtool's normal law mapped for two
                       spheres of effective radius R* = {rp:.6e} m (V = pi R* d^2):
                       hooke k_h -> k = k_h/(2 pi R*), m = 1; hertz E* -> k = 8/15 E* sqrt(R*)/(pi R*)^(5/4),
                       m = 5/4; volume k, m unchanged. L = {nquad} quadrature rings.
  fix wall/shdem       the same mapping with R* = {rw:.6e} m (a plane), Coulomb mu of the wall material
  timestep, run        shtool's dt and step count

What does not carry over:
  - friction between particles (the package has none) and the tangential spring history;
  - normal damping (restitution): the package's pair style is elastic;
  - wear (Archard, abrasion ladders) and fidelity rules: the package uses one degree per shape;
  - shtool's certified hierarchy levels and node densities (the package integrates over the
    bounding-sphere lens with L rings);
  - the centroid offset: nve/sh integrates the atom position (the SH origin) as the centre of
    mass, while shtool integrates the centroid (offsets above);
  - walls other than axis-aligned planes and a fixed z cylinder about the z axis{}.",
        if skipped.is_empty() {
            String::new()
        } else {
            format!(" (not exported here: walls {skipped:?})")
        }
    );
    files.push(("README.txt".into(), readme));
    Ok(files)
}
