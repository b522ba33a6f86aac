//! Linear spring–dashpot with a Coulomb-limited tangential spring (the paper's contact law,
//! Eqs 14–15; validation-data §6a).

use super::{ContactForce, ContactGeometry, ContactModel, TangentialSpring};
use crate::error::DemError;
use crate::materials::{MaterialTable, PairParameters};
use crate::particles::ParticleSet;
use crate::timestep::{CriticalTime, TimeStepLimits};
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
    /// Clip the normal force at zero (LAMMPS `pair granular` keyword `limit_damping`): near
    /// the end of a damped contact k_n δ + c_n v_n turns attractive; with this set the normal
    /// force is max(k_n δ + c_n v_n, 0), so the contact never pulls and the Coulomb limit
    /// never sees a negative load. Default false (the force as written, as LAMMPS without the
    /// keyword).
    #[serde(default)]
    pub limit_damping: bool,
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
            limit_damping: false,
        })
    }

    /// The same law with [`LinearSpringDashpot::limit_damping`] set to `limit`.
    pub fn with_limit_damping(mut self, limit: bool) -> Self {
        self.limit_damping = limit;
        self
    }

    /// Duration of a contact of effective mass `effective_mass` (kg) with restitution
    /// parameter β ([`PairParameters::beta`]): t_c = π/ω_d, ω_d = √(k_n/m* (1 − β²))
    /// (from ω_d = √(k_n/m* − (c_n/2m*)²) with c_n = −2β√(m* k_n)), s.
    pub fn contact_time(&self, effective_mass: Real, beta: Real) -> Real {
        std::f64::consts::PI / (self.normal_stiffness / effective_mass * (1.0 - beta * beta)).sqrt()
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
        let mut normal_force = self.normal_stiffness * geometry.overlap + cn * vn;
        let mut normal_dissipation = cn * vn * vn * dt;
        if self.limit_damping && normal_force < 0.0 {
            // The dashpot may only cancel the spring: its force is then −k_n δ.
            normal_dissipation = -self.normal_stiffness * geometry.overlap * vn * dt;
            normal_force = 0.0;
        }
        let kt = self.tangential_stiffness_ratio * self.normal_stiffness;
        let ct = self.tangential_damping_ratio * cn;
        let (ft, tangential_loss) =
            history.update(&n, &vt, kt, ct, pair.friction * normal_force.max(0.0), dt);
        ContactForce {
            force: ft - n * normal_force,
            normal_force,
            normal_stiffness: self.normal_stiffness,
            dissipation: normal_dissipation + tangential_loss,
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

    /// The law's own contact time ("linear contact", fraction
    /// [`TimeStepLimits::hertz_fraction`]) for two equal smallest particles (m* = m/2; a wall
    /// contact, m* = m, lasts longer), with β of the particle's own material pair. The
    /// materials' Young's moduli do not enter.
    fn critical_times(
        &self,
        particles: &ParticleSet,
        materials: &MaterialTable,
        limits: &TimeStepLimits,
    ) -> Result<Vec<CriticalTime>, DemError> {
        let mut time = Real::INFINITY;
        for k in 0..particles.len() {
            if !particles.flags()[k].is_active() {
                continue;
            }
            let material = particles.material_ids()[k];
            materials.check_id(material)?;
            let beta = materials.pair(material, material).beta;
            time = time.min(self.contact_time(0.5 * particles.masses()[k], beta));
        }
        Ok(vec![CriticalTime {
            criterion: "linear contact",
            time,
            fraction: limits.hertz_fraction,
        }])
    }

    fn validate(&self) -> Result<(), DemError> {
        validate::positive("normal_stiffness", self.normal_stiffness)?;
        validate::non_negative(
            "tangential_stiffness_ratio",
            self.tangential_stiffness_ratio,
        )?;
        validate::non_negative("tangential_damping_ratio", self.tangential_damping_ratio)?;
        Ok(())
    }
}
