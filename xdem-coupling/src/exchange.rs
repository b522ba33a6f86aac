//! Particle to fluid: the per-cell source terms of the gas equations ([`Exchange`]).
//!
//! Every particle hands over, averaged over the coupling step,
//! - its drag: coefficient β_p (kg/s) and force F_p = β_p (u_f,p − u_p) it received (N);
//! - the heat it gave to the gas (W): convection α A (T_R − T_f) plus its radiation to the
//!   surroundings (paper Eq. 22: the gas is what surrounds it);
//! - its species mass flows into the gas (kg/s; O₂ consumed is negative, CO produced positive).
//!
//! They are spread over cells with the particle's void-fraction weights w_pc (the same kernel that
//! made ε_f). The gas receives −F_p, split the way OpenFOAM's `forceSuSp` does into an implicit
//! coefficient and an explicit part:
//!
//! β_c = Σ_p w_pc β_p / V_c,   S_c = Σ_p w_pc (β_p u_c − F_p) / V_c,
//!
//! so that at the current gas velocity u_c the gas force V_c (S_c − β_c u_c) summed over cells is
//! exactly −Σ_p F_p (equal and opposite to round-off), whatever interpolation produced u_f,p;
//! when the gas solver then treats β_c implicitly, the drag it feels follows its new velocity.
//!
//! Heat and species may be handed over semi-implicitly (as CFDEM's implicit heat-transfer
//! models do): with the particle's conductances G_p = (α_p + 4 e σ T⁰³) A_p (W/K: convection and
//! the linearised radiation to the gas) and M_p = β_p ρ_f A_p (kg/s, film mass transfer),
//!
//! G_c = Σ_p w_pc G_p / V_c,   M_c = Σ_p w_pc M_p / V_c,
//!
//! and the gas receives q_c − G_c (T − T⁰) and ṁ_c,i − M_c (Y_i − Y_i⁰), T⁰ and Y⁰ being the gas
//! state the particles saw: exactly what the particles gave while the gas stays there, and
//! following the gas's new state within the step, so that a small gas cell next to much
//! particle surface does not overshoot when the coupling step is longer than its relaxation
//! times ε ρ c_p V / Σ α A and ε ρ V / Σ β ρ A. The particles' side is unchanged.
//! The pressure-gradient (buoyancy) force on the particles is not handed over: the gas equation
//! carries it as ε_f ∇p (CFDEM's "model A" split).

use crate::CouplingError;
use crate::interpolation::SpeciesMap;
use crate::void_fraction::VoidFractionField;
use xdem_cfd::fluid::Exchange;
use xdem_cfd::mesh::Mesh;
use xdem_core::{Mat3, Real, Species, Vec3};

/// What one particle exchanged with the gas over one coupling step (step averages).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ParticleExchange {
    /// Mean drag coefficient β_p, kg/s.
    pub drag_coefficient: Real,
    /// Mean drag force on the particle, N (particle frame).
    pub drag_force: Vec3,
    /// Mean heat flow from the particle to the gas, W.
    pub heat_to_gas: Real,
    /// Conductance of its heat flow to the gas, (α + 4 e σ T³) A, W/K, for the semi-implicit
    /// split (0: the heat goes to the gas as an explicit source).
    pub heat_conductance: Real,
    /// Film mass-transfer conductance β ρ_f A, kg/s, for the semi-implicit split of the species
    /// flows (0: explicit).
    pub mass_conductance: Real,
    /// Mean species mass flows from the particle into the gas, kg/s (conversion order).
    pub species_to_gas: [Real; Species::COUNT],
}

/// Totals of one assembled exchange, for the conservation ledger.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExchangeTotals {
    /// Σ_p F_p: force the particles received, N (cell frames).
    pub force_on_particles: Vec3,
    /// Σ_c V_c (S_c − β_c u_c): force the gas receives at the current gas velocity, N.
    pub force_on_gas: Vec3,
    /// Σ_p Q_p: heat the particles gave, W.
    pub heat_from_particles: Real,
    /// Σ_c V_c q_c: heat the gas receives, W (at the state the particles saw, if semi-implicit).
    pub heat_to_gas: Real,
    /// Σ_p ṁ_p,i per species (conversion order): mass the particles released, kg/s.
    pub species_from_particles: [Real; Species::COUNT],
    /// Σ_c V_c ṁ'''_c,i per species (conversion order): mass the gas receives, kg/s.
    pub species_to_gas: [Real; Species::COUNT],
}

/// Assembles the [`Exchange`] for the gas.
///
/// * `field`: ε_f and the particle weights (particle order = `particles` order);
/// * `rotations[p]`: the particle's [`crate::location::Located::rotation`] (cell → particle
///   frame);
/// * `gas_velocity`: u_c per cell, m/s (the velocity the linearisation is taken about);
/// * `species`: the map to gas species (None: no species sources), `n_gas_species` their count;
/// * `gas_volume_fraction_rate`: ∂ε_f/∂t per cell (empty: none).
///
/// # Errors
/// [`xdem_core::CoreError::LengthMismatch`] if the slices disagree in length.
#[allow(clippy::too_many_arguments)]
pub fn assemble_exchange(
    mesh: &Mesh,
    field: &VoidFractionField,
    rotations: &[Mat3],
    gas_velocity: &[Vec3],
    particles: &[ParticleExchange],
    species: Option<&SpeciesMap>,
    gas_volume_fraction_rate: Vec<Real>,
) -> Result<(Exchange, ExchangeTotals), CouplingError> {
    check_exchange_lengths(mesh, field, rotations, gas_velocity, particles)?;
    let mut sums = ExchangeSums::new(
        mesh.n_cells(),
        particles.iter().any(|x| x.heat_conductance != 0.0),
        species.is_some() && particles.iter().any(|x| x.mass_conductance != 0.0),
        species.map_or(0, |m| m.gas_index.len()),
    );
    // Fixed particle order: the sums do not depend on the thread count.
    for (p, x) in particles.iter().enumerate() {
        let x = sums.add_particle(&rotations[p], x);
        for (c, w) in field.weights_of(p) {
            sums.add(c, w, &x, gas_velocity);
        }
    }
    Ok(sums.finish(
        mesh.cell_volumes(),
        gas_velocity,
        field,
        species,
        gas_volume_fraction_rate,
    ))
}

/// The slices of an exchange assembly are one per particle and one per cell.
///
/// # Errors
/// [`xdem_core::CoreError::LengthMismatch`] naming the first that is not.
pub(crate) fn check_exchange_lengths(
    mesh: &Mesh,
    field: &VoidFractionField,
    rotations: &[Mat3],
    gas_velocity: &[Vec3],
    particles: &[ParticleExchange],
) -> Result<(), CouplingError> {
    let n = mesh.n_cells();
    let np = particles.len();
    for (name, len, expected) in [
        ("rotations", rotations.len(), np),
        (
            "particle weights",
            field.weight_offsets.len().saturating_sub(1),
            np,
        ),
        ("gas_velocity", gas_velocity.len(), n),
        ("gas_volume_fraction", field.gas_volume_fraction.len(), n),
    ] {
        if len != expected {
            return Err(xdem_core::CoreError::LengthMismatch {
                name: name.into(),
                expected,
                actual: len,
            }
            .into());
        }
    }
    Ok(())
}

/// The exchange's per-cell sums while the particles are added (before the division by the
/// cell volumes), and the particles' side of the totals.
pub(crate) struct ExchangeSums {
    beta: Vec<Real>,
    explicit: Vec<Vec3>,
    heat: Vec<Real>,
    /// Empty unless some particle hands over a conductance (the explicit exchange).
    heat_conductance: Vec<Real>,
    mass_conductance: Vec<Real>,
    species_source: Vec<Vec<Real>>,
    totals: ExchangeTotals,
}

impl ExchangeSums {
    /// Zero sums on `n` cells, with the conductances' columns when some particle (of any rank)
    /// has one, and `n_species` gas species.
    pub fn new(n: usize, heat_conductance: bool, mass_conductance: bool, n_species: usize) -> Self {
        let cells_if = |any: bool| vec![0.0; if any { n } else { 0 }];
        Self {
            beta: vec![0.0; n],
            explicit: vec![Vec3::zeros(); n],
            heat: vec![0.0; n],
            heat_conductance: cells_if(heat_conductance),
            mass_conductance: cells_if(mass_conductance),
            species_source: vec![vec![0.0; n]; n_species],
            totals: ExchangeTotals::default(),
        }
    }

    /// Counts particle `x` in the particles' totals; returns it with its drag force in the
    /// cell frame (`rotation`: cell → particle frame), as [`ExchangeSums::add`] takes it.
    pub fn add_particle(&mut self, rotation: &Mat3, x: &ParticleExchange) -> ParticleExchange {
        let force = rotation.transpose() * x.drag_force;
        self.totals.force_on_particles += force;
        self.totals.heat_from_particles += x.heat_to_gas;
        for i in 0..self.species_source.len() {
            self.totals.species_from_particles[i] += x.species_to_gas[i];
        }
        ParticleExchange {
            drag_force: force,
            ..*x
        }
    }

    /// Adds the fraction `w` of particle `x` (drag force in the cell frame) to cell `c`.
    pub fn add(&mut self, c: usize, w: Real, x: &ParticleExchange, gas_velocity: &[Vec3]) {
        self.beta[c] += w * x.drag_coefficient;
        self.explicit[c] += w * (x.drag_coefficient * gas_velocity[c] - x.drag_force);
        self.heat[c] += w * x.heat_to_gas;
        if let Some(g) = self.heat_conductance.get_mut(c) {
            *g += w * x.heat_conductance;
        }
        if let Some(g) = self.mass_conductance.get_mut(c) {
            *g += w * x.mass_conductance;
        }
        for (source, flow) in self.species_source.iter_mut().zip(&x.species_to_gas) {
            source[c] += w * flow;
        }
    }

    /// Divides by the cell volumes and hands over the [`Exchange`] (species in the gas
    /// solver's order) with the totals (the gas's side over these cells).
    pub fn finish(
        self,
        volumes: &[Real],
        gas_velocity: &[Vec3],
        field: &VoidFractionField,
        species: Option<&SpeciesMap>,
        gas_volume_fraction_rate: Vec<Real>,
    ) -> (Exchange, ExchangeTotals) {
        let Self {
            mut beta,
            mut explicit,
            mut heat,
            mut heat_conductance,
            mut mass_conductance,
            mut species_source,
            mut totals,
        } = self;
        for c in 0..volumes.len() {
            let inv = 1.0 / volumes[c];
            beta[c] *= inv;
            explicit[c] *= inv;
            heat[c] *= inv;
            for g in [&mut heat_conductance, &mut mass_conductance] {
                if let Some(g) = g.get_mut(c) {
                    *g *= inv;
                }
            }
            for s in species_source.iter_mut() {
                s[c] *= inv;
            }
            totals.force_on_gas += volumes[c] * (explicit[c] - beta[c] * gas_velocity[c]);
            totals.heat_to_gas += volumes[c] * heat[c];
            for (i, s) in species_source.iter().enumerate() {
                totals.species_to_gas[i] += volumes[c] * s[c];
            }
        }
        // Species sources in the gas solver's order.
        let n_species = species_source.len();
        let mut by_gas = vec![Vec::new(); n_species];
        if let Some(map) = species {
            for (i, s) in species_source.into_iter().enumerate() {
                by_gas[map.gas_index[i]] = s;
            }
        }
        (
            Exchange {
                gas_volume_fraction: field.gas_volume_fraction.clone(),
                gas_volume_fraction_rate,
                momentum_implicit: beta,
                momentum_explicit: explicit,
                heat_source: heat,
                heat_implicit: heat_conductance,
                species_mass_source: by_gas,
                species_implicit: mass_conductance,
            },
            totals,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::location::{CellLocator, LocatorParams};
    use crate::void_fraction::{VoidFractionParams, compute_void_fraction};
    use xdem_cfd::mesh::block::BoxMesh;

    #[test]
    fn gas_force_is_equal_and_opposite_and_heat_is_conserved() {
        let mesh = BoxMesh {
            cells: [5, 5, 5],
            ..BoxMesh::default()
        }
        .build()
        .unwrap();
        let locator = CellLocator::new(&mesh, LocatorParams::default()).unwrap();
        let centres: Vec<Vec3> = (0..20)
            .map(|k| {
                let t = k as Real / 20.0;
                Vec3::new(
                    0.1 + 0.8 * t,
                    0.5 + 0.3 * (7.0 * t).sin(),
                    0.2 + 0.6 * t * t,
                )
            })
            .collect();
        let ids: Vec<u64> = (0..20).collect();
        let radii = vec![0.04; 20];
        let mut located = Vec::new();
        locator
            .locate_all(&mesh, &centres, &ids, &[], &mut located)
            .unwrap();
        let field = compute_void_fraction(
            &mesh,
            &locator,
            &VoidFractionParams::default(),
            &radii,
            &ids,
            &located,
        )
        .unwrap();
        let gas_velocity: Vec<Vec3> = mesh
            .cell_centres()
            .iter()
            .map(|x| Vec3::new(x.y, -x.x, 0.3))
            .collect();
        let volumes = mesh.cell_volumes();
        // Explicit heat (no conductance), then the semi-implicit split.
        for scale in [0.0, 1.0] {
            let particles: Vec<ParticleExchange> = (0..20)
                .map(|k| ParticleExchange {
                    drag_coefficient: 1e-3 * (1.0 + k as Real),
                    drag_force: Vec3::new(0.01 * k as Real, -0.02, 0.003),
                    heat_to_gas: 0.5 - 0.05 * k as Real,
                    heat_conductance: scale * 0.01 * (1.0 + k as Real),
                    mass_conductance: scale * 1e-5,
                    species_to_gas: [0.0; Species::COUNT],
                })
                .collect();
            let rotations = vec![Mat3::identity(); 20];
            let (exchange, totals) = assemble_exchange(
                &mesh,
                &field,
                &rotations,
                &gas_velocity,
                &particles,
                None,
                Vec::new(),
            )
            .unwrap();
            exchange.validate(mesh.n_cells()).unwrap();
            let force = totals.force_on_particles.norm();
            assert!(
                (totals.force_on_gas + totals.force_on_particles).norm() < 1e-14 * force.max(1.0)
            );
            // While the gas stays at the state the particles saw, it receives what they gave.
            let heat_scale: Real = particles.iter().map(|x| x.heat_to_gas.abs()).sum();
            assert!((totals.heat_to_gas - totals.heat_from_particles).abs() < 1e-14 * heat_scale);
            // The implicit coefficients carry the whole conductance Σ G_p (weights sum to 1).
            let conductance: Real = particles.iter().map(|x| x.heat_conductance).sum();
            let implicit: Real = (0..exchange.heat_implicit.len())
                .map(|c| volumes[c] * exchange.heat_implicit[c])
                .sum();
            assert!((implicit - conductance).abs() < 1e-13 * conductance.max(1e-300));
            assert_eq!(exchange.heat_implicit.is_empty(), scale == 0.0);
            // No species map: no species coefficients either.
            assert!(exchange.species_implicit.is_empty());

            // With species (gas order reversed): the flows land on their gas species, and the
            // mass conductances Σ M_p on the cells once, whatever the species.
            let map = SpeciesMap {
                gas_index: vec![1, 0],
            };
            let with_species: Vec<ParticleExchange> = particles
                .iter()
                .enumerate()
                .map(|(k, x)| {
                    let mut species_to_gas = [0.0; Species::COUNT];
                    species_to_gas[0] = -1e-6 * (1.0 + k as Real);
                    species_to_gas[1] = 2e-6;
                    ParticleExchange {
                        species_to_gas,
                        ..*x
                    }
                })
                .collect();
            let (exchange, totals) = assemble_exchange(
                &mesh,
                &field,
                &rotations,
                &gas_velocity,
                &with_species,
                Some(&map),
                Vec::new(),
            )
            .unwrap();
            exchange.validate(mesh.n_cells()).unwrap();
            for (i, gas) in [(0, 1), (1, 0)] {
                let given: Real = with_species.iter().map(|x| x.species_to_gas[i]).sum();
                let received: Real = (0..mesh.n_cells())
                    .map(|c| volumes[c] * exchange.species_mass_source[gas][c])
                    .sum();
                assert!((received - given).abs() < 1e-13 * given.abs());
                assert!((totals.species_to_gas[i] - given).abs() < 1e-13 * given.abs());
            }
            let mass: Real = with_species.iter().map(|x| x.mass_conductance).sum();
            let implicit: Real = (0..exchange.species_implicit.len())
                .map(|c| volumes[c] * exchange.species_implicit[c])
                .sum();
            assert!((implicit - mass).abs() < 1e-13 * mass.max(1e-300));
            assert_eq!(exchange.species_implicit.is_empty(), scale == 0.0);
        }
    }
}
