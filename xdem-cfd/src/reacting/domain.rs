//! Where the gas is solved: the one seam between the PIMPLE solver and its mesh. The solver
//! asks its [`GasDomain`] to refresh a field's halo, to assemble the implicit operators that
//! couple cells across faces, to solve a matrix and to reduce a value over the domain.
//!
//! - [`SerialGas`]: the whole mesh on one process; every method is the serial call the solver
//!   made before the seam existed (the same bits);
//! - [`DecomposedGas`]: one rank's sub-domain ([`LocalMesh`]) and its halo exchange on a
//!   [`Communicator`]; every method is collective (all ranks call it at the same point), and
//!   global sums add the ranks' partial sums in rank order. On one rank it delegates to the
//!   serial calls, so a 1-rank run gives the serial bits.

use crate::boundary::BoundaryCondition;
use crate::error::{CfdError, CfdResult};
use crate::field::{VolField, VolScalarField, VolVectorField};
use crate::fvm::{self, DivScheme};
use crate::linear::{LinearSolverParams, SolverPerformance, SolverWorkspace};
use crate::matrix::FvMatrix;
use crate::mesh::Mesh;
use crate::parallel::fields::HaloValue;
use crate::parallel::{HaloExchange, LocalMesh, assembly, fields};
use crate::value::FieldValue;
use xdem_core::Real;
use xdem_core::comm::{Communicator, decode, encode};

/// The mesh the gas is solved on, as the PIMPLE solver sees it (see the module documentation).
/// `mesh` arguments are the solver's mesh (for [`DecomposedGas`], [`LocalMesh::mesh`]).
pub trait GasDomain: std::fmt::Debug {
    /// The sub-domain, when decomposed over more than one rank; `None` when the solver's mesh
    /// is the whole domain.
    fn decomposed(&self) -> Option<&LocalMesh>;

    /// Whether patch `patch` of the solver's mesh is a processor patch (coupled to another
    /// rank; no gas boundary condition, no outflow).
    fn is_processor(&self, patch: usize) -> bool {
        self.decomposed()
            .is_some_and(|local| local.processor_patches().iter().any(|pp| pp.patch == patch))
    }

    /// A new field: [`VolField::new`], plus the processor conditions when decomposed
    /// ([`fields::local_field`]).
    ///
    /// # Errors
    /// As [`VolField::new`].
    fn field<T: FieldValue>(
        &self,
        name: &str,
        mesh: &Mesh,
        initial: T,
        conditions: Vec<(&str, BoundaryCondition<T>)>,
    ) -> CfdResult<VolField<T>>;

    /// The boundary values of `field` after a change of its cell values
    /// ([`VolField::correct_boundary`]; decomposed, the halo swap first). Collective.
    ///
    /// # Errors
    /// Decomposed: as [`fields::refresh`], on every rank.
    fn refresh<T: FieldValue + HaloValue>(
        &self,
        mesh: &Mesh,
        field: &mut VolField<T>,
        face_flux: Option<&[Real]>,
    ) -> CfdResult<()>;

    /// Linear interpolation of a cell quantity to the faces (boundary faces take the owner
    /// value, cyclic and processor faces interpolate with the far cell). Collective.
    ///
    /// # Errors
    /// Decomposed: [`CfdError::Comm`] if the halo exchange fails.
    fn interpolate_cells(&self, mesh: &Mesh, values: &[Real]) -> CfdResult<Vec<Real>>;

    /// `fvm::div(φ, ψ)` and `fvm::laplacian(Γ, ψ)` ([`fvm::div_and_laplacian`]; decomposed,
    /// [`assembly::div`] and [`assembly::laplacian`]). `gradient`: the field's Gauss-linear
    /// gradient if the caller has it (serial only). Collective.
    ///
    /// # Errors
    /// Decomposed: as [`assembly::laplacian`].
    #[allow(clippy::too_many_arguments)]
    fn div_and_laplacian<T>(
        &self,
        mesh: &Mesh,
        flux: &[Real],
        gamma: &[Real],
        field: &VolField<T>,
        scheme: DivScheme,
        corrected: bool,
        gradient: Option<&[T::Grad]>,
    ) -> CfdResult<(FvMatrix<T>, FvMatrix<T>)>
    where
        T: FieldValue + HaloValue,
        T::Grad: HaloValue;

    /// `fvm::laplacian(Γ, ψ)` of a scalar ([`fvm::laplacian`]; decomposed,
    /// [`assembly::laplacian`]). Collective.
    ///
    /// # Errors
    /// Decomposed: as [`assembly::laplacian`].
    fn laplacian(
        &self,
        mesh: &Mesh,
        gamma: &[Real],
        field: &VolScalarField,
        corrected: bool,
    ) -> CfdResult<FvMatrix<Real>>;

    /// Solves a scalar matrix ([`FvMatrix::solve`]; decomposed, [`assembly::solve`] with
    /// `workspaces[0]`), the boundary values refreshed after. Collective.
    ///
    /// # Errors
    /// As [`FvMatrix::solve`] / [`assembly::solve`].
    fn solve_scalar(
        &self,
        matrix: &FvMatrix<Real>,
        mesh: &Mesh,
        field: &mut VolScalarField,
        params: &LinearSolverParams,
        workspaces: &mut [SolverWorkspace],
        face_flux: Option<&[Real]>,
    ) -> CfdResult<Vec<SolverPerformance>>;

    /// Solves a vector matrix component by component ([`FvMatrix::solve`]; decomposed,
    /// [`assembly::solve_vector`]). Collective.
    ///
    /// # Errors
    /// As [`FvMatrix::solve`] / [`assembly::solve_vector`].
    fn solve_vector(
        &self,
        matrix: &FvMatrix<xdem_core::Vec3>,
        mesh: &Mesh,
        field: &mut VolVectorField,
        params: &LinearSolverParams,
        workspaces: &mut [SolverWorkspace],
        face_flux: Option<&[Real]>,
    ) -> CfdResult<Vec<SolverPerformance>>;

    /// The sums over the domain of this process's partial sums `values` (per entry, the
    /// ranks' partials added in rank order; one message for all). Collective.
    ///
    /// # Errors
    /// Decomposed: [`CfdError::Comm`].
    fn sums(&self, values: Vec<Real>) -> CfdResult<Vec<Real>>;

    /// The sum over the domain of this process's partial sum `value`, as [`GasDomain::sums`].
    /// Collective.
    ///
    /// # Errors
    /// Decomposed: [`CfdError::Comm`].
    fn sum(&self, value: Real) -> CfdResult<Real> {
        Ok(self.sums(vec![value])?[0])
    }

    /// The largest over the domain of this process's `value` (exact). Collective.
    ///
    /// # Errors
    /// Decomposed: [`CfdError::Comm`].
    fn max(&self, value: Real) -> CfdResult<Real>;

    /// `local` on every process: an error on any rank becomes an error on all (this rank's
    /// own, or [`CfdError::Comm`] naming the failed rank and its message). Collective.
    ///
    /// # Errors
    /// As described.
    fn agree(&self, local: CfdResult<()>) -> CfdResult<()>;

    /// The values of `owned` (per own cell) in the cells behind the halo slots (empty when
    /// not decomposed). Collective.
    ///
    /// # Errors
    /// Decomposed: [`CfdError::Comm`].
    fn halo<V: HaloValue>(&self, owned: &[V]) -> CfdResult<Vec<V>>;
}

/// The scalar transport operations of a [`GasDomain`] as an object (what a turbulence model
/// reads through [`super::TurbulentFlow::domain`]): every [`GasDomain`] is one, with the same
/// meaning and the same collectives.
pub trait TransportDomain: std::fmt::Debug {
    /// [`GasDomain::decomposed`].
    fn sub_domain(&self) -> Option<&LocalMesh>;

    /// [`GasDomain::field`] of a scalar.
    ///
    /// # Errors
    /// As [`VolField::new`].
    fn scalar_field(
        &self,
        name: &str,
        mesh: &Mesh,
        initial: Real,
        conditions: Vec<(&str, BoundaryCondition<Real>)>,
    ) -> CfdResult<VolScalarField>;

    /// [`GasDomain::refresh`] of a scalar. Collective.
    ///
    /// # Errors
    /// As [`GasDomain::refresh`].
    fn refresh_scalar(
        &self,
        mesh: &Mesh,
        field: &mut VolScalarField,
        face_flux: Option<&[Real]>,
    ) -> CfdResult<()>;

    /// [`GasDomain::interpolate_cells`]. Collective.
    ///
    /// # Errors
    /// As [`GasDomain::interpolate_cells`].
    fn interpolate(&self, mesh: &Mesh, values: &[Real]) -> CfdResult<Vec<Real>>;

    /// [`GasDomain::div_and_laplacian`] of a scalar. Collective.
    ///
    /// # Errors
    /// As [`GasDomain::div_and_laplacian`].
    fn scalar_div_and_laplacian(
        &self,
        mesh: &Mesh,
        flux: &[Real],
        gamma: &[Real],
        field: &VolScalarField,
        scheme: DivScheme,
        corrected: bool,
    ) -> CfdResult<(FvMatrix<Real>, FvMatrix<Real>)>;

    /// [`GasDomain::solve_scalar`]. Collective.
    ///
    /// # Errors
    /// As [`GasDomain::solve_scalar`].
    fn solve(
        &self,
        matrix: &FvMatrix<Real>,
        mesh: &Mesh,
        field: &mut VolScalarField,
        params: &LinearSolverParams,
        workspaces: &mut [SolverWorkspace],
        face_flux: Option<&[Real]>,
    ) -> CfdResult<Vec<SolverPerformance>>;

    /// [`GasDomain::agree`]. Collective.
    ///
    /// # Errors
    /// As [`GasDomain::agree`].
    fn agree_all(&self, local: CfdResult<()>) -> CfdResult<()>;
}

impl<D: GasDomain> TransportDomain for D {
    fn sub_domain(&self) -> Option<&LocalMesh> {
        self.decomposed()
    }

    fn scalar_field(
        &self,
        name: &str,
        mesh: &Mesh,
        initial: Real,
        conditions: Vec<(&str, BoundaryCondition<Real>)>,
    ) -> CfdResult<VolScalarField> {
        self.field(name, mesh, initial, conditions)
    }

    fn refresh_scalar(
        &self,
        mesh: &Mesh,
        field: &mut VolScalarField,
        face_flux: Option<&[Real]>,
    ) -> CfdResult<()> {
        self.refresh(mesh, field, face_flux)
    }

    fn interpolate(&self, mesh: &Mesh, values: &[Real]) -> CfdResult<Vec<Real>> {
        self.interpolate_cells(mesh, values)
    }

    fn scalar_div_and_laplacian(
        &self,
        mesh: &Mesh,
        flux: &[Real],
        gamma: &[Real],
        field: &VolScalarField,
        scheme: DivScheme,
        corrected: bool,
    ) -> CfdResult<(FvMatrix<Real>, FvMatrix<Real>)> {
        self.div_and_laplacian(mesh, flux, gamma, field, scheme, corrected, None)
    }

    fn solve(
        &self,
        matrix: &FvMatrix<Real>,
        mesh: &Mesh,
        field: &mut VolScalarField,
        params: &LinearSolverParams,
        workspaces: &mut [SolverWorkspace],
        face_flux: Option<&[Real]>,
    ) -> CfdResult<Vec<SolverPerformance>> {
        self.solve_scalar(matrix, mesh, field, params, workspaces, face_flux)
    }

    fn agree_all(&self, local: CfdResult<()>) -> CfdResult<()> {
        self.agree(local)
    }
}

/// The whole mesh on one process: the serial solver.
#[derive(Debug, Clone, Copy, Default)]
pub struct SerialGas;

impl GasDomain for SerialGas {
    #[inline]
    fn decomposed(&self) -> Option<&LocalMesh> {
        None
    }

    #[inline]
    fn is_processor(&self, _: usize) -> bool {
        false
    }

    fn field<T: FieldValue>(
        &self,
        name: &str,
        mesh: &Mesh,
        initial: T,
        conditions: Vec<(&str, BoundaryCondition<T>)>,
    ) -> CfdResult<VolField<T>> {
        VolField::new(name, mesh, initial, conditions)
    }

    #[inline]
    fn refresh<T: FieldValue + HaloValue>(
        &self,
        mesh: &Mesh,
        field: &mut VolField<T>,
        face_flux: Option<&[Real]>,
    ) -> CfdResult<()> {
        field.correct_boundary(mesh, face_flux);
        Ok(())
    }

    #[inline]
    fn interpolate_cells(&self, mesh: &Mesh, values: &[Real]) -> CfdResult<Vec<Real>> {
        Ok(super::turbulence::interpolate_cells(mesh, values))
    }

    #[inline]
    fn div_and_laplacian<T>(
        &self,
        mesh: &Mesh,
        flux: &[Real],
        gamma: &[Real],
        field: &VolField<T>,
        scheme: DivScheme,
        corrected: bool,
        gradient: Option<&[T::Grad]>,
    ) -> CfdResult<(FvMatrix<T>, FvMatrix<T>)>
    where
        T: FieldValue + HaloValue,
        T::Grad: HaloValue,
    {
        Ok(fvm::div_and_laplacian(
            mesh, flux, gamma, field, scheme, corrected, gradient,
        ))
    }

    #[inline]
    fn laplacian(
        &self,
        mesh: &Mesh,
        gamma: &[Real],
        field: &VolScalarField,
        corrected: bool,
    ) -> CfdResult<FvMatrix<Real>> {
        Ok(fvm::laplacian(mesh, gamma, field, corrected))
    }

    #[inline]
    fn solve_scalar(
        &self,
        matrix: &FvMatrix<Real>,
        mesh: &Mesh,
        field: &mut VolScalarField,
        params: &LinearSolverParams,
        workspaces: &mut [SolverWorkspace],
        face_flux: Option<&[Real]>,
    ) -> CfdResult<Vec<SolverPerformance>> {
        matrix.solve(mesh, field, params, workspaces, face_flux)
    }

    #[inline]
    fn solve_vector(
        &self,
        matrix: &FvMatrix<xdem_core::Vec3>,
        mesh: &Mesh,
        field: &mut VolVectorField,
        params: &LinearSolverParams,
        workspaces: &mut [SolverWorkspace],
        face_flux: Option<&[Real]>,
    ) -> CfdResult<Vec<SolverPerformance>> {
        matrix.solve(mesh, field, params, workspaces, face_flux)
    }

    #[inline]
    fn sums(&self, values: Vec<Real>) -> CfdResult<Vec<Real>> {
        Ok(values)
    }

    #[inline]
    fn sum(&self, value: Real) -> CfdResult<Real> {
        Ok(value)
    }

    #[inline]
    fn max(&self, value: Real) -> CfdResult<Real> {
        Ok(value)
    }

    #[inline]
    fn agree(&self, local: CfdResult<()>) -> CfdResult<()> {
        local
    }

    #[inline]
    fn halo<V: HaloValue>(&self, _: &[V]) -> CfdResult<Vec<V>> {
        Ok(Vec::new())
    }
}

/// One rank's sub-domain of the gas and its halo exchange on a communicator (MPI or
/// [`xdem_core::comm::LocalRanks`]); see the module documentation.
pub struct DecomposedGas<'c, C: Communicator + ?Sized> {
    local: LocalMesh,
    halo: HaloExchange<'c, C>,
}

impl<C: Communicator + ?Sized> std::fmt::Debug for DecomposedGas<'_, C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DecomposedGas")
            .field("rank", &self.local.rank())
            .field("ranks", &self.local.ranks())
            .field("halo_len", &self.local.halo_len())
            .finish()
    }
}

impl<'c, C: Communicator + ?Sized> DecomposedGas<'c, C> {
    /// The sub-domain `local` exchanged on `comm`. Collective.
    ///
    /// # Errors
    /// As [`HaloExchange::new`] (a communicator not of `local`'s ranks), on every rank.
    pub fn new(local: LocalMesh, comm: &'c C) -> CfdResult<Self> {
        let halo = HaloExchange::new(&local, comm)?;
        Ok(DecomposedGas { local, halo })
    }

    /// The sub-domain.
    pub fn local(&self) -> &LocalMesh {
        &self.local
    }

    /// The halo exchange.
    pub fn halo_exchange(&self) -> &HaloExchange<'c, C> {
        &self.halo
    }

    fn serial(&self) -> bool {
        self.local.ranks() == 1
    }
}

impl<C: Communicator + ?Sized> GasDomain for DecomposedGas<'_, C> {
    fn decomposed(&self) -> Option<&LocalMesh> {
        (!self.serial()).then_some(&self.local)
    }

    fn field<T: FieldValue>(
        &self,
        name: &str,
        mesh: &Mesh,
        initial: T,
        conditions: Vec<(&str, BoundaryCondition<T>)>,
    ) -> CfdResult<VolField<T>> {
        if self.serial() {
            return SerialGas.field(name, mesh, initial, conditions);
        }
        fields::local_field(&self.local, name, initial, conditions)
    }

    fn refresh<T: FieldValue + HaloValue>(
        &self,
        mesh: &Mesh,
        field: &mut VolField<T>,
        face_flux: Option<&[Real]>,
    ) -> CfdResult<()> {
        if self.serial() {
            return SerialGas.refresh(mesh, field, face_flux);
        }
        fields::refresh(&self.local, &self.halo, field, face_flux)
    }

    fn interpolate_cells(&self, mesh: &Mesh, values: &[Real]) -> CfdResult<Vec<Real>> {
        let mut faces = super::turbulence::interpolate_cells(mesh, values);
        if self.serial() {
            return Ok(faces);
        }
        let far = fields::exchange(&self.local, &self.halo, values)?;
        // The face value of the processor condition: `w φ_P + w_N φ_N`, the global bits.
        for (s, slot) in self.local.halo().iter().enumerate() {
            let f = slot.face;
            faces[f] = values[slot.own_cell] * mesh.weights()[f] + far[s] * slot.weight;
        }
        Ok(faces)
    }

    fn div_and_laplacian<T>(
        &self,
        mesh: &Mesh,
        flux: &[Real],
        gamma: &[Real],
        field: &VolField<T>,
        scheme: DivScheme,
        corrected: bool,
        gradient: Option<&[T::Grad]>,
    ) -> CfdResult<(FvMatrix<T>, FvMatrix<T>)>
    where
        T: FieldValue + HaloValue,
        T::Grad: HaloValue,
    {
        if self.serial() {
            return SerialGas
                .div_and_laplacian(mesh, flux, gamma, field, scheme, corrected, gradient);
        }
        let div = assembly::div(&self.local, &self.halo, flux, field, scheme)?;
        let laplacian = assembly::laplacian(&self.local, &self.halo, gamma, field, corrected)?;
        Ok((div, laplacian))
    }

    fn laplacian(
        &self,
        mesh: &Mesh,
        gamma: &[Real],
        field: &VolScalarField,
        corrected: bool,
    ) -> CfdResult<FvMatrix<Real>> {
        if self.serial() {
            return SerialGas.laplacian(mesh, gamma, field, corrected);
        }
        assembly::laplacian(&self.local, &self.halo, gamma, field, corrected)
    }

    fn solve_scalar(
        &self,
        matrix: &FvMatrix<Real>,
        mesh: &Mesh,
        field: &mut VolScalarField,
        params: &LinearSolverParams,
        workspaces: &mut [SolverWorkspace],
        face_flux: Option<&[Real]>,
    ) -> CfdResult<Vec<SolverPerformance>> {
        if self.serial() {
            return SerialGas.solve_scalar(matrix, mesh, field, params, workspaces, face_flux);
        }
        let Some(workspace) = workspaces.first_mut() else {
            return Err(xdem_core::CoreError::LengthMismatch {
                name: format!("solver workspaces of `{}`", matrix.field),
                expected: 1,
                actual: 0,
            }
            .into());
        };
        let performance = assembly::solve(
            matrix,
            &self.local,
            &self.halo,
            field,
            params,
            workspace,
            face_flux,
        )?;
        Ok(vec![performance])
    }

    fn solve_vector(
        &self,
        matrix: &FvMatrix<xdem_core::Vec3>,
        mesh: &Mesh,
        field: &mut VolVectorField,
        params: &LinearSolverParams,
        workspaces: &mut [SolverWorkspace],
        face_flux: Option<&[Real]>,
    ) -> CfdResult<Vec<SolverPerformance>> {
        if self.serial() {
            return SerialGas.solve_vector(matrix, mesh, field, params, workspaces, face_flux);
        }
        assembly::solve_vector(
            matrix,
            &self.local,
            &self.halo,
            field,
            params,
            workspaces,
            face_flux,
        )
    }

    fn sums(&self, values: Vec<Real>) -> CfdResult<Vec<Real>> {
        if self.serial() {
            return Ok(values);
        }
        let comm = self.halo.comm();
        let parts = comm.all_gather(&encode(&values, comm.rank())?)?;
        let mut totals = vec![0.0; values.len()];
        for (rank, bytes) in parts.iter().enumerate() {
            let part: Vec<Real> = decode(bytes, rank)?;
            if part.len() != totals.len() {
                return Err(xdem_core::CoreError::LengthMismatch {
                    name: format!("partial sums of rank {rank}"),
                    expected: totals.len(),
                    actual: part.len(),
                }
                .into());
            }
            for (t, v) in totals.iter_mut().zip(part) {
                *t += v;
            }
        }
        Ok(totals)
    }

    fn max(&self, value: Real) -> CfdResult<Real> {
        if self.serial() {
            return Ok(value);
        }
        let comm = self.halo.comm();
        let parts = comm.all_gather(&encode(&value, comm.rank())?)?;
        let mut largest = Real::NEG_INFINITY;
        for (rank, bytes) in parts.iter().enumerate() {
            largest = largest.max(decode::<Real>(bytes, rank)?);
        }
        Ok(largest)
    }

    fn agree(&self, local: CfdResult<()>) -> CfdResult<()> {
        self.halo.agree(local)
    }

    fn halo<V: HaloValue>(&self, owned: &[V]) -> CfdResult<Vec<V>> {
        if self.serial() {
            return Ok(Vec::new());
        }
        fields::exchange(&self.local, &self.halo, owned)
    }
}

/// [`CfdError::NotDecomposed`] for `feature` on a decomposition of `ranks` ranks.
pub(super) fn not_decomposed(feature: &str, ranks: usize) -> CfdError {
    CfdError::NotDecomposed {
        feature: feature.to_string(),
        ranks,
    }
}
