//! Stage 5: particles → gas. The step averages of every particle are assembled into the gas's
//! exchange terms and the gas advances Δt; the heat it held back (semi-implicit exchange) is
//! shared back among the particles for the next step.

use super::CouplingWorkspace;
use crate::CouplingError;
use crate::domain::CouplingDomain;
use crate::exchange::ParticleExchange;
use crate::interpolation::SpeciesMap;
use crate::ledger::{LEDGER_ELEMENTS, StepLedger};
use crate::location::Located;
use crate::void_fraction::{VoidFractionField, gas_volume_fraction_rate};
use xdem_cfd::fluid::{FluidSolver, SolveReport};
use xdem_conversion::{ConversionModel, ReactionKinetics};
use xdem_core::Real;

/// Assembles the exchange (drag averaged over the `substeps`, heat, species, ε_f and its rate
/// from `workspace.old_fraction`), advances `fluid` by `dt`, adds the gas's side to `ledger`
/// and writes into `deferred` the heat each particle (DEM order) gets back next step, J (empty
/// without the semi-implicit exchange).
///
/// # Errors
/// The exchange assembly's and the gas solver's errors.
#[allow(clippy::too_many_arguments)]
pub(crate) fn exchange_with_gas<F: FluidSolver, K: ReactionKinetics, P: CouplingDomain>(
    fluid: &mut F,
    domain: &mut P,
    conversion: &ConversionModel<K>,
    void_fraction: &VoidFractionField,
    located: &[Located],
    species: Option<&SpeciesMap>,
    dt: Real,
    substeps: usize,
    workspace: &mut CouplingWorkspace,
    ledger: &mut StepLedger,
    deferred: &mut Vec<Real>,
) -> Result<SolveReport, CouplingError> {
    let ws = workspace;
    let inv = 1.0 / substeps as Real;
    let rate = gas_volume_fraction_rate(&ws.old_fraction, &void_fraction.gas_volume_fraction, dt)?;
    ws.exchange.clear();
    ws.exchange.extend(
        ws.slot
            .iter()
            .zip(&ws.gas_sources)
            .map(|(&s, source)| ParticleExchange {
                drag_coefficient: ws.drag_coefficient_sum[s] * inv,
                drag_force: ws.drag_force_sum[s] * inv,
                heat_to_gas: source.heat,
                heat_conductance: source.heat_conductance,
                mass_conductance: source.mass_conductance,
                species_to_gas: source.species,
            }),
    );
    ws.rotations.clear();
    ws.rotations.extend(located.iter().map(|l| l.rotation));
    let (exchange, totals) = domain.exchange(
        fluid.mesh(),
        void_fraction,
        &ws.rotations,
        fluid.state().velocity,
        &ws.exchange,
        species,
        rate,
    )?;
    ledger.impulse_on_gas = totals.force_on_gas * dt;
    ledger.heat_to_gas = totals.heat_to_gas * dt;
    let ns = species.map_or(0, |m| m.gas_index.len());
    for (e, element) in LEDGER_ELEMENTS.iter().enumerate() {
        for i in 0..ns {
            ledger.elements_to_gas[e] +=
                totals.species_to_gas[i] * conversion.species_element_fraction(i, *element) * dt;
        }
    }
    if species.is_none() {
        // The gas carries no species: what the particles released has nowhere to go; the
        // ledger shows it as not received.
        ledger.elements_to_gas = [0.0; 4];
    }
    let report = fluid.advance(dt, &exchange)?;
    let shares = domain.heat_withheld(
        void_fraction,
        &ws.exchange,
        &exchange.heat_implicit,
        &report.exchange_heat_withheld,
    )?;
    let volumes = fluid.mesh().cell_volumes();
    ledger.heat_to_gas -= report
        .exchange_heat_withheld
        .iter()
        .zip(volumes)
        .map(|(q, v)| q * v)
        .sum::<Real>();
    ledger.heat_deferred = shares.iter().map(|(_, q)| q).sum();
    deferred.clear();
    if !shares.is_empty() {
        deferred.resize(ws.exchange.len(), 0.0);
        for (k, q) in shares {
            deferred[k] = q;
        }
    }
    Ok(report)
}
