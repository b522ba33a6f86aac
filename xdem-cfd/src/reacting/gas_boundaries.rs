//! Face values of the gas: interpolation of cell quantities to faces, ε ρ on the faces (the
//! equation of state at the patch's state on the boundary), and the boundary conditions that
//! follow the state (mass-flow and superficial-velocity inlets' velocity, fixed-temperature
//! walls' enthalpy).

use super::domain::GasDomain;
use super::params::GasBoundary;
use super::resistance::PorousResistance;
use super::solver::{MAX_SPECIES, PorousReactingSolver, check_positive_at, invalid_at};
use super::thermo::{enthalpy_at, gas_constant_of};
use crate::boundary::BoundaryCondition;
use crate::error::CfdResult;
use crate::mesh::PatchKind;
use xdem_core::{GasMixture, Location, Real, Vec3, validate};

impl<R: PorousResistance, D: GasDomain> PorousReactingSolver<R, D> {
    /// Linear interpolation of a cell quantity to faces; boundary faces take the owner value,
    /// cyclic faces interpolate with the far cell.
    /// Collective when decomposed (processor faces take the halo cell).
    pub(super) fn interpolate_cells(&self, values: &[Real]) -> CfdResult<Vec<Real>> {
        self.domain.interpolate_cells(&self.mesh, values)
    }

    /// ε_f ρ per face (kg of gas per m³ of bed): interpolated inside, and on non-coupled
    /// patches ε of the owner times the equation-of-state density at the patch's pressure, temperature and composition.
    pub(super) fn face_gas_mass_per_volume(&self) -> CfdResult<Vec<Real>> {
        let mesh = &*self.mesh;
        let mut faces = self.interpolate_cells(&self.work.gas_mass_per_volume)?;
        let ns = self.mixture.len();
        for (p, patch) in mesh.patches().iter().enumerate() {
            if mesh.cyclic(p).is_some()
                || matches!(patch.kind, PatchKind::Empty)
                || self.domain.is_processor(p)
            {
                continue;
            }
            let fixed_t = self.boundaries[p]
                .as_ref()
                .and_then(|b| b.fixed_temperature());
            for i in 0..patch.size {
                let f = patch.start + i;
                let o = mesh.owner()[f];
                let mut y = [0.0; MAX_SPECIES];
                for (k, field) in self.state.mass_fractions.iter().enumerate() {
                    y[k] = field.boundary[p].values[i];
                }
                let t = fixed_t.unwrap_or(self.state.temperature[o]);
                let p_face = self.state.pressure.boundary[p].values[i];
                let r = gas_constant_of(
                    &self.mixture,
                    self.params.constant_properties.as_ref(),
                    &y[..ns],
                );
                faces[f] = self.state.porosity[o] * p_face / (r * t);
            }
        }
        Ok(faces)
    }

    /// Changes the mass flow (kg/s) of the mass-flow inlet `patch` for the steps that follow:
    /// a stepped or ramped blast (as OpenFOAM's `flowRateInletVelocity` with a table). The
    /// inlet velocity follows from the density and porosity at the next step, as for the
    /// initial mass flow; temperature and composition stay. Not part of the checkpoint: a
    /// driver that varies the flow sets it again after a restart.
    ///
    /// # Errors
    /// [`crate::error::CfdError::UnknownPatch`] for a patch that is not a mass-flow inlet of
    /// this solver; a mass flow that is not finite and ≥ 0, naming the patch.
    pub fn set_inlet_mass_flow(&mut self, patch: &str, mass_flow: Real) -> CfdResult<()> {
        let index = self.mesh.patch_index(patch);
        let Some(Some(GasBoundary::MassFlowInlet {
            mass_flow: current, ..
        })) = index.map(|p| &mut self.boundaries[p])
        else {
            return Err(crate::error::CfdError::UnknownPatch {
                name: patch.to_string(),
                context: "mass-flow inlets of the gas".into(),
            });
        };
        if !(mass_flow.is_finite() && mass_flow >= 0.0) {
            return Err(invalid_at(
                "mass_flow",
                mass_flow,
                xdem_core::Location::Patch(patch.to_string()),
                "a finite value ≥ 0",
            ));
        }
        *current = mass_flow;
        Ok(())
    }

    /// The mass flow (kg/s) of the mass-flow inlet `patch`, if it is one.
    pub fn inlet_mass_flow(&self, patch: &str) -> Option<Real> {
        match self.boundaries[self.mesh.patch_index(patch)?] {
            Some(GasBoundary::MassFlowInlet { mass_flow, .. }) => Some(mass_flow),
            _ => None,
        }
    }

    /// Mass-flow inlets: the face velocity that carries the patch's mass flow uniformly per
    /// area along the inward normal, for the current density and porosity.
    pub(super) fn update_mass_flow_inlets(&mut self) -> CfdResult<()> {
        self.update_superficial_inlets();
        let mesh = &*self.mesh;
        let needs = self
            .boundaries
            .iter()
            .any(|b| matches!(b, Some(GasBoundary::MassFlowInlet { .. })));
        if !needs {
            return Ok(());
        }
        let face_gas_mass = self.face_gas_mass_per_volume()?;
        let areas = self.mass_flow_inlet_areas()?;
        for (p, patch) in mesh.patches().iter().enumerate() {
            let Some(GasBoundary::MassFlowInlet { mass_flow, .. }) = &self.boundaries[p] else {
                continue;
            };
            let area = areas[p];
            let mass_flux_per_area = mass_flow / area;
            let values: Vec<Vec3> = patch
                .faces()
                .map(|f| {
                    let inward = -mesh.face_areas()[f] / mesh.face_area_magnitudes()[f];
                    inward * (mass_flux_per_area / face_gas_mass[f])
                })
                .collect();
            self.turbulence.set_inlet_velocity(p, &values);
            self.state.velocity.boundary[p].condition = BoundaryCondition::FixedValues(values);
        }
        Ok(())
    }

    /// Superficial-velocity inlets: the face velocity `u_s/ε` of the adjacent cell's porosity.
    fn update_superficial_inlets(&mut self) {
        let mesh = &*self.mesh;
        for (p, patch) in mesh.patches().iter().enumerate() {
            let Some(GasBoundary::SuperficialVelocityInlet { velocity, .. }) = &self.boundaries[p]
            else {
                continue;
            };
            let values: Vec<Vec3> = patch
                .faces()
                .map(|f| velocity / self.state.porosity[mesh.owner()[f]])
                .collect();
            self.turbulence.set_inlet_velocity(p, &values);
            self.state.velocity.boundary[p].condition = BoundaryCondition::FixedValues(values);
        }
    }

    /// Mass-flow inlets: sets the mass flux of each of their faces (kg/s, outward positive) in
    /// `flux` to the patch's mass flow spread uniformly per area.
    pub(super) fn fix_mass_flow_inlet_fluxes(&self, flux: &mut [Real]) -> CfdResult<()> {
        let mesh = &*self.mesh;
        let needs = self
            .boundaries
            .iter()
            .any(|b| matches!(b, Some(GasBoundary::MassFlowInlet { .. })));
        if !needs {
            return Ok(());
        }
        let areas = self.mass_flow_inlet_areas()?;
        for (p, patch) in mesh.patches().iter().enumerate() {
            let Some(GasBoundary::MassFlowInlet { mass_flow, .. }) = &self.boundaries[p] else {
                continue;
            };
            for f in patch.faces() {
                flux[f] = -mass_flow * mesh.face_area_magnitudes()[f] / areas[p];
            }
        }
        Ok(())
    }

    /// Per patch, the area (m²) of a mass-flow inlet over the whole domain (0 for the other
    /// patches): decomposed, the ranks' parts summed in rank order. Collective.
    fn mass_flow_inlet_areas(&self) -> CfdResult<Vec<Real>> {
        let mesh = &*self.mesh;
        // The global patches come first on every rank (the processor patches after them).
        let areas: Vec<Real> = mesh
            .patches()
            .iter()
            .enumerate()
            .filter(|(p, _)| !self.domain.is_processor(*p))
            .map(|(p, patch)| match &self.boundaries[p] {
                Some(GasBoundary::MassFlowInlet { .. }) => {
                    patch.faces().map(|f| mesh.face_area_magnitudes()[f]).sum()
                }
                _ => 0.0,
            })
            .collect();
        let mut areas = self.domain.sums(areas)?;
        areas.resize(mesh.patches().len(), 0.0);
        Ok(areas)
    }

    /// Fixed-temperature walls: h on the face at the wall temperature and the face composition.
    pub(super) fn update_enthalpy_boundaries(&mut self) {
        let mesh = &*self.mesh;
        let ns = self.mixture.len();
        for (p, patch) in mesh.patches().iter().enumerate() {
            let Some(boundary) = &self.boundaries[p] else {
                continue;
            };
            if boundary.fixed_mass_fractions().is_some() {
                continue;
            }
            let Some(t_wall) = boundary.fixed_temperature() else {
                continue;
            };
            let values: Vec<Real> = (0..patch.size)
                .map(|i| {
                    let mut y = [0.0; MAX_SPECIES];
                    for (k, field) in self.state.mass_fractions.iter().enumerate() {
                        y[k] = field.boundary[p].values[i];
                    }
                    enthalpy_at(
                        &self.mixture,
                        self.params.constant_properties.as_ref(),
                        t_wall,
                        &y[..ns],
                    )
                })
                .collect();
            self.state.enthalpy.boundary[p].condition = BoundaryCondition::FixedValues(values);
        }
    }
}

pub(super) fn check_boundary(
    mixture: &GasMixture,
    patch: &str,
    boundary: &GasBoundary,
) -> CfdResult<()> {
    let location = Location::Patch(patch.to_string());
    if let Some(t) = boundary.fixed_temperature() {
        check_positive_at("temperature", t, location.clone())?;
    }
    if let Some(y) = boundary.fixed_mass_fractions() {
        mixture.check_mass_fractions(y, &location)?;
    }
    match boundary {
        GasBoundary::PressureOutlet { pressure } => {
            check_positive_at("pressure", *pressure, location)?
        }
        GasBoundary::MassFlowInlet { mass_flow, .. }
            if !(mass_flow.is_finite() && *mass_flow >= 0.0) =>
        {
            return Err(invalid_at(
                "mass_flow",
                *mass_flow,
                location,
                "a finite value ≥ 0",
            ));
        }
        GasBoundary::VelocityInlet { velocity, .. }
        | GasBoundary::SuperficialVelocityInlet { velocity, .. }
        | GasBoundary::MovingWall { velocity, .. } => {
            validate::finite_vec_at("velocity", velocity, location)?
        }
        _ => {}
    }
    Ok(())
}
