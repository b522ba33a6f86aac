//! Which rank owns which cell: the cell decomposition of a [`Mesh`], as OpenFOAM's
//! `decomposePar` makes it (`system/decomposeParDict`, methods `simple`, `hierarchical`,
//! `manual`), recursive coordinate bisection for any number of ranks
//! ([`CellDecomposition::bisection`]), and [`CellDecomposition::from_regions`], which puts a
//! cell on the rank owning the point at its centre (co-location with the DEM's sub-domains,
//! so that a particle and the cell holding it live on the same rank).
//!
//! Every method is deterministic: cells with equal coordinates are ordered by cell index, so
//! every rank computes the same decomposition from the same mesh.

use crate::error::{CfdError, CfdResult};
use crate::mesh::Mesh;
use std::cmp::Ordering;
use xdem_core::{Real, Vec3};

/// The owning rank of every cell of a mesh (OpenFOAM's `cellDecomposition`, the
/// `decomposePar -cellDist` field).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CellDecomposition {
    ranks: usize,
    owners: Vec<usize>,
    /// Cells of every rank, ascending.
    cells: Vec<Vec<usize>>,
    processor_faces: usize,
}

fn refuse(ranks: usize, reason: String) -> CfdError {
    CfdError::InvalidDecomposition { ranks, reason }
}

/// Ranks of a `[nx, ny, nz]` grid of sub-domains, refusing zero counts and overflow.
fn grid_ranks(counts: [usize; 3]) -> CfdResult<usize> {
    let ranks = counts
        .iter()
        .try_fold(1usize, |n, &c| n.checked_mul(c))
        .ok_or_else(|| refuse(usize::MAX, format!("the counts {counts:?} overflow")))?;
    if ranks == 0 {
        return Err(refuse(
            0,
            format!("the counts {counts:?} must each be at least 1"),
        ));
    }
    Ok(ranks)
}

/// Group (in `0..parts`) of the cell at position `i` of `n` sorted cells: equal groups, the
/// first `n mod parts` one cell larger (as `decomposePar`).
fn group_of(i: usize, n: usize, parts: usize) -> usize {
    let base = n / parts;
    let extra = n % parts;
    let boundary = extra * (base + 1);
    if i < boundary {
        i / (base + 1)
    } else {
        extra + (i - boundary) / base
    }
}

/// Sorts `cells` by their centre's coordinate `axis`, ties by cell index.
fn sort_along(cells: &mut [usize], centres: &[Vec3], axis: usize) {
    cells.sort_by(
        |&a, &b| match centres[a][axis].total_cmp(&centres[b][axis]) {
            Ordering::Equal => a.cmp(&b),
            other => other,
        },
    );
}

impl CellDecomposition {
    /// OpenFOAM's `simple` method: the cell centres are sorted along x (ties by cell index) and
    /// cut into `nx` groups of equal count, independently along y into `ny` and along z into
    /// `nz`; cell `c` goes to rank `ix + nx (iy + ny iz)`. Balanced on block meshes; for
    /// balanced counts on any mesh use [`CellDecomposition::hierarchical`].
    ///
    /// # Errors
    /// [`CfdError::InvalidDecomposition`] for a zero count, more ranks than cells, or a rank
    /// left with no cell.
    pub fn simple(mesh: &Mesh, counts: [usize; 3]) -> CfdResult<Self> {
        let ranks = grid_ranks(counts)?;
        check_rank_count(ranks, mesh.n_cells())?;
        let n = mesh.n_cells();
        let mut owners = vec![0usize; n];
        let mut stride = 1;
        for (axis, &parts) in counts.iter().enumerate() {
            let mut order: Vec<usize> = (0..n).collect();
            sort_along(&mut order, mesh.cell_centres(), axis);
            for (i, &cell) in order.iter().enumerate() {
                owners[cell] += stride * group_of(i, n, parts);
            }
            stride *= parts;
        }
        Self::from_owners(mesh, owners, ranks)
    }

    /// OpenFOAM's `hierarchical` method: the cells are cut into `counts[a]` groups of equal
    /// count along the first axis of `order` (`"xyz"`, `"zxy"`, … — a permutation of `x`, `y`,
    /// `z`), each group then along the second axis, each of those along the third; cell `c`
    /// goes to rank `ix + nx (iy + ny iz)` whatever the order. Counts are balanced on any mesh.
    ///
    /// # Errors
    /// [`CfdError::InvalidDecomposition`] for an `order` that is not a permutation of `xyz`, a
    /// zero count, more ranks than cells, or a rank left with no cell.
    pub fn hierarchical(mesh: &Mesh, counts: [usize; 3], order: &str) -> CfdResult<Self> {
        let ranks = grid_ranks(counts)?;
        let axes: Vec<usize> = order
            .chars()
            .map(|c| match c {
                'x' => Some(0),
                'y' => Some(1),
                'z' => Some(2),
                _ => None,
            })
            .collect::<Option<Vec<usize>>>()
            .filter(|a| a.len() == 3 && (0..3).all(|axis| a.contains(&axis)))
            .ok_or_else(|| {
                refuse(
                    ranks,
                    format!("order `{order}` must be a permutation of `xyz` (e.g. `xyz`, `zxy`)"),
                )
            })?;
        check_rank_count(ranks, mesh.n_cells())?;
        let n = mesh.n_cells();
        let mut index = vec![[0usize; 3]; n];
        let mut groups: Vec<Vec<usize>> = vec![(0..n).collect()];
        for &axis in &axes {
            let parts = counts[axis];
            let mut next = Vec::with_capacity(groups.len() * parts);
            for mut group in groups {
                sort_along(&mut group, mesh.cell_centres(), axis);
                let size = group.len();
                let mut split: Vec<Vec<usize>> = vec![Vec::new(); parts];
                for (i, &cell) in group.iter().enumerate() {
                    let g = group_of(i, size, parts);
                    index[cell][axis] = g;
                    split[g].push(cell);
                }
                next.extend(split);
            }
            groups = next;
        }
        let owners = index
            .iter()
            .map(|[ix, iy, iz]| ix + counts[0] * (iy + counts[1] * iz))
            .collect();
        Self::from_owners(mesh, owners, ranks)
    }

    /// Recursive coordinate bisection of the cell centres, for any number of ranks: the cells
    /// are cut along the longest side of their bounding box so that each half gets a share of
    /// the cells proportional to its share of the ranks (`⌊ranks/2⌋` to the lower side), and
    /// each half is cut again the same way. Counts differ by at most one per cut level.
    ///
    /// # Errors
    /// [`CfdError::InvalidDecomposition`] for zero ranks or more ranks than cells.
    pub fn bisection(mesh: &Mesh, ranks: usize) -> CfdResult<Self> {
        if ranks == 0 {
            return Err(refuse(0, "a run needs at least one rank".into()));
        }
        check_rank_count(ranks, mesh.n_cells())?;
        let mut owners = vec![0usize; mesh.n_cells()];
        let mut cells: Vec<usize> = (0..mesh.n_cells()).collect();
        bisect(&mut cells, mesh.cell_centres(), 0, ranks, &mut owners);
        Self::from_owners(mesh, owners, ranks)
    }

    /// OpenFOAM's `manual` method: `owners[c]` is the rank of cell `c`.
    ///
    /// # Errors
    /// [`CfdError::InvalidDecomposition`] for zero ranks, more ranks than cells, an owner not
    /// below `ranks` (naming the cell) or a rank with no cell (naming the rank);
    /// [`xdem_core::CoreError::LengthMismatch`] if `owners` is not one per cell.
    pub fn from_owners(mesh: &Mesh, owners: Vec<usize>, ranks: usize) -> CfdResult<Self> {
        if ranks == 0 {
            return Err(refuse(0, "a run needs at least one rank".into()));
        }
        check_rank_count(ranks, mesh.n_cells())?;
        if owners.len() != mesh.n_cells() {
            return Err(xdem_core::CoreError::LengthMismatch {
                name: "owners (one rank per cell)".into(),
                expected: mesh.n_cells(),
                actual: owners.len(),
            }
            .into());
        }
        let mut cells = vec![Vec::new(); ranks];
        for (cell, &rank) in owners.iter().enumerate() {
            let list = cells.get_mut(rank).ok_or_else(|| {
                refuse(
                    ranks,
                    format!("cell {cell} has owner {rank}, not a rank below {ranks}"),
                )
            })?;
            list.push(cell);
        }
        if let Some(rank) = cells.iter().position(Vec::is_empty) {
            return Err(refuse(
                ranks,
                format!("rank {rank} owns no cell (every rank needs at least one)"),
            ));
        }
        let processor_faces = mesh
            .owner()
            .iter()
            .zip(mesh.neighbour())
            .filter(|(o, n)| owners[**o] != owners[**n])
            .count();
        Ok(CellDecomposition {
            ranks,
            owners,
            cells,
            processor_faces,
        })
    }

    /// Co-location: cell `c` goes to rank `region(c, centre_c)`, e.g. the rank whose DEM
    /// sub-domain holds the cell centre (`|_, x| dem_decomposition.owner(x)`), so that the
    /// particles in a cell and the cell live on the same rank.
    ///
    /// # Errors
    /// As [`CellDecomposition::from_owners`] (a rank not below `ranks` names the cell).
    pub fn from_regions(
        mesh: &Mesh,
        ranks: usize,
        mut region: impl FnMut(usize, &Vec3) -> usize,
    ) -> CfdResult<Self> {
        let owners = mesh
            .cell_centres()
            .iter()
            .enumerate()
            .map(|(cell, centre)| region(cell, centre))
            .collect();
        Self::from_owners(mesh, owners, ranks)
    }

    /// Number of ranks.
    pub fn ranks(&self) -> usize {
        self.ranks
    }

    /// Number of cells of the decomposed mesh.
    pub fn n_cells(&self) -> usize {
        self.owners.len()
    }

    /// The rank owning cell `cell` (`None` beyond the mesh).
    pub fn owner(&self, cell: usize) -> Option<usize> {
        self.owners.get(cell).copied()
    }

    /// The owning rank of every cell.
    pub fn owners(&self) -> &[usize] {
        &self.owners
    }

    /// The cells of rank `rank`, ascending (empty beyond the ranks).
    pub fn cells_of(&self, rank: usize) -> &[usize] {
        self.cells.get(rank).map_or(&[], Vec::as_slice)
    }

    /// Number of cells of every rank, in rank order.
    pub fn cell_counts(&self) -> Vec<usize> {
        self.cells.iter().map(Vec::len).collect()
    }

    /// Number of internal faces whose two cells are on different ranks: the processor faces
    /// (each counted once), the volume of the halo exchange.
    pub fn processor_faces(&self) -> usize {
        self.processor_faces
    }

    /// Load imbalance: the largest cell count over the mean (1 = balanced; `decomposePar`
    /// reports it as "Max number of cells … above average").
    pub fn imbalance(&self) -> Real {
        let max = self.cells.iter().map(Vec::len).max().unwrap_or(0) as Real;
        max * self.ranks as Real / self.owners.len() as Real
    }
}

/// Gives `cells` (at least `ranks` of them) to ranks `first..first + ranks` by recursive
/// bisection along the longest side of their centres' bounding box.
fn bisect(cells: &mut [usize], centres: &[Vec3], first: usize, ranks: usize, owners: &mut [usize]) {
    if ranks == 1 {
        for &c in cells.iter() {
            owners[c] = first;
        }
        return;
    }
    let mut lo = Vec3::repeat(Real::INFINITY);
    let mut hi = Vec3::repeat(Real::NEG_INFINITY);
    for &c in cells.iter() {
        lo = lo.inf(&centres[c]);
        hi = hi.sup(&centres[c]);
    }
    let extent = hi - lo;
    let axis = (1..3).fold(0, |best, a| if extent[a] > extent[best] { a } else { best });
    sort_along(cells, centres, axis);
    let lower = ranks / 2;
    // ⌊n·lower/ranks⌋ ≥ lower and n − that ≥ ranks − lower, as n ≥ ranks.
    let split = (cells.len() as u128 * lower as u128 / ranks as u128) as usize;
    let (a, b) = cells.split_at_mut(split);
    bisect(a, centres, first, lower, owners);
    bisect(b, centres, first + lower, ranks - lower, owners);
}

/// Refuses more ranks than cells (some rank would own none).
fn check_rank_count(ranks: usize, cells: usize) -> CfdResult<()> {
    if ranks > cells {
        return Err(refuse(
            ranks,
            format!("{ranks} ranks for a mesh of only {cells} cells"),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::BoxMesh;

    fn cube(cells: [usize; 3]) -> Mesh {
        BoxMesh::default().with_cells(cells).build().unwrap()
    }

    #[test]
    fn groups_are_equal_with_the_first_ones_larger() {
        let groups: Vec<usize> = (0..10).map(|i| group_of(i, 10, 3)).collect();
        assert_eq!(groups, [0, 0, 0, 0, 1, 1, 1, 2, 2, 2]);
        let groups: Vec<usize> = (0..4).map(|i| group_of(i, 4, 4)).collect();
        assert_eq!(groups, [0, 1, 2, 3]);
    }

    #[test]
    fn simple_splits_a_block_into_boxes_of_equal_count() {
        let mesh = cube([4, 6, 2]);
        let d = CellDecomposition::simple(&mesh, [2, 3, 1]).unwrap();
        assert_eq!(d.ranks(), 6);
        assert_eq!(d.cell_counts(), vec![8; 6]);
        assert_eq!(d.imbalance(), 1.0);
        for (c, x) in mesh.cell_centres().iter().enumerate() {
            let ix = (x.x * 2.0) as usize;
            let iy = (x.y * 3.0) as usize;
            assert_eq!(d.owner(c), Some(ix + 2 * iy));
        }
        // Cuts x = 1/2 (6·2 faces) and y = 1/3, 2/3 (2 · 4·2 faces).
        assert_eq!(d.processor_faces(), 12 + 16);
        assert_eq!(d.owner(mesh.n_cells()), None);
    }

    #[test]
    fn hierarchical_balances_counts_in_any_order() {
        let mesh = cube([5, 3, 2]);
        for order in ["xyz", "zxy", "yzx"] {
            let d = CellDecomposition::hierarchical(&mesh, [2, 1, 2], order).unwrap();
            let counts = d.cell_counts();
            assert_eq!(counts.iter().sum::<usize>(), 30);
            assert!(
                counts.iter().all(|&n| n == 7 || n == 8),
                "{order}: {counts:?}"
            );
            let again = CellDecomposition::hierarchical(&mesh, [2, 1, 2], order).unwrap();
            assert_eq!(d, again);
        }
    }

    #[test]
    fn bisection_balances_any_number_of_ranks() {
        let mesh = crate::mesh::CylinderSector::paper_geometry_1()
            .build()
            .unwrap();
        for ranks in [1, 2, 3, 5, 7] {
            let d = CellDecomposition::bisection(&mesh, ranks).unwrap();
            let counts = d.cell_counts();
            let (min, max) = (counts.iter().min().unwrap(), counts.iter().max().unwrap());
            assert!(max - min <= 2, "{ranks}: {counts:?}");
            assert_eq!(d, CellDecomposition::bisection(&mesh, ranks).unwrap());
        }
        // A long box is cut across its length first.
        let mesh = cube([8, 2, 1]);
        let d = CellDecomposition::bisection(&mesh, 2).unwrap();
        assert_eq!(d.processor_faces(), 2);
        let (_, why) = reason(CellDecomposition::bisection(&mesh, 17).unwrap_err());
        assert!(why.contains("17 ranks"), "{why}");
    }

    #[test]
    fn regions_put_cells_where_their_centres_are() {
        let mesh = cube([4, 4, 4]);
        let d = CellDecomposition::from_regions(&mesh, 2, |_, x| usize::from(x.z > 0.5)).unwrap();
        assert_eq!(d.cell_counts(), vec![32, 32]);
        assert_eq!(d.processor_faces(), 16);
        assert!(
            d.cells_of(1)
                .iter()
                .all(|&c| mesh.cell_centres()[c].z > 0.5)
        );
        assert!(d.cells_of(2).is_empty());
    }

    fn reason(error: CfdError) -> (usize, String) {
        match error {
            CfdError::InvalidDecomposition { ranks, reason } => (ranks, reason),
            other => panic!("unexpected error {other}"),
        }
    }

    #[test]
    fn bad_decompositions_are_refused_naming_the_value() {
        let mesh = cube([2, 2, 1]);
        let (ranks, _) = reason(CellDecomposition::from_owners(&mesh, vec![0; 4], 0).unwrap_err());
        assert_eq!(ranks, 0);
        let (_, why) = reason(CellDecomposition::simple(&mesh, [5, 1, 1]).unwrap_err());
        assert!(why.contains("5 ranks") && why.contains("4 cells"), "{why}");
        let (_, why) = reason(CellDecomposition::simple(&mesh, [0, 1, 1]).unwrap_err());
        assert!(why.contains("[0, 1, 1]"), "{why}");
        let (_, why) =
            reason(CellDecomposition::from_owners(&mesh, vec![0, 1, 7, 0], 2).unwrap_err());
        assert!(why.contains("cell 2") && why.contains("owner 7"), "{why}");
        let (_, why) =
            reason(CellDecomposition::from_owners(&mesh, vec![0, 0, 2, 0], 3).unwrap_err());
        assert!(why.contains("rank 1 owns no cell"), "{why}");
        let (_, why) =
            reason(CellDecomposition::hierarchical(&mesh, [2, 1, 1], "xxz").unwrap_err());
        assert!(why.contains("`xxz`"), "{why}");
        let error = CellDecomposition::from_owners(&mesh, vec![0; 3], 1).unwrap_err();
        assert!(matches!(
            error,
            CfdError::Core(xdem_core::CoreError::LengthMismatch {
                expected: 4,
                actual: 3,
                ..
            })
        ));
        let (_, why) = reason(
            CellDecomposition::from_regions(&mesh, 2, |c, _| if c == 3 { 9 } else { c % 2 })
                .unwrap_err(),
        );
        assert!(why.contains("cell 3") && why.contains("owner 9"), "{why}");
    }
}
