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

/// What the half kick and drift of one moving particle read besides its motion.
pub(super) struct DriftBody<'a> {
    /// Whether the body is non-spherical (integrated with its full inertia tensor).
    pub shaped: bool,
    /// Force, N.
    pub force: &'a Vec3,
    /// Torque, N m.
    pub torque: &'a Vec3,
    /// Mass, kg.
    pub mass: Real,
    /// Moment of inertia of a sphere, kg m².
    pub inertia: Real,
    /// Principal moments of a non-spherical body, kg m².
    pub principal_inertia: &'a Vec3,
}

/// Half kick and drift of one moving particle (position `x`, velocity `v`, orientation `q`,
/// angular velocity `w`) over `dt`; `orient` says whether a sphere's orientation is advanced.
/// The one place these operations are written: the drift pass and the drift fused into the
/// previous step's gather give the same bits.
#[inline(always)]
pub(super) fn drift_particle(
    body: &DriftBody<'_>,
    x: &mut Vec3,
    v: &mut Vec3,
    q: &mut UnitQuat,
    w: &mut Vec3,
    dt: Real,
    orient: bool,
) {
    let half = 0.5 * dt;
    *v += body.force * (half / body.mass);
    *x += *v * dt;
    if body.shaped {
        // Full inertia tensor (Euler's equations), whatever `orient` says: the shape's
        // orientation enters its contacts.
        let moments = body.principal_inertia;
        let mut state = RotationState::from_angular_velocity(*q, w, moments);
        state.angular_momentum += body.torque * half;
        state.rotate_free(moments, dt);
        *q = state.orientation;
        *w = state.angular_velocity(moments);
    } else {
        *w += body.torque * (half / body.inertia);
        if orient {
            *q = rotate_orientation(q, w, dt);
        }
    }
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
    let mut max_disp2: Real = 0.0;
    for m in 0..x.len() {
        let k = base + m;
        if !c.flags[k].is_moving() {
            continue;
        }
        let body = DriftBody {
            shaped: c.flags[k].is_shaped(),
            force: &c.force[k],
            torque: &c.torque[k],
            mass: c.mass[k],
            inertia: c.inertia[k],
            principal_inertia: &c.principal_inertia[k],
        };
        drift_particle(
            &body, &mut x[m], &mut v[m], &mut q[m], &mut w[m], c.dt, c.orient,
        );
        max_disp2 = max_disp2.max((x[m] - c.reference[k]).norm_squared());
    }
    max_disp2
}
