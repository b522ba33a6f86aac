//! The error type of xdem-dynamics.

use xdem_core::comm::CommError;
use xdem_core::{CoreError, Real};

/// Everything that can go wrong in the DEM: bad input, unsafe time steps, non-finite state.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DemError {
    /// A shared error kind (invalid parameter, non-finite value, length mismatch).
    #[error(transparent)]
    Core(#[from] CoreError),
    /// A property of a particle being added is out of range (radius, mass, density, NaN).
    #[error("particle {id}: invalid `{quantity}` = {value}: expected {expected}")]
    InvalidParticle {
        /// Persistent id the particle would have had.
        id: u64,
        /// Which property.
        quantity: &'static str,
        /// The offending value.
        value: Real,
        /// What would have been accepted.
        expected: &'static str,
    },
    /// A particle being added overlaps an existing (or another new) particle by more than the
    /// tolerance.
    #[error("particle {id} overlaps particle {other} by {overlap} m (tolerance {tolerance} m)")]
    Overlap {
        /// Id of the particle being added.
        id: u64,
        /// Id of the particle it overlaps.
        other: u64,
        /// Overlap depth r₁ + r₂ − |x₁ − x₂|, m.
        overlap: Real,
        /// The admissible overlap, m.
        tolerance: Real,
    },
    /// A material index does not exist in the material table.
    #[error("particle or wall refers to material {index}, but the table has {count} materials")]
    UnknownMaterial {
        /// The index used.
        index: usize,
        /// Number of materials in the table.
        count: usize,
    },
    /// The time step exceeds the admissible fraction of a stability limit.
    #[error(
        "time step {dt} s exceeds {fraction} of the {criterion} time {limit} s; \
         reduce dt or set `DemParams::time_step_limits.allow_unsafe`"
    )]
    UnsafeTimeStep {
        /// Requested time step, s.
        dt: Real,
        /// Which criterion ("Rayleigh", "Hertz", "linear contact" or a user law's own name).
        criterion: &'static str,
        /// The critical time, s.
        limit: Real,
        /// The admissible fraction of it.
        fraction: Real,
    },
    /// Boundary conditions that cannot be combined or are geometrically inconsistent.
    #[error("invalid boundary setup: {0}")]
    InvalidBoundary(String),
    /// A shape that cannot be built or integrated (degenerate hull, unsupported clump).
    #[error("invalid shape: {0}")]
    InvalidShape(String),
    /// A mesh file that cannot be opened or parsed.
    #[error("cannot read mesh file `{path}`: {message}")]
    MeshFile {
        /// The path (or name) of the file.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// Random insertion could not place the requested particles.
    #[error("insertion placed {placed} of {requested} particles after {attempts} attempts")]
    InsertionIncomplete {
        /// Particles placed.
        placed: usize,
        /// Particles requested.
        requested: usize,
        /// Attempts made.
        attempts: usize,
    },
    /// A domain decomposition that cannot be built (bad domain box, a grid that does not have
    /// one sub-domain per rank, more sub-domains than cells of the interaction cut-off fit).
    #[error("cannot decompose the domain over {ranks} ranks: {reason}")]
    InvalidDecomposition {
        /// Ranks asked for.
        ranks: usize,
        /// What is wrong, with the values.
        reason: String,
    },
    /// A particle outside every sub-domain of a decomposition.
    #[error("particle {id} at {position:?} m is outside the decomposed domain [{lo:?}, {hi:?}] m")]
    OutsideDomain {
        /// The particle's id.
        id: u64,
        /// Its position, m.
        position: [Real; 3],
        /// The domain's lower corner, m.
        lo: [Real; 3],
        /// The domain's upper corner, m.
        hi: [Real; 3],
    },
    /// A decomposed run's communication failed, or another rank failed (the error names it).
    #[error(transparent)]
    Comm(#[from] CommError),
    /// Settling did not bring the kinetic energy below the threshold in the allowed steps.
    #[error(
        "bed not settled after {steps} steps: kinetic energy {kinetic_energy} J > {threshold} J"
    )]
    NotSettled {
        /// Steps run.
        steps: u64,
        /// Kinetic energy at the end, J.
        kinetic_energy: Real,
        /// The threshold, J.
        threshold: Real,
    },
}
