//! Particle output of a decomposed run for ParaView: at each output time every rank writes its
//! own particles as a piece (`NAME_00003_r0.vtp`, `NAME_00003_r1.vtp`, …) and rank 0 writes
//! the parallel file that joins them (`NAME_00003.pvtp`) and the one collection of the series
//! (`NAME.pvd`, listing the `.pvtp` files), so ParaView opens the run as one data set. Pieces
//! have the arrays of [`crate::vtk`]; every rank must give the same arrays (checked).
//!
//! Every rank calls [`ParallelParticleSeries::write`] at the same output times. A failure on
//! any rank (a wrong array length, a full disk) is returned on every rank, and the collection
//! then does not list the time, so what was written before stays consistent.

use crate::RunError;
use crate::vtk::{ParticleFields, SeriesFiles, write_vtp};
use std::path::{Path, PathBuf};
use xdem_cfd::vtk::parallel_vtk_xml;
use xdem_core::Real;
use xdem_core::comm::{CommError, Communicator};

/// A time series of parallel particle files with its `NAME.pvd` collection.
#[derive(Debug, Clone)]
pub struct ParallelParticleSeries {
    files: SeriesFiles,
}

/// A communication failure, as the run's error naming the series.
fn comm_error(path: &Path, error: CommError) -> RunError {
    RunError::output(path, error.to_string())
}

impl ParallelParticleSeries {
    /// A new series `name` in folder `dir` (created if needed), on every rank of `comm`.
    ///
    /// # Errors
    /// A bad name or a folder that cannot be created on any rank, on every rank.
    pub fn new(
        dir: impl AsRef<Path>,
        name: &str,
        comm: &impl Communicator,
    ) -> Result<Self, RunError> {
        let dir = dir.as_ref();
        let files = SeriesFiles::new(dir, name, "pvtp");
        comm.agree(files.as_ref().map(|_| ()).map_err(|e| e.to_string()))
            .map_err(|e| comm_error(&dir.join(name), e))?;
        Ok(ParallelParticleSeries { files: files? })
    }

    /// Writes this rank's particles at simulated `time` (s) and, on rank 0, the `.pvtp` that
    /// joins the pieces and the collection; returns the `.pvtp`'s path (on every rank).
    ///
    /// # Errors
    /// On every rank: any rank's piece could not be written, the ranks' arrays differ, or the
    /// `.pvtp` or the collection could not be written (each naming the file).
    pub fn write(
        &mut self,
        comm: &impl Communicator,
        time: Real,
        particles: &ParticleFields<'_>,
    ) -> Result<PathBuf, RunError> {
        let (file, path) = self.files.next_file();
        let stem = file.trim_end_matches(".pvtp").to_string();
        let piece = |rank: usize| format!("{stem}_r{rank}.vtp");
        let piece_path = self.files_dir().join(piece(comm.rank()));
        let pieces: Vec<String> = (0..comm.size()).map(piece).collect();
        // This rank's piece, and the joining file as this rank sees it (the same on every
        // rank when the arrays are).
        let written = write_vtp(&piece_path, particles)
            .and_then(|()| particles.arrays(&piece_path))
            .map(|arrays| parallel_vtk_xml("PolyData", &arrays, &[], &pieces));
        comm.agree(written.as_ref().map(|_| ()).map_err(|e| e.to_string()))
            .map_err(|e| comm_error(&path, e))?;
        let text = written?;
        let all = comm
            .all_gather(text.as_bytes())
            .map_err(|e| comm_error(&path, e))?;
        if let Some(rank) = all.iter().position(|d| d != text.as_bytes()) {
            return Err(RunError::output(
                &path,
                format!(
                    "rank {rank}'s particle arrays differ from rank {}'s",
                    comm.rank()
                ),
            ));
        }
        // Rank 0 joins the pieces and lists the time; the others only count it.
        let joined = if comm.rank() == 0 {
            crate::files::atomic_write_with(&path, |temporary| {
                std::fs::write(temporary, &text).map_err(|e| e.to_string())
            })
            .and_then(|()| self.files.commit(time, file))
        } else {
            self.files.next_index += 1;
            Ok(())
        };
        comm.agree(joined.map_err(|e| e.to_string()))
            .map_err(|e| comm_error(&path, e))?;
        Ok(path)
    }

    fn files_dir(&self) -> PathBuf {
        self.files
            .pvd_path()
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default()
    }

    /// Path of the `.pvd` collection.
    pub fn pvd_path(&self) -> PathBuf {
        self.files.pvd_path()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use xdem_core::Vec3;
    use xdem_core::comm::LocalRanks;

    fn scratch(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("xdem-pvtp-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn three_ranks_write_pieces_joined_by_one_pvtp_per_time() {
        let dir = scratch("three");
        LocalRanks::run(3, |comm| {
            let mut series = ParallelParticleSeries::new(&dir, "particles", comm).unwrap();
            let r = comm.rank();
            // Rank r holds r + 1 particles.
            let position: Vec<Vec3> = (0..=r)
                .map(|k| Vec3::new(r as Real, k as Real, 0.0))
                .collect();
            let radius = vec![0.01; r + 1];
            let fields = ParticleFields {
                position: &position,
                radius: &radius,
                ..ParticleFields::default()
            };
            for t in [0.0, 0.5] {
                series.write(comm, t, &fields).unwrap();
            }
        })
        .unwrap();
        let pvd = std::fs::read_to_string(dir.join("particles.pvd")).unwrap();
        assert!(pvd.contains("file=\"particles_00000.pvtp\""));
        assert!(pvd.contains("file=\"particles_00001.pvtp\""));
        let pvtp = std::fs::read_to_string(dir.join("particles_00001.pvtp")).unwrap();
        for r in 0..3 {
            assert!(pvtp.contains(&format!("<Piece Source=\"particles_00001_r{r}.vtp\"/>")));
            let piece =
                std::fs::read_to_string(dir.join(format!("particles_00001_r{r}.vtp"))).unwrap();
            assert!(
                piece.contains(&format!("NumberOfPoints=\"{}\"", r + 1)),
                "{piece}"
            );
        }
        assert!(
            pvtp.contains(
                "<PDataArray type=\"Float64\" Name=\"radius\" NumberOfComponents=\"1\"/>"
            )
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_bad_piece_on_one_rank_is_an_error_on_every_rank_and_lists_nothing() {
        let dir = scratch("bad");
        let results = LocalRanks::run(2, |comm| {
            let mut series = ParallelParticleSeries::new(&dir, "particles", comm).unwrap();
            let position = vec![Vec3::zeros(); 2];
            // Rank 1 gives one radius for two particles.
            let radius = vec![0.01; 2 - comm.rank()];
            let fields = ParticleFields {
                position: &position,
                radius: &radius,
                ..ParticleFields::default()
            };
            series.write(comm, 0.0, &fields).map(|_| ())
        })
        .unwrap();
        for result in results {
            let error = result.unwrap_err().to_string();
            assert!(error.contains("rank 1"), "{error}");
        }
        let pvd = std::fs::read_to_string(dir.join("particles.pvd")).unwrap_or_default();
        assert!(!pvd.contains("pvtp"), "{pvd}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
