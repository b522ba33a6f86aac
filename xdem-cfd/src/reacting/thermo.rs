//! Cell thermo and transport: the temperature from the enthalpy and composition, T(h, Y), and
//! the mixture's gas constant R (ψ = 1/(R T) of the equation of state in Eq. 16), viscosity μ
//! (Wilke), conductivity λ, heat capacity c_p and diffusivities D_i (Eqs 17–19), per cell;
//! rhoPimpleFoam's `thermo.correct()`.

use super::domain::GasDomain;
use super::params::ConstantGas;
use super::resistance::PorousResistance;
use super::solver::{MAX_SPECIES, PorousReactingSolver, check_positive_at};
use crate::error::{CfdError, CfdResult};
use rayon::prelude::*;
use xdem_core::{CoreError, GasMixture, Location, Real};

/// Thermophysical state of one cell, from its enthalpy, composition and pressure.
#[derive(Debug, Clone, Copy)]
pub(super) struct CellThermo {
    temperature: Real,
    gas_constant: Real,
    viscosity: Real,
    conductivity: Real,
    heat_capacity: Real,
    diffusivities: [Real; MAX_SPECIES],
}

/// Specific enthalpy (J/kg) at `t` (K) and composition `y`, by the thermo in force.
pub(super) fn enthalpy_at(
    mixture: &GasMixture,
    constant: Option<&ConstantGas>,
    t: Real,
    y: &[Real],
) -> Real {
    match constant {
        Some(gas) => gas.enthalpy(t),
        None => mixture.enthalpy_mass(t, y),
    }
}

/// Specific gas constant (J/(kg·K)) of composition `y`, by the thermo in force.
pub(super) fn gas_constant_of(
    mixture: &GasMixture,
    constant: Option<&ConstantGas>,
    y: &[Real],
) -> Real {
    match constant {
        Some(gas) => gas.gas_constant(),
        None => mixture.gas_constant(y),
    }
}

impl<R: PorousResistance, D: GasDomain> PorousReactingSolver<R, D> {
    /// The mass fractions of cell `c`, into the first `mixture.len()` slots of `y`.
    pub(super) fn composition(&self, c: usize, y: &mut [Real; MAX_SPECIES]) {
        for (i, field) in self.state.mass_fractions.iter().enumerate() {
            y[i] = field.values[c];
        }
    }

    /// T from h, then R, μ, λ, c_p and D_i per cell (parallel over cells, each writes its own
    /// slot).
    pub(super) fn update_thermo(&mut self) -> CfdResult<()> {
        let n = self.mesh.n_cells();
        let ns = self.mixture.len();
        let mixture = &self.mixture;
        let (enthalpy, pressure, previous) = (
            &self.state.enthalpy.values,
            &self.state.pressure.values,
            &self.state.temperature,
        );
        let fractions = &self.state.mass_fractions;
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
                // R, μ, λ, c_p and D_i from one evaluation of the species properties.
                let properties = mixture.properties(
                    temperature,
                    pressure[c].max(1.0),
                    y,
                    &mut diffusivities[..ns],
                );
                Ok(CellThermo {
                    temperature,
                    gas_constant: properties.gas_constant,
                    viscosity: properties.viscosity,
                    conductivity: properties.conductivity,
                    heat_capacity: properties.heat_capacity,
                    diffusivities,
                })
            })
            .collect();
        for (c, result) in results.into_iter().enumerate() {
            let thermo = result?;
            self.state.temperature[c] = thermo.temperature;
            self.state.gas_constant[c] = thermo.gas_constant;
            self.state.viscosity[c] = thermo.viscosity;
            self.state.conductivity[c] = thermo.conductivity;
            self.state.heat_capacity[c] = thermo.heat_capacity;
            for i in 0..ns {
                self.state.diffusivities[i][c] = thermo.diffusivities[i];
            }
        }
        Ok(())
    }
}
