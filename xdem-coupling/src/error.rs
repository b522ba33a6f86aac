//! The error type of xdem-coupling.

use xdem_core::{CoreError, Real, Vec3};

/// Everything that can go wrong in the coupling closures.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CouplingError {
    /// A bad input value or a non-finite state, reported by the shared checks.
    #[error(transparent)]
    Core(#[from] CoreError),
    /// A closure written for spheres was given a non-spherical particle.
    #[error("the {law} closure is for spheres only, got sphericity = {sphericity}")]
    UnsupportedSphericity {
        /// Name of the closure.
        law: &'static str,
        /// The offending sphericity.
        sphericity: Real,
    },
    /// A closure returned a value that is negative or not finite.
    #[error("the {law} closure returned an invalid {quantity} = {value}")]
    InvalidClosureResult {
        /// Name of the closure.
        law: &'static str,
        /// What was returned (e.g. "drag coefficient").
        quantity: &'static str,
        /// The returned value.
        value: Real,
    },
    /// A particle centre lies outside the mesh (at the start of a run, or lost during it).
    #[error("particle {particle} at ({:.6e}, {:.6e}, {:.6e}) m lies outside the mesh", position.x, position.y, position.z)]
    ParticleOutsideMesh {
        /// Persistent particle id.
        particle: u64,
        /// Its centre, m.
        position: Vec3,
    },
    /// A cell is too small for the chosen void-fraction method.
    #[error(
        "cell {cell} (volume {cell_volume:e} m³) is too small for the {method} void-fraction method: \
         particle {particle} has volume {particle_volume:e} m³ and the method needs cell/particle \
         volume ≥ {minimum_ratio}"
    )]
    CellTooSmall {
        /// Cell index.
        cell: usize,
        /// Its volume, m³.
        cell_volume: Real,
        /// The particle located in it, by persistent id.
        particle: u64,
        /// That particle's volume, m³.
        particle_volume: Real,
        /// The method's name.
        method: &'static str,
        /// The smallest cell-to-particle volume ratio the method supports.
        minimum_ratio: Real,
    },
    /// The gas solver and the conversion model carry different species.
    #[error("species sets differ: the gas solver has {gas:?}, the conversion model {conversion:?}")]
    SpeciesMismatch {
        /// Species names of the gas solver, in its order.
        gas: Vec<String>,
        /// Species names of the conversion model, in its order.
        conversion: Vec<String>,
    },
    /// The coupled world was given a non-spherical body: its void fraction, drag, heat and
    /// mass exchange and conversion are written for spheres.
    #[error(
        "particle {particle} is a non-spherical body; the coupling (void fraction, drag, heat \
         and mass exchange, conversion) is written for spheres"
    )]
    NonSphericalParticle {
        /// Persistent particle id.
        particle: u64,
    },
    /// Two parts of the coupled world disagree on the particles (count or ids).
    #[error("particle sets differ: {reason}")]
    ParticleMismatch {
        /// What differs.
        reason: String,
    },
    /// The ambient gas holds a species the conversion model's mixture does not carry.
    #[error("the ambient gas holds {species}, which the mixture {mixture:?} does not carry")]
    UnknownAmbientSpecies {
        /// The species' name.
        species: String,
        /// The mixture's species names, in its order.
        mixture: Vec<String>,
    },
    /// A DEM particle and its conversion state describe different particles.
    #[error(
        "particle {particle}: the DEM's {quantity} is {dem:e} but its conversion state's is \
         {conversion:e} (SI units)"
    )]
    ParticleDisagreement {
        /// Persistent particle id.
        particle: u64,
        /// What differs ("radius", m, or "mass", kg).
        quantity: &'static str,
        /// The DEM's value.
        dem: Real,
        /// The conversion state's value.
        conversion: Real,
    },
    /// The DEM failed.
    #[error("DEM: {0}")]
    Dynamics(#[from] xdem_dynamics::DemError),
    /// The conversion model failed.
    #[error("conversion: {0}")]
    Conversion(#[from] xdem_conversion::ConversionError),
    /// The gas solver failed.
    #[error("gas solver: {0}")]
    Fluid(#[from] xdem_cfd::CfdError),
    /// The mode saved in a checkpoint is not the parts given to restore it.
    #[error(
        "the checkpoint was written by a world with {checkpoint}, but the restored world has {world}"
    )]
    ModeMismatch {
        /// The parts of the world that wrote the checkpoint.
        checkpoint: crate::world::CouplingParts,
        /// The parts given to [`crate::CoupledWorld::from_checkpoint`].
        world: crate::world::CouplingParts,
    },
    /// A checkpoint section could not be read.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// A coupled world on several ranks cannot do this yet (issue #20): the feature is named.
    #[error("not available on a decomposed coupled world yet: {feature}")]
    NotDecomposed {
        /// What was asked for.
        feature: String,
    },
    /// The decomposition of a coupled world does not fit its parts (the gas's sub-domain, the
    /// communicator).
    #[error("decomposition: {reason}")]
    Decomposition {
        /// What does not fit.
        reason: String,
    },
    /// The communication between ranks failed, or another rank failed (its message).
    #[error("communication: {0}")]
    Comm(#[from] xdem_core::comm::CommError),
    /// A root could not be bracketed (the residual never changed sign).
    #[error("could not bracket the root for {quantity}: residual keeps its sign up to {upper}")]
    NoBracket {
        /// What was being solved for.
        quantity: &'static str,
        /// The largest argument tried.
        upper: Real,
    },
}
