//! Solid phases of a particle (carbon, ash, moisture, volatiles, …) and their thermochemistry.
//!
//! Each phase is stored per radial cell as a partial density ρ_j (kg of phase j per m³ of
//! particle volume). Its volume fraction η_j (paper Eq. 5) follows from its intrinsic density.
//! The enthalpy of a phase is h_j(T) = h_f,j + c_p,j M_j (T − 298.15 K) per mole (constant heat
//! capacity), on the same reference (elements in their standard states at 298.15 K) as the
//! NASA polynomials of the gas species in xdem-core, so heats of reaction computed from both
//! are consistent.

use crate::Real;
use xdem_core::constants::REFERENCE_TEMPERATURE;
use xdem_core::{CoreError, SolidMaterial, validate};

/// One solid (or condensed) phase of the particle.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolidPhase {
    /// Name used in reports and by kinetics to find the phase, e.g. `"carbon"`.
    pub name: String,
    /// Molar mass M_j, kg/mol (paper Eq. 8 "M").
    pub molar_mass: Real,
    /// Intrinsic (pore-free) density of the phase, kg/m³; sets the volume fraction η_j = ρ_j/ρ_int.
    pub intrinsic_density: Real,
    /// Specific heat capacity c_p,j, J/(kg K), taken constant.
    pub heat_capacity: Real,
    /// Thermal conductivity λ_j,solid of paper Eq. 5, W/(m K).
    pub thermal_conductivity: Real,
    /// Standard molar enthalpy of formation at 298.15 K, J/mol.
    pub formation_enthalpy: Real,
}

impl SolidPhase {
    /// Carbon (char/coke), as graphite: M = 12.011 g/mol and formation enthalpy 0 (graphite is
    /// the reference state of carbon). Intrinsic density, heat capacity and conductivity come
    /// from [`SolidMaterial::coke_table1`]: skeleton density 1050/(1 − 0.2) = 1312.5 kg/m³ from
    /// the paper's Table 1, c_p = 1250 J/(kg K) and λ = 1 W/(m K), which that preset documents as
    /// typical values, *not* the paper's.
    pub fn carbon() -> Self {
        let coke = SolidMaterial::coke_table1();
        Self {
            name: "carbon".into(),
            molar_mass: 12.011e-3,
            intrinsic_density: coke.skeleton_density(),
            heat_capacity: coke.heat_capacity,
            thermal_conductivity: coke.thermal_conductivity,
            formation_enthalpy: 0.0,
        }
    }

    /// Liquid water (moisture): M = 18.015 g/mol, ρ = 997 kg/m³, c_p = 4181 J/(kg K),
    /// λ = 0.6 W/(m K) (values at 25 °C, NIST Chemistry WebBook / CRC Handbook), formation
    /// enthalpy −285.83 kJ/mol (CODATA key value). With GRI-Mech's vapour (−241.83 kJ/mol) this
    /// gives the latent heat 44.0 kJ/mol at 298 K.
    pub fn moisture() -> Self {
        Self {
            name: "moisture".into(),
            molar_mass: 18.015e-3,
            intrinsic_density: 997.0,
            heat_capacity: 4181.0,
            thermal_conductivity: 0.6,
            formation_enthalpy: -285.83e3,
        }
    }

    /// Inert ash, modelled as amorphous silica SiO₂: M = 60.08 g/mol, formation enthalpy
    /// −903.5 kJ/mol, ρ = 2200 kg/m³, c_p = 740 J/(kg K), λ = 1.4 W/(m K). **Assumption:** real
    /// ash is a mixture of oxides; these handbook values for silica stand in for it. Ash takes
    /// part in no built-in reaction, so only ρ, c_p and λ matter.
    pub fn ash() -> Self {
        Self {
            name: "ash".into(),
            molar_mass: 60.08e-3,
            intrinsic_density: 2200.0,
            heat_capacity: 740.0,
            thermal_conductivity: 1.4,
            formation_enthalpy: -903.5e3,
        }
    }

    /// Molar enthalpy h_j(T) = h_f,j + c_p,j M_j (T − 298.15 K), J/mol.
    #[inline]
    pub fn enthalpy_molar(&self, t: Real) -> Real {
        self.formation_enthalpy + self.heat_capacity * self.molar_mass * (t - REFERENCE_TEMPERATURE)
    }

    /// Checks every property.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming the first bad property.
    pub fn validate(&self) -> Result<(), CoreError> {
        validate::positive("molar_mass", self.molar_mass)?;
        validate::positive("intrinsic_density", self.intrinsic_density)?;
        validate::positive("heat_capacity", self.heat_capacity)?;
        validate::non_negative("thermal_conductivity", self.thermal_conductivity)?;
        validate::finite("formation_enthalpy", self.formation_enthalpy)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use xdem_core::Species;

    #[test]
    fn latent_heat_of_water_from_phase_and_gas_enthalpies() {
        let w = SolidPhase::moisture();
        let latent = Species::H2O.enthalpy_molar(298.15) - w.enthalpy_molar(298.15);
        assert!((latent - 44.0e3).abs() < 0.1e3, "latent heat {latent}");
    }
}
