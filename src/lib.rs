//! shtool: spherical-harmonic particle shapes.

pub mod mesh;
