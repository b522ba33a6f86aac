//! Rolling resistance, added to any [`ContactModel`] through [`WithRolling`].
//!
//! Both variants act on the rolling part of the relative angular velocity,
//! ω_roll = (ωᵢ − ωⱼ) − ((ωᵢ − ωⱼ)·n) n (twisting excluded), and limit the torque to
//! μ_r R* |F_n| (Ai, Chen, Rotter & Ooi, *Powder Technol.* 206 (2011) 269–282).

use super::{ContactForce, ContactGeometry, ContactHistory, ContactModel};
use crate::materials::PairParameters;
use xdem_core::{CoreError, Mat3, Real, Vec3, validate};

/// A rolling-resistance law: a torque on `i` (and its opposite on `j`) from the contact state.
pub trait RollingResistance: Send + Sync {
    /// Per-contact state of the law.
    type History: ContactHistory;

    /// Rolling torque on `i`, N m, and the energy it dissipates in the step, J. `normal` is the
    /// output of the normal/tangential model for the same contact and step.
    fn rolling_torque(
        &self,
        pair: &PairParameters,
        geometry: &ContactGeometry,
        normal: &ContactForce,
        history: &mut Self::History,
        dt: Real,
    ) -> (Vec3, Real);

    /// Elastic energy stored in the rolling spring, J.
    fn elastic_energy(&self, history: &Self::History) -> Real;

    /// Checks the law's own parameters, naming the bad one (default: nothing to check).
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] naming the parameter and its value.
    fn validate(&self) -> Result<(), CoreError> {
        Ok(())
    }
}

/// The rolling part of ωᵢ − ωⱼ.
#[inline]
fn rolling_velocity(geometry: &ContactGeometry) -> Vec3 {
    let w = geometry.relative_angular_velocity;
    w - geometry.normal * w.dot(&geometry.normal)
}

/// No rolling resistance.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct NoRolling;

impl RollingResistance for NoRolling {
    type History = ();
    #[inline(always)]
    fn rolling_torque(
        &self,
        _: &PairParameters,
        _: &ContactGeometry,
        _: &ContactForce,
        _: &mut (),
        _: Real,
    ) -> (Vec3, Real) {
        (Vec3::zeros(), 0.0)
    }
    fn elastic_energy(&self, _: &()) -> Real {
        0.0
    }
}

/// Constant directional torque (Ai et al. model A, LIGGGHTS `rolling_friction cdt`):
/// τᵢ = −μ_r R* |F_n| ω_roll/|ω_roll|.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct ConstantDirectionalTorque;

impl RollingResistance for ConstantDirectionalTorque {
    type History = ();
    #[inline(always)]
    fn rolling_torque(
        &self,
        pair: &PairParameters,
        geometry: &ContactGeometry,
        normal: &ContactForce,
        _: &mut (),
        dt: Real,
    ) -> (Vec3, Real) {
        let w = rolling_velocity(geometry);
        let speed = w.norm();
        if speed <= Real::EPSILON * 1e-3 {
            return (Vec3::zeros(), 0.0);
        }
        let magnitude =
            pair.rolling_friction * geometry.effective_radius * normal.normal_force.abs();
        let torque = -w * (magnitude / speed);
        (torque, magnitude * speed * dt)
    }
    fn elastic_energy(&self, _: &()) -> Real {
        0.0
    }
}

/// Rolling spring state of [`ElasticPlasticRolling`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RollingSpring {
    /// Elastic rolling torque on `i`, N m.
    pub torque: Vec3,
    /// Rolling stiffness of the last step, N m/rad (for the energy).
    pub stiffness: Real,
}

impl Default for RollingSpring {
    #[inline]
    fn default() -> Self {
        Self {
            torque: Vec3::zeros(),
            stiffness: 0.0,
        }
    }
}

impl ContactHistory for RollingSpring {
    #[inline]
    fn rotate(&mut self, rotation: &Mat3) {
        self.torque = rotation * self.torque;
    }
}

/// Elastic–plastic spring–dashpot rolling resistance (Ai et al. model C, LIGGGHTS `epsd2`):
/// k_r = 2.25 k_n μ_r² R*², the spring torque grows by −k_r ω_roll dt and is capped at
/// μ_r R* |F_n|; below the cap a dashpot −C_r ω_roll acts, C_r = 2η_r√(I_r k_r) with
/// I_r = [1/(Iᵢ + mᵢrᵢ²) + 1/(Iⱼ + mⱼrⱼ²)]⁻¹, and the total torque is capped at μ_r R* |F_n|.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ElasticPlasticRolling {
    /// Rolling damping ratio η_r, dimensionless (Ai et al. use 0.3).
    pub damping_ratio: Real,
}

impl ElasticPlasticRolling {
    /// A law with damping ratio `damping_ratio`.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] if the ratio is negative or not finite.
    pub fn new(damping_ratio: Real) -> Result<Self, CoreError> {
        validate::non_negative("damping_ratio", damping_ratio)?;
        Ok(Self { damping_ratio })
    }
}

impl RollingResistance for ElasticPlasticRolling {
    type History = RollingSpring;

    fn validate(&self) -> Result<(), CoreError> {
        validate::non_negative("damping_ratio", self.damping_ratio)?;
        Ok(())
    }

    #[inline(always)]
    fn rolling_torque(
        &self,
        pair: &PairParameters,
        geometry: &ContactGeometry,
        normal: &ContactForce,
        history: &mut RollingSpring,
        dt: Real,
    ) -> (Vec3, Real) {
        let n = geometry.normal;
        let w = rolling_velocity(geometry);
        let r = geometry.effective_radius;
        let kr = 2.25 * normal.normal_stiffness * (pair.rolling_friction * r).powi(2);
        let limit = pair.rolling_friction * r * normal.normal_force.abs();
        // Keep the stored torque in the tangent plane, magnitude preserved.
        let old = history.torque;
        let mut spring = old - n * n.dot(&old);
        let (old2, new2) = (old.norm_squared(), spring.norm_squared());
        if new2 > 0.0 {
            spring *= (old2 / new2).sqrt();
        }
        let energy_before = if kr > 0.0 {
            0.5 * spring.norm_squared() / kr
        } else {
            0.0
        };
        spring -= w * (kr * dt);
        let mut torque = spring;
        if spring.norm_squared() > limit * limit {
            let s = spring.norm();
            spring *= limit / s;
            torque = spring;
        } else {
            let reduced_inertia = 1.0
                / (1.0 / (geometry.inertia_i + geometry.mass_i * geometry.radius_i.powi(2))
                    + 1.0 / (geometry.inertia_j + geometry.mass_j * geometry.radius_j.powi(2)));
            let damping = 2.0 * self.damping_ratio * (reduced_inertia * kr).sqrt();
            torque -= w * damping;
            // The dashpot never lifts the total past the plastic limit (as the Coulomb cap of
            // the tangential spring); otherwise a small rise of F_n that unloads the spring
            // would switch on a damping torque many times the limit in steady rolling.
            let total2 = torque.norm_squared();
            if total2 > limit * limit {
                torque *= limit / total2.sqrt();
            }
        }
        history.torque = spring;
        history.stiffness = kr;
        let energy_after = if kr > 0.0 {
            0.5 * spring.norm_squared() / kr
        } else {
            0.0
        };
        (
            torque,
            -torque.dot(&w) * dt - (energy_after - energy_before),
        )
    }
    fn elastic_energy(&self, history: &RollingSpring) -> Real {
        if history.stiffness > 0.0 {
            0.5 * history.torque.norm_squared() / history.stiffness
        } else {
            0.0
        }
    }
}

/// A contact model `M` with rolling resistance `R` added: the rolling torque goes to `i` and
/// its opposite to `j`, so the pair's angular momentum balance is kept.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct WithRolling<M, R> {
    /// The normal/tangential law.
    pub model: M,
    /// The rolling law.
    pub rolling: R,
}

impl<M: ContactModel, R: RollingResistance> ContactModel for WithRolling<M, R> {
    type History = (M::History, R::History);

    #[inline(always)]
    fn contact(
        &self,
        pair: &PairParameters,
        geometry: &ContactGeometry,
        history: &mut Self::History,
        dt: Real,
    ) -> ContactForce {
        let mut out = self.model.contact(pair, geometry, &mut history.0, dt);
        let (torque, loss) = self
            .rolling
            .rolling_torque(pair, geometry, &out, &mut history.1, dt);
        out.torque_i += torque;
        out.torque_j -= torque;
        out.dissipation += loss;
        out
    }

    fn elastic_energy(
        &self,
        pair: &PairParameters,
        geometry: &ContactGeometry,
        history: &Self::History,
    ) -> Real {
        self.model.elastic_energy(pair, geometry, &history.0)
            + self.rolling.elastic_energy(&history.1)
    }

    fn critical_times(
        &self,
        particles: &crate::particles::ParticleSet,
        materials: &crate::materials::MaterialTable,
        limits: &crate::timestep::TimeStepLimits,
    ) -> Result<Vec<crate::timestep::CriticalTime>, crate::error::DemError> {
        // The rolling spring is derived from the normal stiffness (k_r ∝ k_n μ_r² R*²), so the
        // normal law's limits govern.
        self.model.critical_times(particles, materials, limits)
    }

    fn validate(&self) -> Result<(), crate::error::DemError> {
        self.model.validate()?;
        self.rolling.validate()?;
        Ok(())
    }
}
