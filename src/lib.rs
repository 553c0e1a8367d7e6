//! shtool: spherical-harmonic particle shapes.
