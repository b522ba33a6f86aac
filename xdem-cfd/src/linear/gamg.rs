//! Algebraic multigrid by pairwise agglomeration (GAMG) on face-addressed matrices.
//!
//! The method of OpenFOAM's `GAMG` solver with its pairwise agglomeration, built here on the
//! LDU system of [`LduSystem`]:
//!
//! - **Agglomeration.** Each pass visits the cells in order and merges every cell that is
//!   not yet merged with its most strongly coupled unmerged neighbour (largest
//!   `|a_ij| + |a_ji|`); a cell whose neighbours are all taken joins the aggregate it is most
//!   strongly coupled to. [`GamgParams::merge_passes`] passes per level (2: ≈ 4× fewer cells
//!   per level) until at most [`GamgParams::coarsest_cells`] remain. The agglomeration depends
//!   only on the pattern and on which neighbour is strongest, so it is built on the first solve
//!   and reused while the face addressing (and the cyclic couplings) stay the same; each solve
//!   recomputes only the coarse coefficients (one pass over the fine entries per level).
//! - **Coarse matrices.** Galerkin products with piecewise-constant transfer: the coarse
//!   coefficient between two aggregates is the sum of the fine coefficients between their
//!   cells; fine faces (and cyclic couplings) inside one aggregate go into its diagonal.
//! - **Cycle.** A V-cycle: [`GamgParams::pre_sweeps`] forward Gauss–Seidel sweeps, restriction
//!   of the residual (sum over each aggregate), the coarse correction, prolongation (the
//!   aggregate's value to each of its cells), [`GamgParams::post_sweeps`] backward sweeps. With
//!   equal sweep counts the cycle is a symmetric operator for a symmetric matrix, so it is a
//!   valid preconditioner of conjugate gradients. [`Cycle::K`] instead accelerates each
//!   coarse correction by two flexible-CG steps (the K-cycle of aggregation multigrid), which
//!   keeps the convergence rate from degrading with the number of levels; the coarsest level is
//!   solved directly (dense
//!   LU with partial pivoting; a zero pivot — the constant null space of a pure-Neumann
//!   problem — sets its unknown to 0, which gives one solution of a consistent system).
//! - **Correction scaling** ([`GamgParams::scale_correction`], stand-alone solver only, as
//!   OpenFOAM's `scaleCorrection`): each prolongated correction `δ` is scaled by
//!   `α = δ·r / δ·Aδ`, the step that minimises the energy norm of the error along `δ`
//!   (piecewise-constant transfer makes the coarse correction too small by itself).
//!
//! Every loop is sequential in a fixed order, so the result does not depend on the number of
//! threads.
//!
//! Reference: OpenFOAM's `GAMGSolver` and `pairGAMGAgglomeration` (user guide, section
//! "Linear solver control"); the implementation here is independent.

use super::krylov;
use super::{LduSystem, LinearSolverParams};
use crate::error::{CfdError, CfdResult};
use xdem_core::Real;

/// Most levels of a hierarchy (the agglomeration stops earlier in practice: ≈ 4× per level).
const MAX_LEVELS: usize = 40;
/// Largest coarsest level solved by dense LU; a coarser hierarchy that stalls above it (no
/// couplings left to merge) is smoothed with 20 symmetric sweep pairs instead.
pub const MAX_COARSEST_CELLS: usize = 2000;
/// Forward + backward sweep pairs on a coarsest level too large for the dense solve.
const COARSEST_SWEEPS: usize = 20;
/// A level whose agglomeration keeps more than this fraction of the cells ends the hierarchy.
const STALL_FRACTION: Real = 0.95;

/// Controls of the GAMG solver and preconditioner (OpenFOAM's `GAMG` dictionary entries).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct GamgParams {
    /// Agglomeration stops once a level has at most this many cells; that level is solved
    /// directly (OpenFOAM's `nCellsInCoarsestLevel`). 1 ..= [`MAX_COARSEST_CELLS`].
    pub coarsest_cells: usize,
    /// Pairwise merge passes per level: 1 halves the cells, 2 quarters them (OpenFOAM's
    /// `mergeLevels` counts the same thing). 1 ..= 8.
    pub merge_passes: usize,
    /// Forward Gauss–Seidel sweeps before restricting the residual (`nPreSweeps`). 0 ..= 100.
    pub pre_sweeps: usize,
    /// Backward Gauss–Seidel sweeps after the coarse correction (`nPostSweeps`). 0 ..= 100;
    /// `pre_sweeps + post_sweeps` ≥ 1. Equal counts keep the cycle symmetric (needed for CG).
    pub post_sweeps: usize,
    /// Scale each coarse correction by its energy-minimising factor (`scaleCorrection`);
    /// used by the stand-alone solver only (it would make the preconditioner non-linear).
    pub scale_correction: bool,
    /// The cycle: OpenFOAM's V-cycle, or the K-cycle of aggregation multigrid.
    pub cycle: Cycle,
}

/// How the coarse levels are visited.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Cycle {
    /// Each coarse level once per cycle (OpenFOAM's GAMG).
    #[default]
    V,
    /// Each coarse level's correction accelerated by two steps of flexible conjugate gradients,
    /// each preconditioned by the next level's K-cycle (Notay & Vassilevski, Numer. Linear
    /// Algebra Appl. 15 (2008) 473; the second step is skipped when the first has reduced the
    /// coarse residual below [`K_CYCLE_THRESHOLD`] of its start). It mends the slow convergence
    /// of piecewise-constant transfer that [`GamgParams::scale_correction`] mends only in part;
    /// the preconditioner it gives is not linear, so CG uses the flexible step with it.
    K,
}

/// Residual reduction of the first coarse step after which the K-cycle skips the second
/// (Notay's `t = 0.25`).
pub const K_CYCLE_THRESHOLD: Real = 0.25;

impl Default for GamgParams {
    /// 100 cells on the coarsest level, 2 merge passes, 1 + 1 sweeps, correction scaling on.
    fn default() -> Self {
        GamgParams {
            coarsest_cells: 100,
            merge_passes: 2,
            pre_sweeps: 1,
            post_sweeps: 1,
            scale_correction: true,
            cycle: Cycle::V,
        }
    }
}

impl GamgParams {
    /// Checks the controls (ranges in the field docs).
    ///
    /// # Errors
    /// [`CfdError::Core`] naming `gamg.<control>` and its value.
    pub fn validate(&self) -> CfdResult<()> {
        let invalid = |name: &str, value: usize, expected: &str| -> CfdResult<()> {
            Err(xdem_core::CoreError::invalid(
                format!("gamg.{name}"),
                value as Real,
                expected.to_string(),
            )
            .into())
        };
        if !(1..=MAX_COARSEST_CELLS).contains(&self.coarsest_cells) {
            return invalid(
                "coarsest_cells",
                self.coarsest_cells,
                "a count in [1, 2000]",
            );
        }
        if !(1..=8).contains(&self.merge_passes) {
            return invalid("merge_passes", self.merge_passes, "a count in [1, 8]");
        }
        if self.pre_sweeps > 100 {
            return invalid("pre_sweeps", self.pre_sweeps, "a count in [0, 100]");
        }
        if self.post_sweeps > 100 || self.pre_sweeps + self.post_sweeps == 0 {
            return invalid(
                "post_sweeps",
                self.post_sweeps,
                "a count in [0, 100] with pre_sweeps + post_sweeps ≥ 1",
            );
        }
        Ok(())
    }
}

/// A square sparse matrix in compressed rows (columns sorted, the diagonal always stored).
#[derive(Debug, Default, Clone)]
struct Csr {
    row_ptr: Vec<usize>,
    /// Column per entry (`u32`: half the index bytes of the sweeps and products).
    col: Vec<u32>,
    /// Position of the diagonal entry of each row.
    diag: Vec<usize>,
    val: Vec<Real>,
    /// 1 / diagonal, for Gauss–Seidel.
    inv_diag: Vec<Real>,
}

impl Csr {
    fn n(&self) -> usize {
        self.diag.len()
    }

    /// `Σ_j a_ij x_j` of row `i`.
    #[inline]
    fn row_dot(&self, i: usize, x: &[Real]) -> Real {
        self.range_dot(self.row_ptr[i], self.row_ptr[i + 1], x)
    }

    /// `Σ_k val_k x_{col_k}` over the entries `start..end`, in that order.
    #[inline]
    fn range_dot(&self, start: usize, end: usize, x: &[Real]) -> Real {
        self.val[start..end]
            .iter()
            .zip(&self.col[start..end])
            .fold(0.0, |s, (v, &c)| s + v * x[c as usize])
    }

    /// `r = b − A x`.
    fn residual(&self, x: &[Real], b: &[Real], r: &mut [Real]) {
        for i in 0..self.n() {
            r[i] = b[i] - self.row_dot(i, x);
        }
    }

    /// `r = b − A x` and the restriction `coarse[agg_i] += r_i` (rows in order, so each coarse
    /// sum adds its cells' residuals in increasing cell order, as a separate pass would).
    fn residual_restrict(
        &self,
        x: &[Real],
        b: &[Real],
        r: &mut [Real],
        agg: &[usize],
        coarse: &mut [Real],
    ) {
        for (i, ((r, &b), &c)) in r.iter_mut().zip(b).zip(agg).enumerate() {
            let ri = b - self.row_dot(i, x);
            *r = ri;
            coarse[c] += ri;
        }
    }

    /// `out = A x`.
    fn multiply(&self, x: &[Real], out: &mut [Real]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.row_dot(i, x);
        }
    }

    /// One forward Gauss–Seidel sweep; `from_zero`: `x` is zero on entry, so the entries
    /// right of the diagonal contribute nothing. The coupling to the cell just updated
    /// (column `i − 1`, the last entry left of the diagonal when present) is applied last,
    /// from a register: the row-to-row dependency chain is one multiply and one subtraction.
    fn forward_sweep(&self, x: &mut [Real], b: &[Real], from_zero: bool) {
        let mut previous = 0.0;
        for i in 0..self.n() {
            let (start, d, end) = (self.row_ptr[i], self.diag[i], self.row_ptr[i + 1]);
            let (lo_end, link) = if d > start && self.col[d - 1] as usize + 1 == i {
                (d - 1, self.val[d - 1])
            } else {
                (d, 0.0)
            };
            let lo = self.range_dot(start, lo_end, x);
            let hi = if from_zero {
                0.0
            } else {
                self.range_dot(d + 1, end, x)
            };
            let inv = self.inv_diag[i];
            let xi = (b[i] - hi - lo) * inv - (link * inv) * previous;
            x[i] = xi;
            previous = xi;
        }
    }

    /// One backward Gauss–Seidel sweep (rows in reverse; the coupling to the cell just
    /// updated, column `i + 1`, applied last as in [`Csr::forward_sweep`]).
    fn backward_sweep(&self, x: &mut [Real], b: &[Real]) {
        let mut previous = 0.0;
        for i in (0..self.n()).rev() {
            let (start, d, end) = (self.row_ptr[i], self.diag[i], self.row_ptr[i + 1]);
            let (hi_start, link) = if d + 1 < end && self.col[d + 1] as usize == i + 1 {
                (d + 2, self.val[d + 1])
            } else {
                (d + 1, 0.0)
            };
            let lo = self.range_dot(start, d, x);
            let hi = self.range_dot(hi_start, end, x);
            let inv = self.inv_diag[i];
            let xi = (b[i] - lo - hi) * inv - (link * inv) * previous;
            x[i] = xi;
            previous = xi;
        }
    }

    /// Builds the pattern from (row, col) entries, returning each entry's slot.
    fn from_entries(n: usize, entries: &mut [(usize, usize, usize)], slots: &mut [usize]) -> Csr {
        entries.sort_unstable();
        let mut row_ptr = vec![0usize; n + 1];
        let mut col = Vec::with_capacity(entries.len());
        let mut diag = vec![usize::MAX; n];
        let mut last: Option<(usize, usize)> = None;
        for &(row, c, index) in entries.iter() {
            if last != Some((row, c)) {
                // `c < n`, which `Hierarchy::prepare` keeps within `u32`.
                col.push(c as u32);
                row_ptr[row + 1] = col.len();
                if row == c {
                    diag[row] = col.len() - 1;
                }
                last = Some((row, c));
            }
            slots[index] = col.len() - 1;
        }
        for i in 0..n {
            row_ptr[i + 1] = row_ptr[i + 1].max(row_ptr[i]);
        }
        let nnz = col.len();
        Csr {
            row_ptr,
            col,
            diag,
            val: vec![0.0; nnz],
            inv_diag: vec![0.0; n],
        }
    }

    /// Position of entry (i, j), if stored.
    fn find(&self, i: usize, j: usize) -> Option<usize> {
        let row = &self.col[self.row_ptr[i]..self.row_ptr[i + 1]];
        let j = u32::try_from(j).ok()?;
        row.binary_search(&j).ok().map(|k| self.row_ptr[i] + k)
    }

    /// The pattern of `P^T A P` for the aggregation `agg` into `nc` cells, and the coarse slot
    /// of each fine entry.
    fn coarsen(&self, agg: &[usize], nc: usize) -> (Csr, Vec<usize>) {
        let mut entries = Vec::with_capacity(self.col.len());
        for i in 0..self.n() {
            for k in self.row_ptr[i]..self.row_ptr[i + 1] {
                entries.push((agg[i], agg[self.col[k] as usize], k));
            }
        }
        let mut slots = vec![0; self.col.len()];
        let coarse = Csr::from_entries(nc, &mut entries, &mut slots);
        (coarse, slots)
    }

    /// Coarse values: the sum of the fine values mapped to each slot, in fine entry order.
    fn restrict_values(&self, slots: &[usize], coarse: &mut Csr) {
        coarse.val.iter_mut().for_each(|v| *v = 0.0);
        for (k, &slot) in slots.iter().enumerate() {
            coarse.val[slot] += self.val[k];
        }
    }

    /// Pairwise agglomeration: every unmerged cell with its strongest unmerged neighbour.
    fn pair(&self) -> (Vec<usize>, usize) {
        const UNSET: usize = usize::MAX;
        let n = self.n();
        let weight = |i: usize, k: usize| -> Real {
            let j = self.col[k] as usize;
            let back = self.find(j, i).map_or(0.0, |t| self.val[t].abs());
            self.val[k].abs() + back
        };
        let mut agg = vec![UNSET; n];
        let mut nc = 0;
        for i in 0..n {
            if agg[i] != UNSET {
                continue;
            }
            let (mut free, mut free_w) = (UNSET, 0.0);
            let (mut taken, mut taken_w) = (UNSET, 0.0);
            for k in self.row_ptr[i]..self.row_ptr[i + 1] {
                let j = self.col[k] as usize;
                if j == i {
                    continue;
                }
                let w = weight(i, k);
                if agg[j] == UNSET {
                    if w > free_w {
                        (free, free_w) = (j, w);
                    }
                } else if w > taken_w {
                    (taken, taken_w) = (j, w);
                }
            }
            if free != UNSET {
                agg[i] = nc;
                agg[free] = nc;
                nc += 1;
            } else if taken != UNSET {
                agg[i] = agg[taken];
            } else {
                agg[i] = nc;
                nc += 1;
            }
        }
        (agg, nc)
    }
}

/// One level: its matrix, the map of its cells onto the next level, and work vectors.
#[derive(Debug, Default)]
struct Level {
    a: Csr,
    /// Cell → cell of the next coarser level (empty on the coarsest).
    agg: Vec<usize>,
    /// Entry → entry of the next coarser level's matrix (empty on the coarsest).
    to_coarse: Vec<usize>,
    x: Vec<Real>,
    b: Vec<Real>,
    r: Vec<Real>,
    d: Vec<Real>,
    t: Vec<Real>,
    /// The K-cycle's vectors on this level (allocated on first use).
    k: KVectors,
}

/// The two flexible-CG steps of the K-cycle on one coarse level: the preconditioned residuals
/// `c1`, `c2`, their products `v = A c`, and the residual after the first step.
#[derive(Debug, Default)]
struct KVectors {
    c1: Vec<Real>,
    v1: Vec<Real>,
    c2: Vec<Real>,
    v2: Vec<Real>,
    r2: Vec<Real>,
}

impl KVectors {
    fn ready(&mut self, n: usize) {
        for v in [
            &mut self.c1,
            &mut self.v1,
            &mut self.c2,
            &mut self.v2,
            &mut self.r2,
        ] {
            v.resize(n, 0.0);
        }
    }
}

fn dot(a: &[Real], b: &[Real]) -> Real {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl Level {
    fn new(a: Csr) -> Level {
        let n = a.n();
        Level {
            a,
            x: vec![0.0; n],
            b: vec![0.0; n],
            r: vec![0.0; n],
            d: vec![0.0; n],
            t: vec![0.0; n],
            ..Level::default()
        }
    }
}

/// What the agglomeration was built for: the fine pattern and the controls that shape it.
#[derive(Debug, Default, PartialEq)]
struct Key {
    n: usize,
    owner: Vec<usize>,
    neighbour: Vec<usize>,
    interfaces: Vec<(usize, usize)>,
    coarsest_cells: usize,
    merge_passes: usize,
}

/// Slots of the LDU coefficients in the finest level's compressed rows.
#[derive(Debug, Default)]
struct FineSlots {
    diag: Vec<usize>,
    upper: Vec<usize>,
    lower: Vec<usize>,
    interfaces: Vec<usize>,
}

/// Dense LU (partial pivoting) of the coarsest level.
#[derive(Debug, Default)]
struct DenseLu {
    n: usize,
    lu: Vec<Real>,
    perm: Vec<usize>,
    zero_pivot: Vec<bool>,
    y: Vec<Real>,
}

impl DenseLu {
    fn factorise(&mut self, a: &Csr) {
        let n = a.n();
        self.n = n;
        self.lu.clear();
        self.lu.resize(n * n, 0.0);
        for i in 0..n {
            for k in a.row_ptr[i]..a.row_ptr[i + 1] {
                self.lu[i * n + a.col[k] as usize] = a.val[k];
            }
        }
        let scale = self.lu.iter().fold(0.0, |m: Real, v| m.max(v.abs()));
        let tiny = 1e-12 * scale;
        self.perm = (0..n).collect();
        self.zero_pivot = vec![false; n];
        self.y = vec![0.0; n];
        let lu = &mut self.lu;
        for k in 0..n {
            let mut p = k;
            for i in k + 1..n {
                if lu[i * n + k].abs() > lu[p * n + k].abs() {
                    p = i;
                }
            }
            if p != k {
                for j in 0..n {
                    lu.swap(k * n + j, p * n + j);
                }
                self.perm.swap(k, p);
            }
            let pivot = lu[k * n + k];
            if pivot.abs() <= tiny || pivot.is_nan() {
                self.zero_pivot[k] = true;
                for i in k + 1..n {
                    lu[i * n + k] = 0.0;
                }
                continue;
            }
            for i in k + 1..n {
                let l = lu[i * n + k] / pivot;
                lu[i * n + k] = l;
                if l != 0.0 {
                    for j in k + 1..n {
                        lu[i * n + j] -= l * lu[k * n + j];
                    }
                }
            }
        }
    }

    fn solve(&mut self, b: &[Real], x: &mut [Real]) {
        let n = self.n;
        let lu = &self.lu;
        for i in 0..n {
            let mut s = b[self.perm[i]];
            for j in 0..i {
                s -= lu[i * n + j] * self.y[j];
            }
            self.y[i] = s;
        }
        for i in (0..n).rev() {
            if self.zero_pivot[i] {
                x[i] = 0.0;
                continue;
            }
            let mut s = self.y[i];
            for j in i + 1..n {
                s -= lu[i * n + j] * x[j];
            }
            x[i] = s / lu[i * n + i];
        }
    }
}

/// A GAMG hierarchy: the agglomeration (kept while the pattern stays the same) and the
/// coarse matrices of the current coefficients.
#[derive(Debug, Default)]
pub struct Hierarchy {
    key: Option<Key>,
    builds: usize,
    slots: FineSlots,
    levels: Vec<Level>,
    dense: Option<DenseLu>,
}

impl Hierarchy {
    /// How many times the agglomeration was built (1 while the pattern is unchanged).
    pub fn builds(&self) -> usize {
        self.builds
    }

    /// Cells per level, finest first (empty before the first solve).
    pub fn level_sizes(&self) -> Vec<usize> {
        self.levels.iter().map(|l| l.a.n()).collect()
    }

    fn key(system: &LduSystem<'_>, params: &GamgParams) -> Key {
        Key {
            n: system.n(),
            owner: system.owner.to_vec(),
            neighbour: system.neighbour.to_vec(),
            interfaces: system.interfaces.iter().map(|&(r, c, _)| (r, c)).collect(),
            coarsest_cells: params.coarsest_cells,
            merge_passes: params.merge_passes,
        }
    }

    fn key_matches(&self, system: &LduSystem<'_>, params: &GamgParams) -> bool {
        let Some(key) = &self.key else {
            return false;
        };
        key.n == system.n()
            && key.coarsest_cells == params.coarsest_cells
            && key.merge_passes == params.merge_passes
            && key.owner == system.owner
            && key.neighbour == system.neighbour
            && key.interfaces.len() == system.interfaces.len()
            && key
                .interfaces
                .iter()
                .zip(system.interfaces)
                .all(|(a, b)| a.0 == b.0 && a.1 == b.1)
    }

    /// The finest level's pattern and the slots of the LDU coefficients in it.
    fn fine_pattern(system: &LduSystem<'_>) -> (Csr, FineSlots) {
        let n = system.n();
        let faces = system.upper.len();
        let mut entries = Vec::with_capacity(n + 2 * faces + system.interfaces.len());
        for i in 0..n {
            entries.push((i, i, i));
        }
        for f in 0..faces {
            let (o, nb) = (system.owner[f], system.neighbour[f]);
            entries.push((o, nb, n + f));
            entries.push((nb, o, n + faces + f));
        }
        for (k, &(row, col, _)) in system.interfaces.iter().enumerate() {
            entries.push((row, col, n + 2 * faces + k));
        }
        let mut slots = vec![0; entries.len()];
        let a = Csr::from_entries(n, &mut entries, &mut slots);
        let fine = FineSlots {
            diag: slots[..n].to_vec(),
            upper: slots[n..n + faces].to_vec(),
            lower: slots[n + faces..n + 2 * faces].to_vec(),
            interfaces: slots[n + 2 * faces..].to_vec(),
        };
        (a, fine)
    }

    /// The finest level's values from the LDU coefficients.
    fn fill_fine(&mut self, system: &LduSystem<'_>) {
        let a = &mut self.levels[0].a;
        a.val.iter_mut().for_each(|v| *v = 0.0);
        for (i, &d) in system.diag.iter().enumerate() {
            a.val[self.slots.diag[i]] += d;
        }
        for f in 0..system.upper.len() {
            a.val[self.slots.upper[f]] += system.upper[f];
            a.val[self.slots.lower[f]] += system.lower[f];
        }
        for (k, &(_, _, c)) in system.interfaces.iter().enumerate() {
            a.val[self.slots.interfaces[k]] += c;
        }
    }

    /// Builds the agglomeration from the finest level (whose values are filled).
    fn agglomerate(&mut self, params: &GamgParams) {
        self.levels.truncate(1);
        loop {
            let current = self.levels.last().expect("finest level");
            let n = current.a.n();
            if n <= params.coarsest_cells || self.levels.len() >= MAX_LEVELS {
                break;
            }
            // Repeated pairing: cells → pairs → pairs of pairs ...
            let mut agg: Vec<usize> = (0..n).collect();
            let mut nc = n;
            let mut graph: Option<Csr> = None;
            for _ in 0..params.merge_passes {
                let g = graph.as_ref().unwrap_or(&current.a);
                let (pairs, m) = g.pair();
                if m == g.n() {
                    break;
                }
                let (mut coarse, slots) = g.coarsen(&pairs, m);
                g.restrict_values(&slots, &mut coarse);
                for a in agg.iter_mut() {
                    *a = pairs[*a];
                }
                nc = m;
                graph = Some(coarse);
                if nc <= params.coarsest_cells {
                    break;
                }
            }
            if nc as Real > STALL_FRACTION * n as Real {
                break;
            }
            let (mut coarse, slots) = current.a.coarsen(&agg, nc);
            current.a.restrict_values(&slots, &mut coarse);
            let current = self.levels.last_mut().expect("finest level");
            current.agg = agg;
            current.to_coarse = slots;
            self.levels.push(Level::new(coarse));
        }
    }

    /// Makes the hierarchy ready for `system`: (re)builds the agglomeration when the pattern
    /// or the agglomeration controls changed, otherwise recomputes the coarse coefficients.
    ///
    /// # Errors
    /// [`CfdError::Core`] naming the level and cell of a zero or non-finite diagonal (Gauss–
    /// Seidel divides by it).
    pub fn prepare(
        &mut self,
        system: &LduSystem<'_>,
        params: &GamgParams,
        field: &str,
    ) -> CfdResult<()> {
        if u32::try_from(system.n()).is_err() {
            return Err(xdem_core::CoreError::invalid(
                format!("cells of `{field}` (GAMG)"),
                system.n() as Real,
                "at most 2^32 − 1 (32-bit column indices)",
            )
            .into());
        }
        if self.key_matches(system, params) {
            self.fill_fine(system);
            for l in 0..self.levels.len() - 1 {
                let (fine, coarse) = self.levels.split_at_mut(l + 1);
                let fine = &fine[l];
                fine.a.restrict_values(&fine.to_coarse, &mut coarse[0].a);
            }
        } else {
            let (a, slots) = Self::fine_pattern(system);
            self.slots = slots;
            self.levels = vec![Level::new(a)];
            self.fill_fine(system);
            self.agglomerate(params);
            self.key = Some(Self::key(system, params));
            self.builds += 1;
        }
        let last = self.levels.len() - 1;
        let dense = self.levels[last].a.n() <= MAX_COARSEST_CELLS;
        for (l, level) in self.levels.iter_mut().enumerate() {
            if l == last && dense {
                continue;
            }
            let a = &mut level.a;
            for i in 0..a.n() {
                let d = a.val[a.diag[i]];
                if !(d.is_finite() && d != 0.0) {
                    return Err(xdem_core::CoreError::invalid(
                        format!("diagonal of `{field}` (GAMG level {l}, cell {i})"),
                        d,
                        "a finite non-zero coefficient (Gauss–Seidel smoothing)",
                    )
                    .into());
                }
                a.inv_diag[i] = 1.0 / d;
            }
        }
        if dense {
            self.dense
                .get_or_insert_with(DenseLu::default)
                .factorise(&self.levels[last].a);
        } else {
            self.dense = None;
        }
        Ok(())
    }

    /// One V-cycle on `A x = b` from the guess in `x` (`x0_zero`: that guess is zero);
    /// `scale` applies the correction scaling.
    fn cycle(
        &mut self,
        x0: &mut [Real],
        b0: &[Real],
        x0_zero: bool,
        pre: usize,
        post: usize,
        scale: bool,
    ) {
        let last = self.levels.len() - 1;
        for l in 0..last {
            let (head, tail) = self.levels.split_at_mut(l + 1);
            let level = &mut head[l];
            let next = &mut tail[0];
            let Level {
                a, agg, x, b, r, ..
            } = level;
            let (x, b): (&mut [Real], &[Real]) = if l == 0 { (&mut *x0, b0) } else { (x, b) };
            // Coarse levels start from zero.
            let zero = l > 0 || x0_zero;
            for sweep in 0..pre {
                a.forward_sweep(x, b, zero && sweep == 0);
            }
            next.b.iter_mut().for_each(|v| *v = 0.0);
            a.residual_restrict(x, b, r, agg, &mut next.b);
            next.x.iter_mut().for_each(|v| *v = 0.0);
        }
        {
            let level = &mut self.levels[last];
            let Level { a, x, b, .. } = level;
            let (x, b): (&mut [Real], &[Real]) = if last == 0 { (&mut *x0, b0) } else { (x, b) };
            match &mut self.dense {
                Some(lu) => lu.solve(b, x),
                None => {
                    for sweep in 0..COARSEST_SWEEPS {
                        a.forward_sweep(x, b, (last > 0 || x0_zero) && sweep == 0);
                        a.backward_sweep(x, b);
                    }
                }
            }
        }
        for l in (0..last).rev() {
            let (head, tail) = self.levels.split_at_mut(l + 1);
            let level = &mut head[l];
            let next = &tail[0];
            let Level {
                a,
                agg,
                x,
                b,
                r,
                d,
                t,
                ..
            } = level;
            let (x, b): (&mut [Real], &[Real]) = if l == 0 { (&mut *x0, b0) } else { (x, b) };
            for (di, &c) in d.iter_mut().zip(agg.iter()) {
                *di = next.x[c];
            }
            let mut alpha = 1.0;
            if scale {
                a.multiply(d, t);
                let num: Real = d.iter().zip(r.iter()).map(|(d, r)| d * r).sum();
                let den: Real = d.iter().zip(t.iter()).map(|(d, t)| d * t).sum();
                // Both negative for a negative-definite matrix (OpenFOAM's sign of −∇²).
                let ratio = num / den;
                if ratio.is_finite() && ratio > 0.0 {
                    alpha = ratio;
                }
            }
            for (xi, di) in x.iter_mut().zip(d.iter()) {
                *xi += alpha * di;
            }
            for _ in 0..post {
                a.backward_sweep(x, b);
            }
        }
    }

    /// `z = M⁻¹ r`: one V-cycle from zero without correction scaling (a fixed linear operator,
    /// symmetric when the sweep counts are equal).
    pub(super) fn precondition(&mut self, params: &GamgParams, r: &[Real], z: &mut [Real]) {
        match params.cycle {
            Cycle::V => {
                z.iter_mut().for_each(|v| *v = 0.0);
                self.cycle(z, r, true, params.pre_sweeps, params.post_sweeps, false);
            }
            Cycle::K => k_cycle(
                &mut self.levels,
                &mut self.dense,
                r,
                z,
                params.pre_sweeps,
                params.post_sweeps,
            ),
        }
    }

    /// `x += α K(b − A x)`: one K-cycle on the residual equation, its correction scaled by
    /// `α = e·r / e·Ae` when [`GamgParams::scale_correction`] is set.
    fn k_correct(&mut self, x: &mut [Real], b: &[Real], params: &GamgParams) {
        let mut r = std::mem::take(&mut self.levels[0].d);
        let mut e = std::mem::take(&mut self.levels[0].t);
        self.levels[0].a.residual(x, b, &mut r);
        k_cycle(
            &mut self.levels,
            &mut self.dense,
            &r,
            &mut e,
            params.pre_sweeps,
            params.post_sweeps,
        );
        let mut alpha = 1.0;
        if params.scale_correction {
            let mut ae = std::mem::take(&mut self.levels[0].x);
            self.levels[0].a.multiply(&e, &mut ae);
            let ratio = dot(&e, &r) / dot(&e, &ae);
            if ratio.is_finite() && ratio > 0.0 {
                alpha = ratio;
            }
            self.levels[0].x = ae;
        }
        for (x, &e) in x.iter_mut().zip(&e) {
            *x += alpha * e;
        }
        self.levels[0].d = r;
        self.levels[0].t = e;
    }

    /// `Σ |b − A x|` on the finest level.
    fn residual_sum(&mut self, x: &[Real], b: &[Real]) -> Real {
        let level = &mut self.levels[0];
        level.a.residual(x, b, &mut level.r);
        level.r.iter().map(|v| v.abs()).sum()
    }
}

/// The coarsest level's solve of `A x = b` from zero: dense LU, or symmetric sweep pairs when
/// the level is too large for it.
fn coarsest_solve(level: &mut Level, dense: &mut Option<DenseLu>, b: &[Real], x: &mut [Real]) {
    match dense {
        Some(lu) => lu.solve(b, x),
        None => {
            for sweep in 0..COARSEST_SWEEPS {
                level.a.forward_sweep(x, b, sweep == 0);
                level.a.backward_sweep(x, b);
            }
        }
    }
}

/// `x ≈ A⁻¹ b` on `levels[0]` by one K-cycle from zero: pre-sweeps, restriction, the coarse
/// correction of [`k_coarse_correction`], prolongation, post-sweeps.
fn k_cycle(
    levels: &mut [Level],
    dense: &mut Option<DenseLu>,
    b: &[Real],
    x: &mut [Real],
    pre: usize,
    post: usize,
) {
    let (level, coarser) = levels.split_first_mut().expect("a level");
    if coarser.is_empty() {
        coarsest_solve(level, dense, b, x);
        return;
    }
    let mut rc = std::mem::take(&mut coarser[0].b);
    let mut ec = std::mem::take(&mut coarser[0].x);
    rc.iter_mut().for_each(|v| *v = 0.0);
    if pre == 0 {
        // From zero the residual is `b` itself: restrict it without a product.
        x.iter_mut().for_each(|v| *v = 0.0);
        for (&bi, &c) in b.iter().zip(level.agg.iter()) {
            rc[c] += bi;
        }
    } else {
        for sweep in 0..pre {
            level.a.forward_sweep(x, b, sweep == 0);
        }
        level
            .a
            .residual_restrict(x, b, &mut level.r, &level.agg, &mut rc);
    }
    k_coarse_correction(coarser, dense, &rc, &mut ec, pre, post);
    for (xi, &c) in x.iter_mut().zip(level.agg.iter()) {
        *xi += ec[c];
    }
    coarser[0].b = rc;
    coarser[0].x = ec;
    for _ in 0..post {
        level.a.backward_sweep(x, b);
    }
}

/// The coarse correction `e ≈ A⁻¹ r` on `levels[0]`: the direct solve on the coarsest level,
/// else up to two flexible-CG steps preconditioned by the K-cycle of `levels[0]`.
fn k_coarse_correction(
    levels: &mut [Level],
    dense: &mut Option<DenseLu>,
    r: &[Real],
    e: &mut [Real],
    pre: usize,
    post: usize,
) {
    if levels.len() == 1 {
        coarsest_solve(&mut levels[0], dense, r, e);
        return;
    }
    let mut k = std::mem::take(&mut levels[0].k);
    k.ready(r.len());
    k_cycle(levels, dense, r, &mut k.c1, pre, post);
    levels[0].a.multiply(&k.c1, &mut k.v1);
    let rho1 = dot(&k.c1, &k.v1);
    let alpha1 = dot(&k.c1, r);
    let s1 = alpha1 / rho1;
    if !s1.is_finite() {
        // A zero correction (a zero residual, or a null-space direction): nothing to add.
        e.iter_mut().for_each(|v| *v = 0.0);
        levels[0].k = k;
        return;
    }
    for ((r2, &r), &v1) in k.r2.iter_mut().zip(r).zip(&k.v1) {
        *r2 = r - s1 * v1;
    }
    let norm = |v: &[Real]| dot(v, v).sqrt();
    let (mut a1, mut a2) = (s1, 0.0);
    if norm(&k.r2) > K_CYCLE_THRESHOLD * norm(r) {
        let r2 = std::mem::take(&mut k.r2);
        k_cycle(levels, dense, &r2, &mut k.c2, pre, post);
        k.r2 = r2;
        levels[0].a.multiply(&k.c2, &mut k.v2);
        let gamma = dot(&k.c2, &k.v1);
        let beta = dot(&k.c2, &k.v2);
        let alpha2 = dot(&k.c2, &k.r2);
        let rho2 = beta - gamma * gamma / rho1;
        let s2 = alpha2 / rho2;
        if s2.is_finite() {
            a1 = s1 - gamma * s2 / rho1;
            a2 = s2;
        }
    }
    if a2 == 0.0 {
        for (e, &c1) in e.iter_mut().zip(&k.c1) {
            *e = a1 * c1;
        }
    } else {
        for ((e, &c1), &c2) in e.iter_mut().zip(&k.c1).zip(&k.c2) {
            *e = a1 * c1 + a2 * c2;
        }
    }
    levels[0].k = k;
}

/// Stand-alone GAMG: V-cycles until the normalised residual is below `target` (and at least
/// `min_iterations` cycles). Returns (cycles, final normalised residual).
///
/// # Errors
/// [`CfdError::NoConvergence`] after `max_iterations` cycles, [`CfdError::Diverged`] on a
/// non-finite or exploding residual, [`CfdError::Core`] on a zero diagonal.
pub fn solve(
    hierarchy: &mut Hierarchy,
    system: &LduSystem<'_>,
    x: &mut [Real],
    b: &[Real],
    target: Real,
    params: &LinearSolverParams,
    field: &str,
) -> CfdResult<(usize, Real)> {
    let gamg = &params.gamg;
    hierarchy.prepare(system, gamg, field)?;
    let mut ax = std::mem::take(&mut hierarchy.levels[0].t);
    system.multiply(x, &mut ax);
    let norm = krylov::norm_factor(system, x, b, &ax);
    let initial = b
        .iter()
        .zip(&ax)
        .map(|(b, ax)| (b - ax).abs())
        .sum::<Real>()
        / norm;
    hierarchy.levels[0].t = ax;
    let mut residual = initial;
    let mut cycles = 0;
    while cycles < params.max_iterations && (residual >= target || cycles < params.min_iterations) {
        match gamg.cycle {
            Cycle::V => hierarchy.cycle(
                x,
                b,
                false,
                gamg.pre_sweeps,
                gamg.post_sweeps,
                gamg.scale_correction,
            ),
            Cycle::K => hierarchy.k_correct(x, b, gamg),
        }
        cycles += 1;
        residual = hierarchy.residual_sum(x, b) / norm;
        krylov::check(field, cycles, residual, initial)?;
    }
    if residual >= target && cycles >= params.max_iterations {
        return Err(CfdError::NoConvergence {
            field: field.to_string(),
            iterations: cycles,
            residual,
        });
    }
    Ok((cycles, residual))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hierarchy holding only the fine level of `system`, its values filled.
    fn filled_fine_level(system: &LduSystem<'_>) -> Hierarchy {
        let (a, slots) = Hierarchy::fine_pattern(system);
        let mut h = Hierarchy {
            slots,
            levels: vec![Level::new(a)],
            ..Hierarchy::default()
        };
        h.fill_fine(system);
        h
    }

    /// A 1-D chain `-x_{i-1} + 2 x_i - x_{i+1}` with Dirichlet ends.
    fn chain(n: usize) -> (Vec<Real>, Vec<Real>, Vec<usize>, Vec<usize>) {
        let diag = vec![2.0; n];
        let off = vec![-1.0; n - 1];
        let owner: Vec<usize> = (0..n - 1).collect();
        let neighbour: Vec<usize> = (1..n).collect();
        (diag, off, owner, neighbour)
    }

    #[test]
    fn pairing_merges_strongest_neighbours_and_singletons_join() {
        // 0 -1- 1 -5- 2 -1- 3 -1- 4: cell 0 pairs with 1 (its only free neighbour), 2 with 3
        // (1 is taken), 4 joins 3's aggregate.
        let diag = [2.0, 6.0, 7.0, 2.0, 1.0];
        let upper = [-1.0, -5.0, -1.0, -1.0];
        let owner = [0, 1, 2, 3];
        let neighbour = [1, 2, 3, 4];
        let system = LduSystem {
            diag: &diag,
            upper: &upper,
            lower: &upper,
            owner: &owner,
            neighbour: &neighbour,
            interfaces: &[],
        };
        let h = filled_fine_level(&system);
        let (agg, nc) = h.levels[0].a.pair();
        assert_eq!(nc, 2);
        assert_eq!(agg, vec![0, 0, 1, 1, 1]);
        // Galerkin coarse matrix: the face 1–2 (−5) couples the aggregates; the rest is inside.
        let (mut coarse, map) = h.levels[0].a.coarsen(&agg, nc);
        h.levels[0].a.restrict_values(&map, &mut coarse);
        let dense: Vec<Real> = (0..2)
            .flat_map(|i| (0..2).map(move |j| (i, j)))
            .map(|(i, j)| coarse.find(i, j).map_or(0.0, |k| coarse.val[k]))
            .collect();
        assert_eq!(
            dense,
            vec![2.0 + 6.0 - 2.0, -5.0, -5.0, 7.0 + 2.0 + 1.0 - 4.0]
        );
    }

    #[test]
    fn dense_lu_solves_and_zeroes_the_null_space() {
        let n = 40;
        let (diag, off, owner, neighbour) = chain(n);
        let system = LduSystem {
            diag: &diag,
            upper: &off,
            lower: &off,
            owner: &owner,
            neighbour: &neighbour,
            interfaces: &[],
        };
        let mut h = filled_fine_level(&system);
        let mut lu = DenseLu::default();
        lu.factorise(&h.levels[0].a);
        let exact: Vec<Real> = (0..n).map(|i| (i as Real * 0.3).sin()).collect();
        let mut b = vec![0.0; n];
        system.multiply(&exact, &mut b);
        let mut x = vec![0.0; n];
        lu.solve(&b, &mut x);
        for (x, e) in x.iter().zip(&exact) {
            assert!((x - e).abs() < 1e-10, "{x} vs {e}");
        }
        // Pure Neumann: the singular chain; b orthogonal to the constants is still solved.
        let mut diag = diag.clone();
        diag[0] = 1.0;
        diag[n - 1] = 1.0;
        let system = LduSystem {
            diag: &diag,
            ..system
        };
        h.fill_fine(&system);
        lu.factorise(&h.levels[0].a);
        assert_eq!(lu.zero_pivot.iter().filter(|&&z| z).count(), 1);
        let mut b = vec![0.0; n];
        b[0] = 1.0;
        b[n - 1] = -1.0;
        lu.solve(&b, &mut x);
        let mut ax = vec![0.0; n];
        system.multiply(&x, &mut ax);
        for (ax, b) in ax.iter().zip(&b) {
            assert!((ax - b).abs() < 1e-9, "{ax} vs {b}");
        }
    }

    /// With equal sweep counts the V-cycle is a symmetric operator (u·M⁻¹v = v·M⁻¹u) for a
    /// symmetric matrix, cyclic couplings included: the property CG needs of a preconditioner.
    #[test]
    fn v_cycle_is_symmetric() {
        let n = 400;
        let (mut diag, off, owner, neighbour) = chain(n);
        let interfaces = [
            (0, n - 1, -0.5),
            (n - 1, 0, -0.5),
            (7, 200, -0.25),
            (200, 7, -0.25),
        ];
        diag[0] += 0.5;
        diag[n - 1] += 0.5;
        diag[7] += 0.25;
        diag[200] += 0.25;
        let system = LduSystem {
            diag: &diag,
            upper: &off,
            lower: &off,
            owner: &owner,
            neighbour: &neighbour,
            interfaces: &interfaces,
        };
        let params = GamgParams {
            coarsest_cells: 10,
            ..GamgParams::default()
        };
        let mut h = Hierarchy::default();
        h.prepare(&system, &params, "p").unwrap();
        assert!(h.level_sizes().len() >= 4, "{:?}", h.level_sizes());
        let u: Vec<Real> = (0..n).map(|i| ((i * 37) % 11) as Real - 5.0).collect();
        let v: Vec<Real> = (0..n).map(|i| (i as Real * 0.1).cos()).collect();
        let (mut mu, mut mv) = (vec![0.0; n], vec![0.0; n]);
        h.precondition(&params, &u, &mut mu);
        h.precondition(&params, &v, &mut mv);
        let dot = |a: &[Real], b: &[Real]| a.iter().zip(b).map(|(a, b)| a * b).sum::<Real>();
        let (uv, vu) = (dot(&u, &mv), dot(&v, &mu));
        assert!((uv - vu).abs() < 1e-10 * uv.abs().max(1.0), "{uv} vs {vu}");
        // Positive definite too: u·M⁻¹u > 0.
        assert!(dot(&u, &mu) > 0.0);
    }

    #[test]
    fn bad_controls_name_the_control() {
        for (params, name) in [
            (
                GamgParams {
                    coarsest_cells: 0,
                    ..GamgParams::default()
                },
                "gamg.coarsest_cells",
            ),
            (
                GamgParams {
                    coarsest_cells: MAX_COARSEST_CELLS + 1,
                    ..GamgParams::default()
                },
                "gamg.coarsest_cells",
            ),
            (
                GamgParams {
                    merge_passes: 0,
                    ..GamgParams::default()
                },
                "gamg.merge_passes",
            ),
            (
                GamgParams {
                    pre_sweeps: 0,
                    post_sweeps: 0,
                    ..GamgParams::default()
                },
                "gamg.post_sweeps",
            ),
            (
                GamgParams {
                    pre_sweeps: 101,
                    ..GamgParams::default()
                },
                "gamg.pre_sweeps",
            ),
        ] {
            let error = params.validate().unwrap_err();
            assert!(
                matches!(
                    error,
                    CfdError::Core(xdem_core::CoreError::InvalidParameter { .. })
                ),
                "{error:?}"
            );
            assert!(error.to_string().contains(name), "{name}: {error}");
        }
        GamgParams::default().validate().unwrap();
    }
}
