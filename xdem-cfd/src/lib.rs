//! # xdem-cfd
//!
//! The unstructured finite-volume gas phase of xdem (paper Eqs 16–21), built the way OpenFOAM
//! users expect:
//!
//! - [`mesh`]: polyhedral cells with owner/neighbour face addressing (internal faces first,
//!   owner < neighbour, sorted by owner; then boundary faces in named [`mesh::Patch`]es), face
//!   centres and area vectors from triangle fans, cell centres and volumes from pyramids,
//!   quality statistics and typed errors on broken meshes; generators for graded boxes
//!   ([`mesh::block::BoxMesh`]) and cylinder sectors with an O-grid core and an inlet window
//!   ([`mesh::cylinder::CylinderSector`], with the paper's two geometries as presets); an
//!   OpenFOAM `polyMesh` ASCII reader and writer ([`mesh::polymesh`]).
//! - [`field`] and [`boundary`]: cell-centred scalar and vector fields with per-patch boundary
//!   conditions (fixed value or profile, zero/fixed gradient, inlet–outlet, no-slip, moving
//!   wall, symmetry, empty, translational and rotational cyclic).
//! - [`fvm`] (implicit: `ddt` Euler/backward, `div` upwind/linear/linear-upwind/limited-linear/
//!   van Leer with `bounded`, `laplacian` with non-orthogonal correction, `sp`, `su`) and
//!   [`fvc`] (explicit: Gauss/least-squares/cell-limited `grad`, `div`, `interpolate`,
//!   `sn_grad`, `flux`), assembling an [`matrix::FvMatrix`] that adds and subtracts like the
//!   equations, relaxes, solves and gives `A`, `H`, `H1` and face fluxes.
//! - [`linear`]: faer sparse LU with the symbolic factorisation reused, CG (DIC/Jacobi) and
//!   BiCGStab (DILU/Jacobi) on the face addressing, OpenFOAM's normalised residual,
//!   per-equation tolerances, typed errors on non-convergence and divergence.
//! - [`pimple`]: incompressible PIMPLE/SIMPLE(C) with Rhie–Chow fluxes (including the
//!   transient `ddtCorr` term), behind the [`fluid::FluidSolver`] trait the coupling crate
//!   uses; [`fluid::Exchange`] carries the particle sources.
//! - [`reacting`]: the paper's gas phase (Eqs 16–21): compressible porous PIMPLE with ε_f,
//!   Ergun resistance (Eqs 20–21), enthalpy with pressure work, species transport with mass
//!   sources, ideal-gas mixture thermo from xdem-core (or constant properties), reactor
//!   boundary conditions, standard k–ε with wall functions, Courant sub-stepping, a static
//!   bed's solid temperature (Schumann), a per-step conservation report (mass, elements,
//!   energy) and a checkpoint section that restarts bit for bit.
//! - [`vtk`]: `.vtu` output and `.pvd` time series for ParaView; [`sample`]: probes and the
//!   Ghia et al. cavity data.
//!
//! ## What each solver honours from [`fluid::Exchange`]
//!
//! | solver | ε_f | ∂ε_f/∂t | β (implicit momentum) | explicit momentum | heat | species |
//! |---|---|---|---|---|---|---|
//! | [`pimple::PimpleSolver`] (incompressible) | no | no | yes | yes | no | no |
//! | [`reacting::PorousReactingSolver`] (compressible, porous, multi-species) | yes | yes (switch) | yes | yes | yes | yes |
//!
//! ## Building the porous compressible solver (Eqs 16–21) on this layer
//!
//! Every operator takes its coefficient per cell or per face rather than a constant: `ddt`
//! takes the cell coefficient (pass ε_f ρ for Eqs 16–19), `div` the face flux (pass the
//! superficial mass flux ε_f ρ u·S), `laplacian` the face diffusivity (ε_f μ, ε_f k), and
//! `sp`/`su` per-cell sources (the Ergun terms μ ε_f²/K and C ρ ε_f³|u| of Eqs 17, 20, 21 go
//! into `sp`, the particle heat of Eq. 22 into `su`). `FvMatrix::a`/`h`/`h1`/`flux` work for any
//! such matrix, so a compressible pressure equation (ψ-weighted `ddt(p)` plus
//! `laplacian(ρ ε_f/A, p)`) is assembled from the same pieces.
//!
//! Units are SI throughout: m, m², m³, s, kg, Pa, K; face fluxes of the solvers are mass fluxes
//! (kg/s).
#![warn(missing_docs)]
// Face and cell loops index several parallel arrays (owner, neighbour, weights, coefficients)
// with the same index; iterator zips would hide the addressing the code is about.
#![allow(clippy::needless_range_loop)]

pub mod error;
pub mod mesh;

pub use error::{CfdError, CfdResult};
pub mod boundary;
pub mod field;
pub mod fluid;
pub mod fvc;
pub mod fvm;
pub mod linear;
pub mod matrix;
pub mod parallel;
pub mod pimple;
pub mod reacting;
pub mod sample;
pub mod value;
pub mod vtk;
