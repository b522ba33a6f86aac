//! Rotation of a rigid body with a full inertia tensor: Euler's equations for the angular
//! momentum integrated by the splitting of Dullweber, Leimkuhler & McLachlan (J. Chem. Phys.
//! 107, 5840, 1997), with the orientation as a unit quaternion.
//!
//! The state is the orientation q (principal frame → world) and the angular momentum. A step of
//! `dt` under a torque τ (world frame, constant over the step) is
//!
//! 1. L ← L + τ dt/2 (world frame), π = q⁻¹ L (principal frame);
//! 2. free rotation by exact rotations about the principal axes in the symmetric sequence
//!    x(dt/2) y(dt/2) z(dt) y(dt/2) x(dt/2): about axis a for a time t the body turns by
//!    θ = t π_a / I_a, π is turned by −θ about a and q ← q · exp(θ a);
//! 3. L ← q π + τ dt/2.
//!
//! Each sub-step is an exact rotation, so |π| and, without torque, the world angular momentum
//! are conserved to round-off; the kinetic energy ½ Σ π_a²/I_a has a bounded O(dt²) error
//! (the method is symplectic and time-reversible), and the intermediate-axis instability is
//! reproduced.

use xdem_core::{Real, UnitQuat, Vec3};

/// Orientation and angular momentum of a rigid body.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RotationState {
    /// Rotation taking principal-frame vectors to world-frame vectors.
    pub orientation: UnitQuat,
    /// Angular momentum in the world frame, kg m²/s.
    pub angular_momentum: Vec3,
}

impl RotationState {
    /// Angular velocity in the world frame, rad/s, for principal moments `moments` (kg m²).
    pub fn angular_velocity(&self, moments: &Vec3) -> Vec3 {
        let body = self
            .orientation
            .inverse_transform_vector(&self.angular_momentum);
        self.orientation
            .transform_vector(&body.component_div(moments))
    }

    /// Rotational kinetic energy ½ Σ π_a² / I_a, J.
    pub fn kinetic_energy(&self, moments: &Vec3) -> Real {
        let body = self
            .orientation
            .inverse_transform_vector(&self.angular_momentum);
        0.5 * body.component_mul(&body).component_div(moments).sum()
    }

    /// The state of a body with orientation `orientation`, world angular velocity `omega`
    /// (rad/s) and principal moments `moments` (kg m²): L = q (I ∘ q⁻¹ ω).
    pub fn from_angular_velocity(orientation: UnitQuat, omega: &Vec3, moments: &Vec3) -> Self {
        let body = orientation.inverse_transform_vector(omega);
        Self {
            orientation,
            angular_momentum: orientation.transform_vector(&body.component_mul(moments)),
        }
    }

    /// One step of `dt` seconds under the world-frame torque `torque` (N m), for principal
    /// moments `moments` (kg m², all positive).
    pub fn step(&mut self, moments: &Vec3, torque: &Vec3, dt: Real) {
        self.angular_momentum += torque * (0.5 * dt);
        self.rotate_free(moments, dt);
        self.angular_momentum += torque * (0.5 * dt);
    }

    /// The torque-free part of a step (2 in the module documentation): `dt` seconds of free
    /// rotation by the exact sub-rotations about the principal axes.
    pub fn rotate_free(&mut self, moments: &Vec3, dt: Real) {
        let mut body = self
            .orientation
            .inverse_transform_vector(&self.angular_momentum);
        let mut q = self.orientation;
        for (axis, fraction) in [(0, 0.5), (1, 0.5), (2, 1.0), (1, 0.5), (0, 0.5)] {
            let angle = fraction * dt * body[axis] / moments[axis];
            let unit = Vec3::ith_axis(axis);
            let turn = UnitQuat::from_axis_angle(&unit, angle);
            body = turn.inverse_transform_vector(&body);
            q *= turn;
        }
        q.renormalize();
        self.orientation = q;
        self.angular_momentum = q.transform_vector(&body);
    }
}
