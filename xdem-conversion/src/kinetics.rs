//! The reaction seam: stoichiometry, the local state a rate law sees, and the
//! [`ReactionKinetics`] trait that writes reaction rates and heats into caller-owned slices.
//!
//! A user's own chemistry plugs in by implementing [`ReactionKinetics`] in their crate; the
//! solver is generic over it (no dynamic dispatch in the per-cell loop). Rates are per unit
//! particle volume in mol of reaction per m³ per s, in the direction the reaction is written.
//! The solver differentiates them numerically for its Newton iteration, so a rate law only has to
//! evaluate rates.

use crate::Real;
use crate::error::ConversionError;
use crate::phases::{COMPOSITION_SUM_TOLERANCE, SolidPhase};
use xdem_core::species::Element;
use xdem_core::{CoreError, GasMixture, Species};

/// Stoichiometry of one reaction, in mol per mol of reaction: negative for reactants, positive
/// for products. Indices refer to the model's gas mixture (species order) and solid phase list.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Reaction {
    /// Name for reports, e.g. `"C + 1/2 O2 -> CO"`.
    pub name: String,
    /// (gas species index, ν) pairs.
    pub gas: Vec<(usize, Real)>,
    /// (solid phase index, ν) pairs.
    pub solid: Vec<(usize, Real)>,
}

impl Reaction {
    /// Σ ν M over all participants, kg per mol of reaction (0 for a mass-balanced reaction).
    pub fn mass_imbalance(&self, mixture: &GasMixture, phases: &[SolidPhase]) -> Real {
        let gas: Real = self
            .gas
            .iter()
            .map(|&(i, nu)| nu * mixture.species()[i].molar_mass())
            .sum();
        let solid: Real = self
            .solid
            .iter()
            .map(|&(j, nu)| nu * phases[j].molar_mass)
            .sum();
        gas + solid
    }

    /// Enthalpy of reaction ΔH_k(T) = Σ ν h(T) from the NASA-7 species enthalpies of xdem-core
    /// and the solid-phase enthalpies, J per mol of reaction (positive = endothermic). This is the
    /// H_k of paper Eq. 3 (the heat source there is −ω_k ΔH_k).
    pub fn enthalpy(&self, t: Real, mixture: &GasMixture, phases: &[SolidPhase]) -> Real {
        let gas: Real = self
            .gas
            .iter()
            .map(|&(i, nu)| nu * mixture.species()[i].enthalpy_molar(t))
            .sum();
        let solid: Real = self
            .solid
            .iter()
            .map(|&(j, nu)| nu * phases[j].enthalpy_molar(t))
            .sum();
        gas + solid
    }

    /// [`Reaction::enthalpy`] with the species' molar enthalpies at `t` taken from `species`
    /// (J/mol, mixture order; `None` not evaluated yet, then evaluated and kept), so reactions
    /// sharing a species at one temperature evaluate its polynomial once. The same value to the
    /// bit.
    fn enthalpy_sharing(
        &self,
        t: Real,
        mixture: &GasMixture,
        phases: &[SolidPhase],
        species: &mut [Option<Real>; Species::COUNT],
    ) -> Real {
        let gas: Real = self
            .gas
            .iter()
            .map(|&(i, nu)| {
                nu * *species[i].get_or_insert_with(|| mixture.species()[i].enthalpy_molar(t))
            })
            .sum();
        let solid: Real = self
            .solid
            .iter()
            .map(|&(j, nu)| nu * phases[j].enthalpy_molar(t))
            .sum();
        gas + solid
    }

    /// Checks indices, mass balance (to 1e-9 relative of the reactant mass) and the balance of
    /// every element (to [`crate::phases::COMPOSITION_SUM_TOLERANCE`] relative, the accuracy
    /// a phase composition is stated to), so that the element ledger closes.
    ///
    /// # Errors
    /// [`ConversionError::MissingParticipant`] for an index out of range,
    /// [`ConversionError::Core`] naming a non-finite stoichiometric coefficient,
    /// [`ConversionError::UnbalancedReaction`] if Σ ν M ≠ 0,
    /// [`ConversionError::InertReactant`] if a participating phase is inert,
    /// [`ConversionError::ElementImbalance`] if Σ ν M w_e ≠ 0 for an element.
    pub fn check(
        &self,
        mixture: &GasMixture,
        phases: &[SolidPhase],
    ) -> Result<(), ConversionError> {
        if let Some(&(i, _)) = self.gas.iter().find(|(i, _)| *i >= mixture.len()) {
            return Err(ConversionError::MissingParticipant {
                reaction: self.name.clone(),
                missing: format!("gas species index {i}"),
            });
        }
        if let Some(&(j, _)) = self.solid.iter().find(|(j, _)| *j >= phases.len()) {
            return Err(ConversionError::MissingParticipant {
                reaction: self.name.clone(),
                missing: format!("solid phase index {j}"),
            });
        }
        for (kind, &(index, nu)) in self
            .gas
            .iter()
            .map(|g| ("gas species", g))
            .chain(self.solid.iter().map(|s| ("solid phase", s)))
        {
            if !nu.is_finite() {
                return Err(CoreError::invalid(
                    format!(
                        "reaction `{}`: stoichiometric coefficient of {kind} {index}",
                        self.name
                    ),
                    nu,
                    "a finite value",
                )
                .into());
            }
        }
        let imbalance = self.mass_imbalance(mixture, phases);
        let scale: Real = self
            .gas
            .iter()
            .map(|&(i, nu)| (nu * mixture.species()[i].molar_mass()).abs())
            .chain(
                self.solid
                    .iter()
                    .map(|&(j, nu)| (nu * phases[j].molar_mass).abs()),
            )
            .sum();
        if imbalance.is_nan() || imbalance.abs() > 1e-9 * scale {
            return Err(ConversionError::UnbalancedReaction {
                reaction: self.name.clone(),
                imbalance,
            });
        }
        for &(j, nu) in &self.solid {
            if nu != 0.0 && phases[j].composition.is_inert() {
                return Err(ConversionError::InertReactant {
                    reaction: self.name.clone(),
                    phase: phases[j].name.clone(),
                });
            }
        }
        for element in Element::ALL {
            let gas: Real = self
                .gas
                .iter()
                .map(|&(i, nu)| {
                    let s = mixture.species()[i];
                    nu * s.molar_mass() * s.element_mass_fraction(element)
                })
                .sum();
            let solid: Real = self
                .solid
                .iter()
                .map(|&(j, nu)| {
                    nu * phases[j].molar_mass * phases[j].composition.mass_fraction(element)
                })
                .sum();
            let imbalance = gas + solid;
            if imbalance.is_nan() || imbalance.abs() > COMPOSITION_SUM_TOLERANCE * scale {
                return Err(ConversionError::ElementImbalance {
                    reaction: self.name.clone(),
                    element,
                    imbalance,
                });
            }
        }
        Ok(())
    }
}

/// What a rate law sees in one radial cell. All SI.
#[derive(Debug, Clone, Copy)]
pub struct LocalState<'a> {
    /// Temperature T, K.
    pub temperature: Real,
    /// Pore-gas pressure p = T Σ ρ_i R_i, Pa.
    pub pressure: Real,
    /// Porosity ε, m³ pore per m³ particle.
    pub porosity: Real,
    /// Specific inner surface S, m² per m³ particle (paper Eq. 9).
    pub inner_surface: Real,
    /// Partial densities ρ_i of the pore gas, kg per m³ of pore gas, in mixture order (may be
    /// slightly negative during an iteration; use [`LocalState::partial_pressure`]).
    pub gas_density: &'a [Real],
    /// Partial densities of the solid phases, kg per m³ of particle, in phase order.
    pub solid_density: &'a [Real],
    /// The gas mixture (species order).
    pub mixture: &'a GasMixture,
    /// The solid phases.
    pub phases: &'a [SolidPhase],
}

impl LocalState<'_> {
    /// Partial pressure p_i = max(ρ_i, 0) R_i T of gas species `i`, Pa.
    #[inline]
    pub fn partial_pressure(&self, i: usize) -> Real {
        self.gas_density[i].max(0.0) * self.mixture.species()[i].gas_constant() * self.temperature
    }

    /// Molar concentration c_i = max(ρ_i, 0)/M_i of gas species `i`, mol per m³ of pore gas.
    #[inline]
    pub fn concentration(&self, i: usize) -> Real {
        self.gas_density[i].max(0.0) / self.mixture.species()[i].molar_mass()
    }
}

/// A set of reactions and their rate laws (the paper's ω̇_k, Eqs 3, 4, 8, 9, 23).
///
/// Implementations must be pure functions of the [`LocalState`] (the solver evaluates them many
/// times per step, in parallel) and should return rates that vanish as a consumed phase or
/// species vanishes, so the implicit solution stays non-negative.
pub trait ReactionKinetics: Send + Sync {
    /// The reactions, in the order of the rate slices.
    fn reactions(&self) -> &[Reaction];

    /// Writes the rate ω_k of every reaction, mol/(m³ s) per m³ of particle, into `rates`
    /// (length = number of reactions).
    fn rates(&self, state: &LocalState<'_>, rates: &mut [Real]);

    /// Writes the factors of the rate laws that depend on the temperature `t` (K) alone, e.g.
    /// the Arrhenius factors A exp(−E/(R T)), into `factors` (length = number of reactions),
    /// for [`ReactionKinetics::rates_with_factors`]. The solver evaluates the rates at several
    /// states of a cell that share one temperature (its finite-difference Jacobian) and computes
    /// these once for all of them. The default writes nothing (and
    /// [`ReactionKinetics::rates_with_factors`] then ignores them).
    fn temperature_factors(&self, t: Real, factors: &mut [Real]) {
        let _ = (t, factors);
    }

    /// [`ReactionKinetics::rates`] with the `factors` that
    /// [`ReactionKinetics::temperature_factors`] wrote for `state.temperature`. Must write the
    /// same rates as [`ReactionKinetics::rates`], to the bit (the same operations in the same
    /// order); the default calls [`ReactionKinetics::rates`].
    fn rates_with_factors(&self, state: &LocalState<'_>, factors: &[Real], rates: &mut [Real]) {
        let _ = factors;
        self.rates(state, rates);
    }

    /// Writes the enthalpy of reaction ΔH_k (J/mol, positive = endothermic) into `heats`.
    /// The default takes it from the species and phase enthalpies ([`Reaction::enthalpy`]), which
    /// keeps the energy balance consistent with the thermodynamic data; override only for a
    /// reaction whose heat you know better than the data.
    fn heats_of_reaction(&self, state: &LocalState<'_>, heats: &mut [Real]) {
        // Each species' enthalpy once for all the reactions it takes part in.
        let mut species = [None; Species::COUNT];
        for (h, r) in heats.iter_mut().zip(self.reactions()) {
            *h = r.enthalpy_sharing(state.temperature, state.mixture, state.phases, &mut species);
        }
    }
}

/// No reactions: pure heat and mass transfer.
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct NoReactions;

impl ReactionKinetics for NoReactions {
    fn reactions(&self) -> &[Reaction] {
        &[]
    }
    fn rates(&self, _state: &LocalState<'_>, _rates: &mut [Real]) {}
}

/// Index of `species` in `mixture`, or the error naming the reaction that needs it.
pub(crate) fn need_species(
    mixture: &GasMixture,
    species: Species,
    reaction: &str,
) -> Result<usize, ConversionError> {
    mixture
        .index_of(species)
        .ok_or_else(|| ConversionError::MissingParticipant {
            reaction: reaction.into(),
            missing: format!("gas species {species}"),
        })
}

/// Index of the phase called `name`, or the error naming the reaction that needs it.
pub(crate) fn need_phase(
    phases: &[SolidPhase],
    name: &str,
    reaction: &str,
) -> Result<usize, ConversionError> {
    phases
        .iter()
        .position(|p| p.name == name)
        .ok_or_else(|| ConversionError::MissingParticipant {
            reaction: reaction.into(),
            missing: format!("solid phase `{name}`"),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heat_of_partial_oxidation_is_minus_110_kj() {
        let mix = GasMixture::new(&[Species::O2, Species::CO]).unwrap();
        let phases = [SolidPhase::carbon()];
        let r = Reaction {
            name: "C + 1/2 O2 -> CO".into(),
            gas: vec![(0, -0.5), (1, 1.0)],
            solid: vec![(0, -1.0)],
        };
        r.check(&mix, &phases).unwrap();
        let dh = r.enthalpy(298.15, &mix, &phases);
        assert!((dh + 110.5e3).abs() < 0.3e3, "ΔH = {dh}");
    }

    /// A rate law that only implements `rates`: the solver's entry with temperature factors
    /// falls back to it (the same rates, to the bit) and writes no factors.
    #[test]
    fn default_rates_with_factors_are_the_rates() {
        struct Linear(Vec<Reaction>);
        impl ReactionKinetics for Linear {
            fn reactions(&self) -> &[Reaction] {
                &self.0
            }
            fn rates(&self, state: &LocalState<'_>, rates: &mut [Real]) {
                rates[0] = 1.5e-3 * state.temperature * state.solid_density[0];
            }
        }
        let mix = GasMixture::new(&[Species::O2, Species::CO]).unwrap();
        let phases = [SolidPhase::carbon()];
        let kinetics = Linear(vec![Reaction {
            name: "C + 1/2 O2 -> CO".into(),
            gas: vec![(0, -0.5), (1, 1.0)],
            solid: vec![(0, -1.0)],
        }]);
        let state = LocalState {
            temperature: 1111.0,
            pressure: 1e5,
            porosity: 0.4,
            inner_surface: 1e6,
            gas_density: &[0.1, 0.2],
            solid_density: &[700.0],
            mixture: &mix,
            phases: &phases,
        };
        let mut factors = [Real::NAN];
        kinetics.temperature_factors(state.temperature, &mut factors);
        assert!(factors[0].is_nan(), "the default writes no factors");
        let (mut direct, mut with) = ([0.0], [0.0]);
        kinetics.rates(&state, &mut direct);
        kinetics.rates_with_factors(&state, &factors, &mut with);
        assert_eq!(direct[0].to_bits(), with[0].to_bits());
        assert_eq!(direct[0], 1.5e-3 * 1111.0 * 700.0);
    }

    /// The default heats, which evaluate a species shared by several reactions once, are
    /// [`Reaction::enthalpy`] of every reaction, to the bit (all four built-in reactions: CO in
    /// three, H₂O in two, carbon in three).
    #[test]
    fn default_heats_are_the_reaction_enthalpies_to_the_bit() {
        use crate::char_kinetics::{CharKinetics, CharKineticsParams};
        let mix = GasMixture::new(&[
            Species::O2,
            Species::N2,
            Species::CO,
            Species::CO2,
            Species::H2O,
            Species::H2,
        ])
        .unwrap();
        let phases = [SolidPhase::carbon(), SolidPhase::moisture()];
        let kinetics =
            CharKinetics::new(&CharKineticsParams::with_steam_and_drying(), &mix, &phases).unwrap();
        assert_eq!(kinetics.reactions().len(), 4);
        for t in [250.0, 298.15, 999.9, 1000.0, 1000.1, 1873.0, 4000.0] {
            let state = LocalState {
                temperature: t,
                pressure: 1e5,
                porosity: 0.4,
                inner_surface: 1e6,
                gas_density: &[0.1, 0.2, 0.0, 0.05, 0.01, 0.0],
                solid_density: &[700.0, 10.0],
                mixture: &mix,
                phases: &phases,
            };
            let mut heats = [Real::NAN; 4];
            kinetics.heats_of_reaction(&state, &mut heats);
            for (h, r) in heats.iter().zip(kinetics.reactions()) {
                assert_eq!(
                    h.to_bits(),
                    r.enthalpy(t, &mix, &phases).to_bits(),
                    "{} at {t} K",
                    r.name
                );
            }
        }
    }

    #[test]
    fn unbalanced_reaction_is_rejected() {
        let mix = GasMixture::new(&[Species::O2, Species::CO]).unwrap();
        let phases = [SolidPhase::carbon()];
        let r = Reaction {
            name: "bad".into(),
            gas: vec![(0, -1.0), (1, 1.0)],
            solid: vec![(0, -1.0)],
        };
        assert!(matches!(
            r.check(&mix, &phases),
            Err(ConversionError::UnbalancedReaction { .. })
        ));
    }
}
