//! The error type of the finite-volume core.
//!
//! Every variant names what was wrong: the cell, face, patch or field, and the value that failed.

use xdem_core::{CoreError, Real};

/// Everything that can go wrong in xdem-cfd.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CfdError {
    /// A shared check from xdem-core failed (invalid parameter, non-finite value, length mismatch).
    #[error(transparent)]
    Core(#[from] CoreError),
    /// A face has fewer than three points or references a point that does not exist.
    #[error("invalid face {face}: {reason}")]
    InvalidFace {
        /// Face index.
        face: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// A mesh without cells (no faces, or faces that name no owner).
    #[error("the mesh has no cells ({faces} faces)")]
    NoCells {
        /// Number of faces given.
        faces: usize,
    },
    /// A mesh point with a non-finite coordinate.
    #[error("point {point} has a non-finite coordinate ({x}, {y}, {z})")]
    NonFinitePoint {
        /// Point index.
        point: usize,
        /// x, m.
        x: Real,
        /// y, m.
        y: Real,
        /// z, m.
        z: Real,
    },
    /// The owner/neighbour addressing is inconsistent.
    #[error("invalid face addressing at face {face}: {reason}")]
    InvalidAddressing {
        /// Face index.
        face: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// The face-area vectors of a cell do not sum to zero: the cell is not closed.
    #[error(
        "cell {cell} is not closed: |sum of outward face-area vectors| / sum of face areas = {imbalance:e}"
    )]
    OpenCell {
        /// Cell index.
        cell: usize,
        /// Relative imbalance (dimensionless).
        imbalance: Real,
    },
    /// A cell has zero or negative volume (inverted or collapsed cell).
    #[error("cell {cell} has non-positive volume {volume:e} m³ (inverted or collapsed cell)")]
    NonPositiveVolume {
        /// Cell index.
        cell: usize,
        /// Its computed volume (m³).
        volume: Real,
    },
    /// A face's area vector points from its neighbour to its owner (face orientation is wrong).
    #[error(
        "face {face} is non-orthogonal by {angle_deg:.1}° (≥ 90°): its area vector points against owner→neighbour"
    )]
    InvertedFace {
        /// Face index.
        face: usize,
        /// Angle between the area vector and the owner→neighbour vector (degrees).
        angle_deg: Real,
    },
    /// A patch name used in a boundary condition or a lookup does not exist in the mesh.
    #[error("unknown patch `{name}` in {context}")]
    UnknownPatch {
        /// The name that was asked for.
        name: String,
        /// Where it was used (field name, cyclic partner, …).
        context: String,
    },
    /// A mesh patch has no boundary condition in a field.
    #[error("field `{field}` has no boundary condition for patch `{patch}`")]
    MissingBoundaryCondition {
        /// Field name.
        field: String,
        /// Patch name.
        patch: String,
    },
    /// A boundary condition is not allowed on a patch of this kind (e.g. a non-cyclic condition on a cyclic patch).
    #[error(
        "boundary condition `{condition}` of field `{field}` does not fit patch `{patch}` of kind {kind}"
    )]
    IncompatibleBoundaryCondition {
        /// Field name.
        field: String,
        /// Patch name.
        patch: String,
        /// Patch kind, in words.
        kind: String,
        /// Condition, in words.
        condition: String,
    },
    /// A cyclic patch pairing is wrong (sizes differ, transform does not map faces onto each other).
    #[error("cyclic patch `{patch}`: {reason}")]
    InvalidCyclic {
        /// Patch name.
        patch: String,
        /// What is wrong.
        reason: String,
    },
    /// A decomposition of the mesh over ranks is impossible or inconsistent (no ranks, more
    /// ranks than cells, an owner outside the ranks, a rank without cells).
    #[error("decomposition into {ranks} ranks: {reason}")]
    InvalidDecomposition {
        /// Ranks asked for.
        ranks: usize,
        /// What is wrong, naming the value.
        reason: String,
    },
    /// A feature of a solver that does not run on a decomposed mesh yet, asked for on more
    /// than one rank.
    #[error("{feature} does not run on a decomposed mesh yet (asked for on {ranks} ranks)")]
    NotDecomposed {
        /// The feature (e.g. "k–ε turbulence").
        feature: String,
        /// Number of ranks of the decomposition.
        ranks: usize,
    },
    /// A field that a solver needs was not given.
    #[error("missing field `{0}`")]
    MissingField(String),
    /// A linear solve did not reach its tolerance within the allowed iterations.
    #[error(
        "linear solve of `{field}` did not converge: residual {residual:e} after {iterations} iterations"
    )]
    NoConvergence {
        /// Field (equation) name.
        field: String,
        /// Iterations done.
        iterations: usize,
        /// Normalised residual reached.
        residual: Real,
    },
    /// A solve diverged: the residual became non-finite or grew without bound.
    #[error("solve of `{field}` diverged at iteration {iteration}: residual {residual:e}")]
    Diverged {
        /// Field (equation) name.
        field: String,
        /// Iteration at which divergence was detected (linear iteration or outer iteration).
        iteration: usize,
        /// The residual that triggered the stop.
        residual: Real,
    },
    /// A sub-step kept failing after it was retaken at half its length as often as allowed
    /// (`PorousReactingParams::sub_step_retries`); `source` is the last failure.
    #[error(
        "the gas sub-step from t = {time} s failed {attempts} times, the last at Δt = {step:e} s: {source}"
    )]
    SubStepFailed {
        /// Time at the start of the sub-step (s).
        time: Real,
        /// Length of the last attempt (s).
        step: Real,
        /// Attempts made (the first and its retries).
        attempts: usize,
        /// Why the last attempt failed.
        source: Box<CfdError>,
    },
    /// The sparse direct factorisation failed (singular matrix).
    #[error("direct solve of `{field}` failed: {reason}")]
    DirectSolveFailed {
        /// Field (equation) name.
        field: String,
        /// The factorisation's message.
        reason: String,
    },
    /// A mesh file could not be read or parsed.
    #[error("mesh file {path}: {reason}")]
    MeshFile {
        /// The file.
        path: String,
        /// What went wrong.
        reason: String,
    },
    /// Writing output failed.
    #[error("output {path}: {reason}")]
    Output {
        /// The file.
        path: String,
        /// What went wrong.
        reason: String,
    },
    /// A decomposed run's communication failed, or another rank failed (the error names it).
    #[error(transparent)]
    Comm(#[from] xdem_core::comm::CommError),
}

impl CfdError {
    /// The error behind any [`CfdError::SubStepFailed`] wrappers: the failure itself (a located
    /// [`CoreError`], a diverged solve, …), for code that matches on it.
    pub fn root_cause(&self) -> &CfdError {
        let mut error = self;
        while let CfdError::SubStepFailed { source, .. } = error {
            error = source;
        }
        error
    }
}

/// Result alias of the crate.
pub type CfdResult<T> = Result<T, CfdError>;
