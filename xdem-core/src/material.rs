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

/// The mechanical properties of a material that a DEM contact law reads. No defaults: each is
/// a choice the case must make ([`SolidMaterial::new`]). All SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactProperties {
    /// Apparent (particle) density including pores, kg/m³ (> 0).
    pub density: Real,
    /// Young's modulus E, Pa (> 0).
    pub youngs_modulus: Real,
    /// Poisson ratio ν, in (−1, 0.5).
    pub poisson_ratio: Real,
    /// Normal coefficient of restitution e, in (0, 1].
    pub restitution: Real,
    /// Coulomb sliding friction coefficient μ, ≥ 0.
    pub friction: Real,
    /// Rolling-friction coefficient μ_r, ≥ 0 (0: no rolling resistance).
    pub rolling_friction: Real,
}

/// The thermal and pore properties of a material that the conversion model and the coupling
/// (radiation, contact conduction) read. No defaults ([`SolidMaterial::new`]). All SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThermalProperties {
    /// Specific heat capacity of the solid, J/(kg K) (> 0).
    pub heat_capacity: Real,
    /// Thermal conductivity of the solid skeleton, W/(m K) (> 0; λ_i,solid of paper Eq. 5).
    pub thermal_conductivity: Real,
    /// Total hemispherical emissivity of the surface, in (0, 1].
    pub emissivity: Real,
    /// Intra-particle porosity ε_p, in (0, 1) (paper Eqs 1, 4–8).
    pub porosity: Real,
    /// Tortuosity τ of the pore network, ≥ 1 (paper Eq. 7).
    pub tortuosity: Real,
    /// Mean pore diameter, m (> 0).
    pub pore_diameter: Real,
}

impl SolidMaterial {
    /// A material from values the case chooses, checked ([`Self::validate`]): nothing is
    /// inherited from a preset. (Start from [`Self::coke_table1`] only to mean the paper's coke.)
    ///
    /// ```
    /// use xdem_core::{ContactProperties, SolidMaterial, ThermalProperties};
    /// let glass = SolidMaterial::new(
    ///     "glass beads",
    ///     ContactProperties {
    ///         density: 2500.0,
    ///         youngs_modulus: 6.3e10,
    ///         poisson_ratio: 0.23,
    ///         restitution: 0.9,
    ///         friction: 0.3,
    ///         rolling_friction: 0.0,
    ///     },
    ///     ThermalProperties {
    ///         heat_capacity: 840.0,
    ///         thermal_conductivity: 1.0,
    ///         emissivity: 0.9,
    ///         porosity: 0.01,
    ///         tortuosity: 1.0,
    ///         pore_diameter: 1e-6,
    ///     },
    /// )?;
    /// assert_eq!(glass.friction, 0.3);
    /// # Ok::<(), xdem_core::CoreError>(())
    /// ```
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming the first property out of range and its value.
    pub fn new(
        name: impl Into<String>,
        contact: ContactProperties,
        thermal: ThermalProperties,
    ) -> Result<Self, CoreError> {
        let material = Self {
            name: name.into(),
            density: contact.density,
            youngs_modulus: contact.youngs_modulus,
            poisson_ratio: contact.poisson_ratio,
            friction: contact.friction,
            rolling_friction: contact.rolling_friction,
            restitution: contact.restitution,
            heat_capacity: thermal.heat_capacity,
            thermal_conductivity: thermal.thermal_conductivity,
            emissivity: thermal.emissivity,
            porosity: thermal.porosity,
            tortuosity: thermal.tortuosity,
            pore_diameter: thermal.pore_diameter,
        };
        material.validate()?;
        Ok(material)
    }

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
    fn new_takes_every_value_and_names_a_bad_one() {
        let contact = ContactProperties {
            density: 2500.0,
            youngs_modulus: 1e8,
            poisson_ratio: 0.25,
            restitution: 0.8,
            friction: 0.4,
            rolling_friction: 0.01,
        };
        let thermal = ThermalProperties {
            heat_capacity: 800.0,
            thermal_conductivity: 2.0,
            emissivity: 0.7,
            porosity: 0.1,
            tortuosity: 2.0,
            pore_diameter: 5e-6,
        };
        let m = SolidMaterial::new("sand", contact, thermal).unwrap();
        assert_eq!(
            (m.density, m.youngs_modulus, m.poisson_ratio, m.restitution),
            (2500.0, 1e8, 0.25, 0.8)
        );
        assert_eq!(
            (m.friction, m.rolling_friction, m.tortuosity),
            (0.4, 0.01, 2.0)
        );
        assert_eq!(
            (m.heat_capacity, m.emissivity, m.pore_diameter),
            (800.0, 0.7, 5e-6)
        );
        let bad = ContactProperties {
            restitution: Real::NAN,
            ..contact
        };
        let err = SolidMaterial::new("sand", bad, thermal).unwrap_err();
        assert!(matches!(err, CoreError::InvalidParameter { .. }), "{err:?}");
        assert!(
            err.to_string().contains("restitution") && err.to_string().contains("NaN"),
            "{err}"
        );
        let bad = ThermalProperties {
            porosity: 1.5,
            ..thermal
        };
        let err = SolidMaterial::new("sand", contact, bad).unwrap_err();
        assert!(
            err.to_string().contains("porosity") && err.to_string().contains("1.5"),
            "{err}"
        );
    }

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
