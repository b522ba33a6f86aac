//! The Coulomb-limited tangential spring shared by the linear and Hertz–Mindlin models.

use super::ContactHistory;
use xdem_core::{Mat3, Real, Vec3};

/// Tangential spring elongation ξ of one contact, m (the "shear history" of LAMMPS/LIGGGHTS).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TangentialSpring {
    /// Accumulated tangential displacement, m, kept in the current tangent plane.
    pub displacement: Vec3,
}

impl Default for TangentialSpring {
    #[inline]
    fn default() -> Self {
        Self {
            displacement: Vec3::zeros(),
        }
    }
}

impl ContactHistory for TangentialSpring {
    #[inline]
    fn rotate(&mut self, rotation: &Mat3) {
        self.displacement = rotation * self.displacement;
    }
}

impl TangentialSpring {
    /// Advances the spring and returns the tangential force on `i` and the energy dissipated.
    ///
    /// 1. ξ is rotated onto the current tangent plane (projection, magnitude kept);
    /// 2. ξ ← ξ + v_t dt;
    /// 3. if the elastic force k_t|ξ| exceeds the Coulomb limit μ|F_n|, the contact slides:
    ///    ξ is shortened to μ|F_n|/k_t and F_t = −k_t ξ (LIGGGHTS `tangential_model_history`);
    /// 4. otherwise it sticks: F_t = −k_t ξ − γ_t v_t, capped at μ|F_n| (the cap leaves ξ
    ///    alone, so damping can never reverse the spring).
    ///
    /// `stiffness` k_t in N/m, `damping` γ_t in N s/m, `force_limit` μ|F_n| in N (the models
    /// pass μ·max(F_n, 0): no friction while damping makes the normal force attractive).
    #[inline(always)]
    pub fn update(
        &mut self,
        normal: &Vec3,
        tangential_velocity: &Vec3,
        stiffness: Real,
        damping: Real,
        force_limit: Real,
        dt: Real,
    ) -> (Vec3, Real) {
        let old = self.displacement;
        let old_norm2 = old.norm_squared();
        let mut xi = old;
        if old_norm2 > 0.0 {
            let along_normal = normal.dot(&old);
            xi -= normal * along_normal;
            // Restore the length: factor 1/√(1 − r), r = (ξ·n)²/|ξ|². The normal turns little
            // per step, so r is tiny and a series (error < 1e-16 for r < 1e-4) saves a sqrt and
            // a division in the hot loop.
            let r = along_normal * along_normal / old_norm2;
            if r < 1e-4 {
                xi *= 1.0 + r * (0.5 + r * (0.375 + r * 0.3125));
            } else {
                let new_norm2 = xi.norm_squared();
                if new_norm2 > 0.0 {
                    xi *= (old_norm2 / new_norm2).sqrt();
                }
            }
        }
        // The projection keeps |ξ| (to the series' 1e-16), so the energy before is ½k|ξ_old|².
        let energy_before = 0.5 * stiffness * old_norm2;
        xi += tangential_velocity * dt;
        let xi2 = xi.norm_squared();
        let elastic2 = stiffness * stiffness * xi2;
        let (force, kept2) = if elastic2 > force_limit * force_limit {
            // Sliding: ξ shortened to μ|F_n|/k_t, |ξ|² by the same factor squared.
            let scale = force_limit / elastic2.sqrt();
            xi *= scale;
            (-(xi * stiffness), xi2 * scale * scale)
        } else {
            let f = -(xi * stiffness) - tangential_velocity * damping;
            let f2 = f.norm_squared();
            let f = if f2 > force_limit * force_limit {
                f * (force_limit / f2.sqrt())
            } else {
                f
            };
            (f, xi2)
        };
        self.displacement = xi;
        let energy_after = 0.5 * stiffness * kept2;
        let dissipation = -force.dot(tangential_velocity) * dt - (energy_after - energy_before);
        (force, dissipation)
    }

    /// Elastic energy ½ k_t |ξ|², J.
    pub fn energy(&self, stiffness: Real) -> Real {
        0.5 * stiffness * self.displacement.norm_squared()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn sticks_below_and_slides_at_the_coulomb_limit() {
        let n = Vec3::z();
        let vt = Vec3::new(1.0, 0.0, 0.0);
        let mut spring = TangentialSpring::default();
        let (f, _) = spring.update(&n, &vt, 100.0, 0.0, 10.0, 0.01);
        assert_relative_eq!(f, Vec3::new(-1.0, 0.0, 0.0), epsilon = 1e-12);
        for _ in 0..50 {
            spring.update(&n, &vt, 100.0, 0.0, 10.0, 0.01);
        }
        let (f, d) = spring.update(&n, &vt, 100.0, 0.0, 10.0, 0.01);
        assert_relative_eq!(f.norm(), 10.0, epsilon = 1e-12);
        assert_relative_eq!(spring.displacement.norm(), 0.1, epsilon = 1e-12);
        // Sliding at constant elongation: all work done by friction is dissipated.
        assert_relative_eq!(d, 10.0 * 0.01, epsilon = 1e-12);
    }

    #[test]
    fn a_slightly_tilted_history_keeps_its_length_through_the_series() {
        // r = (ξ·n)²/|ξ|² from 1e-12 to just below 1e-4: the series branch.
        for tilt in [1e-6, 1e-4, 1e-3, 5e-3, 9.9e-3] {
            let old = Vec3::new(0.6, 0.8, tilt) * 1e-4;
            let mut spring = TangentialSpring { displacement: old };
            spring.update(&Vec3::z(), &Vec3::zeros(), 1.0, 0.0, 1e9, 1.0);
            let xi = spring.displacement;
            assert_eq!(xi.z, 0.0);
            assert_relative_eq!(xi.norm(), old.norm(), max_relative = 4e-16);
            assert_relative_eq!(xi.x / xi.y, 0.75, max_relative = 4e-16);
        }
    }

    #[test]
    fn history_is_rotated_onto_the_tangent_plane() {
        let mut spring = TangentialSpring {
            displacement: Vec3::new(0.3, 0.0, 0.4),
        };
        spring.update(&Vec3::z(), &Vec3::zeros(), 1.0, 0.0, 1e9, 1.0);
        assert_relative_eq!(
            spring.displacement,
            Vec3::new(0.5, 0.0, 0.0),
            epsilon = 1e-12
        );
    }
}
