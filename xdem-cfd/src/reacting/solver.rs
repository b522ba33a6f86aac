//! The compressible porous reacting PIMPLE solver (paper Eqs 16–21).

pub mod checkpoint;

use super::bed::StaticBedHeat;
use super::ledger::{Balance, ConservationReport, EnergyBalance};
use super::params::{ConstantGas, GasBoundary, InitialGas, PorousReactingParams, TimeStepControl};
use super::resistance::{ErgunResistance, PorousResistance};
use super::turbulence::TurbulenceModel;
use crate::boundary::BoundaryCondition;
use crate::error::{CfdError, CfdResult};
use crate::field::{VolScalarField, VolVectorField};
use crate::fluid::{Exchange, FluidSolver, SolveReport};
use crate::fvc;
use crate::fvm;
use crate::linear::SolverWorkspace;
use crate::matrix::FvMatrix;
use crate::mesh::{Mesh, PatchKind};
use rayon::prelude::*;
use std::sync::Arc;
use xdem_core::species::Element;
use xdem_core::{CoreError, GasMixture, Location, Real, Species, Vec3, validate};

/// Largest growth factor of one sub-step over the previous one under Courant control.
const MAX_STEP_GROWTH: Real = 1.2;

/// Largest number of species a mixture can hold (stack buffers per cell).
const MAX_SPECIES: usize = Species::COUNT;

/// Thermophysical state of one cell, from its enthalpy, composition and pressure.
#[derive(Debug, Clone, Copy)]
struct CellThermo {
    temperature: Real,
    gas_constant: Real,
    viscosity: Real,
    conductivity: Real,
    heat_capacity: Real,
    diffusivities: [Real; MAX_SPECIES],
}

/// The compressible, multi-species gas flowing through the void space of a packed bed.
///
/// Per time step, `n_outer_correctors` outer iterations of:
///
/// 1. momentum (Eq. 17) for the interstitial velocity u:
///    `∂(ε ρ u)/∂t + ∇·(φ u) − ∇·(ε μ ∇u) + (R(ε) + β) u = −ε ∇p + S`, with
///    `R = μ ε²/K + C ρ ε³ |u|` (Eqs 20–21, [`PorousResistance`]), β and S from the
///    [`Exchange`]; φ = ε ρ u·S is the face mass flux (kg/s);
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
///    (q: the particles' heat, Eq. 22);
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
/// [`FluidSolver::velocity`] is the interstitial (physical) gas velocity u; the superficial
/// velocity is ε_f u and the face fluxes are ε_f ρ u·S. The drag coefficient β of the exchange
/// multiplies u (the gas feels −β u + S).
///
/// From [`Exchange`] it honours every field: ε_f, ∂ε_f/∂t, β, the explicit momentum source, the
/// heat source with its implicit coefficient (`q = heat_source − G (T − T⁰)`, T linearised in h
/// as `T* + (h − h*)/c_p`), the species mass sources (one vector per species in mixture order)
/// with theirs (`ṁ_i − G (Y_i − Y_i⁰)`; the closing species follows from 1 − Σ Y_i).
#[derive(Debug)]
pub struct PorousReactingSolver<R: PorousResistance = ErgunResistance> {
    mesh: Arc<Mesh>,
    mixture: GasMixture,
    /// Controls (may be changed between steps).
    pub params: PorousReactingParams,
    resistance: R,
    boundaries: Vec<Option<GasBoundary>>,
    velocity: VolVectorField,
    pressure: VolScalarField,
    enthalpy: VolScalarField,
    mass_fractions: Vec<VolScalarField>,
    flux: Vec<Real>,
    flux_old: Vec<Real>,
    density: Vec<Real>,
    /// ε⁰ ρ⁰ per cell: the gas content at the old time level of the current step (kg/m³).
    content_old: Vec<Real>,
    /// Gas volume fraction in force (from the exchange, or the own field below).
    porosity: Vec<Real>,
    /// ε_f at the end of the previous step (for ∂ε/∂t when the exchange gives no rate).
    porosity_previous: Vec<Real>,
    /// ε_f used when the exchange carries none (a fixed porous zone).
    base_porosity: Vec<Real>,
    temperature: Vec<Real>,
    gas_constant: Vec<Real>,
    viscosity: Vec<Real>,
    conductivity: Vec<Real>,
    heat_capacity: Vec<Real>,
    diffusivities: Vec<Vec<Real>>,
    pressure_gradient: Vec<Vec3>,
    species_names: Vec<String>,
    /// Optional static bed exchanging heat with the gas, and its solid temperature at the old
    /// time level.
    bed: Option<StaticBedHeat>,
    bed_temperature_old: Vec<Real>,
    /// Temperature and mass fractions at the start of the current advance: the state about
    /// which the semi-implicit particle exchange (`Exchange::heat_implicit`,
    /// `Exchange::species_implicit`) is linearised (empty when the exchange has none).
    exchange_temperature: Vec<Real>,
    exchange_mass_fractions: Vec<Vec<Real>>,
    /// ∫ G (T − T⁰) dt per cell (J/m³) of the last enthalpy solve of the step, and summed
    /// over the sub-steps of the advance ([`SolveReport::exchange_heat_withheld`]).
    step_heat_withheld: Vec<Real>,
    advance_heat_withheld: Vec<Real>,
    turbulence: Option<TurbulenceFields>,
    /// Length of the last (sub-)step (s), which bounds the growth of the next under Courant
    /// control; `None` before the first step.
    last_step: Option<Real>,
    time: Real,
    steps: u64,
    report: ConservationReport,
    u_workspaces: Vec<SolverWorkspace>,
    p_workspace: Vec<SolverWorkspace>,
    scalar_workspace: Vec<SolverWorkspace>,
}

/// The k–ε state: fields, eddy viscosity per cell and on wall faces.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct TurbulenceFields {
    k: VolScalarField,
    epsilon: VolScalarField,
    /// μ_t per cell (Pa·s).
    mu_t: Vec<Real>,
    /// μ_t,w per face (Pa·s), non-zero only on wall faces.
    mu_t_wall: Vec<Real>,
}

/// Per-step data the balances need, filled by the equations as they are solved.
#[derive(Debug, Default)]
struct StepLedger {
    species_outflow: Vec<Real>,
    species_sources: Vec<Real>,
    /// Mass the bounding at zero moved into each species (kg; see `species_bounding`).
    species_bounding: Vec<Real>,
    enthalpy_outflow: Real,
    heat_source: Real,
    species_enthalpy: Real,
    pressure_work: Real,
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

/// Specific enthalpy (J/kg) at `t` (K) and composition `y`, by the thermo in force.
fn enthalpy_at(mixture: &GasMixture, constant: Option<&ConstantGas>, t: Real, y: &[Real]) -> Real {
    match constant {
        Some(gas) => gas.enthalpy(t),
        None => mixture.enthalpy_mass(t, y),
    }
}

/// Specific gas constant (J/(kg·K)) of composition `y`, by the thermo in force.
fn gas_constant_of(mixture: &GasMixture, constant: Option<&ConstantGas>, y: &[Real]) -> Real {
    match constant {
        Some(gas) => gas.gas_constant(),
        None => mixture.gas_constant(y),
    }
}

fn invalid_at(name: &str, value: Real, location: Location, expected: &str) -> CfdError {
    CoreError::InvalidValueAt {
        name: name.into(),
        value,
        location,
        expected: expected.into(),
    }
    .into()
}

fn check_positive_at(name: &str, value: Real, location: Location) -> CfdResult<()> {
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
        validate_params(&params)?;
        let initial_location = Location::Other("initial gas state".into());
        check_positive_at("pressure", initial.pressure, initial_location.clone())?;
        check_positive_at("temperature", initial.temperature, initial_location.clone())?;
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
        for patch in mesh.patches() {
            let given = boundaries
                .iter()
                .find(|(n, _)| *n == patch.name)
                .map(|(_, b)| b.clone());
            let coupled = matches!(
                patch.kind,
                PatchKind::Cyclic { .. } | PatchKind::Empty | PatchKind::Symmetry
            );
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
                GasBoundary::MassFlowInlet { .. } => (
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
        let velocity = VolVectorField::new("U", &mesh, initial.velocity, u_conditions)?;
        let pressure = VolScalarField::new("p", &mesh, initial.pressure, p_conditions)?;
        let enthalpy = VolScalarField::new("h", &mesh, initial_enthalpy, h_conditions)?;
        let mut mass_fractions = Vec::with_capacity(n_species);
        for (i, conditions) in y_conditions.into_iter().enumerate() {
            mass_fractions.push(VolScalarField::new(
                mixture.species()[i].name(),
                &mesh,
                initial.mass_fractions[i],
                conditions,
            )?);
        }
        let turbulence = match params.turbulence {
            TurbulenceModel::Laminar => None,
            TurbulenceModel::KEpsilon(tp) => {
                tp.validate()?;
                let mut k_conditions = Vec::new();
                let mut epsilon_conditions = Vec::new();
                for (patch, condition) in mesh.patches().iter().zip(&per_patch) {
                    let Some(condition) = condition else { continue };
                    let (k, e) = match condition {
                        GasBoundary::VelocityInlet { velocity, .. } => {
                            let k = tp.inlet_k(velocity.norm());
                            (
                                BoundaryCondition::FixedValue(k),
                                BoundaryCondition::FixedValue(tp.inlet_epsilon(k)),
                            )
                        }
                        GasBoundary::MassFlowInlet { .. } => (
                            BoundaryCondition::FixedValues(vec![tp.initial_k; patch.size]),
                            BoundaryCondition::FixedValues(vec![tp.initial_epsilon; patch.size]),
                        ),
                        _ => (
                            BoundaryCondition::ZeroGradient,
                            BoundaryCondition::ZeroGradient,
                        ),
                    };
                    k_conditions.push((patch.name.as_str(), k));
                    epsilon_conditions.push((patch.name.as_str(), e));
                }
                Some(TurbulenceFields {
                    k: VolScalarField::new("k", &mesh, tp.initial_k, k_conditions)?,
                    epsilon: VolScalarField::new(
                        "epsilon",
                        &mesh,
                        tp.initial_epsilon,
                        epsilon_conditions,
                    )?,
                    mu_t: vec![0.0; mesh.n_cells()],
                    mu_t_wall: vec![0.0; mesh.n_faces()],
                })
            }
        };
        let n = mesh.n_cells();
        let species_names = mixture
            .species()
            .iter()
            .map(|s| s.name().to_string())
            .collect();
        let mut solver = PorousReactingSolver {
            flux: vec![0.0; mesh.n_faces()],
            flux_old: vec![0.0; mesh.n_faces()],
            density: vec![0.0; n],
            content_old: vec![0.0; n],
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
            species_names,
            bed: None,
            bed_temperature_old: Vec::new(),
            exchange_temperature: Vec::new(),
            exchange_mass_fractions: Vec::new(),
            step_heat_withheld: Vec::new(),
            advance_heat_withheld: Vec::new(),
            turbulence,
            last_step: None,
            time: 0.0,
            steps: 0,
            report: ConservationReport::default(),
            u_workspaces: (0..3).map(|_| SolverWorkspace::default()).collect(),
            p_workspace: vec![SolverWorkspace::default()],
            scalar_workspace: vec![SolverWorkspace::default()],
            mesh,
            mixture,
            params,
            resistance,
            boundaries: per_patch,
            velocity,
            pressure,
            enthalpy,
            mass_fractions,
        };
        solver.reinitialise()?;
        Ok(solver)
    }

    /// Recomputes everything derived from the primary fields (thermo, density from the
    /// equation of state, boundary values, face fluxes, ∇p) after the state was replaced.
    fn reinitialise(&mut self) -> CfdResult<()> {
        let mesh = Arc::clone(&self.mesh);
        self.update_thermo()?;
        for c in 0..mesh.n_cells() {
            self.density[c] =
                self.pressure.values[c] / (self.gas_constant[c] * self.temperature[c]);
        }
        self.update_enthalpy_boundaries();
        self.enthalpy.correct_boundary(&mesh, None);
        self.update_mass_flow_inlets();
        self.velocity.correct_boundary(&mesh, None);
        let content = self.face_gas_content();
        let u_flux = fvc::flux(&mesh, &self.velocity);
        for f in 0..mesh.n_faces() {
            self.flux[f] = content[f] * u_flux[f];
        }
        self.flux_old.clone_from(&self.flux);
        let flux = self.flux.clone();
        self.velocity.correct_boundary(&mesh, Some(&flux));
        self.pressure.correct_boundary(&mesh, Some(&flux));
        for y in &mut self.mass_fractions {
            y.correct_boundary(&mesh, Some(&flux));
        }
        self.enthalpy.correct_boundary(&mesh, Some(&flux));
        self.pressure_gradient = fvc::grad(&mesh, &self.pressure, self.params.pressure_gradient);
        if let Some(t) = &mut self.turbulence {
            t.k.correct_boundary(&mesh, Some(&flux));
            t.epsilon.correct_boundary(&mesh, Some(&flux));
        }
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
            self.enthalpy.values[c] = enthalpy_at(
                &self.mixture,
                self.params.constant_properties.as_ref(),
                t,
                &y[..ns],
            );
            self.temperature[c] = t;
        }
        self.reinitialise()
    }

    /// Sets the porosity ε_f (–) of a fixed porous zone, per cell, used whenever the
    /// [`Exchange`] carries no gas volume fraction. Changes the gas mass in the domain (the
    /// density is kept), as placing a bed into the gas would.
    ///
    /// # Errors
    /// A value outside (0, 1], naming the cell; a length mismatch.
    pub fn set_porosity(&mut self, porosity: &[Real]) -> CfdResult<()> {
        self.check_len("porosity", porosity.len())?;
        check_porosity(porosity)?;
        self.base_porosity.copy_from_slice(porosity);
        self.porosity.copy_from_slice(porosity);
        self.porosity_previous.copy_from_slice(porosity);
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
            self.bed_temperature_old.clone_from(&b.temperature);
        }
        self.bed = bed;
        Ok(())
    }

    /// The static bed, if one is attached.
    pub fn static_bed(&self) -> Option<&StaticBedHeat> {
        self.bed.as_ref()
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
        self.velocity.values.copy_from_slice(velocity);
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
        self.time
    }

    /// Time steps taken (sub-steps included).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Face mass fluxes ε ρ u·S (kg/s), per face.
    pub fn flux(&self) -> &[Real] {
        &self.flux
    }

    /// Specific enthalpy (J/kg, formation included), per cell.
    pub fn enthalpy(&self) -> &[Real] {
        &self.enthalpy.values
    }

    /// Gas volume fraction ε_f in force, per cell.
    pub fn porosity(&self) -> &[Real] {
        &self.porosity
    }

    /// The balances of the last [`FluidSolver::advance`] (all its sub-steps).
    pub fn conservation(&self) -> &ConservationReport {
        &self.report
    }

    /// Gas mass Σ ε ρ V in the domain (kg).
    pub fn total_mass(&self) -> Real {
        let v = self.mesh.cell_volumes();
        (0..self.mesh.n_cells())
            .map(|c| self.porosity[c] * self.density[c] * v[c])
            .sum()
    }

    /// A cell field by name for output: `U`, `p`, `gradp`, `T`, `rho`, `mu`, `h`, `porosity`,
    /// with k–ε also `k`, `epsilon`, `mut` (μ_t), or a species name (its mass fraction). Unknown names give [`CfdError::MissingField`].
    pub fn cell_field(&self, name: &str) -> CfdResult<crate::vtk::CellData<'_>> {
        use crate::vtk::CellData;
        Ok(match name {
            "U" => CellData::Vector(&self.velocity.values),
            "p" => CellData::Scalar(&self.pressure.values),
            "gradp" => CellData::Vector(&self.pressure_gradient),
            "T" => CellData::Scalar(&self.temperature),
            "rho" => CellData::Scalar(&self.density),
            "mu" => CellData::Scalar(&self.viscosity),
            "h" => CellData::Scalar(&self.enthalpy.values),
            "porosity" => CellData::Scalar(&self.porosity),
            "k" if self.turbulence.is_some() => {
                CellData::Scalar(&self.turbulence.as_ref().unwrap().k.values)
            }
            "epsilon" if self.turbulence.is_some() => {
                CellData::Scalar(&self.turbulence.as_ref().unwrap().epsilon.values)
            }
            "mut" if self.turbulence.is_some() => {
                CellData::Scalar(&self.turbulence.as_ref().unwrap().mu_t)
            }
            other => match self.species_names.iter().position(|s| s == other) {
                Some(i) => CellData::Scalar(&self.mass_fractions[i].values),
                None => return Err(CfdError::MissingField(other.to_string())),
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

    // ----------------------------------------------------------------------------------
    // Thermophysics and boundary values
    // ----------------------------------------------------------------------------------

    fn composition(&self, c: usize, y: &mut [Real; MAX_SPECIES]) {
        for (i, field) in self.mass_fractions.iter().enumerate() {
            y[i] = field.values[c];
        }
    }

    /// T from h, then R, μ, λ, c_p and D_i per cell (parallel over cells, each writes its own
    /// slot).
    fn update_thermo(&mut self) -> CfdResult<()> {
        let n = self.mesh.n_cells();
        let ns = self.mixture.len();
        let mixture = &self.mixture;
        let (enthalpy, pressure, previous) = (
            &self.enthalpy.values,
            &self.pressure.values,
            &self.temperature,
        );
        let fractions = &self.mass_fractions;
        let constant = self.params.constant_properties.as_ref();
        let results: Vec<CfdResult<CellThermo>> = (0..n)
            .into_par_iter()
            .map(|c| {
                let mut y = [0.0; MAX_SPECIES];
                for (i, field) in fractions.iter().enumerate() {
                    y[i] = field.values[c];
                }
                let y = &y[..ns];
                let h = enthalpy[c];
                if let Some(gas) = constant {
                    let temperature = gas.temperature(h);
                    check_positive_at("temperature", temperature, Location::Cell(c))?;
                    let mut diffusivities = [0.0; MAX_SPECIES];
                    if ns > 1 {
                        mixture.diffusivities(
                            temperature,
                            pressure[c].max(1.0),
                            y,
                            &mut diffusivities[..ns],
                        );
                    }
                    return Ok(CellThermo {
                        temperature,
                        gas_constant: gas.gas_constant(),
                        viscosity: gas.viscosity,
                        conductivity: gas.conductivity(),
                        heat_capacity: gas.heat_capacity,
                        diffusivities,
                    });
                }
                let temperature = mixture
                    .temperature_from_enthalpy(h, y, previous[c])
                    .map_err(|_| {
                        CfdError::from(CoreError::NonFinite {
                            quantity: "temperature from enthalpy".into(),
                            value: h,
                            location: Location::Cell(c),
                        })
                    })?;
                check_positive_at("temperature", temperature, Location::Cell(c))?;
                let mut diffusivities = [0.0; MAX_SPECIES];
                mixture.diffusivities(
                    temperature,
                    pressure[c].max(1.0),
                    y,
                    &mut diffusivities[..ns],
                );
                let (viscosity, conductivity) = mixture.viscosity_and_conductivity(temperature, y);
                Ok(CellThermo {
                    temperature,
                    gas_constant: mixture.gas_constant(y),
                    viscosity,
                    conductivity,
                    heat_capacity: mixture.cp_mass(temperature, y),
                    diffusivities,
                })
            })
            .collect();
        for (c, result) in results.into_iter().enumerate() {
            let thermo = result?;
            self.temperature[c] = thermo.temperature;
            self.gas_constant[c] = thermo.gas_constant;
            self.viscosity[c] = thermo.viscosity;
            self.conductivity[c] = thermo.conductivity;
            self.heat_capacity[c] = thermo.heat_capacity;
            for i in 0..ns {
                self.diffusivities[i][c] = thermo.diffusivities[i];
            }
        }
        Ok(())
    }

    /// Linear interpolation of a cell quantity to faces; boundary faces take the owner value,
    /// cyclic faces interpolate with the far cell.
    fn interpolate_cells(&self, values: &[Real]) -> Vec<Real> {
        let mesh = &*self.mesh;
        let mut out = Vec::with_capacity(mesh.n_faces());
        let w = mesh.weights();
        for f in 0..mesh.n_internal_faces() {
            out.push(w[f] * values[mesh.owner()[f]] + (1.0 - w[f]) * values[mesh.neighbour()[f]]);
        }
        for (p, patch) in mesh.patches().iter().enumerate() {
            let coupling = mesh.cyclic(p);
            for i in 0..patch.size {
                let own = values[mesh.owner()[patch.start + i]];
                out.push(match coupling {
                    Some(c) => {
                        c.weights[i] * own + (1.0 - c.weights[i]) * values[c.neighbour_cells[i]]
                    }
                    None => own,
                });
            }
        }
        out
    }

    /// ε ρ per face: interpolated inside, and on non-coupled patches ε of the owner times the
    /// equation-of-state density at the patch's pressure, temperature and composition.
    fn face_gas_content(&self) -> Vec<Real> {
        let mesh = &*self.mesh;
        let n = mesh.n_cells();
        let content: Vec<Real> = (0..n).map(|c| self.porosity[c] * self.density[c]).collect();
        let mut faces = self.interpolate_cells(&content);
        let ns = self.mixture.len();
        for (p, patch) in mesh.patches().iter().enumerate() {
            if mesh.cyclic(p).is_some() || matches!(patch.kind, PatchKind::Empty) {
                continue;
            }
            let fixed_t = self.boundaries[p]
                .as_ref()
                .and_then(|b| b.fixed_temperature());
            for i in 0..patch.size {
                let f = patch.start + i;
                let o = mesh.owner()[f];
                let mut y = [0.0; MAX_SPECIES];
                for (k, field) in self.mass_fractions.iter().enumerate() {
                    y[k] = field.boundary[p].values[i];
                }
                let t = fixed_t.unwrap_or(self.temperature[o]);
                let p_face = self.pressure.boundary[p].values[i];
                let r = gas_constant_of(
                    &self.mixture,
                    self.params.constant_properties.as_ref(),
                    &y[..ns],
                );
                faces[f] = self.porosity[o] * p_face / (r * t);
            }
        }
        faces
    }

    /// Mass-flow inlets: the face velocity that carries the patch's mass flow uniformly per
    /// area along the inward normal, for the current density and porosity.
    fn update_mass_flow_inlets(&mut self) {
        let mesh = Arc::clone(&self.mesh);
        let needs = self
            .boundaries
            .iter()
            .any(|b| matches!(b, Some(GasBoundary::MassFlowInlet { .. })));
        if !needs {
            return;
        }
        let content = self.face_gas_content();
        for (p, patch) in mesh.patches().iter().enumerate() {
            let Some(GasBoundary::MassFlowInlet { mass_flow, .. }) = &self.boundaries[p] else {
                continue;
            };
            let area: Real = patch.faces().map(|f| mesh.face_area_magnitudes()[f]).sum();
            let mass_flux_per_area = mass_flow / area;
            let values: Vec<Vec3> = patch
                .faces()
                .map(|f| {
                    let inward = -mesh.face_areas()[f] / mesh.face_area_magnitudes()[f];
                    inward * (mass_flux_per_area / content[f])
                })
                .collect();
            if let (Some(t), TurbulenceModel::KEpsilon(tp)) =
                (&mut self.turbulence, self.params.turbulence)
            {
                let k: Vec<Real> = values.iter().map(|u| tp.inlet_k(u.norm())).collect();
                let e: Vec<Real> = k.iter().map(|&k| tp.inlet_epsilon(k)).collect();
                t.k.boundary[p].condition = BoundaryCondition::FixedValues(k);
                t.epsilon.boundary[p].condition = BoundaryCondition::FixedValues(e);
            }
            self.velocity.boundary[p].condition = BoundaryCondition::FixedValues(values);
        }
    }

    /// Fixed-temperature walls: h on the face at the wall temperature and the face composition.
    fn update_enthalpy_boundaries(&mut self) {
        let mesh = Arc::clone(&self.mesh);
        let ns = self.mixture.len();
        for (p, patch) in mesh.patches().iter().enumerate() {
            let Some(boundary) = &self.boundaries[p] else {
                continue;
            };
            if boundary.fixed_mass_fractions().is_some() {
                continue;
            }
            let Some(t_wall) = boundary.fixed_temperature() else {
                continue;
            };
            let values: Vec<Real> = (0..patch.size)
                .map(|i| {
                    let mut y = [0.0; MAX_SPECIES];
                    for (k, field) in self.mass_fractions.iter().enumerate() {
                        y[k] = field.boundary[p].values[i];
                    }
                    enthalpy_at(
                        &self.mixture,
                        self.params.constant_properties.as_ref(),
                        t_wall,
                        &y[..ns],
                    )
                })
                .collect();
            self.enthalpy.boundary[p].condition = BoundaryCondition::FixedValues(values);
        }
    }

    // ----------------------------------------------------------------------------------
    // One time step
    // ----------------------------------------------------------------------------------

    /// ε_f at the start and at the end of an advance of `dt`: the end value from the exchange
    /// (or the fixed zone); the start value from ε − Δt ∂ε/∂t if the rate is given, else the
    /// value of the previous step, else (rate dropped) the end value.
    fn porosity_for_step(
        &self,
        dt: Real,
        exchange: &Exchange,
    ) -> CfdResult<(Vec<Real>, Vec<Real>)> {
        let now = if exchange.gas_volume_fraction.is_empty() {
            self.base_porosity.clone()
        } else {
            exchange.gas_volume_fraction.clone()
        };
        let old = if !self.params.porosity_rate {
            now.clone()
        } else if !exchange.gas_volume_fraction_rate.is_empty() {
            let old: Vec<Real> = now
                .iter()
                .zip(&exchange.gas_volume_fraction_rate)
                .map(|(e, r)| e - dt * r)
                .collect();
            for (c, &e) in old.iter().enumerate() {
                if !(e > 0.0 && e <= 1.0 + 1e-12) {
                    return Err(invalid_at(
                        "gas volume fraction at the old time level (ε − Δt ∂ε/∂t)",
                        e,
                        Location::Cell(c),
                        "a value in (0, 1]",
                    ));
                }
            }
            old
        } else {
            self.porosity_previous.clone()
        };
        Ok((now, old))
    }

    /// One time step of `dt` from porosity `porosity_old` to `porosity_now`.
    fn step(
        &mut self,
        dt: Real,
        exchange: &Exchange,
        porosity_old: Vec<Real>,
        porosity_now: Vec<Real>,
    ) -> CfdResult<SolveReport> {
        let mesh = Arc::clone(&self.mesh);
        let n = mesh.n_cells();
        self.velocity.store_old_time();
        self.pressure.store_old_time();
        self.enthalpy.store_old_time();
        for y in &mut self.mass_fractions {
            y.store_old_time();
        }
        self.flux_old.clone_from(&self.flux);
        if let Some(t) = &mut self.turbulence {
            t.k.store_old_time();
            t.epsilon.store_old_time();
        }
        if let Some(bed) = &self.bed {
            self.bed_temperature_old.clone_from(&bed.temperature);
        }
        self.content_old = (0..n).map(|c| porosity_old[c] * self.density[c]).collect();
        let mut ledger = StepLedger {
            species_outflow: vec![0.0; self.mixture.len()],
            species_sources: vec![0.0; self.mixture.len()],
            species_bounding: vec![0.0; self.mixture.len()],
            ..StepLedger::default()
        };
        self.porosity = porosity_now;
        let mass_source: Vec<Real> = (0..n)
            .map(|c| exchange.species_mass_source.iter().map(|s| s[c]).sum())
            .collect();

        let mut report = SolveReport::default();
        let n_outer = self.params.n_outer_correctors;
        for outer in 0..n_outer {
            let final_outer = outer + 1 == n_outer;
            let mut residuals = Vec::new();
            self.update_mass_flow_inlets();
            let flux = self.flux.clone();
            self.velocity.correct_boundary(&mesh, Some(&flux));
            let u_eqn = self.momentum_equation(dt, exchange, final_outer, &mut residuals)?;
            for corrector in 0..self.params.n_correctors {
                let final_solve = final_outer && corrector + 1 == self.params.n_correctors;
                let residual = self.correct_pressure(&u_eqn, dt, &mass_source, final_solve)?;
                if corrector == 0 {
                    residuals.push(("p".into(), residual));
                }
            }
            self.solve_species(dt, exchange, final_outer, &mut ledger, &mut residuals)?;
            self.solve_enthalpy(dt, exchange, final_outer, &mut ledger, &mut residuals)?;
            self.update_thermo()?;
            if final_outer && self.turbulence.is_some() {
                self.solve_turbulence(dt, &mut residuals)?;
            }
            if let Some(bed) = &mut self.bed {
                for c in 0..n {
                    bed.temperature[c] = bed.updated_temperature(
                        c,
                        self.bed_temperature_old[c],
                        self.temperature[c],
                        dt,
                    );
                }
            }
            let worst = residuals.iter().map(|(_, r)| *r).fold(0.0, Real::max);
            if !worst.is_finite() {
                return Err(CfdError::Diverged {
                    field: "gas".into(),
                    iteration: outer,
                    residual: worst,
                });
            }
            report.outer_iterations = outer + 1;
            report.residuals = residuals;
            if worst < self.params.outer_tolerance {
                report.converged = true;
                break;
            }
        }
        self.time += dt;
        self.steps += 1;
        self.porosity_previous.clone_from(&self.porosity);
        let step_report = self.balances(dt, &ledger, exchange);
        self.report.chain(&step_report);
        report.time = self.time;
        report.continuity_error = self.continuity_error();
        report.max_courant = self.max_courant(dt);
        Ok(report)
    }

    fn momentum_equation(
        &mut self,
        dt: Real,
        exchange: &Exchange,
        final_outer: bool,
        residuals: &mut Vec<(String, Real)>,
    ) -> CfdResult<FvMatrix<Vec3>> {
        let mesh = Arc::clone(&self.mesh);
        let mesh = &*mesh;
        let n = mesh.n_cells();
        let params = &self.params;
        let content: Vec<Real> = (0..n).map(|c| self.porosity[c] * self.density[c]).collect();
        let content_old = &self.content_old;
        let eps_mu_faces = self.momentum_diffusivity();
        let mut implicit = vec![0.0; n];
        if params.porous_resistance {
            for c in 0..n {
                implicit[c] = self.resistance.coefficient(
                    self.porosity[c],
                    self.density[c],
                    self.viscosity[c],
                    self.velocity.values[c].norm(),
                );
            }
        }
        if !exchange.momentum_implicit.is_empty() {
            for c in 0..n {
                implicit[c] += exchange.momentum_implicit[c];
            }
        }
        let mut u_eqn = fvm::ddt_conservative(mesh, &content, content_old, &self.velocity, dt)
            + fvm::div(mesh, &self.flux, &self.velocity, params.momentum_convection)
            - fvm::laplacian(
                mesh,
                &eps_mu_faces,
                &self.velocity,
                params.non_orthogonal_correction,
            )
            + fvm::sp(mesh, &implicit, &self.velocity);
        let transpose = self.viscous_transpose(&eps_mu_faces);
        for (s, t) in u_eqn.source.iter_mut().zip(&transpose) {
            *s += *t;
        }
        if !exchange.momentum_explicit.is_empty() {
            u_eqn = u_eqn.equals_field(mesh, &exchange.momentum_explicit);
        }
        if !final_outer {
            u_eqn.relax(mesh, &self.velocity, params.relaxation_u);
        }
        if params.momentum_predictor {
            let pressure_force: Vec<Vec3> = (0..n)
                .map(|c| -self.pressure_gradient[c] * self.porosity[c])
                .collect();
            let predictor = u_eqn.clone().equals_field(mesh, &pressure_force);
            let performance = predictor.solve(
                mesh,
                &mut self.velocity,
                &params.u_solver,
                &mut self.u_workspaces,
                Some(&self.flux),
            )?;
            for p in performance {
                residuals.push((p.field, p.initial_residual));
            }
            self.velocity.check_finite()?;
        }
        Ok(u_eqn)
    }
}

impl<R: PorousResistance> PorousReactingSolver<R> {
    /// One pressure correction (Eq. 16); returns the initial residual of the pressure solve.
    fn correct_pressure(
        &mut self,
        u_eqn: &FvMatrix<Vec3>,
        dt: Real,
        mass_source: &[Real],
        final_solve: bool,
    ) -> CfdResult<Real> {
        let mesh = Arc::clone(&self.mesh);
        let mesh = &*mesh;
        let n = mesh.n_cells();
        let volumes = mesh.cell_volumes();
        let r_au: Vec<Real> = u_eqn.a(mesh).iter().map(|a| 1.0 / a).collect();
        let h = u_eqn.h(mesh, &self.velocity);
        let mut hby_a = self.velocity.clone();
        hby_a.name = "HbyA".into();
        for c in 0..n {
            hby_a.values[c] = h[c] * r_au[c];
        }
        hby_a.correct_boundary(mesh, Some(&self.flux));
        let content_faces = self.face_gas_content();
        let mut phi_hby_a: Vec<Real> = fvc::flux(mesh, &hby_a)
            .iter()
            .zip(&content_faces)
            .map(|(u, rho)| u * rho)
            .collect();
        if self.params.ddt_flux_correction {
            self.add_ddt_flux_correction(&mut phi_hby_a, &r_au, dt);
        }
        let gamma_cells: Vec<Real> = (0..n)
            .map(|c| self.porosity[c] * self.density[c] * self.porosity[c] * r_au[c])
            .collect();
        let gamma = self.interpolate_cells(&gamma_cells);
        let divergence = fvc::surface_sum(mesh, &phi_hby_a);
        let mut p_eqn = fvm::laplacian(
            mesh,
            &gamma,
            &self.pressure,
            self.params.non_orthogonal_correction,
        );
        for c in 0..n {
            let psi = 1.0 / (self.gas_constant[c] * self.temperature[c]);
            p_eqn.diag[c] -= self.porosity[c] * psi * volumes[c] / dt;
            p_eqn.source[c] +=
                divergence[c] - self.content_old[c] * volumes[c] / dt - mass_source[c] * volumes[c];
        }
        let solver = if final_solve {
            self.params.p_final_solver
        } else {
            self.params.p_solver
        };
        let performance = p_eqn.solve(
            mesh,
            &mut self.pressure,
            &solver,
            &mut self.p_workspace,
            None,
        )?;
        self.pressure.check_finite()?;
        let pressure_flux = p_eqn.flux(mesh, &self.pressure);
        for f in 0..mesh.n_faces() {
            self.flux[f] = phi_hby_a[f] - pressure_flux[f];
        }
        // Continuity (Eq. 16) for the density: gas mass is conserved to round-off.
        let net = fvc::surface_sum(mesh, &self.flux);
        for c in 0..n {
            let content = self.content_old[c] + dt * (mass_source[c] - net[c] / volumes[c]);
            let rho = content / self.porosity[c];
            if !(rho.is_finite() && rho > 0.0) {
                return Err(CoreError::NonFinite {
                    quantity: "gas density from continuity (must stay > 0)".into(),
                    value: rho,
                    location: Location::Cell(c),
                }
                .into());
            }
            self.density[c] = rho;
        }
        self.pressure.correct_boundary(mesh, Some(&self.flux));
        self.pressure_gradient = fvc::grad(mesh, &self.pressure, self.params.pressure_gradient);
        for c in 0..n {
            self.velocity.values[c] =
                hby_a.values[c] - self.pressure_gradient[c] * (r_au[c] * self.porosity[c]);
        }
        self.velocity.correct_boundary(mesh, Some(&self.flux));
        self.velocity.check_finite()?;
        Ok(performance[0].initial_residual)
    }

    /// Transient Rhie–Chow term (OpenFOAM `ddtCorr` for a compressible gas):
    /// `φ* += c_f (ε ρ/A)_f (φ⁰_f − (ε⁰ ρ⁰ u⁰)_f·S_f)/Δt` on internal and cyclic faces, with
    /// `c_f = 1 − min(|φ⁰_f − (ε⁰ρ⁰u⁰)_f·S_f| / |φ⁰_f|, 1)`.
    fn add_ddt_flux_correction(&self, phi: &mut [Real], r_au: &[Real], dt: Real) {
        let mesh = &*self.mesh;
        let n = mesh.n_cells();
        let mut old_momentum = self.velocity.clone();
        for c in 0..n {
            old_momentum.values[c] = self.velocity.old[c] * self.content_old[c];
        }
        old_momentum.correct_boundary(mesh, Some(&self.flux_old));
        let old_flux = fvc::flux(mesh, &old_momentum);
        let coefficient_cells: Vec<Real> = (0..n)
            .map(|c| self.porosity[c] * self.density[c] * r_au[c])
            .collect();
        let coefficient_faces = self.interpolate_cells(&coefficient_cells);
        let mut coupled = vec![false; mesh.n_faces()];
        coupled[..mesh.n_internal_faces()].fill(true);
        for (p, patch) in mesh.patches().iter().enumerate() {
            if mesh.cyclic(p).is_some() {
                coupled[patch.faces()].fill(true);
            }
        }
        for f in 0..mesh.n_faces() {
            if !coupled[f] {
                continue;
            }
            let difference = self.flux_old[f] - old_flux[f];
            let c = 1.0 - (difference.abs() / (self.flux_old[f].abs() + 1e-300)).min(1.0);
            phi[f] += c * coefficient_faces[f] * difference / dt;
        }
    }

    /// The explicit part of `∇·(ε τ)` beyond the Laplacian, volume-integrated per cell:
    /// `Σ_f Γ_f (∇u_f^T − ⅔ (∇·u)_f I)·S_f` with `Γ_f = ε (μ + μ_t)` per face (OpenFOAM's
    /// `fvc::div((rho*nuEff)*dev2(T(grad(U))))`). Face gradients: linear interpolation inside
    /// and across cyclic faces (the far gradient rotated), the owner gradient with its normal
    /// part replaced by the face-normal difference on the other patches.
    fn viscous_transpose(&self, gamma: &[Real]) -> Vec<Vec3> {
        let mesh = &*self.mesh;
        let grad = fvc::grad(mesh, &self.velocity, crate::fvc::GradScheme::GaussLinear);
        let mut out = vec![Vec3::zeros(); mesh.n_cells()];
        // With g_ij = ∂u_j/∂x_i, (∇uᵀ)·S has components Σ_i S_i ∂u_i/∂x_j = (g S)_j.
        let term = |g: &xdem_core::Mat3, s: &Vec3, gamma: Real| -> Vec3 {
            (g * s - s * (2.0 / 3.0 * g.trace())) * gamma
        };
        let (owner, neighbour, weights) = (mesh.owner(), mesh.neighbour(), mesh.weights());
        for f in 0..mesh.n_internal_faces() {
            let (o, nb) = (owner[f], neighbour[f]);
            let g = grad[o] * weights[f] + grad[nb] * (1.0 - weights[f]);
            let t = term(&g, &mesh.face_areas()[f], gamma[f]);
            out[o] += t;
            out[nb] -= t;
        }
        for (p, patch) in mesh.patches().iter().enumerate() {
            if matches!(patch.kind, PatchKind::Empty) {
                continue;
            }
            let coupling = mesh.cyclic(p);
            for (i, f) in patch.faces().enumerate() {
                let o = owner[f];
                let g = match coupling {
                    Some(c) => {
                        let r = &c.rotation;
                        let far = r * grad[c.neighbour_cells[i]] * r.transpose();
                        grad[o] * c.weights[i] + far * (1.0 - c.weights[i])
                    }
                    None => {
                        let normal = mesh.face_areas()[f] / mesh.face_area_magnitudes()[f];
                        let sn = (self.velocity.boundary[p].values[i] - self.velocity.values[o])
                            * mesh.delta_coeffs()[f];
                        let along = grad[o].transpose() * normal;
                        grad[o] + normal * (sn - along).transpose()
                    }
                };
                out[o] += term(&g, &mesh.face_areas()[f], gamma[f]);
            }
        }
        out
    }

    /// Outflow through the non-coupled patches of the flux of an operator (per face), summed.
    fn boundary_sum(&self, face_values: &[Real]) -> Real {
        let mesh = &*self.mesh;
        let mut total = 0.0;
        for (p, patch) in mesh.patches().iter().enumerate() {
            if mesh.cyclic(p).is_some() || matches!(patch.kind, PatchKind::Empty) {
                continue;
            }
            for f in patch.faces() {
                total += face_values[f];
            }
        }
        total
    }

    /// Species transport (Eq. 19) for all but the last species; the last takes 1 − Σ Y_i.
    fn solve_species(
        &mut self,
        dt: Real,
        exchange: &Exchange,
        final_outer: bool,
        ledger: &mut StepLedger,
        residuals: &mut Vec<(String, Real)>,
    ) -> CfdResult<()> {
        let mesh = Arc::clone(&self.mesh);
        let mesh = &*mesh;
        let n = mesh.n_cells();
        let ns = self.mixture.len();
        let volumes = mesh.cell_volumes();
        for i in 0..ns {
            ledger.species_sources[i] = exchange.species_mass_source.get(i).map_or(0.0, |s| {
                dt * (0..n).map(|c| s[c] * volumes[c]).sum::<Real>()
            });
        }
        if ns == 1 {
            let outflow = dt * self.boundary_sum(&self.flux);
            ledger.species_outflow[0] = outflow;
            return Ok(());
        }
        let content: Vec<Real> = (0..n).map(|c| self.porosity[c] * self.density[c]).collect();
        let mut diffusive_outflow_of_solved = 0.0;
        for i in 0..ns - 1 {
            let gamma = if self.params.species_diffusion {
                let schmidt_t = match self.params.turbulence {
                    TurbulenceModel::KEpsilon(tp) => tp.schmidt_turbulent,
                    TurbulenceModel::Laminar => 1.0,
                };
                let cells: Vec<Real> = (0..n)
                    .map(|c| {
                        content[c] * self.diffusivities[i][c]
                            + self.porosity[c] * self.eddy_viscosity(c) / schmidt_t
                    })
                    .collect();
                self.interpolate_cells(&cells)
            } else {
                vec![0.0; mesh.n_faces()]
            };
            let field = &self.mass_fractions[i];
            let convection = fvm::div(mesh, &self.flux, field, self.params.scalar_convection);
            let diffusion =
                fvm::laplacian(mesh, &gamma, field, self.params.non_orthogonal_correction);
            let mut eqn = fvm::ddt_conservative(mesh, &content, &self.content_old, field, dt)
                + convection.clone()
                - diffusion.clone();
            if let Some(source) = exchange.species_mass_source.get(i) {
                eqn = eqn.equals_field(mesh, source);
            }
            // Particles, semi-implicit: −G (Y_i − Y_i⁰).
            if !exchange.species_implicit.is_empty() {
                let start = &self.exchange_mass_fractions[i];
                let explicit: Vec<Real> = (0..n)
                    .map(|c| exchange.species_implicit[c] * start[c])
                    .collect();
                eqn = (eqn + fvm::sp(mesh, &exchange.species_implicit, field))
                    .equals_field(mesh, &explicit);
            }
            if !final_outer {
                eqn.relax(mesh, field, self.params.relaxation_scalars);
            }
            let performance = eqn.solve(
                mesh,
                &mut self.mass_fractions[i],
                &self.params.scalar_solver,
                &mut self.scalar_workspace,
                Some(&self.flux),
            )?;
            residuals.push((
                performance[0].field.clone(),
                performance[0].initial_residual,
            ));
            self.mass_fractions[i].check_finite()?;
            let bounded = bound_at_zero(&mut self.mass_fractions[i].values, &content, volumes);
            if bounded != 0.0 {
                self.mass_fractions[i].correct_boundary(mesh, Some(&self.flux));
            }
            ledger.species_bounding[i] = bounded;
            let field = &self.mass_fractions[i];
            let convective = self.boundary_sum(&convection.flux(mesh, field));
            let diffusive = -self.boundary_sum(&diffusion.flux(mesh, field));
            diffusive_outflow_of_solved += diffusive;
            ledger.species_outflow[i] = dt * (convective + diffusive);
        }
        // The carrier species closes the composition; its diffusive flux is minus the sum of
        // the others' (it absorbs the mixture-averaged model's inconsistency).
        let last = ns - 1;
        let mut overshoot = false;
        for c in 0..n {
            let others: Real = (0..last).map(|i| self.mass_fractions[i].values[c]).sum();
            let unbounded = 1.0 - others;
            if unbounded < 0.0 {
                overshoot = true;
                // The solved species overshoot the unit sum: scaled onto it, no carrier left.
                for i in 0..last {
                    let y = &mut self.mass_fractions[i].values[c];
                    let scaled = *y / others;
                    ledger.species_bounding[i] += content[c] * (scaled - *y) * volumes[c];
                    *y = scaled;
                }
                self.mass_fractions[last].values[c] = 0.0;
            } else {
                self.mass_fractions[last].values[c] = unbounded;
            }
        }
        if overshoot {
            for i in 0..last {
                self.mass_fractions[i].correct_boundary(mesh, Some(&self.flux));
            }
        }
        // What the others gained by their bounding, the carrier (1 − Σ) lost.
        let others_bounding: Real = ledger.species_bounding[..last].iter().sum();
        ledger.species_bounding[last] = -others_bounding;
        self.mass_fractions[last].correct_boundary(mesh, Some(&self.flux));
        let face_values = fvc::interpolate(mesh, &self.mass_fractions[last]);
        let convective: Vec<Real> = (0..mesh.n_faces())
            .map(|f| self.flux[f] * face_values[f])
            .collect();
        ledger.species_outflow[last] =
            dt * (self.boundary_sum(&convective) - diffusive_outflow_of_solved);
        if !exchange.species_implicit.is_empty() {
            for (i, source) in exchange.species_mass_source.iter().enumerate() {
                ledger.species_sources[i] = dt
                    * (0..n)
                        .map(|c| self.realised_species_source(exchange, i, c, source) * volumes[c])
                        .sum::<Real>();
            }
        }
        Ok(())
    }

    /// The source of species `i` the gas took in cell `c` (kg/(m³·s)): `ṁ − G (Y − Y⁰)` with
    /// the semi-implicit exchange, else `ṁ` (`source`: the exchange's `ṁ` of that species).
    fn realised_species_source(
        &self,
        exchange: &Exchange,
        i: usize,
        c: usize,
        source: &[Real],
    ) -> Real {
        match exchange.species_implicit.get(c) {
            Some(g) => {
                source[c]
                    - g * (self.mass_fractions[i].values[c] - self.exchange_mass_fractions[i][c])
            }
            None => source[c],
        }
    }

    /// Enthalpy (Eq. 18) with pressure work, particle heat and the enthalpy of the species
    /// sources.
    fn solve_enthalpy(
        &mut self,
        dt: Real,
        exchange: &Exchange,
        final_outer: bool,
        ledger: &mut StepLedger,
        residuals: &mut Vec<(String, Real)>,
    ) -> CfdResult<()> {
        let mesh = Arc::clone(&self.mesh);
        let mesh = &*mesh;
        let n = mesh.n_cells();
        let volumes = mesh.cell_volumes();
        self.update_enthalpy_boundaries();
        self.enthalpy.correct_boundary(mesh, Some(&self.flux));
        let content: Vec<Real> = (0..n).map(|c| self.porosity[c] * self.density[c]).collect();
        let gamma = if self.params.heat_conduction {
            let prandtl_t = match self.params.turbulence {
                TurbulenceModel::KEpsilon(tp) => tp.prandtl_turbulent,
                TurbulenceModel::Laminar => 1.0,
            };
            let cells: Vec<Real> = (0..n)
                .map(|c| {
                    self.porosity[c]
                        * (self.conductivity[c] / self.heat_capacity[c]
                            + self.eddy_viscosity(c) / prandtl_t)
                })
                .collect();
            self.interpolate_cells(&cells)
        } else {
            vec![0.0; mesh.n_faces()]
        };
        let species = self.mixture.species().to_vec();
        let mut heat = vec![0.0; n];
        let mut species_enthalpy = vec![0.0; n];
        let mut work = vec![0.0; n];
        for c in 0..n {
            if !exchange.heat_source.is_empty() {
                heat[c] = exchange.heat_source[c];
            }
            for (i, source) in exchange.species_mass_source.iter().enumerate() {
                let h = match &self.params.constant_properties {
                    Some(gas) => gas.enthalpy(self.temperature[c]),
                    None => species[i].enthalpy_mass(self.temperature[c]),
                };
                species_enthalpy[c] += self.realised_species_source(exchange, i, c, source) * h;
            }
            if self.params.pressure_work {
                let dp_dt = (self.pressure.values[c] - self.pressure.old[c]) / dt;
                work[c] = self.porosity[c]
                    * (dp_dt + self.velocity.values[c].dot(&self.pressure_gradient[c]));
            }
        }
        let total: Vec<Real> = (0..n)
            .map(|c| heat[c] + species_enthalpy[c] + work[c])
            .collect();
        let integrate = |values: &[Real]| dt * (0..n).map(|c| values[c] * volumes[c]).sum::<Real>();
        ledger.heat_source = integrate(&heat);
        ledger.species_enthalpy = integrate(&species_enthalpy);
        ledger.pressure_work = integrate(&work);
        let field = &self.enthalpy;
        let convection = fvm::div(mesh, &self.flux, field, self.params.scalar_convection);
        let conduction = fvm::laplacian(mesh, &gamma, field, self.params.non_orthogonal_correction);
        let mut eqn = (fvm::ddt_conservative(mesh, &content, &self.content_old, field, dt)
            + convection.clone()
            - conduction.clone())
        .equals_field(mesh, &total);
        // Static bed: q = h_eff (T_s⁰ − T_f), with T_f linearised about the current state,
        // T_f ≈ T* + (h − h*)/c_p, so the exchange is implicit in h.
        let bed_linearisation: Option<(Vec<Real>, Vec<Real>)> = self.bed.as_ref().map(|bed| {
            let implicit: Vec<Real> = (0..n)
                .map(|c| bed.effective_coefficient(c, dt) / self.heat_capacity[c])
                .collect();
            let explicit: Vec<Real> = (0..n)
                .map(|c| {
                    bed.effective_coefficient(c, dt)
                        * (self.bed_temperature_old[c] - self.temperature[c])
                        + implicit[c] * self.enthalpy.values[c]
                })
                .collect();
            (implicit, explicit)
        });
        if let Some((implicit, explicit)) = &bed_linearisation {
            eqn = (eqn + fvm::sp(mesh, implicit, field)).equals_field(mesh, explicit);
        }
        // Particles, semi-implicit: −G (T − T⁰) with T ≈ T* + (h − h*)/c_p, the h part implicit.
        let particle_linearisation: Option<(Vec<Real>, Vec<Real>)> =
            (!exchange.heat_implicit.is_empty()).then(|| {
                let implicit: Vec<Real> = (0..n)
                    .map(|c| exchange.heat_implicit[c] / self.heat_capacity[c])
                    .collect();
                let explicit: Vec<Real> = (0..n)
                    .map(|c| {
                        implicit[c] * self.enthalpy.values[c]
                            - exchange.heat_implicit[c]
                                * (self.temperature[c] - self.exchange_temperature[c])
                    })
                    .collect();
                (implicit, explicit)
            });
        if let Some((implicit, explicit)) = &particle_linearisation {
            eqn = (eqn + fvm::sp(mesh, implicit, field)).equals_field(mesh, explicit);
        }
        if !final_outer {
            eqn.relax(mesh, field, self.params.relaxation_scalars);
        }
        let performance = eqn.solve(
            mesh,
            &mut self.enthalpy,
            &self.params.scalar_solver,
            &mut self.scalar_workspace,
            Some(&self.flux),
        )?;
        residuals.push(("h".into(), performance[0].initial_residual));
        self.enthalpy.check_finite()?;
        if let Some((implicit, explicit)) = &bed_linearisation {
            let bed_heat: Vec<Real> = (0..n)
                .map(|c| explicit[c] - implicit[c] * self.enthalpy.values[c])
                .collect();
            ledger.heat_source += integrate(&bed_heat);
        }
        if let Some((implicit, explicit)) = &particle_linearisation {
            // −G (T − T⁰) at the new h.
            let particle_heat: Vec<Real> = (0..n)
                .map(|c| explicit[c] - implicit[c] * self.enthalpy.values[c])
                .collect();
            ledger.heat_source += integrate(&particle_heat);
            self.step_heat_withheld = particle_heat.iter().map(|q| -q * dt).collect();
        }
        let convective = self.boundary_sum(&convection.flux(mesh, &self.enthalpy));
        let conductive = -self.boundary_sum(&conduction.flux(mesh, &self.enthalpy));
        ledger.enthalpy_outflow = dt * (convective + conductive);
        Ok(())
    }

    /// The balances of the step just taken.
    fn balances(&self, dt: Real, ledger: &StepLedger, exchange: &Exchange) -> ConservationReport {
        let mesh = &*self.mesh;
        let n = mesh.n_cells();
        let volumes = mesh.cell_volumes();
        let content: Vec<Real> = (0..n).map(|c| self.porosity[c] * self.density[c]).collect();
        let sum = |f: &dyn Fn(usize) -> Real| (0..n).map(|c| f(c) * volumes[c]).sum::<Real>();
        let mass_sources: Real = exchange
            .species_mass_source
            .iter()
            .map(|s| dt * sum(&|c| s[c]))
            .sum();
        let mass = Balance {
            before: sum(&|c| self.content_old[c]),
            after: sum(&|c| content[c]),
            outflow: dt * self.boundary_sum(&self.flux),
            sources: mass_sources,
        };
        let species: Vec<Balance> = (0..self.mixture.len())
            .map(|i| {
                let y = &self.mass_fractions[i];
                Balance {
                    before: sum(&|c| self.content_old[c] * y.old[c]),
                    after: sum(&|c| content[c] * y.values[c]),
                    outflow: ledger.species_outflow[i],
                    sources: ledger.species_sources[i],
                }
            })
            .collect();
        let mut elements = Vec::new();
        for element in Element::ALL {
            let fractions: Vec<Real> = self
                .mixture
                .species()
                .iter()
                .map(|s| s.element_mass_fraction(element))
                .collect();
            if fractions.iter().all(|&a| a == 0.0) {
                continue;
            }
            let mut balance = Balance::default();
            for (b, a) in species.iter().zip(&fractions) {
                balance.accumulate(b, *a);
            }
            elements.push((element, balance));
        }
        let energy = EnergyBalance {
            enthalpy: Balance {
                before: sum(&|c| self.content_old[c] * self.enthalpy.old[c]),
                after: sum(&|c| content[c] * self.enthalpy.values[c]),
                outflow: ledger.enthalpy_outflow,
                sources: ledger.heat_source + ledger.species_enthalpy + ledger.pressure_work,
            },
            heat_source: ledger.heat_source,
            species_enthalpy: ledger.species_enthalpy,
            pressure_work: ledger.pressure_work,
        };
        ConservationReport {
            dt,
            mass,
            species,
            elements,
            energy,
            species_bounding: ledger.species_bounding.clone(),
        }
    }

    /// Σ|ρ − p ψ| / Σ ρ: how far the continuity density is from the equation of state at the
    /// end of the step (rhoPimpleFoam's continuity error).
    fn continuity_error(&self) -> Real {
        let n = self.mesh.n_cells();
        let mut difference = 0.0;
        let mut total = 0.0;
        for c in 0..n {
            let eos = self.pressure.values[c] / (self.gas_constant[c] * self.temperature[c]);
            difference += (self.density[c] - eos).abs();
            total += self.density[c];
        }
        difference / total
    }

    /// Largest cell Courant number `0.5 Σ_f |φ_f| Δt / (ε ρ V)`.
    fn max_courant(&self, dt: Real) -> Real {
        let mesh = &*self.mesh;
        let mut outflow = vec![0.0; mesh.n_cells()];
        for f in 0..mesh.n_faces() {
            outflow[mesh.owner()[f]] += self.flux[f].abs();
            if f < mesh.n_internal_faces() {
                outflow[mesh.neighbour()[f]] += self.flux[f].abs();
            }
        }
        (0..mesh.n_cells())
            .map(|c| {
                0.5 * outflow[c] * dt
                    / (self.porosity[c] * self.density[c] * mesh.cell_volumes()[c])
            })
            .fold(0.0, Real::max)
    }

    /// Courant number `0.5 u Σ_f |S_f| Δt / V` if the fastest speed of the current velocity
    /// field (cells and boundary faces) were everywhere.
    fn speed_courant(&self, dt: Real) -> Real {
        let mesh = &*self.mesh;
        let boundary_speed = self
            .velocity
            .boundary
            .iter()
            .flat_map(|b| b.values.iter())
            .map(|u| u.norm())
            .fold(0.0, Real::max);
        let speed = self
            .velocity
            .values
            .iter()
            .map(|u| u.norm())
            .fold(boundary_speed, Real::max);
        let mut area = vec![0.0; mesh.n_cells()];
        for f in 0..mesh.n_faces() {
            area[mesh.owner()[f]] += mesh.face_area_magnitudes()[f];
            if f < mesh.n_internal_faces() {
                area[mesh.neighbour()[f]] += mesh.face_area_magnitudes()[f];
            }
        }
        (0..mesh.n_cells())
            .map(|c| 0.5 * speed * area[c] * dt / mesh.cell_volumes()[c])
            .fold(0.0, Real::max)
    }

    fn validate_exchange(&self, exchange: &Exchange) -> CfdResult<()> {
        let n = self.mesh.n_cells();
        exchange.validate(n)?;
        let ns = self.mixture.len();
        if !exchange.species_mass_source.is_empty() && exchange.species_mass_source.len() != ns {
            return Err(CoreError::LengthMismatch {
                name: "species_mass_source (one vector per species)".into(),
                expected: ns,
                actual: exchange.species_mass_source.len(),
            }
            .into());
        }
        for (c, &q) in exchange.heat_source.iter().enumerate() {
            validate::finite_at("heat_source", q, Location::Cell(c))?;
        }
        for (i, source) in exchange.species_mass_source.iter().enumerate() {
            for (c, &s) in source.iter().enumerate() {
                validate::finite_at(
                    &format!("species_mass_source of {}", self.species_names[i]),
                    s,
                    Location::Cell(c),
                )?;
            }
        }
        for (c, &r) in exchange.gas_volume_fraction_rate.iter().enumerate() {
            validate::finite_at("gas_volume_fraction_rate", r, Location::Cell(c))?;
        }
        Ok(())
    }
}

impl<R: PorousResistance> PorousReactingSolver<R> {
    /// Turbulent kinetic energy k (m²/s²) per cell, with k–ε.
    pub fn turbulent_kinetic_energy(&self) -> Option<&[Real]> {
        self.turbulence.as_ref().map(|t| t.k.values.as_slice())
    }

    /// Dissipation rate ϵ (m²/s³) per cell, with k–ε.
    pub fn dissipation_rate(&self) -> Option<&[Real]> {
        self.turbulence
            .as_ref()
            .map(|t| t.epsilon.values.as_slice())
    }

    /// Eddy viscosity μ_t (Pa·s) of cell `c` (0 when laminar).
    fn eddy_viscosity(&self, c: usize) -> Real {
        self.turbulence.as_ref().map_or(0.0, |t| t.mu_t[c])
    }

    /// Whether patch `p` is a no-slip wall (wall functions apply).
    fn is_wall(&self, p: usize) -> bool {
        matches!(
            self.boundaries[p],
            Some(GasBoundary::Wall { .. } | GasBoundary::MovingWall { .. })
        )
    }

    /// ε (μ + μ_t) per face: interpolated inside; on walls with the wall-function viscosity.
    fn momentum_diffusivity(&self) -> Vec<Real> {
        let mesh = &*self.mesh;
        let n = mesh.n_cells();
        let cells: Vec<Real> = (0..n)
            .map(|c| self.porosity[c] * (self.viscosity[c] + self.eddy_viscosity(c)))
            .collect();
        let mut faces = self.interpolate_cells(&cells);
        if let Some(t) = &self.turbulence {
            for (p, patch) in mesh.patches().iter().enumerate() {
                if !self.is_wall(p) {
                    continue;
                }
                for f in patch.faces() {
                    let o = mesh.owner()[f];
                    faces[f] = self.porosity[o] * (self.viscosity[o] + t.mu_t_wall[f]);
                }
            }
        }
        faces
    }

    /// μ_t = ρ C_μ k²/ϵ per cell and the wall-function μ_t,w per wall face.
    fn update_eddy_viscosity(&mut self) {
        let TurbulenceModel::KEpsilon(tp) = self.params.turbulence else {
            return;
        };
        let mesh = Arc::clone(&self.mesh);
        let y_plus_lam = tp.y_plus_laminar();
        let walls: Vec<bool> = (0..mesh.patches().len()).map(|p| self.is_wall(p)).collect();
        let Some(t) = &mut self.turbulence else {
            return;
        };
        for c in 0..mesh.n_cells() {
            let k = t.k.values[c];
            let e = t.epsilon.values[c];
            t.mu_t[c] = self.density[c] * tp.c_mu * k * k / e;
        }
        for (p, patch) in mesh.patches().iter().enumerate() {
            if !walls[p] {
                continue;
            }
            for f in patch.faces() {
                let o = mesh.owner()[f];
                let y = 1.0 / mesh.delta_coeffs()[f];
                t.mu_t_wall[f] = tp.wall_viscosity(
                    t.k.values[o],
                    y,
                    self.viscosity[o],
                    self.density[o],
                    y_plus_lam,
                );
            }
        }
    }

    /// One pass of the k and ϵ equations, then μ_t.
    fn solve_turbulence(&mut self, dt: Real, residuals: &mut Vec<(String, Real)>) -> CfdResult<()> {
        let TurbulenceModel::KEpsilon(tp) = self.params.turbulence else {
            return Ok(());
        };
        let mesh = Arc::clone(&self.mesh);
        let mesh = &*mesh;
        let n = mesh.n_cells();
        const K_MIN: Real = 1e-15;
        const EPSILON_MIN: Real = 1e-15;
        let grad_u = fvc::grad(mesh, &self.velocity, crate::fvc::GradScheme::GaussLinear);
        let Some(turbulence) = self.turbulence.as_ref() else {
            return Ok(());
        };
        let k_now = turbulence.k.values.clone();
        let epsilon_now = turbulence.epsilon.values.clone();
        let mu_t = turbulence.mu_t.clone();
        let mu_t_wall = turbulence.mu_t_wall.clone();
        let mut production = vec![0.0; n];
        let mut divergence = vec![0.0; n];
        for c in 0..n {
            let g = &grad_u[c];
            let trace = g.trace();
            let two_symm_dot = (g + g.transpose()).component_mul(g).sum();
            production[c] = mu_t[c] * (two_symm_dot - 2.0 / 3.0 * trace * trace);
            divergence[c] = trace;
        }
        // Wall cells: G and ϵ from the log law, averaged over the cell's wall faces.
        let mut wall_faces_of_cell = vec![0usize; n];
        for (p, patch) in mesh.patches().iter().enumerate() {
            if self.is_wall(p) {
                for f in patch.faces() {
                    wall_faces_of_cell[mesh.owner()[f]] += 1;
                }
            }
        }
        let mut wall_production = vec![0.0; n];
        let mut wall_epsilon = vec![0.0; n];
        let c_mu_quarter = tp.c_mu.powf(0.25);
        for (p, patch) in mesh.patches().iter().enumerate() {
            if !self.is_wall(p) {
                continue;
            }
            for (i, f) in patch.faces().enumerate() {
                let o = mesh.owner()[f];
                let weight = 1.0 / wall_faces_of_cell[o] as Real;
                let y = 1.0 / mesh.delta_coeffs()[f];
                let normal = mesh.face_areas()[f] / mesh.face_area_magnitudes()[f];
                let relative = self.velocity.values[o] - self.velocity.boundary[p].values[i];
                let tangential = relative - normal * relative.dot(&normal);
                let shear_rate = tangential.norm() / y;
                let k = k_now[o].max(K_MIN);
                wall_production[o] += weight
                    * (self.viscosity[o] + mu_t_wall[f])
                    * shear_rate
                    * c_mu_quarter
                    * k.sqrt()
                    / (tp.kappa * y);
                wall_epsilon[o] += weight * tp.c_mu.powf(0.75) * k.powf(1.5) / (tp.kappa * y);
            }
        }
        for c in 0..n {
            if wall_faces_of_cell[c] > 0 {
                production[c] = wall_production[c];
            }
        }
        let content: Vec<Real> = (0..n).map(|c| self.porosity[c] * self.density[c]).collect();
        let diffusivity = |sigma: Real| -> Vec<Real> {
            let cells: Vec<Real> = (0..n)
                .map(|c| self.porosity[c] * (self.viscosity[c] + mu_t[c] / sigma))
                .collect();
            self.interpolate_cells(&cells)
        };
        let gamma_epsilon = diffusivity(tp.sigma_epsilon);
        let gamma_k = diffusivity(tp.sigma_k);

        // ϵ equation.
        let mut implicit = vec![0.0; n];
        let mut explicit = vec![0.0; n];
        for c in 0..n {
            let ratio = epsilon_now[c] / k_now[c].max(K_MIN);
            explicit[c] = self.porosity[c] * tp.c1 * production[c] * ratio;
            implicit[c] = self.porosity[c] * tp.c2 * self.density[c] * ratio;
            let compression = 2.0 / 3.0 * tp.c1 * content[c] * divergence[c];
            if compression > 0.0 {
                implicit[c] += compression;
            } else {
                explicit[c] -= compression * epsilon_now[c];
            }
        }
        let turbulence = self.turbulence.as_mut().expect("checked above");
        let scheme = self.params.scalar_convection;
        let corrected = self.params.non_orthogonal_correction;
        let mut eqn =
            (fvm::ddt_conservative(mesh, &content, &self.content_old, &turbulence.epsilon, dt)
                + fvm::div(mesh, &self.flux, &turbulence.epsilon, scheme)
                - fvm::laplacian(mesh, &gamma_epsilon, &turbulence.epsilon, corrected)
                + fvm::sp(mesh, &implicit, &turbulence.epsilon))
            .equals_field(mesh, &explicit);
        // Wall cells: ϵ fixed to its log-law value by a dominant implicit source.
        for c in 0..n {
            if wall_faces_of_cell[c] > 0 {
                let penalty = 1e10 * eqn.diag[c].abs().max(Real::MIN_POSITIVE);
                eqn.diag[c] += penalty;
                eqn.source[c] += penalty * wall_epsilon[c];
            }
        }
        let performance = eqn.solve(
            mesh,
            &mut turbulence.epsilon,
            &self.params.scalar_solver,
            &mut self.scalar_workspace,
            Some(&self.flux),
        )?;
        residuals.push(("epsilon".into(), performance[0].initial_residual));
        for v in &mut turbulence.epsilon.values {
            *v = v.max(EPSILON_MIN);
        }
        turbulence.epsilon.check_finite()?;

        // k equation (ϵ/k from the new ϵ, implicit in k).
        for c in 0..n {
            explicit[c] = self.porosity[c] * production[c];
            implicit[c] = content[c] * turbulence.epsilon.values[c] / k_now[c].max(K_MIN);
            let compression = 2.0 / 3.0 * content[c] * divergence[c];
            if compression > 0.0 {
                implicit[c] += compression;
            } else {
                explicit[c] -= compression * k_now[c];
            }
        }
        let eqn = (fvm::ddt_conservative(mesh, &content, &self.content_old, &turbulence.k, dt)
            + fvm::div(mesh, &self.flux, &turbulence.k, scheme)
            - fvm::laplacian(mesh, &gamma_k, &turbulence.k, corrected)
            + fvm::sp(mesh, &implicit, &turbulence.k))
        .equals_field(mesh, &explicit);
        let performance = eqn.solve(
            mesh,
            &mut turbulence.k,
            &self.params.scalar_solver,
            &mut self.scalar_workspace,
            Some(&self.flux),
        )?;
        residuals.push(("k".into(), performance[0].initial_residual));
        for v in &mut turbulence.k.values {
            *v = v.max(K_MIN);
        }
        turbulence.k.check_finite()?;
        turbulence.k.correct_boundary(mesh, Some(&self.flux));
        turbulence.epsilon.correct_boundary(mesh, Some(&self.flux));
        self.update_eddy_viscosity();
        Ok(())
    }
}

impl<R: PorousResistance> FluidSolver for PorousReactingSolver<R> {
    fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// Advances by `dt` (s): one step, or with [`TimeStepControl::Courant`] as many equal
    /// sub-steps as the Courant limit requires. Honours every [`Exchange`] field.
    fn advance(&mut self, dt: Real, exchange: &Exchange) -> Result<SolveReport, CfdError> {
        validate::positive("dt", dt)?;
        self.validate_exchange(exchange)?;
        self.report = ConservationReport::default();
        let (porosity_end, porosity_start) = self.porosity_for_step(dt, exchange)?;
        // The state the particles saw: the semi-implicit exchange is linearised about it over
        // all sub-steps.
        self.advance_heat_withheld.clear();
        self.step_heat_withheld.clear();
        if exchange.heat_implicit.is_empty() {
            self.exchange_temperature.clear();
        } else {
            self.exchange_temperature.clone_from(&self.temperature);
            self.advance_heat_withheld = vec![0.0; self.mesh.n_cells()];
        }
        self.exchange_mass_fractions.clear();
        if !exchange.species_implicit.is_empty() {
            for y in &self.mass_fractions {
                self.exchange_mass_fractions.push(y.values.clone());
            }
        }
        let mut remaining = dt;
        let mut report = SolveReport::default();
        let mut courant = 0.0 as Real;
        while remaining > 1e-12 * dt {
            let step = match self.params.time_step {
                TimeStepControl::Fixed => remaining,
                TimeStepControl::Courant { max_courant } => {
                    // Courant number of the current flow, and at most 20 % growth over the
                    // last sub-step (the flow may speed up within a step, as OpenFOAM's
                    // adjustTimeStep also assumes); equal sub-steps fill the rest.
                    let at_remaining = match self.last_step {
                        Some(_) => self.max_courant(remaining),
                        // First step: the flow may still be at rest inside; assume the fastest
                        // speed on any face or cell everywhere.
                        None => self
                            .max_courant(remaining)
                            .max(self.speed_courant(remaining)),
                    };
                    let mut limit = if at_remaining > max_courant {
                        remaining * max_courant / at_remaining
                    } else {
                        remaining
                    };
                    if let Some(last) = self.last_step {
                        limit = limit.min(MAX_STEP_GROWTH * last);
                    }
                    let sub_steps = (remaining / limit * (1.0 - 1e-12)).ceil().max(1.0);
                    remaining / sub_steps
                }
            };
            // ε varies linearly over the advance, so sub-steps chain without jumps.
            let fraction_done = (dt - remaining) / dt;
            let fraction_after = (dt - remaining + step) / dt;
            let at = |fraction: Real| -> Vec<Real> {
                porosity_start
                    .iter()
                    .zip(&porosity_end)
                    .map(|(a, b)| a + fraction * (b - a))
                    .collect()
            };
            let last = remaining - step <= 1e-12 * dt;
            let old = at(fraction_done);
            let new = if last {
                porosity_end.clone()
            } else {
                at(fraction_after)
            };
            report = self.step(step, exchange, old, new)?;
            for (total, part) in self
                .advance_heat_withheld
                .iter_mut()
                .zip(&self.step_heat_withheld)
            {
                *total += part;
            }
            self.last_step = Some(step);
            courant = courant.max(report.max_courant);
            remaining -= step;
        }
        report.max_courant = courant;
        report
            .exchange_heat_withheld
            .clone_from(&self.advance_heat_withheld);
        Ok(report)
    }

    fn velocity(&self) -> &[Vec3] {
        &self.velocity.values
    }
    fn pressure(&self) -> &[Real] {
        &self.pressure.values
    }
    fn pressure_gradient(&self) -> &[Vec3] {
        &self.pressure_gradient
    }
    fn temperature(&self) -> &[Real] {
        &self.temperature
    }
    fn density(&self) -> &[Real] {
        &self.density
    }
    fn viscosity(&self) -> &[Real] {
        &self.viscosity
    }
    fn species_names(&self) -> &[String] {
        &self.species_names
    }
    fn mass_fraction(&self, index: usize) -> Option<&[Real]> {
        self.mass_fractions.get(index).map(|f| f.values.as_slice())
    }
    fn gas_volume_fraction(&self) -> Option<&[Real]> {
        Some(&self.porosity)
    }
    fn heat_capacity(&self) -> Option<&[Real]> {
        Some(&self.heat_capacity)
    }
    fn thermal_conductivity(&self) -> Option<&[Real]> {
        Some(&self.conductivity)
    }
}

/// Bounds the mass fractions `values` at zero (as OpenFOAM's `Yi.max(0)`): the linear solver's
/// tolerance and the convection scheme's deferred correction leave values of that order below
/// zero where a species is absent, which the particles would be handed. Returns the mass added,
/// Σ ε ρ (0 − Y) V over the cells below zero (kg; `content` ε ρ per cell, `volumes` m³).
fn bound_at_zero(values: &mut [Real], content: &[Real], volumes: &[Real]) -> Real {
    let mut added = 0.0;
    for ((y, content), volume) in values.iter_mut().zip(content).zip(volumes) {
        if *y < 0.0 {
            added -= content * *y * volume;
            *y = 0.0;
        }
    }
    added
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

fn check_boundary(mixture: &GasMixture, patch: &str, boundary: &GasBoundary) -> CfdResult<()> {
    let location = Location::Patch(patch.to_string());
    if let Some(t) = boundary.fixed_temperature() {
        check_positive_at("temperature", t, location.clone())?;
    }
    if let Some(y) = boundary.fixed_mass_fractions() {
        mixture.check_mass_fractions(y, &location)?;
    }
    match boundary {
        GasBoundary::PressureOutlet { pressure } => {
            check_positive_at("pressure", *pressure, location)?
        }
        GasBoundary::MassFlowInlet { mass_flow, .. }
            if !(mass_flow.is_finite() && *mass_flow >= 0.0) =>
        {
            return Err(invalid_at(
                "mass_flow",
                *mass_flow,
                location,
                "a finite value ≥ 0",
            ));
        }
        GasBoundary::VelocityInlet { velocity, .. } | GasBoundary::MovingWall { velocity, .. } => {
            validate::finite_vec_at("velocity", velocity, location)?
        }
        _ => {}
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
    Ok(())
}
