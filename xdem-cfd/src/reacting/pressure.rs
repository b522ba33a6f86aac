//! The compressible pressure correction (paper Eq. 16): the Rhie–Chow predicted flux, the
//! pressure equation, the conservative flux, the density from continuity and the corrected
//! velocity; rhoPimpleFoam's `pEqn.H`.

use super::domain::GasDomain;
use super::resistance::PorousResistance;
use super::solver::PorousReactingSolver;
use crate::error::CfdResult;
use crate::fvc;
use crate::matrix::FvMatrix;
use xdem_core::{CoreError, Location, Real, Vec3};

impl<R: PorousResistance, D: GasDomain> PorousReactingSolver<R, D> {
    /// One pressure correction (Eq. 16); returns the initial residual of the pressure solve.
    pub(super) fn correct_pressure(
        &mut self,
        u_eqn: &FvMatrix<Vec3>,
        dt: Real,
        mass_source: &[Real],
        final_solve: bool,
    ) -> CfdResult<Real> {
        let mesh = &*self.mesh;
        let n = mesh.n_cells();
        let volumes = mesh.cell_volumes();
        let r_au: Vec<Real> = u_eqn.a(mesh).iter().map(|a| 1.0 / a).collect();
        let h = u_eqn.h(mesh, &self.state.velocity);
        let mut hby_a = self.state.velocity.clone_without_history();
        hby_a.name = "HbyA".into();
        for c in 0..n {
            hby_a.values[c] = h[c] * r_au[c];
        }
        self.domain
            .refresh(mesh, &mut hby_a, Some(&self.state.flux))?;
        let face_gas_mass = self.face_gas_mass_per_volume()?;
        let mut phi_hby_a: Vec<Real> = fvc::flux(mesh, &hby_a)
            .iter()
            .zip(&face_gas_mass)
            .map(|(u, rho)| u * rho)
            .collect();
        if self.params.ddt_flux_correction {
            self.add_ddt_flux_correction(&mut phi_hby_a, &r_au, dt)?;
        }
        // A mass-flow inlet fixes the face mass flux itself, not the velocity: the density at
        // the face follows the pressure iterate, and u ρ(p) would deliver ρ(p)/ρ(p_start) of
        // the flow the inlet prescribes.
        self.fix_mass_flow_inlet_fluxes(&mut phi_hby_a)?;
        let gamma_cells: Vec<Real> = (0..n)
            .map(|c| self.work.gas_mass_per_volume[c] * self.state.porosity[c] * r_au[c])
            .collect();
        let gamma = self.interpolate_cells(&gamma_cells)?;
        let divergence = fvc::surface_sum(mesh, &phi_hby_a);
        let mut p_eqn = self.domain.laplacian(
            mesh,
            &gamma,
            &self.state.pressure,
            self.params.non_orthogonal_correction,
        )?;
        for c in 0..n {
            let psi = 1.0 / (self.state.gas_constant[c] * self.state.temperature[c]);
            p_eqn.diag[c] -= self.state.porosity[c] * psi * volumes[c] / dt;
            p_eqn.source[c] += divergence[c]
                - self.state.gas_mass_per_volume_old[c] * volumes[c] / dt
                - mass_source[c] * volumes[c];
        }
        let solver = if final_solve {
            self.params.p_final_solver
        } else {
            self.params.p_solver
        };
        let performance = self.domain.solve_scalar(
            &p_eqn,
            mesh,
            &mut self.state.pressure,
            &solver,
            &mut self.work.p_workspace,
            None,
        )?;
        self.domain.agree(self.state.pressure.check_finite())?;
        let pressure_flux = p_eqn.flux(mesh, &self.state.pressure);
        for f in 0..mesh.n_faces() {
            self.state.flux[f] = phi_hby_a[f] - pressure_flux[f];
        }
        // Continuity (Eq. 16) for the density: gas mass is conserved to round-off.
        let net = fvc::surface_sum(mesh, &self.state.flux);
        let density = (0..n).try_for_each(|c| {
            let gas_mass =
                self.state.gas_mass_per_volume_old[c] + dt * (mass_source[c] - net[c] / volumes[c]);
            let rho = gas_mass / self.state.porosity[c];
            if !(rho.is_finite() && rho > 0.0) {
                return Err(CoreError::NonFinite {
                    quantity: "gas density from continuity (must stay > 0)".into(),
                    value: rho,
                    location: Location::Cell(c),
                }
                .into());
            }
            self.state.density[c] = rho;
            Ok(())
        });
        self.domain.agree(density)?;
        self.work.form_gas_mass_per_volume(&self.state);
        self.domain
            .refresh(mesh, &mut self.state.pressure, Some(&self.state.flux))?;
        self.state.pressure_gradient =
            fvc::grad(mesh, &self.state.pressure, self.params.pressure_gradient);
        for c in 0..n {
            self.state.velocity.values[c] = hby_a.values[c]
                - self.state.pressure_gradient[c] * (r_au[c] * self.state.porosity[c]);
        }
        self.domain
            .refresh(mesh, &mut self.state.velocity, Some(&self.state.flux))?;
        self.domain.agree(self.state.velocity.check_finite())?;
        Ok(performance[0].initial_residual)
    }

    /// Transient Rhie–Chow term (OpenFOAM `ddtCorr` for a compressible gas):
    /// `φ* += c_f (ε ρ/A)_f (φ⁰_f − (ε⁰ ρ⁰ u⁰)_f·S_f)/Δt` on internal and cyclic faces, with
    /// `c_f = 1 − min(|φ⁰_f − (ε⁰ρ⁰u⁰)_f·S_f| / |φ⁰_f|, 1)`.
    /// Processor faces are coupled faces (collective).
    fn add_ddt_flux_correction(&self, phi: &mut [Real], r_au: &[Real], dt: Real) -> CfdResult<()> {
        let mesh = &*self.mesh;
        let n = mesh.n_cells();
        let mut old_momentum = self.state.velocity.clone_without_history();
        for c in 0..n {
            old_momentum.values[c] =
                self.state.velocity.old[c] * self.state.gas_mass_per_volume_old[c];
        }
        self.domain
            .refresh(mesh, &mut old_momentum, Some(&self.state.flux_old))?;
        let old_flux = fvc::flux(mesh, &old_momentum);
        let coefficient_cells: Vec<Real> = (0..n)
            .map(|c| self.work.gas_mass_per_volume[c] * r_au[c])
            .collect();
        let coefficient_faces = self.interpolate_cells(&coefficient_cells)?;
        let mut coupled = vec![false; mesh.n_faces()];
        coupled[..mesh.n_internal_faces()].fill(true);
        for (p, patch) in mesh.patches().iter().enumerate() {
            if mesh.cyclic(p).is_some() || self.domain.is_processor(p) {
                coupled[patch.faces()].fill(true);
            }
        }
        for f in 0..mesh.n_faces() {
            if !coupled[f] {
                continue;
            }
            let difference = self.state.flux_old[f] - old_flux[f];
            let c = 1.0 - (difference.abs() / (self.state.flux_old[f].abs() + 1e-300)).min(1.0);
            phi[f] += c * coefficient_faces[f] * difference / dt;
        }
        Ok(())
    }
}
