//! Time integration of the particles: the first half kick and drift of velocity Verlet and the
//! exact exponential map for the orientation quaternions.

use super::*;
use crate::rigid_body::RotationState;

/// Exact exponential map of a rotation by `omega · dt` applied to `q` (the orientation update
/// of a rigid body with world-frame angular velocity ω, valid for any shape).
#[inline]
fn rotate_orientation(q: &UnitQuat, omega: &Vec3, dt: Real) -> UnitQuat {
    let theta2 = omega.norm_squared() * dt * dt;
    if theta2 == 0.0 {
        return *q;
    }
    // cos(θ/2) and sin(θ/2)/θ; Taylor series below θ = 0.01 (error < 1e-17).
    let (c, s_over_theta) = if theta2 < 1e-4 {
        (
            1.0 - theta2 * (1.0 / 8.0) + theta2 * theta2 * (1.0 / 384.0),
            0.5 - theta2 * (1.0 / 48.0) + theta2 * theta2 * (1.0 / 3840.0),
        )
    } else {
        let theta = theta2.sqrt();
        ((0.5 * theta).cos(), (0.5 * theta).sin() / theta)
    };
    let v = omega * (dt * s_over_theta);
    // Hamilton product (c, v) ⊗ (w, u), written out: (c w − v·u, c u + w v + v × u).
    let (w, u) = (q.w, q.imag());
    let scalar = c * w - v.dot(&u);
    let vector = u * c + v * w + v.cross(&u);
    let increment = nalgebra::Quaternion::from_parts(scalar, vector);
    UnitQuat::new_unchecked(increment)
}

/// Half kick of the angular momentum of a non-spherical body: L = q (I ∘ q⁻¹ ω) gains
/// `torque · half_dt`; returns the new world angular velocity.
#[inline]
pub(super) fn kick_body(
    orientation: &UnitQuat,
    omega: &Vec3,
    torque: &Vec3,
    half_dt: Real,
    moments: &Vec3,
) -> Vec3 {
    let mut state = RotationState::from_angular_velocity(*orientation, omega, moments);
    state.angular_momentum += torque * half_dt;
    state.angular_velocity(moments)
}

/// First half kick and drift of every moving particle; returns the largest squared
/// displacement since the last rebuild.
#[inline(never)]
pub(super) fn kick_drift(
    particles: &mut ParticleSet,
    reference: &[Vec3],
    dt: Real,
    orient: bool,
) -> Real {
    let ParticleSet {
        position,
        velocity,
        orientation,
        angular_velocity,
        force,
        torque,
        mass,
        inertia,
        principal_inertia,
        flags,
        ..
    } = particles;
    let inputs = DriftInputs {
        flags,
        force,
        torque,
        mass,
        inertia,
        principal_inertia,
        reference,
        dt,
        orient,
    };
    let inputs = &inputs;
    position
        .par_chunks_mut(PARTICLE_CHUNK)
        .zip(velocity.par_chunks_mut(PARTICLE_CHUNK))
        .zip(orientation.par_chunks_mut(PARTICLE_CHUNK))
        .zip(angular_velocity.par_chunks_mut(PARTICLE_CHUNK))
        .enumerate()
        .map(|(chunk, (((x, v), q), w))| {
            drift_block_dispatch(inputs, chunk * PARTICLE_CHUNK, x, v, q, w)
        })
        .reduce(|| 0.0, Real::max)
}

/// What the drift reads: the columns, the time step and whether orientations are integrated.
struct DriftInputs<'a> {
    flags: &'a [crate::particles::ParticleFlags],
    force: &'a [Vec3],
    torque: &'a [Vec3],
    mass: &'a [Real],
    inertia: &'a [Real],
    principal_inertia: &'a [Vec3],
    reference: &'a [Vec3],
    /// Time step, s.
    dt: Real,
    /// Whether the orientation quaternions are advanced.
    orient: bool,
}

/// [`drift_block`] compiled for the processor it runs on (see the force passes).
#[inline(never)]
fn drift_block_dispatch(
    c: &DriftInputs<'_>,
    base: usize,
    x: &mut [Vec3],
    v: &mut [Vec3],
    q: &mut [UnitQuat],
    w: &mut [Vec3],
) -> Real {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && !super::forces::baseline_only() {
        // SAFETY: the processor supports AVX2 (checked just above).
        return unsafe { drift_block_avx2(c, base, x, v, q, w) };
    }
    drift_block(c, base, x, v, q, w)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn drift_block_avx2(
    c: &DriftInputs<'_>,
    base: usize,
    x: &mut [Vec3],
    v: &mut [Vec3],
    q: &mut [UnitQuat],
    w: &mut [Vec3],
) -> Real {
    drift_block(c, base, x, v, q, w)
}

/// Half kick and drift of the particles `base..base + x.len()`; returns their largest squared
/// displacement since the last rebuild.
#[inline(always)]
fn drift_block(
    c: &DriftInputs<'_>,
    base: usize,
    x: &mut [Vec3],
    v: &mut [Vec3],
    q: &mut [UnitQuat],
    w: &mut [Vec3],
) -> Real {
    let (dt, orient) = (c.dt, c.orient);
    let half = 0.5 * dt;
    let mut max_disp2: Real = 0.0;
    for m in 0..x.len() {
        let k = base + m;
        if !c.flags[k].is_moving() {
            continue;
        }
        v[m] += c.force[k] * (half / c.mass[k]);
        x[m] += v[m] * dt;
        if c.flags[k].is_shaped() {
            // Full inertia tensor (Euler's equations), whatever `orient` says: the shape's
            // orientation enters its contacts.
            let moments = &c.principal_inertia[k];
            let mut state = RotationState::from_angular_velocity(q[m], &w[m], moments);
            state.angular_momentum += c.torque[k] * half;
            state.rotate_free(moments, dt);
            q[m] = state.orientation;
            w[m] = state.angular_velocity(moments);
        } else {
            w[m] += c.torque[k] * (half / c.inertia[k]);
            if orient {
                q[m] = rotate_orientation(&q[m], &w[m], dt);
            }
        }
        max_disp2 = max_disp2.max((x[m] - c.reference[k]).norm_squared());
    }
    max_disp2
}
