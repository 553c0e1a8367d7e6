//! Scan → coefficients: preparation, quadrature and least-squares fits, alignment, reports.

pub mod sh;
