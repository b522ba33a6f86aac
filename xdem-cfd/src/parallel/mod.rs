//! The gas phase on several ranks (issue #20): the mesh split into sub-domains, each rank
//! holding its own cells plus a one-cell *halo* of the neighbouring ranks' cells, the
//! processor faces between them, and the linear algebra that couples the sub-domains.
//!
//! Communication goes through the one seam of the project, [`xdem_core::comm::Communicator`]
//! (MPI in `xdem-mpi`, threads in [`xdem_core::comm::LocalRanks`] for tests); the serial path
//! never calls it.
//!
//! Arithmetic is reproducible for a given number of ranks: every global sum adds the ranks'
//! partial sums in rank order, so two runs on N ranks give the same bits.

pub mod assembly;
pub mod decompose;
mod decompose_io;
pub mod fields;
pub mod halo;
pub mod linear;
pub mod local_mesh;
pub mod output;
pub mod reconstruct;

pub use decompose::CellDecomposition;
pub use halo::HaloExchange;
pub use local_mesh::{HaloSlot, LocalMesh, ProcessorPatch};
pub use output::{ParallelVtuSeries, write_pvtu};
pub use reconstruct::read_decomposed_case;

use crate::error::CfdResult;
use xdem_core::Real;

/// Fills the halo of a decomposed field: the values, owned by other ranks, of the cells that
/// this rank's cells couple to across processor faces. Every rank calls [`HaloUpdate::update`]
/// at the same point (it communicates).
pub trait HaloUpdate {
    /// Number of halo slots on this rank.
    fn halo_len(&self) -> usize;

    /// `halo[s]` ← the owning rank's value of the cell behind halo slot `s`, taken from that
    /// rank's `owned` (values per local cell, in local cell order).
    ///
    /// # Errors
    /// [`crate::CfdError::Comm`] if the communication fails; [`xdem_core::CoreError`] for
    /// `owned` or `halo` of the wrong length.
    fn update(&self, owned: &[Real], halo: &mut [Real]) -> CfdResult<()>;
}
