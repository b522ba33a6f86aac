//! Species transport (paper Eq. 19): one equation per species but the last, which closes the
//! composition as 1 − Σ Y_i, each solved fraction bounded at zero; rhoPimpleFoam's `YEqn.H`.

use super::balances::StepBalanceTerms;
use super::domain::GasDomain;
use super::resistance::PorousResistance;
use super::solver::PorousReactingSolver;
use crate::error::CfdResult;
use crate::fluid::Exchange;
use crate::fvc;
use crate::fvm;
use xdem_core::Real;

impl<R: PorousResistance, D: GasDomain> PorousReactingSolver<R, D> {
    /// Species transport (Eq. 19) for all but the last species; the last takes 1 − Σ Y_i.
    pub(super) fn solve_species(
        &mut self,
        dt: Real,
        exchange: &Exchange,
        final_outer: bool,
        ledger: &mut StepBalanceTerms,
        residuals: &mut Vec<(String, Real)>,
    ) -> CfdResult<()> {
        let mesh = &*self.mesh;
        let n = mesh.n_cells();
        let ns = self.mixture.len();
        let volumes = mesh.cell_volumes();
        for i in 0..ns {
            ledger.species_sources[i] = exchange.species_mass_source.get(i).map_or(0.0, |s| {
                dt * (0..n).map(|c| s[c] * volumes[c]).sum::<Real>()
            });
        }
        if ns == 1 {
            let outflow = dt * self.boundary_sum(&self.state.flux);
            ledger.species_outflow[0] = outflow;
            return Ok(());
        }
        let gas_mass = &self.work.gas_mass_per_volume;
        let decomposed = self.domain.decomposed().is_some();
        let mut diffusive_outflow_of_solved = 0.0;
        for i in 0..ns - 1 {
            let gamma = if self.params.species_diffusion {
                let schmidt_t = self.turbulence.schmidt_turbulent();
                let mu_t = self.turbulence.eddy_viscosity();
                let cells: Vec<Real> = (0..n)
                    .map(|c| {
                        gas_mass[c] * self.state.diffusivities[i][c]
                            + self.state.porosity[c] * mu_t.map_or(0.0, |m| m[c]) / schmidt_t
                    })
                    .collect();
                self.interpolate_cells(&cells)?
            } else {
                vec![0.0; mesh.n_faces()]
            };
            let field = &self.state.mass_fractions[i];
            let (convection, diffusion) = self.domain.div_and_laplacian(
                mesh,
                &self.state.flux,
                &gamma,
                field,
                self.params.scalar_convection,
                self.params.non_orthogonal_correction,
                None,
            )?;
            let mut eqn = fvm::ddt_conservative(
                mesh,
                gas_mass,
                &self.state.gas_mass_per_volume_old,
                field,
                dt,
            ) + &convection
                - &diffusion;
            if let Some(source) = exchange.species_mass_source.get(i) {
                eqn = eqn.equals_field(mesh, source);
            }
            // Particles, semi-implicit: −G (Y_i − Y_i⁰).
            if !exchange.species_implicit.is_empty() {
                let start = &self.work.exchange_mass_fractions[i];
                let explicit: Vec<Real> = (0..n)
                    .map(|c| exchange.species_implicit[c] * start[c])
                    .collect();
                eqn = (eqn + fvm::sp(mesh, &exchange.species_implicit, field))
                    .equals_field(mesh, &explicit);
            }
            if !final_outer {
                eqn.relax(mesh, field, self.params.relaxation_scalars);
            }
            let performance = self.domain.solve_scalar(
                &eqn,
                mesh,
                &mut self.state.mass_fractions[i],
                &self.params.scalar_solver,
                &mut self.work.scalar_workspace,
                Some(&self.state.flux),
            )?;
            residuals.push((
                performance[0].field.clone(),
                performance[0].initial_residual,
            ));
            self.domain
                .agree(self.state.mass_fractions[i].check_finite())?;
            let bounded =
                bound_at_zero(&mut self.state.mass_fractions[i].values, gas_mass, volumes);
            // Decomposed, every rank refreshes (the halo exchange is collective).
            if bounded != 0.0 || decomposed {
                self.domain.refresh(
                    mesh,
                    &mut self.state.mass_fractions[i],
                    Some(&self.state.flux),
                )?;
            }
            ledger.species_bounding[i] = bounded;
            let field = &self.state.mass_fractions[i];
            let convective = self.boundary_flux_sum(&convection, field);
            let diffusive = -self.boundary_flux_sum(&diffusion, field);
            diffusive_outflow_of_solved += diffusive;
            ledger.species_outflow[i] = dt * (convective + diffusive);
        }
        // The carrier species closes the composition; its diffusive flux is minus the sum of
        // the others' (it absorbs the mixture-averaged model's inconsistency).
        let last = ns - 1;
        let mut overshoot = false;
        for c in 0..n {
            let others: Real = (0..last)
                .map(|i| self.state.mass_fractions[i].values[c])
                .sum();
            let unbounded = 1.0 - others;
            if unbounded < 0.0 {
                overshoot = true;
                // The solved species overshoot the unit sum: scaled onto it, no carrier left.
                for i in 0..last {
                    let y = &mut self.state.mass_fractions[i].values[c];
                    let scaled = *y / others;
                    ledger.species_bounding[i] += gas_mass[c] * (scaled - *y) * volumes[c];
                    *y = scaled;
                }
                self.state.mass_fractions[last].values[c] = 0.0;
            } else {
                self.state.mass_fractions[last].values[c] = unbounded;
            }
        }
        if overshoot || decomposed {
            for i in 0..last {
                self.domain.refresh(
                    mesh,
                    &mut self.state.mass_fractions[i],
                    Some(&self.state.flux),
                )?;
            }
        }
        // What the others gained by their bounding, the carrier (1 − Σ) lost.
        let others_bounding: Real = ledger.species_bounding[..last].iter().sum();
        ledger.species_bounding[last] = -others_bounding;
        self.domain.refresh(
            mesh,
            &mut self.state.mass_fractions[last],
            Some(&self.state.flux),
        )?;
        let face_values = fvc::interpolate(mesh, &self.state.mass_fractions[last]);
        let convective: Vec<Real> = (0..mesh.n_faces())
            .map(|f| self.state.flux[f] * face_values[f])
            .collect();
        ledger.species_outflow[last] =
            dt * (self.boundary_sum(&convective) - diffusive_outflow_of_solved);
        if !exchange.species_implicit.is_empty() {
            for (i, source) in exchange.species_mass_source.iter().enumerate() {
                ledger.species_sources[i] = dt
                    * (0..n)
                        .map(|c| self.realised_species_source(exchange, i, c, source) * volumes[c])
                        .sum::<Real>();
            }
        }
        Ok(())
    }

    /// The source of species `i` the gas took in cell `c` (kg/(m³·s)): `ṁ − G (Y − Y⁰)` with
    /// the semi-implicit exchange, else `ṁ` (`source`: the exchange's `ṁ` of that species).
    pub(super) fn realised_species_source(
        &self,
        exchange: &Exchange,
        i: usize,
        c: usize,
        source: &[Real],
    ) -> Real {
        match exchange.species_implicit.get(c) {
            Some(g) => {
                source[c]
                    - g * (self.state.mass_fractions[i].values[c]
                        - self.work.exchange_mass_fractions[i][c])
            }
            None => source[c],
        }
    }
}

/// Bounds the mass fractions `values` at zero (as OpenFOAM's `Yi.max(0)`): the linear solver's
/// tolerance and the convection scheme's deferred correction leave values of that order below
/// zero where a species is absent, which the particles would be handed. Returns the mass added,
/// Σ ε ρ (0 − Y) V over the cells below zero (kg; `gas_mass` ε ρ per cell, `volumes` m³).
pub(super) fn bound_at_zero(values: &mut [Real], gas_mass: &[Real], volumes: &[Real]) -> Real {
    let mut added = 0.0;
    for ((y, gas_mass), volume) in values.iter_mut().zip(gas_mass).zip(volumes) {
        if *y < 0.0 {
            added -= gas_mass * *y * volume;
            *y = 0.0;
        }
    }
    added
}
