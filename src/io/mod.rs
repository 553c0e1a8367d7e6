//! File formats.

pub mod fitfile;
pub mod mesh;
