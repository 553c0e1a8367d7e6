//! shtool: spherical-harmonic particle shapes, after Capozza & Hanley (2020), *A hierarchical,
//! spherical harmonic-based approach to simulate abradable, irregularly shaped particles in DEM*,
//! Powder Technology. Equation numbers in the docs are the paper's.
//!
//! A particle is r(θ, φ) = Σ c_n^m Y_n^m about an origin (Eq. 1–4), with real orthonormal
//! harmonics without the Condon–Shortley phase, θ the polar angle from +z and φ the azimuth from
//! +x, in radians (`docs/conventions.md`).
//!
//! # Examples
//!
//! Read a particle and measure it (the paths are relative to the crate root, where `data/`
//! holds files written by shtool):
//!
//! ```
//! use shtool::api::*;
//!
//! let p = Particle::read("data/ellipsoid-1-2-5.json")?;
//! // the ellipsoid with semi-axes 1, 2, 5 mm: V = 4π/3 · 1 · 2 · 5
//! let v = p.volume();
//! assert!((v - 4.0 / 3.0 * std::f64::consts::PI * 10.0).abs() < 1e-3 * v);
//!
//! let m = p.measure(&MeasureOptions::default())?;
//! assert!((m.volume - v).abs() < 1e-9 * v);
//! assert!(m.sphericity < 1.0);
//! # Ok::<(), shtool::Error>(())
//! ```
//!
//! The bounding hierarchy S_K of Eq. 5–6 (each truncation scaled to enclose the next), and the
//! abrasion curve of Eq. 12–13:
//!
//! ```
//! use shtool::api::*;
//!
//! let p = Particle::read("data/samples/sample-00001.json")?;
//! let n = p.degree(); // 30
//! let h = p.hierarchy(&[0, 8, 20])?;
//! // the particle's own degree closes the chain, with S_N = 1
//! let degrees: Vec<usize> = h.levels.iter().map(|l| l.degree).collect();
//! assert_eq!(degrees, [0, 8, 20, n]);
//! assert!(h.levels.windows(2).all(|w| w[0].scale >= w[1].scale));
//! assert_eq!(h.levels[3].scale, 1.0);
//!
//! let curve = p.abrasion_curve(&AbrasionOptions::default())?;
//! // rows from K = N down to 0; each truncation fits inside the particle, so loses mass
//! let first = &curve.rows[0];
//! let last = curve.rows.last().unwrap();
//! assert_eq!((first.degree, last.degree), (n, 0));
//! assert!(last.mass_fraction < 1.0 && last.scale <= 1.0);
//! # Ok::<(), shtool::Error>(())
//! ```
//!
//! Fit a scan (a mesh or point cloud file) and keep the particle:
//!
//! ```
//! use shtool::api::*;
//!
//! let opts = FitOptions { degree: 12, ..Default::default() };
//! let fit = shtool::api::fit_file("data/grain.stl", &opts)?;
//! let p = fit.particle()?;
//! assert_eq!(p.degree(), 12);
//! // the fitted surface stays close to the mesh's vertices
//! assert!(fit.meta.residuals.rms < 0.02 * p.coeffs().a(0, 0));
//! # Ok::<(), shtool::Error>(())
//! ```
//!
//! A statistical fingerprint of a population, and new particles drawn from it:
//!
//! ```
//! use shtool::api::*;
//!
//! let particles = (1..=5)
//!     .map(|i| Particle::read(format!("data/samples/sample-{i:05}.json")))
//!     .collect::<Result<Vec<_>, _>>()?;
//! let fp = Fingerprint::build(&particles, &BuildOptions::default())?;
//! assert_eq!((fp.count, fp.degree), (5, particles[0].degree()));
//!
//! let drawn = fp.sample(3, 42)?;
//! assert_eq!(drawn.len(), 3);
//! // the same seed gives the same particles
//! assert_eq!(drawn, fp.sample(3, 42)?);
//! # Ok::<(), shtool::Error>(())
//! ```
//!
//! # Layers
//!
//! Lowest first: [`math`] (the SH engine; nothing about particles), [`mesh`] (triangle meshes
//! and point clouds) and [`shape`] (particles and measures), [`fit`] and [`stats`]
//! (fingerprints), then [`io`], [`api`], `plot` and `cli` at the edge. A module uses only its
//! own layer and those below (`docs/architecture.md`).
//!
//! # Features
//!
//! * `cli` (default): the `shtool` command line (clap, indicatif, anyhow) and `plot`;
//! * `plot`: SVG and PNG plots (resvg).
//!
//! A library user who needs neither depends on shtool with `default-features = false`.

#![warn(missing_docs)]

pub mod api;
#[cfg(feature = "cli")]
pub mod cli;
pub mod dem;
pub mod fit;
pub mod io;
pub mod math;
pub mod mesh;
#[cfg(feature = "plot")]
pub mod plot;
pub mod shape;
pub mod stats;

pub use api::Error;
