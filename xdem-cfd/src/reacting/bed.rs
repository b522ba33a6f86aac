//! A static packed bed carried as cell fields: the solid temperature exchanging heat with the
//! gas through a volumetric heat-transfer coefficient (the Schumann model), solved implicitly
//! with the gas enthalpy.

use crate::error::CfdResult;
use xdem_core::{CoreError, Location, Real};

/// Solid temperature per cell, heated or cooled by the gas:
/// `C_s ∂T_s/∂t = h_v (T_f − T_s)` with the gas receiving `q = h_v (T_s − T_f)` (W/m³).
///
/// Each step the pair is integrated by backward Euler: the gas enthalpy equation gets the
/// solid's response implicitly, `q = h_eff (T_s⁰ − T_f)` with `h_eff = h_v C_s/(C_s + h_v Δt)`
/// (Δt absorbed into C_s/Δt), and afterwards `T_s = (C_s T_s⁰/Δt + h_v T_f)/(C_s/Δt + h_v)`.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct StaticBedHeat {
    /// Volumetric heat-transfer coefficient h a_v per cell (W/(m³·K)).
    pub heat_transfer: Vec<Real>,
    /// Heat capacity of the solid per bed volume, (1 − ε) ρ_s c_s, per cell (J/(m³·K)).
    pub heat_capacity: Vec<Real>,
    /// Solid temperature per cell (K).
    pub temperature: Vec<Real>,
}

impl StaticBedHeat {
    /// Checks lengths and values: h_v ≥ 0, C_s > 0, T_s > 0, naming the cell.
    pub fn validate(&self, n_cells: usize) -> CfdResult<()> {
        for (name, len) in [
            ("heat_transfer", self.heat_transfer.len()),
            ("heat_capacity", self.heat_capacity.len()),
            ("temperature", self.temperature.len()),
        ] {
            if len != n_cells {
                return Err(CoreError::LengthMismatch {
                    name: format!("static bed {name}"),
                    expected: n_cells,
                    actual: len,
                }
                .into());
            }
        }
        for c in 0..n_cells {
            let checks = [
                (
                    "bed heat_transfer",
                    self.heat_transfer[c],
                    self.heat_transfer[c] >= 0.0,
                ),
                (
                    "bed heat_capacity",
                    self.heat_capacity[c],
                    self.heat_capacity[c] > 0.0,
                ),
                (
                    "bed temperature",
                    self.temperature[c],
                    self.temperature[c] > 0.0,
                ),
            ];
            for (name, value, ok) in checks {
                if !(ok && value.is_finite()) {
                    return Err(CoreError::InvalidValueAt {
                        name: name.into(),
                        value,
                        location: Location::Cell(c),
                        expected: "a finite positive value".into(),
                    }
                    .into());
                }
            }
        }
        Ok(())
    }

    /// The effective coefficient h_eff (W/(m³·K)) of cell `c` for a step of `dt` (s).
    pub fn effective_coefficient(&self, c: usize, dt: Real) -> Real {
        let capacity_rate = self.heat_capacity[c] / dt;
        let h = self.heat_transfer[c];
        h * capacity_rate / (capacity_rate + h)
    }

    /// The solid temperature after the step, from its old value and the new gas temperature.
    pub fn updated_temperature(&self, c: usize, old: Real, gas: Real, dt: Real) -> Real {
        let capacity_rate = self.heat_capacity[c] / dt;
        let h = self.heat_transfer[c];
        (capacity_rate * old + h * gas) / (capacity_rate + h)
    }
}
