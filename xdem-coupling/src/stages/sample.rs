//! Stage 1: the gas at the particles.

use crate::interpolation::{GasInterpolator, GasSample, SpeciesMap};
use crate::location::Located;
use rayon::prelude::*;
use xdem_cfd::fluid::FluidSolver;
use xdem_core::{Real, Species};

/// Samples the gas at every located particle into `samples` (the order of `located`):
/// velocity, temperature, pressure and its gradient, mass fractions (`fixed` when the gas
/// carries no species), density, viscosity and ε_f from `gas_volume_fraction`.
pub(crate) fn sample_gas<F: FluidSolver>(
    fluid: &F,
    interpolator: &GasInterpolator,
    located: &[Located],
    gas_volume_fraction: &[Real],
    species: Option<&SpeciesMap>,
    fixed: &[Real; Species::COUNT],
    samples: &mut Vec<GasSample>,
) {
    let mesh = fluid.mesh();
    // The state, not the solver, crosses the threads (a decomposed solver holds its
    // communicator, which need not be shared).
    let gas = fluid.state();
    located
        .par_iter()
        .map(|l| interpolator.sample_view(&gas, mesh, l, gas_volume_fraction, species, fixed))
        .collect_into_vec(samples);
}
