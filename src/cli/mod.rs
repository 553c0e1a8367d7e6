//! The command line. (Stats branch wiring; the lead owns this file.)

pub mod compare;
pub mod fingerprint;
pub mod population;
pub mod sample;
