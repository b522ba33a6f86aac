//! The balances of a step (gas mass of Eq. 16, species and elements of Eq. 19, enthalpy of
//! Eq. 18), formed after the solves from the state before and after and the boundary and source
//! terms the equations recorded; and the continuity error of the equation of state.

use super::domain::GasDomain;
use super::ledger::{Balance, ConservationReport, EnergyBalance};
use super::resistance::PorousResistance;
use super::solver::PorousReactingSolver;
use crate::error::CfdResult;
use crate::field::VolScalarField;
use crate::fluid::Exchange;
use crate::matrix::FvMatrix;
use crate::mesh::PatchKind;
use xdem_core::Real;
use xdem_core::species::Element;

/// Per-step data the balances need, filled by the equations as they are solved.
#[derive(Debug, Default)]
pub(super) struct StepBalanceTerms {
    pub(super) species_outflow: Vec<Real>,
    pub(super) species_sources: Vec<Real>,
    /// Mass the bounding at zero moved into each species (kg; see `species_bounding`).
    pub(super) species_bounding: Vec<Real>,
    pub(super) enthalpy_outflow: Real,
    pub(super) heat_source: Real,
    pub(super) species_enthalpy: Real,
    pub(super) pressure_work: Real,
}

impl<R: PorousResistance, D: GasDomain> PorousReactingSolver<R, D> {
    /// Outflow through the non-coupled patches of the flux of an operator (per face), summed
    /// (this rank's part when decomposed).
    pub(super) fn boundary_sum(&self, face_values: &[Real]) -> Real {
        let mesh = &*self.mesh;
        let mut total = 0.0;
        for (p, patch) in mesh.patches().iter().enumerate() {
            if mesh.cyclic(p).is_some()
                || matches!(patch.kind, PatchKind::Empty)
                || self.domain.is_processor(p)
            {
                continue;
            }
            for f in patch.faces() {
                total += face_values[f];
            }
        }
        total
    }

    /// [`Self::boundary_sum`] of `matrix.flux(mesh, field)`, the same sum in the same order,
    /// from the boundary faces alone.
    pub(super) fn boundary_flux_sum(
        &self,
        matrix: &FvMatrix<Real>,
        field: &VolScalarField,
    ) -> Real {
        let mesh = &*self.mesh;
        let mut total = 0.0;
        for (p, patch) in mesh.patches().iter().enumerate() {
            if mesh.cyclic(p).is_some()
                || matches!(patch.kind, PatchKind::Empty)
                || self.domain.is_processor(p)
            {
                continue;
            }
            for i in 0..patch.size {
                total += matrix.boundary_face_flux(mesh, field, p, i);
            }
        }
        total
    }

    /// The balances of the step just taken.
    pub(super) fn balances(
        &self,
        dt: Real,
        ledger: &StepBalanceTerms,
        exchange: &Exchange,
    ) -> CfdResult<ConservationReport> {
        let mesh = &*self.mesh;
        let n = mesh.n_cells();
        let volumes = mesh.cell_volumes();
        let gas_mass = &self.work.gas_mass_per_volume;
        let sum = |f: &dyn Fn(usize) -> Real| (0..n).map(|c| f(c) * volumes[c]).sum::<Real>();
        let mass_sources: Real = exchange
            .species_mass_source
            .iter()
            .map(|s| dt * sum(&|c| s[c]))
            .sum();
        let mass = Balance {
            before: sum(&|c| self.state.gas_mass_per_volume_old[c]),
            after: sum(&|c| gas_mass[c]),
            outflow: dt * self.boundary_sum(&self.state.flux),
            sources: mass_sources,
        };
        let species: Vec<Balance> = (0..self.mixture.len())
            .map(|i| {
                let y = &self.state.mass_fractions[i];
                Balance {
                    before: sum(&|c| self.state.gas_mass_per_volume_old[c] * y.old[c]),
                    after: sum(&|c| gas_mass[c] * y.values[c]),
                    outflow: ledger.species_outflow[i],
                    sources: ledger.species_sources[i],
                }
            })
            .collect();
        let mut elements = Vec::new();
        for element in Element::ALL {
            let fractions: Vec<Real> = self
                .mixture
                .species()
                .iter()
                .map(|s| s.element_mass_fraction(element))
                .collect();
            if fractions.iter().all(|&a| a == 0.0) {
                continue;
            }
            let mut balance = Balance::default();
            for (b, a) in species.iter().zip(&fractions) {
                balance.accumulate(b, *a);
            }
            elements.push((element, balance));
        }
        let energy = EnergyBalance {
            enthalpy: Balance {
                before: sum(&|c| {
                    self.state.gas_mass_per_volume_old[c] * self.state.enthalpy.old[c]
                }),
                after: sum(&|c| gas_mass[c] * self.state.enthalpy.values[c]),
                outflow: ledger.enthalpy_outflow,
                sources: ledger.heat_source + ledger.species_enthalpy + ledger.pressure_work,
            },
            heat_source: ledger.heat_source,
            species_enthalpy: ledger.species_enthalpy,
            pressure_work: ledger.pressure_work,
        };
        let report = ConservationReport {
            dt,
            mass,
            species,
            elements,
            energy,
            species_bounding: ledger.species_bounding.clone(),
        };
        if self.domain.decomposed().is_none() {
            return Ok(report);
        }
        self.global_report(report)
    }

    /// The domain's report from this rank's: every balance term summed over the ranks in rank
    /// order (one message).
    fn global_report(&self, mut report: ConservationReport) -> CfdResult<ConservationReport> {
        fn terms(b: &mut Balance) -> [&mut Real; 4] {
            [&mut b.before, &mut b.after, &mut b.outflow, &mut b.sources]
        }
        let mut parts: Vec<&mut Real> = Vec::new();
        parts.extend(terms(&mut report.mass));
        for b in &mut report.species {
            parts.extend(terms(b));
        }
        for (_, b) in &mut report.elements {
            parts.extend(terms(b));
        }
        let energy = &mut report.energy;
        parts.extend(terms(&mut energy.enthalpy));
        parts.push(&mut energy.heat_source);
        parts.push(&mut energy.species_enthalpy);
        parts.push(&mut energy.pressure_work);
        parts.extend(report.species_bounding.iter_mut());
        let totals = self.domain.sums(parts.iter().map(|v| **v).collect())?;
        for (part, total) in parts.into_iter().zip(totals) {
            *part = total;
        }
        Ok(report)
    }

    /// Σ|ρ − p ψ| / Σ ρ: how far the continuity density is from the equation of state at the
    /// end of the step (rhoPimpleFoam's continuity error).
    pub(super) fn continuity_error(&self) -> CfdResult<Real> {
        let n = self.mesh.n_cells();
        let mut difference = 0.0;
        let mut total = 0.0;
        for c in 0..n {
            let eos = self.state.pressure.values[c]
                / (self.state.gas_constant[c] * self.state.temperature[c]);
            difference += (self.state.density[c] - eos).abs();
            total += self.state.density[c];
        }
        if self.domain.decomposed().is_none() {
            return Ok(difference / total);
        }
        let totals = self.domain.sums(vec![difference, total])?;
        Ok(totals[0] / totals[1])
    }
}
