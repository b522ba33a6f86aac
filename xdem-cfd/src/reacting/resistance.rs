//! Porous resistance of a packed bed: the Darcy and Forchheimer terms of paper Eq. 17 with the
//! permeability and drag coefficient of Eqs 20–21.

use xdem_core::Real;

/// How the packed bed resists the gas: the implicit momentum coefficient per unit volume
/// (kg/(m³·s)) such that the gas feels `−coefficient · u` (u the interstitial velocity).
///
/// A user's own law (e.g. Carman–Kozeny, a wall-corrected Ergun) plugs in by implementing this
/// trait and passing it to [`super::PorousReactingSolver::with_resistance`].
pub trait PorousResistance: Send + Sync {
    /// Implicit coefficient (kg/(m³·s)) at gas volume fraction `porosity` (–), density
    /// `density` (kg/m³), dynamic viscosity `viscosity` (Pa·s) and interstitial speed `speed`
    /// (m/s). Zero where there is no bed (porosity 1).
    fn coefficient(&self, porosity: Real, density: Real, viscosity: Real, speed: Real) -> Real;
}

/// Ergun's packed-bed resistance written as in paper Eq. 17:
/// `μ ε²/K + C ρ ε³ |u|` with `K = D_p² ε³ / (150 (1 − ε)²)` (Eq. 20) and
/// `C = 1.75 (1 − ε)/(D_p ε³)` (Eq. 21).
///
/// With the momentum equation's `−ε ∇p` this gives Ergun's pressure drop per length
/// `150 μ (1−ε)² u_s/(ε³ D_p²) + 1.75 ρ (1−ε) u_s²/(ε³ D_p)` for the superficial velocity
/// `u_s = ε u`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErgunResistance {
    /// Particle diameter D_p (m).
    pub particle_diameter: Real,
}

impl Default for ErgunResistance {
    /// The paper's coke spheres: D_p = 20 mm.
    fn default() -> Self {
        ErgunResistance {
            particle_diameter: 0.02,
        }
    }
}

impl ErgunResistance {
    /// Permeability K (m²) of Eq. 20; infinite at porosity 1.
    pub fn permeability(&self, porosity: Real) -> Real {
        let solid = 1.0 - porosity;
        self.particle_diameter.powi(2) * porosity.powi(3) / (150.0 * solid * solid)
    }

    /// Dimensionless-form drag coefficient C (1/m) of Eq. 21.
    pub fn drag_coefficient(&self, porosity: Real) -> Real {
        1.75 * (1.0 - porosity) / (self.particle_diameter * porosity.powi(3))
    }
}

impl PorousResistance for ErgunResistance {
    fn coefficient(&self, porosity: Real, density: Real, viscosity: Real, speed: Real) -> Real {
        let solid = 1.0 - porosity;
        if solid <= 0.0 {
            return 0.0;
        }
        // μ ε²/K written without dividing by K (finite as ε → 1).
        let darcy = viscosity * porosity.powi(2) * 150.0 * solid * solid
            / (self.particle_diameter.powi(2) * porosity.powi(3));
        let forchheimer = self.drag_coefficient(porosity) * density * porosity.powi(3) * speed;
        darcy + forchheimer
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn coefficient_reproduces_ergun_pressure_gradient() {
        let ergun = ErgunResistance {
            particle_diameter: 0.01,
        };
        let (porosity, density, viscosity, superficial) = (0.4, 1.2, 1.8e-5, 0.5);
        let interstitial = superficial / porosity;
        // −ε ∂p/∂x = coefficient · u  ⇒  −∂p/∂x = coefficient · u / ε.
        let gradient =
            ergun.coefficient(porosity, density, viscosity, interstitial) * interstitial / porosity;
        let solid: Real = 1.0 - porosity;
        let expected = 150.0 * viscosity * solid * solid * superficial
            / (porosity.powi(3) * 0.01_f64.powi(2))
            + 1.75 * density * solid * superficial.powi(2) / (porosity.powi(3) * 0.01);
        assert_relative_eq!(gradient, expected, max_relative = 1e-12);
        let k = ergun.permeability(porosity);
        assert_relative_eq!(
            viscosity * porosity * porosity / k,
            ergun.coefficient(porosity, density, viscosity, 0.0),
            max_relative = 1e-12
        );
        assert_eq!(ergun.coefficient(1.0, density, viscosity, 3.0), 0.0);
    }

    proptest::proptest! {
        #[test]
        fn resistance_is_positive_and_grows_with_speed_and_packing(
            porosity in 0.2f64..0.99,
            speed in 0.0f64..50.0,
            extra in 0.001f64..5.0,
        ) {
            let ergun = ErgunResistance::default();
            let a = ergun.coefficient(porosity, 1.2, 1.8e-5, speed);
            proptest::prop_assert!(a > 0.0);
            proptest::prop_assert!(ergun.coefficient(porosity, 1.2, 1.8e-5, speed + extra) > a);
            proptest::prop_assert!(ergun.coefficient(porosity * 0.99, 1.2, 1.8e-5, speed) > a);
        }
    }
}
