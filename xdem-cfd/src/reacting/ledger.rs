//! The conservation report of one time step: what was in the domain, what left through the
//! patches, what the sources added, and what is in the domain afterwards.

use xdem_core::Real;
use xdem_core::species::Element;

/// The balance of one conserved quantity over a time step (all in kg, or J for energy).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Balance {
    /// Content of the domain at the start of the step.
    pub before: Real,
    /// Content at the end of the step.
    pub after: Real,
    /// Net amount that left through the boundary patches during the step (negative: entered).
    pub outflow: Real,
    /// Amount added by volumetric sources during the step.
    pub sources: Real,
}

impl Balance {
    /// `after − before + outflow − sources`: zero for exact conservation.
    pub fn imbalance(&self) -> Real {
        self.after - self.before + self.outflow - self.sources
    }

    /// [`Balance::imbalance`] relative to the largest term of the balance.
    pub fn relative_imbalance(&self) -> Real {
        let scale = self
            .before
            .abs()
            .max(self.after.abs())
            .max(self.outflow.abs())
            .max(self.sources.abs())
            .max(Real::MIN_POSITIVE);
        self.imbalance().abs() / scale
    }

    /// Adds `other` term by term (several sub-steps or several species).
    pub fn accumulate(&mut self, other: &Balance, factor: Real) {
        self.before += factor * other.before;
        self.after += factor * other.after;
        self.outflow += factor * other.outflow;
        self.sources += factor * other.sources;
    }
}

/// The balance of gas energy over a step, in the form the enthalpy equation (Eq. 18)
/// conserves: `Σ ε ρ h V` changes by the enthalpy leaving through patches, the particle heat,
/// the enthalpy the species sources bring, and the pressure work `ε ∂p/∂t + ε u·∇p`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EnergyBalance {
    /// Enthalpy content (J) before/after, outflow through patches (convection + conduction)
    /// and all sources together (J).
    pub enthalpy: Balance,
    /// Heat from the particles (and from an attached static bed), Σ q V Δt (J).
    pub heat_source: Real,
    /// Enthalpy carried by the species mass sources, Σ ṁ_i h_i(T) V Δt (J).
    pub species_enthalpy: Real,
    /// Pressure work, Σ ε (p − p⁰) V + Σ ε u·∇p V Δt (J).
    pub pressure_work: Real,
}

/// What one step did to mass, elements and energy.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ConservationReport {
    /// Step length (s); for a report accumulated over sub-steps, their sum.
    pub dt: Real,
    /// Total gas mass (kg).
    pub mass: Balance,
    /// Mass of each species (kg), in mixture order.
    pub species: Vec<Balance>,
    /// Mass of each element present in the mixture (kg).
    pub elements: Vec<(Element, Balance)>,
    /// Energy.
    pub energy: EnergyBalance,
    /// Mass moved between species by bounding the mass fractions at zero after their
    /// solution, and by scaling them back onto the unit sum in a cell where the solved ones
    /// exceed it (kg per species, mixture order; summing to zero over the species, so the total
    /// mass is untouched). The species and element balances above do not count it among their
    /// sources: their imbalance shows it. It is of the order of the linear solver's tolerance.
    pub species_bounding: Vec<Real>,
}

impl ConservationReport {
    /// The largest relative imbalance of mass, the elements and energy.
    pub fn worst_relative_imbalance(&self) -> Real {
        self.elements
            .iter()
            .map(|(_, b)| b.relative_imbalance())
            .fold(
                self.mass
                    .relative_imbalance()
                    .max(self.energy.enthalpy.relative_imbalance()),
                Real::max,
            )
    }

    /// Combines the report of a following sub-step into this one (contents: first `before`,
    /// last `after`; flows and sources add).
    pub fn chain(&mut self, next: &ConservationReport) {
        if self.dt == 0.0 {
            *self = next.clone();
            return;
        }
        let chain = |a: &mut Balance, b: &Balance| {
            a.after = b.after;
            a.outflow += b.outflow;
            a.sources += b.sources;
        };
        self.dt += next.dt;
        chain(&mut self.mass, &next.mass);
        for (a, b) in self.species.iter_mut().zip(&next.species) {
            chain(a, b);
        }
        for ((_, a), (_, b)) in self.elements.iter_mut().zip(&next.elements) {
            chain(a, b);
        }
        chain(&mut self.energy.enthalpy, &next.energy.enthalpy);
        self.energy.heat_source += next.energy.heat_source;
        self.energy.species_enthalpy += next.energy.species_enthalpy;
        self.energy.pressure_work += next.energy.pressure_work;
        if self.species_bounding.len() < next.species_bounding.len() {
            self.species_bounding
                .resize(next.species_bounding.len(), 0.0);
        }
        for (a, b) in self.species_bounding.iter_mut().zip(&next.species_bounding) {
            *a += b;
        }
    }
}
