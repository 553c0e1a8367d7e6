//! Plots, written by hand as SVG (no plotting crate): [`line`] draws stacked line-plot panels
//! with labelled axes, ticks, a legend and an optional second y axis; [`hist`] draws histograms
//! side by side. PNG is not produced: callers report a clear error and suggest SVG.

pub mod hist;
pub mod line;

pub use line::{Axis, Figure, Panel, Series};
