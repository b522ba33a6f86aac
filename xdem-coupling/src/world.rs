//! The coupled world: DEM, conversion and gas advanced together (the paper's XDEM).
//!
//! [`CoupledWorld`] is generic over the pieces downstream code brings: the DEM contact law `M`,
//! the drag law `D`, the heat-transfer correlation `H` (mass transfer by its Sherwood analogy),
//! the reaction kinetics `K` and the gas solver `F`. All parts are public fields; the world
//! keeps only the coupling's own state (locations, void fraction, fixed contact list, the heat
//! deferred to the next step) and the stages' reusable buffers.
//!
//! ## Building one
//!
//! [`CoupledWorld::builder`] takes the DEM world, the gas and the [`CouplingModels`];
//! [`CoupledWorldBuilder::add_particle`] adds a sphere to the DEM and its conversion state in
//! one call (the state takes the sphere's id and radius, the masses must agree), and
//! [`CoupledWorldBuilder::conversion_from_dem`] makes the states of a DEM world already filled
//! (a settled bed) from the particles' radii. The world's mode is which parts it has
//! ([`CouplingParts`]): [`CoupledWorldBuilder::static_bed`],
//! [`CoupledWorldBuilder::without_conversion`] and [`CoupledWorldBuilder::without_gas`] leave
//! one out. The crate docs show a whole run in a few lines.
//!
//! ## One coupling step (Δt = [`CouplingParams::fluid_dt`])
//!
//! 1. **Gas → particles.** The gas state (u, T, p, ∇p, Y, ρ, μ, ε_f) is sampled at every particle
//!    ([`crate::interpolation`]) and held for the whole step.
//! 2. **DEM sub-steps** (moving DEM, [`Motion::Moving`]): N = Δt / dt_DEM steps (Δt must be a whole multiple of the
//!    DEM's own `params.dt`; the two are set independently). Before each sub-step the drag
//!    F = β (u_f − u_p) is re-evaluated with the particle's current velocity (so the drag stays
//!    stable when the particle response time is shorter than Δt) and, with the pressure-gradient
//!    force −V_p ∇p, written to the DEM's `external_force` (with
//!    [`CouplingParams::drag_coefficient_once_per_step`] β is taken from the start of the step and
//!    only F = β (u_f − u_p) is re-evaluated). β and F are **averaged over the
//!    sub-steps** (arithmetic mean, equal sub-steps): the gas receives exactly the impulse the
//!    particles were given. Static bed ([`Motion::StaticBed`]): particles stay put, the drag is evaluated
//!    once at their (zero or fixed) velocity and handed to the gas.
//! 3. **Relocation** at the new positions (incremental location).
//! 4. **Conversion** (with the conversion part, [`CouplingParts::conversion`]): every particle steps Δt with surroundings from the sampled
//!    gas (T, p, Y, α from `H`, Sherwood from the analogy with the mass-fraction-weighted mean
//!    diffusivity, radiation temperature = gas temperature) and the contact heat of its
//!    neighbours ([`crate::contact_heat`], evaluated from the surface temperatures at the start
//!    of the step on the DEM's neighbour list, or on a fixed list built once in a static
//!    bed). The DEM radius, mass and inertia follow the shrinking particle. Then the **void
//!    fraction** is recomputed (when the particles moved or shrank) and
//!    ∂ε_f/∂t = (ε_f,new − ε_f,old)/Δt, which carries the volume freed by shrinking.
//! 5. **Particles → gas** (with the gas part, [`CouplingParts::gas`]): drag (implicit β and explicit part), heat (convection plus
//!    radiation, Eq. 22), species mass sources (heat and film mass transfer optionally
//!    semi-implicit, [`CouplingParams::semi_implicit_exchange`]) and ε_f, ∂ε_f/∂t go into an
//!    [`xdem_cfd::fluid::Exchange`] ([`crate::exchange`]), and the gas advances Δt. Without it: the
//!    gas is not advanced, there is no drag or buoyancy, and the particles see the fixed
//!    [`CouplingParams::ambient`] without convection (vacuum); heat they radiate leaves to it.
//! 6. **Ledger** ([`crate::ledger::StepLedger`]).
//!
//! The conversion states are kept in the DEM's order: when the DEM re-sorts its particles (at
//! its neighbour-list rebuilds) it publishes the permutation ([`DemWorld::last_reorder`]) and
//! the states, their outputs and the deferred heat take the same one, so DEM index k and
//! conversion index k are the same particle at all times. The stages of the step are in
//! the crate's `stages` module (one function per stage).

use crate::CouplingError;
use crate::contact_heat::PairHeatParams;
use crate::domain::{CouplingDomain, DecomposedCoupling, SerialCoupling, agreed};
use crate::drag::DragLaw;
use crate::heat_transfer::HeatTransferCorrelation;
use crate::interpolation::{GasInterpolator, GasSample, InterpolationMethod, SpeciesMap};
use crate::ledger::StepLedger;
use crate::location::{CellLocator, Located, LocatorParams};
use crate::stages::conversion::ConversionStage;
use crate::stages::{CouplingWorkspace, ParticleGasSource, exchange, motion, sample};
use crate::void_fraction::{VoidFractionField, VoidFractionParams};
use std::collections::{HashMap, HashSet};
use xdem_cfd::fluid::{FluidSolver, SolveReport};
use xdem_cfd::mesh::Mesh;
use xdem_cfd::parallel::CellDecomposition;
use xdem_conversion::{
    ConversionModel, ParticleInit, ParticleOutputs, ParticleStates, ReactionKinetics,
    permute_values,
};
use xdem_core::comm::Communicator;
use xdem_core::{Real, Species, validate};
use xdem_dynamics::boundary::ImageTable;
use xdem_dynamics::{ContactModel, DemWorld, ParticleSet, SphereSpec};

/// The fixed gas the particles see when the gas is off, or the composition used when the gas
/// solver carries no species. The composition is held by species, not by a mixture's index,
/// and resolved against the conversion model's mixture ([`Ambient::resolve`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Ambient {
    /// Temperature, K. Default 293.15 K.
    pub temperature: Real,
    /// Pressure, Pa. Default 101 325 Pa.
    pub pressure: Real,
    /// Mass fraction of every species xdem knows, in the order of [`Species::ALL`] (read
    /// through [`Ambient::mass_fraction`]). Checkpoints before this layout stored the fractions
    /// in the conversion order; for the default species (O₂, N₂, CO, CO₂, the first four of
    /// [`Species::ALL`]) the two agree.
    #[serde(rename = "composition", alias = "mass_fractions")]
    composition: [Real; Species::COUNT],
}

impl Default for Ambient {
    /// Air (O₂ 0.233, N₂ 0.767 by mass) at 293.15 K and 101 325 Pa.
    fn default() -> Self {
        Self::new(
            293.15,
            101_325.0,
            &[(Species::O2, 0.233), (Species::N2, 0.767)],
        )
    }
}

impl Ambient {
    /// Gas at `temperature` (K) and `pressure` (Pa) of the mass fractions `composition` by
    /// species (species not listed: 0; a species listed twice: the last value).
    pub fn new(temperature: Real, pressure: Real, composition: &[(Species, Real)]) -> Self {
        let mut ambient = Self {
            temperature,
            pressure,
            composition: [0.0; Species::COUNT],
        };
        for &(species, y) in composition {
            ambient.composition[species_slot(species)] = y;
        }
        ambient
    }

    /// The mass fraction of `species`.
    pub fn mass_fraction(&self, species: Species) -> Real {
        self.composition[species_slot(species)]
    }

    /// The mass fractions in the order of `mixture` (the rest of the array 0).
    ///
    /// # Errors
    /// [`CouplingError::UnknownAmbientSpecies`] naming a species with a non-zero mass fraction
    /// that `mixture` does not carry.
    pub fn resolve(&self, mixture: &[Species]) -> Result<[Real; Species::COUNT], CouplingError> {
        if let Some(&missing) = Species::ALL
            .iter()
            .find(|&&s| self.mass_fraction(s) != 0.0 && !mixture.contains(&s))
        {
            return Err(CouplingError::UnknownAmbientSpecies {
                species: missing.name().into(),
                mixture: mixture.iter().map(|s| s.name().to_string()).collect(),
            });
        }
        let mut resolved = [0.0; Species::COUNT];
        for (y, &s) in resolved.iter_mut().zip(mixture) {
            *y = self.mass_fraction(s);
        }
        Ok(resolved)
    }

    /// Checks temperature, pressure and composition.
    ///
    /// # Errors
    /// [`CouplingError::Core`] naming the bad field.
    fn validate(&self) -> Result<(), CouplingError> {
        validate::positive("ambient.temperature", self.temperature)?;
        validate::positive("ambient.pressure", self.pressure)?;
        for s in Species::ALL {
            let y = self.mass_fraction(s);
            if !(0.0..=1.0).contains(&y) {
                return Err(xdem_core::CoreError::invalid(
                    format!("ambient mass fraction of {}", s.name()),
                    y,
                    "a value in [0, 1]",
                )
                .into());
            }
        }
        Ok(())
    }
}

/// Position of `species` in [`Species::ALL`].
fn species_slot(species: Species) -> usize {
    Species::ALL
        .iter()
        .position(|&s| s == species)
        .expect("Species::ALL lists every species")
}

/// How the particles of a coupled world move.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Motion {
    /// The DEM takes its sub-steps (Δt / dt_DEM per coupling step) and the contact heat uses
    /// its neighbour list.
    #[default]
    Moving,
    /// A static bed (the paper's first case): the particles stay where they are, the drag is
    /// evaluated once per step at their fixed velocities and the contact heat uses the fixed
    /// contact list built once ([`CoupledWorld::fixed_pairs`]).
    StaticBed,
}

/// Which parts a coupled world has: its mode. Set on the builder
/// ([`CoupledWorldBuilder::static_bed`], [`CoupledWorldBuilder::without_conversion`],
/// [`CoupledWorldBuilder::without_gas`]); saved in the checkpoint so that a restart restores
/// the same mode. `Default`: every part (moving DEM, conversion, gas).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct CouplingParts {
    /// The motion part: the moving DEM or a static bed.
    pub motion: Motion,
    /// The conversion part (heat and mass inside the particles). Without it the particles keep
    /// their conversion state and give no heat or species to the gas.
    pub conversion: bool,
    /// The gas part (the gas solver advanced, the drag law and the heat-transfer correlation
    /// coupling it to the particles). Without it the gas is not advanced, there is no drag and
    /// the particles see the fixed [`CouplingParams::ambient`] without convection.
    pub gas: bool,
}

impl Default for CouplingParts {
    fn default() -> Self {
        Self::ALL
    }
}

impl CouplingParts {
    /// Every part: the moving DEM, the conversion and the gas.
    pub const ALL: Self = Self {
        motion: Motion::Moving,
        conversion: true,
        gas: true,
    };
}

impl std::fmt::Display for CouplingParts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let motion = match self.motion {
            Motion::Moving => "moving DEM",
            Motion::StaticBed => "static bed",
        };
        let on = |present: bool| if present { "with" } else { "without" };
        write!(
            f,
            "{motion}, {} conversion, {} gas",
            on(self.conversion),
            on(self.gas)
        )
    }
}

/// Parameters of the coupled step. All SI.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CouplingParams {
    /// Coupling (gas) time step Δt_CFD, s; a whole multiple of the DEM step. Default 1e-3 s.
    pub fluid_dt: Real,
    /// Apply the pressure-gradient force −V_p ∇p to the particles. Default on.
    pub pressure_gradient_force: bool,
    /// Heat between neighbouring particles (contact, gas lens, radiation). Default on.
    pub contact_heat: bool,
    /// The pair mechanisms (the gas lens is switched off when the gas is off).
    pub pair_heat: PairHeatParams,
    /// Solid conductivity at the contact spot, W/(m K) (`None`: the first solid phase's).
    pub particle_conductivity: Option<Real>,
    /// Neighbour pairs of the fixed contact list (static bed, [`Motion::StaticBed`]): surface
    /// gap below this, m.
    /// Default 1e-3 m.
    pub static_neighbour_gap: Real,
    /// Void-fraction computation.
    pub void_fraction: VoidFractionParams,
    /// Particle location.
    pub locator: LocatorParams,
    /// Gas sampling at the particles.
    pub interpolation: InterpolationMethod,
    /// What the particles see without the gas part ([`CouplingParts::gas`] off).
    pub ambient: Ambient,
    /// Hand the particles' heat and film mass transfer to the gas semi-implicitly (conductances
    /// G = (α + 4 e σ T³) A and M = β ρ A implicit in the gas temperature and mass fractions,
    /// [`crate::exchange`]): stable with coupling steps longer than a small gas cell's
    /// relaxation times. The heat the gas held back as its temperature moved, Σ G (T − T⁰) Δt,
    /// goes back to the particles in the next step (energy is conserved over the steps); the
    /// species differ per step by Σ M (Y_i − Y_i⁰) Δt (zero as the gas settles; the gas mass is
    /// still exchanged exactly). Default off (explicit: exactly conservative, for coupling steps
    /// below those times).
    #[serde(default)]
    pub semi_implicit_exchange: bool,
    /// Evaluate the drag law's coefficient β once per coupling step (at the slip at its start)
    /// and at every DEM sub-step only F = β (u_f − u_p) with the particle's current velocity:
    /// much cheaper when a coupling step holds many DEM sub-steps (stiff particles). β's
    /// dependence on the slip lags by one coupling step, so keep the step well below the
    /// particle response time v_t/g (in the quadratic regime, β ∝ |slip|, steps of that order
    /// make the speed swing from step to step). Default off (the law at every sub-step).
    #[serde(default)]
    pub drag_coefficient_once_per_step: bool,
}

impl Default for CouplingParams {
    fn default() -> Self {
        Self {
            fluid_dt: 1e-3,
            pressure_gradient_force: true,
            contact_heat: true,
            pair_heat: PairHeatParams::default(),
            particle_conductivity: None,
            static_neighbour_gap: 1e-3,
            void_fraction: VoidFractionParams::default(),
            locator: LocatorParams::default(),
            interpolation: InterpolationMethod::CellValue,
            ambient: Ambient::default(),
            semi_implicit_exchange: false,
            drag_coefficient_once_per_step: false,
        }
    }
}

impl CouplingParams {
    /// Checks every field.
    ///
    /// # Errors
    /// [`CouplingError::Core`] naming the bad field.
    pub fn validate(&self) -> Result<(), CouplingError> {
        validate::positive("fluid_dt", self.fluid_dt)?;
        validate::non_negative("static_neighbour_gap", self.static_neighbour_gap)?;
        validate::positive("cells_per_bucket", self.locator.cells_per_bucket)?;
        validate::non_negative("boundary_tolerance", self.locator.boundary_tolerance)?;
        self.ambient.validate()?;
        if let Some(k) = self.particle_conductivity {
            validate::positive("particle_conductivity", k)?;
        }
        self.void_fraction.validate()
    }
}

/// What one [`CoupledWorld::step`] did.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CouplingReport {
    /// DEM sub-steps taken.
    pub dem_substeps: usize,
    /// The gas solver's report (None when the gas is off).
    pub fluid: Option<SolveReport>,
    /// Cells where the ε_f clamp bit: (cell, unclamped ε_f).
    pub clamped_cells: Vec<(usize, Real)>,
    /// Particle volume freed by shrinking in this step, m³ (it reaches the gas through ε_f and
    /// ∂ε_f/∂t).
    pub solid_volume_freed: Real,
    /// The conservation ledger.
    pub ledger: StepLedger,
}

/// A neighbour pair of the fixed (static-bed) contact list, by persistent ids.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FixedPair {
    /// First particle id.
    pub first: u64,
    /// Second particle id.
    pub second: u64,
    /// Image code of the second particle (periodic boundaries).
    pub image: u16,
}

/// The models of a coupled world besides the DEM and the gas: the particles' conversion, the
/// drag law and the heat-transfer correlation (mass transfer by its Sherwood analogy).
pub struct CouplingModels<D, H, K: ReactionKinetics> {
    /// The conversion model.
    pub conversion: ConversionModel<K>,
    /// Drag law.
    pub drag: D,
    /// Heat-transfer correlation (and, by analogy, mass transfer).
    pub heat_transfer: H,
}

/// DEM, conversion and gas coupled (see the module docs). Built with [`CoupledWorld::builder`]
/// (on one whole mesh, [`SerialCoupling`]) or [`CoupledWorldBuilder::build_decomposed`] (one
/// rank of a decomposed run, [`DecomposedCoupling`]).
pub struct CoupledWorld<M, D, H, K, F, P = SerialCoupling>
where
    M: ContactModel,
    D: DragLaw,
    H: HeatTransferCorrelation,
    K: ReactionKinetics,
    F: FluidSolver,
    P: CouplingDomain,
{
    /// The DEM.
    pub dem: DemWorld<M>,
    /// The conversion model.
    pub conversion: ConversionModel<K>,
    /// The conversion state of the particles, in the DEM's order (index k is DEM particle k;
    /// the step re-sorts them with the DEM, [`DemWorld::last_reorder`]).
    pub conversion_states: ParticleStates,
    /// The gas.
    pub fluid: F,
    /// Drag law.
    pub drag: D,
    /// Heat-transfer correlation (and, by analogy, mass transfer).
    pub heat_transfer: H,
    /// Coupling parameters.
    pub params: CouplingParams,
    /// Fixed contact list of the static bed (built at construction with
    /// [`Motion::StaticBed`]).
    pub fixed_pairs: Vec<FixedPair>,
    /// Last conversion outputs, in the order of `conversion_states`.
    pub conversion_outputs: Vec<ParticleOutputs>,
    /// Simulated time, s.
    pub time: Real,
    locator: CellLocator,
    interpolator: GasInterpolator,
    species: Option<SpeciesMap>,
    /// Locations in DEM order.
    located: Vec<Located>,
    void_fraction: VoidFractionField,
    images: ImageTable,
    /// `fixed_pairs` as DEM indices, and the (count, layout version) of the particle set and
    /// the length of `fixed_pairs` they were resolved for.
    fixed_pair_index: Vec<(usize, usize, u16)>,
    fixed_pairs_for: Option<(usize, u64, usize)>,
    /// Semi-implicit exchange: heat the gas did not take of what each particle gave last step
    /// (J, in the order of `deferred_ids`; negative: took more; empty: none), handed back to
    /// the particle in the next step.
    deferred_heat: Vec<Real>,
    /// The particle ids `deferred_heat` is ordered by (the DEM's order when it was written).
    deferred_ids: Vec<u64>,
    /// The ambient composition in the conversion mixture's order.
    ambient_mass_fractions: [Real; Species::COUNT],
    /// The stages' buffers, kept between steps.
    workspace: CouplingWorkspace,
    /// Which parts the world has (its mode), fixed when it is built.
    parts: CouplingParts,
    /// Where the coupling runs: one whole mesh or one rank's sub-domain.
    domain: P,
}

/// One rank's part of a coupled world on a decomposed gas
/// ([`CoupledWorldBuilder::build_decomposed`]), over the communicator `C`.
pub type DecomposedWorld<'c, M, D, H, K, F, C> =
    CoupledWorld<M, D, H, K, F, DecomposedCoupling<'c, C>>;

/// Builds a [`CoupledWorld`] so that every DEM particle and its conversion state are the same
/// particle: same id, same radius, same mass (see [`CoupledWorld::builder`]).
pub struct CoupledWorldBuilder<M, D, H, K, F>
where
    M: ContactModel,
    D: DragLaw,
    H: HeatTransferCorrelation,
    K: ReactionKinetics,
    F: FluidSolver,
{
    dem: DemWorld<M>,
    fluid: F,
    models: CouplingModels<D, H, K>,
    states: ParticleStates,
    params: CouplingParams,
    parts: CouplingParts,
}

/// The initial conversion state of one particle without its id and radius, which come from
/// the DEM sphere (see [`CoupledWorldBuilder::add_particle`]). All SI.
#[derive(Debug, Clone, PartialEq)]
pub struct InitialConversion {
    /// Temperature, K.
    pub temperature: Real,
    /// Pore-gas pressure, Pa.
    pub pressure: Real,
    /// Porosity ε, in (0, 1).
    pub porosity: Real,
    /// Partial density of every solid phase, kg per m³ of particle, in phase order (their sum
    /// is the particle's apparent density, which the DEM sphere must have).
    pub solid_density: Vec<Real>,
    /// Mass fractions of the pore gas, in species order.
    pub gas_mass_fractions: Vec<Real>,
    /// Specific inner surface S₀, m² per m³ of particle (Eq. 9).
    pub inner_surface: Real,
}

impl InitialConversion {
    /// The conversion model's [`ParticleInit`] for particle `id` of radius `radius` (m).
    pub fn for_particle(&self, id: u64, radius: Real) -> ParticleInit {
        ParticleInit {
            id,
            radius,
            temperature: self.temperature,
            pressure: self.pressure,
            porosity: self.porosity,
            solid_density: self.solid_density.clone(),
            gas_mass_fractions: self.gas_mass_fractions.clone(),
            inner_surface: self.inner_surface,
        }
    }
}

/// Relative tolerance of the radius and mass agreement between a DEM particle and its
/// conversion state (round-off of the two ways of forming ρ V).
const AGREEMENT_TOLERANCE: Real = 1e-9;

impl<M, D, H, K, F> CoupledWorldBuilder<M, D, H, K, F>
where
    M: ContactModel,
    D: DragLaw,
    H: HeatTransferCorrelation,
    K: ReactionKinetics,
    F: FluidSolver,
{
    /// Adds one sphere to the DEM and its conversion state in one call: the state takes the
    /// sphere's id and radius, and the sphere's density must be the state's apparent solid
    /// density Σ ρ_j (so the two masses are one). Returns the particle's id.
    ///
    /// # Errors
    /// - [`CouplingError::ParticleDisagreement`] naming the particle if the masses differ
    ///   beyond round-off;
    /// - [`CouplingError::ParticleMismatch`] if the DEM holds particles without a conversion
    ///   state (call [`CoupledWorldBuilder::conversion_from_dem`] first);
    /// - the DEM's errors (bad sphere, overlap) and the conversion's (bad initial state).
    ///   Nothing is added then.
    pub fn add_particle(
        &mut self,
        sphere: SphereSpec,
        conversion: &InitialConversion,
    ) -> Result<u64, CouplingError> {
        let particles = &mut self.dem.particles;
        if self.states.len() != particles.len() {
            return Err(CouplingError::ParticleMismatch {
                reason: format!(
                    "{} DEM particles but {} conversion states: make the states of the DEM's \
                     particles first",
                    particles.len(),
                    self.states.len()
                ),
            });
        }
        let id = particles.next_id();
        let init = conversion.for_particle(id, sphere.radius);
        let model = &self.models.conversion;
        let index = model.add_particle(&mut self.states, &init)?;
        let dem_mass = sphere.density * 4.0 / 3.0 * std::f64::consts::PI * sphere.radius.powi(3);
        let checked = check_agreement(
            id,
            "mass",
            dem_mass,
            model.snapshot(&self.states, index).mass,
        )
        .and_then(|()| {
            self.dem
                .particles
                .add_sphere(sphere)
                .map_err(CouplingError::from)
        });
        match checked {
            Ok(added) => Ok(added),
            Err(e) => {
                self.states.swap_remove(index);
                Err(e)
            }
        }
    }

    /// Makes the conversion state of every DEM particle that has none yet (a DEM world already
    /// filled, e.g. a settled bed) from its id and radius, with the rest of the initial state
    /// from `initial(k, particles)` for DEM particle k.
    ///
    /// # Errors
    /// [`CouplingError::ParticleDisagreement`] naming the first particle whose DEM mass differs
    /// from its conversion state's beyond round-off; the conversion's errors for a bad initial
    /// state (the builder is consumed then).
    pub fn conversion_from_dem(
        mut self,
        mut initial: impl FnMut(usize, &ParticleSet) -> InitialConversion,
    ) -> Result<Self, CouplingError> {
        let particles = &self.dem.particles;
        let model = &self.models.conversion;
        for k in self.states.len()..particles.len() {
            let (id, radius) = (particles.ids()[k], particles.radii()[k]);
            let index = model.add_particle(
                &mut self.states,
                &initial(k, particles).for_particle(id, radius),
            )?;
            check_agreement(
                id,
                "mass",
                particles.masses()[k],
                model.snapshot(&self.states, index).mass,
            )?;
        }
        Ok(self)
    }

    /// Takes conversion states made elsewhere (one per DEM particle, matched by id and put in
    /// the DEM's order). Their radii must be the DEM's; their masses are not checked here (a
    /// DEM density may stand for another apparent density than the solids'; the one-call paths
    /// [`CoupledWorldBuilder::add_particle`] and [`CoupledWorldBuilder::conversion_from_dem`]
    /// check it). Without the conversion part ([`CoupledWorldBuilder::without_conversion`],
    /// called before this) the states are not used and not checked.
    ///
    /// # Errors
    /// [`CouplingError::ParticleMismatch`] if the ids are not the DEM's;
    /// [`CouplingError::ParticleDisagreement`] naming the first particle whose radius differs
    /// from the DEM's beyond round-off.
    pub fn with_conversion_states(mut self, states: ParticleStates) -> Result<Self, CouplingError> {
        let mut states = states;
        if !self.parts.conversion {
            self.states = states;
            return Ok(self);
        }
        let particles = &self.dem.particles;
        align_states(particles.ids(), &mut states, None)?;
        for k in 0..particles.len() {
            check_agreement(
                particles.ids()[k],
                "radius",
                particles.radii()[k],
                states.radius[k],
            )?;
        }
        self.states = states;
        Ok(self)
    }

    /// A static bed: the particles do not move (no DEM sub-steps) and the contact heat uses a
    /// fixed contact list built once ([`Motion::StaticBed`]).
    pub fn static_bed(mut self) -> Self {
        self.parts.motion = Motion::StaticBed;
        self
    }

    /// Without the conversion part: the particles keep their conversion state (call before
    /// [`CoupledWorldBuilder::with_conversion_states`], whose states are then not checked).
    pub fn without_conversion(mut self) -> Self {
        self.parts.conversion = false;
        self
    }

    /// Without the gas part: the gas solver is not advanced (its mesh still locates the
    /// particles), there is no drag, and the particles see the fixed
    /// [`CouplingParams::ambient`] without convection.
    pub fn without_gas(mut self) -> Self {
        self.parts.gas = false;
        self
    }

    /// Sets every part at once (e.g. the mode read from a checkpoint).
    pub fn with_parts(mut self, parts: CouplingParts) -> Self {
        self.parts = parts;
        self
    }

    /// The parts the world will have.
    pub fn parts(&self) -> CouplingParts {
        self.parts
    }

    /// The DEM world as filled so far.
    pub fn dem(&self) -> &DemWorld<M> {
        &self.dem
    }

    /// The conversion states made so far (in the DEM's order).
    pub fn conversion_states(&self) -> &ParticleStates {
        &self.states
    }

    /// Bundles the parts, locates every particle and computes the initial void fraction.
    ///
    /// # Errors
    /// - [`CouplingError::ParticleMismatch`] if the world has the conversion part and a DEM
    ///   particle has no conversion state;
    /// - [`CouplingError::ParticleOutsideMesh`] naming a particle outside the gas mesh;
    /// - [`CouplingError::SpeciesMismatch`] if the gas and the conversion carry different
    ///   species;
    /// - [`CouplingError::CellTooSmall`] from the void fraction; bad parameters;
    /// - [`CouplingError::NonSphericalParticle`] naming a non-spherical DEM body.
    pub fn build(self) -> Result<CoupledWorld<M, D, H, K, F>, CouplingError> {
        CoupledWorld::assemble(
            self.dem,
            self.fluid,
            self.models,
            self.states,
            self.params,
            self.parts,
            SerialCoupling,
        )
    }

    /// Builds this rank's part of a coupled world whose gas is decomposed (issue #20): every
    /// rank passes the same whole world (the DEM with every particle and their conversion
    /// states, as every rank of an MPI run that read the same input) and, as `fluid`, the gas
    /// solver of its own sub-domain of `global` decomposed by `decomposition` (e.g.
    /// `PorousReactingSolver::decomposed` on `LocalMesh::new(global, decomposition, rank)`).
    /// The rank keeps the particles whose centre lies in its cells (co-located partitions);
    /// the parts of a particle in another rank's cells reach that rank
    /// ([`DecomposedCoupling`]). Collective: every rank calls it.
    ///
    /// A decomposed world is, for now, a static bed ([`CoupledWorldBuilder::static_bed`])
    /// with the cell-value gas sampling. Its contact list is made from the whole bed; a pair
    /// across the cut is evaluated by the rank owning its first particle, from the radius and
    /// surface temperature the other rank sends, and its heat sent back. Its reports and
    /// ledger are the whole run's on every rank; its particles, conversion states and void
    /// fraction are this rank's.
    ///
    /// # Errors
    /// On every rank: [`CouplingError::NotDecomposed`] naming a part that does not run
    /// decomposed yet; [`CouplingError::Decomposition`] if the decomposition is not of
    /// `global` and `comm`, or `fluid` is not this rank's sub-domain; the errors of
    /// [`CoupledWorldBuilder::build`] (as [`CouplingError::Comm`] on the ranks where they did
    /// not arise).
    pub fn build_decomposed<'c, C: Communicator + ?Sized>(
        self,
        global: &Mesh,
        decomposition: &CellDecomposition,
        comm: &'c C,
    ) -> Result<DecomposedWorld<'c, M, D, H, K, F, C>, CouplingError> {
        let Self {
            mut dem,
            fluid,
            models,
            mut states,
            params,
            parts,
        } = self;
        let mut domain = DecomposedCoupling::new(global, decomposition, comm, params.locator)?;
        let rank = comm.rank();
        // Every rank finds the same owners: each sees the whole world.
        let keep = (|| {
            let local = domain.local().mesh();
            if fluid.mesh().cell_centres() != local.cell_centres() {
                return Err(CouplingError::Decomposition {
                    reason: format!(
                        "the gas solver of rank {rank} has {} cells, not the {} of its \
                         sub-domain (build it on LocalMesh::new(global, decomposition, {rank}))",
                        fluid.mesh().n_cells(),
                        local.n_cells()
                    ),
                });
            }
            let located = domain.locate_globally(dem.particles.positions(), dem.particles.ids())?;
            let owners: Vec<usize> = located
                .iter()
                .map(|l| domain.owner(l.cell).unwrap_or(usize::MAX))
                .collect();
            // A static bed's contact list, from the whole bed: the pairs across the cut too.
            let pairs = if parts.motion == Motion::StaticBed {
                let images = ImageTable::new(dem.params.boundaries)?;
                let has_images = dem.params.boundaries.has_images();
                Some(fixed_pairs_of(
                    &dem.particles,
                    &images,
                    has_images,
                    params.static_neighbour_gap,
                ))
            } else {
                None
            };
            Ok((owners, pairs))
        })();
        let (owners, pairs) = agreed(&domain, keep)?;
        if let Some(pairs) = pairs {
            let p = &dem.particles;
            let owner_of = p
                .ids()
                .iter()
                .copied()
                .zip(owners.iter().copied())
                .collect();
            let position_of = p.ids().iter().copied().zip(p.positions().iter().copied());
            domain.set_contact_list(pairs, &owner_of, &position_of.collect());
        }
        let keep: Vec<bool> = owners.iter().map(|&r| r == rank).collect();
        // The other ranks' states go by id (`assemble` puts the rest in the DEM's order and
        // checks that every particle has one).
        let kept: HashSet<u64> = (0..keep.len())
            .filter(|&k| keep[k])
            .map(|k| dem.particles.ids()[k])
            .collect();
        for k in (0..states.len()).rev() {
            if !kept.contains(&states.id[k]) {
                states.swap_remove(k);
            }
        }
        dem.retain_particles(&keep)?;
        CoupledWorld::assemble(dem, fluid, models, states, params, parts, domain)
    }
}

/// `dem` and `conversion` agree within [`AGREEMENT_TOLERANCE`] (relative).
fn check_agreement(
    particle: u64,
    quantity: &'static str,
    dem: Real,
    conversion: Real,
) -> Result<(), CouplingError> {
    if (dem - conversion).abs() <= AGREEMENT_TOLERANCE * dem.abs().max(conversion.abs()) {
        Ok(())
    } else {
        Err(CouplingError::ParticleDisagreement {
            particle,
            quantity,
            dem,
            conversion,
        })
    }
}

/// Puts `states` (and `outputs`, if as long) in the order of `dem_ids` by id: a no-op when they
/// already are (the steady case, a slice comparison); otherwise one id map (the sets were
/// edited by hand, or read from an older checkpoint).
///
/// # Errors
/// [`CouplingError::ParticleMismatch`] if the counts differ or a DEM particle has no state.
fn align_states(
    dem_ids: &[u64],
    states: &mut ParticleStates,
    outputs: Option<&mut Vec<ParticleOutputs>>,
) -> Result<(), CouplingError> {
    if states.id == dem_ids {
        return Ok(());
    }
    if states.len() != dem_ids.len() {
        return Err(CouplingError::ParticleMismatch {
            reason: format!(
                "{} DEM particles but {} conversion states",
                dem_ids.len(),
                states.len()
            ),
        });
    }
    let index: HashMap<u64, usize> = states
        .id
        .iter()
        .enumerate()
        .map(|(k, &id)| (id, k))
        .collect();
    let order = dem_ids
        .iter()
        .map(|id| {
            index
                .get(id)
                .copied()
                .ok_or_else(|| CouplingError::ParticleMismatch {
                    reason: format!("DEM particle {id} has no conversion state"),
                })
        })
        .collect::<Result<Vec<usize>, _>>()?;
    states.permute(&order)?;
    if let Some(outputs) = outputs
        && outputs.len() == order.len()
    {
        permute_values(outputs, &order)?;
    }
    Ok(())
}

impl<M, D, H, K, F> CoupledWorld<M, D, H, K, F>
where
    M: ContactModel,
    D: DragLaw,
    H: HeatTransferCorrelation,
    K: ReactionKinetics,
    F: FluidSolver,
{
    /// Starts a coupled world from the DEM world (empty or already filled), the gas and the
    /// models; add particles with [`CoupledWorldBuilder::add_particle`] or make the states of
    /// the DEM's particles with [`CoupledWorldBuilder::conversion_from_dem`], then
    /// [`CoupledWorldBuilder::build`].
    pub fn builder(
        dem: DemWorld<M>,
        fluid: F,
        models: CouplingModels<D, H, K>,
        params: CouplingParams,
    ) -> CoupledWorldBuilder<M, D, H, K, F> {
        let states = models.conversion.new_states();
        CoupledWorldBuilder {
            dem,
            fluid,
            models,
            states,
            params,
            parts: CouplingParts::ALL,
        }
    }
}

impl<M, D, H, K, F, P> CoupledWorld<M, D, H, K, F, P>
where
    M: ContactModel,
    D: DragLaw,
    H: HeatTransferCorrelation,
    K: ReactionKinetics,
    F: FluidSolver,
    P: CouplingDomain,
{
    /// Bundles the parts (see [`CoupledWorldBuilder::build`]); `conversion_states` are matched
    /// to the DEM by id and put in its order.
    pub(crate) fn assemble(
        dem: DemWorld<M>,
        fluid: F,
        models: CouplingModels<D, H, K>,
        conversion_states: ParticleStates,
        params: CouplingParams,
        parts: CouplingParts,
        domain: P,
    ) -> Result<Self, CouplingError> {
        let CouplingModels {
            conversion,
            drag,
            heat_transfer,
        } = models;
        let mut conversion_states = conversion_states;
        // Checks of this rank's parts, agreed before the first collective.
        let checked = (|| {
            params.validate()?;
            domain.supports(parts, &params)?;
            check_spherical(&dem.particles)?;
            let species =
                SpeciesMap::new(fluid.state().species_names, conversion.mixture().species())?;
            let ambient = params.ambient.resolve(conversion.mixture().species())?;
            if parts.conversion {
                align_states(dem.particles.ids(), &mut conversion_states, None)?;
            }
            let locator = CellLocator::new(fluid.mesh(), params.locator)?;
            let images = ImageTable::new(dem.params.boundaries)?;
            Ok((species, ambient, locator, images))
        })();
        let (species, ambient_mass_fractions, locator, images) = agreed(&domain, checked)?;
        let interpolator = GasInterpolator::new(fluid.mesh(), params.interpolation);
        let conversion_outputs = (0..conversion_states.len())
            .map(|p| conversion.snapshot(&conversion_states, p))
            .collect();
        let mut world = Self {
            dem,
            conversion,
            conversion_states,
            fluid,
            drag,
            heat_transfer,
            params,
            fixed_pairs: Vec::new(),
            conversion_outputs,
            time: 0.0,
            locator,
            interpolator,
            species,
            located: Vec::new(),
            void_fraction: VoidFractionField::default(),
            images,
            fixed_pair_index: Vec::new(),
            fixed_pairs_for: None,
            deferred_heat: Vec::new(),
            deferred_ids: Vec::new(),
            ambient_mass_fractions,
            workspace: CouplingWorkspace::default(),
            parts,
            domain,
        };
        let located = world.relocate(false);
        world.domain.agree(located)?;
        world.void_fraction = world.compute_void_fraction()?;
        world
            .interpolator
            .update(&world.fluid, world.species.as_ref());
        if world.parts.motion == Motion::StaticBed {
            world.fixed_pairs = match world.domain.take_fixed_pairs() {
                Some(pairs) => pairs,
                None => world.build_fixed_pairs(),
            };
        }
        Ok(world)
    }

    /// Which parts the world has (its mode, fixed when it was built).
    pub fn parts(&self) -> CouplingParts {
        self.parts
    }

    /// Where the coupling runs: [`SerialCoupling`], or this rank's [`DecomposedCoupling`]
    /// (its sub-domain, the map of its cells to the whole mesh's).
    pub fn domain(&self) -> &P {
        &self.domain
    }

    /// The current void-fraction field (cells of the gas mesh; particle weights in DEM order).
    pub fn void_fraction(&self) -> &VoidFractionField {
        &self.void_fraction
    }

    /// Where each DEM particle is (DEM order).
    pub fn locations(&self) -> &[Located] {
        &self.located
    }

    /// Puts back saved locations and void fraction (checkpoint restart).
    pub(crate) fn restore_coupling_state(
        &mut self,
        fixed_pairs: Vec<FixedPair>,
        located: Vec<Located>,
        void_fraction: VoidFractionField,
        deferred_heat: Vec<(u64, Real)>,
    ) {
        self.fixed_pairs = fixed_pairs;
        self.fixed_pairs_for = None;
        self.located = located;
        self.void_fraction = void_fraction;
        (self.deferred_ids, self.deferred_heat) = deferred_heat.into_iter().unzip();
    }

    /// The heat handed back to the particles in the next step (J per particle id, sorted by id;
    /// semi-implicit exchange only, see [`CouplingParams::semi_implicit_exchange`]).
    pub fn deferred_heat(&self) -> Vec<(u64, Real)> {
        let mut deferred: Vec<(u64, Real)> = self
            .deferred_ids
            .iter()
            .copied()
            .zip(self.deferred_heat.iter().copied())
            .collect();
        deferred.sort_unstable_by_key(|&(id, _)| id);
        deferred
    }

    /// The species map between conversion and gas (None: the gas has no species).
    pub fn species_map(&self) -> Option<&SpeciesMap> {
        self.species.as_ref()
    }

    /// Number of DEM sub-steps per coupling step.
    ///
    /// # Errors
    /// [`CouplingError::Core`] if Δt is not a whole multiple of the DEM step.
    pub fn dem_substeps(&self) -> Result<usize, CouplingError> {
        let ratio = self.params.fluid_dt / self.dem.params.dt;
        let n = ratio.round();
        if n < 1.0 || (ratio - n).abs() > 1e-9 * n {
            return Err(xdem_core::CoreError::invalid(
                "fluid_dt",
                self.params.fluid_dt,
                format!(
                    "a whole multiple of the DEM time step {} s",
                    self.dem.params.dt
                ),
            )
            .into());
        }
        Ok(n as usize)
    }

    /// The gas state at every DEM particle (DEM order).
    pub fn gas_at_particles(&self) -> Vec<GasSample> {
        let mut samples = Vec::new();
        sample::sample_gas(
            &self.fluid,
            &self.interpolator,
            &self.located,
            &self.void_fraction.gas_volume_fraction,
            self.species.as_ref(),
            &self.ambient_mass_fractions,
            &mut samples,
        );
        samples
    }

    /// One coupling step: the stages in order (see the module docs).
    ///
    /// # Errors
    /// Any error of the parts (wrapped), a particle leaving the mesh, a DEM particle without
    /// its conversion state, or a non-finite value.
    pub fn step(&mut self) -> Result<CouplingReport, CouplingError> {
        let dt = self.params.fluid_dt;
        let mut report = CouplingReport::default();
        let mut ledger = StepLedger::default();
        self.prepare_particles()?;
        let moving = self.parts.motion == Motion::Moving;
        let substeps = if moving { self.dem_substeps()? } else { 1 };
        // The parameters are public: what the domain cannot do is checked per step.
        let supported = self.domain.supports(self.parts, &self.params);
        self.domain.agree(supported)?;

        // 1. Gas at the particles (start-of-step order, held for the whole step).
        sample::sample_gas(
            &self.fluid,
            &self.interpolator,
            &self.located,
            &self.void_fraction.gas_volume_fraction,
            self.species.as_ref(),
            &self.ambient_mass_fractions,
            &mut self.workspace.samples,
        );

        // 2. DEM sub-steps; the conversion states follow the DEM's re-sorts.
        let moved = motion::dem_substeps(
            &mut self.dem,
            self.parts.motion,
            self.parts.gas.then_some(&self.drag),
            &self.params,
            substeps,
            &mut self.workspace,
        );
        self.domain.agree(moved)?;
        self.follow_reorder()?;
        report.dem_substeps = if moving { substeps } else { 0 };
        let sub_dt = dt * (1.0 / substeps as Real);
        ledger.impulse_on_particles =
            motion::impulse_on_particles(&self.workspace, &self.located, sub_dt);

        // 3. Relocate (ε_f is recomputed after the conversion step, so it also sees shrinking).
        let ws = &mut self.workspace;
        ws.old_fraction.clear();
        ws.old_fraction
            .extend_from_slice(&self.void_fraction.gas_volume_fraction);
        if moving {
            let located = self.relocate(true);
            self.domain.agree(located)?;
        }

        // 4. Conversion.
        let n = self.dem.particles.len();
        self.workspace.gas_sources.clear();
        self.workspace
            .gas_sources
            .resize(n, ParticleGasSource::default());
        let mut shrunk = false;
        if self.parts.conversion && self.domain.any(!self.conversion_states.is_empty())? {
            self.contact_pairs();
            let deferred = std::mem::take(&mut self.deferred_heat);
            let stage = ConversionStage {
                model: &self.conversion,
                heat_transfer: self.parts.gas.then_some(&self.heat_transfer),
                params: &self.params,
                ambient_mass_fractions: &self.ambient_mass_fractions,
                images: &self.images,
            };
            if self.params.contact_heat {
                let ws = &mut self.workspace;
                let states = &self.conversion_states;
                let p = &self.dem.particles;
                self.domain
                    .exchange_partners(p.ids(), p.radii(), &states.surface_temperature)?;
                let heat =
                    stage.contact_heat(p, &states.surface_temperature, self.domain.partners(), ws);
                agreed(&self.domain, heat)?;
                self.domain.settle_pair_heat(
                    &ws.pairs,
                    &ws.pair_flows,
                    p.ids(),
                    &mut ws.contact,
                )?;
            }
            let freed = stage.convert_particles(
                &mut self.dem.particles,
                &mut self.conversion_states,
                &mut self.conversion_outputs,
                &deferred,
                &mut self.workspace,
                &mut ledger,
            );
            let freed = agreed(&self.domain, freed)?;
            shrunk = freed != 0.0;
            report.solid_volume_freed = freed;
        }
        // On ranks: the void fraction is recomputed together when any rank's particles shrank.
        if moving || self.domain.any(shrunk)? {
            self.void_fraction = self.compute_void_fraction()?;
        }

        // 5. Particles → gas.
        if self.parts.gas {
            let fluid_report = exchange::exchange_with_gas(
                &mut self.fluid,
                &mut self.domain,
                &self.conversion,
                &self.void_fraction,
                &self.located,
                self.species.as_ref(),
                dt,
                substeps,
                &mut self.workspace,
                &mut ledger,
                &mut self.deferred_heat,
            )?;
            self.deferred_ids.clear();
            self.deferred_ids
                .extend_from_slice(self.dem.particles.ids());
            report.fluid = Some(fluid_report);
            self.interpolator.update(&self.fluid, self.species.as_ref());
        }

        // 6. Close the ledger (on ranks: the sums of all ranks).
        self.time += dt;
        ledger.time = self.time;
        report.clamped_cells = self.void_fraction.clamped.clone();
        report.ledger = self.domain.sum_ledger(ledger)?;
        Ok(report)
    }

    /// Before a step: the parts are public, so particles may have been added, removed or
    /// re-sorted since the last one. Relocates when the count changed, puts the conversion
    /// states and the deferred heat in the DEM's order (a slice comparison when nothing
    /// changed) and refreshes the conversion outputs if their count changed.
    fn prepare_particles(&mut self) -> Result<(), CouplingError> {
        // The parameters are public too.
        let checked = check_spherical(&self.dem.particles).and_then(|()| {
            self.ambient_mass_fractions = self
                .params
                .ambient
                .resolve(self.conversion.mixture().species())?;
            Ok(())
        });
        self.domain.agree(checked)?;
        if self
            .domain
            .any(self.dem.particles.len() != self.located.len())?
        {
            let located = self.relocate(false);
            self.domain.agree(located)?;
            self.void_fraction = self.compute_void_fraction()?;
        }
        let aligned = self.align_conversion();
        self.domain.agree(aligned)
    }

    /// Puts the conversion states, their outputs and the deferred heat in the DEM's order.
    fn align_conversion(&mut self) -> Result<(), CouplingError> {
        if self.parts.conversion {
            align_states(
                self.dem.particles.ids(),
                &mut self.conversion_states,
                Some(&mut self.conversion_outputs),
            )?;
            if self.conversion_outputs.len() != self.conversion_states.len() {
                self.conversion_outputs = (0..self.conversion_states.len())
                    .map(|p| self.conversion.snapshot(&self.conversion_states, p))
                    .collect();
            }
        }
        let ids = self.dem.particles.ids();
        if !self.deferred_heat.is_empty() && self.deferred_ids != *ids {
            // By id, once: a particle without deferred heat gets none.
            let by_id: HashMap<u64, Real> = self
                .deferred_ids
                .iter()
                .copied()
                .zip(self.deferred_heat.iter().copied())
                .collect();
            self.deferred_heat = ids
                .iter()
                .map(|id| by_id.get(id).copied().unwrap_or(0.0))
                .collect();
            self.deferred_ids.clear();
            self.deferred_ids.extend_from_slice(ids);
        }
        Ok(())
    }

    /// After the DEM sub-steps: the conversion states, their outputs and the deferred heat take
    /// the DEM's re-sort of the step (`workspace.slot`), so index k is DEM particle k again.
    fn follow_reorder(&mut self) -> Result<(), CouplingError> {
        if !self.workspace.reordered {
            return Ok(());
        }
        let order = &self.workspace.slot;
        if self.parts.conversion {
            self.conversion_states.permute(order)?;
            permute_values(&mut self.conversion_outputs, order)?;
        }
        if !self.deferred_heat.is_empty() {
            permute_values(&mut self.deferred_heat, order)?;
            permute_values(&mut self.deferred_ids, order)?;
        }
        Ok(())
    }

    /// The neighbour pairs (i, j, image) of the contact heat, DEM order, into the workspace:
    /// the DEM's neighbour list, or the fixed list of the static bed (resolved to indices once
    /// per particle-set layout).
    fn contact_pairs(&mut self) {
        let pairs = &mut self.workspace.pairs;
        pairs.clear();
        if self.parts.motion == Motion::Moving {
            pairs.extend(
                self.dem
                    .contacts
                    .pairs()
                    .iter()
                    .map(|e| (e.first as usize, e.second as usize, e.image)),
            );
            return;
        }
        let p = &self.dem.particles;
        let layout = (p.len(), p.layout_version(), self.fixed_pairs.len());
        if self.fixed_pairs_for != Some(layout) {
            let index_of: HashMap<u64, usize> =
                p.ids().iter().enumerate().map(|(k, &id)| (id, k)).collect();
            let n = p.len();
            let domain = &self.domain;
            // On ranks: a pair whose first particle is another rank's is that rank's to
            // evaluate; a second particle of another rank is a partner, index n + slot.
            self.fixed_pair_index = self
                .fixed_pairs
                .iter()
                .filter_map(|f| {
                    let i = *index_of.get(&f.first)?;
                    let j = index_of
                        .get(&f.second)
                        .copied()
                        .or_else(|| domain.partner_slot(f.second).map(|s| n + s))?;
                    Some((i, j, f.image))
                })
                .collect();
            self.fixed_pairs_for = Some(layout);
        }
        pairs.extend_from_slice(&self.fixed_pair_index);
    }

    fn relocate(&mut self, incremental: bool) -> Result<(), CouplingError> {
        let previous: Vec<usize> = if incremental {
            self.located.iter().map(|l| l.cell).collect()
        } else {
            Vec::new()
        };
        // After a DEM re-sort the previous cells are stale hints, which is harmless (the walk
        // falls back to the bucket search), but a hint per particle must exist.
        let previous = if previous.len() == self.dem.particles.len() {
            previous
        } else {
            Vec::new()
        };
        let mut located = Vec::new();
        self.domain.locate(
            &self.locator,
            self.fluid.mesh(),
            self.dem.particles.positions(),
            self.dem.particles.ids(),
            &previous,
            &mut located,
        )?;
        self.located = located;
        Ok(())
    }

    fn compute_void_fraction(&mut self) -> Result<VoidFractionField, CouplingError> {
        self.domain.void_fraction(
            self.fluid.mesh(),
            &self.locator,
            &self.params.void_fraction,
            self.dem.particles.radii(),
            self.dem.particles.ids(),
            &self.located,
        )
    }

    /// Pairs with a surface gap below `static_neighbour_gap` (ids; periodic images included).
    fn build_fixed_pairs(&self) -> Vec<FixedPair> {
        fixed_pairs_of(
            &self.dem.particles,
            &self.images,
            self.dem.params.boundaries.has_images(),
            self.params.static_neighbour_gap,
        )
    }
}

/// The pairs of `p` with a surface gap below `gap` (m), by ids, periodic images (`images`,
/// when `has_images`) included, sorted by (first, second, image).
fn fixed_pairs_of(
    p: &ParticleSet,
    images: &ImageTable,
    has_images: bool,
    gap: Real,
) -> Vec<FixedPair> {
    let n = p.len();
    let r_max = p.radii().iter().copied().fold(0.0, Real::max);
    let cutoff = 2.0 * r_max + gap;
    let mut codes = Vec::new();
    let mut pairs = Vec::new();
    // Sweep along x: sort by x, compare only within the cut-off (images: all codes).
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| p.positions()[a].x.total_cmp(&p.positions()[b].x));
    for a in 0..n {
        let i = order[a];
        for &j in &order[a + 1..] {
            if p.positions()[j].x - p.positions()[i].x > cutoff && !has_images {
                break;
            }
            codes.clear();
            codes.push(0u16);
            if has_images {
                images.ghost_codes(&p.positions()[j], cutoff, &mut codes);
            }
            for &code in &codes {
                let xj = images.apply_point(code, &p.positions()[j]);
                let d = (xj - p.positions()[i]).norm();
                if d - p.radii()[i] - p.radii()[j] < gap {
                    let (first, second) = (p.ids()[i], p.ids()[j]);
                    pairs.push(FixedPair {
                        first,
                        second,
                        image: code,
                    });
                }
            }
        }
    }
    pairs.sort_by_key(|f| (f.first, f.second, f.image));
    pairs
}

/// The coupling is for spheres: a non-spherical body is an error naming it.
fn check_spherical(particles: &xdem_dynamics::ParticleSet) -> Result<(), CouplingError> {
    match (0..particles.len()).find(|&k| particles.flags()[k].is_shaped()) {
        Some(k) => Err(CouplingError::NonSphericalParticle {
            particle: particles.ids()[k],
        }),
        None => Ok(()),
    }
}
