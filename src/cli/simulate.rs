//! `shtool simulate SCENE.toml --out DIR [--restart-every N]` and
//! `shtool simulate --restart DIR/restart-NNNNNNNNN.json --out DIR2`.

use super::exit::BadInput;
use super::population::{refuse_overwrite, stats_error};
use super::shape_common::load_particle;
use crate::dem::pipeline::SimError;
use crate::dem::pipeline::run::{RunOptions, read_restart, run};
use crate::dem::pipeline::scene::Scene;
use crate::dem::pipeline::setup::{Loaded, build, parse_final_csv};
use crate::shape::Particle;
use crate::stats::fingerprint::Fingerprint;
use crate::stats::sample::{SampleOptions, Source, sample};
use anyhow::{Context, Result, bail};
use clap::Args;
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};

/// Run a DEM simulation described by a scene file.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Scene file (TOML, see docs/scenes.md); not needed with --restart.
    #[arg(required_unless_present = "restart")]
    pub scene: Option<PathBuf>,
    /// Output folder: series.csv, frames.pvd + frame-*.vtu, final.csv, restart-*.json.
    #[arg(long, short = 'o', alias = "output")]
    pub out: PathBuf,
    /// Write a restart file every N steps.
    #[arg(long, value_name = "N")]
    pub restart_every: Option<u64>,
    /// Continue from a restart file to the scene's end.
    #[arg(long, value_name = "FILE", conflicts_with = "scene")]
    pub restart: Option<PathBuf>,
    /// Stop after this step (the run can be continued from a restart file).
    #[arg(long, value_name = "STEP")]
    pub stop_at: Option<u64>,
    /// Replace the output files of an earlier run in --out (without it a folder holding any
    /// series.csv, final.csv, frames.pvd, frame-*.vtu or restart-*.json is refused).
    #[arg(long)]
    pub force: bool,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Whether `name` is one of the files a run writes: `series.csv`, `final.csv`, `frames.pvd`,
/// `frame-*.vtu`, `restart-*.json`.
fn is_run_output(name: &str) -> bool {
    matches!(name, "series.csv" | "final.csv" | "frames.pvd")
        || (name.starts_with("frame-") && name.ends_with(".vtu"))
        || (name.starts_with("restart-") && name.ends_with(".json"))
}

/// The files of an earlier run in `dir` (sorted; empty if `dir` does not exist).
fn earlier_outputs(dir: &Path) -> Result<Vec<PathBuf>> {
    let rd = match std::fs::read_dir(dir) {
        Ok(rd) => rd,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(vec![]),
        Err(e) => {
            return Err(e).with_context(|| format!("reading the output folder {}", dir.display()));
        }
    };
    let mut found = vec![];
    for e in rd {
        let e = e.with_context(|| format!("reading the output folder {}", dir.display()))?;
        if is_run_output(&e.file_name().to_string_lossy()) {
            found.push(e.path());
        }
    }
    found.sort();
    Ok(found)
}

/// Refuse an output folder that holds files of an earlier run (exit 5), unless `force`; with
/// `force`, say how many of them this run may leave behind (it rewrites only its own steps'
/// frames and restart files).
fn refuse_earlier_run(dir: &Path, force: bool) -> Result<()> {
    let found = earlier_outputs(dir)?;
    let Some(first) = found.first() else {
        return Ok(());
    };
    if !force {
        eprintln!(
            "{} holds {} output file(s) of an earlier run (series.csv, final.csv, frames.pvd, frame-*.vtu, restart-*.json)",
            dir.display(),
            found.len()
        );
        refuse_overwrite(first, false)?;
    }
    eprintln!(
        "warning: --force: replacing the outputs in {}; of its {} earlier file(s), frames and restart files of steps this run does not write are left as they are",
        dir.display(),
        found.len()
    );
    Ok(())
}

/// CLI error of a simulation error (scene and set-up errors are invalid input, exit 3).
pub(crate) fn sim_error(e: SimError) -> anyhow::Error {
    match e {
        SimError::Io { .. } | SimError::NonFinite { .. } => anyhow::anyhow!(e.to_string()),
        other => BadInput(other.to_string()).into(),
    }
}

/// The text of the file a scene key names; an error names the key and the file.
fn read_keyed(path: &Path, key: &str) -> Result<String> {
    std::fs::read_to_string(path).map_err(|err| {
        BadInput(format!(
            "scene key `{key}`: cannot read {}: {err}",
            path.display()
        ))
        .into()
    })
}

/// Load every `[[particles]]` entry's shapes (files relative to `dir`).
pub(crate) fn load(scene: &Scene, dir: &Path) -> Result<Vec<Loaded>> {
    let mut out = vec![];
    for (i, e) in scene.particles.iter().enumerate() {
        if let Some(s) = &e.shape {
            let path = dir.join(s);
            if !path.exists() {
                return Err(BadInput(format!(
                    "scene key `particles[{i}].shape`: shape file {} does not exist",
                    path.display()
                ))
                .into());
            }
            let p = load_particle(&path, None).with_context(|| {
                format!("scene key `particles[{i}].shape` ({})", path.display())
            })?;
            out.push(Loaded::One(p));
        } else if let Some(f) = &e.fingerprint {
            let path = dir.join(f);
            let text = read_keyed(&path, &format!("particles[{i}].fingerprint"))?;
            let fp = Fingerprint::from_json(&text).map_err(|err| {
                BadInput(format!(
                    "scene key `particles[{i}].fingerprint`: {} is not a usable fingerprint: {err}",
                    path.display()
                ))
            })?;
            let opts = SampleOptions {
                count: e.count.unwrap_or(1),
                seed: scene.simulation.seed.wrapping_add(i as u64),
                random_orientation: e.random_orientation,
                max_attempts: 1000,
                threads: scene.simulation.threads,
            };
            let (drawn, _) = sample(&Source::Fingerprint(&fp), &opts).map_err(stats_error)?;
            let ps = drawn
                .into_iter()
                .map(|d| Particle::new(d.coeffs, [0.0; 3]))
                .collect::<Result<Vec<_>, _>>()?;
            match &e.poses {
                None => out.push(Loaded::Many(ps)),
                Some(pf) => {
                    let path = dir.join(pf);
                    let text = read_keyed(&path, &format!("particles[{i}].poses"))?;
                    let rows = parse_final_csv(&text).map_err(|err| {
                        BadInput(format!(
                            "scene key `particles[{i}].poses`: {}: {err}",
                            path.display()
                        ))
                    })?;
                    out.push(Loaded::Posed(ps, rows));
                }
            }
        }
    }
    Ok(out)
}

/// Runs `shtool simulate`: reads the scene (or a restart file), runs it and writes the outputs.
pub fn run_cli(a: SimulateArgs) -> Result<()> {
    let (scene_text, scene_dir, scene_file, snapshot) = if let Some(r) = &a.restart {
        let rf = read_restart(r).map_err(sim_error)?;
        for c in rf.caveats() {
            eprintln!("warning: restart file {}: {c}", r.display());
        }
        (
            rf.scene_text,
            PathBuf::from(rf.scene_dir),
            rf.scene_file,
            Some(rf.snapshot),
        )
    } else {
        let path = a.scene.clone().expect("clap: scene or restart");
        let text = std::fs::read_to_string(&path)
            .map_err(|e| BadInput(format!("cannot read scene {}: {e}", path.display())))?;
        let dir = path
            .parent()
            .map(|p| {
                if p.as_os_str().is_empty() {
                    Path::new(".")
                } else {
                    p
                }
            })
            .unwrap_or(Path::new("."))
            .to_path_buf();
        let dir = std::fs::canonicalize(&dir).unwrap_or(dir);
        (text, dir, path.display().to_string(), None)
    };
    let scene = Scene::from_toml(&scene_text, &scene_file).map_err(sim_error)?;
    refuse_earlier_run(&a.out, a.force)?;
    let c0 = process_cpu_seconds();
    let loaded = load(&scene, &scene_dir)?;
    let t0 = std::time::Instant::now();
    let (mut sim, report) = build(&scene, loaded).map_err(sim_error)?;
    let setup_seconds = t0.elapsed().as_secs_f64();
    if let Some(s) = &snapshot {
        sim.restore(s).map_err(sim_error)?;
        if s.step > sim.settings.steps {
            bail!(BadInput(format!(
                "the restart file is at step {} beyond the scene's {} steps",
                s.step, sim.settings.steps
            )));
        }
    }
    let setup_cpu_seconds = process_cpu_seconds() - c0;
    eprintln!(
        "{} particles, dt = {:.3e} s (critical {:.3e} s), {} steps, set-up {:.1} s ({:.1} s CPU incl. drawing)",
        report.particles,
        report.dt,
        report.critical_dt,
        report.steps,
        setup_seconds,
        setup_cpu_seconds
    );
    let sc = &scene.simulation;
    let opts = RunOptions {
        out: a.out.clone(),
        output_every: sc.output_every,
        frame_every: sc.frame_every.unwrap_or(sc.output_every),
        display_rings: sc.display_rings,
        restart_every: a.restart_every,
        stop_at: a.stop_at,
        scene_text: scene_text.clone(),
        scene_dir: scene_dir.display().to_string(),
        scene_file,
    };
    let start_step = sim.step;
    let pb = if std::io::stderr().is_terminal() {
        let pb = indicatif::ProgressBar::new(report.steps);
        pb.set_style(
            indicatif::ProgressStyle::with_template(
                "simulate [{bar:40}] {pos}/{len} steps, {per_sec}, {eta} left",
            )
            .expect("template")
            .progress_chars("=> "),
        );
        pb.set_position(start_step);
        pb
    } else {
        indicatif::ProgressBar::hidden()
    };
    let t1 = std::time::Instant::now();
    // per-step wall and process CPU times (all threads), for the medians of the summary
    let todo = opts.stop_at.unwrap_or(report.steps).min(report.steps);
    let mut step_wall = Vec::with_capacity(todo.saturating_sub(start_step) as usize);
    let mut step_cpu = Vec::with_capacity(step_wall.capacity());
    let (mut last_wall, mut last_cpu) = (std::time::Instant::now(), process_cpu_seconds());
    run(&mut sim, &opts, |s, _| {
        let (w, c) = (std::time::Instant::now(), process_cpu_seconds());
        step_wall.push((w - last_wall).as_secs_f64());
        step_cpu.push(c - last_cpu);
        (last_wall, last_cpu) = (w, c);
        if s % 16 == 0 {
            pb.set_position(s);
        }
    })
    .map_err(sim_error)?;
    pb.finish_and_clear();
    let secs = t1.elapsed().as_secs_f64();
    let steps = sim.step - start_step;
    let (med_wall, med_cpu) = (median(&mut step_wall), median(&mut step_cpu));
    // `median` sorted them: the spread of the per-step times (which steps are the costly ones)
    let spread = |v: &[f64]| {
        serde_json::json!({
            "p10": quantile_sorted(v, 0.1),
            "p90": quantile_sorted(v, 0.9),
            "max": v.last().copied().unwrap_or(0.0),
        })
    };
    let row = sim.row();
    let summary = serde_json::json!({
        "particles": sim.bodies.len(),
        "steps": steps,
        "dt": report.dt,
        "critical_dt": report.critical_dt,
        "seconds": secs,
        "setup_seconds": setup_seconds,
        "setup_cpu_seconds": setup_cpu_seconds,
        "particle_steps_per_second": (sim.bodies.len() as f64 * steps as f64) / secs.max(1e-12),
        "median_step_seconds": med_wall,
        "median_step_cpu_seconds": med_cpu,
        "step_seconds_spread": spread(&step_wall),
        "step_cpu_seconds_spread": spread(&step_cpu),
        "final_total_energy": row.total,
        "contacts": row.contacts,
        "outside": row.outside,
        "out": a.out.display().to_string(),
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        eprintln!(
            "{} steps in {:.2} s ({:.3e} particle-steps/s; median step {:.3e} s wall, {:.3e} s CPU of all threads); output in {}",
            steps,
            secs,
            summary["particle_steps_per_second"].as_f64().unwrap_or(0.0),
            med_wall,
            med_cpu,
            a.out.display()
        );
    }
    Ok(())
}

/// CPU time of the whole process (all threads), in seconds.
fn process_cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid pointer to a timespec; CLOCK_PROCESS_CPUTIME_ID is supported on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64
}

/// Median of the values (0 when there are none); sorts them.
/// The `q`-quantile (0 ≤ q ≤ 1) of sorted `v`, nearest rank; 0 for an empty slice.
fn quantile_sorted(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let i = ((q * (v.len() - 1) as f64).round() as usize).min(v.len() - 1);
    v[i]
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}
