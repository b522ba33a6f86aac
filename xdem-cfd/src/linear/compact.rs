//! A row-wise copy of an LDU system's pattern with 32-bit indices, for the Krylov kernels.
//!
//! [`LduSystem::multiply`] walks the faces and scatters two products per face into the rows
//! of its owner and neighbour. Per row, that adds to `diag·x` the face terms in increasing
//! face order (each as the owner's `upper` or the neighbour's `lower` term), then the
//! interface terms in their order. [`CompactOperator`] lists each row's entries in exactly that
//! order (compressed rows), so its row-wise product performs the same additions in the same
//! order: the same bits, with sequential writes, half the index bytes (`u32`), and rows that
//! can be shared out between threads without changing a bit.
//!
//! The pattern (row starts, columns, and where each face's coefficients go) depends only on the
//! addressing, so it is built on first use and reused while the addressing stays the same; each
//! solve copies the coefficients into row order once ([`CompactOperator::prepare`]).

use super::LduSystem;
use crate::error::{CfdError, CfdResult};
use xdem_core::Real;

/// Rows at or above which [`CompactOperator::multiply`] shares the rows out over the rayon
/// threads (below, the fork and the separate pass of the dot products cost more than they
/// save: on the 64,000-cell cavity, 2 threads, the parallel product made the whole run 1.06×
/// slower, sitting S12a). The bits do not depend on it; the unit tests lower it so that their
/// small systems take the parallel path.
#[cfg(not(test))]
pub(crate) const PARALLEL_ROWS: usize = 1 << 20;
#[cfg(test)]
pub(crate) const PARALLEL_ROWS: usize = 16_384;

/// Rows per rayon task in the parallel product.
const ROWS_PER_TASK: usize = 4_096;

/// Compressed-row pattern and per-solve coefficients of an [`LduSystem`] (see the module
/// documentation).
#[derive(Debug, Default)]
pub(crate) struct CompactOperator {
    /// Unknowns of the cached pattern.
    n: usize,
    /// Owner per internal face.
    pub(crate) owner: Vec<u32>,
    /// Neighbour per internal face.
    pub(crate) neighbour: Vec<u32>,
    /// (row, column) per interface entry.
    interface_pattern: Vec<(u32, u32)>,
    /// Start of each row's entries in `column`/`values`; `n + 1` entries.
    row_start: Vec<u32>,
    /// Column per entry.
    column: Vec<u32>,
    /// Entry that holds face `f`'s `upper` (owner's row).
    upper_slot: Vec<u32>,
    /// Entry that holds face `f`'s `lower` (neighbour's row).
    lower_slot: Vec<u32>,
    /// Entry per interface.
    interface_slot: Vec<u32>,
    /// Coefficient per entry, of the system last prepared.
    values: Vec<Real>,
    /// How many times the pattern was built.
    builds: usize,
}

/// The sum of no terms, as `Iterator::sum` starts it: a fused sum that adds its terms to this
/// in the same order gives the same bits as `.sum()`.
pub(crate) fn empty_sum() -> Real {
    std::iter::empty::<Real>().sum()
}

/// A `u32` copy of an index, or the error naming it.
fn index32(what: &str, face: usize, index: usize, n: usize) -> CfdResult<u32> {
    if index >= n {
        return Err(CfdError::InvalidAddressing {
            face,
            reason: format!("{what} {index} is not a cell of the {n}-cell system"),
        });
    }
    u32::try_from(index).map_err(|_| CfdError::InvalidAddressing {
        face,
        reason: format!("{what} {index} does not fit 32-bit addressing"),
    })
}

impl CompactOperator {
    /// How many times the pattern was built (1 while the addressing stays the same).
    #[cfg(test)]
    pub(crate) fn builds(&self) -> usize {
        self.builds
    }

    /// Makes the operator hold `system`: reuses the pattern if the addressing is the cached one
    /// (checked face by face while the coefficients are copied), else builds it first.
    ///
    /// # Errors
    /// [`CfdError::Core`] (length mismatch) when `lower` differs from `upper` in length or
    /// `owner`/`neighbour` are shorter; [`CfdError::InvalidAddressing`] naming the face (or interface, counted after
    /// the faces) whose index is not a cell, or a system too large for 32-bit indices.
    pub(crate) fn prepare(&mut self, system: &LduSystem<'_>) -> CfdResult<()> {
        let faces = system.upper.len();
        // Owners and neighbours may run on over the boundary faces (a mesh's lists); the
        // first `upper.len()` are the internal faces'.
        for (name, len, enough) in [
            (
                "lower coefficients",
                system.lower.len(),
                system.lower.len() == faces,
            ),
            (
                "face owners",
                system.owner.len(),
                system.owner.len() >= faces,
            ),
            (
                "face neighbours",
                system.neighbour.len(),
                system.neighbour.len() >= faces,
            ),
        ] {
            if !enough {
                return Err(xdem_core::CoreError::LengthMismatch {
                    name: name.to_string(),
                    expected: faces,
                    actual: len,
                }
                .into());
            }
        }
        if !self.load(system) {
            self.build(system)?;
            let loaded = self.load(system);
            debug_assert!(loaded, "a freshly built pattern matches its system");
        }
        Ok(())
    }

    /// Copies the coefficients into row order if the pattern is `system`'s; false if not.
    fn load(&mut self, system: &LduSystem<'_>) -> bool {
        let faces = system.upper.len();
        if self.builds == 0
            || self.n != system.n()
            || self.owner.len() != faces
            || self.interface_pattern.len() != system.interfaces.len()
        {
            return false;
        }
        let values = &mut self.values;
        for (((&o, &nb), (&o32, &nb32)), ((&u, &l), (&us, &ls))) in system.owner[..faces]
            .iter()
            .zip(&system.neighbour[..faces])
            .zip(self.owner.iter().zip(&self.neighbour))
            .zip(
                system
                    .upper
                    .iter()
                    .zip(system.lower)
                    .zip(self.upper_slot.iter().zip(&self.lower_slot)),
            )
        {
            if o != o32 as usize || nb != nb32 as usize {
                return false;
            }
            values[us as usize] = u;
            values[ls as usize] = l;
        }
        for ((&(row, col, a), &(r32, c32)), &slot) in system
            .interfaces
            .iter()
            .zip(&self.interface_pattern)
            .zip(&self.interface_slot)
        {
            if row != r32 as usize || col != c32 as usize {
                return false;
            }
            values[slot as usize] = a;
        }
        true
    }

    /// Builds the pattern of `system` (entries of each row in face order, then interfaces).
    fn build(&mut self, system: &LduSystem<'_>) -> CfdResult<()> {
        let n = system.n();
        let faces = system.upper.len();
        let entries = 2 * faces + system.interfaces.len();
        if u32::try_from(entries).is_err() || u32::try_from(n).is_err() {
            return Err(CfdError::InvalidAddressing {
                face: faces,
                reason: format!(
                    "{n} cells and {entries} off-diagonal entries do not fit 32-bit addressing"
                ),
            });
        }
        let mut owner = Vec::with_capacity(faces);
        let mut neighbour = Vec::with_capacity(faces);
        for (f, (&o, &nb)) in system.owner[..faces]
            .iter()
            .zip(&system.neighbour[..faces])
            .enumerate()
        {
            owner.push(index32("owner", f, o, n)?);
            neighbour.push(index32("neighbour", f, nb, n)?);
        }
        let mut interface_pattern = Vec::with_capacity(system.interfaces.len());
        for (j, &(row, col, _)) in system.interfaces.iter().enumerate() {
            interface_pattern.push((
                index32("interface row", faces + j, row, n)?,
                index32("interface column", faces + j, col, n)?,
            ));
        }
        let mut count = vec![0u32; n + 1];
        for (&o, &nb) in owner.iter().zip(&neighbour) {
            count[o as usize + 1] += 1;
            count[nb as usize + 1] += 1;
        }
        for &(row, _) in &interface_pattern {
            count[row as usize + 1] += 1;
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let row_start = count;
        let mut next: Vec<u32> = row_start[..n].to_vec();
        let mut column = vec![0u32; entries];
        let mut upper_slot = Vec::with_capacity(faces);
        let mut lower_slot = Vec::with_capacity(faces);
        let mut take = |row: u32, col: u32| {
            let slot = next[row as usize];
            next[row as usize] += 1;
            column[slot as usize] = col;
            slot
        };
        // Face order first (owner's term before neighbour's, as the face loop adds them)...
        for (&o, &nb) in owner.iter().zip(&neighbour) {
            upper_slot.push(take(o, nb));
            lower_slot.push(take(nb, o));
        }
        // ...then the interfaces in their order.
        let interface_slot = interface_pattern
            .iter()
            .map(|&(row, col)| take(row, col))
            .collect();
        *self = CompactOperator {
            n,
            owner,
            neighbour,
            interface_pattern,
            row_start,
            column,
            upper_slot,
            lower_slot,
            interface_slot,
            values: vec![0.0; entries],
            builds: self.builds + 1,
        };
        Ok(())
    }

    /// Row `i` of `A x` in the face loop's order: `diag·x` then the entries in row order.
    #[inline(always)]
    fn row(&self, start: u32, end: u32, d: Real, xi: Real, x: &[Real]) -> Real {
        let (start, end) = (start as usize, end as usize);
        let mut sum = d * xi;
        for (&c, &a) in self.column[start..end].iter().zip(&self.values[start..end]) {
            sum += a * x[c as usize];
        }
        sum
    }

    /// Rows `first..first + out.len()` of `A x` into `out`.
    fn rows(&self, diag: &[Real], x: &[Real], first: usize, out: &mut [Real]) {
        let m = out.len();
        let starts = &self.row_start[first..=first + m];
        for (((o, w), &d), &xi) in out
            .iter_mut()
            .zip(starts.windows(2))
            .zip(&diag[first..first + m])
            .zip(&x[first..first + m])
        {
            *o = self.row(w[0], w[1], d, xi, x);
        }
    }

    /// `out = A x` of the prepared system with diagonal `diag` (bitwise as
    /// [`LduSystem::multiply`]; rows shared over the rayon threads from [`PARALLEL_ROWS`] rows,
    /// each row summed alone, so the bits do not depend on the thread count).
    pub(crate) fn multiply(&self, diag: &[Real], x: &[Real], out: &mut [Real]) {
        let n = out.len();
        if n >= PARALLEL_ROWS && rayon::current_num_threads() > 1 {
            use rayon::prelude::*;
            out.par_chunks_mut(ROWS_PER_TASK)
                .enumerate()
                .for_each(|(k, chunk)| self.rows(diag, x, k * ROWS_PER_TASK, chunk));
        } else {
            self.rows(diag, x, 0, out);
        }
    }

    /// `out = A x`, then `each(i, out_i)` for every row in increasing `i` (fused into the
    /// product's pass on one thread, a pass after the parallel product): sums that `each`
    /// accumulates come out as if summed left to right after the product.
    #[inline(always)]
    pub(crate) fn multiply_then(
        &self,
        diag: &[Real],
        x: &[Real],
        out: &mut [Real],
        mut each: impl FnMut(usize, Real),
    ) {
        let n = out.len();
        if n >= PARALLEL_ROWS && rayon::current_num_threads() > 1 {
            self.multiply(diag, x, out);
            for (i, &o) in out.iter().enumerate() {
                each(i, o);
            }
        } else {
            let starts = &self.row_start[..=n];
            for (i, ((o, s), (&d, &xi))) in out
                .iter_mut()
                .zip(starts.windows(2))
                .zip(diag.iter().zip(x))
                .enumerate()
            {
                let value = self.row(s[0], s[1], d, xi, x);
                *o = value;
                each(i, value);
            }
        }
    }

    /// `ax = A x`, `Σ|b − A x|` and OpenFOAM's normalisation factor
    /// `Σ|Ax − A x̄| + Σ|b − A x̄| + 1e-20`, in one pass, bitwise as
    /// [`LduSystem::normalised_residual`] computes them (row sums in the same order as the
    /// product's terms).
    pub(crate) fn residual_and_norm(
        &self,
        diag: &[Real],
        x: &[Real],
        b: &[Real],
        ax: &mut [Real],
    ) -> (Real, Real) {
        let n = ax.len();
        let mean = x.iter().sum::<Real>() / n.max(1) as Real;
        let mut residual = empty_sum();
        let mut norm = 1e-20;
        let starts = &self.row_start[..=n];
        for ((o, s), ((&d, &xi), &bi)) in ax
            .iter_mut()
            .zip(starts.windows(2))
            .zip(diag.iter().zip(x).zip(b))
        {
            let (start, end) = (s[0] as usize, s[1] as usize);
            let mut sum = d * xi;
            let mut row_sum = d;
            for (&c, &a) in self.column[start..end].iter().zip(&self.values[start..end]) {
                sum += a * x[c as usize];
                row_sum += a;
            }
            *o = sum;
            residual += (bi - sum).abs();
            let ax_mean = row_sum * mean;
            norm += (sum - ax_mean).abs() + (bi - ax_mean).abs();
        }
        (residual, norm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A random system: `n` cells, faces between random distinct or equal cells (a face whose
    /// owner is its neighbour too tests the order of its two terms), random interfaces.
    type Parts = (
        Vec<Real>,
        Vec<Real>,
        Vec<Real>,
        Vec<usize>,
        Vec<usize>,
        Vec<(usize, usize, Real)>,
        Vec<Real>,
        Vec<Real>,
    );

    fn parts() -> impl Strategy<Value = Parts> {
        (1usize..40).prop_flat_map(|n| {
            let value = -10.0..10.0f64;
            (
                proptest::collection::vec(value.clone(), n),
                proptest::collection::vec((0..n, 0..n, value.clone(), value.clone()), 0..120),
                proptest::collection::vec((0..n, 0..n, value.clone()), 0..6),
                proptest::collection::vec(value.clone(), n),
                proptest::collection::vec(value, n),
            )
                .prop_map(|(diag, faces, interfaces, x, b)| {
                    let owner = faces.iter().map(|f| f.0).collect();
                    let neighbour = faces.iter().map(|f| f.1).collect();
                    let upper = faces.iter().map(|f| f.2).collect();
                    let lower = faces.iter().map(|f| f.3).collect();
                    (diag, upper, lower, owner, neighbour, interfaces, x, b)
                })
        })
    }

    fn system(p: &Parts) -> LduSystem<'_> {
        LduSystem {
            diag: &p.0,
            upper: &p.1,
            lower: &p.2,
            owner: &p.3,
            neighbour: &p.4,
            interfaces: &p.5,
        }
    }

    fn bits(v: &[Real]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    proptest! {
        /// The row-wise product, its fused dot products and the fused residual and norm are
        /// bit-equal to the face loop of `LduSystem::multiply` / `normalised_residual` and to
        /// separate `.sum()` dot products.
        #[test]
        fn row_wise_kernels_equal_the_face_loop_to_the_bit(p in parts()) {
            let s = system(&p);
            let n = s.n();
            let mut op = CompactOperator::default();
            op.prepare(&s).unwrap();
            let mut old = vec![0.0; n];
            s.multiply(&p.6, &mut old);
            let mut new = vec![0.0; n];
            op.multiply(s.diag, &p.6, &mut new);
            prop_assert_eq!(bits(&old), bits(&new));
            let mut fused = vec![0.0; n];
            let (mut d1, mut d2) = (empty_sum(), empty_sum());
            op.multiply_then(s.diag, &p.6, &mut fused, |i, v| {
                d1 += p.7[i] * v;
                d2 += v * v;
            });
            prop_assert_eq!(bits(&old), bits(&fused));
            let dot = |a: &[Real], b: &[Real]| -> Real { a.iter().zip(b).map(|(x, y)| x * y).sum() };
            prop_assert_eq!(dot(&p.7, &old).to_bits(), d1.to_bits());
            prop_assert_eq!(dot(&old, &old).to_bits(), d2.to_bits());
            let mut scratch = vec![0.0; n];
            let reference = s.normalised_residual(&p.6, &p.7, &mut scratch);
            let (residual, norm) = op.residual_and_norm(s.diag, &p.6, &p.7, &mut fused);
            prop_assert_eq!(bits(&scratch), bits(&fused));
            prop_assert_eq!(reference.to_bits(), (residual / norm).to_bits());
        }
    }

    /// A 3-D seven-point pattern of `m³` cells (faces ordered by owner, then neighbour, as a
    /// block mesh orders them) with varied coefficients and two interfaces.
    fn lattice(m: usize) -> Parts {
        let n = m * m * m;
        let id = |i: usize, j: usize, k: usize| i + m * (j + m * k);
        let (mut owner, mut neighbour) = (Vec::new(), Vec::new());
        for k in 0..m {
            for j in 0..m {
                for i in 0..m {
                    let c = id(i, j, k);
                    for (ok, nb) in [
                        (i + 1 < m, id((i + 1).min(m - 1), j, k)),
                        (j + 1 < m, id(i, (j + 1).min(m - 1), k)),
                        (k + 1 < m, id(i, j, (k + 1).min(m - 1))),
                    ] {
                        if ok {
                            owner.push(c);
                            neighbour.push(nb);
                        }
                    }
                }
            }
        }
        let wave = |i: usize, s: Real| -1.0 - 0.5 * ((i as Real) * s).sin();
        let upper: Vec<Real> = (0..owner.len()).map(|f| wave(f, 0.37)).collect();
        let lower: Vec<Real> = (0..owner.len()).map(|f| wave(f, 0.59)).collect();
        let diag = (0..n).map(|i| 6.5 + (i as Real * 0.11).cos()).collect();
        let x = (0..n).map(|i| (i as Real * 0.013).sin()).collect();
        let b = (0..n).map(|i| (i as Real * 0.029).cos()).collect();
        let interfaces = vec![(0, n - 1, -0.25), (n - 1, 0, -0.75)];
        (diag, upper, lower, owner, neighbour, interfaces, x, b)
    }

    /// Above the parallel threshold, 1 and 2 rayon threads give the face loop's bits.
    #[test]
    fn one_and_two_threads_give_the_same_bits() {
        let p = lattice(27);
        let s = system(&p);
        assert!(s.n() >= PARALLEL_ROWS);
        let mut old = vec![0.0; s.n()];
        s.multiply(&p.6, &mut old);
        let mut op = CompactOperator::default();
        op.prepare(&s).unwrap();
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let (new, dots) = pool.install(|| {
                let mut new = vec![0.0; s.n()];
                op.multiply(s.diag, &p.6, &mut new);
                let mut fused = vec![0.0; s.n()];
                let mut dot = empty_sum();
                op.multiply_then(s.diag, &p.6, &mut fused, |i, v| dot += p.7[i] * v);
                assert_eq!(bits(&new), bits(&fused));
                (new, dot)
            });
            assert_eq!(bits(&old), bits(&new), "{threads} threads");
            let dot: Real = p.7.iter().zip(&old).map(|(x, y)| x * y).sum();
            assert_eq!(dot.to_bits(), dots.to_bits(), "{threads} threads");
        }
    }

    /// Whole solves above the parallel threshold (CG + DIC on a symmetric, BiCGStab + DILU on
    /// an asymmetric diagonally dominant lattice system): 1 and 2 rayon threads give the same
    /// iterations, residuals and solution bits.
    #[test]
    fn solves_on_one_and_two_threads_are_bit_equal() {
        use crate::linear::{
            LinearSolverParams, Preconditioner, SolverKind, SolverWorkspace, solve,
        };
        let mut p = lattice(26);
        for symmetric in [true, false] {
            if symmetric {
                p.2 = p.1.clone();
                p.5.clear();
            }
            let mut diag = vec![0.5; p.0.len()];
            for f in 0..p.1.len() {
                diag[p.3[f]] += p.1[f].abs();
                diag[p.4[f]] += p.2[f].abs();
            }
            for &(row, _, a) in &p.5 {
                diag[row] += a.abs();
            }
            p.0 = diag;
            let params = LinearSolverParams {
                kind: if symmetric {
                    SolverKind::Cg(Preconditioner::Incomplete)
                } else {
                    SolverKind::BiCgStab
                },
                tolerance: 1e-12,
                rel_tol: 0.0,
                ..LinearSolverParams::default()
            };
            let run = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    let mut x = vec![0.0; p.0.len()];
                    let mut workspace = SolverWorkspace::default();
                    let performance =
                        solve(&system(&p), &mut x, &p.7, &params, &mut workspace, "T").unwrap();
                    (bits(&x), performance)
                })
            };
            let (one, two) = (run(1), run(2));
            assert!(one.1.iterations > 1, "{:?}", one.1);
            assert_eq!(one, two, "symmetric: {symmetric}");
        }
    }

    /// The pattern is built once and reused while the addressing stays; new coefficients are
    /// picked up; another addressing rebuilds it.
    #[test]
    fn the_pattern_is_reused_while_the_addressing_stays() {
        let mut p = lattice(4);
        let mut op = CompactOperator::default();
        op.prepare(&system(&p)).unwrap();
        p.1[3] = 42.0;
        op.prepare(&system(&p)).unwrap();
        assert_eq!(op.builds(), 1);
        let (mut old, mut new) = (vec![0.0; 64], vec![0.0; 64]);
        system(&p).multiply(&p.6, &mut old);
        op.multiply(&p.0, &p.6, &mut new);
        assert_eq!(bits(&old), bits(&new));
        p.4.swap(0, 1);
        op.prepare(&system(&p)).unwrap();
        assert_eq!(op.builds(), 2);
        system(&p).multiply(&p.6, &mut old);
        op.multiply(&p.0, &p.6, &mut new);
        assert_eq!(bits(&old), bits(&new));
    }

    /// A face naming a cell that does not exist is an error naming the face and the index.
    #[test]
    fn an_index_outside_the_system_is_named() {
        let mut p = lattice(3);
        p.4[5] = 99;
        let err = CompactOperator::default().prepare(&system(&p)).unwrap_err();
        assert!(
            matches!(err, CfdError::InvalidAddressing { face: 5, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("99"), "{err}");
        p.4[5] = 0;
        p.2.pop();
        let err = CompactOperator::default().prepare(&system(&p)).unwrap_err();
        assert!(err.to_string().contains("lower"), "{err}");
    }
}
