//! # xdem-core
//!
//! The vocabulary every xdem crate shares:
//!
//! - numeric aliases over [`nalgebra`] ([`Real`], [`Vec3`], [`Point3`], [`UnitQuat`], [`Mat3`]);
//! - time-step bookkeeping ([`TimeStep`]);
//! - physical constants ([`constants`]);
//! - gas species with NASA 7-coefficient thermodynamics and kinetic-theory transport data
//!   ([`species`]) and the ideal-gas mixture built from them ([`mixture`]);
//! - solid material properties with the paper's Table 1 coke as a preset ([`material`]);
//! - checkpoint files: a versioned, checksummed container each crate adds its section to
//!   ([`checkpoint`]);
//! - the error kinds the crates share ([`error`]) and the input checks that produce them
//!   ([`validate`]);
//! - the communication seam of decomposed runs ([`comm`]: one trait, a single-rank and an
//!   in-process implementation; MPI's is in the crate `xdem-mpi`).
//!
//! All quantities are SI: metres, kilograms, seconds, kelvin, pascals, joules, moles.
#![warn(missing_docs)]

pub mod checkpoint;
pub mod comm;
pub mod constants;
pub mod error;
pub mod material;
pub mod mixture;
pub mod run_progress;
pub mod species;
pub mod time;
pub mod validate;

pub use error::{CoreError, Location};
pub use material::{ContactProperties, SolidMaterial, ThermalProperties};
pub use mixture::{GasMixture, MixtureProperties};
pub use run_progress::{RunFailure, RunProgress};
pub use species::{Element, Species};
pub use time::TimeStep;

/// The floating-point type used throughout xdem.
pub type Real = f64;
/// A 3-vector of [`Real`] (velocities, forces, displacements).
pub type Vec3 = nalgebra::Vector3<Real>;
/// A point in 3-D space (positions).
pub type Point3 = nalgebra::Point3<Real>;
/// A unit quaternion (orientations of rigid bodies).
pub type UnitQuat = nalgebra::UnitQuaternion<Real>;
/// A 3×3 matrix (inertia tensors, rotation matrices, stress).
pub type Mat3 = nalgebra::Matrix3<Real>;

/// Re-export of the linear-algebra crate the aliases are built on, so downstream crates use the
/// same version.
pub use nalgebra;
