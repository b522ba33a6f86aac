//! Time integration of the particles: the first half kick and drift of velocity Verlet and the
//! exact exponential map for the orientation quaternions.

use super::*;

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
        flags,
        ..
    } = particles;
    position
        .par_chunks_mut(PARTICLE_CHUNK)
        .zip(velocity.par_chunks_mut(PARTICLE_CHUNK))
        .zip(orientation.par_chunks_mut(PARTICLE_CHUNK))
        .zip(angular_velocity.par_chunks_mut(PARTICLE_CHUNK))
        .enumerate()
        .map(|(chunk, (((x, v), q), w))| {
            let columns = DriftColumns {
                flags,
                force,
                torque,
                mass,
                inertia,
                reference,
            };
            drift_block_dispatch(&columns, chunk * PARTICLE_CHUNK, x, v, q, w, dt, orient)
        })
        .reduce(|| 0.0, Real::max)
}

/// The columns the drift reads.
struct DriftColumns<'a> {
    flags: &'a [crate::particles::ParticleFlags],
    force: &'a [Vec3],
    torque: &'a [Vec3],
    mass: &'a [Real],
    inertia: &'a [Real],
    reference: &'a [Vec3],
}

/// [`drift_block`] compiled for the processor it runs on (see the force passes).
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn drift_block_dispatch(
    c: &DriftColumns<'_>,
    base: usize,
    x: &mut [Vec3],
    v: &mut [Vec3],
    q: &mut [UnitQuat],
    w: &mut [Vec3],
    dt: Real,
    orient: bool,
) -> Real {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && !super::forces::baseline_only() {
        // SAFETY: the processor supports AVX2 (checked just above).
        return unsafe { drift_block_avx2(c, base, x, v, q, w, dt, orient) };
    }
    drift_block(c, base, x, v, q, w, dt, orient)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
fn drift_block_avx2(
    c: &DriftColumns<'_>,
    base: usize,
    x: &mut [Vec3],
    v: &mut [Vec3],
    q: &mut [UnitQuat],
    w: &mut [Vec3],
    dt: Real,
    orient: bool,
) -> Real {
    drift_block(c, base, x, v, q, w, dt, orient)
}

/// Half kick and drift of the particles `base..base + x.len()`; returns their largest squared
/// displacement since the last rebuild.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn drift_block(
    c: &DriftColumns<'_>,
    base: usize,
    x: &mut [Vec3],
    v: &mut [Vec3],
    q: &mut [UnitQuat],
    w: &mut [Vec3],
    dt: Real,
    orient: bool,
) -> Real {
    let half = 0.5 * dt;
    let mut max_disp2: Real = 0.0;
    for m in 0..x.len() {
        let k = base + m;
        if !c.flags[k].is_moving() {
            continue;
        }
        v[m] += c.force[k] * (half / c.mass[k]);
        w[m] += c.torque[k] * (half / c.inertia[k]);
        x[m] += v[m] * dt;
        if orient {
            q[m] = rotate_orientation(&q[m], &w[m], dt);
        }
        max_disp2 = max_disp2.max((x[m] - c.reference[k]).norm_squared());
    }
    max_disp2
}
