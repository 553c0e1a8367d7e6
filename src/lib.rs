//! shtool: spherical-harmonic particle shapes, after Capozza & Hanley (2020), *A hierarchical,
//! spherical harmonic-based approach to simulate abradable, irregularly shaped particles in DEM*,
//! Powder Technology. Equation numbers in the docs are the paper's.
//!
//! Layers (lowest first): [`math`] (SH engine), [`shape`] (particles and measures), [`stats`]
//! (fingerprints) and fitting, with [`io`], [`plot`] and the CLI at the edge.
//! See `docs/architecture.md`.

#[cfg(feature = "cli")]
pub mod cli;
pub mod fit;
pub mod io;
pub mod math;
pub mod mesh;
#[cfg(feature = "plot")]
pub mod plot;
pub mod shape;
pub mod stats;
