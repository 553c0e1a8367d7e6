//! File formats.

pub mod mesh;
