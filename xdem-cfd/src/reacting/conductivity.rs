//! Effective conductivity of a packed bed for the gas enthalpy equation: the stagnant bed
//! conductivity λ₀ of Zehner & Schlünder (1970) and the thermal dispersion of the flow
//! through the bed, axial and radial (VDI Heat Atlas, 2nd ed. 2010, sections D6.3 and M7).
//!
//! With [`BedConductivity::PackedBed`] the conduction term of Eq. 18, `∇·(ε λ_f/c_p ∇h)`,
//! becomes `∇·(Λ/c_p ∇h)` with the bed's effective conductivity tensor
//! `Λ = λ_rad I + (λ_ax − λ_rad) û ûᵀ` (W/(m·K) per m² of bed cross-section), û the local
//! flow direction: the pseudo-homogeneous bed conductivity, which already counts the
//! conduction through the solid, put into the gas equation.

use super::domain::GasDomain;
use super::resistance::PorousResistance;
use super::solver::PorousReactingSolver;
use crate::error::CfdResult;
use crate::mesh::Mesh;
use xdem_core::{CoreError, Real, Vec3};

/// How the enthalpy equation of the porous solver conducts heat (`params.bed_conductivity`).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub enum BedConductivity {
    /// Molecular conduction of the gas in its void fraction, `ε λ_f` (isotropic); the
    /// default, as before this option existed.
    #[default]
    Molecular,
    /// A packed bed of spheres: Zehner–Schlünder's stagnant λ₀ in every cell with ε < 1, plus
    /// the thermal dispersion of the flow if asked; cells with ε = 1 (no bed) conduct as
    /// [`BedConductivity::Molecular`].
    PackedBed(PackedBedConductivity),
}

/// The packed-bed conductivity model: spheres of one diameter and one solid conductivity.
///
/// Per cell of porosity ε < 1, with the gas conductivity λ_f, density ρ and heat capacity c_p
/// and the superficial velocity `u_s = ε u`:
/// - stagnant: `λ₀ = λ_f k_bed(ε, λ_s/λ_f)` ([`zehner_schlunder`]);
/// - with [`ThermalDispersion`]: the Péclet number of the particle `Pe = |u_s| ρ c_p d/λ_f`,
///   `λ_ax = λ₀ + K_ax Pe λ_f` along the flow and `λ_rad = λ₀ + Pe λ_f/K_r` across it.
///
/// The face conductance of the enthalpy Laplacian is the tensor projected on the face normal,
/// `n·Λ·n |S|/d` (each cell's tensor projected, then interpolated linearly). The part of
/// `Λ ∇T` along the face (the off-diagonal of Λ in the face frame) is left out: exact where the
/// flow is parallel or normal to the faces (a column along a mesh axis), an approximation
/// where it crosses the faces obliquely. On a rotational cyclic patch the neighbour's flow
/// direction is taken unrotated.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PackedBedConductivity {
    /// Conductivity of the particles' solid λ_s (W/(m·K)).
    pub solid_conductivity: Real,
    /// Particle diameter d (m), the length of the dispersion's Péclet number.
    pub particle_diameter: Real,
    /// The thermal dispersion of the flow; `None`: the stagnant λ₀ alone (isotropic).
    pub dispersion: Option<ThermalDispersion>,
}

/// Thermal dispersion coefficients (VDI Heat Atlas, 2nd ed. 2010, M7: axial dispersion with
/// `Pe/K_ax`, K_ax = 2; radial after Bauer & Schlünder 1978, `K_1 Pe` with K_1 = 1/8 for
/// d/D → 0, without the wall damping function).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ThermalDispersion {
    /// K_ax in `λ_ax = λ₀ + K_ax Pe λ_f` (–); 0.5 in the VDI Heat Atlas (its `Pe/2`).
    pub axial: Real,
    /// K_r in `λ_rad = λ₀ + Pe λ_f/K_r` (–); 8 for particles small against the bed diameter.
    pub radial: Real,
}

impl Default for ThermalDispersion {
    /// K_ax = 0.5, K_r = 8.
    fn default() -> Self {
        ThermalDispersion {
            axial: 0.5,
            radial: 8.0,
        }
    }
}

/// Zehner–Schlünder's shape factor of spheres, `B = 1.25 ((1 − ε)/ε)^(10/9)` (–), for
/// porosity ε (–).
pub fn sphere_shape_factor(porosity: Real) -> Real {
    1.25 * ((1.0 - porosity) / porosity).powf(10.0 / 9.0)
}

/// The stagnant bed conductivity of spheres over the fluid's, `k_bed = λ₀/λ_f` (–), for
/// porosity ε (–) and conductivity ratio `κ = λ_s/λ_f` (–): Zehner & Schlünder,
/// Chem. Ing. Tech. 42 (1970) 933–941, in the form of the VDI Heat Atlas (2nd ed. 2010, D6.3)
/// without radiation, without the Smoluchowski effect (gas at ordinary pressure, particles
/// much larger than the mean free path) and without contact flattening (φ = 0):
///
/// `k_bed = 1 − √(1 − ε) + √(1 − ε) k_c`,
/// `k_c = 2/N [B (κ − 1)/(N² κ) ln(κ/B) − (B + 1)/2 − (B − 1)/N]`, `N = 1 − B/κ`,
/// B from [`sphere_shape_factor`].
///
/// k_c is smooth through N = 0 (κ = B), where the closed form cancels; there (|N| < 0.05) its
/// Taylor series in N is summed instead, whose truncation error (~N⁷) and the closed form's
/// cancellation error beyond are both below 1e-9. κ = 1 gives 1, ε = 1 gives 1.
///
/// # Errors
/// A porosity outside (0, 1] or a ratio that is not finite and > 0, naming the value.
pub fn zehner_schlunder(porosity: Real, conductivity_ratio: Real) -> CfdResult<Real> {
    if !(porosity > 0.0 && porosity <= 1.0) {
        return Err(CoreError::invalid("bed porosity", porosity, "a value in (0, 1]").into());
    }
    xdem_core::validate::positive("solid-to-gas conductivity ratio", conductivity_ratio)?;
    Ok(stagnant_ratio(porosity, conductivity_ratio))
}

/// [`zehner_schlunder`] without the checks (ε in (0, 1], κ > 0 finite).
fn stagnant_ratio(porosity: Real, kappa: Real) -> Real {
    let root = (1.0 - porosity).sqrt();
    if root == 0.0 {
        return 1.0;
    }
    let b = sphere_shape_factor(porosity);
    let n = 1.0 - b / kappa;
    let core = if n.abs() < 0.05 {
        // Series of k_c about N = 0 (κ = B/(1 − N)), coefficients of N⁰ … N⁶.
        let coefficients = [
            2.0 * b / 3.0 + 1.0 / 3.0,
            b / 2.0 + 1.0 / 6.0,
            2.0 * b / 5.0 + 1.0 / 10.0,
            b / 3.0 + 1.0 / 15.0,
            2.0 * b / 7.0 + 1.0 / 21.0,
            b / 4.0 + 1.0 / 28.0,
            2.0 * b / 9.0 + 1.0 / 36.0,
        ];
        coefficients.iter().rev().fold(0.0, |sum, c| sum * n + c)
    } else {
        2.0 / n
            * (b * (kappa - 1.0) / (n * n * kappa) * (kappa / b).ln()
                - (b + 1.0) / 2.0
                - (b - 1.0) / n)
    };
    1.0 - root + root * core
}

impl PackedBedConductivity {
    /// Checks λ_s and d (finite, > 0) and the dispersion coefficients (K_ax finite ≥ 0,
    /// K_r finite > 0), naming the value.
    pub fn validate(&self) -> CfdResult<()> {
        use xdem_core::validate::positive;
        positive("bed solid conductivity", self.solid_conductivity)?;
        positive("bed particle diameter", self.particle_diameter)?;
        if let Some(dispersion) = &self.dispersion {
            if !(dispersion.axial.is_finite() && dispersion.axial >= 0.0) {
                return Err(CoreError::invalid(
                    "axial dispersion coefficient K_ax",
                    dispersion.axial,
                    "a finite value ≥ 0",
                )
                .into());
            }
            positive("radial dispersion coefficient K_r", dispersion.radial)?;
        }
        Ok(())
    }

    /// The stagnant bed conductivity λ₀ (W/(m·K)) at porosity ε (–) and gas conductivity λ_f
    /// (W/(m·K)); λ_f at ε = 1.
    pub fn stagnant(&self, porosity: Real, fluid_conductivity: Real) -> Real {
        fluid_conductivity * stagnant_ratio(porosity, self.solid_conductivity / fluid_conductivity)
    }

    /// `(λ_ax, λ_rad)` (W/(m·K)) along and across the flow at porosity ε (–), gas
    /// conductivity λ_f (W/(m·K)) and superficial heat-capacity flux `|u_s| ρ c_p`
    /// (W/(m²·K)); both λ₀ without dispersion, both λ_f at ε = 1.
    pub fn principal(
        &self,
        porosity: Real,
        fluid_conductivity: Real,
        capacity_flux: Real,
    ) -> (Real, Real) {
        if porosity >= 1.0 {
            return (fluid_conductivity, fluid_conductivity);
        }
        let stagnant = self.stagnant(porosity, fluid_conductivity);
        match &self.dispersion {
            None => (stagnant, stagnant),
            Some(dispersion) => {
                // Pe λ_f = |u_s| ρ c_p d.
                let pe_lambda = capacity_flux * self.particle_diameter;
                (
                    stagnant + dispersion.axial * pe_lambda,
                    stagnant + pe_lambda / dispersion.radial,
                )
            }
        }
    }
}

/// One cell's conductivity tensor over c_p: `(λ_ax/c_p, λ_rad/c_p, û)`; Λ/c_p projected on a
/// unit normal n is `λ_rad/c_p + (λ_ax − λ_rad)/c_p (û·n)²`.
#[derive(Debug, Clone, Copy)]
struct CellTensor {
    axial: Real,
    radial: Real,
    direction: Vec3,
}

impl CellTensor {
    fn project(&self, normal: &Vec3) -> Real {
        let cos = self.direction.dot(normal);
        self.radial + (self.axial - self.radial) * cos * cos
    }
}

/// Face diffusivities `n·Λ·n/c_p` (+ the isotropic `turbulent` per cell, kg/(m·s)) of the
/// enthalpy Laplacian: each cell's tensor projected on the face normal and interpolated with
/// the mesh weights; non-coupled boundary faces take the owner's.
fn face_diffusivities(mesh: &Mesh, cells: &[CellTensor], turbulent: &[Real]) -> Vec<Real> {
    let (owner, neighbour) = (mesh.owner(), mesh.neighbour());
    let weights = mesh.weights();
    let value = |c: usize, normal: &Vec3| cells[c].project(normal) + turbulent[c];
    let normal = |f: usize| mesh.face_areas()[f] / mesh.face_area_magnitudes()[f];
    let mut out = Vec::with_capacity(mesh.n_faces());
    for f in 0..mesh.n_internal_faces() {
        let n = normal(f);
        out.push(weights[f] * value(owner[f], &n) + (1.0 - weights[f]) * value(neighbour[f], &n));
    }
    for (p, patch) in mesh.patches().iter().enumerate() {
        let coupling = mesh.cyclic(p);
        for i in 0..patch.size {
            let f = patch.start + i;
            let n = normal(f);
            let own = value(owner[f], &n);
            out.push(match coupling {
                Some(c) => {
                    c.weights[i] * own + (1.0 - c.weights[i]) * value(c.neighbour_cells[i], &n)
                }
                None => own,
            });
        }
    }
    out
}

impl<R: PorousResistance, D: GasDomain> PorousReactingSolver<R, D> {
    /// `(λ_ax, λ_rad)` (W/(m·K)) per cell of the conduction in force: `(ε λ_f, ε λ_f)` with
    /// [`BedConductivity::Molecular`], else [`PackedBedConductivity::principal`] at the
    /// cell's porosity, gas conductivity and superficial heat-capacity flux `ε ρ |u| c_p`
    /// (the laminar part only; a turbulence model adds `ε μ_t c_p/Pr_t`).
    pub fn effective_conductivity(&self) -> Vec<(Real, Real)> {
        let s = &self.state;
        (0..self.mesh.n_cells())
            .map(|c| match &self.params.bed_conductivity {
                BedConductivity::Molecular => {
                    let lambda = s.porosity[c] * s.conductivity[c];
                    (lambda, lambda)
                }
                BedConductivity::PackedBed(model) => model.principal(
                    s.porosity[c],
                    s.conductivity[c],
                    s.porosity[c] * s.density[c] * s.velocity.values[c].norm() * s.heat_capacity[c],
                ),
            })
            .collect()
    }

    /// Face diffusivities of the enthalpy Laplacian for the packed-bed model `model`:
    /// `n·Λ·n/c_p + ε μ_t/Pr_t` per face (kg/(m·s)). Decomposed, processor faces interpolate
    /// with the halo cell's tensor (exchanged here; collective).
    pub(super) fn packed_bed_diffusivities(
        &self,
        model: &PackedBedConductivity,
    ) -> CfdResult<Vec<Real>> {
        let s = &self.state;
        let n = self.mesh.n_cells();
        let prandtl_t = self.turbulence.prandtl_turbulent();
        let mu_t = self.turbulence.eddy_viscosity();
        let cells: Vec<CellTensor> = (0..n)
            .map(|c| {
                let speed = s.velocity.values[c].norm();
                let (axial, radial) = model.principal(
                    s.porosity[c],
                    s.conductivity[c],
                    s.porosity[c] * s.density[c] * speed * s.heat_capacity[c],
                );
                let direction = if speed > 0.0 {
                    s.velocity.values[c] / speed
                } else {
                    Vec3::zeros()
                };
                CellTensor {
                    axial: axial / s.heat_capacity[c],
                    radial: radial / s.heat_capacity[c],
                    direction,
                }
            })
            .collect();
        let turbulent: Vec<Real> = (0..n)
            .map(|c| s.porosity[c] * mu_t.map_or(0.0, |m| m[c]) / prandtl_t)
            .collect();
        let mut faces = face_diffusivities(&self.mesh, &cells, &turbulent);
        if let Some(local) = self.domain.decomposed() {
            let mesh = &*self.mesh;
            let axial: Vec<Real> = cells.iter().map(|t| t.axial).collect();
            let radial: Vec<Real> = cells.iter().map(|t| t.radial).collect();
            let direction: Vec<Vec3> = cells.iter().map(|t| t.direction).collect();
            let (axial, radial) = (self.domain.halo(&axial)?, self.domain.halo(&radial)?);
            let direction = self.domain.halo(&direction)?;
            let turbulent_far = self.domain.halo(&turbulent)?;
            for (s, slot) in local.halo().iter().enumerate() {
                let (f, o) = (slot.face, slot.own_cell);
                let normal = mesh.face_areas()[f] / mesh.face_area_magnitudes()[f];
                let far = CellTensor {
                    axial: axial[s],
                    radial: radial[s],
                    direction: direction[s],
                };
                let own = cells[o].project(&normal) + turbulent[o];
                faces[f] = mesh.weights()[f] * own
                    + slot.weight * (far.project(&normal) + turbulent_far[s]);
            }
        }
        Ok(faces)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_is_axial_along_the_flow_and_radial_across() {
        let cell = CellTensor {
            axial: 3.0,
            radial: 1.0,
            direction: Vec3::new(1.0, 0.0, 0.0),
        };
        assert_eq!(cell.project(&Vec3::new(1.0, 0.0, 0.0)), 3.0);
        assert_eq!(cell.project(&Vec3::new(-1.0, 0.0, 0.0)), 3.0);
        assert_eq!(cell.project(&Vec3::new(0.0, 1.0, 0.0)), 1.0);
        // 45°: the mean of the two.
        let diagonal = Vec3::new(1.0, 1.0, 0.0).normalize();
        assert!((cell.project(&diagonal) - 2.0).abs() < 1e-15);
    }

    #[test]
    fn series_and_closed_form_agree_where_they_meet() {
        // Either side of |N| = 0.05 for ε = 0.4: the two evaluations of one smooth function.
        let b = sphere_shape_factor(0.4);
        for n in [0.0499999, 0.0500001, -0.0499999, -0.0500001] {
            let kappa = b / (1.0 - n);
            let value = stagnant_ratio(0.4, kappa);
            let nearby = stagnant_ratio(0.4, b / (1.0 - n.signum() * 0.05));
            assert!(
                (value - nearby).abs() < 1e-6,
                "N = {n}: {value} vs {nearby}"
            );
        }
    }
}
