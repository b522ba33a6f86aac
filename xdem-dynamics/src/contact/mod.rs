//! Contact laws: the [`ContactModel`] seam and the models xdem ships.
//!
//! A contact is described by a [`ContactGeometry`] (computed by the pipeline for particle pairs
//! and particle–wall pairs alike) and a per-contact history of the model's own type. The model
//! returns a [`ContactForce`]: the force on particle `i` (the force on `j` is its negative), the
//! torques on both bodies, and the energy dissipated in the step.
//!
//! Sign conventions, used by every model:
//! - [`ContactGeometry::normal`] is the unit vector from `i` towards `j` (towards the wall);
//! - [`ContactGeometry::relative_velocity`] is the velocity of `i`'s material point at the
//!   contact relative to `j`'s, so `relative_velocity · normal > 0` means approach;
//! - a repulsive normal force is a positive [`ContactForce::normal_force`] and pushes `i`
//!   along `−normal`.
//!
//! A model written in another crate plugs in by implementing [`ContactModel`]; the pipeline is
//! generic over it, so there is no dynamic dispatch in the force loop.

mod hertz_mindlin;
mod linear;
mod rolling;
mod tangential;

pub use hertz_mindlin::HertzMindlin;
pub use linear::LinearSpringDashpot;
pub use rolling::{
    ConstantDirectionalTorque, ElasticPlasticRolling, NoRolling, RollingResistance, RollingSpring,
    WithRolling,
};
pub use tangential::TangentialSpring;

use crate::error::DemError;
use crate::materials::{MaterialTable, PairParameters};
use crate::particles::ParticleSet;
use crate::timestep::{CriticalTime, TimeStepLimits};
use xdem_core::{Mat3, Real, Vec3};

/// Geometry and kinematics of one contact, as seen from body `i`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactGeometry {
    /// Unit normal from `i` towards `j` (or towards the wall).
    pub normal: Vec3,
    /// Overlap δ = rᵢ + rⱼ − |xⱼ − xᵢ| (wall: rᵢ − distance), m; > 0 in contact.
    pub overlap: Real,
    /// Velocity of `i`'s contact point minus that of `j`:
    /// (vᵢ + ωᵢ × aᵢ) − (vⱼ + ωⱼ × aⱼ), m/s.
    pub relative_velocity: Vec3,
    /// ωᵢ − ωⱼ, rad/s (the wall's angular velocity is zero).
    pub relative_angular_velocity: Vec3,
    /// Effective radius R* = rᵢrⱼ/(rᵢ + rⱼ) (wall: rᵢ), m.
    pub effective_radius: Real,
    /// Effective mass m* = mᵢmⱼ/(mᵢ + mⱼ) (wall: mᵢ), kg.
    pub effective_mass: Real,
    /// Radius of the Hertzian contact circle a = √(R* max(δ, 0)), m (computed with the
    /// distance, ahead of the law, so the law's own square roots need not wait for it).
    pub contact_radius: Real,
    /// Arm from `i`'s centre to the contact point, m.
    pub arm_i: Vec3,
    /// Arm from `j`'s centre to the contact point, m (zero for a wall).
    pub arm_j: Vec3,
    /// Radius of `i`, m.
    pub radius_i: Real,
    /// Radius of `j`, m (infinite for a wall).
    pub radius_j: Real,
    /// Mass of `i`, kg.
    pub mass_i: Real,
    /// Mass of `j`, kg (infinite for a wall).
    pub mass_j: Real,
    /// Moment of inertia of `i`, kg m².
    pub inertia_i: Real,
    /// Moment of inertia of `j`, kg m² (infinite for a wall).
    pub inertia_j: Real,
}

impl ContactGeometry {
    /// Normal component of the relative velocity, m/s (> 0 approaching).
    #[inline]
    pub fn normal_velocity(&self) -> Real {
        self.relative_velocity.dot(&self.normal)
    }

    /// Tangential part of the relative velocity at the contact point, m/s.
    #[inline]
    pub fn tangential_velocity(&self) -> Vec3 {
        self.relative_velocity - self.normal * self.normal_velocity()
    }
}

/// What a contact model returns for one contact and one step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactForce {
    /// Total contact force on `i`, N; `j` receives `−force`.
    pub force: Vec3,
    /// Torque on `i` about its centre, N m.
    pub torque_i: Vec3,
    /// Torque on `j` about its centre, N m.
    pub torque_j: Vec3,
    /// Signed magnitude of the normal force, N (> 0 repulsive).
    pub normal_force: Real,
    /// Secant normal stiffness F_n,elastic/δ, N/m (used by rolling models and time-step checks).
    pub normal_stiffness: Real,
    /// Energy dissipated by the contact during this step (damping, sliding), J.
    pub dissipation: Real,
}

impl ContactForce {
    /// Torques from a force applied at the contact point: τᵢ = aᵢ × F, τⱼ = aⱼ × (−F).
    #[inline]
    pub fn with_arm_torques(mut self, geometry: &ContactGeometry) -> Self {
        self.torque_i = geometry.arm_i.cross(&self.force);
        self.torque_j = -geometry.arm_j.cross(&self.force);
        self
    }
}

/// Per-contact memory of a model (tangential spring, rolling spring), stored next to the
/// neighbour list and carried across rebuilds, keyed by particle ids.
pub trait ContactHistory: Copy + Default + Send + Sync + std::fmt::Debug + PartialEq {
    /// Rotates the stored vectors with the frame of body `i` (used when `i` re-enters through a
    /// rotational cyclic boundary).
    fn rotate(&mut self, rotation: &Mat3);
}

impl ContactHistory for () {
    fn rotate(&mut self, _rotation: &Mat3) {}
}

impl<A: ContactHistory, B: ContactHistory> ContactHistory for (A, B) {
    fn rotate(&mut self, rotation: &Mat3) {
        self.0.rotate(rotation);
        self.1.rotate(rotation);
    }
}

/// A contact law (paper Eqs 14–15 in its linear form; Hertz–Mindlin and user laws likewise).
///
/// `contact` is called once per overlapping contact per step; when a contact opens the pipeline
/// resets its history to `Default`.
pub trait ContactModel: Send + Sync {
    /// Per-contact state (e.g. the tangential spring elongation).
    type History: ContactHistory;

    /// Force and torques for a contact with `overlap > 0`, advancing `history` by `dt` seconds.
    fn contact(
        &self,
        pair: &PairParameters,
        geometry: &ContactGeometry,
        history: &mut Self::History,
        dt: Real,
    ) -> ContactForce;

    /// Elastic energy stored in the contact, J (normal, tangential and rolling springs).
    fn elastic_energy(
        &self,
        pair: &PairParameters,
        geometry: &ContactGeometry,
        history: &Self::History,
    ) -> Real;

    /// The stability limits of this law for `particles`: critical times with the admissible
    /// fraction of each, checked in order by the pipeline at the first step and whenever the
    /// particle count or `dt` changes (see [`crate::timestep::check_model_time_step`]).
    ///
    /// The default is the material-based estimate, which knows nothing of the law: the
    /// Rayleigh time of the smallest particle and the Hertz impact time of two equal smallest
    /// particles from the materials' Young's moduli
    /// ([`crate::timestep::material_critical_times`]). A law with its own stiffness (a linear
    /// spring) should report its own contact time instead, so that a soft law is not refused
    /// at a step safe for it, nor a stiff one accepted at a step that is not.
    ///
    /// # Errors
    /// [`DemError::UnknownMaterial`] for a bad material index (default); a law's own
    /// estimate may return any [`DemError`].
    fn critical_times(
        &self,
        particles: &ParticleSet,
        materials: &MaterialTable,
        limits: &TimeStepLimits,
    ) -> Result<Vec<CriticalTime>, DemError> {
        crate::timestep::material_critical_times(particles, materials, limits)
    }

    /// Checks the law's own parameters (finite, in range), naming the bad one; called by the
    /// pipeline before every run. The default accepts everything (a law without parameters).
    ///
    /// # Errors
    /// [`DemError::Core`] naming the parameter and its value.
    fn validate(&self) -> Result<(), DemError> {
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod test_support {
    use super::*;

    /// Geometry of two spheres with given state; `i` at `xi`, `j` at `xj`.
    #[allow(clippy::too_many_arguments)]
    pub fn pair_geometry(
        xi: Vec3,
        xj: Vec3,
        ri: Real,
        rj: Real,
        vi: Vec3,
        vj: Vec3,
        wi: Vec3,
        wj: Vec3,
        mi: Real,
        mj: Real,
    ) -> ContactGeometry {
        let d = xj - xi;
        let dist = d.norm();
        let normal = d / dist;
        let overlap = ri + rj - dist;
        let arm_i = normal * (ri - 0.5 * overlap);
        let arm_j = -normal * (rj - 0.5 * overlap);
        ContactGeometry {
            normal,
            overlap,
            relative_velocity: vi + wi.cross(&arm_i) - vj - wj.cross(&arm_j),
            relative_angular_velocity: wi - wj,
            effective_radius: ri * rj / (ri + rj),
            effective_mass: mi * mj / (mi + mj),
            contact_radius: (ri * rj / (ri + rj) * overlap.max(0.0)).sqrt(),
            arm_i,
            arm_j,
            radius_i: ri,
            radius_j: rj,
            mass_i: mi,
            mass_j: mj,
            inertia_i: 0.4 * mi * ri * ri,
            inertia_j: 0.4 * mj * rj * rj,
        }
    }
}
