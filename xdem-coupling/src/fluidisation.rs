//! Minimum fluidisation velocity U_mf: from the Ergun balance, from the Wen–Yu family of
//! correlations, and from any [`DragLaw`]'s bed force balance.
//!
//! # Ergun balance (Kunii & Levenspiel 1991)
//!
//! At incipient fluidisation the frictional pressure drop carries the buoyant bed weight,
//! ΔP/L = (1 − ε_mf)(ρ_p − ρ_f) g; with Ergun's ΔP/L this is
//!
//! ```text
//! 1.75/(ε³ φ) Re_mf² + 150 (1−ε)/(ε³ φ²) Re_mf = Ar,   Ar = ρ_f (ρ_p − ρ_f) g d³/μ²,
//! Re_mf = ρ_f d U_mf / μ                                   (validation-data §3)
//! ```
//!
//! # Correlations
//!
//! Re_mf = √(a1² + a2 Ar) − a1 (Kunii & Levenspiel 1991, Table 4); Wen & Yu (1966):
//! a1 = 33.7, a2 = 0.0408.
//!
//! # Drag-law bed balance
//!
//! For a fixed bed of voidage ε with superficial velocity U, every particle sees the slip U/ε.
//! Summing the gas and particle momentum balances (drag β_p slip on each of the n = (1−ε)/V_p
//! particles per volume, the pressure-gradient force −V_p ∇p and gravity) gives
//! −dp/dz = (1−ε) ρ_p g + ε ρ_f g, and then on each particle
//!
//! ```text
//! β_p(U/ε) · U/ε = ε · (ρ_p − ρ_f) V_p g,
//! ```
//!
//! i.e. Σ β_p slip over the bed = ε · (bed weight − hydrostatic buoyancy). The factor ε appears
//! because in the model-A split used here the pressure-gradient force −V_p ∇p carries the
//! share (1 − ε) of the frictional pressure drop. For the Ergun law this reproduces the Ergun
//! balance above exactly.

use crate::drag::{DragInput, DragLaw};
use crate::{CouplingError, bracketing};
use std::f64::consts::PI;
use xdem_core::{CoreError, Real, validate};

/// A bed of identical particles at incipient fluidisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FluidisationCase {
    /// Volume-equivalent particle diameter d, m.
    pub diameter: Real,
    /// Particle density ρ_p, kg/m³ (> gas density).
    pub particle_density: Real,
    /// Gas density ρ_f, kg/m³.
    pub gas_density: Real,
    /// Gas dynamic viscosity μ_f, Pa s.
    pub gas_viscosity: Real,
    /// Magnitude of gravity g, m/s².
    pub gravity: Real,
    /// Bed voidage at minimum fluidisation ε_mf, in (0, 1).
    pub voidage: Real,
    /// Particle sphericity φ, in (0, 1].
    pub sphericity: Real,
}

impl Default for FluidisationCase {
    /// Sand (2650 kg/m³, 0.5 mm, spheres) in air (1.2 kg/m³, 1.8e-5 Pa s), g = 9.81 m/s²,
    /// ε_mf = 0.4 — the conditions of validation-data §3.
    fn default() -> Self {
        Self {
            diameter: 5e-4,
            particle_density: 2650.0,
            gas_density: 1.2,
            gas_viscosity: 1.8e-5,
            gravity: 9.81,
            voidage: 0.4,
            sphericity: 1.0,
        }
    }
}

impl FluidisationCase {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), CouplingError> {
        validate::positive("diameter", self.diameter)?;
        validate::positive("gas_density", self.gas_density)?;
        validate::positive("gas_viscosity", self.gas_viscosity)?;
        validate::positive("gravity", self.gravity)?;
        validate::open_interval("voidage", self.voidage, 0.0, 1.0)?;
        validate::left_open_interval("sphericity", self.sphericity, 0.0, 1.0)?;
        if !(self.particle_density.is_finite() && self.particle_density > self.gas_density) {
            return Err(CoreError::invalid(
                "particle_density",
                self.particle_density,
                format!("a finite value > the gas density {}", self.gas_density),
            )
            .into());
        }
        Ok(())
    }

    /// Archimedes number Ar = ρ_f (ρ_p − ρ_f) g d³ / μ².
    pub fn archimedes_number(&self) -> Real {
        self.gas_density
            * (self.particle_density - self.gas_density)
            * self.gravity
            * self.diameter.powi(3)
            / (self.gas_viscosity * self.gas_viscosity)
    }

    /// The superficial velocity (m/s) of particle Reynolds number `reynolds` = ρ_f d U/μ.
    pub fn velocity_of_reynolds(&self, reynolds: Real) -> Real {
        reynolds * self.gas_viscosity / (self.gas_density * self.diameter)
    }
}

/// Minimum fluidisation as Reynolds number and superficial velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MinimumFluidisation {
    /// Archimedes number of the case.
    pub archimedes: Real,
    /// Re_mf = ρ_f d U_mf / μ.
    pub reynolds: Real,
    /// U_mf, superficial gas velocity, m/s.
    pub velocity: Real,
}

/// U_mf from the Ergun balance with the case's ε_mf and φ.
pub fn umf_ergun(case: &FluidisationCase) -> Result<MinimumFluidisation, CouplingError> {
    case.validate()?;
    let porosity = case.voidage;
    let phi = case.sphericity;
    let a = 1.75 / (porosity.powi(3) * phi);
    let b = 150.0 * (1.0 - porosity) / (porosity.powi(3) * phi * phi);
    let archimedes = case.archimedes_number();
    // Positive root of a Re² + b Re − Ar = 0, written without cancellation.
    let reynolds = 2.0 * archimedes / (b + (b * b + 4.0 * a * archimedes).sqrt());
    Ok(MinimumFluidisation {
        archimedes,
        reynolds,
        velocity: case.velocity_of_reynolds(reynolds),
    })
}

/// The constants of a correlation Re_mf = √(a1² + a2 Ar) − a1 (Kunii & Levenspiel 1991,
/// Table 4, validation-data §3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UmfCorrelation {
    /// a1, dimensionless.
    pub a1: Real,
    /// a2, dimensionless.
    pub a2: Real,
}

impl UmfCorrelation {
    /// Wen & Yu (1966): a1 = 33.7, a2 = 0.0408.
    pub const WEN_YU: Self = Self {
        a1: 33.7,
        a2: 0.0408,
    };
    /// Richardson: a1 = 25.7, a2 = 0.0365.
    pub const RICHARDSON: Self = Self {
        a1: 25.7,
        a2: 0.0365,
    };
    /// Saxena & Vogel: a1 = 25.3, a2 = 0.0571.
    pub const SAXENA_VOGEL: Self = Self {
        a1: 25.3,
        a2: 0.0571,
    };
    /// Babu et al.: a1 = 25.3, a2 = 0.0651.
    pub const BABU: Self = Self {
        a1: 25.3,
        a2: 0.0651,
    };
    /// Grace: a1 = 27.2, a2 = 0.0408.
    pub const GRACE: Self = Self {
        a1: 27.2,
        a2: 0.0408,
    };
    /// Chitester et al.: a1 = 28.7, a2 = 0.0494.
    pub const CHITESTER: Self = Self {
        a1: 28.7,
        a2: 0.0494,
    };
}

impl Default for UmfCorrelation {
    /// [`UmfCorrelation::WEN_YU`].
    fn default() -> Self {
        Self::WEN_YU
    }
}

/// U_mf from a correlation of the Wen–Yu family (uses d, densities, μ and g of the case; ε_mf
/// and φ are implicit in the constants).
pub fn umf_correlation(
    correlation: &UmfCorrelation,
    case: &FluidisationCase,
) -> Result<MinimumFluidisation, CouplingError> {
    case.validate()?;
    validate::positive("a1", correlation.a1)?;
    validate::positive("a2", correlation.a2)?;
    let archimedes = case.archimedes_number();
    let (a1, a2) = (correlation.a1, correlation.a2);
    // √(a1² + a2 Ar) − a1 without cancellation at small Ar.
    let reynolds = a2 * archimedes / ((a1 * a1 + a2 * archimedes).sqrt() + a1);
    Ok(MinimumFluidisation {
        archimedes,
        reynolds,
        velocity: case.velocity_of_reynolds(reynolds),
    })
}

/// U_mf from `law`'s bed force balance β_p(U/ε) U/ε = ε (ρ_p − ρ_f) V_p g (see the module docs),
/// solved by bracketing and bisection to 1e-13 relative.
pub fn umf_from_drag_law<L: DragLaw + ?Sized>(
    law: &L,
    case: &FluidisationCase,
) -> Result<MinimumFluidisation, CouplingError> {
    case.validate()?;
    let porosity = case.voidage;
    let volume = PI * case.diameter.powi(3) / 6.0;
    let supported = porosity * (case.particle_density - case.gas_density) * volume * case.gravity;
    let first_guess = umf_ergun(case)?.velocity;
    let velocity =
        bracketing::positive_root("minimum fluidisation velocity", first_guess, 1e-13, |u| {
            let slip = u / porosity;
            let input = DragInput {
                diameter: case.diameter,
                gas_volume_fraction: porosity,
                slip_speed: slip,
                gas_density: case.gas_density,
                gas_viscosity: case.gas_viscosity,
                sphericity: case.sphericity,
            };
            Ok(law.coefficient(&input)? * slip - supported)
        })?;
    Ok(MinimumFluidisation {
        archimedes: case.archimedes_number(),
        reynolds: case.gas_density * case.diameter * velocity / case.gas_viscosity,
        velocity,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drag::Ergun;
    use approx::assert_relative_eq;

    #[test]
    fn ergun_law_balance_equals_the_ergun_equation() {
        for (d, phi) in [(1e-4, 1.0), (1e-3, 1.0), (3e-3, 0.7)] {
            let case = FluidisationCase {
                diameter: d,
                sphericity: phi,
                ..FluidisationCase::default()
            };
            let from_law = umf_from_drag_law(&Ergun, &case).unwrap();
            let from_equation = umf_ergun(&case).unwrap();
            assert_relative_eq!(
                from_law.velocity,
                from_equation.velocity,
                max_relative = 1e-11
            );
        }
    }

    #[test]
    fn limiting_forms() {
        // Small Re: U_mf = d² (ρp − ρf) g /(150 μ) · ε³ φ² /(1 − ε).
        let case = FluidisationCase {
            diameter: 2e-5,
            ..FluidisationCase::default()
        };
        let small = d2_limit(&case);
        assert_relative_eq!(
            umf_ergun(&case).unwrap().velocity,
            small,
            max_relative = 1e-3
        );
        // Large Re: U_mf = √(d (ρp − ρf) g ε³ φ /(1.75 ρf)).
        let case = FluidisationCase {
            diameter: 0.2,
            ..FluidisationCase::default()
        };
        let large = (case.diameter
            * (case.particle_density - case.gas_density)
            * case.gravity
            * case.voidage.powi(3)
            / (1.75 * case.gas_density))
            .sqrt();
        assert_relative_eq!(
            umf_ergun(&case).unwrap().velocity,
            large,
            max_relative = 1e-2
        );
    }

    fn d2_limit(case: &FluidisationCase) -> Real {
        case.diameter.powi(2) * (case.particle_density - case.gas_density) * case.gravity
            / (150.0 * case.gas_viscosity)
            * case.voidage.powi(3)
            / (1.0 - case.voidage)
    }
}
