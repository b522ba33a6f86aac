//! Error kinds shared by the xdem crates.
//!
//! Every crate wraps [`CoreError`] in its own error enum (with `#[from]`), so a bad input anywhere
//! reports the parameter name and value, and a non-finite state reports where it appeared.

use crate::Real;
use std::fmt;

/// Where in a simulation something happened: the particle, cell, patch or species concerned.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// A particle, by its persistent id.
    Particle(u64),
    /// A finite-volume cell, by index.
    Cell(usize),
    /// A radial cell `cell` inside particle `particle` (conversion grid).
    ParticleCell {
        /// Persistent particle id.
        particle: u64,
        /// Radial cell index, 0 at the centre.
        cell: usize,
    },
    /// A boundary patch, by name.
    Patch(String),
    /// A gas species, by name.
    Species(String),
    /// Anything else, described in words.
    Other(String),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Particle(id) => write!(f, "particle {id}"),
            Location::Cell(c) => write!(f, "cell {c}"),
            Location::ParticleCell { particle, cell } => {
                write!(f, "radial cell {cell} of particle {particle}")
            }
            Location::Patch(p) => write!(f, "patch `{p}`"),
            Location::Species(s) => write!(f, "species {s}"),
            Location::Other(s) => f.write_str(s),
        }
    }
}

/// The error kinds every crate shares.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CoreError {
    /// A parameter has a value outside its admissible range.
    #[error("invalid parameter `{name}` = {value}: expected {expected}")]
    InvalidParameter {
        /// Parameter name, as the user wrote it (struct field or argument).
        name: String,
        /// The offending value.
        value: Real,
        /// What would have been accepted, in words (e.g. "a value in (0, 1)").
        expected: String,
    },
    /// A parameter of a particular object (particle, cell, patch) has an inadmissible value.
    #[error("invalid `{name}` = {value} at {location}: expected {expected}")]
    InvalidValueAt {
        /// Quantity name.
        name: String,
        /// The offending value.
        value: Real,
        /// Where it was found.
        location: Location,
        /// What would have been accepted.
        expected: String,
    },
    /// A NaN or infinity appeared in a state or input.
    #[error("non-finite {quantity} ({value}) at {location}")]
    NonFinite {
        /// Quantity name (e.g. "velocity", "temperature").
        quantity: String,
        /// The non-finite value.
        value: Real,
        /// Where it appeared.
        location: Location,
    },
    /// Two pieces of input that must agree in length do not.
    #[error("length mismatch for `{name}`: expected {expected}, got {actual}")]
    LengthMismatch {
        /// What was measured.
        name: String,
        /// Expected length.
        expected: usize,
        /// Actual length.
        actual: usize,
    },
    /// A species name that xdem does not know.
    #[error("unknown species `{0}`")]
    UnknownSpecies(String),
    /// A species listed more than once in a species list (a mixture, a composition).
    #[error("species `{0}` is listed twice")]
    DuplicateSpecies(String),
    /// A species that xdem knows but the mixture at hand does not carry.
    #[error("species `{0}` is not in the mixture")]
    SpeciesNotInMixture(String),
}

impl CoreError {
    /// Shorthand for [`CoreError::InvalidParameter`].
    pub fn invalid(name: impl Into<String>, value: Real, expected: impl Into<String>) -> Self {
        CoreError::InvalidParameter {
            name: name.into(),
            value,
            expected: expected.into(),
        }
    }
}
