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
//! [`analysis`] computes what a case reports from the solvers' state (the raceway cavity and
//! its penetration). What a case needs around the solvers — the command line, progress, output
//! schedule, checkpoints and VTK/CSV/PNG output — lives in the separate crate `xdem-app`, so a
//! crate that depends on xdem for the solvers builds no command-line parser or plotting stack.
//! The bundled examples (`cargo run --release --example NAME`) run the paper's cases and the
//! benchmarks with it; `tests/` holds the cross-crate validation.
#![warn(missing_docs)]

pub use xdem_cfd as cfd;
pub use xdem_conversion as conversion;
pub use xdem_core as core;
pub use xdem_coupling as coupling;
pub use xdem_dynamics as dynamics;
/// MPI (OpenMPI through rsmpi): the communicator of the decomposed runs. Feature `mpi`.
#[cfg(feature = "mpi")]
pub use xdem_mpi as mpi;

pub mod analysis;

/// The README's code blocks, compiled and run as doctests (the builder example must keep working).
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
