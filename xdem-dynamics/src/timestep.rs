//! Critical time-step estimates (validation-data §6e–6f) and the safety check the pipeline
//! applies before running.

use crate::contact::ContactModel;
use crate::error::DemError;
use crate::materials::MaterialTable;
use crate::particles::ParticleSet;
use xdem_core::{Real, SolidMaterial, validate};

/// Rayleigh time t_R = π R √(ρ/G) / (0.1631 ν + 0.8766), G = E/(2(1+ν)), s
/// (validation-data §6f; LIGGGHTS `fix check/timestep/gran`).
pub fn rayleigh_time(radius: Real, material: &SolidMaterial) -> Real {
    let g = material.shear_modulus();
    std::f64::consts::PI * radius * (material.density / g).sqrt()
        / (0.1631 * material.poisson_ratio + 0.8766)
}

/// Duration of an elastic Hertz impact, t_c = 2.86827 (m*²/(R* Y*² v))^{1/5}, s
/// (validation-data §6e), for effective mass m* (kg), effective radius R* (m), effective
/// modulus Y* (Pa) and impact speed v (m/s). Equivalent to t_c = 2.94328 δ_max/v.
pub fn hertz_contact_time(
    effective_mass: Real,
    effective_radius: Real,
    effective_youngs_modulus: Real,
    impact_velocity: Real,
) -> Real {
    2.868_27
        * (effective_mass * effective_mass
            / (effective_radius * effective_youngs_modulus.powi(2) * impact_velocity))
            .powf(0.2)
}

/// Maximum Hertz overlap δ_max = (15 m* v²/(16 Y* √R*))^{2/5}, m (validation-data §6e).
pub fn hertz_max_overlap(
    effective_mass: Real,
    effective_radius: Real,
    effective_youngs_modulus: Real,
    impact_velocity: Real,
) -> Real {
    (15.0 * effective_mass * impact_velocity.powi(2)
        / (16.0 * effective_youngs_modulus * effective_radius.sqrt()))
    .powf(0.4)
}

/// How strictly the time step is checked.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TimeStepLimits {
    /// Admissible dt / t_R (Rayleigh time of the smallest particle); default 0.3
    /// (DEcalioc recommends 0.1–0.3).
    pub rayleigh_fraction: Real,
    /// Admissible dt / t_c, the contact duration: the Hertz impact time of two equal smallest
    /// particles for the material-based estimate, or the contact time a law reports through
    /// [`ContactModel::critical_times`] (e.g. π/ω_d of [`crate::LinearSpringDashpot`]);
    /// default 0.2.
    pub hertz_fraction: Real,
    /// Impact speed for the Hertz estimate, m/s; the check uses the larger of this and twice
    /// the fastest particle's speed (as LIGGGHTS). Default 1 m/s.
    pub impact_velocity: Real,
    /// Run even if the time step exceeds a limit.
    pub allow_unsafe: bool,
}

impl TimeStepLimits {
    /// Checks every field: both fractions finite and > 0, the impact speed finite and > 0
    /// (`allow_unsafe` is a plain switch).
    ///
    /// # Errors
    /// [`DemError::Core`] naming the field, e.g. `time_step_limits.rayleigh_fraction`.
    pub fn validate(&self) -> Result<(), DemError> {
        validate::positive("time_step_limits.rayleigh_fraction", self.rayleigh_fraction)?;
        validate::positive("time_step_limits.hertz_fraction", self.hertz_fraction)?;
        validate::positive("time_step_limits.impact_velocity", self.impact_velocity)?;
        Ok(())
    }
}

impl Default for TimeStepLimits {
    fn default() -> Self {
        Self {
            rayleigh_fraction: 0.3,
            hertz_fraction: 0.2,
            impact_velocity: 1.0,
            allow_unsafe: false,
        }
    }
}

/// One stability limit of a contact law: a critical time and the admissible fraction of it
/// (see [`ContactModel::critical_times`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CriticalTime {
    /// Name of the criterion, used in [`DemError::UnsafeTimeStep`] ("Rayleigh", "Hertz",
    /// "linear contact", or a user law's own).
    pub criterion: &'static str,
    /// The critical time, s.
    pub time: Real,
    /// Admissible dt / `time` (usually a field of [`TimeStepLimits`]).
    pub fraction: Real,
}

/// The critical times found by [`check_time_step`] or [`check_model_time_step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeStepReport {
    /// Smallest Rayleigh time over the particles, s.
    pub rayleigh_time: Real,
    /// Smallest Hertz contact time over the particles, s.
    pub hertz_time: Real,
    /// dt / rayleigh_time.
    pub rayleigh_ratio: Real,
    /// dt / hertz_time.
    pub hertz_ratio: Real,
    /// The binding limit of the contact law checked: the critical time with the largest
    /// dt / (fraction · time) (for the material-based check, Rayleigh or Hertz).
    pub limiting: CriticalTime,
}

/// Smallest Rayleigh and Hertz times over the active particles (infinite if there are none),
/// s, with the Hertz estimate at the check speed of `limits`.
fn material_times(
    particles: &ParticleSet,
    materials: &MaterialTable,
    limits: &TimeStepLimits,
) -> Result<(Real, Real), DemError> {
    let mut max_speed: Real = 0.0;
    for k in 0..particles.len() {
        if particles.flags[k].is_active() {
            max_speed = max_speed.max(particles.velocity[k].norm());
        }
    }
    let speed = limits.impact_velocity.max(2.0 * max_speed);
    let mut rayleigh = Real::INFINITY;
    let mut hertz = Real::INFINITY;
    for k in 0..particles.len() {
        if !particles.flags[k].is_active() {
            continue;
        }
        let index = particles.material[k];
        let material = materials.material(index)?;
        rayleigh = rayleigh.min(rayleigh_time(particles.radius[k], material));
        let pair = materials.pair(index, index);
        hertz = hertz.min(hertz_contact_time(
            0.5 * particles.mass[k],
            0.5 * particles.radius[k],
            pair.effective_youngs_modulus,
            speed,
        ));
    }
    Ok((rayleigh, hertz))
}

/// The material-based limits: the Rayleigh time of the smallest particle and the Hertz impact
/// time of two equal smallest particles (validation-data §6e–6f), with the fractions of
/// `limits`. The default of [`ContactModel::critical_times`].
///
/// # Errors
/// [`DemError::UnknownMaterial`] for a bad material index.
pub fn material_critical_times(
    particles: &ParticleSet,
    materials: &MaterialTable,
    limits: &TimeStepLimits,
) -> Result<Vec<CriticalTime>, DemError> {
    let (rayleigh, hertz) = material_times(particles, materials, limits)?;
    Ok(vec![
        CriticalTime {
            criterion: "Rayleigh",
            time: rayleigh,
            fraction: limits.rayleigh_fraction,
        },
        CriticalTime {
            criterion: "Hertz",
            time: hertz,
            fraction: limits.hertz_fraction,
        },
    ])
}

/// Compares `dt` with the critical times `model` reports ([`ContactModel::critical_times`]), in
/// their order; the report carries the material-based Rayleigh and Hertz times as well.
///
/// # Errors
/// [`DemError::Core`] for a non-positive or non-finite `dt` or a bad field of `limits`;
/// [`DemError::UnsafeTimeStep`] naming the first criterion exceeded, unless `allow_unsafe`;
/// [`DemError::UnknownMaterial`] for a bad material index; what the model's own estimate
/// returns.
pub fn check_model_time_step<M: ContactModel>(
    model: &M,
    dt: Real,
    particles: &ParticleSet,
    materials: &MaterialTable,
    limits: &TimeStepLimits,
) -> Result<TimeStepReport, DemError> {
    validate::positive("dt", dt)?;
    limits.validate()?;
    let (rayleigh, hertz) = material_times(particles, materials, limits)?;
    let times = model.critical_times(particles, materials, limits)?;
    report_and_check(dt, rayleigh, hertz, &times, limits)
}

fn report_and_check(
    dt: Real,
    rayleigh: Real,
    hertz: Real,
    times: &[CriticalTime],
    limits: &TimeStepLimits,
) -> Result<TimeStepReport, DemError> {
    let mut limiting = CriticalTime {
        criterion: "none",
        time: Real::INFINITY,
        fraction: 1.0,
    };
    let mut worst = Real::NEG_INFINITY;
    for critical in times {
        // A law's own estimate is checked like any input: a NaN must not pass as "safe".
        if critical.time.is_nan() || critical.time <= 0.0 {
            return Err(xdem_core::CoreError::invalid(
                format!("critical time of criterion `{}`", critical.criterion),
                critical.time,
                "a value > 0 (infinite if the criterion does not apply)",
            )
            .into());
        }
        validate::positive(
            &format!("admissible fraction of criterion `{}`", critical.criterion),
            critical.fraction,
        )?;
        let load = dt / critical.time / critical.fraction;
        if load > worst {
            worst = load;
            limiting = *critical;
        }
    }
    let report = TimeStepReport {
        rayleigh_time: rayleigh,
        hertz_time: hertz,
        rayleigh_ratio: dt / rayleigh,
        hertz_ratio: dt / hertz,
        limiting,
    };
    if !limits.allow_unsafe {
        for critical in times {
            if dt / critical.time > critical.fraction {
                return Err(DemError::UnsafeTimeStep {
                    dt,
                    criterion: critical.criterion,
                    limit: critical.time,
                    fraction: critical.fraction,
                });
            }
        }
    }
    Ok(report)
}

/// Computes the Rayleigh and Hertz times of every active particle (Hertz: against an equal
/// particle of the same material at the check speed) and compares `dt` with the admissible
/// fractions: the material-based check, whatever the contact law (the pipeline uses
/// [`check_model_time_step`] with its law).
///
/// # Errors
/// [`DemError::Core`] for a non-positive or non-finite `dt` or a bad field of `limits`;
/// [`DemError::UnsafeTimeStep`] if a fraction is exceeded and `allow_unsafe` is false;
/// [`DemError::UnknownMaterial`] for a bad material index.
pub fn check_time_step(
    dt: Real,
    particles: &ParticleSet,
    materials: &MaterialTable,
    limits: &TimeStepLimits,
) -> Result<TimeStepReport, DemError> {
    validate::positive("dt", dt)?;
    limits.validate()?;
    let times = material_critical_times(particles, materials, limits)?;
    report_and_check(dt, times[0].time, times[1].time, &times, limits)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn rayleigh_check_value() {
        // validation-data §6f: R = 1 mm, ρ = 2500, E = 1e7, ν = 0.3 → 8.65398e-5 s.
        let mut m = SolidMaterial::coke_table1();
        m.density = 2500.0;
        m.youngs_modulus = 1e7;
        m.poisson_ratio = 0.3;
        assert_relative_eq!(rayleigh_time(1e-3, &m), 8.65398e-5, max_relative = 1e-5);
    }

    #[test]
    fn hertz_time_forms_agree() {
        // §6e: t_c = 2.94328 δ_max / v = 2.86827 (m*²/(R* E*² v))^{1/5}.
        let (m, r, y, v) = (2.2e-3, 5e-3, 2.7e7, 1.3);
        let from_overlap = 2.94328 * hertz_max_overlap(m, r, y, v) / v;
        assert_relative_eq!(
            hertz_contact_time(m, r, y, v),
            from_overlap,
            max_relative = 2e-5
        );
    }

    #[test]
    fn too_large_step_is_a_typed_error() {
        let mut m = SolidMaterial::coke_table1();
        m.youngs_modulus = 5e7;
        let table = MaterialTable::single(m).unwrap();
        let mut set = ParticleSet::new();
        set.add_sphere(crate::SphereSpec {
            radius: 0.01,
            density: 1050.0,
            ..Default::default()
        })
        .unwrap();
        let limits = TimeStepLimits::default();
        let ok = check_time_step(1e-5, &set, &table, &limits).unwrap();
        assert!(ok.rayleigh_ratio < 0.05);
        let err = check_time_step(1e-4, &set, &table, &limits).unwrap_err();
        assert!(matches!(
            err,
            DemError::UnsafeTimeStep {
                criterion: "Rayleigh",
                ..
            }
        ));
        let allowed = TimeStepLimits {
            allow_unsafe: true,
            ..limits
        };
        assert!(check_time_step(1e-4, &set, &table, &allowed).is_ok());
    }
}
