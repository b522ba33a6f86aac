//! VTK output of a decomposed gas phase for ParaView (what OpenFOAM's `foamToVTK` gives for a
//! decomposed case): every rank writes its own cells as a piece, `NAME_<rank>.vtu` (the cells
//! of its [`LocalMesh`] with their cell fields, as [`crate::vtk::write_vtu`] writes them),
//! and rank 0 writes `NAME.pvtu`, which names the pieces, so ParaView opens them as one data
//! set. [`ParallelVtuSeries`] numbers such files in time and lists them in one `.pvd`.
//!
//! Collective: every rank calls the writers at the same point with the same field names. A
//! failure on any rank (a field of the wrong length, an unwritable path) is returned on every
//! rank — the failing rank's own error, the others [`CfdError::Comm`] naming that rank and its
//! message — so no rank is left waiting.

use super::LocalMesh;
use crate::error::{CfdError, CfdResult};
use crate::vtk::{CellData, PvdCollection, cell_arrays, parallel_vtk_xml, write_vtu};
use std::path::{Path, PathBuf};
use xdem_core::Real;
use xdem_core::comm::{Communicator, agree_outcome as agree};

fn output_error(path: &Path, reason: impl Into<String>) -> CfdError {
    CfdError::Output {
        path: path.display().to_string(),
        reason: reason.into(),
    }
}

/// A name usable as a file stem: not empty, no path separator.
fn check_name(dir: &Path, name: &str) -> CfdResult<()> {
    if name.is_empty() || name.contains(['/', '\\']) || name == "." || name == ".." {
        return Err(output_error(
            &dir.join(name),
            format!("`{name}` is not a file name (empty, a path or `.`/`..`)"),
        ));
    }
    Ok(())
}

/// File name of rank `rank`'s piece of `name` (`NAME_<rank>.vtu`).
pub fn piece_name(name: &str, rank: usize) -> String {
    format!("{name}_{rank}.vtu")
}

/// Writes this rank's piece `dir/NAME_<rank>.vtu` of the decomposed cell fields `fields`
/// (values per own cell of `local`, in local cell order: scalars and vectors in SI units),
/// and on rank 0 `dir/NAME.pvtu` joining the pieces of all ranks. Returns the `.pvtu`'s path
/// on every rank. Collective.
///
/// # Errors
/// On every rank (see the module docs): [`CfdError::InvalidDecomposition`] if `comm` is not
/// of `local`'s ranks or rank; [`CfdError::Output`] naming the file for a bad `name`, a
/// field whose length is not the rank's cell count, a non-hexahedral cell, a piece or the
/// `.pvtu` that cannot be written, or field names that differ between ranks;
/// [`CfdError::Comm`] if the communication fails.
pub fn write_pvtu<C: Communicator + ?Sized>(
    comm: &C,
    dir: impl AsRef<Path>,
    name: &str,
    local: &LocalMesh,
    fields: &[(&str, CellData<'_>)],
) -> CfdResult<PathBuf> {
    let dir = dir.as_ref();
    let path = dir.join(format!("{name}.pvtu"));
    let check = if comm.size() != local.ranks() || comm.rank() != local.rank() {
        Err(CfdError::InvalidDecomposition {
            ranks: local.ranks(),
            reason: format!(
                "the sub-domain of rank {} is written on rank {} of a communicator of {} ranks",
                local.rank(),
                comm.rank(),
                comm.size()
            ),
        })
    } else {
        check_name(dir, name)
    };
    agree(comm, check)?;
    let piece = dir.join(piece_name(name, comm.rank()));
    agree(comm, write_vtu(&piece, local.mesh(), fields))?;
    // Every rank builds the joining file; they must agree on it (same arrays everywhere).
    let pieces: Vec<String> = (0..comm.size()).map(|r| piece_name(name, r)).collect();
    let text = parallel_vtk_xml(
        "UnstructuredGrid",
        &[],
        &cell_arrays(local.mesh(), fields),
        &pieces,
    );
    let all = comm.all_gather(text.as_bytes())?;
    if let Some(rank) = all.iter().position(|t| t != &all[0]) {
        return Err(output_error(
            &path,
            format!("rank {rank}'s cell fields differ from rank 0's (names, kinds or order)"),
        ));
    }
    let joined = if comm.rank() == 0 {
        std::fs::write(&path, &text).map_err(|e| output_error(&path, e.to_string()))
    } else {
        Ok(())
    };
    agree(comm, joined)?;
    Ok(path)
}

/// A time series of decomposed gas-phase files: at output `i`, the pieces
/// `NAME_<i:05>_<rank>.vtu` and `NAME_<i:05>.pvtu` ([`write_pvtu`]); rank 0 keeps
/// `NAME.pvd` listing every `.pvtu` with its time, rewritten after each output.
#[derive(Debug, Clone)]
pub struct ParallelVtuSeries {
    dir: PathBuf,
    name: String,
    next_index: usize,
    collection: PvdCollection,
}

impl ParallelVtuSeries {
    /// A new series `name` in folder `dir` (created if needed). Collective.
    ///
    /// # Errors
    /// On every rank: [`CfdError::Output`] for a bad `name` or a folder that cannot be created
    /// (naming it); [`CfdError::Comm`] if the communication fails.
    pub fn new<C: Communicator + ?Sized>(
        dir: impl AsRef<Path>,
        name: &str,
        comm: &C,
    ) -> CfdResult<Self> {
        let dir = dir.as_ref();
        let made = check_name(dir, name).and_then(|()| {
            std::fs::create_dir_all(dir).map_err(|e| output_error(dir, e.to_string()))
        });
        agree(comm, made)?;
        Ok(ParallelVtuSeries {
            dir: dir.to_path_buf(),
            name: name.to_string(),
            next_index: 0,
            collection: PvdCollection::default(),
        })
    }

    /// Writes the next output at simulated `time` (s): this rank's piece, on rank 0 the
    /// `.pvtu` and the updated `.pvd`. Returns the `.pvtu`'s path on every rank. A failed
    /// output is not listed in the collection (the next one takes its number again).
    ///
    /// # Errors
    /// As [`write_pvtu`]; [`CfdError::Output`] naming the `.pvd` if it cannot be written.
    pub fn write<C: Communicator + ?Sized>(
        &mut self,
        comm: &C,
        time: Real,
        local: &LocalMesh,
        fields: &[(&str, CellData<'_>)],
    ) -> CfdResult<PathBuf> {
        let stem = format!("{}_{:05}", self.name, self.next_index);
        let path = write_pvtu(comm, &self.dir, &stem, local, fields)?;
        let mut collection = self.collection.clone();
        collection.add(time, format!("{stem}.pvtu"));
        let listed = if comm.rank() == 0 {
            collection.write(self.pvd_path())
        } else {
            Ok(())
        };
        agree(comm, listed)?;
        self.collection = collection;
        self.next_index += 1;
        Ok(path)
    }

    /// Path of the `.pvd` collection (written by rank 0).
    pub fn pvd_path(&self) -> PathBuf {
        self.dir.join(format!("{}.pvd", self.name))
    }
}
