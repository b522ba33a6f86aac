//! Solid material properties shared by the DEM (mechanics), conversion (heat and mass transfer
//! inside the particle) and coupling (radiation, contact conduction).

use crate::Real;
use crate::error::CoreError;
use crate::validate;

/// Mechanical and thermal properties of a particle material. All SI.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolidMaterial {
    /// Human-readable name, e.g. `"coke"`.
    pub name: String,
    /// Apparent (particle) density including pores, kg/m³.
    pub density: Real,
    /// Young's modulus E, Pa.
    pub youngs_modulus: Real,
    /// Poisson ratio ν, dimensionless, in (−1, 0.5).
    pub poisson_ratio: Real,
    /// Coulomb sliding friction coefficient μ, dimensionless, ≥ 0.
    pub friction: Real,
    /// Rolling-friction coefficient μ_r, dimensionless, ≥ 0 (0 disables rolling resistance).
    pub rolling_friction: Real,
    /// Normal coefficient of restitution e, in (0, 1].
    pub restitution: Real,
    /// Specific heat capacity of the solid, J/(kg K).
    pub heat_capacity: Real,
    /// Thermal conductivity of the solid skeleton, W/(m K) (λ_i,solid of paper Eq. 5).
    pub thermal_conductivity: Real,
    /// Total hemispherical emissivity of the surface, in (0, 1].
    pub emissivity: Real,
    /// Intra-particle porosity ε_p, in (0, 1) (paper Eqs 1, 4–8).
    pub porosity: Real,
    /// Tortuosity τ of the pore network, ≥ 1 (paper Eq. 7).
    pub tortuosity: Real,
    /// Mean pore diameter, m (pore radiation and Knudsen/Darcy closures).
    pub pore_diameter: Real,
}

impl SolidMaterial {
    /// The coke of the paper's Table 1: density 1050 kg/m³, E = 22 GPa, ν = 0.3, porosity 0.2,
    /// tortuosity 1.0, friction 1.
    ///
    /// Table 1 gives no restitution, heat capacity, conductivity, emissivity or pore size; the
    /// preset uses values typical of metallurgical coke at high temperature, which are *not* the
    /// paper's: restitution 0.5, c_p = 1250 J/(kg K), λ = 1.0 W/(m K), emissivity 0.9, pore
    /// diameter 10 µm, no rolling friction. Override them where the case needs other values.
    pub fn coke_table1() -> Self {
        Self {
            name: "coke".into(),
            density: 1050.0,
            youngs_modulus: 22e9,
            poisson_ratio: 0.3,
            friction: 1.0,
            rolling_friction: 0.0,
            restitution: 0.5,
            heat_capacity: 1250.0,
            thermal_conductivity: 1.0,
            emissivity: 0.9,
            porosity: 0.2,
            tortuosity: 1.0,
            pore_diameter: 10e-6,
        }
    }

    /// Shear modulus G = E / (2 (1 + ν)), Pa.
    pub fn shear_modulus(&self) -> Real {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// Density of the solid skeleton without pores, ρ / (1 − ε_p), kg/m³.
    pub fn skeleton_density(&self) -> Real {
        self.density / (1.0 - self.porosity)
    }

    /// Checks every property against its admissible range.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming the first property out of range and its value.
    pub fn validate(&self) -> Result<(), CoreError> {
        validate::positive("density", self.density)?;
        validate::positive("youngs_modulus", self.youngs_modulus)?;
        validate::open_interval("poisson_ratio", self.poisson_ratio, -1.0, 0.5)?;
        validate::non_negative("friction", self.friction)?;
        validate::non_negative("rolling_friction", self.rolling_friction)?;
        validate::left_open_interval("restitution", self.restitution, 0.0, 1.0)?;
        validate::positive("heat_capacity", self.heat_capacity)?;
        validate::positive("thermal_conductivity", self.thermal_conductivity)?;
        validate::left_open_interval("emissivity", self.emissivity, 0.0, 1.0)?;
        validate::open_interval("porosity", self.porosity, 0.0, 1.0)?;
        if !(self.tortuosity.is_finite() && self.tortuosity >= 1.0) {
            return Err(CoreError::invalid(
                "tortuosity",
                self.tortuosity,
                "a finite value >= 1",
            ));
        }
        validate::positive("pore_diameter", self.pore_diameter)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coke_preset_is_table1_and_valid() {
        let coke = SolidMaterial::coke_table1();
        coke.validate().unwrap();
        assert_eq!(coke.density, 1050.0);
        assert_eq!(coke.youngs_modulus, 22e9);
        assert_eq!(coke.porosity, 0.2);
        assert_eq!(coke.poisson_ratio, 0.3);
        assert_eq!(coke.tortuosity, 1.0);
        assert_eq!(coke.friction, 1.0);
        assert!((coke.shear_modulus() - 22e9 / 2.6).abs() < 1.0);
    }

    #[test]
    fn out_of_range_properties_are_named() {
        let mut m = SolidMaterial::coke_table1();
        m.porosity = 1.2;
        let err = m.validate().unwrap_err();
        assert!(
            matches!(err, CoreError::InvalidParameter { ref name, value, .. } if name == "porosity" && value == 1.2)
        );
        let mut m = SolidMaterial::coke_table1();
        m.restitution = 0.0;
        assert!(m.validate().is_err());
        let mut m = SolidMaterial::coke_table1();
        m.density = Real::NAN;
        assert!(m.validate().is_err());
    }
}
