//! The enthalpy equation (paper Eq. 18, formation enthalpy included) with pressure work, the
//! particles' heat (Eq. 22), a static bed's heat and the enthalpy of the species sources;
//! rhoPimpleFoam's `EEqn.H`.

use super::balances::StepBalanceTerms;
use super::conductivity::BedConductivity;
use super::domain::GasDomain;
use super::resistance::PorousResistance;
use super::solver::PorousReactingSolver;
use crate::error::CfdResult;
use crate::fluid::Exchange;
use crate::fvm;
use xdem_core::Real;

impl<R: PorousResistance, D: GasDomain> PorousReactingSolver<R, D> {
    /// Enthalpy (Eq. 18) with pressure work, particle heat and the enthalpy of the species
    /// sources; conduction by `ε λ_f/c_p` or by the packed bed's `n·Λ·n/c_p`
    /// (`params.bed_conductivity`).
    pub(super) fn solve_enthalpy(
        &mut self,
        dt: Real,
        exchange: &Exchange,
        final_outer: bool,
        ledger: &mut StepBalanceTerms,
        residuals: &mut Vec<(String, Real)>,
    ) -> CfdResult<()> {
        self.update_enthalpy_boundaries();
        let mesh = &*self.mesh;
        let n = mesh.n_cells();
        let volumes = mesh.cell_volumes();
        self.domain
            .refresh(mesh, &mut self.state.enthalpy, Some(&self.state.flux))?;
        let gas_mass = &self.work.gas_mass_per_volume;
        let packed_bed = match &self.params.bed_conductivity {
            BedConductivity::PackedBed(model) => Some(*model),
            BedConductivity::Molecular => None,
        };
        let gamma = if let (true, Some(model)) = (self.params.heat_conduction, &packed_bed) {
            self.packed_bed_diffusivities(model)?
        } else if self.params.heat_conduction {
            let prandtl_t = self.turbulence.prandtl_turbulent();
            let mu_t = self.turbulence.eddy_viscosity();
            let cells: Vec<Real> = (0..n)
                .map(|c| {
                    self.state.porosity[c]
                        * (self.state.conductivity[c] / self.state.heat_capacity[c]
                            + mu_t.map_or(0.0, |m| m[c]) / prandtl_t)
                })
                .collect();
            self.interpolate_cells(&cells)?
        } else {
            vec![0.0; mesh.n_faces()]
        };
        let species = self.mixture.species().to_vec();
        let mut heat = vec![0.0; n];
        let mut species_enthalpy = vec![0.0; n];
        let mut work = vec![0.0; n];
        for c in 0..n {
            if !exchange.heat_source.is_empty() {
                heat[c] = exchange.heat_source[c];
            }
            for (i, source) in exchange.species_mass_source.iter().enumerate() {
                let h = match &self.params.constant_properties {
                    Some(gas) => gas.enthalpy(self.state.temperature[c]),
                    None => species[i].enthalpy_mass(self.state.temperature[c]),
                };
                species_enthalpy[c] += self.realised_species_source(exchange, i, c, source) * h;
            }
            if self.params.pressure_work {
                let dp_dt = (self.state.pressure.values[c] - self.state.pressure.old[c]) / dt;
                work[c] = self.state.porosity[c]
                    * (dp_dt + self.state.velocity.values[c].dot(&self.state.pressure_gradient[c]));
            }
        }
        let total: Vec<Real> = (0..n)
            .map(|c| heat[c] + species_enthalpy[c] + work[c])
            .collect();
        let integrate = |values: &[Real]| dt * (0..n).map(|c| values[c] * volumes[c]).sum::<Real>();
        ledger.heat_source = integrate(&heat);
        ledger.species_enthalpy = integrate(&species_enthalpy);
        ledger.pressure_work = integrate(&work);
        let field = &self.state.enthalpy;
        let (convection, conduction) = self.domain.div_and_laplacian(
            mesh,
            &self.state.flux,
            &gamma,
            field,
            self.params.scalar_convection,
            self.params.non_orthogonal_correction,
            None,
        )?;
        let mut eqn = (fvm::ddt_conservative(
            mesh,
            gas_mass,
            &self.state.gas_mass_per_volume_old,
            field,
            dt,
        ) + &convection
            - &conduction)
            .equals_field(mesh, &total);
        // Static bed: q = h_eff (T_s⁰ − T_f), with T_f linearised about the current state,
        // T_f ≈ T* + (h − h*)/c_p, so the exchange is implicit in h.
        let bed_linearisation: Option<(Vec<Real>, Vec<Real>)> =
            self.state.bed.as_ref().map(|bed| {
                let implicit: Vec<Real> = (0..n)
                    .map(|c| bed.effective_coefficient(c, dt) / self.state.heat_capacity[c])
                    .collect();
                let explicit: Vec<Real> = (0..n)
                    .map(|c| {
                        bed.effective_coefficient(c, dt)
                            * (self.state.bed_temperature_old[c] - self.state.temperature[c])
                            + implicit[c] * self.state.enthalpy.values[c]
                    })
                    .collect();
                (implicit, explicit)
            });
        if let Some((implicit, explicit)) = &bed_linearisation {
            eqn = (eqn + fvm::sp(mesh, implicit, field)).equals_field(mesh, explicit);
        }
        // Particles, semi-implicit: −G (T − T⁰) with T ≈ T* + (h − h*)/c_p, the h part implicit.
        let particle_linearisation: Option<(Vec<Real>, Vec<Real>)> =
            (!exchange.heat_implicit.is_empty()).then(|| {
                let implicit: Vec<Real> = (0..n)
                    .map(|c| exchange.heat_implicit[c] / self.state.heat_capacity[c])
                    .collect();
                let explicit: Vec<Real> = (0..n)
                    .map(|c| {
                        implicit[c] * self.state.enthalpy.values[c]
                            - exchange.heat_implicit[c]
                                * (self.state.temperature[c] - self.work.exchange_temperature[c])
                    })
                    .collect();
                (implicit, explicit)
            });
        if let Some((implicit, explicit)) = &particle_linearisation {
            eqn = (eqn + fvm::sp(mesh, implicit, field)).equals_field(mesh, explicit);
        }
        if !final_outer {
            eqn.relax(mesh, field, self.params.relaxation_scalars);
        }
        let performance = self.domain.solve_scalar(
            &eqn,
            mesh,
            &mut self.state.enthalpy,
            &self.params.scalar_solver,
            &mut self.work.scalar_workspace,
            Some(&self.state.flux),
        )?;
        residuals.push(("h".into(), performance[0].initial_residual));
        self.domain.agree(self.state.enthalpy.check_finite())?;
        if let Some((implicit, explicit)) = &bed_linearisation {
            let bed_heat: Vec<Real> = (0..n)
                .map(|c| explicit[c] - implicit[c] * self.state.enthalpy.values[c])
                .collect();
            ledger.heat_source += integrate(&bed_heat);
        }
        if let Some((implicit, explicit)) = &particle_linearisation {
            // −G (T − T⁰) at the new h.
            let particle_heat: Vec<Real> = (0..n)
                .map(|c| explicit[c] - implicit[c] * self.state.enthalpy.values[c])
                .collect();
            ledger.heat_source += integrate(&particle_heat);
            self.work.step_heat_withheld = particle_heat.iter().map(|q| -q * dt).collect();
        }
        let convective = self.boundary_flux_sum(&convection, &self.state.enthalpy);
        let conductive = -self.boundary_flux_sum(&conduction, &self.state.enthalpy);
        ledger.enthalpy_outflow = dt * (convective + conductive);
        Ok(())
    }
}
