//! The coupled world: DEM, conversion and gas advanced together (the paper's XDEM).
//!
//! [`CoupledWorld`] is generic over the pieces downstream code brings: the DEM contact law `M`,
//! the drag law `D`, the heat-transfer correlation `H` (mass transfer by its Sherwood analogy),
//! the reaction kinetics `K` and the gas solver `F`. All parts are public fields; the world
//! keeps only the coupling's own state (locations, void fraction, maps, fixed contact list).
//!
//! ## One coupling step (Δt = [`CouplingParams::fluid_dt`])
//!
//! 1. **Gas → particles.** The gas state (u, T, p, ∇p, Y, ρ, μ, ε_f) is sampled at every particle
//!    ([`crate::interpolation`]) and held for the whole step.
//! 2. **DEM sub-steps** (dynamics on): N = Δt / dt_DEM steps (Δt must be a whole multiple of the
//!    DEM's own `params.dt`; the two are set independently). Before each sub-step the drag
//!    F = β (u_f − u_p) is re-evaluated with the particle's current velocity (so the drag stays
//!    stable when the particle response time is shorter than Δt) and, with the pressure-gradient
//!    force −V_p ∇p, written to the DEM's `external_force` (with
//!    [`CouplingParams::drag_coefficient_once_per_step`] β is taken from the start of the step and
//!    only F = β (u_f − u_p) is re-evaluated). β and F are **averaged over the
//!    sub-steps** (arithmetic mean, equal sub-steps): the gas receives exactly the impulse the
//!    particles were given. Dynamics off (static bed): particles stay put, the drag is evaluated
//!    once at their (zero or fixed) velocity and handed to the gas.
//! 3. **Relocation** at the new positions (incremental location).
//! 4. **Conversion** (conversion on): every particle steps Δt with surroundings from the sampled
//!    gas (T, p, Y, α from `H`, Sherwood from the analogy with the mass-fraction-weighted mean
//!    diffusivity, radiation temperature = gas temperature) and the contact heat of its
//!    neighbours ([`crate::contact_heat`], evaluated from the surface temperatures at the start
//!    of the step on the DEM's neighbour list, or on a fixed list built once when dynamics is
//!    off). The DEM radius, mass and inertia follow the shrinking particle. Then the **void
//!    fraction** is recomputed (when the particles moved or shrank) and
//!    ∂ε_f/∂t = (ε_f,new − ε_f,old)/Δt, which carries the volume freed by shrinking.
//! 5. **Particles → gas** (gas on): drag (implicit β and explicit part), heat (convection plus
//!    radiation, Eq. 22), species mass sources (heat and film mass transfer optionally
//!    semi-implicit, [`CouplingParams::semi_implicit_exchange`]) and ε_f, ∂ε_f/∂t go into an
//!    [`xdem_cfd::fluid::Exchange`] ([`crate::exchange`]), and the gas advances Δt. Gas off: the
//!    gas is not advanced, there is no drag or buoyancy, and the particles see the fixed
//!    [`CouplingParams::ambient`] without convection (vacuum); heat they radiate leaves to it.
//! 6. **Ledger** ([`crate::ledger::StepLedger`]).
//!
//! Particles are matched between the DEM and the conversion sets by their persistent id, so
//! the DEM may re-sort its particles at will.

use crate::contact_heat::{PairHeatParams, SurfaceState, pair_heat};
use crate::drag::{DragInput, DragLaw, drag_force, pressure_gradient_force};
use crate::exchange::{ParticleExchange, assemble_exchange};
use crate::heat_transfer::{
    HeatTransferCorrelation, HeatTransferInput, TransferGroups, heat_transfer_coefficient,
};
use crate::interpolation::{GasInterpolator, GasSample, InterpolationMethod, SpeciesMap};
use crate::ledger::{LEDGER_ELEMENTS, StepLedger};
use crate::location::{CellLocator, Located, LocatorParams};
use crate::void_fraction::{
    VoidFractionField, VoidFractionParams, compute_void_fraction, gas_volume_fraction_rate,
    sphere_volume,
};
use crate::{CouplingError, drag::particle_reynolds};
use rayon::prelude::*;
use std::collections::HashMap;
use xdem_cfd::fluid::{FluidSolver, SolveReport};
use xdem_conversion::{
    ConversionModel, MassTransfer, ParticleOutputs, ParticleStates, ReactionKinetics, Surroundings,
};
use xdem_core::{Real, Species, Vec3, validate};
use xdem_dynamics::boundary::ImageTable;
use xdem_dynamics::{ContactModel, DemWorld};

/// The fixed gas the particles see when the gas is off, or the composition used when the gas
/// solver carries no species.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Ambient {
    /// Temperature, K. Default 293.15 K.
    pub temperature: Real,
    /// Pressure, Pa. Default 101 325 Pa.
    pub pressure: Real,
    /// Mass fractions in the conversion model's species order. Default air (O₂ 0.233, N₂ 0.767)
    /// for the default species O₂, N₂, CO, CO₂.
    pub mass_fractions: [Real; Species::COUNT],
}

impl Default for Ambient {
    fn default() -> Self {
        let mut mass_fractions = [0.0; Species::COUNT];
        mass_fractions[0] = 0.233;
        mass_fractions[1] = 0.767;
        Self {
            temperature: 293.15,
            pressure: 101_325.0,
            mass_fractions,
        }
    }
}

/// What one particle hands to the gas after its conversion step.
#[derive(Debug, Clone, Copy, Default)]
struct ToGas {
    /// Heat, convection plus radiation, W.
    heat: Real,
    /// (α + 4 e σ T³) A, W/K (0: explicit exchange).
    heat_conductance: Real,
    /// β ρ_f A, kg/s (0: explicit exchange).
    mass_conductance: Real,
    /// Species mass flows (conversion order), kg/s.
    species: [Real; Species::COUNT],
}

/// Parameters of the coupled step. All SI.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CouplingParams {
    /// Coupling (gas) time step Δt_CFD, s; a whole multiple of the DEM step. Default 1e-3 s.
    pub fluid_dt: Real,
    /// Move the particles (DEM). Off: the static bed of the paper's first case. Default on.
    pub dynamics: bool,
    /// Resolve heat and mass inside the particles (conversion). Default on.
    pub conversion: bool,
    /// Advance the gas and couple drag, heat and mass to it. Default on.
    pub gas: bool,
    /// Apply the pressure-gradient force −V_p ∇p to the particles. Default on.
    pub pressure_gradient_force: bool,
    /// Heat between neighbouring particles (contact, gas lens, radiation). Default on.
    pub contact_heat: bool,
    /// The pair mechanisms (the gas lens is switched off when the gas is off).
    pub pair_heat: PairHeatParams,
    /// Solid conductivity at the contact spot, W/(m K) (`None`: the first solid phase's).
    pub particle_conductivity: Option<Real>,
    /// Neighbour pairs of the fixed contact list (dynamics off): surface gap below this, m.
    /// Default 1e-3 m.
    pub static_neighbour_gap: Real,
    /// Void-fraction computation.
    pub void_fraction: VoidFractionParams,
    /// Particle location.
    pub locator: LocatorParams,
    /// Gas sampling at the particles.
    pub interpolation: InterpolationMethod,
    /// What the particles see when the gas is off.
    pub ambient: Ambient,
    /// Print every step's conservation ledger to standard output. Default off.
    pub print_ledger: bool,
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
            dynamics: true,
            conversion: true,
            gas: true,
            pressure_gradient_force: true,
            contact_heat: true,
            pair_heat: PairHeatParams::default(),
            particle_conductivity: None,
            static_neighbour_gap: 1e-3,
            void_fraction: VoidFractionParams::default(),
            locator: LocatorParams::default(),
            interpolation: InterpolationMethod::CellValue,
            ambient: Ambient::default(),
            print_ledger: false,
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
        validate::positive("ambient.temperature", self.ambient.temperature)?;
        validate::positive("ambient.pressure", self.ambient.pressure)?;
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

/// DEM, conversion and gas coupled (see the module docs).
pub struct CoupledWorld<M, D, H, K, F>
where
    M: ContactModel,
    D: DragLaw,
    H: HeatTransferCorrelation,
    K: ReactionKinetics,
    F: FluidSolver + Sync,
{
    /// The DEM.
    pub dem: DemWorld<M>,
    /// The conversion model.
    pub conversion: ConversionModel<K>,
    /// The conversion state of the particles (matched to the DEM by id).
    pub conversion_states: ParticleStates,
    /// The gas.
    pub fluid: F,
    /// Drag law.
    pub drag: D,
    /// Heat-transfer correlation (and, by analogy, mass transfer).
    pub heat_transfer: H,
    /// Coupling parameters.
    pub params: CouplingParams,
    /// Fixed contact list of the static bed (built at construction when dynamics is off).
    pub fixed_pairs: Vec<FixedPair>,
    /// Last conversion outputs, in conversion order.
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
    /// id → conversion index.
    conversion_index: HashMap<u64, usize>,
    /// Semi-implicit exchange: heat the gas did not take of what each particle gave last step
    /// (J, by id; negative: took more), handed back to the particle in the next step.
    deferred_heat: HashMap<u64, Real>,
}

impl<M, D, H, K, F> CoupledWorld<M, D, H, K, F>
where
    M: ContactModel,
    D: DragLaw,
    H: HeatTransferCorrelation,
    K: ReactionKinetics,
    F: FluidSolver + Sync,
{
    /// Bundles the parts, locates every particle and computes the initial void fraction.
    ///
    /// # Errors
    /// - [`CouplingError::ParticleOutsideMesh`] naming a particle outside the gas mesh;
    /// - [`CouplingError::SpeciesMismatch`] if the gas and the conversion carry different
    ///   species;
    /// - [`CouplingError::ParticleMismatch`] if conversion is on and a DEM particle has no
    ///   conversion state (or the other way round);
    /// - [`CouplingError::CellTooSmall`] from the void fraction; bad parameters;
    /// - [`CouplingError::NonSphericalParticle`] naming a non-spherical DEM body.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        dem: DemWorld<M>,
        conversion: ConversionModel<K>,
        conversion_states: ParticleStates,
        fluid: F,
        drag: D,
        heat_transfer: H,
        params: CouplingParams,
    ) -> Result<Self, CouplingError> {
        params.validate()?;
        check_spherical(&dem.particles)?;
        let species = SpeciesMap::new(fluid.state().species_names, conversion.mixture().species())?;
        let conversion_index: HashMap<u64, usize> = conversion_states
            .id
            .iter()
            .enumerate()
            .map(|(k, &id)| (id, k))
            .collect();
        if params.conversion {
            check_particle_sets(
                dem.particles.ids(),
                &conversion_index,
                conversion_states.len(),
            )?;
        }
        let mesh = fluid.mesh();
        let locator = CellLocator::new(mesh, params.locator)?;
        let interpolator = GasInterpolator::new(mesh, params.interpolation);
        let images = ImageTable::new(dem.params.boundaries)?;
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
            conversion_index,
            deferred_heat: HashMap::new(),
        };
        world.relocate(false)?;
        world.void_fraction = world.compute_void_fraction()?;
        world
            .interpolator
            .update(&world.fluid, world.species.as_ref());
        if !world.params.dynamics {
            world.fixed_pairs = world.build_fixed_pairs();
        }
        Ok(world)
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
        located: Vec<Located>,
        void_fraction: VoidFractionField,
        deferred_heat: Vec<(u64, Real)>,
    ) {
        self.located = located;
        self.void_fraction = void_fraction;
        self.deferred_heat = deferred_heat.into_iter().collect();
    }

    /// The heat handed back to the particles in the next step (J per particle id, sorted by id;
    /// semi-implicit exchange only, see [`CouplingParams::semi_implicit_exchange`]).
    pub fn deferred_heat(&self) -> Vec<(u64, Real)> {
        let mut deferred: Vec<(u64, Real)> =
            self.deferred_heat.iter().map(|(&id, &q)| (id, q)).collect();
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
        let mesh = self.fluid.mesh();
        let fixed = self.params.ambient.mass_fractions;
        self.located
            .par_iter()
            .map(|l| {
                self.interpolator.sample(
                    &self.fluid,
                    mesh,
                    l,
                    &self.void_fraction.gas_volume_fraction,
                    self.species.as_ref(),
                    &fixed,
                )
            })
            .collect()
    }

    /// One coupling step (see the module docs for the order).
    ///
    /// # Errors
    /// Any error of the parts (wrapped), a particle leaving the mesh, or a non-finite value.
    pub fn step(&mut self) -> Result<CouplingReport, CouplingError> {
        let dt = self.params.fluid_dt;
        let mut report = CouplingReport::default();
        let mut ledger = StepLedger::default();
        let n = self.dem.particles.len();
        // The parts are public: particles may have been added or removed since the last step.
        check_spherical(&self.dem.particles)?;
        if self.dem.particles.len() != self.located.len() {
            self.relocate(false)?;
            self.void_fraction = self.compute_void_fraction()?;
        }
        if self.params.conversion {
            self.conversion_index = self
                .conversion_states
                .id
                .iter()
                .enumerate()
                .map(|(k, &id)| (id, k))
                .collect();
            check_particle_sets(
                self.dem.particles.ids(),
                &self.conversion_index,
                self.conversion_states.len(),
            )?;
            if self.conversion_outputs.len() != self.conversion_states.len() {
                self.conversion_outputs = (0..self.conversion_states.len())
                    .map(|p| self.conversion.snapshot(&self.conversion_states, p))
                    .collect();
            }
        }

        // 1. Gas at the particles, keyed by id (the DEM may re-sort during the sub-steps).
        let samples = self.gas_at_particles();
        let sample_of: HashMap<u64, GasSample> = self
            .dem
            .particles
            .ids()
            .iter()
            .copied()
            .zip(samples.iter().copied())
            .collect();

        // 2. DEM sub-steps with the drag re-evaluated each sub-step and averaged. Sums are kept
        // by slot (the DEM order at the start of the step); `slot[k]` follows the DEM's
        // re-sorts, which happen only at neighbour-list rebuilds.
        let start_ids = self.dem.particles.ids().to_vec();
        let mut slot: Vec<usize> = (0..n).collect();
        let mut beta_by_slot = vec![0.0; n];
        let mut force_by_slot = vec![Vec3::zeros(); n];
        let substeps = if self.params.dynamics {
            self.dem_substeps()?
        } else {
            1
        };
        let at_start = if self.params.drag_coefficient_once_per_step && substeps > 1 {
            Some(self.particle_forces(&samples, &slot)?)
        } else {
            None
        };
        for _ in 0..substeps {
            let forces = match &at_start {
                Some(start) => self.forces_with_coefficients(start, &samples, &slot),
                None => self.particle_forces(&samples, &slot)?,
            };
            let p = &mut self.dem.particles;
            for (k, (beta, drag, buoyancy)) in forces.into_iter().enumerate() {
                beta_by_slot[slot[k]] += beta;
                force_by_slot[slot[k]] += drag;
                if self.params.dynamics {
                    p.external_forces_mut()[k] = drag + buoyancy;
                }
            }
            if self.params.dynamics && self.dem.step()?.rebuilt {
                let slot_of: HashMap<u64, usize> = start_ids
                    .iter()
                    .enumerate()
                    .map(|(k, &id)| (id, k))
                    .collect();
                slot = self
                    .dem
                    .particles
                    .ids()
                    .iter()
                    .map(|id| slot_of[id])
                    .collect();
            }
        }
        report.dem_substeps = if self.params.dynamics { substeps } else { 0 };
        let inv = 1.0 / substeps as Real;
        let sub_dt = dt * inv;
        // Fixed order for the ledger sum: DEM order. The locations are still those of the start
        // of the step (slot order).
        ledger.impulse_on_particles = slot
            .iter()
            .map(|&s| self.located[s].rotation.transpose() * force_by_slot[s] * sub_dt)
            .fold(Vec3::zeros(), |a, b| a + b);

        // 3. Relocate (ε_f is recomputed after the conversion step, so it also sees shrinking).
        let old_fraction = self.void_fraction.gas_volume_fraction.clone();
        if self.params.dynamics {
            self.relocate(true)?;
        }
        let mut shrunk = false;

        // 4. Conversion.
        let mut to_gas_by_id: HashMap<u64, ToGas> = HashMap::new();
        if self.params.conversion && !self.conversion_states.is_empty() {
            let contact = if self.params.contact_heat {
                // Surface temperatures at the start of the step, in the DEM's order after its
                // sub-steps (it may have re-sorted).
                let surface = self.surface_temperatures_by_dem_order();
                self.contact_heat(&surface, &sample_of)?
            } else {
                vec![0.0; n]
            };
            // What the gas did not take last step goes back into the particle (semi-implicit).
            let deferred = std::mem::take(&mut self.deferred_heat);
            let returned: Vec<Real> = self
                .dem
                .particles
                .ids()
                .iter()
                .map(|id| deferred.get(id).map_or(0.0, |q| q / dt))
                .collect();
            let surface_input: Vec<Real> =
                contact.iter().zip(&returned).map(|(c, r)| c + r).collect();
            let (surroundings, film_coefficients) =
                self.surroundings(&sample_of, &surface_input)?;
            self.conversion.step(
                &mut self.conversion_states,
                &surroundings,
                dt,
                &mut self.conversion_outputs,
            )?;
            let ns = self.conversion.mixture().len();
            for (k, &id) in self.dem.particles.ids().iter().enumerate() {
                let c = self.conversion_index[&id];
                let out = &self.conversion_outputs[c];
                let q = out.heat_to_gas + out.radiation_to_surroundings;
                let (heat_conductance, mass_conductance) = if self.params.semi_implicit_exchange {
                    // Convection and the radiation to the gas (Eq. 22), linearised:
                    // d/dT of e σ A (T_R⁴ − T⁴) is −4 e σ A T³.
                    let area = 4.0 * std::f64::consts::PI * out.radius * out.radius;
                    let gas = &surroundings[c];
                    let radiation = 4.0
                        * self.conversion.params().emissivity
                        * xdem_core::constants::STEFAN_BOLTZMANN
                        * gas.radiation_temperature.powi(3);
                    (
                        (gas.heat_transfer_coefficient + radiation) * area,
                        film_coefficients[c] * area,
                    )
                } else {
                    (0.0, 0.0)
                };
                ledger.contact_heat_sum += contact[k] * dt;
                ledger.contact_heat_scale += contact[k].abs() * dt;
                ledger.heat_returned += returned[k] * dt;
                ledger.heat_into_particles += out.heat_through_surface;
                if self.params.gas {
                    to_gas_by_id.insert(
                        id,
                        ToGas {
                            heat: q,
                            heat_conductance,
                            mass_conductance,
                            species: out.species_mass_flow,
                        },
                    );
                    ledger.heat_from_particles += q * dt;
                    for (e, element) in LEDGER_ELEMENTS.iter().enumerate() {
                        for i in 0..ns {
                            ledger.elements_from_particles[e] += out.species_mass_flow[i]
                                * self.conversion.species_element_fraction(i, *element)
                                * dt;
                        }
                    }
                } else {
                    ledger.heat_to_ambient += q * dt;
                }
            }
            let freed = self.follow_shrinking()?;
            shrunk = freed != 0.0;
            report.solid_volume_freed = freed;
        }
        if self.params.dynamics || shrunk {
            self.void_fraction = self.compute_void_fraction()?;
        }

        // 5. Particles → gas.
        if self.params.gas {
            let rate = gas_volume_fraction_rate(
                &old_fraction,
                &self.void_fraction.gas_volume_fraction,
                dt,
            )?;
            let ids = self.dem.particles.ids();
            let particles: Vec<ParticleExchange> = ids
                .iter()
                .zip(&slot)
                .map(|(id, &s)| {
                    let to_gas = to_gas_by_id.get(id).copied().unwrap_or_default();
                    ParticleExchange {
                        drag_coefficient: beta_by_slot[s] * inv,
                        drag_force: force_by_slot[s] * inv,
                        heat_to_gas: to_gas.heat,
                        heat_conductance: to_gas.heat_conductance,
                        mass_conductance: to_gas.mass_conductance,
                        species_to_gas: to_gas.species,
                    }
                })
                .collect();
            let rotations: Vec<_> = self.located.iter().map(|l| l.rotation).collect();
            let (exchange, totals) = assemble_exchange(
                self.fluid.mesh(),
                &self.void_fraction,
                &rotations,
                self.fluid.state().velocity,
                &particles,
                self.species.as_ref(),
                rate,
            )?;
            ledger.impulse_on_gas = totals.force_on_gas * dt;
            ledger.heat_to_gas = totals.heat_to_gas * dt;
            let ns = self.species.as_ref().map_or(0, |m| m.gas_index.len());
            for (e, element) in LEDGER_ELEMENTS.iter().enumerate() {
                for i in 0..ns {
                    ledger.elements_to_gas[e] += totals.species_to_gas[i]
                        * self.conversion.species_element_fraction(i, *element)
                        * dt;
                }
            }
            if self.species.is_none() {
                // The gas carries no species: what the particles released has nowhere to go;
                // the ledger shows it as not received.
                ledger.elements_to_gas = [0.0; 4];
            }
            let fluid_report = self.fluid.advance(dt, &exchange)?;
            let deferred = self.heat_withheld_by_particle(
                &particles,
                &exchange.heat_implicit,
                &fluid_report.exchange_heat_withheld,
            );
            let volumes = self.fluid.mesh().cell_volumes();
            ledger.heat_to_gas -= fluid_report
                .exchange_heat_withheld
                .iter()
                .zip(volumes)
                .map(|(q, v)| q * v)
                .sum::<Real>();
            ledger.heat_deferred = deferred.iter().map(|(_, q)| q).sum();
            self.deferred_heat = deferred.into_iter().collect();
            report.fluid = Some(fluid_report);
            self.interpolator.update(&self.fluid, self.species.as_ref());
        }
        self.time += dt;
        ledger.time = self.time;
        report.clamped_cells = self.void_fraction.clamped.clone();
        if self.params.print_ledger {
            println!("{ledger}");
        }
        report.ledger = ledger;
        Ok(report)
    }

    /// Shares the heat the gas held back per cell (J/m³, [`SolveReport::exchange_heat_withheld`])
    /// among the particles in proportion to their part w_pc G_p of the cell's conductance
    /// G_c V_c: particle p takes Σ_c w_pc G_p q_c / G_c (J). Returns (id, J) in DEM order (empty
    /// without the semi-implicit exchange).
    fn heat_withheld_by_particle(
        &self,
        particles: &[ParticleExchange],
        cell_conductance: &[Real],
        withheld: &[Real],
    ) -> Vec<(u64, Real)> {
        if withheld.is_empty() || cell_conductance.is_empty() {
            return Vec::new();
        }
        let ids = self.dem.particles.ids();
        particles
            .iter()
            .enumerate()
            .filter(|(_, x)| x.heat_conductance != 0.0)
            .map(|(p, x)| {
                let share: Real = self
                    .void_fraction
                    .weights_of(p)
                    .map(|(c, w)| w * x.heat_conductance * withheld[c] / cell_conductance[c])
                    .sum();
                (ids[p], share)
            })
            .collect()
    }

    /// Drag coefficient, drag force and pressure-gradient force of every DEM particle (DEM
    /// order) in the gas sampled at the start of the step (`samples[slot[k]]` for particle k).
    fn particle_forces(
        &self,
        samples: &[GasSample],
        slot: &[usize],
    ) -> Result<Vec<(Real, Vec3, Vec3)>, CouplingError> {
        let p = &self.dem.particles;
        if !self.params.gas {
            return Ok(vec![(0.0, Vec3::zeros(), Vec3::zeros()); p.len()]);
        }
        (0..p.len())
            .into_par_iter()
            .map(|k| {
                let gas = &samples[slot[k]];
                let input = DragInput {
                    diameter: 2.0 * p.radii()[k],
                    gas_volume_fraction: gas.gas_volume_fraction,
                    slip_speed: 0.0,
                    gas_density: gas.density,
                    gas_viscosity: gas.viscosity,
                    sphericity: 1.0,
                };
                let drag = drag_force(&self.drag, &input, &gas.velocity, &p.velocities()[k])?;
                let buoyancy = if self.params.pressure_gradient_force {
                    pressure_gradient_force(sphere_volume(p.radii()[k]), &gas.pressure_gradient)
                } else {
                    Vec3::zeros()
                };
                Ok((drag.coefficient, drag.force, buoyancy))
            })
            .collect()
    }

    /// As [`Self::particle_forces`] with the drag coefficients and pressure-gradient forces of
    /// `start` (slot order, from the start of the step) and the particles' current velocities.
    fn forces_with_coefficients(
        &self,
        start: &[(Real, Vec3, Vec3)],
        samples: &[GasSample],
        slot: &[usize],
    ) -> Vec<(Real, Vec3, Vec3)> {
        let p = &self.dem.particles;
        (0..p.len())
            .map(|k| {
                let (beta, _, buoyancy) = start[slot[k]];
                let slip = samples[slot[k]].velocity - p.velocities()[k];
                (beta, beta * slip, buoyancy)
            })
            .collect()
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
        self.locator.locate_all(
            self.fluid.mesh(),
            self.dem.particles.positions(),
            self.dem.particles.ids(),
            &previous,
            &mut located,
        )?;
        self.located = located;
        Ok(())
    }

    fn compute_void_fraction(&self) -> Result<VoidFractionField, CouplingError> {
        compute_void_fraction(
            self.fluid.mesh(),
            &self.locator,
            &self.params.void_fraction,
            self.dem.particles.radii(),
            self.dem.particles.ids(),
            &self.located,
        )
    }

    fn surface_temperatures_by_dem_order(&self) -> Vec<Real> {
        self.dem
            .particles
            .ids()
            .iter()
            .map(|id| {
                self.conversion_index
                    .get(id)
                    .map_or(self.params.ambient.temperature, |&c| {
                        self.conversion_states.surface_temperature[c]
                    })
            })
            .collect()
    }

    fn particle_conductivity(&self) -> Real {
        self.params.particle_conductivity.unwrap_or_else(|| {
            self.conversion
                .params()
                .solid_phases
                .first()
                .map_or(1.0, |p| p.thermal_conductivity)
        })
    }

    /// Net heat into every DEM particle (DEM order) from its neighbours, W, from the surface
    /// temperatures `surface` (DEM order): each pair adds +Q to one and −Q to the other.
    fn contact_heat(
        &self,
        surface: &[Real],
        sample_of: &HashMap<u64, GasSample>,
    ) -> Result<Vec<Real>, CouplingError> {
        let p = &self.dem.particles;
        let n = p.len();
        let pair_params = PairHeatParams {
            fluid_lens: if self.params.gas {
                self.params.pair_heat.fluid_lens
            } else {
                None
            },
            radiation: self.params.pair_heat.radiation && self.conversion.params().emissivity > 0.0,
            ..self.params.pair_heat
        };
        let conductivity = self.particle_conductivity();
        let emissivity = self.conversion.params().emissivity;
        let index_of: HashMap<u64, usize> =
            p.ids().iter().enumerate().map(|(k, &id)| (id, k)).collect();
        // (i, j, image) in DEM order.
        let pairs: Vec<(usize, usize, u16)> = if self.params.dynamics {
            self.dem
                .contacts
                .pairs()
                .iter()
                .map(|e| (e.first as usize, e.second as usize, e.image))
                .collect()
        } else {
            self.fixed_pairs
                .iter()
                .filter_map(|f| {
                    Some((*index_of.get(&f.first)?, *index_of.get(&f.second)?, f.image))
                })
                .collect()
        };
        let flows: Vec<Real> = pairs
            .par_iter()
            .map(|&(i, j, image)| {
                let xj = self.images.apply_point(image, &p.positions()[j]);
                let distance = (xj - p.positions()[i]).norm();
                let state = |k: usize| SurfaceState {
                    radius: p.radii()[k],
                    conductivity,
                    emissivity: emissivity.max(Real::MIN_POSITIVE),
                    temperature: surface[k],
                };
                let gas_conductivity = if pair_params.fluid_lens.is_some() {
                    let g = &sample_of[&p.ids()[i]];
                    let ns = self.conversion.mixture().len();
                    self.conversion
                        .mixture()
                        .thermal_conductivity(g.temperature, &g.mass_fractions[..ns])
                } else {
                    0.0
                };
                pair_heat(
                    &pair_params,
                    &state(i),
                    &state(j),
                    distance,
                    gas_conductivity,
                )
                .map(|h| h.total())
            })
            .collect::<Result<_, _>>()?;
        let mut net = vec![0.0; n];
        // Fixed pair order: same bits on any thread count.
        for (&(i, j, _), q) in pairs.iter().zip(flows) {
            net[i] += q;
            net[j] -= q;
        }
        Ok(net)
    }

    /// Surroundings of every conversion particle (conversion order), and its film mass-transfer
    /// coefficient β ρ_f = Sh D ρ_f / d, kg/(m² s) (0 without gas).
    fn surroundings(
        &self,
        sample_of: &HashMap<u64, GasSample>,
        contact: &[Real],
    ) -> Result<(Vec<Surroundings>, Vec<Real>), CouplingError> {
        let p = &self.dem.particles;
        let mut contact_of = vec![0.0; self.conversion_states.len()];
        let mut dem_of = vec![usize::MAX; self.conversion_states.len()];
        for (k, id) in p.ids().iter().enumerate() {
            let c = self.conversion_index[id];
            contact_of[c] = contact[k];
            dem_of[c] = k;
        }
        let ns = self.conversion.mixture().len();
        let ambient = self.params.ambient;
        (0..self.conversion_states.len())
            .into_par_iter()
            .map(|c| {
                let k = dem_of[c];
                if !self.params.gas || k == usize::MAX {
                    let mut s = Surroundings::quiescent(
                        ambient.temperature,
                        ambient.pressure,
                        &ambient.mass_fractions[..ns],
                    );
                    s.contact_heat = contact_of[c];
                    return Ok((s, 0.0));
                }
                let gas = &sample_of[&p.ids()[k]];
                let y = &gas.mass_fractions[..ns];
                let mixture = self.conversion.mixture();
                let slip = (gas.velocity - p.velocities()[k]).norm();
                let diameter = 2.0 * p.radii()[k];
                let heat = heat_transfer_coefficient(
                    &self.heat_transfer,
                    &HeatTransferInput {
                        diameter,
                        gas_volume_fraction: gas.gas_volume_fraction,
                        slip_speed: slip,
                        gas_density: gas.density,
                        gas_viscosity: gas.viscosity,
                        gas_conductivity: mixture.thermal_conductivity(gas.temperature, y),
                        gas_heat_capacity: mixture.cp_mass(gas.temperature, y),
                    },
                )?;
                let mut diffusivities = [0.0; Species::COUNT];
                mixture.diffusivities(gas.temperature, gas.pressure, y, &mut diffusivities[..ns]);
                let mean_diffusivity: Real = y
                    .iter()
                    .zip(&diffusivities[..ns])
                    .map(|(w, d)| w * d)
                    .sum::<Real>()
                    .max(Real::MIN_POSITIVE);
                // Sherwood analogy: Sh = Nu(Re, Sc).
                let sherwood = self.heat_transfer.nusselt(&TransferGroups {
                    reynolds: particle_reynolds(
                        gas.gas_volume_fraction,
                        gas.density,
                        diameter,
                        slip,
                        gas.viscosity,
                    ),
                    prandtl: gas.viscosity / (gas.density * mean_diffusivity),
                    gas_volume_fraction: gas.gas_volume_fraction,
                })?;
                let mut s = Surroundings::quiescent(gas.temperature, gas.pressure, y);
                s.heat_transfer_coefficient = heat.coefficient;
                s.mass_transfer = MassTransfer::Sherwood {
                    sherwood,
                    stefan_correction: true,
                };
                s.contact_heat = contact_of[c];
                let film = sherwood * mean_diffusivity * gas.density / diameter;
                Ok((s, film))
            })
            .collect::<Result<Vec<_>, CouplingError>>()
            .map(|both| both.into_iter().unzip())
    }

    /// The DEM particle takes the conversion's equivalent radius and solid mass; returns the
    /// particle volume freed, Σ (V_old − V_new), m³ (an error if the conversion reports a
    /// non-finite size).
    fn follow_shrinking(&mut self) -> Result<Real, CouplingError> {
        let p = &mut self.dem.particles;
        let mut freed = 0.0;
        for k in 0..p.len() {
            let c = self.conversion_index[&p.ids()[k]];
            let out = &self.conversion_outputs[c];
            if out.equivalent_radius > 0.0
                && out.mass > 0.0
                && out.equivalent_radius != p.radii()[k]
            {
                freed += sphere_volume(p.radii()[k]) - sphere_volume(out.equivalent_radius);
                p.set_sphere_size(k, out.equivalent_radius, out.mass)?;
            }
        }
        Ok(freed)
    }

    /// Pairs with a surface gap below `static_neighbour_gap` (ids; periodic images included).
    fn build_fixed_pairs(&self) -> Vec<FixedPair> {
        let p = &self.dem.particles;
        let n = p.len();
        let gap = self.params.static_neighbour_gap;
        let r_max = p.radii().iter().copied().fold(0.0, Real::max);
        let cutoff = 2.0 * r_max + gap;
        let mut codes = Vec::new();
        let mut pairs = Vec::new();
        // Sweep along x: sort by x, compare only within the cut-off (images: all codes).
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| p.positions()[a].x.total_cmp(&p.positions()[b].x));
        let has_images = self.dem.params.boundaries.has_images();
        for a in 0..n {
            let i = order[a];
            for &j in &order[a + 1..] {
                if p.positions()[j].x - p.positions()[i].x > cutoff && !has_images {
                    break;
                }
                codes.clear();
                codes.push(0u16);
                if has_images {
                    self.images
                        .ghost_codes(&p.positions()[j], cutoff, &mut codes);
                }
                for &code in &codes {
                    let xj = self.images.apply_point(code, &p.positions()[j]);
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
}

/// Every DEM particle has a conversion state and the counts agree.
/// The coupling is for spheres: a non-spherical body is an error naming it.
fn check_spherical(particles: &xdem_dynamics::ParticleSet) -> Result<(), CouplingError> {
    match (0..particles.len()).find(|&k| particles.flags()[k].is_shaped()) {
        Some(k) => Err(CouplingError::NonSphericalParticle {
            particle: particles.ids()[k],
        }),
        None => Ok(()),
    }
}

fn check_particle_sets(
    dem_ids: &[u64],
    conversion_index: &HashMap<u64, usize>,
    conversion_count: usize,
) -> Result<(), CouplingError> {
    if conversion_count != dem_ids.len() {
        return Err(CouplingError::ParticleMismatch {
            reason: format!(
                "{} DEM particles but {conversion_count} conversion states",
                dem_ids.len()
            ),
        });
    }
    if let Some(id) = dem_ids.iter().find(|id| !conversion_index.contains_key(id)) {
        return Err(CouplingError::ParticleMismatch {
            reason: format!("DEM particle {id} has no conversion state"),
        });
    }
    Ok(())
}
