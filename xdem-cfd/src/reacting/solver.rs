//! The compressible porous reacting PIMPLE solver (paper Eqs 16–21): its state, set-up and
//! accessors. The equations are in the sibling modules, one per file as in rhoPimpleFoam:
//! the time and PIMPLE loops in `pimple_loop.rs`, momentum (Eq. 17) in `momentum.rs`, the
//! pressure correction (Eq. 16) in `pressure.rs`, species (Eq. 19) in `species.rs`, enthalpy
//! (Eq. 18) in `energy.rs`, thermo and transport in `thermo.rs`, k–ε in `k_epsilon.rs`, face
//! values and state-dependent boundary conditions in `gas_boundaries.rs`, and the balances of
//! a step in `balances.rs`.

pub mod checkpoint;

use super::bed::StaticBedHeat;
use super::domain::{DecomposedGas, GasDomain, SerialGas, TransportDomain, not_decomposed};
use super::gas_boundaries::check_boundary;
use super::k_epsilon::StandardKEpsilon;
use super::ledger::ConservationReport;
use super::params::{
    GasBoundary, InitialGas, MAX_SUB_STEP_RETRIES, PorousReactingParams, TimeStepControl,
};
use super::resistance::{ErgunResistance, PorousResistance};
use super::thermo::enthalpy_at;
use super::turbulence::{
    LaminarClosure, TransportControls, TurbulenceClosure, TurbulenceModel, TurbulentFlow,
};
use crate::boundary::BoundaryCondition;
use crate::error::{CfdError, CfdResult};
use crate::field::{VolScalarField, VolVectorField};
use crate::fvc;
use crate::linear::SolverWorkspace;
use crate::mesh::{Mesh, PatchKind};
use crate::parallel::LocalMesh;
use std::sync::Arc;
use xdem_core::comm::Communicator;
use xdem_core::{CoreError, GasMixture, Location, Real, Species, Vec3, validate};

/// Largest number of species a mixture can hold (stack buffers per cell).
pub(super) const MAX_SPECIES: usize = Species::COUNT;

/// The compressible, multi-species gas flowing through the void space of a packed bed.
///
/// Per time step, `n_outer_correctors` outer iterations of:
///
/// 1. momentum (Eq. 17) for the interstitial velocity u:
///    `∂(ε ρ u)/∂t + ∇·(φ u) − ∇·(ε μ ∇u) + (R(ε) + β) u = −ε ∇p + S`, with
///    `R = μ ε²/K + C ρ ε³ |u|` (Eqs 20–21, [`PorousResistance`]), β and S from the
///    [`Exchange`](crate::fluid::Exchange); φ = ε ρ u·S is the face mass flux (kg/s);
/// 2. `n_correctors` compressible pressure corrections (Eq. 16):
///    `(ε ψ p − ε⁰ ρ⁰) V/Δt + Σ_f φ*_f − ∇·((ε ρ ε/A) ∇p) V = ṁ V` with ψ = 1/(R_mix T), the
///    Rhie–Chow predicted flux `φ* = (ε ρ)_f (H/A)_f·S_f` (+ `ddtCorr`); then the conservative
///    flux, the density from continuity `ε ρ = ε⁰ ρ⁰ + Δt (ṁ − Σ_f φ_f / V)` (so gas mass is
///    conserved to round-off), and `u = H/A − (ε/A) ∇p`;
/// 3. species (Eq. 19) `∂(ε ρ Y_i)/∂t + ∇·(φ Y_i) − ∇·(ε ρ D_i ∇Y_i) = ṁ_i` for all but the last
///    species of the mixture, which takes `1 − Σ Y_i` (the inert carrier, N₂ for air); each
///    solved Y_i is bounded at zero (the mass moved is reported,
///    [`ConservationReport::species_bounding`]);
/// 4. enthalpy (Eq. 18, formation enthalpy included)
///    `∂(ε ρ h)/∂t + ∇·(φ h) − ∇·(ε λ/c_p ∇h) = ε ∂p/∂t + ε u·∇p + q + Σ ṁ_i h_i(T)`
///    (q: the particles' heat, Eq. 22; `params.bed_conductivity` replaces ε λ by a packed
///    bed's stagnant and dispersive conductivity tensor, [`super::conductivity`]);
///    then T(h, Y), ψ, μ (Wilke), λ, c_p, D_i from xdem-core's [`GasMixture`].
///
/// Steps 3–4 use the flux and density of the last pressure correction, which satisfy
/// continuity exactly, so species, elements and enthalpy are conserved to the linear-solver
/// tolerance; [`PorousReactingSolver::conservation`] reports the balances of every step.
///
/// Deviations from the paper as typeset: Eq. 18's `∂p/∂t` is taken as `ε ∂p/∂t` (the gas
/// occupies only ε of the volume; with it, the gas internal energy is conserved); species
/// mass sources enter at the local gas temperature (their heat of reaction belongs in the
/// particle heat source); the viscous stress `ε τ` has the Laplacian part implicit and the
/// transpose and dilatation parts explicit, as OpenFOAM's `divDevRhoReff`; the enthalpy
/// equation carries no kinetic-energy terms (low Mach number).
///
/// The velocity of [`FluidSolver::state`](crate::fluid::FluidSolver::state) is the
/// interstitial (physical) gas velocity u; the superficial velocity is ε_f u and the face
/// fluxes are ε_f ρ u·S. The drag coefficient β of the exchange multiplies u (the gas feels
/// −β u + S).
///
/// From [`Exchange`](crate::fluid::Exchange) it honours every field: ε_f, ∂ε_f/∂t, β, the explicit momentum source, the
/// heat source with its implicit coefficient (`q = heat_source − G (T − T⁰)`, T linearised in h
/// as `T* + (h − h*)/c_p`), the species mass sources (one vector per species in mixture order)
/// with theirs (`ṁ_i − G (Y_i − Y_i⁰)`; the closing species follows from 1 − Σ Y_i).
#[derive(Debug)]
pub struct PorousReactingSolver<R: PorousResistance = ErgunResistance, D: GasDomain = SerialGas> {
    pub(super) mesh: Arc<Mesh>,
    /// Where the gas is solved: the whole mesh or one rank's sub-domain (then `mesh` is the
    /// sub-domain's).
    pub(super) domain: D,
    pub(super) mixture: GasMixture,
    /// Controls (may be changed between steps).
    pub params: PorousReactingParams,
    pub(super) resistance: R,
    pub(super) boundaries: Vec<Option<GasBoundary>>,
    pub(super) species_names: Vec<String>,
    /// The turbulence closure (μ_t and its equations), called a few times per corrector.
    pub(super) turbulence: Box<dyn TurbulenceClosure>,
    /// Whether `turbulence` is a user's model (else the one `params.turbulence` chose at
    /// construction, rebuilt from the saved parameters on restore).
    pub(super) custom_turbulence: bool,
    /// The fields of the gas (what a checkpoint saves).
    pub(super) state: GasState,
    /// Work arrays of the solves, rebuilt or overwritten every step.
    pub(super) work: GasWorkspace,
    pub(super) report: ConservationReport,
}

/// The gas state: the cell and face fields of the gas and the step counters, apart from the
/// mesh and the solver's work arrays; everything here is saved by a checkpoint.
#[derive(Debug, Clone)]
pub(super) struct GasState {
    /// Interstitial velocity u (m/s).
    pub(super) velocity: VolVectorField,
    /// Pressure p (Pa).
    pub(super) pressure: VolScalarField,
    /// Specific enthalpy h (J/kg, formation included).
    pub(super) enthalpy: VolScalarField,
    /// Mass fractions Y_i (–), one field per species in mixture order.
    pub(super) mass_fractions: Vec<VolScalarField>,
    /// Face mass fluxes φ = ε ρ u·S (kg/s), and at the old time level.
    pub(super) flux: Vec<Real>,
    pub(super) flux_old: Vec<Real>,
    /// Gas density ρ (kg/m³), from continuity.
    pub(super) density: Vec<Real>,
    /// ε⁰ ρ⁰ per cell: kg of gas per m³ of bed at the old time level of the current step.
    pub(super) gas_mass_per_volume_old: Vec<Real>,
    /// Gas volume fraction in force (from the exchange, or the own field below).
    pub(super) porosity: Vec<Real>,
    /// ε_f at the end of the previous step (for ∂ε/∂t when the exchange gives no rate).
    pub(super) porosity_previous: Vec<Real>,
    /// ε_f used when the exchange carries none (a fixed porous zone).
    pub(super) base_porosity: Vec<Real>,
    /// Cell thermo and transport: T (K), R (J/(kg·K)), μ (Pa·s), λ (W/(m·K)),
    /// c_p (J/(kg·K)), D_i (m²/s, one vector per species).
    pub(super) temperature: Vec<Real>,
    pub(super) gas_constant: Vec<Real>,
    pub(super) viscosity: Vec<Real>,
    pub(super) conductivity: Vec<Real>,
    pub(super) heat_capacity: Vec<Real>,
    pub(super) diffusivities: Vec<Vec<Real>>,
    /// ∇p per cell (Pa/m).
    pub(super) pressure_gradient: Vec<Vec3>,
    /// Optional static bed exchanging heat with the gas, and its solid temperature at the old
    /// time level.
    pub(super) bed: Option<StaticBedHeat>,
    pub(super) bed_temperature_old: Vec<Real>,
    /// Length of the last (sub-)step (s), which bounds the growth of the next under Courant
    /// control; `None` before the first step.
    pub(super) last_step: Option<Real>,
    /// Time (s) and (sub-)steps taken.
    pub(super) time: Real,
    pub(super) steps: u64,
}

/// The solver's work arrays: linear-solver scratch, the per-corrector ε ρ and the state
/// about which the particle exchange of the current advance is linearised.
#[derive(Debug)]
pub(super) struct GasWorkspace {
    /// ε_f ρ per cell, kg of gas per m³ of bed: formed after every change of ε_f or ρ (step
    /// start, each pressure correction, re-initialisation) and read by every equation.
    pub(super) gas_mass_per_volume: Vec<Real>,
    /// Temperature and mass fractions at the start of the current advance: the state about
    /// which the semi-implicit particle exchange (`Exchange::heat_implicit`,
    /// `Exchange::species_implicit`) is linearised (empty when the exchange has none).
    pub(super) exchange_temperature: Vec<Real>,
    pub(super) exchange_mass_fractions: Vec<Vec<Real>>,
    /// ∫ G (T − T⁰) dt per cell (J/m³) of the last enthalpy solve of the step, and summed
    /// over the sub-steps of the advance ([`SolveReport::exchange_heat_withheld`]).
    pub(super) step_heat_withheld: Vec<Real>,
    pub(super) advance_heat_withheld: Vec<Real>,
    /// Krylov scratch of the velocity components, the pressure and the scalars.
    pub(super) u_workspaces: Vec<SolverWorkspace>,
    pub(super) p_workspace: Vec<SolverWorkspace>,
    pub(super) scalar_workspace: Vec<SolverWorkspace>,
}

impl GasWorkspace {
    /// Forms ε_f ρ per cell (kg of gas per m³ of bed) of `state`, once after every change of
    /// ε_f or ρ; every equation of the corrector reads it from here.
    pub(super) fn form_gas_mass_per_volume(&mut self, state: &GasState) {
        for ((m, e), rho) in self
            .gas_mass_per_volume
            .iter_mut()
            .zip(&state.porosity)
            .zip(&state.density)
        {
            *m = e * rho;
        }
    }
}

impl PorousReactingSolver<ErgunResistance> {
    /// A solver with Ergun's resistance (Eqs 20–21) for particles of diameter
    /// `particle_diameter` (m). See [`PorousReactingSolver::with_resistance`].
    pub fn new(
        mesh: Arc<Mesh>,
        mixture: GasMixture,
        initial: InitialGas,
        boundaries: Vec<(&str, GasBoundary)>,
        params: PorousReactingParams,
        particle_diameter: Real,
    ) -> CfdResult<Self> {
        validate::positive("particle_diameter", particle_diameter)?;
        Self::with_resistance(
            mesh,
            mixture,
            initial,
            boundaries,
            params,
            ErgunResistance { particle_diameter },
        )
    }
}

pub(super) fn invalid_at(name: &str, value: Real, location: Location, expected: &str) -> CfdError {
    CoreError::InvalidValueAt {
        name: name.into(),
        value,
        location,
        expected: expected.into(),
    }
    .into()
}

pub(super) fn check_positive_at(name: &str, value: Real, location: Location) -> CfdResult<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(invalid_at(name, value, location, "a finite value > 0"))
    }
}

impl<R: PorousResistance> PorousReactingSolver<R> {
    /// A solver with a user-supplied porous resistance law.
    ///
    /// `boundaries` gives a [`GasBoundary`] per patch name; `cyclic`, `empty` and `symmetry`
    /// patches need none. The initial porosity is 1 everywhere (set a porous zone with
    /// [`PorousReactingSolver::set_porosity`]).
    ///
    /// # Errors
    /// An unknown patch name ([`CfdError::UnknownPatch`]), a patch without condition, mass
    /// fractions that are negative or do not sum to 1 (naming the patch or `initial`),
    /// non-positive temperature or pressure (naming the patch), invalid controls.
    pub fn with_resistance(
        mesh: Arc<Mesh>,
        mixture: GasMixture,
        initial: InitialGas,
        boundaries: Vec<(&str, GasBoundary)>,
        params: PorousReactingParams,
        resistance: R,
    ) -> CfdResult<Self> {
        Self::build(
            mesh, SerialGas, mixture, initial, boundaries, params, resistance,
        )
    }
}

impl<'c, C: Communicator + ?Sized> PorousReactingSolver<ErgunResistance, DecomposedGas<'c, C>> {
    /// The solver of one rank's sub-domain `local` of a decomposed mesh, with Ergun's
    /// resistance for particles of diameter `particle_diameter` (m): every rank of `comm`
    /// builds its own with the same arguments (the global patches' `boundaries`, the same
    /// `params`) and then calls every method that changes the state, and
    /// [`FluidSolver::advance`](crate::fluid::FluidSolver::advance), together. Cell and face
    /// data (the state, the fluxes, [`PorousReactingSolver::cell_field`]) are the sub-domain's
    /// in local order ([`LocalMesh::cell_to_global`]); reports, residuals, Courant numbers and
    /// the conservation ledger are the whole domain's, the same on every rank. On one rank it
    /// is the serial solver to the bit.
    ///
    /// What does not run decomposed yet is refused on more than one rank, naming the feature
    /// ([`CfdError::NotDecomposed`]): user turbulence models and the least-squares pressure
    /// gradient. The
    /// [`Exchange`](crate::fluid::Exchange) of an advance holds this rank's own cells.
    ///
    /// # Errors
    /// As [`PorousReactingSolver::new`]; as [`DecomposedGas::new`] for a communicator not of
    /// `local`'s ranks; [`CfdError::NotDecomposed`]. Every rank gets the error.
    #[allow(clippy::too_many_arguments)]
    pub fn decomposed(
        local: LocalMesh,
        comm: &'c C,
        mixture: GasMixture,
        initial: InitialGas,
        boundaries: Vec<(&str, GasBoundary)>,
        params: PorousReactingParams,
        particle_diameter: Real,
    ) -> CfdResult<Self> {
        let domain = DecomposedGas::new(local, comm)?;
        let check = validate::positive("particle_diameter", particle_diameter)
            .map_err(CfdError::from)
            .and_then(|_| check_decomposable(&domain, &params));
        domain.agree(check)?;
        let mesh = Arc::new(domain.local().mesh().clone());
        Self::build(
            mesh,
            domain,
            mixture,
            initial,
            boundaries,
            params,
            ErgunResistance { particle_diameter },
        )
    }
}

impl<R: PorousResistance, D: GasDomain> PorousReactingSolver<R, D> {
    /// The solver on `mesh` (the domain's) with the gas solved where `domain` says.
    fn build(
        mesh: Arc<Mesh>,
        domain: D,
        mixture: GasMixture,
        initial: InitialGas,
        boundaries: Vec<(&str, GasBoundary)>,
        params: PorousReactingParams,
        resistance: R,
    ) -> CfdResult<Self> {
        validate_params(&params)?;
        let initial_location = Location::Other("initial gas state".into());
        check_positive_at("pressure", initial.pressure, initial_location.clone())?;
        check_positive_at("temperature", initial.temperature, initial_location.clone())?;
        xdem_core::validate::finite_vec_at(
            "velocity",
            &initial.velocity,
            initial_location.clone(),
        )?;
        mixture.check_mass_fractions(&initial.mass_fractions, &initial_location)?;
        if mixture.len() > MAX_SPECIES {
            return Err(CoreError::LengthMismatch {
                name: "species".into(),
                expected: MAX_SPECIES,
                actual: mixture.len(),
            }
            .into());
        }
        for (name, _) in &boundaries {
            if mesh.patch_index(name).is_none() {
                return Err(CfdError::UnknownPatch {
                    name: name.to_string(),
                    context: "gas boundary conditions".into(),
                });
            }
        }
        let mut per_patch = Vec::with_capacity(mesh.patches().len());
        for (index, patch) in mesh.patches().iter().enumerate() {
            let given = boundaries
                .iter()
                .find(|(n, _)| *n == patch.name)
                .map(|(_, b)| b.clone());
            let coupled = matches!(
                patch.kind,
                PatchKind::Cyclic { .. } | PatchKind::Empty | PatchKind::Symmetry
            ) || domain.is_processor(index);
            if given.is_none() && !coupled {
                return Err(CfdError::MissingBoundaryCondition {
                    field: "gas".into(),
                    patch: patch.name.clone(),
                });
            }
            if let Some(b) = &given {
                check_boundary(&mixture, &patch.name, b)?;
            }
            per_patch.push(given);
        }

        let n_species = mixture.len();
        let mut u_conditions = Vec::new();
        let mut p_conditions = Vec::new();
        let mut h_conditions = Vec::new();
        let mut y_conditions: Vec<Vec<(&str, BoundaryCondition<Real>)>> =
            vec![Vec::new(); n_species];
        let constant = params.constant_properties.as_ref();
        let initial_enthalpy = enthalpy_at(
            &mixture,
            constant,
            initial.temperature,
            &initial.mass_fractions,
        );
        for (patch, condition) in mesh.patches().iter().zip(&per_patch) {
            let Some(condition) = condition else { continue };
            let name = patch.name.as_str();
            let zero_gradient = BoundaryCondition::ZeroGradient;
            let (u, p) = match condition {
                GasBoundary::VelocityInlet { velocity, .. } => (
                    BoundaryCondition::FixedValue(*velocity),
                    zero_gradient.clone(),
                ),
                GasBoundary::MassFlowInlet { .. }
                | GasBoundary::SuperficialVelocityInlet { .. } => (
                    BoundaryCondition::FixedValues(vec![Vec3::zeros(); patch.size]),
                    zero_gradient.clone(),
                ),
                GasBoundary::PressureOutlet { pressure } => (
                    BoundaryCondition::ZeroGradient,
                    BoundaryCondition::FixedValue(*pressure),
                ),
                GasBoundary::Wall { .. } => (BoundaryCondition::NoSlip, zero_gradient.clone()),
                GasBoundary::SlipWall { .. } => {
                    (BoundaryCondition::Symmetry, zero_gradient.clone())
                }
                GasBoundary::MovingWall { velocity, .. } => (
                    BoundaryCondition::MovingWall(*velocity),
                    zero_gradient.clone(),
                ),
            };
            u_conditions.push((name, u));
            p_conditions.push((name, p));
            let h = match (
                condition.fixed_temperature(),
                condition.fixed_mass_fractions(),
            ) {
                (Some(t), Some(y)) => {
                    BoundaryCondition::FixedValue(enthalpy_at(&mixture, constant, t, y))
                }
                (Some(_), None) => {
                    BoundaryCondition::FixedValues(vec![initial_enthalpy; patch.size])
                }
                _ => zero_gradient.clone(),
            };
            h_conditions.push((name, h));
            for (i, conditions) in y_conditions.iter_mut().enumerate() {
                let y = match condition.fixed_mass_fractions() {
                    Some(y) => BoundaryCondition::FixedValue(y[i]),
                    None => zero_gradient.clone(),
                };
                conditions.push((name, y));
            }
        }
        let velocity = domain.field("U", &mesh, initial.velocity, u_conditions)?;
        let pressure = domain.field("p", &mesh, initial.pressure, p_conditions)?;
        let enthalpy = domain.field("h", &mesh, initial_enthalpy, h_conditions)?;
        let mut mass_fractions = Vec::with_capacity(n_species);
        for (i, conditions) in y_conditions.into_iter().enumerate() {
            mass_fractions.push(domain.field(
                mixture.species()[i].name(),
                &mesh,
                initial.mass_fractions[i],
                conditions,
            )?);
        }
        let turbulence = builtin_turbulence(params.turbulence, &mesh, &per_patch, &domain)?;
        let n = mesh.n_cells();
        let species_names = mixture
            .species()
            .iter()
            .map(|s| s.name().to_string())
            .collect();
        let state = GasState {
            velocity,
            pressure,
            enthalpy,
            mass_fractions,
            flux: vec![0.0; mesh.n_faces()],
            flux_old: vec![0.0; mesh.n_faces()],
            density: vec![0.0; n],
            gas_mass_per_volume_old: vec![0.0; n],
            porosity: vec![1.0; n],
            porosity_previous: vec![1.0; n],
            base_porosity: vec![1.0; n],
            temperature: vec![initial.temperature; n],
            gas_constant: vec![0.0; n],
            viscosity: vec![0.0; n],
            conductivity: vec![0.0; n],
            heat_capacity: vec![0.0; n],
            diffusivities: vec![vec![0.0; n]; n_species],
            pressure_gradient: vec![Vec3::zeros(); n],
            bed: None,
            bed_temperature_old: Vec::new(),
            last_step: None,
            time: 0.0,
            steps: 0,
        };
        let work = GasWorkspace {
            gas_mass_per_volume: vec![0.0; n],
            exchange_temperature: Vec::new(),
            exchange_mass_fractions: Vec::new(),
            step_heat_withheld: Vec::new(),
            advance_heat_withheld: Vec::new(),
            u_workspaces: (0..3).map(|_| SolverWorkspace::default()).collect(),
            p_workspace: vec![SolverWorkspace::default()],
            scalar_workspace: vec![SolverWorkspace::default()],
        };
        let mut solver = PorousReactingSolver {
            mesh,
            domain,
            mixture,
            params,
            resistance,
            boundaries: per_patch,
            species_names,
            turbulence,
            custom_turbulence: false,
            state,
            work,
            report: ConservationReport::default(),
        };
        solver.reinitialise()?;
        Ok(solver)
    }

    /// Recomputes everything derived from the primary fields (thermo, density from the
    /// equation of state, boundary values, face fluxes, ∇p) after the state was replaced.
    fn reinitialise(&mut self) -> CfdResult<()> {
        let thermo = self.update_thermo();
        self.domain.agree(thermo)?;
        let state = &mut self.state;
        for c in 0..self.mesh.n_cells() {
            state.density[c] =
                state.pressure.values[c] / (state.gas_constant[c] * state.temperature[c]);
        }
        self.work.form_gas_mass_per_volume(&self.state);
        self.update_enthalpy_boundaries();
        let (mesh, domain) = (&*self.mesh, &self.domain);
        domain.refresh(mesh, &mut self.state.enthalpy, None)?;
        self.update_mass_flow_inlets()?;
        let (mesh, domain) = (&*self.mesh, &self.domain);
        domain.refresh(mesh, &mut self.state.velocity, None)?;
        let face_gas_mass = self.face_gas_mass_per_volume()?;
        let (mesh, domain) = (&*self.mesh, &self.domain);
        let state = &mut self.state;
        let u_flux = fvc::flux(mesh, &state.velocity);
        for f in 0..mesh.n_faces() {
            state.flux[f] = face_gas_mass[f] * u_flux[f];
        }
        state.flux_old.clone_from(&state.flux);
        let flux = &state.flux;
        domain.refresh(mesh, &mut state.velocity, Some(flux))?;
        domain.refresh(mesh, &mut state.pressure, Some(flux))?;
        for y in &mut state.mass_fractions {
            domain.refresh(mesh, y, Some(flux))?;
        }
        domain.refresh(mesh, &mut state.enthalpy, Some(flux))?;
        state.pressure_gradient = fvc::grad(mesh, &state.pressure, self.params.pressure_gradient);
        let walls = self.wall_patches();
        let flow = turbulent_flow(
            &self.mesh,
            &walls,
            &self.state,
            &self.work.gas_mass_per_volume,
            &self.domain,
        );
        self.turbulence.refresh_boundaries(&flow)?;
        self.update_eddy_viscosity();
        Ok(())
    }

    /// Sets a per-cell initial temperature (K); enthalpy, density and fluxes follow.
    ///
    /// # Errors
    /// A non-positive or non-finite value, naming the cell; a length mismatch.
    pub fn set_temperature(&mut self, temperature: &[Real]) -> CfdResult<()> {
        self.check_len("temperature", temperature.len())?;
        for (c, &t) in temperature.iter().enumerate() {
            check_positive_at("temperature", t, Location::Cell(c))?;
        }
        let mut y = [0.0; MAX_SPECIES];
        let ns = self.mixture.len();
        for (c, &t) in temperature.iter().enumerate() {
            self.composition(c, &mut y);
            self.state.enthalpy.values[c] = enthalpy_at(
                &self.mixture,
                self.params.constant_properties.as_ref(),
                t,
                &y[..ns],
            );
            self.state.temperature[c] = t;
        }
        self.reinitialise()
    }

    /// Sets the porosity ε_f (–) of a fixed porous zone, per cell, used whenever the
    /// [`Exchange`](crate::fluid::Exchange) carries no gas volume fraction. Changes the gas mass in the domain (the
    /// density is kept), as placing a bed into the gas would.
    ///
    /// # Errors
    /// A value outside (0, 1], naming the cell; a length mismatch.
    pub fn set_porosity(&mut self, porosity: &[Real]) -> CfdResult<()> {
        let checked = self
            .check_len("porosity", porosity.len())
            .and_then(|()| check_porosity(porosity));
        self.domain.agree(checked)?;
        self.state.base_porosity.copy_from_slice(porosity);
        self.state.porosity.copy_from_slice(porosity);
        self.state.porosity_previous.copy_from_slice(porosity);
        self.reinitialise()
    }

    /// Attaches (or with `None` removes) a static bed whose solid temperature exchanges heat
    /// with the gas (see [`StaticBedHeat`]).
    ///
    /// # Errors
    /// Invalid bed data, naming the cell.
    pub fn set_static_bed(&mut self, bed: Option<StaticBedHeat>) -> CfdResult<()> {
        if let Some(b) = &bed {
            b.validate(self.mesh.n_cells())?;
            self.state.bed_temperature_old.clone_from(&b.temperature);
        }
        self.state.bed = bed;
        Ok(())
    }

    /// The static bed, if one is attached.
    pub fn static_bed(&self) -> Option<&StaticBedHeat> {
        self.state.bed.as_ref()
    }

    /// Sets the velocity field (m/s, interstitial) per cell; fluxes follow.
    ///
    /// # Errors
    /// A non-finite value naming the cell; a length mismatch.
    pub fn set_velocity(&mut self, velocity: &[Vec3]) -> CfdResult<()> {
        self.check_len("velocity", velocity.len())?;
        for (c, u) in velocity.iter().enumerate() {
            validate::finite_vec_at("velocity", u, Location::Cell(c))?;
        }
        self.state.velocity.values.copy_from_slice(velocity);
        self.reinitialise()
    }

    fn check_len(&self, name: &str, len: usize) -> CfdResult<()> {
        if len != self.mesh.n_cells() {
            return Err(CoreError::LengthMismatch {
                name: name.into(),
                expected: self.mesh.n_cells(),
                actual: len,
            }
            .into());
        }
        Ok(())
    }

    /// The gas mixture.
    pub fn mixture(&self) -> &GasMixture {
        &self.mixture
    }

    /// Current time (s).
    pub fn time(&self) -> Real {
        self.state.time
    }

    /// Time steps taken (sub-steps included).
    pub fn steps(&self) -> u64 {
        self.state.steps
    }

    /// Linear-solver iterations of all pressure solves so far (V-cycles for GAMG), for
    /// reports and benchmarks.
    pub fn pressure_solver_iterations(&self) -> usize {
        self.work
            .p_workspace
            .iter()
            .map(SolverWorkspace::total_iterations)
            .sum()
    }

    /// Face mass fluxes ε ρ u·S (kg/s), per face.
    pub fn flux(&self) -> &[Real] {
        &self.state.flux
    }

    /// Specific enthalpy (J/kg, formation included), per cell.
    pub fn enthalpy(&self) -> &[Real] {
        &self.state.enthalpy.values
    }

    /// Gas volume fraction ε_f in force, per cell.
    pub fn porosity(&self) -> &[Real] {
        &self.state.porosity
    }

    /// The balances of the last [`FluidSolver::advance`](crate::fluid::FluidSolver::advance) (all its sub-steps).
    pub fn conservation(&self) -> &ConservationReport {
        &self.report
    }

    /// Gas mass Σ ε ρ V in the domain (kg); decomposed, of this rank's own cells (the whole
    /// domain's is [`PorousReactingSolver::conservation`]'s `mass.after`).
    pub fn total_mass(&self) -> Real {
        let v = self.mesh.cell_volumes();
        (0..self.mesh.n_cells())
            .map(|c| self.work.gas_mass_per_volume[c] * v[c])
            .sum()
    }

    /// The turbulence closure in use.
    pub fn turbulence(&self) -> &dyn TurbulenceClosure {
        &*self.turbulence
    }

    /// This solver with a user's turbulence model in place of the one `params.turbulence`
    /// chose (set that to [`TurbulenceModel::Laminar`] so no k–ε is built for nothing). The
    /// model's boundary values and μ_t are brought up to the current state; its μ_t then enters
    /// the diffusivities and it is corrected after every step's last outer corrector (see
    /// [`TurbulenceClosure`]). A checkpoint saves and restores its
    /// [`TurbulenceClosure::save_state`].
    ///
    /// # Errors
    /// [`CoreError::LengthMismatch`] if the model's μ_t does not have one value per cell or its
    /// μ_t,w one per face (`eddy_viscosity`, `wall_viscosity`).
    pub fn with_turbulence_model(
        mut self,
        model: impl TurbulenceClosure + 'static,
    ) -> CfdResult<Self> {
        if let Some(local) = self.domain.decomposed() {
            return Err(not_decomposed("a user's turbulence model", local.ranks()));
        }
        self.turbulence = Box::new(model);
        self.custom_turbulence = true;
        self.turbulence
            .correct_boundaries(&self.mesh, &self.state.flux);
        self.update_eddy_viscosity();
        let lengths = [
            (
                "eddy_viscosity",
                self.turbulence.eddy_viscosity(),
                self.mesh.n_cells(),
            ),
            (
                "wall_viscosity",
                self.turbulence.wall_viscosity(),
                self.mesh.n_faces(),
            ),
        ];
        for (name, values, expected) in lengths {
            if let Some(values) = values {
                if values.len() != expected {
                    return Err(CoreError::LengthMismatch {
                        name: name.into(),
                        expected,
                        actual: values.len(),
                    }
                    .into());
                }
            }
        }
        Ok(self)
    }

    /// Whether patch `p` is a no-slip wall (wall functions apply).
    pub(super) fn is_wall(&self, p: usize) -> bool {
        matches!(
            self.boundaries[p],
            Some(GasBoundary::Wall { .. } | GasBoundary::MovingWall { .. })
        )
    }

    /// Per patch: whether it is a no-slip wall.
    pub(super) fn wall_patches(&self) -> Vec<bool> {
        (0..self.mesh.patches().len())
            .map(|p| self.is_wall(p))
            .collect()
    }

    /// μ_t (and μ_t,w) from the turbulence model's fields and the current gas state.
    pub(super) fn update_eddy_viscosity(&mut self) {
        let walls = self.wall_patches();
        let flow = turbulent_flow(
            &self.mesh,
            &walls,
            &self.state,
            &self.work.gas_mass_per_volume,
            &self.domain,
        );
        self.turbulence.update_viscosity(&flow);
    }

    /// The turbulence model's correction after the last outer corrector
    /// (`turbulence->correct()`): for k–ε one pass of the k and ϵ equations, then μ_t.
    pub(super) fn solve_turbulence(
        &mut self,
        dt: Real,
        residuals: &mut Vec<(String, Real)>,
    ) -> CfdResult<()> {
        let walls = self.wall_patches();
        let flow = turbulent_flow(
            &self.mesh,
            &walls,
            &self.state,
            &self.work.gas_mass_per_volume,
            &self.domain,
        );
        let controls = TransportControls {
            convection: self.params.scalar_convection,
            non_orthogonal_correction: self.params.non_orthogonal_correction,
            solver: &self.params.scalar_solver,
            workspaces: &mut self.work.scalar_workspace,
        };
        self.turbulence.correct(&flow, dt, controls, residuals)
    }

    /// A cell field by name for output: `U`, `p`, `gradp`, `T`, `rho`, `mu`, `h`, `porosity`,
    /// with k–ε also `k`, `epsilon`, `mut` (μ_t), or a species name (its mass fraction). Unknown names give [`CfdError::MissingField`].
    pub fn cell_field(&self, name: &str) -> CfdResult<crate::vtk::CellData<'_>> {
        use crate::vtk::CellData;
        Ok(match name {
            "U" => CellData::Vector(&self.state.velocity.values),
            "p" => CellData::Scalar(&self.state.pressure.values),
            "gradp" => CellData::Vector(&self.state.pressure_gradient),
            "T" => CellData::Scalar(&self.state.temperature),
            "rho" => CellData::Scalar(&self.state.density),
            "mu" => CellData::Scalar(&self.state.viscosity),
            "h" => CellData::Scalar(&self.state.enthalpy.values),
            "porosity" => CellData::Scalar(&self.state.porosity),
            other => match self.turbulence.field(other) {
                Some(values) => CellData::Scalar(values),
                None => match self.species_names.iter().position(|s| s == other) {
                    Some(i) => CellData::Scalar(&self.state.mass_fractions[i].values),
                    None => return Err(CfdError::MissingField(other.to_string())),
                },
            },
        })
    }

    /// Writes the named fields (see [`PorousReactingSolver::cell_field`]) to a `.vtu` file.
    pub fn write_vtu(&self, path: impl AsRef<std::path::Path>, names: &[&str]) -> CfdResult<()> {
        let mut fields = Vec::with_capacity(names.len());
        for &name in names {
            fields.push((name, self.cell_field(name)?));
        }
        crate::vtk::write_vtu(path, &self.mesh, &fields)
    }

    /// Turbulent kinetic energy k (m²/s²) per cell, with k–ε.
    pub fn turbulent_kinetic_energy(&self) -> Option<&[Real]> {
        self.turbulence.field("k")
    }

    /// Dissipation rate ϵ (m²/s³) per cell, with k–ε.
    pub fn dissipation_rate(&self) -> Option<&[Real]> {
        self.turbulence.field("epsilon")
    }
}

/// The built-in closure `model` names, on `mesh` with the gas conditions `boundaries` (one per
/// patch) of `domain`.
pub(super) fn builtin_turbulence(
    model: TurbulenceModel,
    mesh: &Mesh,
    boundaries: &[Option<GasBoundary>],
    domain: &dyn TransportDomain,
) -> CfdResult<Box<dyn TurbulenceClosure>> {
    Ok(match model {
        TurbulenceModel::Laminar => Box::new(LaminarClosure),
        TurbulenceModel::KEpsilon(tp) => {
            Box::new(StandardKEpsilon::on_domain(tp, mesh, boundaries, domain)?)
        }
    })
}

/// The gas flow a turbulence model reads, borrowed field by field so that the model itself
/// can be borrowed mutably next to it.
pub(super) fn turbulent_flow<'a>(
    mesh: &'a Mesh,
    walls: &'a [bool],
    state: &'a GasState,
    gas_mass_per_volume: &'a [Real],
    domain: &'a dyn TransportDomain,
) -> TurbulentFlow<'a> {
    TurbulentFlow {
        mesh,
        walls,
        velocity: &state.velocity,
        density: &state.density,
        viscosity: &state.viscosity,
        porosity: &state.porosity,
        flux: &state.flux,
        gas_mass_per_volume,
        gas_mass_per_volume_old: &state.gas_mass_per_volume_old,
        domain,
    }
}

/// The features a decomposed solver runs (see [`PorousReactingSolver::decomposed`]): on more
/// than one rank, the first one asked for that does not, as [`CfdError::NotDecomposed`].
pub(super) fn check_decomposable(
    domain: &impl GasDomain,
    params: &PorousReactingParams,
) -> CfdResult<()> {
    let Some(local) = domain.decomposed() else {
        return Ok(());
    };
    let ranks = local.ranks();
    if matches!(params.pressure_gradient, fvc::GradScheme::LeastSquares) {
        return Err(not_decomposed("the least-squares pressure gradient", ranks));
    }
    Ok(())
}

fn check_porosity(porosity: &[Real]) -> CfdResult<()> {
    for (c, &e) in porosity.iter().enumerate() {
        if !(e > 0.0 && e <= 1.0) {
            return Err(invalid_at(
                "gas_volume_fraction",
                e,
                Location::Cell(c),
                "a value in (0, 1]",
            ));
        }
    }
    Ok(())
}

fn validate_params(params: &PorousReactingParams) -> CfdResult<()> {
    validate::left_open_interval("relaxation_u", params.relaxation_u, 0.0, 1.0)?;
    validate::left_open_interval("relaxation_scalars", params.relaxation_scalars, 0.0, 1.0)?;
    if params.n_outer_correctors == 0 {
        return Err(CoreError::invalid("n_outer_correctors", 0.0, "at least 1").into());
    }
    if params.n_correctors == 0 {
        return Err(CoreError::invalid("n_correctors", 0.0, "at least 1").into());
    }
    if let Some(gas) = &params.constant_properties {
        gas.validate()?;
    }
    if let TimeStepControl::Courant { max_courant } = params.time_step {
        validate::positive("max_courant", max_courant)?;
    }
    if params.sub_step_retries > MAX_SUB_STEP_RETRIES {
        return Err(CoreError::invalid(
            "sub_step_retries",
            params.sub_step_retries as Real,
            format!("at most {MAX_SUB_STEP_RETRIES}"),
        )
        .into());
    }
    if let super::conductivity::BedConductivity::PackedBed(model) = &params.bed_conductivity {
        model.validate()?;
    }
    validate::non_negative("outer_tolerance", params.outer_tolerance)?;
    params
        .momentum_convection
        .interpolation
        .validate("momentum_convection k")?;
    params
        .scalar_convection
        .interpolation
        .validate("scalar_convection k")?;
    params.u_solver.validate_as("u_solver")?;
    params.p_solver.validate_as("p_solver")?;
    params.p_final_solver.validate_as("p_final_solver")?;
    params.scalar_solver.validate_as("scalar_solver")?;
    Ok(())
}
