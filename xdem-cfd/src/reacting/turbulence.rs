//! Standard k–ε turbulence (Launder & Spalding 1974) with wall functions, for the porous gas.
//!
//! In the porous form every term carries ε_f (here `porosity`), as in Eqs 16–19:
//!
//! - `∂(ε ρ k)/∂t + ∇·(φ k) − ∇·(ε (μ + μ_t/σ_k) ∇k) = ε G − ε ρ ϵ − ⅔ ε ρ (∇·u) k`
//! - `∂(ε ρ ϵ)/∂t + ∇·(φ ϵ) − ∇·(ε (μ + μ_t/σ_ϵ) ∇ϵ) = ε (C₁ G − C₂ ρ ϵ) ϵ/k − ⅔ C₁ ε ρ (∇·u) ϵ`
//! - `μ_t = ρ C_μ k²/ϵ`, `G = μ_t (dev(∇u + ∇uᵀ) : ∇u)`.
//!
//! Walls (OpenFOAM's `kqRWallFunction`, `epsilonWallFunction`, `nutkWallFunction`): k has zero
//! gradient; in wall cells ϵ is fixed to `C_μ^¾ k^{3/2}/(κ y)` and G replaced by
//! `(μ + μ_t,w) |∂u/∂n|_w C_μ^¼ √k/(κ y)` (averaged over the cell's wall faces); the wall
//! viscosity is `μ_t,w = μ (κ y⁺/ln(E y⁺) − 1)` for `y⁺ = C_μ^¼ √k y/ν` above the laminar
//! sublayer edge `y⁺_lam` (`y⁺_lam = ln(E y⁺_lam)/κ`, 11.53), zero below.

use xdem_core::Real;

/// Constants and inlet values of the standard k–ε model.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct KEpsilonParams {
    /// C_μ (–).
    pub c_mu: Real,
    /// C₁ (–).
    pub c1: Real,
    /// C₂ (–).
    pub c2: Real,
    /// σ_k (–).
    pub sigma_k: Real,
    /// σ_ϵ (–).
    pub sigma_epsilon: Real,
    /// von Kármán constant κ (–).
    pub kappa: Real,
    /// Log-law constant E (–).
    pub e: Real,
    /// Turbulent Prandtl number for the enthalpy flux (–).
    pub prandtl_turbulent: Real,
    /// Turbulent Schmidt number for the species fluxes (–).
    pub schmidt_turbulent: Real,
    /// Turbulence intensity I of the gas entering through inlets: `k = 1.5 (I |u|)²` (–);
    /// the paper's 3 %.
    pub inlet_intensity: Real,
    /// Mixing length of the inlet turbulence: `ϵ = C_μ^¾ k^{3/2}/l` (m).
    pub inlet_mixing_length: Real,
    /// Initial k in the domain (m²/s²).
    pub initial_k: Real,
    /// Initial ϵ in the domain (m²/s³).
    pub initial_epsilon: Real,
}

impl Default for KEpsilonParams {
    /// Launder–Spalding constants C_μ = 0.09, C₁ = 1.44, C₂ = 1.92, σ_k = 1, σ_ϵ = 1.3;
    /// κ = 0.41, E = 9.8; Pr_t = 0.85, Sc_t = 0.7; 3 % inlet intensity with a 10 mm mixing
    /// length; initial k = 10⁻⁴ m²/s², ϵ = 10⁻⁵ m²/s³.
    fn default() -> Self {
        KEpsilonParams {
            c_mu: 0.09,
            c1: 1.44,
            c2: 1.92,
            sigma_k: 1.0,
            sigma_epsilon: 1.3,
            kappa: 0.41,
            e: 9.8,
            prandtl_turbulent: 0.85,
            schmidt_turbulent: 0.7,
            inlet_intensity: 0.03,
            inlet_mixing_length: 0.01,
            initial_k: 1e-4,
            initial_epsilon: 1e-5,
        }
    }
}

impl KEpsilonParams {
    /// y⁺ at the edge of the viscous sublayer, where the linear and log laws meet:
    /// `y⁺ = ln(E y⁺)/κ` by fixed-point iteration (11.53 for κ = 0.41, E = 9.8).
    pub fn y_plus_laminar(&self) -> Real {
        let mut y = 11.0;
        for _ in 0..20 {
            y = (self.e * y).max(1.0).ln() / self.kappa;
        }
        y
    }

    /// Inlet k (m²/s²) for a speed (m/s).
    pub fn inlet_k(&self, speed: Real) -> Real {
        1.5 * (self.inlet_intensity * speed).powi(2)
    }

    /// Inlet ϵ (m²/s³) for an inlet k (m²/s²).
    pub fn inlet_epsilon(&self, k: Real) -> Real {
        self.c_mu.powf(0.75) * k.powf(1.5) / self.inlet_mixing_length
    }

    /// Wall turbulent viscosity μ_t,w (Pa·s) for a wall-cell k (m²/s²), wall distance `y` (m),
    /// laminar viscosity `mu` (Pa·s) and density `rho` (kg/m³).
    pub fn wall_viscosity(&self, k: Real, y: Real, mu: Real, rho: Real, y_plus_lam: Real) -> Real {
        let y_plus = self.c_mu.powf(0.25) * k.max(0.0).sqrt() * y * rho / mu;
        if y_plus > y_plus_lam {
            mu * (y_plus * self.kappa / (self.e * y_plus).ln() - 1.0)
        } else {
            0.0
        }
    }

    /// Checks the constants are positive.
    pub fn validate(&self) -> Result<(), xdem_core::CoreError> {
        use xdem_core::validate::{non_negative, positive};
        positive("c_mu", self.c_mu)?;
        positive("c1", self.c1)?;
        positive("c2", self.c2)?;
        positive("sigma_k", self.sigma_k)?;
        positive("sigma_epsilon", self.sigma_epsilon)?;
        positive("kappa", self.kappa)?;
        positive("e", self.e)?;
        positive("prandtl_turbulent", self.prandtl_turbulent)?;
        positive("schmidt_turbulent", self.schmidt_turbulent)?;
        non_negative("inlet_intensity", self.inlet_intensity)?;
        positive("inlet_mixing_length", self.inlet_mixing_length)?;
        positive("initial_k", self.initial_k)?;
        positive("initial_epsilon", self.initial_epsilon)?;
        Ok(())
    }
}

/// Which turbulence model the gas uses.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub enum TurbulenceModel {
    /// No model: μ_eff = μ.
    #[default]
    Laminar,
    /// Standard k–ε with wall functions.
    KEpsilon(KEpsilonParams),
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn laminar_sublayer_edge_is_openfoams() {
        let p = KEpsilonParams::default();
        let y = p.y_plus_laminar();
        assert_relative_eq!(y, (p.e * y).ln() / p.kappa, max_relative = 1e-10);
        assert!((y - 11.53).abs() < 0.01, "{y}");
    }

    #[test]
    fn wall_viscosity_gives_log_law_shear() {
        // In the log layer τ_w = (μ + μ_t,w) u_P / y must equal ρ u_τ² when u_P follows the
        // log law and k = u_τ²/√C_μ.
        let p = KEpsilonParams::default();
        let (rho, mu, u_tau, y) = (1.2, 1.8e-5, 0.5, 0.002);
        let k = u_tau * u_tau / p.c_mu.sqrt();
        let y_plus = rho * u_tau * y / mu;
        let u_p = u_tau * (p.e * y_plus).ln() / p.kappa;
        let mu_w = p.wall_viscosity(k, y, mu, rho, p.y_plus_laminar());
        assert_relative_eq!(
            (mu + mu_w) * u_p / y,
            rho * u_tau * u_tau,
            max_relative = 1e-10
        );
    }
}
