//! Linear spring–dashpot with a Coulomb-limited tangential spring (the paper's contact law,
//! Eqs 14–15; validation-data §6a).

use super::{ContactForce, ContactGeometry, ContactModel, TangentialSpring};
use crate::materials::PairParameters;
use xdem_core::{CoreError, Real, validate};

/// Linear spring–dashpot: F_n = k_n δ + c_n v_n with the damping set from the restitution,
/// c_n = −2 ln e √(m* k_n)/√(ln²e + π²) = −2β√(m* k_n) (validation-data §6a), and a tangential
/// spring k_t = ratio · k_n with damping c_t = ratio_c · c_n, limited by μ|F_n|.
///
/// With this law the restitution equals e exactly and the contact lasts t_c = π/ω_d with
/// ω_d = √(k_n/m* − (c_n/2m*)²).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LinearSpringDashpot {
    /// Normal stiffness k_n, N/m.
    pub normal_stiffness: Real,
    /// k_t / k_n; default 2/7 (LAMMPS `gran/hooke/history` default).
    pub tangential_stiffness_ratio: Real,
    /// c_t / c_n; default 0.5 (LAMMPS default γ_t = γ_n/2).
    pub tangential_damping_ratio: Real,
}

impl LinearSpringDashpot {
    /// A model with stiffness `normal_stiffness` N/m and the default ratios.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] if the stiffness is not positive.
    pub fn new(normal_stiffness: Real) -> Result<Self, CoreError> {
        validate::positive("normal_stiffness", normal_stiffness)?;
        Ok(Self {
            normal_stiffness,
            tangential_stiffness_ratio: 2.0 / 7.0,
            tangential_damping_ratio: 0.5,
        })
    }

    /// Normal damping coefficient c_n = −2β√(m* k_n), N s/m.
    #[inline]
    pub fn normal_damping(&self, pair: &PairParameters, effective_mass: Real) -> Real {
        -2.0 * pair.beta * (effective_mass * self.normal_stiffness).sqrt()
    }
}

impl ContactModel for LinearSpringDashpot {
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
        let cn = self.normal_damping(pair, geometry.effective_mass);
        let normal_force = self.normal_stiffness * geometry.overlap + cn * vn;
        let kt = self.tangential_stiffness_ratio * self.normal_stiffness;
        let ct = self.tangential_damping_ratio * cn;
        let (ft, tangential_loss) =
            history.update(&n, &vt, kt, ct, pair.friction * normal_force.max(0.0), dt);
        ContactForce {
            force: ft - n * normal_force,
            normal_force,
            normal_stiffness: self.normal_stiffness,
            dissipation: cn * vn * vn * dt + tangential_loss,
            ..Default::default()
        }
        .with_arm_torques(geometry)
    }

    fn elastic_energy(
        &self,
        _pair: &PairParameters,
        geometry: &ContactGeometry,
        history: &TangentialSpring,
    ) -> Real {
        0.5 * self.normal_stiffness * geometry.overlap.max(0.0).powi(2)
            + history.energy(self.tangential_stiffness_ratio * self.normal_stiffness)
    }
}
