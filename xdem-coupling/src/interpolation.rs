//! Fluid to particle: the gas state at each particle position.
//!
//! Two methods ([`InterpolationMethod`]):
//!
//! - **cell value**: the value of the cell holding the particle centre (what CFDEM calls
//!   `engine` without interpolation; exactly consistent with the cell sources);
//! - **gradient corrected**: φ_p = φ_c + ∇φ_c · (x_p − x_c), with a least-squares gradient over
//!   the face neighbours (across cyclic faces too, vectors rotated into the cell's frame), and the
//!   corrected value clipped to the range of the cell and its neighbours so temperatures stay
//!   positive and mass fractions in [0, 1] (mass fractions are renormalised to sum 1).
//!
//! The least-squares gradient uses cell values only (boundary values are not seen), which is the
//! usual choice for particle sampling: it never extrapolates a wall value into the bed.
//!
//! Sampled quantities: velocity u, temperature T, pressure p, pressure gradient ∇p, density ρ,
//! dynamic viscosity μ, the mass fractions (mapped to the conversion model's species order by a
//! [`SpeciesMap`]) and the gas volume fraction ε_f of the particle's cell.

use crate::CouplingError;
use crate::location::Located;
use xdem_cfd::fluid::{FluidSolver, GasView};
use xdem_cfd::mesh::Mesh;
use xdem_core::{Mat3, Real, Species, Vec3};

/// How gas values are evaluated at a particle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum InterpolationMethod {
    /// The value of the particle's cell.
    #[default]
    CellValue,
    /// Cell value plus the bounded least-squares gradient times the offset from the centroid.
    GradientCorrected,
}

/// Which gas species index carries each species of the conversion model.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SpeciesMap {
    /// `gas_index[i]` = index in the gas solver of conversion species `i`.
    pub gas_index: Vec<usize>,
}

impl SpeciesMap {
    /// Matches the gas solver's species (by name, case-insensitive) to `conversion` species.
    /// Returns `None` when the gas carries no species (a fixed composition is then used).
    ///
    /// # Errors
    /// [`CouplingError::SpeciesMismatch`] if the two sets differ.
    pub fn new(gas: &[String], conversion: &[Species]) -> Result<Option<Self>, CouplingError> {
        if gas.is_empty() {
            return Ok(None);
        }
        let mismatch = || CouplingError::SpeciesMismatch {
            gas: gas.to_vec(),
            conversion: conversion.iter().map(|s| s.name().to_string()).collect(),
        };
        if gas.len() != conversion.len() {
            return Err(mismatch());
        }
        let mut gas_index = Vec::with_capacity(conversion.len());
        for s in conversion {
            let i = gas
                .iter()
                .position(|g| g.trim().eq_ignore_ascii_case(s.name()))
                .ok_or_else(mismatch)?;
            gas_index.push(i);
        }
        Ok(Some(Self { gas_index }))
    }
}

/// The gas state seen by one particle. All SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GasSample {
    /// Interstitial gas velocity, m/s (in the particle's frame).
    pub velocity: Vec3,
    /// Temperature, K.
    pub temperature: Real,
    /// Pressure, Pa.
    pub pressure: Real,
    /// Pressure gradient, Pa/m (in the particle's frame).
    pub pressure_gradient: Vec3,
    /// Density, kg/m³.
    pub density: Real,
    /// Dynamic viscosity, Pa s.
    pub viscosity: Real,
    /// Mass fractions in the conversion model's species order (0 past its mixture).
    pub mass_fractions: [Real; Species::COUNT],
    /// Gas volume fraction of the particle's cell.
    pub gas_volume_fraction: Real,
}

/// Per-cell least-squares gradients of the sampled fields, rebuilt after each gas step.
#[derive(Debug, Clone, Default)]
pub struct GasInterpolator {
    method: InterpolationMethod,
    /// Least-squares neighbours per cell: (cell, offset from this centroid, rotation into this
    /// cell's frame).
    neighbours: Vec<Vec<(usize, Vec3, Mat3)>>,
    /// Pseudo-inverse of Σ d dᵀ per cell.
    inverse: Vec<Mat3>,
    velocity_gradient: Vec<Mat3>,
    scalar_gradients: Vec<Vec<Vec3>>,
}

/// Scalar fields sampled, in this order: T, p, ρ, μ, then the mass fractions.
const T: usize = 0;
const P: usize = 1;
const RHO: usize = 2;
const MU: usize = 3;
const Y0: usize = 4;

impl GasInterpolator {
    /// Prepares the method on `mesh` (the least-squares geometry is built once).
    pub fn new(mesh: &Mesh, method: InterpolationMethod) -> Self {
        let n = mesh.n_cells();
        let mut neighbours: Vec<Vec<(usize, Vec3, Mat3)>> = vec![Vec::new(); n];
        if method == InterpolationMethod::GradientCorrected {
            let centres = mesh.cell_centres();
            for f in 0..mesh.n_internal_faces() {
                let (a, b) = (mesh.owner()[f], mesh.neighbour()[f]);
                let d = centres[b] - centres[a];
                neighbours[a].push((b, d, Mat3::identity()));
                neighbours[b].push((a, -d, Mat3::identity()));
            }
            for p in 0..mesh.patches().len() {
                if let Some(coupling) = mesh.cyclic(p) {
                    let patch = &mesh.patches()[p];
                    for i in 0..patch.size {
                        let owner = mesh.owner()[patch.start + i];
                        neighbours[owner].push((
                            coupling.neighbour_cells[i],
                            coupling.delta[i],
                            coupling.rotation,
                        ));
                    }
                }
            }
        }
        let inverse = neighbours
            .iter()
            .map(|list| {
                let g: Mat3 = list.iter().map(|(_, d, _)| d * d.transpose()).sum();
                let scale = g.norm().max(Real::MIN_POSITIVE);
                g.pseudo_inverse(1e-10 * scale)
                    .unwrap_or_else(|_| Mat3::zeros())
            })
            .collect();
        Self {
            method,
            neighbours,
            inverse,
            velocity_gradient: Vec::new(),
            scalar_gradients: Vec::new(),
        }
    }

    /// The method.
    pub fn method(&self) -> InterpolationMethod {
        self.method
    }

    /// Recomputes the gradients from the solver's current fields (call after each gas step;
    /// a no-op for the cell-value method).
    pub fn update<F: FluidSolver + ?Sized>(&mut self, fluid: &F, species: Option<&SpeciesMap>) {
        if self.method != InterpolationMethod::GradientCorrected {
            return;
        }
        let n = self.neighbours.len();
        let u = fluid.state().velocity;
        self.velocity_gradient = (0..n)
            .map(|c| {
                let mut b = Mat3::zeros();
                for (m, d, r) in &self.neighbours[c] {
                    b += d * (r * u[*m] - u[c]).transpose();
                }
                // ∇u with (∇u)_ij = ∂u_j/∂x_i.
                self.inverse[c] * b
            })
            .collect();
        let fields = scalar_fields(&fluid.state(), species);
        self.scalar_gradients = fields
            .iter()
            .map(|phi| {
                (0..n)
                    .map(|c| {
                        let mut b = Vec3::zeros();
                        for (m, d, _) in &self.neighbours[c] {
                            b += d * (phi[*m] - phi[c]);
                        }
                        self.inverse[c] * b
                    })
                    .collect()
            })
            .collect();
    }

    /// The gas state at a located particle. `gas_volume_fraction` is the current ε_f per cell
    /// and `fixed_composition` the mass fractions (conversion order) used when the gas carries
    /// no species.
    pub fn sample<F: FluidSolver + ?Sized>(
        &self,
        fluid: &F,
        mesh: &Mesh,
        located: &Located,
        gas_volume_fraction: &[Real],
        species: Option<&SpeciesMap>,
        fixed_composition: &[Real; Species::COUNT],
    ) -> GasSample {
        self.sample_view(
            &fluid.state(),
            mesh,
            located,
            gas_volume_fraction,
            species,
            fixed_composition,
        )
    }

    /// [`GasInterpolator::sample`] from the gas state `gas` (a solver's [`FluidSolver::state`],
    /// which can be shared between threads when the solver cannot).
    pub fn sample_view(
        &self,
        gas: &GasView<'_>,
        mesh: &Mesh,
        located: &Located,
        gas_volume_fraction: &[Real],
        species: Option<&SpeciesMap>,
        fixed_composition: &[Real; Species::COUNT],
    ) -> GasSample {
        let c = located.cell;
        let r = &located.rotation;
        let mut mass_fractions = *fixed_composition;
        if let Some(map) = species {
            for (i, &g) in map.gas_index.iter().enumerate() {
                mass_fractions[i] = gas.mass_fraction(g).map_or(0.0, |y| y[c]);
            }
        }
        let mut sample = GasSample {
            velocity: r * gas.velocity[c],
            temperature: gas.temperature[c],
            pressure: gas.pressure[c],
            pressure_gradient: r * gas.pressure_gradient[c],
            density: gas.density[c],
            viscosity: gas.viscosity[c],
            mass_fractions,
            gas_volume_fraction: gas_volume_fraction.get(c).copied().unwrap_or(1.0),
        };
        if self.method != InterpolationMethod::GradientCorrected || self.scalar_gradients.is_empty()
        {
            return sample;
        }
        let offset = located.point - mesh.cell_centres()[c];
        let u = gas.velocity;
        let (mut lo, mut hi) = (u[c], u[c]);
        for (m, _, rot) in &self.neighbours[c] {
            let v = rot * u[*m];
            lo = lo.inf(&v);
            hi = hi.sup(&v);
        }
        let corrected = u[c] + self.velocity_gradient[c].transpose() * offset;
        sample.velocity = r * corrected.sup(&lo).inf(&hi);
        let fields = scalar_fields(gas, species);
        let bounded = |k: usize| -> Real {
            let phi = &fields[k];
            let (mut lo, mut hi) = (phi[c], phi[c]);
            for (m, _, _) in &self.neighbours[c] {
                lo = lo.min(phi[*m]);
                hi = hi.max(phi[*m]);
            }
            (phi[c] + self.scalar_gradients[k][c].dot(&offset)).clamp(lo, hi)
        };
        sample.temperature = bounded(T);
        sample.pressure = bounded(P);
        sample.density = bounded(RHO);
        sample.viscosity = bounded(MU);
        if let Some(map) = species {
            let mut sum = 0.0;
            for i in 0..map.gas_index.len() {
                sample.mass_fractions[i] = bounded(Y0 + i);
                sum += sample.mass_fractions[i];
            }
            if sum > 0.0 {
                for y in sample.mass_fractions.iter_mut().take(map.gas_index.len()) {
                    *y /= sum;
                }
            }
        }
        sample
    }
}

/// T, p, ρ, μ and the mass fractions (conversion order), borrowed from the solver.
fn scalar_fields<'a>(gas: &GasView<'a>, species: Option<&SpeciesMap>) -> Vec<&'a [Real]> {
    let mut fields = vec![gas.temperature, gas.pressure, gas.density, gas.viscosity];
    if let Some(map) = species {
        for &g in &map.gas_index {
            if let Some(y) = gas.mass_fraction(g) {
                fields.push(y);
            }
        }
    }
    fields
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::location::{CellLocator, LocatorParams};
    use crate::prescribed_gas::PrescribedGas;
    use std::sync::Arc;
    use xdem_cfd::mesh::block::BoxMesh;

    #[test]
    fn species_sets_must_match() {
        let gas = vec!["N2".to_string(), "o2".to_string()];
        let map = SpeciesMap::new(&gas, &[Species::O2, Species::N2])
            .unwrap()
            .unwrap();
        assert_eq!(map.gas_index, vec![1, 0]);
        assert!(SpeciesMap::new(&[], &[Species::O2]).unwrap().is_none());
        let err = SpeciesMap::new(&gas, &[Species::O2, Species::CO]).unwrap_err();
        assert!(matches!(err, CouplingError::SpeciesMismatch { .. }));
    }

    #[test]
    fn gradient_correction_is_exact_for_linear_fields_inside_and_bounded() {
        let mesh = Arc::new(
            BoxMesh {
                cells: [6, 5, 4],
                ..BoxMesh::default()
            }
            .build()
            .unwrap(),
        );
        let mut gas = PrescribedGas::uniform(mesh.clone(), 1.2, 1.8e-5, 300.0, 1e5);
        for (c, x) in mesh.cell_centres().iter().enumerate() {
            gas.temperature[c] = 300.0 + 100.0 * x.x + 50.0 * x.z;
            gas.velocity[c] = Vec3::new(x.y, 2.0 * x.x, 0.0);
        }
        let mut interp = GasInterpolator::new(&mesh, InterpolationMethod::GradientCorrected);
        interp.update(&gas, None);
        let locator = CellLocator::new(&mesh, LocatorParams::default()).unwrap();
        let x = Vec3::new(0.47, 0.52, 0.41);
        let located = locator.locate(&mesh, x).unwrap();
        let s = interp.sample(&gas, &mesh, &located, &[], None, &[0.0; Species::COUNT]);
        assert!((s.temperature - (300.0 + 47.0 + 20.5)).abs() < 1e-9);
        assert!((s.velocity - Vec3::new(0.52, 0.94, 0.0)).norm() < 1e-12);
        let cell = InterpolationMethod::CellValue;
        let plain = GasInterpolator::new(&mesh, cell);
        let s0 = plain.sample(&gas, &mesh, &located, &[], None, &[0.0; Species::COUNT]);
        assert_eq!(s0.temperature, gas.temperature[located.cell]);
        // A hot spot: the corrected value never leaves the neighbours' range.
        gas.temperature[located.cell] = 2000.0;
        interp.update(&gas, None);
        let s = interp.sample(&gas, &mesh, &located, &[], None, &[0.0; Species::COUNT]);
        assert!(s.temperature <= 2000.0 && s.temperature > 300.0);
    }
}
