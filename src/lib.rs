//! # xdem
//!
//! Coupled Euler–Lagrange simulation of reacting granular beds, after the eXtended Discrete
//! Element Method: DEM for the particles, a resolved one-dimensional heat/mass/reaction model
//! inside every particle, and a finite-volume porous compressible gas phase, coupled every step.
//!
//! This umbrella crate re-exports the five member crates under short names:
//!
//! | module | crate | what it holds |
//! |---|---|---|
//! | [`core`] | `xdem-core` | numeric aliases, time stepping, constants, species and mixture thermo, materials, errors |
//! | [`dynamics`] | `xdem-dynamics` | particle sets, contact models, neighbour search, walls, integration (paper Eqs 13–15) |
//! | [`conversion`] | `xdem-conversion` | radial heat, mass and reaction model inside each particle (Eqs 1–12) |
//! | [`cfd`] | `xdem-cfd` | unstructured finite-volume gas phase (Eqs 16–21) |
//! | [`coupling`] | `xdem-coupling` | void fraction, drag, heat and mass exchange, the coupled step (Eq. 22) |
//!
//! [`run`] holds what a case needs around the solvers: the shared command line, a progress
//! bar, VTK/CSV/PNG output and the raceway analysis. The bundled examples
//! (`cargo run --release --example NAME`) run the paper's cases and the benchmarks with it;
//! `tests/` holds the cross-crate validation.
#![warn(missing_docs)]

pub use xdem_cfd as cfd;
pub use xdem_conversion as conversion;
pub use xdem_core as core;
pub use xdem_coupling as coupling;
pub use xdem_dynamics as dynamics;

pub mod run;
