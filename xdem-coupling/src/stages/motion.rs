//! Stage 2: the DEM sub-steps, with the drag re-evaluated before each and averaged over them.

use super::{CouplingWorkspace, ParticleForces};
use crate::CouplingError;
use crate::drag::{DragInput, DragLaw, drag_force, pressure_gradient_force};
use crate::interpolation::GasSample;
use crate::void_fraction::sphere_volume;
use crate::world::{CouplingParams, Motion};
use rayon::prelude::*;
use xdem_core::{Real, Vec3};
use xdem_dynamics::{ContactModel, DemWorld, ParticleSet};

/// Takes `substeps` DEM steps (none in a static bed, [`Motion::StaticBed`]: the drag is then
/// evaluated once at the particles' fixed velocities). `drag` is the gas part's drag law
/// (`None` without the gas part: no drag, no pressure-gradient force). Before each, the drag and the
/// pressure-gradient force are evaluated in the gas of `workspace.samples` (start-of-step
/// order, reached through `workspace.slot`) and written to the DEM's external force; β and F
/// are summed by slot into `workspace.drag_coefficient_sum` and `drag_force_sum`. At return
/// `workspace.slot` holds the DEM's re-sorts of the step composed.
///
/// # Errors
/// The drag law's or the DEM's errors.
pub(crate) fn dem_substeps<M: ContactModel, D: DragLaw>(
    dem: &mut DemWorld<M>,
    motion: Motion,
    drag: Option<&D>,
    params: &CouplingParams,
    substeps: usize,
    workspace: &mut CouplingWorkspace,
) -> Result<(), CouplingError> {
    let n = dem.particles.len();
    let ws = workspace;
    ws.slot.clear();
    ws.slot.extend(0..n);
    ws.reordered = false;
    ws.drag_coefficient_sum.clear();
    ws.drag_coefficient_sum.resize(n, 0.0);
    ws.drag_force_sum.clear();
    ws.drag_force_sum.resize(n, Vec3::zeros());
    let once_per_step = params.drag_coefficient_once_per_step && substeps > 1;
    if once_per_step {
        // `slot` is the identity here: these are in slot order.
        particle_forces(
            drag,
            params,
            &dem.particles,
            &ws.samples,
            &ws.slot,
            &mut ws.start_forces,
        )?;
    }
    for _ in 0..substeps {
        if once_per_step {
            forces_with_coefficients(
                &ws.start_forces,
                &dem.particles,
                &ws.samples,
                &ws.slot,
                &mut ws.forces,
            );
        } else {
            particle_forces(
                drag,
                params,
                &dem.particles,
                &ws.samples,
                &ws.slot,
                &mut ws.forces,
            )?;
        }
        let p = &mut dem.particles;
        for (k, &(beta, drag, buoyancy)) in ws.forces.iter().enumerate() {
            ws.drag_coefficient_sum[ws.slot[k]] += beta;
            ws.drag_force_sum[ws.slot[k]] += drag;
            if motion == Motion::Moving {
                p.external_forces_mut()[k] = drag + buoyancy;
            }
        }
        if motion == Motion::Moving && dem.step()?.rebuilt {
            if let Some(order) = dem.last_reorder() {
                // after[k] = before[order[k]]: the slot of the particle now at k.
                ws.slot = order.iter().map(|&k| ws.slot[k]).collect();
                ws.reordered = true;
            }
        }
    }
    Ok(())
}

/// Σ_k R_k F_k Δt_sub over the particles in DEM order: the impulse the drag gave the
/// particles, N s (cell frames; `located` still in slot order).
pub(crate) fn impulse_on_particles(
    workspace: &CouplingWorkspace,
    located: &[crate::location::Located],
    sub_dt: Real,
) -> Vec3 {
    workspace
        .slot
        .iter()
        .map(|&s| located[s].rotation.transpose() * workspace.drag_force_sum[s] * sub_dt)
        .fold(Vec3::zeros(), |a, b| a + b)
}

/// Drag coefficient, drag force and pressure-gradient force of every DEM particle (DEM order)
/// in the gas sampled at the start of the step (`samples[slot[k]]` for particle k), into
/// `out`. Without the gas part (`drag` `None`) all are zero.
fn particle_forces<D: DragLaw>(
    drag: Option<&D>,
    params: &CouplingParams,
    p: &ParticleSet,
    samples: &[GasSample],
    slot: &[usize],
    out: &mut Vec<ParticleForces>,
) -> Result<(), CouplingError> {
    out.clear();
    out.resize(p.len(), (0.0, Vec3::zeros(), Vec3::zeros()));
    let Some(drag) = drag else {
        return Ok(());
    };
    out.par_iter_mut().enumerate().try_for_each(|(k, out)| {
        let gas = &samples[slot[k]];
        let input = DragInput {
            diameter: 2.0 * p.radii()[k],
            gas_volume_fraction: gas.gas_volume_fraction,
            slip_speed: 0.0,
            gas_density: gas.density,
            gas_viscosity: gas.viscosity,
            sphericity: 1.0,
        };
        let force = drag_force(drag, &input, &gas.velocity, &p.velocities()[k])?;
        let buoyancy = if params.pressure_gradient_force {
            pressure_gradient_force(sphere_volume(p.radii()[k]), &gas.pressure_gradient)
        } else {
            Vec3::zeros()
        };
        *out = (force.coefficient, force.force, buoyancy);
        Ok(())
    })
}

/// As [`particle_forces`] with the drag coefficients and pressure-gradient forces of `start`
/// (slot order, from the start of the step) and the particles' current velocities.
fn forces_with_coefficients(
    start: &[ParticleForces],
    p: &ParticleSet,
    samples: &[GasSample],
    slot: &[usize],
    out: &mut Vec<ParticleForces>,
) {
    out.clear();
    out.extend((0..p.len()).map(|k| {
        let (beta, _, buoyancy) = start[slot[k]];
        let slip = samples[slot[k]].velocity - p.velocities()[k];
        (beta, beta * slip, buoyancy)
    }));
}
