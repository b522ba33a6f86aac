//! The momentum equation (paper Eq. 17) with the porous resistance of Eqs 20–21: the matrix of
//! the interstitial velocity and its optional predictor solve; rhoPimpleFoam's `UEqn.H`.

use super::domain::GasDomain;
use super::resistance::PorousResistance;
use super::solver::PorousReactingSolver;
use crate::error::CfdResult;
use crate::fluid::Exchange;
use crate::fvc;
use crate::fvm;
use crate::matrix::FvMatrix;
use crate::mesh::PatchKind;
use xdem_core::{Real, Vec3};

impl<R: PorousResistance, D: GasDomain> PorousReactingSolver<R, D> {
    /// The momentum matrix of Eq. 17 without the pressure gradient (the pressure correction
    /// takes its A and H), after the optional predictor solve with `−ε ∇p`.
    pub(super) fn momentum_equation(
        &mut self,
        dt: Real,
        exchange: &Exchange,
        final_outer: bool,
        residuals: &mut Vec<(String, Real)>,
    ) -> CfdResult<FvMatrix<Vec3>> {
        let mesh = &*self.mesh;
        let n = mesh.n_cells();
        let params = &self.params;
        let gas_mass = &self.work.gas_mass_per_volume;
        let gas_mass_old = &self.state.gas_mass_per_volume_old;
        let eps_mu_faces = self.momentum_diffusivity()?;
        let mut implicit = vec![0.0; n];
        if params.porous_resistance {
            for c in 0..n {
                implicit[c] = self.resistance.coefficient(
                    self.state.porosity[c],
                    self.state.density[c],
                    self.state.viscosity[c],
                    self.state.velocity.values[c].norm(),
                );
            }
        }
        if !exchange.momentum_implicit.is_empty() {
            for c in 0..n {
                implicit[c] += exchange.momentum_implicit[c];
            }
        }
        // ∇u (Gauss linear) once, for the convection, the Laplacian's correction and the
        // transpose part of the stress.
        let grad_u = fvc::gauss_grad(mesh, &self.state.velocity);
        let (convection, diffusion) = self.domain.div_and_laplacian(
            mesh,
            &self.state.flux,
            &eps_mu_faces,
            &self.state.velocity,
            params.momentum_convection,
            params.non_orthogonal_correction,
            Some(&grad_u),
        )?;
        let mut u_eqn =
            fvm::ddt_conservative(mesh, gas_mass, gas_mass_old, &self.state.velocity, dt)
                + convection
                - diffusion
                + fvm::sp(mesh, &implicit, &self.state.velocity);
        let transpose = self.viscous_transpose(&eps_mu_faces, &grad_u)?;
        for (s, t) in u_eqn.source.iter_mut().zip(&transpose) {
            *s += *t;
        }
        if !exchange.momentum_explicit.is_empty() {
            u_eqn = u_eqn.equals_field(mesh, &exchange.momentum_explicit);
        }
        if !final_outer {
            u_eqn.relax(mesh, &self.state.velocity, params.relaxation_u);
        }
        if params.momentum_predictor {
            let pressure_force: Vec<Vec3> = (0..n)
                .map(|c| -self.state.pressure_gradient[c] * self.state.porosity[c])
                .collect();
            let predictor = u_eqn.clone().equals_field(mesh, &pressure_force);
            let performance = self.domain.solve_vector(
                &predictor,
                mesh,
                &mut self.state.velocity,
                &params.u_solver,
                &mut self.work.u_workspaces,
                Some(&self.state.flux),
            )?;
            for p in performance {
                residuals.push((p.field, p.initial_residual));
            }
            self.domain.agree(self.state.velocity.check_finite())?;
        }
        Ok(u_eqn)
    }

    /// ε (μ + μ_t) per face: interpolated inside; on walls with the wall-function viscosity.
    fn momentum_diffusivity(&self) -> CfdResult<Vec<Real>> {
        let mesh = &*self.mesh;
        let n = mesh.n_cells();
        let mu_t = self.turbulence.eddy_viscosity();
        let cells: Vec<Real> = (0..n)
            .map(|c| {
                self.state.porosity[c] * (self.state.viscosity[c] + mu_t.map_or(0.0, |m| m[c]))
            })
            .collect();
        let mut faces = self.interpolate_cells(&cells)?;
        if let Some(mu_t_wall) = self.turbulence.wall_viscosity() {
            for (p, patch) in mesh.patches().iter().enumerate() {
                if !self.is_wall(p) {
                    continue;
                }
                for f in patch.faces() {
                    let o = mesh.owner()[f];
                    faces[f] = self.state.porosity[o] * (self.state.viscosity[o] + mu_t_wall[f]);
                }
            }
        }
        Ok(faces)
    }

    /// The explicit part of `∇·(ε τ)` beyond the Laplacian, volume-integrated per cell:
    /// `Σ_f Γ_f (∇u_f^T − ⅔ (∇·u)_f I)·S_f` with `Γ_f = ε (μ + μ_t)` per face (OpenFOAM's
    /// `fvc::div((rho*nuEff)*dev2(T(grad(U))))`). Face gradients: linear interpolation inside
    /// and across cyclic faces (the far gradient rotated), the owner gradient with its normal
    /// part replaced by the face-normal difference on the other patches. `grad`: the
    /// Gauss-linear ∇u per cell. Processor faces interpolate with the halo cell's gradient
    /// (exchanged here, collective), as internal faces.
    fn viscous_transpose(&self, gamma: &[Real], grad: &[xdem_core::Mat3]) -> CfdResult<Vec<Vec3>> {
        let mesh = &*self.mesh;
        let far_grad = self.domain.halo(grad)?;
        let mut out = vec![Vec3::zeros(); mesh.n_cells()];
        // With g_ij = ∂u_j/∂x_i, (∇uᵀ)·S has components Σ_i S_i ∂u_i/∂x_j = (g S)_j.
        let term = |g: &xdem_core::Mat3, s: &Vec3, gamma: Real| -> Vec3 {
            (g * s - s * (2.0 / 3.0 * g.trace())) * gamma
        };
        let (owner, neighbour, weights) = (mesh.owner(), mesh.neighbour(), mesh.weights());
        for f in 0..mesh.n_internal_faces() {
            let (o, nb) = (owner[f], neighbour[f]);
            let g = grad[o] * weights[f] + grad[nb] * (1.0 - weights[f]);
            let t = term(&g, &mesh.face_areas()[f], gamma[f]);
            out[o] += t;
            out[nb] -= t;
        }
        for (p, patch) in mesh.patches().iter().enumerate() {
            if matches!(patch.kind, PatchKind::Empty) {
                continue;
            }
            if self.domain.is_processor(p) {
                continue;
            }
            let coupling = mesh.cyclic(p);
            for (i, f) in patch.faces().enumerate() {
                let o = owner[f];
                let g = match coupling {
                    Some(c) => {
                        let r = &c.rotation;
                        let far = r * grad[c.neighbour_cells[i]] * r.transpose();
                        grad[o] * c.weights[i] + far * (1.0 - c.weights[i])
                    }
                    None => {
                        let normal = mesh.face_areas()[f] / mesh.face_area_magnitudes()[f];
                        let sn = (self.state.velocity.boundary[p].values[i]
                            - self.state.velocity.values[o])
                            * mesh.delta_coeffs()[f];
                        let along = grad[o].transpose() * normal;
                        grad[o] + normal * (sn - along).transpose()
                    }
                };
                out[o] += term(&g, &mesh.face_areas()[f], gamma[f]);
            }
        }
        if let Some(local) = self.domain.decomposed() {
            // The global internal face's interpolate: `w ∇u_P + w_N ∇u_N`.
            for (s, slot) in local.halo().iter().enumerate() {
                let (f, o) = (slot.face, slot.own_cell);
                let g = grad[o] * weights[f] + far_grad[s] * slot.weight;
                out[o] += term(&g, &mesh.face_areas()[f], gamma[f]);
            }
        }
        Ok(out)
    }
}
