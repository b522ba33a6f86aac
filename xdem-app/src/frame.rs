//! Owned per-particle output data gathered from the DEM and the conversion model, in DEM order,
//! ready for [`ParticleSeries::write`](crate::vtk::ParticleSeries::write).

use crate::RunError;
use crate::vtk::ParticleFields;
use std::collections::HashMap;
use xdem_conversion::{ConversionModel, ParticleStates, ReactionKinetics};
use xdem_core::{CoreError, Real, Vec3};
use xdem_dynamics::{MaterialId, ParticleSet};

/// One output time of the particles, in DEM order. The conversion columns are empty for a
/// DEM-only frame ([`ParticleFrame::from_dem`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParticleFrame {
    /// Centres (m).
    pub position: Vec<Vec3>,
    /// Radii (m).
    pub radius: Vec<Real>,
    /// Persistent ids.
    pub id: Vec<u64>,
    /// Materials in the material table.
    pub material: Vec<MaterialId>,
    /// Velocities (m/s).
    pub velocity: Vec<Vec3>,
    /// Angular velocities (rad/s).
    pub angular_velocity: Vec<Vec3>,
    /// Surface temperature T_R (K).
    pub surface_temperature: Vec<Real>,
    /// Temperature of the innermost radial cell (K).
    pub centre_temperature: Vec<Real>,
    /// Solid mass over solid mass at insertion (–).
    pub mass_fraction: Vec<Real>,
}

impl ParticleFrame {
    /// The DEM columns of `particles`.
    pub fn from_dem(particles: &ParticleSet) -> Self {
        ParticleFrame {
            position: particles.positions().to_vec(),
            radius: particles.radii().to_vec(),
            id: particles.ids().to_vec(),
            material: particles.material_ids().to_vec(),
            velocity: particles.velocities().to_vec(),
            angular_velocity: particles.angular_velocities().to_vec(),
            ..Default::default()
        }
    }

    /// The DEM columns plus the conversion state of each particle, matched by persistent id
    /// (the DEM may have re-sorted its particles). Surface temperature and mass fraction come
    /// from [`ConversionModel::snapshot`]; the centre temperature is the innermost cell's.
    ///
    /// Errors: a DEM particle without a conversion state (naming its id).
    pub fn from_dem_and_conversion<K: ReactionKinetics>(
        particles: &ParticleSet,
        model: &ConversionModel<K>,
        states: &ParticleStates,
    ) -> Result<Self, RunError> {
        let index: HashMap<u64, usize> = states
            .id
            .iter()
            .enumerate()
            .map(|(k, &id)| (id, k))
            .collect();
        let mut frame = Self::from_dem(particles);
        let n = particles.len();
        frame.surface_temperature.reserve(n);
        frame.centre_temperature.reserve(n);
        frame.mass_fraction.reserve(n);
        for &id in particles.ids() {
            let &k = index.get(&id).ok_or_else(|| {
                CoreError::invalid(
                    "particle id",
                    id as Real,
                    "a particle with a conversion state",
                )
            })?;
            let outputs = model.snapshot(states, k);
            frame.surface_temperature.push(outputs.surface_temperature);
            frame.centre_temperature.push(states.temperature_of(k)[0]);
            frame.mass_fraction.push(outputs.mass_fraction);
        }
        Ok(frame)
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Highest surface temperature (K) and the id of its particle; `None` without conversion
    /// columns. Ties go to the first in DEM order.
    pub fn max_surface_temperature(&self) -> Option<(Real, u64)> {
        self.surface_temperature
            .iter()
            .zip(&self.id)
            .fold(None, |best, (&t, &id)| match best {
                Some((b, _)) if b >= t => best,
                _ => Some((t, id)),
            })
    }

    /// The arrays by reference for [`ParticleSeries::write`](crate::vtk::ParticleSeries::write);
    /// empty conversion columns are left out.
    pub fn fields(&self) -> ParticleFields<'_> {
        fn optional(v: &[Real]) -> Option<&[Real]> {
            (!v.is_empty()).then_some(v)
        }
        ParticleFields {
            position: &self.position,
            radius: &self.radius,
            id: Some(&self.id),
            material: Some(&self.material),
            velocity: Some(&self.velocity),
            angular_velocity: Some(&self.angular_velocity),
            surface_temperature: optional(&self.surface_temperature),
            centre_temperature: optional(&self.centre_temperature),
            mass_fraction: optional(&self.mass_fraction),
            ..Default::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use xdem_conversion::{ConversionParams, NoReactions, ParticleInit};
    use xdem_core::Species;
    use xdem_dynamics::SphereSpec;

    #[test]
    fn conversion_columns_follow_the_dem_order_by_id() {
        let mut particles = ParticleSet::new();
        let specs: Vec<SphereSpec> = (0..3)
            .map(|k| SphereSpec {
                position: Vec3::new(0.1 * k as Real, 0.0, 0.0),
                radius: 0.01,
                density: 1000.0,
                ..Default::default()
            })
            .collect();
        let ids = particles.add_spheres(&specs).unwrap();
        let params = ConversionParams {
            species: vec![Species::O2, Species::N2],
            cells: 4,
            ..ConversionParams::default()
        };
        let model = ConversionModel::new(params, NoReactions).unwrap();
        let mut states = model.new_states();
        // Conversion states inserted in reverse order, each at its own temperature.
        for (k, &id) in ids.iter().enumerate().rev() {
            model
                .add_particle(
                    &mut states,
                    &ParticleInit {
                        id,
                        radius: 0.01,
                        temperature: 600.0 + 100.0 * k as Real,
                        pressure: 101_325.0,
                        porosity: 0.2,
                        solid_density: vec![1050.0],
                        gas_mass_fractions: vec![0.233, 0.767],
                        inner_surface: 0.0,
                    },
                )
                .unwrap();
        }
        let frame = ParticleFrame::from_dem_and_conversion(&particles, &model, &states).unwrap();
        assert_eq!(frame.centre_temperature, [600.0, 700.0, 800.0]);
        assert_eq!(frame.surface_temperature, [600.0, 700.0, 800.0]);
        // Mass over initial mass, both summed over the radial cells (rounding only).
        assert!(frame.mass_fraction.iter().all(|m| (m - 1.0).abs() < 1e-12));
        assert_eq!(frame.max_surface_temperature(), Some((800.0, ids[2])));
        let fields = frame.fields();
        assert_eq!(fields.len(), 3);
        assert!(fields.surface_temperature.is_some());
        assert!(
            ParticleFrame::from_dem(&particles)
                .fields()
                .mass_fraction
                .is_none()
        );
        // A DEM particle without conversion state is refused.
        particles
            .add_sphere(SphereSpec {
                position: Vec3::new(1.0, 0.0, 0.0),
                ..specs[0].clone()
            })
            .unwrap();
        assert!(ParticleFrame::from_dem_and_conversion(&particles, &model, &states).is_err());
    }
}
