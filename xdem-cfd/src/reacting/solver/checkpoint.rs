//! Checkpoint and restart of the gas: the `gas` section of an
//! [`xdem_core::checkpoint::Checkpoint`].
//!
//! The section holds every value the next step reads: the fields with their boundary
//! conditions, boundary values and old time levels (velocity, pressure, enthalpy, mass
//! fractions, k and ϵ), the face fluxes now and at the old level, density, porosities (in
//! force, previous, fixed zone), the thermophysical cell values, ∇p, the static bed, the eddy
//! viscosities, the time, the step counter and the parameters in force. A solver built on the
//! same mesh and mixture and restored from it takes the same steps, on the same bits, as the
//! solver that wrote it. The mesh and the resistance law are not stored (the restoring solver
//! brings them; the cell, face and species counts are checked).

use super::PorousReactingSolver;
use crate::field::{VolScalarField, VolVectorField};
use crate::reacting::bed::StaticBedHeat;
use crate::reacting::domain::SerialGas;
use crate::reacting::params::{GasBoundary, PorousReactingParams};
use crate::reacting::resistance::PorousResistance;
use crate::reacting::solver::builtin_turbulence;
use crate::reacting::turbulence::TurbulenceState;
use serde::{Deserialize, Serialize};
use xdem_core::checkpoint::{Checkpoint, CheckpointError};
use xdem_core::{Real, Species, Vec3};

/// Name of the gas phase's section in a checkpoint.
pub const GAS_SECTION: &str = "gas";
/// Layout version of the gas section written by this build.
pub const GAS_SECTION_VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
struct SavedGas {
    species: Vec<Species>,
    n_cells: usize,
    n_faces: usize,
    params: PorousReactingParams,
    boundaries: Vec<Option<GasBoundary>>,
    velocity: VolVectorField,
    pressure: VolScalarField,
    enthalpy: VolScalarField,
    mass_fractions: Vec<VolScalarField>,
    flux: Vec<Real>,
    flux_old: Vec<Real>,
    density: Vec<Real>,
    content_old: Vec<Real>,
    porosity: Vec<Real>,
    porosity_previous: Vec<Real>,
    base_porosity: Vec<Real>,
    temperature: Vec<Real>,
    gas_constant: Vec<Real>,
    viscosity: Vec<Real>,
    conductivity: Vec<Real>,
    heat_capacity: Vec<Real>,
    diffusivities: Vec<Vec<Real>>,
    pressure_gradient: Vec<Vec3>,
    bed: Option<StaticBedHeat>,
    bed_temperature_old: Vec<Real>,
    turbulence: Option<TurbulenceState>,
    last_step: Option<Real>,
    time: Real,
    steps: u64,
}

fn inconsistent(message: String) -> CheckpointError {
    CheckpointError::Decode {
        what: GAS_SECTION.into(),
        message,
    }
}

impl<R: PorousResistance> PorousReactingSolver<R> {
    /// Writes the gas state into `checkpoint` as section [`GAS_SECTION`] and records the gas
    /// time and step as metadata (`gas.time`, `gas.step`).
    ///
    /// # Errors
    /// [`CheckpointError::Encode`] if a value cannot be encoded.
    pub fn save_checkpoint(&self, checkpoint: &mut Checkpoint) -> Result<(), CheckpointError> {
        let turbulence =
            self.turbulence
                .save_state()
                .map_err(|message| CheckpointError::Encode {
                    what: format!("{GAS_SECTION}.turbulence"),
                    message,
                })?;
        let saved = SavedGas {
            species: self.mixture.species().to_vec(),
            n_cells: self.mesh.n_cells(),
            n_faces: self.mesh.n_faces(),
            params: self.params.clone(),
            boundaries: self.boundaries.clone(),
            velocity: self.state.velocity.clone(),
            pressure: self.state.pressure.clone(),
            enthalpy: self.state.enthalpy.clone(),
            mass_fractions: self.state.mass_fractions.clone(),
            flux: self.state.flux.clone(),
            flux_old: self.state.flux_old.clone(),
            density: self.state.density.clone(),
            content_old: self.state.gas_mass_per_volume_old.clone(),
            porosity: self.state.porosity.clone(),
            porosity_previous: self.state.porosity_previous.clone(),
            base_porosity: self.state.base_porosity.clone(),
            temperature: self.state.temperature.clone(),
            gas_constant: self.state.gas_constant.clone(),
            viscosity: self.state.viscosity.clone(),
            conductivity: self.state.conductivity.clone(),
            heat_capacity: self.state.heat_capacity.clone(),
            diffusivities: self.state.diffusivities.clone(),
            pressure_gradient: self.state.pressure_gradient.clone(),
            bed: self.state.bed.clone(),
            bed_temperature_old: self.state.bed_temperature_old.clone(),
            turbulence,
            last_step: self.state.last_step,
            time: self.state.time,
            steps: self.state.steps,
        };
        checkpoint.insert(GAS_SECTION, GAS_SECTION_VERSION, &saved)?;
        checkpoint.set_metadata("gas.time", format!("{:e}", self.state.time));
        checkpoint.set_metadata("gas.step", self.state.steps.to_string());
        Ok(())
    }

    /// Replaces this solver's state by the one saved in `checkpoint` by
    /// [`PorousReactingSolver::save_checkpoint`]; the solver must live on the same mesh with
    /// the same species.
    ///
    /// # Errors
    /// [`CheckpointError::MissingSection`], [`CheckpointError::UnsupportedSection`], or
    /// [`CheckpointError::Decode`] if the section does not decode or does not fit this solver
    /// (species, cell, face or patch counts, field lengths, parameters).
    pub fn restore_checkpoint(&mut self, checkpoint: &Checkpoint) -> Result<(), CheckpointError> {
        let saved: SavedGas = checkpoint.get(GAS_SECTION, GAS_SECTION_VERSION)?;
        let (n, n_faces) = (self.mesh.n_cells(), self.mesh.n_faces());
        if saved.species != self.mixture.species() {
            return Err(inconsistent(format!(
                "saved species {:?} differ from this solver's {:?}",
                saved.species,
                self.mixture.species()
            )));
        }
        if saved.n_cells != n || saved.n_faces != n_faces {
            return Err(inconsistent(format!(
                "saved mesh has {} cells and {} faces, this one {n} and {n_faces}",
                saved.n_cells, saved.n_faces
            )));
        }
        if saved.boundaries.len() != self.mesh.patches().len() {
            return Err(inconsistent(format!(
                "saved {} patches, this mesh has {}",
                saved.boundaries.len(),
                self.mesh.patches().len()
            )));
        }
        super::validate_params(&saved.params).map_err(|e| inconsistent(e.to_string()))?;
        let cell_lengths = [
            ("velocity", saved.velocity.values.len()),
            ("velocity (old)", saved.velocity.old.len()),
            ("pressure", saved.pressure.values.len()),
            ("enthalpy", saved.enthalpy.values.len()),
            ("density", saved.density.len()),
            ("content_old", saved.content_old.len()),
            ("porosity", saved.porosity.len()),
            ("porosity_previous", saved.porosity_previous.len()),
            ("base_porosity", saved.base_porosity.len()),
            ("temperature", saved.temperature.len()),
            ("gas_constant", saved.gas_constant.len()),
            ("viscosity", saved.viscosity.len()),
            ("conductivity", saved.conductivity.len()),
            ("heat_capacity", saved.heat_capacity.len()),
            ("pressure_gradient", saved.pressure_gradient.len()),
        ];
        for (name, len) in cell_lengths {
            if len != n {
                return Err(inconsistent(format!("{name} has {len} values, {n} cells")));
            }
        }
        for (name, len) in [
            ("flux", saved.flux.len()),
            ("flux_old", saved.flux_old.len()),
        ] {
            if len != n_faces {
                return Err(inconsistent(format!(
                    "{name} has {len} values, {n_faces} faces"
                )));
            }
        }
        if saved.mass_fractions.len() != self.state.mass_fractions.len()
            || saved.mass_fractions.iter().any(|y| y.values.len() != n)
            || saved.diffusivities.len() != self.state.diffusivities.len()
        {
            return Err(inconsistent("species fields do not fit the mesh".into()));
        }
        // A built-in model is rebuilt from the saved parameters (its constants are theirs); a
        // user's model takes the saved state itself. Either checks before it changes anything.
        let turbulence = if self.custom_turbulence {
            self.turbulence
                .restore_state(&self.mesh, saved.turbulence)
                .map_err(inconsistent)?;
            None
        } else {
            let mut model = builtin_turbulence(
                saved.params.turbulence,
                &self.mesh,
                &saved.boundaries,
                &SerialGas,
            )
            .map_err(|e| inconsistent(e.to_string()))?;
            model
                .restore_state(&self.mesh, saved.turbulence)
                .map_err(inconsistent)?;
            Some(model)
        };
        self.params = saved.params;
        self.boundaries = saved.boundaries;
        self.state.velocity = saved.velocity;
        self.state.pressure = saved.pressure;
        self.state.enthalpy = saved.enthalpy;
        self.state.mass_fractions = saved.mass_fractions;
        self.state.flux = saved.flux;
        self.state.flux_old = saved.flux_old;
        self.state.density = saved.density;
        self.state.gas_mass_per_volume_old = saved.content_old;
        self.state.porosity = saved.porosity;
        self.state.porosity_previous = saved.porosity_previous;
        self.state.base_porosity = saved.base_porosity;
        self.state.temperature = saved.temperature;
        self.state.gas_constant = saved.gas_constant;
        self.state.viscosity = saved.viscosity;
        self.state.conductivity = saved.conductivity;
        self.state.heat_capacity = saved.heat_capacity;
        self.state.diffusivities = saved.diffusivities;
        self.state.pressure_gradient = saved.pressure_gradient;
        self.state.bed = saved.bed;
        self.state.bed_temperature_old = saved.bed_temperature_old;
        if let Some(model) = turbulence {
            self.turbulence = model;
        }
        self.state.last_step = saved.last_step;
        self.state.time = saved.time;
        self.state.steps = saved.steps;
        self.work.form_gas_mass_per_volume(&self.state);
        Ok(())
    }
}
