//! Hertz–Mindlin with Tsuji-type damping, as in LIGGGHTS `normal_model_hertz.h`
//! (validation-data §6c–6d).

use super::{ContactForce, ContactGeometry, ContactModel, TangentialSpring};
use crate::error::DemError;
use crate::materials::PairParameters;
use xdem_core::{CoreError, Real, validate};

/// √(5/6), the factor of the LIGGGHTS damping coefficients.
const SQRT_5_6: Real = 0.912_870_929_175_276_8;

/// Hertz normal force with Mindlin's no-slip tangential stiffness and restitution-set damping
/// (validation-data §6c):
///
/// - S_n = 2Y*√(R*δ), k_n = (4/3)Y*√(R*δ), so the elastic force is (4/3)Y*√R* δ^{3/2};
/// - k_t = S_t = 8G*√(R*δ);
/// - γ_n = −2√(5/6) β √(S_n m*), γ_t = −2√(5/6) β √(S_t m*) (times
///   [`HertzMindlin::tangential_damping_factor`]), β = ln e/√(ln²e + π²).
///
/// This is Tsuji's η = α√(m*K)δ^{1/4} with α = √5|β| (§6c–6d), which reproduces the set
/// restitution to four digits independently of the impact speed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HertzMindlin {
    /// Multiplies γ_t; 1 is LIGGGHTS' default, 0 switches tangential damping off.
    pub tangential_damping_factor: Real,
    /// Clip the normal force at zero (LAMMPS `pair granular` keyword `limit_damping`): near
    /// the end of a damped contact k_n δ + γ_n v_n turns attractive; with this set the normal
    /// force is max(k_n δ + γ_n v_n, 0), so the contact never pulls and the Coulomb limit
    /// never sees a negative load. Default false (as LIGGGHTS and LAMMPS without the keyword).
    #[serde(default)]
    pub limit_damping: bool,
}

impl Default for HertzMindlin {
    fn default() -> Self {
        Self {
            tangential_damping_factor: 1.0,
            limit_damping: false,
        }
    }
}

impl HertzMindlin {
    /// A law with the given tangential damping factor and `limit_damping` switch (see the
    /// fields).
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] if the factor is negative or not finite.
    pub fn new(tangential_damping_factor: Real, limit_damping: bool) -> Result<Self, CoreError> {
        validate::non_negative("tangential_damping_factor", tangential_damping_factor)?;
        Ok(Self {
            tangential_damping_factor,
            limit_damping,
        })
    }
}

impl ContactModel for HertzMindlin {
    type History = TangentialSpring;

    #[inline(always)]
    fn contact(
        &self,
        pair: &PairParameters,
        geometry: &ContactGeometry,
        history: &mut TangentialSpring,
        dt: Real,
    ) -> ContactForce {
        let n = geometry.normal;
        let vn = geometry.normal_velocity();
        let vt = geometry.relative_velocity - n * vn;
        let sqrt_rd = geometry.contact_radius;
        let sn = 2.0 * pair.effective_youngs_modulus * sqrt_rd;
        let kn = (2.0 / 3.0) * sn;
        let kt = 8.0 * pair.effective_shear_modulus * sqrt_rd;
        // γ = −2√(5/6) β √(S m*) with S_n = 2Y*√(R*δ), S_t = 8G*√(R*δ): one square root of
        // m*√(R*δ) serves both (√Y*, √G* are precomputed in the pair parameters).
        let root = (geometry.effective_mass * sqrt_rd).sqrt();
        let damping_prefactor = -2.0 * SQRT_5_6 * pair.beta * root;
        let gamma_n =
            damping_prefactor * std::f64::consts::SQRT_2 * pair.sqrt_effective_youngs_modulus;
        let gamma_t = damping_prefactor
            * self.tangential_damping_factor
            * (2.0 * std::f64::consts::SQRT_2)
            * pair.sqrt_effective_shear_modulus;
        let mut normal_force = kn * geometry.overlap + gamma_n * vn;
        let mut normal_dissipation = gamma_n * vn * vn * dt;
        if self.limit_damping && normal_force < 0.0 {
            // The dashpot may only cancel the spring: its force is then −k_n δ.
            normal_dissipation = -kn * geometry.overlap * vn * dt;
            normal_force = 0.0;
        }
        let (ft, tangential_loss) = history.update(
            &n,
            &vt,
            kt,
            gamma_t,
            pair.friction * normal_force.max(0.0),
            dt,
        );
        ContactForce {
            force: ft - n * normal_force,
            normal_force,
            normal_stiffness: kn,
            dissipation: normal_dissipation + tangential_loss,
            ..Default::default()
        }
        .with_arm_torques(geometry)
    }

    fn elastic_energy(
        &self,
        pair: &PairParameters,
        geometry: &ContactGeometry,
        history: &TangentialSpring,
    ) -> Real {
        let overlap = geometry.overlap.max(0.0);
        let sqrt_rd = (geometry.effective_radius * overlap).sqrt();
        // ∫ (4/3) Y* √R* δ^{3/2} dδ = (2/5) k_n δ².
        let kn = (4.0 / 3.0) * pair.effective_youngs_modulus * sqrt_rd;
        let kt = 8.0 * pair.effective_shear_modulus * sqrt_rd;
        0.4 * kn * overlap * overlap + history.energy(kt)
    }

    fn validate(&self) -> Result<(), DemError> {
        validate::non_negative("tangential_damping_factor", self.tangential_damping_factor)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::pair_geometry;
    use super::*;
    use approx::assert_relative_eq;
    use xdem_core::{SolidMaterial, Vec3};

    #[test]
    fn elastic_normal_force_is_hertz() {
        let mut m = SolidMaterial::coke_table1();
        m.youngs_modulus = 5e7;
        m.restitution = 1.0;
        let pair = PairParameters::from_materials(&m, &m);
        let g = pair_geometry(
            Vec3::zeros(),
            Vec3::new(0.0199, 0.0, 0.0),
            0.01,
            0.01,
            Vec3::zeros(),
            Vec3::zeros(),
            Vec3::zeros(),
            Vec3::zeros(),
            1.0,
            1.0,
        );
        let f = HertzMindlin::default().contact(&pair, &g, &mut Default::default(), 1e-5);
        let expected =
            4.0 / 3.0 * pair.effective_youngs_modulus * 0.005f64.sqrt() * 1e-4f64.powf(1.5);
        assert_relative_eq!(f.normal_force, expected, max_relative = 1e-12);
        assert_relative_eq!(
            f.force,
            Vec3::new(-expected, 0.0, 0.0),
            max_relative = 1e-12
        );
    }
}
