//! The time loop and the PIMPLE loop (paper Eqs 16–21 in turn), as rhoPimpleFoam.C: per time
//! step, outer correctors of momentum (`UEqn.H`), pressure correctors (`pEqn.H`), species
//! (`YEqn.H`), energy (`EEqn.H`) and thermo, then turbulence on the last outer corrector; the
//! balances after. Sub-steps under Courant control.

use super::balances::StepBalanceTerms;
use super::domain::GasDomain;
use super::domain::not_decomposed;
use super::ledger::ConservationReport;
use super::params::TimeStepControl;
use super::resistance::PorousResistance;
use super::solver::{PorousReactingSolver, check_decomposable, invalid_at};
use crate::boundary::BoundaryCondition;
use crate::error::{CfdError, CfdResult};
use crate::fluid::{Exchange, FluidSolver, GasView, MassFractions, SolveReport};
use crate::mesh::{Mesh, PatchKind};
use xdem_core::{CoreError, Location, Real, validate};

/// Largest growth factor of one sub-step over the previous one under Courant control.
pub(super) const MAX_STEP_GROWTH: Real = 1.2;

impl<R: PorousResistance, D: GasDomain> PorousReactingSolver<R, D> {
    /// ε_f at the start and at the end of an advance of `dt`: the end value from the exchange
    /// (or the fixed zone); the start value from ε − Δt ∂ε/∂t if the rate is given, else the
    /// value of the previous step, else (rate dropped) the end value.
    fn porosity_for_step(
        &self,
        dt: Real,
        exchange: &Exchange,
    ) -> CfdResult<(Vec<Real>, Vec<Real>)> {
        let now = if exchange.gas_volume_fraction.is_empty() {
            self.state.base_porosity.clone()
        } else {
            exchange.gas_volume_fraction.clone()
        };
        let old = if !self.params.porosity_rate {
            now.clone()
        } else if !exchange.gas_volume_fraction_rate.is_empty() {
            let old: Vec<Real> = now
                .iter()
                .zip(&exchange.gas_volume_fraction_rate)
                .map(|(e, r)| e - dt * r)
                .collect();
            for (c, &e) in old.iter().enumerate() {
                if !(e > 0.0 && e <= 1.0 + 1e-12) {
                    return Err(invalid_at(
                        "gas volume fraction at the old time level (ε − Δt ∂ε/∂t)",
                        e,
                        Location::Cell(c),
                        "a value in (0, 1]",
                    ));
                }
            }
            old
        } else {
            self.state.porosity_previous.clone()
        };
        Ok((now, old))
    }

    /// One time step of `dt` from porosity `porosity_old` to `porosity_now`.
    fn step(
        &mut self,
        dt: Real,
        exchange: &Exchange,
        porosity_old: Vec<Real>,
        porosity_now: Vec<Real>,
    ) -> CfdResult<SolveReport> {
        let n = self.mesh.n_cells();
        self.state.velocity.store_old_time();
        self.state.pressure.store_old_time();
        self.state.enthalpy.store_old_time();
        for y in &mut self.state.mass_fractions {
            y.store_old_time();
        }
        self.state.flux_old.clone_from(&self.state.flux);
        self.turbulence.store_old_time();
        if let Some(bed) = &self.state.bed {
            self.state.bed_temperature_old.clone_from(&bed.temperature);
        }
        self.state.gas_mass_per_volume_old = (0..n)
            .map(|c| porosity_old[c] * self.state.density[c])
            .collect();
        let mut ledger = StepBalanceTerms {
            species_outflow: vec![0.0; self.mixture.len()],
            species_sources: vec![0.0; self.mixture.len()],
            species_bounding: vec![0.0; self.mixture.len()],
            ..StepBalanceTerms::default()
        };
        self.state.porosity = porosity_now;
        self.work.form_gas_mass_per_volume(&self.state);
        let mass_source: Vec<Real> = (0..n)
            .map(|c| exchange.species_mass_source.iter().map(|s| s[c]).sum())
            .collect();

        let mut report = SolveReport::default();
        let n_outer = self.params.n_outer_correctors;
        for outer in 0..n_outer {
            let final_outer = outer + 1 == n_outer;
            let mut residuals = Vec::new();
            self.update_mass_flow_inlets()?;
            self.domain
                .refresh(&self.mesh, &mut self.state.velocity, Some(&self.state.flux))?;
            let u_eqn = self.momentum_equation(dt, exchange, final_outer, &mut residuals)?;
            for corrector in 0..self.params.n_correctors {
                let final_solve = final_outer && corrector + 1 == self.params.n_correctors;
                let residual = self.correct_pressure(&u_eqn, dt, &mass_source, final_solve)?;
                if corrector == 0 {
                    residuals.push(("p".into(), residual));
                }
            }
            self.solve_species(dt, exchange, final_outer, &mut ledger, &mut residuals)?;
            self.solve_enthalpy(dt, exchange, final_outer, &mut ledger, &mut residuals)?;
            let thermo = self.update_thermo();
            self.domain.agree(thermo)?;
            if final_outer {
                self.solve_turbulence(dt, &mut residuals)?;
            }
            if self.state.bed.as_ref().is_some_and(|bed| bed.conducts()) {
                self.solve_bed_conduction(dt)?;
            } else if let Some(bed) = &mut self.state.bed {
                for c in 0..n {
                    bed.temperature[c] = bed.updated_temperature(
                        c,
                        self.state.bed_temperature_old[c],
                        self.state.temperature[c],
                        dt,
                    );
                }
            }
            let worst = residuals.iter().map(|(_, r)| *r).fold(0.0, Real::max);
            if !worst.is_finite() {
                return Err(CfdError::Diverged {
                    field: "gas".into(),
                    iteration: outer,
                    residual: worst,
                });
            }
            report.outer_iterations = outer + 1;
            report.residuals = residuals;
            if worst < self.params.outer_tolerance {
                report.converged = true;
                break;
            }
        }
        self.state.time += dt;
        self.state.steps += 1;
        self.state
            .porosity_previous
            .clone_from(&self.state.porosity);
        let step_report = self.balances(dt, &ledger, exchange)?;
        self.report.chain(&step_report);
        report.time = self.state.time;
        report.continuity_error = self.continuity_error()?;
        report.max_courant = self.max_courant(dt)?;
        Ok(report)
    }

    /// Largest cell Courant number `0.5 Σ_f |φ_f| Δt / (ε ρ V)` (over all ranks).
    fn max_courant(&self, dt: Real) -> CfdResult<Real> {
        let mesh = &*self.mesh;
        let mut outflow = vec![0.0; mesh.n_cells()];
        for f in 0..mesh.n_faces() {
            outflow[mesh.owner()[f]] += self.state.flux[f].abs();
            if f < mesh.n_internal_faces() {
                outflow[mesh.neighbour()[f]] += self.state.flux[f].abs();
            }
        }
        let courant = (0..mesh.n_cells())
            .map(|c| {
                0.5 * outflow[c] * dt / (self.work.gas_mass_per_volume[c] * mesh.cell_volumes()[c])
            })
            .fold(0.0, Real::max);
        self.domain.max(courant)
    }

    /// Courant number `0.5 u Σ_f |S_f| Δt / V` if the fastest speed of the current velocity
    /// field (cells and boundary faces, of all ranks) were everywhere.
    fn speed_courant(&self, dt: Real) -> CfdResult<Real> {
        let mesh = &*self.mesh;
        let boundary_speed = self
            .state
            .velocity
            .boundary
            .iter()
            .flat_map(|b| b.values.iter())
            .map(|u| u.norm())
            .fold(0.0, Real::max);
        let speed = self
            .state
            .velocity
            .values
            .iter()
            .map(|u| u.norm())
            .fold(boundary_speed, Real::max);
        let speed = self.domain.max(speed)?;
        let mut area = vec![0.0; mesh.n_cells()];
        for f in 0..mesh.n_faces() {
            area[mesh.owner()[f]] += mesh.face_area_magnitudes()[f];
            if f < mesh.n_internal_faces() {
                area[mesh.neighbour()[f]] += mesh.face_area_magnitudes()[f];
            }
        }
        let courant = (0..mesh.n_cells())
            .map(|c| 0.5 * speed * area[c] * dt / mesh.cell_volumes()[c])
            .fold(0.0, Real::max);
        self.domain.max(courant)
    }

    /// The static bed's solid temperature after a step of `dt` (s) with conduction: the
    /// implicit solve of `C_s (T_s − T_s⁰)/Δt − ∇·(λ_s ∇T_s) = h_eff (T_f − T_s⁰)`, adiabatic
    /// at every boundary patch (see [`super::bed::StaticBedHeat`]); coupled across processor
    /// patches when decomposed.
    fn solve_bed_conduction(&mut self, dt: Real) -> CfdResult<()> {
        let Some(bed) = &self.state.bed else {
            return Ok(());
        };
        let mesh = &*self.mesh;
        let conditions: Vec<(&str, BoundaryCondition<Real>)> = mesh
            .patches()
            .iter()
            .enumerate()
            .filter(|(i, p)| {
                matches!(p.kind, PatchKind::Patch | PatchKind::Wall)
                    && !self.domain.is_processor(*i)
            })
            .map(|(_, p)| (p.name.as_str(), BoundaryCondition::ZeroGradient))
            .collect();
        let mut field = self
            .domain
            .field("bed temperature", mesh, 0.0, conditions)?;
        field.values.clone_from(&bed.temperature);
        self.domain.refresh(mesh, &mut field, None)?;
        let gamma = self.interpolate_cells(&bed.conductivity)?;
        let mut equation =
            self.domain
                .laplacian(mesh, &gamma, &field, self.params.non_orthogonal_correction)?;
        let volumes = mesh.cell_volumes();
        for c in 0..mesh.n_cells() {
            let capacity_rate = bed.heat_capacity[c] / dt;
            let old = self.state.bed_temperature_old[c];
            let exchange = bed.effective_coefficient(c, dt) * (self.state.temperature[c] - old);
            equation.diag[c] -= capacity_rate * volumes[c];
            equation.source[c] -= (capacity_rate * old + exchange) * volumes[c];
        }
        self.domain.solve_scalar(
            &equation,
            mesh,
            &mut field,
            &self.params.scalar_solver,
            &mut self.work.scalar_workspace,
            None,
        )?;
        self.domain.agree(field.check_finite())?;
        if let Some(bed) = &mut self.state.bed {
            bed.temperature = field.values;
        }
        Ok(())
    }

    /// Length of the next sub-step of an advance with `remaining` (s) left: all of it under
    /// [`TimeStepControl::Fixed`] (unless `recovering` from a failed sub-step), else equal
    /// sub-steps that keep the Courant limit and grow at most [`MAX_STEP_GROWTH`]× over the
    /// last sub-step.
    fn next_sub_step(&self, remaining: Real, recovering: bool) -> CfdResult<Real> {
        let mut limit = match self.params.time_step {
            TimeStepControl::Fixed => remaining,
            TimeStepControl::Courant { max_courant } => {
                // Courant number of the current flow, and at most 20 % growth over the last
                // sub-step (the flow may speed up within a step, as OpenFOAM's adjustTimeStep
                // also assumes); equal sub-steps fill the rest.
                let at_remaining = match self.state.last_step {
                    Some(_) => self.max_courant(remaining)?,
                    // First step: the flow may still be at rest inside; assume the fastest
                    // speed on any face or cell everywhere.
                    None => self
                        .max_courant(remaining)?
                        .max(self.speed_courant(remaining)?),
                };
                if at_remaining > max_courant {
                    remaining * max_courant / at_remaining
                } else {
                    remaining
                }
            }
        };
        // The growth bound: always under Courant control, after a failed sub-step under both.
        let courant = matches!(self.params.time_step, TimeStepControl::Courant { .. });
        if (courant || recovering)
            && let Some(last) = self.state.last_step
        {
            limit = limit.min(MAX_STEP_GROWTH * last);
        }
        if limit >= remaining {
            return Ok(remaining);
        }
        let sub_steps = (remaining / limit * (1.0 - 1e-12)).ceil().max(1.0);
        Ok(remaining / sub_steps)
    }

    /// On more than one rank: the controls and the attachments use only what runs decomposed
    /// (see [`PorousReactingSolver::decomposed`]), else [`CfdError::NotDecomposed`] naming the
    /// first feature that does not. The exchange is per own cell and runs decomposed.
    fn check_decomposed_advance(&self) -> CfdResult<()> {
        let Some(local) = self.domain.decomposed() else {
            return Ok(());
        };
        let ranks = local.ranks();
        check_decomposable(&self.domain, &self.params)?;
        if self.custom_turbulence {
            return Err(not_decomposed("a user's turbulence model", ranks));
        }
        Ok(())
    }

    /// Checks the exchange against the mesh and the mixture, naming the field and the cell.
    fn validate_exchange(&self, exchange: &Exchange) -> CfdResult<()> {
        let n = self.mesh.n_cells();
        exchange.validate(n)?;
        let ns = self.mixture.len();
        if !exchange.species_mass_source.is_empty() && exchange.species_mass_source.len() != ns {
            return Err(CoreError::LengthMismatch {
                name: "species_mass_source (one vector per species)".into(),
                expected: ns,
                actual: exchange.species_mass_source.len(),
            }
            .into());
        }
        for (c, &q) in exchange.heat_source.iter().enumerate() {
            validate::finite_at("heat_source", q, Location::Cell(c))?;
        }
        for (i, source) in exchange.species_mass_source.iter().enumerate() {
            for (c, &s) in source.iter().enumerate() {
                validate::finite_at(
                    &format!("species_mass_source of {}", self.species_names[i]),
                    s,
                    Location::Cell(c),
                )?;
            }
        }
        for (c, &r) in exchange.gas_volume_fraction_rate.iter().enumerate() {
            validate::finite_at("gas_volume_fraction_rate", r, Location::Cell(c))?;
        }
        Ok(())
    }
}

impl<R: PorousResistance, D: GasDomain> FluidSolver for PorousReactingSolver<R, D> {
    fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// Advances by `dt` (s): one step, or with [`TimeStepControl::Courant`] as many equal
    /// sub-steps as the Courant limit requires. Honours every [`Exchange`] field.
    fn advance(&mut self, dt: Real, exchange: &Exchange) -> Result<SolveReport, CfdError> {
        validate::positive("dt", dt)?;
        let checked = self
            .validate_exchange(exchange)
            .and_then(|()| self.check_decomposed_advance());
        self.domain.agree(checked)?;
        self.report = ConservationReport::default();
        let porosity = self.porosity_for_step(dt, exchange);
        self.domain
            .agree(porosity.as_ref().map(|_| ()).map_err(Clone::clone))?;
        let (porosity_end, porosity_start) = porosity?;
        // The state the particles saw: the semi-implicit exchange is linearised about it over
        // all sub-steps.
        self.work.advance_heat_withheld.clear();
        self.work.step_heat_withheld.clear();
        if exchange.heat_implicit.is_empty() {
            self.work.exchange_temperature.clear();
        } else {
            self.work
                .exchange_temperature
                .clone_from(&self.state.temperature);
            self.work.advance_heat_withheld = vec![0.0; self.mesh.n_cells()];
        }
        self.work.exchange_mass_fractions.clear();
        if !exchange.species_implicit.is_empty() {
            for y in &self.state.mass_fractions {
                self.work.exchange_mass_fractions.push(y.values.clone());
            }
        }
        let mut remaining = dt;
        let mut report = SolveReport::default();
        let mut courant = 0.0 as Real;
        let mut rejected = 0;
        while remaining > 1e-12 * dt {
            let mut step = self.next_sub_step(remaining, rejected > 0)?;
            // The state to go back to if the sub-step fails (none when retries are off or the
            // turbulence model cannot take a snapshot).
            let saved = if self.params.sub_step_retries > 0 {
                self.turbulence
                    .snapshot()
                    .ok()
                    .map(|turbulence| (self.state.clone(), turbulence))
            } else {
                None
            };
            let mut attempts = 0;
            report = loop {
                attempts += 1;
                // ε varies linearly over the advance, so sub-steps chain without jumps.
                let fraction_done = (dt - remaining) / dt;
                let fraction_after = (dt - remaining + step) / dt;
                let at = |fraction: Real| -> Vec<Real> {
                    porosity_start
                        .iter()
                        .zip(&porosity_end)
                        .map(|(a, b)| a + fraction * (b - a))
                        .collect()
                };
                let last = remaining - step <= 1e-12 * dt;
                let old = at(fraction_done);
                let new = if last {
                    porosity_end.clone()
                } else {
                    at(fraction_after)
                };
                let error = match self.step(step, exchange, old, new) {
                    Ok(report) => break report,
                    Err(error) => error,
                };
                let Some((state, turbulence)) = saved
                    .as_ref()
                    .filter(|_| attempts <= self.params.sub_step_retries)
                else {
                    return Err(if attempts > 1 {
                        CfdError::SubStepFailed {
                            time: self.state.time,
                            step,
                            attempts,
                            source: Box::new(error),
                        }
                    } else {
                        error
                    });
                };
                self.state.clone_from(state);
                self.turbulence
                    .restore_snapshot(&self.mesh, turbulence)
                    .map_err(|reason| {
                        CfdError::Core(CoreError::invalid(
                            "turbulence state restored after a failed sub-step",
                            step,
                            reason,
                        ))
                    })?;
                rejected += 1;
                step *= 0.5;
            };
            for (total, part) in self
                .work
                .advance_heat_withheld
                .iter_mut()
                .zip(&self.work.step_heat_withheld)
            {
                *total += part;
            }
            self.state.last_step = Some(step);
            courant = courant.max(report.max_courant);
            remaining -= step;
        }
        report.rejected_sub_steps = rejected;
        report.max_courant = courant;
        report
            .exchange_heat_withheld
            .clone_from(&self.work.advance_heat_withheld);
        Ok(report)
    }

    fn state(&self) -> GasView<'_> {
        let state = &self.state;
        GasView {
            velocity: &state.velocity.values,
            pressure: &state.pressure.values,
            pressure_gradient: &state.pressure_gradient,
            temperature: &state.temperature,
            density: &state.density,
            viscosity: &state.viscosity,
            species_names: &self.species_names,
            mass_fractions: MassFractions::Fields(&state.mass_fractions),
            gas_volume_fraction: Some(&state.porosity),
            heat_capacity: Some(&state.heat_capacity),
            thermal_conductivity: Some(&state.conductivity),
        }
    }
}
