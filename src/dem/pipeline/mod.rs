//! The simulator: rigid bodies and their integrator, scenes, broad phase, walls, the energy
//! ledger, output, restart and export.

pub mod integrator;
