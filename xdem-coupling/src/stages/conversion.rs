//! Stage 4: the particles' conversion step: contact heat from the neighbours, the surroundings
//! from the sampled gas, the conversion model's step, what each particle hands to the gas, and
//! the DEM particle following the shrinking one.

use super::{CouplingWorkspace, ParticleGasSource};
use crate::CouplingError;
use crate::contact_heat::{PairHeatParams, SurfaceState, pair_heat};
use crate::domain::PartnerParticle;
use crate::drag::particle_reynolds;
use crate::heat_transfer::{
    HeatTransferCorrelation, HeatTransferInput, TransferGroups, heat_transfer_coefficient,
};
use crate::ledger::{LEDGER_ELEMENTS, StepLedger};
use crate::void_fraction::sphere_volume;
use crate::world::CouplingParams;
use rayon::prelude::*;
use xdem_conversion::{
    ConversionModel, MassTransfer, ParticleOutputs, ParticleStates, ReactionKinetics, Surroundings,
};
use xdem_core::{Real, Species};
use xdem_dynamics::ParticleSet;
use xdem_dynamics::boundary::ImageTable;

/// The models and settings the conversion stage reads.
pub(crate) struct ConversionStage<'a, K: ReactionKinetics, H: HeatTransferCorrelation> {
    /// The conversion model.
    pub model: &'a ConversionModel<K>,
    /// The gas part's heat-transfer correlation (mass transfer by its Sherwood analogy); `None`
    /// without the gas part: the particles see the fixed ambient without convection and give
    /// nothing to the gas.
    pub heat_transfer: Option<&'a H>,
    /// Coupling parameters.
    pub params: &'a CouplingParams,
    /// The ambient composition in the mixture's order (what the particles see without gas).
    pub ambient_mass_fractions: &'a [Real; Species::COUNT],
    /// Periodic images of the DEM's boundaries.
    pub images: &'a ImageTable,
}

impl<K: ReactionKinetics, H: HeatTransferCorrelation> ConversionStage<'_, K, H> {
    /// Steps every particle Δt (`states` and `outputs` in the DEM's order, as `particles`):
    /// the contact heat of `workspace.contact` (from [`ConversionStage::contact_heat`], when
    /// the contact heat is on), plus the heat `deferred` from the last step (J per particle,
    /// empty: none); the
    /// surroundings from `workspace.samples` (through `workspace.slot`); then fills
    /// `workspace.gas_sources` (gas on), adds its terms to `ledger`, and lets the DEM particle
    /// take the conversion's radius and mass. Returns the particle volume freed, m³.
    ///
    /// # Errors
    /// The conversion's, the correlations' and the contact-heat errors.
    pub(crate) fn convert_particles(
        &self,
        particles: &mut ParticleSet,
        states: &mut ParticleStates,
        outputs: &mut [ParticleOutputs],
        deferred: &[Real],
        workspace: &mut CouplingWorkspace,
        ledger: &mut StepLedger,
    ) -> Result<Real, CouplingError> {
        let ws = workspace;
        let dt = self.params.fluid_dt;
        let n = particles.len();
        if !self.params.contact_heat {
            ws.contact.clear();
            ws.contact.resize(n, 0.0);
        }
        // What the gas did not take last step goes back into the particle (semi-implicit).
        ws.returned.clear();
        ws.returned
            .extend((0..n).map(|k| deferred.get(k).map_or(0.0, |q| q / dt)));
        ws.surface_input.clear();
        ws.surface_input
            .extend(ws.contact.iter().zip(&ws.returned).map(|(c, r)| c + r));
        self.surroundings(particles, ws)?;
        self.model.step(states, &ws.surroundings, dt, outputs)?;
        let ns = self.model.mixture().len();
        for (k, out) in outputs.iter().enumerate().take(n) {
            let q = out.heat_to_gas + out.radiation_to_surroundings;
            let (heat_conductance, mass_conductance) = if self.params.semi_implicit_exchange {
                // Convection and the radiation to the gas (Eq. 22), linearised:
                // d/dT of e σ A (T_R⁴ − T⁴) is −4 e σ A T³.
                let area = 4.0 * std::f64::consts::PI * out.radius * out.radius;
                let gas = &ws.surroundings[k];
                let radiation = 4.0
                    * self.model.params().emissivity
                    * xdem_core::constants::STEFAN_BOLTZMANN
                    * gas.radiation_temperature.powi(3);
                (
                    (gas.heat_transfer_coefficient + radiation) * area,
                    ws.film_coefficients[k] * area,
                )
            } else {
                (0.0, 0.0)
            };
            ledger.contact_heat_sum += ws.contact[k] * dt;
            ledger.contact_heat_scale += ws.contact[k].abs() * dt;
            ledger.heat_returned += ws.returned[k] * dt;
            ledger.heat_into_particles += out.heat_through_surface;
            if self.heat_transfer.is_some() {
                ws.gas_sources[k] = ParticleGasSource {
                    heat: q,
                    heat_conductance,
                    mass_conductance,
                    species: out.species_mass_flow,
                };
                ledger.heat_from_particles += q * dt;
                for (e, element) in LEDGER_ELEMENTS.iter().enumerate() {
                    for i in 0..ns {
                        ledger.elements_from_particles[e] += out.species_mass_flow[i]
                            * self.model.species_element_fraction(i, *element)
                            * dt;
                    }
                }
            } else {
                ledger.heat_to_ambient += q * dt;
            }
        }
        follow_shrinking(particles, outputs)
    }

    fn particle_conductivity(&self) -> Real {
        self.params.particle_conductivity.unwrap_or_else(|| {
            self.model
                .params()
                .solid_phases
                .first()
                .map_or(1.0, |p| p.thermal_conductivity)
        })
    }

    /// Net heat into every DEM particle (DEM order) from its neighbours on `workspace.pairs`,
    /// W, into `workspace.contact`, from the surface temperatures `surface` at the start of
    /// the step (DEM order, after the sub-steps' re-sorts): each pair adds +Q to one and −Q to
    /// the other. A pair's second index n + s (n particles) is the other rank's particle
    /// `partners[s]`: its Q stays in `workspace.pair_flows` for its owner.
    ///
    /// # Errors
    /// The contact-heat errors, naming the pair.
    pub(crate) fn contact_heat(
        &self,
        p: &ParticleSet,
        surface: &[Real],
        partners: &[PartnerParticle],
        ws: &mut CouplingWorkspace,
    ) -> Result<(), CouplingError> {
        let n = p.len();
        ws.surface_temperature.clear();
        ws.surface_temperature.extend_from_slice(surface);
        let pair_params = PairHeatParams {
            fluid_lens: if self.heat_transfer.is_some() {
                self.params.pair_heat.fluid_lens
            } else {
                None
            },
            radiation: self.params.pair_heat.radiation && self.model.params().emissivity > 0.0,
            ..self.params.pair_heat
        };
        let conductivity = self.particle_conductivity();
        let emissivity = self.model.params().emissivity;
        let surface = &ws.surface_temperature;
        let samples = &ws.samples;
        let slot = &ws.slot;
        let position = |k: usize| match k.checked_sub(n) {
            None => p.positions()[k],
            Some(s) => partners[s].position,
        };
        ws.pairs
            .par_iter()
            .map(|&(i, j, image)| {
                let xj = self.images.apply_point(image, &position(j));
                let distance = (xj - p.positions()[i]).norm();
                let state = |k: usize| {
                    let (radius, temperature) = match k.checked_sub(n) {
                        None => (p.radii()[k], surface[k]),
                        Some(s) => (partners[s].radius, partners[s].surface_temperature),
                    };
                    SurfaceState {
                        radius,
                        conductivity,
                        emissivity: emissivity.max(Real::MIN_POSITIVE),
                        temperature,
                    }
                };
                let gas_conductivity = if pair_params.fluid_lens.is_some() {
                    let g = &samples[slot[i]];
                    let ns = self.model.mixture().len();
                    self.model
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
            .collect_into_vec(&mut ws.pair_results);
        ws.pair_flows.clear();
        for r in ws.pair_results.drain(..) {
            ws.pair_flows.push(r?);
        }
        ws.contact.clear();
        ws.contact.resize(n, 0.0);
        // Fixed pair order: same bits on any thread count.
        for (&(i, j, _), &q) in ws.pairs.iter().zip(&ws.pair_flows) {
            ws.contact[i] += q;
            if let Some(c) = ws.contact.get_mut(j) {
                *c -= q;
            }
        }
        Ok(())
    }

    /// Surroundings of every particle (DEM order) into `workspace.surroundings`, and its film
    /// mass-transfer coefficient β ρ_f = Sh D ρ_f / d, kg/(m² s) (0 without gas), into
    /// `workspace.film_coefficients`; the contact heat from `workspace.surface_input`.
    fn surroundings(
        &self,
        p: &ParticleSet,
        ws: &mut CouplingWorkspace,
    ) -> Result<(), CouplingError> {
        let ns = self.model.mixture().len();
        let ambient = self.params.ambient;
        let samples = &ws.samples;
        let slot = &ws.slot;
        let surface_input = &ws.surface_input;
        (0..p.len())
            .into_par_iter()
            .map(|k| {
                let Some(heat_transfer) = self.heat_transfer else {
                    let mut s = Surroundings::quiescent(
                        ambient.temperature,
                        ambient.pressure,
                        &self.ambient_mass_fractions[..ns],
                    );
                    s.contact_heat = surface_input[k];
                    return Ok((s, 0.0));
                };
                let gas = &samples[slot[k]];
                let y = &gas.mass_fractions[..ns];
                let mixture = self.model.mixture();
                let slip = (gas.velocity - p.velocities()[k]).norm();
                let diameter = 2.0 * p.radii()[k];
                let heat = heat_transfer_coefficient(
                    heat_transfer,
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
                let sherwood = heat_transfer.analogous_sherwood(&TransferGroups {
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
                s.contact_heat = surface_input[k];
                let film = sherwood * mean_diffusivity * gas.density / diameter;
                Ok((s, film))
            })
            .collect_into_vec(&mut ws.surrounding_results);
        ws.surroundings.clear();
        ws.film_coefficients.clear();
        for r in ws.surrounding_results.drain(..) {
            let (s, film) = r?;
            ws.surroundings.push(s);
            ws.film_coefficients.push(film);
        }
        Ok(())
    }
}

/// The DEM particle takes the conversion's equivalent radius and solid mass (`outputs` in DEM
/// order); returns the particle volume freed, Σ (V_old − V_new), m³.
fn follow_shrinking(
    p: &mut ParticleSet,
    outputs: &[ParticleOutputs],
) -> Result<Real, CouplingError> {
    let mut freed = 0.0;
    for (k, out) in outputs.iter().enumerate().take(p.len()) {
        if out.equivalent_radius > 0.0 && out.mass > 0.0 && out.equivalent_radius != p.radii()[k] {
            freed += sphere_volume(p.radii()[k]) - sphere_volume(out.equivalent_radius);
            p.set_sphere_size(k, out.equivalent_radius, out.mass)?;
        }
    }
    Ok(freed)
}
