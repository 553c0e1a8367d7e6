//! Discrete-element simulation of SH particles.

pub mod pipeline;
