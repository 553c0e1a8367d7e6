//! Hand-written SVG plots.

pub mod hist;
