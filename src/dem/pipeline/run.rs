//! Running a simulation to the scene's end with its outputs under one folder: `series.csv`,
//! `frames.pvd` + `frame-NNNNNNNNN.vtu`, `final.csv`, and restart files
//! `restart-NNNNNNNNN.json` every `restart_every` steps.
//!
//! A restart file holds the scene text and folder (so the shapes load the same way), the
//! complete dynamic state (f64 values printed so that they read back to the same bits),
//! the forces at the saved positions, the contact history of every pair and wall contact, and
//! the ledger. Continuing from it repeats the uninterrupted run bit for bit.

use super::SimError;
use super::output::{SERIES_HEADER, display_mesh, final_csv, pvd, series_line, vtu};
use super::sim::{Simulation, Snapshot};
use serde::{Deserialize, Serialize};
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Format tag of restart files.
pub const RESTART_FORMAT: &str = "shtool-dem-restart";
/// Format version written; files of a higher version are refused.
pub const RESTART_VERSION: u32 = 1;

/// A restart file.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RestartFile {
    /// Format name of the file.
    pub format: String,
    /// Format version.
    pub version: u32,
    /// The scene as written, and the folder its relative paths are resolved in.
    pub scene_text: String,
    /// Folder the scene's relative paths are resolved in.
    pub scene_dir: String,
    /// The scene file, as given.
    pub scene_file: String,
    /// The state to continue from.
    pub snapshot: Snapshot,
    /// The shtool version that wrote the file (absent before session 12). A continuation is
    /// bit-identical to the uninterrupted run only on the build that wrote it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub written_by: Option<String>,
}

impl RestartFile {
    /// What a continuation from this file cannot promise, one line each (empty: nothing):
    /// a file without the time step it was written with (before session 10) or from another
    /// shtool version.
    pub fn caveats(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.snapshot.dt.is_none() {
            out.push("it records no time step (written before session 10): the scene's step is used unchecked; with dt = \"auto\" it may differ from the one the file was written with".to_string());
        }
        match &self.written_by {
            Some(v) if v == env!("CARGO_PKG_VERSION") => {}
            Some(v) => out.push(format!("it was written by shtool {v}, this is {}: the continuation need not repeat the uninterrupted run bit for bit", env!("CARGO_PKG_VERSION"))),
            None => out.push("it does not say which shtool wrote it (before session 12): the continuation repeats the uninterrupted run bit for bit only on the build that wrote it".to_string()),
        }
        out
    }
}

/// Options of [`run`].
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Output folder.
    pub out: PathBuf,
    /// Steps between rows of series.csv.
    pub output_every: u64,
    /// Steps between VTK frames (0: none).
    pub frame_every: u64,
    /// Rings of latitude of the display meshes.
    pub display_rings: usize,
    /// Steps between restart files.
    pub restart_every: Option<u64>,
    /// Stop after this step (for tests of restarts); `None`: the scene's end.
    pub stop_at: Option<u64>,
    /// The scene text (stored in restart files).
    pub scene_text: String,
    /// Folder the scene's relative paths are resolved in.
    pub scene_dir: String,
    /// The scene file, as given.
    pub scene_file: String,
}

fn io_err(path: &Path, e: std::io::Error) -> SimError {
    SimError::Io {
        path: path.display().to_string(),
        msg: e.to_string(),
    }
}

fn write(path: &Path, text: &str) -> Result<(), SimError> {
    std::fs::write(path, text).map_err(|e| io_err(path, e))
}

/// Read a restart file.
pub fn read_restart(path: &Path) -> Result<RestartFile, SimError> {
    let text = std::fs::read_to_string(path).map_err(|e| io_err(path, e))?;
    let r: RestartFile = serde_json::from_str(&text)
        .map_err(|e| SimError::Restart(format!("{}: not a restart file: {e}", path.display())))?;
    if r.format != RESTART_FORMAT {
        return Err(SimError::Restart(format!(
            "{}: format `{}` is not `{RESTART_FORMAT}`",
            path.display(),
            r.format
        )));
    }
    if r.version > RESTART_VERSION {
        return Err(SimError::Restart(format!(
            "{}: restart format version {} is newer than this shtool reads ({RESTART_VERSION}); continue it with the shtool that wrote it{}",
            path.display(),
            r.version,
            r.written_by
                .as_ref()
                .map(|v| format!(" ({v})"))
                .unwrap_or_default()
        )));
    }
    Ok(r)
}

/// Run from the simulation's current step to the end; `progress(step, total)` is called after
/// every step.
pub fn run(
    sim: &mut Simulation,
    opts: &RunOptions,
    mut progress: impl FnMut(u64, u64),
) -> Result<(), SimError> {
    std::fs::create_dir_all(&opts.out).map_err(|e| io_err(&opts.out, e))?;
    let total = sim.settings.steps;
    let end = opts.stop_at.unwrap_or(total).min(total);
    let series_path = opts.out.join("series.csv");
    let mut series = std::io::BufWriter::new(
        std::fs::File::create(&series_path).map_err(|e| io_err(&series_path, e))?,
    );
    writeln!(series, "{SERIES_HEADER}").map_err(|e| io_err(&series_path, e))?;
    let meshes_for = |sim: &Simulation| -> Vec<_> {
        (0..sim.bodies.len())
            .map(|i| display_mesh(sim, i, opts.display_rings))
            .collect()
    };
    let mut meshes = if opts.frame_every > 0 {
        meshes_for(sim)
    } else {
        vec![]
    };
    let mut degrees: Vec<usize> = sim.bodies.iter().map(|b| b.phys_degree).collect();
    let mut frames: Vec<(f64, String)> = vec![];
    let emit = |sim: &Simulation,
                series: &mut std::io::BufWriter<std::fs::File>,
                frames: &mut Vec<(f64, String)>,
                meshes: &mut Vec<_>,
                degrees: &mut Vec<usize>|
     -> Result<(), SimError> {
        if sim.step.is_multiple_of(opts.output_every) {
            writeln!(series, "{}", series_line(&sim.row())).map_err(|e| io_err(&series_path, e))?;
            // each row reaches the file at once: a long run stopped early keeps its series
            series.flush().map_err(|e| io_err(&series_path, e))?;
        }
        if opts.frame_every > 0 && sim.step.is_multiple_of(opts.frame_every) {
            let now: Vec<usize> = sim.bodies.iter().map(|b| b.phys_degree).collect();
            if now != *degrees {
                *meshes = meshes_for(sim);
                *degrees = now;
            }
            let name = format!("frame-{:09}.vtu", sim.step);
            write(&opts.out.join(&name), &vtu(sim, meshes))?;
            frames.push((sim.step as f64 * sim.settings.dt, name));
            write(&opts.out.join("frames.pvd"), &pvd(frames))?;
        }
        Ok(())
    };
    emit(sim, &mut series, &mut frames, &mut meshes, &mut degrees)?;
    while sim.step < end {
        sim.advance()?;
        emit(sim, &mut series, &mut frames, &mut meshes, &mut degrees)?;
        if let Some(every) = opts.restart_every
            && sim.step.is_multiple_of(every)
        {
            let r = RestartFile {
                format: RESTART_FORMAT.into(),
                version: RESTART_VERSION,
                scene_text: opts.scene_text.clone(),
                scene_dir: opts.scene_dir.clone(),
                scene_file: opts.scene_file.clone(),
                snapshot: sim.snapshot(),
                written_by: Some(env!("CARGO_PKG_VERSION").to_string()),
            };
            let text = serde_json::to_string(&r)
                .map_err(|e| SimError::Restart(format!("cannot serialise: {e}")))?;
            write(
                &opts.out.join(format!("restart-{:09}.json", sim.step)),
                &text,
            )?;
        }
        progress(sim.step, total);
    }
    series.flush().map_err(|e| io_err(&series_path, e))?;
    write(&opts.out.join("final.csv"), &final_csv(sim))?;
    Ok(())
}
