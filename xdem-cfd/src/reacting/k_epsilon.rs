//! The standard k–ε transport equations with wall functions, solved after the pressure and the
//! scalars of the last outer corrector, and the eddy viscosity μ_t they give (it enters the
//! diffusivities of Eqs 17–19); rhoPimpleFoam's `turbulence->correct()`.

use super::params::GasBoundary;
use super::resistance::PorousResistance;
use super::solver::PorousReactingSolver;
use super::turbulence::TurbulenceModel;
use crate::error::CfdResult;
use crate::field::VolScalarField;
use crate::fvc;
use crate::fvm;
use xdem_core::Real;

/// The k–ε state: fields, eddy viscosity per cell and on wall faces.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub(super) struct TurbulenceFields {
    pub(super) k: VolScalarField,
    pub(super) epsilon: VolScalarField,
    /// μ_t per cell (Pa·s).
    pub(super) mu_t: Vec<Real>,
    /// μ_t,w per face (Pa·s), non-zero only on wall faces.
    pub(super) mu_t_wall: Vec<Real>,
}

impl<R: PorousResistance> PorousReactingSolver<R> {
    /// Eddy viscosity μ_t (Pa·s) of cell `c` (0 when laminar).
    pub(super) fn eddy_viscosity(&self, c: usize) -> Real {
        self.state.turbulence.as_ref().map_or(0.0, |t| t.mu_t[c])
    }

    /// Whether patch `p` is a no-slip wall (wall functions apply).
    pub(super) fn is_wall(&self, p: usize) -> bool {
        matches!(
            self.boundaries[p],
            Some(GasBoundary::Wall { .. } | GasBoundary::MovingWall { .. })
        )
    }

    /// μ_t = ρ C_μ k²/ϵ per cell and the wall-function μ_t,w per wall face.
    pub(super) fn update_eddy_viscosity(&mut self) {
        let TurbulenceModel::KEpsilon(tp) = self.params.turbulence else {
            return;
        };
        let mesh = &*self.mesh;
        let y_plus_lam = tp.y_plus_laminar();
        let walls: Vec<bool> = (0..mesh.patches().len()).map(|p| self.is_wall(p)).collect();
        let Some(t) = &mut self.state.turbulence else {
            return;
        };
        for c in 0..mesh.n_cells() {
            let k = t.k.values[c];
            let e = t.epsilon.values[c];
            t.mu_t[c] = self.state.density[c] * tp.c_mu * k * k / e;
        }
        for (p, patch) in mesh.patches().iter().enumerate() {
            if !walls[p] {
                continue;
            }
            for f in patch.faces() {
                let o = mesh.owner()[f];
                let y = 1.0 / mesh.delta_coeffs()[f];
                t.mu_t_wall[f] = tp.wall_viscosity(
                    t.k.values[o],
                    y,
                    self.state.viscosity[o],
                    self.state.density[o],
                    y_plus_lam,
                );
            }
        }
    }

    /// One pass of the k and ϵ equations, then μ_t.
    pub(super) fn solve_turbulence(
        &mut self,
        dt: Real,
        residuals: &mut Vec<(String, Real)>,
    ) -> CfdResult<()> {
        let TurbulenceModel::KEpsilon(tp) = self.params.turbulence else {
            return Ok(());
        };
        let mesh = &*self.mesh;
        let n = mesh.n_cells();
        const K_MIN: Real = 1e-15;
        const EPSILON_MIN: Real = 1e-15;
        let grad_u = fvc::grad(
            mesh,
            &self.state.velocity,
            crate::fvc::GradScheme::GaussLinear,
        );
        let Some(turbulence) = self.state.turbulence.as_ref() else {
            return Ok(());
        };
        let k_now = turbulence.k.values.clone();
        let epsilon_now = turbulence.epsilon.values.clone();
        let mu_t = turbulence.mu_t.clone();
        let mu_t_wall = turbulence.mu_t_wall.clone();
        let mut production = vec![0.0; n];
        let mut divergence = vec![0.0; n];
        for c in 0..n {
            let g = &grad_u[c];
            let trace = g.trace();
            let two_symm_dot = (g + g.transpose()).component_mul(g).sum();
            production[c] = mu_t[c] * (two_symm_dot - 2.0 / 3.0 * trace * trace);
            divergence[c] = trace;
        }
        // Wall cells: G and ϵ from the log law, averaged over the cell's wall faces.
        let mut wall_faces_of_cell = vec![0usize; n];
        for (p, patch) in mesh.patches().iter().enumerate() {
            if self.is_wall(p) {
                for f in patch.faces() {
                    wall_faces_of_cell[mesh.owner()[f]] += 1;
                }
            }
        }
        let mut wall_production = vec![0.0; n];
        let mut wall_epsilon = vec![0.0; n];
        let c_mu_quarter = tp.c_mu.powf(0.25);
        for (p, patch) in mesh.patches().iter().enumerate() {
            if !self.is_wall(p) {
                continue;
            }
            for (i, f) in patch.faces().enumerate() {
                let o = mesh.owner()[f];
                let weight = 1.0 / wall_faces_of_cell[o] as Real;
                let y = 1.0 / mesh.delta_coeffs()[f];
                let normal = mesh.face_areas()[f] / mesh.face_area_magnitudes()[f];
                let relative =
                    self.state.velocity.values[o] - self.state.velocity.boundary[p].values[i];
                let tangential = relative - normal * relative.dot(&normal);
                let shear_rate = tangential.norm() / y;
                let k = k_now[o].max(K_MIN);
                wall_production[o] += weight
                    * (self.state.viscosity[o] + mu_t_wall[f])
                    * shear_rate
                    * c_mu_quarter
                    * k.sqrt()
                    / (tp.kappa * y);
                wall_epsilon[o] += weight * tp.c_mu.powf(0.75) * k.powf(1.5) / (tp.kappa * y);
            }
        }
        for c in 0..n {
            if wall_faces_of_cell[c] > 0 {
                production[c] = wall_production[c];
            }
        }
        let gas_mass = &self.work.gas_mass_per_volume;
        let diffusivity = |sigma: Real| -> Vec<Real> {
            let cells: Vec<Real> = (0..n)
                .map(|c| self.state.porosity[c] * (self.state.viscosity[c] + mu_t[c] / sigma))
                .collect();
            self.interpolate_cells(&cells)
        };
        let gamma_epsilon = diffusivity(tp.sigma_epsilon);
        let gamma_k = diffusivity(tp.sigma_k);

        // ϵ equation.
        let mut implicit = vec![0.0; n];
        let mut explicit = vec![0.0; n];
        for c in 0..n {
            let ratio = epsilon_now[c] / k_now[c].max(K_MIN);
            explicit[c] = self.state.porosity[c] * tp.c1 * production[c] * ratio;
            implicit[c] = self.state.porosity[c] * tp.c2 * self.state.density[c] * ratio;
            let compression = 2.0 / 3.0 * tp.c1 * gas_mass[c] * divergence[c];
            if compression > 0.0 {
                implicit[c] += compression;
            } else {
                explicit[c] -= compression * epsilon_now[c];
            }
        }
        let turbulence = self.state.turbulence.as_mut().expect("checked above");
        let scheme = self.params.scalar_convection;
        let corrected = self.params.non_orthogonal_correction;
        let mut eqn = (fvm::ddt_conservative(
            mesh,
            gas_mass,
            &self.state.gas_mass_per_volume_old,
            &turbulence.epsilon,
            dt,
        ) + fvm::div(mesh, &self.state.flux, &turbulence.epsilon, scheme)
            - fvm::laplacian(mesh, &gamma_epsilon, &turbulence.epsilon, corrected)
            + fvm::sp(mesh, &implicit, &turbulence.epsilon))
        .equals_field(mesh, &explicit);
        // Wall cells: ϵ fixed to its log-law value by a dominant implicit source.
        for c in 0..n {
            if wall_faces_of_cell[c] > 0 {
                let penalty = 1e10 * eqn.diag[c].abs().max(Real::MIN_POSITIVE);
                eqn.diag[c] += penalty;
                eqn.source[c] += penalty * wall_epsilon[c];
            }
        }
        let performance = eqn.solve(
            mesh,
            &mut turbulence.epsilon,
            &self.params.scalar_solver,
            &mut self.work.scalar_workspace,
            Some(&self.state.flux),
        )?;
        residuals.push(("epsilon".into(), performance[0].initial_residual));
        for v in &mut turbulence.epsilon.values {
            *v = v.max(EPSILON_MIN);
        }
        turbulence.epsilon.check_finite()?;

        // k equation (ϵ/k from the new ϵ, implicit in k).
        for c in 0..n {
            explicit[c] = self.state.porosity[c] * production[c];
            implicit[c] = gas_mass[c] * turbulence.epsilon.values[c] / k_now[c].max(K_MIN);
            let compression = 2.0 / 3.0 * gas_mass[c] * divergence[c];
            if compression > 0.0 {
                implicit[c] += compression;
            } else {
                explicit[c] -= compression * k_now[c];
            }
        }
        let eqn = (fvm::ddt_conservative(
            mesh,
            gas_mass,
            &self.state.gas_mass_per_volume_old,
            &turbulence.k,
            dt,
        ) + fvm::div(mesh, &self.state.flux, &turbulence.k, scheme)
            - fvm::laplacian(mesh, &gamma_k, &turbulence.k, corrected)
            + fvm::sp(mesh, &implicit, &turbulence.k))
        .equals_field(mesh, &explicit);
        let performance = eqn.solve(
            mesh,
            &mut turbulence.k,
            &self.params.scalar_solver,
            &mut self.work.scalar_workspace,
            Some(&self.state.flux),
        )?;
        residuals.push(("k".into(), performance[0].initial_residual));
        for v in &mut turbulence.k.values {
            *v = v.max(K_MIN);
        }
        turbulence.k.check_finite()?;
        turbulence.k.correct_boundary(mesh, Some(&self.state.flux));
        turbulence
            .epsilon
            .correct_boundary(mesh, Some(&self.state.flux));
        self.update_eddy_viscosity();
        Ok(())
    }
}
