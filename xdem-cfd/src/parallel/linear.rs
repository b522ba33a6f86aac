//! The Krylov solvers on a decomposed system: each rank holds the rows of its own cells (an
//! [`LduSystem`] in local numbering) plus the *processor-interface* coefficients that couple
//! its rows to the halo, the other ranks' cells behind its processor faces (OpenFOAM's
//! `processorFvPatch` coefficients, `interfaceBouCoeffs`).
//!
//! The loops are the serial ones ([`crate::linear::krylov`]), monomorphised over what differs:
//! the product adds the interface terms after a halo update, the dot products and residual
//! sums are global (each rank's partial, then the ranks' partials added in rank order through
//! [`Communicator::all_gather`], so a run on N ranks gives the same bits every time), and the
//! normalisation factor uses the global mean of `x` and the full rows' sums. The
//! preconditioners (DIC/DILU, Jacobi, a local GAMG V-cycle) act on the local block alone,
//! the interface couplings left out, as OpenFOAM's are across processors. On one rank without
//! interfaces the solve is the serial one bit for bit.

use super::HaloUpdate;
use crate::error::{CfdError, CfdResult};
use crate::linear::krylov::{self, Coupling};
use crate::linear::{self, LduSystem, LinearSolverParams, SolverKind, SolverPerformance};
use xdem_core::Real;
use xdem_core::comm::{CommError, Communicator, agree_outcome as agree};

/// One rank's part of a decomposed linear system `A x = b`.
#[derive(Clone, Copy)]
pub struct DecomposedSystem<'a> {
    /// The rows of this rank's cells restricted to its cells (local numbering, local cyclic
    /// couplings in [`LduSystem::interfaces`]).
    pub local: LduSystem<'a>,
    /// Processor-interface coefficients `(row, halo_slot, coefficient)`:
    /// `(A x)[row] += coefficient · x_halo[halo_slot]`, with `row` a local cell and
    /// `halo_slot` in `0..halo.halo_len()`. For a symmetric matrix (CG), each coefficient
    /// equals its partner's on the neighbouring rank.
    pub interfaces: &'a [(usize, usize, Real)],
    /// Fills `x_halo` from the neighbouring ranks (called by every rank at the same points).
    pub halo: &'a dyn HaloUpdate,
}

impl std::fmt::Debug for DecomposedSystem<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DecomposedSystem")
            .field("local", &self.local)
            .field("interfaces", &self.interfaces)
            .field("halo_len", &self.halo.halo_len())
            .finish()
    }
}

/// Solves one rank's part of a decomposed system in place: [`linear::solve`] on several
/// ranks, with the same [`LinearSolverParams`] and the same meaning of `tolerance` and
/// `rel_tol` (OpenFOAM's normalised residual, here from global sums). Every rank calls it
/// with its own part; all ranks iterate together and return together.
///
/// CG ([`SolverKind::Cg`]) and BiCGStab ([`SolverKind::BiCgStab`]) run on any number of
/// ranks; the direct solver, stand-alone GAMG and the smooth solver only on one rank without
/// processor interfaces (then exactly as [`linear::solve`]).
///
/// # Errors
/// Every rank returns an error if any rank finds one before the iterations (the rank that
/// found it its own, the others [`CfdError::Comm`] naming that rank and its message):
/// [`CfdError::Core`] for invalid `params`, `x` or `b` of the wrong length, an interface row
/// or halo slot out of range, a non-symmetric local block under CG (naming the face and its
/// coefficients), or a solver that cannot run decomposed; [`CfdError::InvalidAddressing`] for
/// a bad local face. Decided from the global residual, so on every rank alike:
/// [`CfdError::NoConvergence`] and [`CfdError::Diverged`] as in [`linear::solve`].
/// [`CfdError::Comm`] if the communication fails.
pub fn solve_decomposed<C: Communicator + ?Sized>(
    system: &DecomposedSystem<'_>,
    comm: &C,
    x: &mut [Real],
    b: &[Real],
    params: &LinearSolverParams,
    workspace: &mut linear::SolverWorkspace,
    field: &str,
) -> CfdResult<SolverPerformance> {
    let checked = check(system, comm.size(), x, b, params, field)
        .and_then(|()| krylov::prepare_operator(workspace, &system.local));
    agree(comm, checked)?;
    let krylov_kind = matches!(params.kind, SolverKind::Cg(_) | SolverKind::BiCgStab);
    if !krylov_kind {
        // One rank, no interfaces (checked): the serial solve.
        return linear::solve(&system.local, x, b, params, workspace, field);
    }
    let mut coupling = Processors {
        interfaces: system.interfaces,
        halo: system.halo,
        comm,
        values: vec![0.0; system.halo.halo_len()],
    };
    let start = krylov::coupled_start(&system.local, &mut coupling, x, b, workspace)?;
    let initial = start.initial;
    if !initial.is_finite() {
        return Err(CfdError::Diverged {
            field: field.to_string(),
            iteration: 0,
            residual: initial,
        });
    }
    let mut performance = SolverPerformance {
        field: field.to_string(),
        initial_residual: initial,
        final_residual: initial,
        iterations: 0,
    };
    if params.min_iterations == 0 && initial < params.tolerance {
        return Ok(performance);
    }
    let target = params.tolerance.max(params.rel_tol * initial);
    let (iterations, residual) = match params.kind {
        SolverKind::Cg(preconditioner) => krylov::pcg_with(
            &system.local,
            &mut coupling,
            x,
            b,
            preconditioner,
            target,
            params,
            workspace,
            field,
            Some(start),
        )?,
        _ => krylov::pbicgstab_with(
            &system.local,
            &mut coupling,
            x,
            b,
            params.preconditioner,
            target,
            params,
            workspace,
            field,
            Some(start),
        )?,
    };
    performance.iterations = iterations;
    performance.final_residual = residual;
    if !residual.is_finite() {
        return Err(CfdError::Diverged {
            field: field.to_string(),
            iteration: iterations,
            residual,
        });
    }
    krylov::record_iterations(workspace, iterations);
    Ok(performance)
}

/// This rank's checks before the collectives (see [`solve_decomposed`]'s errors).
fn check(
    system: &DecomposedSystem<'_>,
    ranks: usize,
    x: &[Real],
    b: &[Real],
    params: &LinearSolverParams,
    field: &str,
) -> CfdResult<()> {
    params.validate()?;
    let local = &system.local;
    let n = local.n();
    for (what, len) in [("solution", x.len()), ("source", b.len())] {
        if len != n {
            return Err(xdem_core::CoreError::LengthMismatch {
                name: format!("{field} {what} (local cells)"),
                expected: n,
                actual: len,
            }
            .into());
        }
    }
    let slots = system.halo.halo_len();
    for (k, &(row, slot, _)) in system.interfaces.iter().enumerate() {
        if row >= n {
            return Err(xdem_core::CoreError::invalid(
                format!("row of processor interface {k} of `{field}`"),
                row as Real,
                format!("a local cell in 0..{n}"),
            )
            .into());
        }
        if slot >= slots {
            return Err(xdem_core::CoreError::invalid(
                format!("halo slot of processor interface {k} of `{field}`"),
                slot as Real,
                format!("a halo slot in 0..{slots}"),
            )
            .into());
        }
    }
    match params.kind {
        SolverKind::Cg(_) => {
            let asymmetric = local
                .upper
                .iter()
                .zip(local.lower)
                .enumerate()
                .find(|(_, (u, l))| u != l);
            if let Some((face, (&upper, &lower))) = asymmetric {
                return Err(xdem_core::CoreError::invalid(
                    format!(
                        "upper coefficient of face {face} of `{field}` (CG needs a symmetric \
                         matrix; the lower one is {lower})"
                    ),
                    upper,
                    "equal to the lower coefficient (BiCGStab solves asymmetric systems)",
                )
                .into());
            }
        }
        SolverKind::BiCgStab => {}
        kind => {
            if ranks > 1 || !system.interfaces.is_empty() {
                return Err(xdem_core::CoreError::invalid(
                    format!(
                        "ranks for the {kind:?} solver of `{field}` (with {} processor \
                         interfaces on this rank)",
                        system.interfaces.len()
                    ),
                    ranks as Real,
                    "one rank without processor interfaces (decomposed: CG or BiCGStab)",
                )
                .into());
            }
        }
    }
    Ok(())
}

/// `K` global sums: each rank's partials gathered, then added in rank order (the same bits on
/// every rank and in every run on the same number of ranks; one rank's sum is its partial).
fn global_sums<C: Communicator + ?Sized, const K: usize>(
    comm: &C,
    partials: [Real; K],
) -> CfdResult<[Real; K]> {
    let mut bytes = Vec::with_capacity(8 * K);
    for p in partials {
        bytes.extend_from_slice(&p.to_le_bytes());
    }
    let all = comm.all_gather(&bytes)?;
    // −0.0 is the additive identity of every value, −0.0 included.
    let mut sums = [-0.0; K];
    for (peer, bytes) in all.iter().enumerate() {
        if bytes.len() != 8 * K {
            return Err(CommError::Malformed {
                peer,
                detail: format!("{} bytes for {K} partial sums", bytes.len()),
            }
            .into());
        }
        for (sum, chunk) in sums.iter_mut().zip(bytes.chunks_exact(8)) {
            *sum += Real::from_le_bytes(chunk.try_into().expect("8-byte chunk"));
        }
    }
    Ok(sums)
}

/// The processor interfaces and the ranks of one decomposed solve.
struct Processors<'s, 'c, C: ?Sized> {
    interfaces: &'s [(usize, usize, Real)],
    halo: &'s dyn HaloUpdate,
    comm: &'c C,
    /// The halo values of the vector last multiplied.
    values: Vec<Real>,
}

impl<C: Communicator + ?Sized> Coupling for Processors<'_, '_, C> {
    const COUPLED: bool = true;

    fn add_coupled(&mut self, x: &[Real], out: &mut [Real]) -> CfdResult<()> {
        self.halo.update(x, &mut self.values)?;
        for &(row, slot, a) in self.interfaces {
            out[row] += a * self.values[slot];
        }
        Ok(())
    }

    fn add_row_sums(&self, row_sum: &mut [Real]) {
        for &(row, _, a) in self.interfaces {
            row_sum[row] += a;
        }
    }

    fn carries_norm_floor(&self) -> bool {
        self.comm.rank() == 0
    }

    fn sums<const K: usize>(&self, partials: [Real; K]) -> CfdResult<[Real; K]> {
        global_sums(self.comm, partials)
    }

    fn agree<T>(&self, local: CfdResult<T>) -> CfdResult<T> {
        agree(self.comm, local)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use xdem_core::comm::LocalRanks;

    /// The partials are added in rank order on every rank: `(1e16 + 1) − 1e16` is 0 in
    /// floating point, any other order of these three gives 1 or 2.
    #[test]
    fn global_sums_add_the_ranks_partials_in_rank_order() {
        let partials = [1e16, 1.0, -1e16];
        let sums = LocalRanks::run(3, |comm| {
            global_sums(comm, [partials[comm.rank()], comm.rank() as Real]).unwrap()
        })
        .unwrap();
        for sum in sums {
            assert_eq!(sum, [0.0, 3.0]);
        }
        // One rank: the partial itself, −0.0 included.
        let one = LocalRanks::run(1, |comm| global_sums(comm, [-0.0, 2.5]).unwrap()).unwrap();
        assert_eq!(one[0][0].to_bits(), (-0.0 as Real).to_bits());
        assert_eq!(one[0][1], 2.5);
    }

    /// A rank that sends the wrong number of partials is named.
    #[test]
    fn malformed_partials_are_refused_naming_the_rank() {
        let outcomes = LocalRanks::run(2, |comm| {
            if comm.rank() == 1 {
                global_sums(comm, [1.0]).map(|[a]| [a, a])
            } else {
                global_sums(comm, [1.0, 2.0])
            }
        })
        .unwrap();
        let error = outcomes[0].clone().unwrap_err();
        assert!(
            matches!(error, CfdError::Comm(CommError::Malformed { peer: 1, .. })),
            "{error:?}"
        );
        assert!(error.to_string().contains("rank 1"));
    }
}
