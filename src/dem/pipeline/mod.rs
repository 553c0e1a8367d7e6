//! The simulator: rigid bodies and their integrator, scenes, broad phase, walls, the energy
//! ledger, output, restart and export.

/// Broad phase: a cell list on certified bounding spheres.
pub mod broad;
/// Rigid-body integrator: velocity Verlet and NO_SQUISH rotation.
pub mod integrator;
/// series.csv, final.csv, VTK frames.
pub mod output;
/// Periodic boundaries: wrapping, minimum images, a cell list with wrapped cells.
pub mod periodic;
/// The run loop, output cadence and restart files.
pub mod run;
/// Scene files (TOML): parsing and validation.
pub mod scene;
/// From a scene to a simulation: shapes, insertion, materials, time step.
pub mod setup;
/// The simulation state and the step.
pub mod sim;
pub use crate::dem::query::wall;

/// Errors of the simulator.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The scene text is not valid TOML or does not match the format (unknown key, wrong type).
    #[error("{file}: {msg}")]
    SceneSyntax {
        /// The scene file.
        file: String,
        /// What is wrong.
        msg: String,
    },
    /// A scene value is out of range; `key` names it.
    #[error("scene key `{key}`: {msg}")]
    Scene {
        /// The scene key, e.g. `contact.stiffness`.
        key: String,
        /// What is wrong and what to do.
        msg: String,
    },
    /// The initial state is not admissible (overlaps, particles outside the domain).
    #[error("initial state: {0}")]
    Setup(String),
    /// A state became non-finite during the run.
    #[error("non-finite state at step {step}: {msg}")]
    NonFinite {
        /// The step.
        step: u64,
        /// Which value.
        msg: String,
    },
    /// A restart file does not match the scene or cannot be read.
    #[error("restart: {0}")]
    Restart(String),
    /// A file could not be read or written.
    #[error("{path}: {msg}")]
    Io {
        /// The file.
        path: String,
        /// The system's message.
        msg: String,
    },
}
