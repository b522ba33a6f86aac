//! Files of a decomposition, for ParaView and OpenFOAM users: the owning rank as a cell field
//! of a `.vtu` (what `decomposePar -cellDist` writes as `cellDist`), and OpenFOAM's
//! `constant/cellDecomposition` `labelList`, the file `decomposePar`'s `manual` method reads
//! (`method manual; manualCoeffs { dataFile "cellDecomposition"; }`).

use super::CellDecomposition;
use crate::error::CfdResult;
use crate::mesh::Mesh;
use crate::mesh::polymesh::{read_label_list, write_label_list};
use crate::vtk::{CellData, write_vtu};
use std::path::Path;
use xdem_core::Real;

impl CellDecomposition {
    /// Writes `mesh` as a `.vtu` at `path` with the cell field `rank` (the owning rank of
    /// every cell, as a number, for ParaView's colouring and `Threshold`).
    ///
    /// # Errors
    /// [`crate::CfdError::Output`] naming the file for a mesh of another cell count than the
    /// decomposition's, a non-hexahedral cell or an I/O failure.
    pub fn write_vtu(&self, path: impl AsRef<Path>, mesh: &Mesh) -> CfdResult<()> {
        let ranks: Vec<Real> = self.owners().iter().map(|&r| r as Real).collect();
        write_vtu(path, mesh, &[("rank", CellData::Scalar(&ranks))])
    }

    /// Writes the owners as OpenFOAM's `cellDecomposition` `labelList` at `path` (usually
    /// `<case>/constant/cellDecomposition`).
    ///
    /// # Errors
    /// [`crate::CfdError::Output`] naming the file if it cannot be written.
    pub fn write_openfoam(&self, path: impl AsRef<Path>) -> CfdResult<()> {
        write_label_list(path, "constant", self.owners())
    }

    /// Reads OpenFOAM's `cellDecomposition` `labelList` at `path` as the decomposition of
    /// `mesh` over `ranks` ranks (`numberOfSubdomains`), as the `manual` method does.
    ///
    /// # Errors
    /// [`crate::CfdError::MeshFile`] naming the file for a missing or malformed file; then as
    /// [`CellDecomposition::from_owners`].
    pub fn read_openfoam(mesh: &Mesh, path: impl AsRef<Path>, ranks: usize) -> CfdResult<Self> {
        Self::from_owners(mesh, read_label_list(path)?, ranks)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::CfdError;
    use crate::mesh::BoxMesh;
    use base64::Engine as _;

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("meshpart-io-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn cell_decomposition_files_round_trip() {
        let mesh = BoxMesh::default().with_cells([4, 3, 2]).build().unwrap();
        let d = CellDecomposition::hierarchical(&mesh, [2, 1, 2], "zxy").unwrap();
        let dir = scratch("labels");
        let path = dir.join("cellDecomposition");
        d.write_openfoam(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("class       labelList;"));
        assert!(text.contains("object      cellDecomposition;"));
        assert_eq!(
            CellDecomposition::read_openfoam(&mesh, &path, 4).unwrap(),
            d
        );
        // OpenFOAM's short form on one line reads too.
        std::fs::write(&path, "FoamFile { class labelList; }\n4(1 0 1 0)\n").unwrap();
        let small = BoxMesh::default().with_cells([2, 2, 1]).build().unwrap();
        let read = CellDecomposition::read_openfoam(&small, &path, 2).unwrap();
        assert_eq!(read.owners(), [1, 0, 1, 0]);
        // A label beyond the ranks is named; so is a missing file.
        match CellDecomposition::read_openfoam(&small, &path, 1).unwrap_err() {
            CfdError::InvalidDecomposition { reason, .. } => assert!(reason.contains("owner 1")),
            other => panic!("unexpected {other}"),
        }
        let missing = dir.join("nothing");
        let error = CellDecomposition::read_openfoam(&small, &missing, 1).unwrap_err();
        assert!(matches!(error, CfdError::MeshFile { .. }));
        assert!(error.to_string().contains("nothing"));
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn the_vtu_carries_the_rank_of_every_cell() {
        let mesh = BoxMesh::default().with_cells([3, 2, 2]).build().unwrap();
        let d = CellDecomposition::simple(&mesh, [3, 1, 1]).unwrap();
        let dir = scratch("vtu");
        let path = dir.join("decomposition.vtu");
        d.write_vtu(&path, &mesh).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let start = text.find("Name=\"rank\"").unwrap();
        let body = &text[start..];
        let body = &body[body.find('>').unwrap() + 1..body.find('<').unwrap()];
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(body)
            .unwrap();
        assert_eq!(bytes[..8], (8 * mesh.n_cells() as u64).to_le_bytes());
        let ranks: Vec<usize> = bytes[8..]
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes(b.try_into().unwrap()) as usize)
            .collect();
        assert_eq!(ranks, d.owners());
        let other = BoxMesh::default().with_cells([2, 2, 2]).build().unwrap();
        let error = d.write_vtu(dir.join("bad.vtu"), &other).unwrap_err();
        assert!(
            error
                .to_string()
                .contains("`rank` has 12 values for 8 cells"),
            "{error}"
        );
        std::fs::remove_dir_all(dir).unwrap();
    }
}
