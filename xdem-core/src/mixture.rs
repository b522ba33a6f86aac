//! Ideal-gas mixtures of [`Species`]: equation of state, thermodynamics and mixture-averaged
//! transport, evaluated from mass fractions without allocation.
//!
//! Mixing rules:
//! - viscosity: Wilke (1950), μ = Σ x_i μ_i / Σ_j x_j Φ_ij;
//! - thermal conductivity: Mathur–Saxena average, λ = ½ (Σ x_i λ_i + 1/Σ x_i/λ_i);
//! - diffusivity of species i into the mixture: D_im = (1 − x_i) / Σ_{j≠i} x_j/D_ij (Wilke's
//!   rule, Poling et al. Eq. 11-7.2), which reduces to D_12 in a binary mixture, so Fick's law
//!   with mass-fraction gradients is exact there.

use crate::Real;
use crate::constants::{GAS_CONSTANT, STANDARD_PRESSURE};
use crate::error::{CoreError, Location};
use crate::species::{Element, Species};

/// Mass fractions may sum to 1 within this tolerance.
pub const MASS_FRACTION_SUM_TOLERANCE: Real = 1e-6;

/// Mole fractions below this are treated as this in the diffusivity and conductivity mixing
/// rules, so pure gases and trace species have well-defined properties.
const TRACE: Real = 1e-12;

/// An ordered set of distinct gas species. Per-cell or per-particle compositions are slices of
/// mass fractions in this order.
///
/// Serialised as its species list (the cached prefactors are rebuilt on reading).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(into = "Vec<Species>", try_from = "Vec<Species>")]
pub struct GasMixture {
    species: Vec<Species>,
    /// Fuller prefactors A_ij of every species pair (row-major, `len × len`), so that
    /// D_ij = A_ij T^1.75 / p needs no cube roots per evaluation.
    diffusivity_prefactors: Vec<Real>,
    /// Wilke's molar-mass factors of every species pair (row-major, `len × len`):
    /// ((M_j/M_i)^¼, √(8 (1 + M_i/M_j))), so that φ_ij needs no powers of molar masses per
    /// evaluation.
    wilke_factors: Vec<(Real, Real)>,
    /// The state-free parts of every species' viscosity and Eucken conductivity (mixture
    /// order; the slots from `len` on are unused).
    transport_terms: [TransportTerms; Species::COUNT],
}

/// The constants of one species' Sutherland viscosity and Eucken conductivity, combined as
/// [`crate::species::Sutherland::viscosity`] and [`Species::eucken_conductivity`] combine them
/// (the same values to the bit).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct TransportTerms {
    /// μ_ref, Pa s.
    mu_ref: Real,
    /// T_ref, K.
    t_ref: Real,
    /// S, K.
    s: Real,
    /// T_ref + S, K.
    t_ref_plus_s: Real,
    /// 5/4 R/M, J/(kg K).
    eucken_offset: Real,
    /// The first species (mixture order) with the same T_ref: species sharing T_ref share the
    /// power (T/T_ref)^{3/2}, evaluated once per call.
    power_of: usize,
}

/// Gas constant, transport properties and heat capacity of a mixture at one state, from one
/// evaluation of the species properties ([`GasMixture::properties`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MixtureProperties {
    /// Specific gas constant R/W, J/(kg K) ([`GasMixture::gas_constant`]).
    pub gas_constant: Real,
    /// Viscosity by Wilke's rule, Pa s ([`GasMixture::viscosity`]).
    pub viscosity: Real,
    /// Thermal conductivity, W/(m K) ([`GasMixture::thermal_conductivity`]).
    pub conductivity: Real,
    /// Mass-specific heat capacity c_p, J/(kg K) ([`GasMixture::cp_mass`]).
    pub heat_capacity: Real,
}

impl GasMixture {
    /// A mixture of the given species, in this order.
    ///
    /// # Errors
    /// [`CoreError::LengthMismatch`] for an empty list, [`CoreError::DuplicateSpecies`] naming a
    /// species listed twice.
    pub fn new(species: &[Species]) -> Result<Self, CoreError> {
        if species.is_empty() {
            return Err(CoreError::LengthMismatch {
                name: "species list".into(),
                expected: 1,
                actual: 0,
            });
        }
        for (i, s) in species.iter().enumerate() {
            if species[..i].contains(s) {
                return Err(CoreError::DuplicateSpecies(s.to_string()));
            }
        }
        let diffusivity_prefactors = species
            .iter()
            .flat_map(|a| species.iter().map(|&b| a.diffusivity_prefactor(b)))
            .collect();
        let wilke_factors = species
            .iter()
            .flat_map(|a| {
                let wi = a.molar_mass();
                species.iter().map(move |b| {
                    let wj = b.molar_mass();
                    ((wj / wi).powf(0.25), (8.0 * (1.0 + wi / wj)).sqrt())
                })
            })
            .collect();
        let mut transport_terms = [TransportTerms::default(); Species::COUNT];
        for (i, sp) in species.iter().enumerate() {
            let law = sp.sutherland();
            let power_of = species[..i]
                .iter()
                .position(|earlier| earlier.sutherland().t_ref.to_bits() == law.t_ref.to_bits())
                .unwrap_or(i);
            transport_terms[i] = TransportTerms {
                mu_ref: law.mu_ref,
                t_ref: law.t_ref,
                s: law.s,
                t_ref_plus_s: law.t_ref + law.s,
                eucken_offset: 1.25 * sp.gas_constant(),
                power_of,
            };
        }
        Ok(Self {
            species: species.to_vec(),
            diffusivity_prefactors,
            wilke_factors,
            transport_terms,
        })
    }

    /// The species, in mass-fraction order.
    pub fn species(&self) -> &[Species] {
        &self.species
    }

    /// Number of species.
    pub fn len(&self) -> usize {
        self.species.len()
    }

    /// Always false: a mixture has at least one species.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Position of `species` in this mixture.
    pub fn index_of(&self, species: Species) -> Option<usize> {
        self.species.iter().position(|&s| s == species)
    }

    /// Mass fractions of `composition` (species, mass fraction) pairs in this mixture's order;
    /// species not named get zero.
    ///
    /// # Errors
    /// [`CoreError::SpeciesNotInMixture`] if a named species is not in the mixture,
    /// [`CoreError::DuplicateSpecies`] if one is named twice; any error of
    /// [`GasMixture::check_mass_fractions`].
    pub fn mass_fractions_of(
        &self,
        composition: &[(Species, Real)],
    ) -> Result<Vec<Real>, CoreError> {
        let mut y = vec![0.0; self.len()];
        for (k, &(s, value)) in composition.iter().enumerate() {
            if composition[..k].iter().any(|&(earlier, _)| earlier == s) {
                return Err(CoreError::DuplicateSpecies(s.to_string()));
            }
            let i = self
                .index_of(s)
                .ok_or_else(|| CoreError::SpeciesNotInMixture(s.to_string()))?;
            y[i] = value;
        }
        self.check_mass_fractions(&y, &Location::Other("composition".into()))?;
        Ok(y)
    }

    /// Checks that `y` has one finite, non-negative entry per species summing to 1 (within
    /// [`MASS_FRACTION_SUM_TOLERANCE`]).
    ///
    /// # Errors
    /// [`CoreError::LengthMismatch`], or [`CoreError::InvalidValueAt`] naming the species or the
    /// sum and `location`.
    pub fn check_mass_fractions(&self, y: &[Real], location: &Location) -> Result<(), CoreError> {
        self.check_len(y)?;
        for (s, &v) in self.species.iter().zip(y) {
            if !v.is_finite() || v < -MASS_FRACTION_SUM_TOLERANCE {
                return Err(CoreError::InvalidValueAt {
                    name: format!("mass fraction of {s}"),
                    value: v,
                    location: location.clone(),
                    expected: "a finite value >= 0".into(),
                });
            }
        }
        let sum: Real = y.iter().sum();
        if (sum - 1.0).abs() > MASS_FRACTION_SUM_TOLERANCE {
            return Err(CoreError::InvalidValueAt {
                name: "sum of mass fractions".into(),
                value: sum,
                location: location.clone(),
                expected: "1".into(),
            });
        }
        Ok(())
    }

    fn check_len(&self, v: &[Real]) -> Result<(), CoreError> {
        if v.len() != self.len() {
            return Err(CoreError::LengthMismatch {
                name: "composition".into(),
                expected: self.len(),
                actual: v.len(),
            });
        }
        Ok(())
    }

    /// Mean molar mass W = 1 / Σ Y_i/W_i, kg/mol.
    pub fn molar_mass(&self, y: &[Real]) -> Real {
        let inv: Real = self
            .species
            .iter()
            .zip(y)
            .map(|(s, &yi)| yi / s.molar_mass())
            .sum();
        1.0 / inv
    }

    /// Specific gas constant R/W, J/(kg K).
    pub fn gas_constant(&self, y: &[Real]) -> Real {
        GAS_CONSTANT / self.molar_mass(y)
    }

    /// Mole fractions from mass fractions, written into `x`.
    pub fn mole_fractions(&self, y: &[Real], x: &mut [Real]) {
        let w = self.molar_mass(y);
        for ((xi, &yi), s) in x.iter_mut().zip(y).zip(&self.species) {
            *xi = yi * w / s.molar_mass();
        }
    }

    /// Mass fractions from mole fractions, written into `y`.
    pub fn mass_fractions_from_mole(&self, x: &[Real], y: &mut [Real]) {
        let w: Real = self
            .species
            .iter()
            .zip(x)
            .map(|(s, &xi)| xi * s.molar_mass())
            .sum();
        for ((yi, &xi), s) in y.iter_mut().zip(x).zip(&self.species) {
            *yi = xi * s.molar_mass() / w;
        }
    }

    /// Ideal-gas density ρ = p W / (R T), kg/m³, at pressure `p` (Pa) and temperature `t` (K).
    pub fn density(&self, p: Real, t: Real, y: &[Real]) -> Real {
        p * self.molar_mass(y) / (GAS_CONSTANT * t)
    }

    /// Mass-specific heat capacity c_p = Σ Y_i c_p,i, J/(kg K).
    pub fn cp_mass(&self, t: Real, y: &[Real]) -> Real {
        self.species
            .iter()
            .zip(y)
            .map(|(s, &yi)| yi * s.cp_mass(t))
            .sum()
    }

    /// Mass-specific enthalpy h = Σ Y_i h_i (formation included), J/kg.
    pub fn enthalpy_mass(&self, t: Real, y: &[Real]) -> Real {
        self.species
            .iter()
            .zip(y)
            .map(|(s, &yi)| yi * s.enthalpy_mass(t))
            .sum()
    }

    /// Mass-specific entropy of the ideal mixture at `t` (K) and `p` (Pa), J/(kg K), with the
    /// partial-pressure (mixing) terms.
    pub fn entropy_mass(&self, t: Real, p: Real, y: &[Real]) -> Real {
        let w = self.molar_mass(y);
        let mut s_molar = 0.0;
        for (s, &yi) in self.species.iter().zip(y) {
            let xi = yi * w / s.molar_mass();
            if xi > 0.0 {
                s_molar +=
                    xi * (s.entropy_molar(t) - GAS_CONSTANT * (xi * p / STANDARD_PRESSURE).ln());
            }
        }
        s_molar / w
    }

    /// [`GasMixture::enthalpy_mass`] (J/kg) and [`GasMixture::cp_mass`] (J/(kg K)) at `t` (K)
    /// together, the same values to the bit, from one evaluation of each species' polynomial.
    pub fn enthalpy_and_cp_mass(&self, t: Real, y: &[Real]) -> (Real, Real) {
        // −0.0 is the start of `Iterator::sum`: the same sums as the two functions apart.
        let mut h = -0.0;
        let mut cp = -0.0;
        for (s, &yi) in self.species.iter().zip(y) {
            let (hi, cpi) = s.enthalpy_and_cp_mass(t);
            h += yi * hi;
            cp += yi * cpi;
        }
        (h, cp)
    }

    /// Temperature at which the mixture has mass-specific enthalpy `h` (J/kg), by Newton's
    /// method from `t_guess` (K).
    ///
    /// # Errors
    /// [`CoreError::NonFinite`] if the iteration does not converge to 1e-10 relative within 50
    /// steps (only for non-finite or absurd input).
    pub fn temperature_from_enthalpy(
        &self,
        h: Real,
        y: &[Real],
        t_guess: Real,
    ) -> Result<Real, CoreError> {
        let mut t = if t_guess.is_finite() && t_guess > 0.0 {
            t_guess
        } else {
            1000.0
        };
        for _ in 0..50 {
            let (h_t, cp) = self.enthalpy_and_cp_mass(t, y);
            let residual = h_t - h;
            let step = residual / cp;
            t = (t - step).max(0.5 * t);
            if step.abs() <= 1e-10 * t {
                return Ok(t);
            }
        }
        Err(CoreError::NonFinite {
            quantity: "temperature from enthalpy".into(),
            value: h,
            location: Location::Other("GasMixture::temperature_from_enthalpy".into()),
        })
    }

    /// Mixture viscosity by Wilke's rule, Pa s.
    pub fn viscosity(&self, t: Real, y: &[Real]) -> Real {
        let n = self.len();
        let mut x = [0.0; Species::COUNT];
        let mut mu = [0.0; Species::COUNT];
        self.mole_fractions(y, &mut x[..n]);
        self.species_viscosities(t, &mut mu[..n]);
        self.wilke(&x[..n], &mu[..n])
    }

    /// The species viscosities [`Species::viscosity`] at `t` (K), Pa s, into `mu` (mixture
    /// order): the same values to the bit, with (T/T_ref)^{3/2} evaluated once per distinct
    /// T_ref.
    fn species_viscosities(&self, t: Real, mu: &mut [Real]) {
        let mut powers = [0.0; Species::COUNT];
        for (i, (m, v)) in mu.iter_mut().zip(&self.transport_terms).enumerate() {
            let power = if v.power_of == i {
                powers[i] = (t / v.t_ref).powf(1.5);
                powers[i]
            } else {
                powers[v.power_of]
            };
            *m = v.mu_ref * power * v.t_ref_plus_s / (t + v.s);
        }
    }

    /// Species viscosities (Pa s), Eucken conductivities (W/(m K)) and heat capacities
    /// (J/(kg K)) at `t` (K), into the first `len` slots of `mu`, `lambda` and `cp`.
    fn species_transport(
        &self,
        t: Real,
        mu: &mut [Real; Species::COUNT],
        lambda: &mut [Real; Species::COUNT],
        cp: &mut [Real; Species::COUNT],
    ) {
        let n = self.len();
        self.species_viscosities(t, &mut mu[..n]);
        for (i, s) in self.species.iter().enumerate() {
            cp[i] = s.cp_mass(t);
            lambda[i] = mu[i] * (cp[i] + self.transport_terms[i].eucken_offset);
        }
    }

    /// Wilke's rule for mole fractions `x` and species viscosities `mu` (Pa s).
    fn wilke(&self, x: &[Real], mu: &[Real]) -> Real {
        let n = x.len();
        let mut total = 0.0;
        for i in 0..n {
            if x[i] <= 0.0 {
                continue;
            }
            let factors = &self.wilke_factors[i * n..(i + 1) * n];
            let mut denom = 0.0;
            for j in 0..n {
                let (mass_ratio, norm) = factors[j];
                let phi = (1.0 + (mu[i] / mu[j]).sqrt() * mass_ratio).powi(2) / norm;
                denom += x[j] * phi;
            }
            total += x[i] * mu[i] / denom;
        }
        total
    }

    /// Mixture thermal conductivity (Mathur–Saxena average of the Eucken species values), W/(m K).
    pub fn thermal_conductivity(&self, t: Real, y: &[Real]) -> Real {
        let n = self.len();
        let mut x = [0.0; Species::COUNT];
        self.mole_fractions(y, &mut x[..n]);
        let (mut mu, mut lambda, mut cp) = (
            [0.0; Species::COUNT],
            [0.0; Species::COUNT],
            [0.0; Species::COUNT],
        );
        self.species_transport(t, &mut mu, &mut lambda, &mut cp);
        Self::mathur_saxena(&x[..n], &lambda[..n])
    }

    /// The Mathur–Saxena average of species conductivities `lambda` (W/(m K)) for mole
    /// fractions `x`.
    fn mathur_saxena(x: &[Real], lambda: &[Real]) -> Real {
        let mut sum = 0.0;
        let mut sum_inv = 0.0;
        for (&xi, &l) in x.iter().zip(lambda) {
            sum += xi * l;
            sum_inv += xi / l;
        }
        0.5 * (sum + 1.0 / sum_inv)
    }

    /// [`GasMixture::viscosity`] and [`GasMixture::thermal_conductivity`] together (Pa s,
    /// W/(m K)), the same values to the bit, with the species viscosities and the mole fractions
    /// evaluated once for both.
    pub fn viscosity_and_conductivity(&self, t: Real, y: &[Real]) -> (Real, Real) {
        let n = self.len();
        let mut x = [0.0; Species::COUNT];
        self.mole_fractions(y, &mut x[..n]);
        let (mut mu, mut lambda, mut cp) = (
            [0.0; Species::COUNT],
            [0.0; Species::COUNT],
            [0.0; Species::COUNT],
        );
        self.species_transport(t, &mut mu, &mut lambda, &mut cp);
        (
            self.wilke(&x[..n], &mu[..n]),
            Self::mathur_saxena(&x[..n], &lambda[..n]),
        )
    }

    /// [`GasMixture::gas_constant`], [`GasMixture::viscosity`],
    /// [`GasMixture::thermal_conductivity`] and [`GasMixture::cp_mass`] at temperature `t` (K)
    /// and mass fractions `y`, and [`GasMixture::diffusivities`] at `t` and pressure `p` (Pa)
    /// into `diffusivities` (m²/s): the same values to the bit, with the mean molar mass, the
    /// mole fractions and the species properties evaluated once for all.
    pub fn properties(
        &self,
        t: Real,
        p: Real,
        y: &[Real],
        diffusivities: &mut [Real],
    ) -> MixtureProperties {
        let n = self.len();
        let w = self.molar_mass(y);
        let mut x = [0.0; Species::COUNT];
        for ((xi, &yi), s) in x.iter_mut().zip(y).zip(&self.species) {
            *xi = yi * w / s.molar_mass();
        }
        let (mut mu, mut lambda, mut cp) = (
            [0.0; Species::COUNT],
            [0.0; Species::COUNT],
            [0.0; Species::COUNT],
        );
        self.species_transport(t, &mut mu, &mut lambda, &mut cp);
        // −0.0 is the start of `Iterator::sum`: the sum of `cp_mass` to the bit.
        let mut heat_capacity = -0.0;
        for (&yi, &c) in y.iter().zip(&cp[..n]) {
            heat_capacity += yi * c;
        }
        if n == 1 {
            diffusivities[0] = self.single_diffusivity(t, p);
        } else {
            self.diffusivities_of_mole_fractions(t, p, x, diffusivities);
        }
        MixtureProperties {
            gas_constant: GAS_CONSTANT / w,
            viscosity: self.wilke(&x[..n], &mu[..n]),
            conductivity: Self::mathur_saxena(&x[..n], &lambda[..n]),
            heat_capacity,
        }
    }

    /// D of a one-species mixture (its self-diffusivity), m²/s.
    fn single_diffusivity(&self, t: Real, p: Real) -> Real {
        self.diffusivity_prefactors[0] * t.powf(1.75) / p
    }

    /// Mixture-averaged diffusivities D_im of every species, m²/s, written into `out`.
    pub fn diffusivities(&self, t: Real, p: Real, y: &[Real], out: &mut [Real]) {
        let n = self.len();
        if n == 1 {
            out[0] = self.single_diffusivity(t, p);
            return;
        }
        let mut x = [0.0; Species::COUNT];
        self.mole_fractions(y, &mut x[..n]);
        self.diffusivities_of_mole_fractions(t, p, x, out);
    }

    /// [`GasMixture::diffusivities`] of two or more species from their mole fractions `x`
    /// (the first `len` slots).
    fn diffusivities_of_mole_fractions(
        &self,
        t: Real,
        p: Real,
        mut x: [Real; Species::COUNT],
        out: &mut [Real],
    ) {
        let n = self.len();
        // Clip trace species so pure gases and absent species get their dilute-limit values.
        for xi in &mut x[..n] {
            *xi = xi.max(TRACE);
        }
        let x_sum: Real = x[..n].iter().sum();
        for xi in &mut x[..n] {
            *xi /= x_sum;
        }
        let t_factor = t.powf(1.75) / p;
        for (i, d_im) in out[..n].iter_mut().enumerate() {
            let prefactors = &self.diffusivity_prefactors[i * n..(i + 1) * n];
            // 1 − x_i summed from the others: exact even when x_i is within round-off of 1.
            let mut others = 0.0;
            let mut denom = 0.0;
            for (j, (&xj, &a_ij)) in x[..n].iter().zip(prefactors).enumerate() {
                if j != i {
                    others += xj;
                    denom += xj / (a_ij * t_factor);
                }
            }
            *d_im = others / denom;
        }
    }

    /// Mass of `element` per kg of mixture with mass fractions `y`.
    pub fn element_mass_fraction(&self, element: Element, y: &[Real]) -> Real {
        self.species
            .iter()
            .zip(y)
            .map(|(s, &yi)| yi * s.element_mass_fraction(element))
            .sum()
    }
}

impl From<GasMixture> for Vec<Species> {
    fn from(mixture: GasMixture) -> Self {
        mixture.species
    }
}

impl TryFrom<Vec<Species>> for GasMixture {
    type Error = CoreError;
    fn try_from(species: Vec<Species>) -> Result<Self, CoreError> {
        GasMixture::new(&species)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    /// Wilke's rule written out with the molar-mass powers evaluated in place.
    fn wilke_reference(mix: &GasMixture, t: Real, y: &[Real]) -> Real {
        let n = mix.len();
        let mut x = vec![0.0; n];
        mix.mole_fractions(y, &mut x);
        let mu: Vec<Real> = mix.species().iter().map(|s| s.viscosity(t)).collect();
        let mut total = 0.0;
        for i in 0..n {
            if x[i] <= 0.0 {
                continue;
            }
            let wi = mix.species()[i].molar_mass();
            let mut denom = 0.0;
            for j in 0..n {
                let wj = mix.species()[j].molar_mass();
                let phi = (1.0 + (mu[i] / mu[j]).sqrt() * (wj / wi).powf(0.25)).powi(2)
                    / (8.0 * (1.0 + wi / wj)).sqrt();
                denom += x[j] * phi;
            }
            total += x[i] * mu[i] / denom;
        }
        total
    }

    proptest! {
        #[test]
        fn transport_properties_together_are_those_apart_to_the_bit(
            t in 300.0..2500.0f64,
            raw in proptest::collection::vec(0.0..1.0f64, 4),
        ) {
            let mix = GasMixture::new(&[Species::O2, Species::N2, Species::CO, Species::CO2])
                .unwrap();
            let sum: Real = raw.iter().sum::<Real>().max(1e-12);
            let y: Vec<Real> = raw.iter().map(|v| v / sum).collect();
            let (mu, lambda) = mix.viscosity_and_conductivity(t, &y);
            prop_assert_eq!(mu.to_bits(), mix.viscosity(t, &y).to_bits());
            prop_assert_eq!(mu.to_bits(), wilke_reference(&mix, t, &y).to_bits());
            prop_assert_eq!(lambda.to_bits(), mix.thermal_conductivity(t, &y).to_bits());
        }
    }

    /// The Newton iteration of [`GasMixture::temperature_from_enthalpy`] as it was written
    /// before h and c_p came from one pass: the two mixture sums apart.
    fn temperature_reference(mix: &GasMixture, h: Real, y: &[Real], t_guess: Real) -> Real {
        let mut t = t_guess;
        for _ in 0..50 {
            let residual = mix.enthalpy_mass(t, y) - h;
            let cp = mix.cp_mass(t, y);
            let step = residual / cp;
            t = (t - step).max(0.5 * t);
            if step.abs() <= 1e-10 * t {
                return t;
            }
        }
        Real::NAN
    }

    /// A mixture of `k` species taken from a permutation of all of them (H₂O, with its own
    /// Sutherland reference temperature, somewhere or absent), and a composition with some
    /// species absent (exact zeros).
    fn mixture_and_composition() -> impl Strategy<Value = (GasMixture, Vec<Real>)> {
        (
            1usize..=Species::COUNT,
            Just(Species::ALL.to_vec()).prop_shuffle(),
            proptest::collection::vec(prop_oneof![Just(0.0f64), 0.0f64..1.0], Species::COUNT),
        )
            .prop_map(|(k, species, raw)| {
                let mix = GasMixture::new(&species[..k]).unwrap();
                let mut y = raw[..k].to_vec();
                if y.iter().all(|&v| v == 0.0) {
                    y[0] = 1.0;
                }
                let sum: Real = y.iter().sum();
                (mix, y.iter().map(|v| v / sum).collect())
            })
    }

    proptest! {
        #[test]
        fn properties_together_are_those_apart_to_the_bit(
            (mix, y) in mixture_and_composition(),
            t in 250.0f64..4000.0,
            p in 1e3f64..1e7,
        ) {
            let n = mix.len();
            let mut d = [0.0; Species::COUNT];
            let mut d_apart = [0.0; Species::COUNT];
            let props = mix.properties(t, p, &y, &mut d[..n]);
            mix.diffusivities(t, p, &y, &mut d_apart[..n]);
            prop_assert_eq!(props.gas_constant.to_bits(), mix.gas_constant(&y).to_bits());
            prop_assert_eq!(props.viscosity.to_bits(), mix.viscosity(t, &y).to_bits());
            prop_assert_eq!(props.viscosity.to_bits(), wilke_reference(&mix, t, &y).to_bits());
            prop_assert_eq!(
                props.conductivity.to_bits(),
                mix.thermal_conductivity(t, &y).to_bits()
            );
            prop_assert_eq!(props.heat_capacity.to_bits(), mix.cp_mass(t, &y).to_bits());
            for i in 0..n {
                prop_assert_eq!(d[i].to_bits(), d_apart[i].to_bits());
            }
            // The mixture conductivity from the species' own Eucken values.
            let mut x = vec![0.0; n];
            mix.mole_fractions(&y, &mut x);
            let lambda: Vec<Real> =
                mix.species().iter().map(|s| s.thermal_conductivity(t)).collect();
            prop_assert_eq!(
                props.conductivity.to_bits(),
                GasMixture::mathur_saxena(&x, &lambda).to_bits()
            );
            let (h, cp) = mix.enthalpy_and_cp_mass(t, &y);
            prop_assert_eq!(h.to_bits(), mix.enthalpy_mass(t, &y).to_bits());
            prop_assert_eq!(cp.to_bits(), mix.cp_mass(t, &y).to_bits());
        }

        #[test]
        fn temperature_from_enthalpy_is_the_two_sum_iteration_to_the_bit(
            (mix, y) in mixture_and_composition(),
            t in 250.0f64..4000.0,
            guess in 300.0f64..2500.0,
        ) {
            let h = mix.enthalpy_mass(t, &y);
            let got = mix.temperature_from_enthalpy(h, &y, guess).unwrap();
            prop_assert_eq!(got.to_bits(), temperature_reference(&mix, h, &y, guess).to_bits());
        }
    }

    #[test]
    fn species_listed_twice_or_missing_have_their_own_errors() {
        let err = GasMixture::new(&[Species::O2, Species::N2, Species::O2]).unwrap_err();
        assert_eq!(err, CoreError::DuplicateSpecies("O2".into()));
        assert!(err.to_string().contains("`O2`"), "{err}");
        let mix = GasMixture::new(&[Species::O2, Species::N2]).unwrap();
        let err = mix
            .mass_fractions_of(&[(Species::N2, 0.5), (Species::N2, 0.5)])
            .unwrap_err();
        assert_eq!(err, CoreError::DuplicateSpecies("N2".into()));
        let err = mix.mass_fractions_of(&[(Species::CO, 1.0)]).unwrap_err();
        assert_eq!(err, CoreError::SpeciesNotInMixture("CO".into()));
        assert!(err.to_string().contains("`CO`"), "{err}");
    }

    #[test]
    fn serialises_as_its_species_and_rebuilds_the_cache() {
        let mix = GasMixture::new(&[Species::CO2, Species::O2, Species::N2]).unwrap();
        let mut bytes = Vec::new();
        ciborium::into_writer(&mix, &mut bytes).unwrap();
        let back: GasMixture = ciborium::from_reader(bytes.as_slice()).unwrap();
        assert_eq!(back, mix);
        let mut bytes = Vec::new();
        ciborium::into_writer(&vec![Species::O2, Species::O2], &mut bytes).unwrap();
        let err = ciborium::from_reader::<GasMixture, _>(bytes.as_slice()).unwrap_err();
        assert!(err.to_string().contains("O2` is listed twice"), "{err}");
    }

    fn air() -> (GasMixture, Vec<Real>) {
        let mix = GasMixture::new(&[Species::O2, Species::N2]).unwrap();
        // Dry air as O2/N2 with the O2 mole fraction 0.21.
        let mut y = vec![0.0; 2];
        mix.mass_fractions_from_mole(&[0.21, 0.79], &mut y);
        (mix, y)
    }

    #[test]
    fn air_viscosity_within_two_percent_of_tables() {
        // Incropera & DeWitt, *Fundamentals of Heat and Mass Transfer*, Table A.4 (air, 1 atm):
        // μ·10⁷ = 184.6 N s/m² at 300 K and 473.0 N s/m² at 1200 K.
        let (mix, y) = air();
        for (t, mu_ref) in [(300.0, 184.6e-7), (1200.0, 473.0e-7)] {
            let mu = mix.viscosity(t, &y);
            assert!(
                ((mu - mu_ref) / mu_ref).abs() < 0.02,
                "mu({t}) = {mu:e}, table {mu_ref:e}"
            );
        }
    }

    #[test]
    fn air_conductivity_and_density_are_sane() {
        let (mix, y) = air();
        // Incropera Table A.4: k = 26.3e-3 W/(m K) at 300 K. Eucken is good to a few percent.
        let k = mix.thermal_conductivity(300.0, &y);
        assert!((k - 26.3e-3).abs() / 26.3e-3 < 0.06, "k = {k}");
        // ρ = p W/(RT) with W = 28.85 g/mol for this O2/N2 air.
        assert_relative_eq!(
            mix.density(101_325.0, 300.0, &y),
            1.1723,
            max_relative = 2e-3
        );
    }

    #[test]
    fn invalid_compositions_are_named() {
        let (mix, _) = air();
        let err = mix
            .check_mass_fractions(&[0.3, 0.6], &Location::Cell(12))
            .unwrap_err();
        assert!(err.to_string().contains("cell 12"), "{err}");
        assert!(
            mix.check_mass_fractions(&[Real::NAN, 1.0], &Location::Cell(0))
                .is_err()
        );
        assert!(
            mix.check_mass_fractions(&[1.0], &Location::Cell(0))
                .is_err()
        );
        assert!(GasMixture::new(&[Species::O2, Species::O2]).is_err());
        assert!(mix.mass_fractions_of(&[(Species::CO, 1.0)]).is_err());
        assert_eq!(
            mix.mass_fractions_of(&[(Species::N2, 1.0)]).unwrap(),
            vec![0.0, 1.0]
        );
    }

    #[test]
    fn trace_species_diffusivity_is_binary_limit() {
        let mix = GasMixture::new(&[Species::O2, Species::N2]).unwrap();
        let mut d = [0.0; 2];
        mix.diffusivities(1000.0, 1e5, &[0.0, 1.0], &mut d);
        let binary = Species::O2.binary_diffusivity(Species::N2, 1000.0, 1e5);
        assert_relative_eq!(d[0], binary, max_relative = 1e-9);
        assert_relative_eq!(d[1], binary, max_relative = 1e-9);
    }

    #[test]
    fn temperature_from_enthalpy_inverts() {
        let (mix, y) = air();
        for t in [300.0, 999.0, 1001.0, 2500.0] {
            let h = mix.enthalpy_mass(t, &y);
            assert_relative_eq!(
                mix.temperature_from_enthalpy(h, &y, 600.0).unwrap(),
                t,
                max_relative = 1e-9
            );
        }
    }

    fn composition() -> impl Strategy<Value = Vec<Real>> {
        proptest::collection::vec(0.0f64..1.0, Species::COUNT).prop_filter_map("non-zero", |v| {
            let sum: Real = v.iter().sum();
            (sum > 1e-3).then(|| v.iter().map(|x| x / sum).collect())
        })
    }

    proptest! {
        #[test]
        fn properties_do_not_depend_on_species_order(y in composition(), t in 300.0f64..3000.0, seed in 0u64..1000) {
            let forward = GasMixture::new(&Species::ALL).unwrap();
            // A permutation from the seed (Fisher–Yates with a tiny LCG).
            let mut order: Vec<usize> = (0..Species::COUNT).collect();
            let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            for i in (1..order.len()).rev() {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                order.swap(i, (state >> 33) as usize % (i + 1));
            }
            let species: Vec<Species> = order.iter().map(|&i| Species::ALL[i]).collect();
            let y_perm: Vec<Real> = order.iter().map(|&i| y[i]).collect();
            let permuted = GasMixture::new(&species).unwrap();
            let rel = |a: Real, b: Real| ((a - b) / a.abs().max(1e-300)).abs();
            prop_assert!(rel(forward.molar_mass(&y), permuted.molar_mass(&y_perm)) < 1e-12);
            prop_assert!(rel(forward.cp_mass(t, &y), permuted.cp_mass(t, &y_perm)) < 1e-12);
            prop_assert!(rel(forward.enthalpy_mass(t, &y), permuted.enthalpy_mass(t, &y_perm)) < 1e-10);
            prop_assert!(rel(forward.viscosity(t, &y), permuted.viscosity(t, &y_perm)) < 1e-12);
            prop_assert!(rel(forward.thermal_conductivity(t, &y), permuted.thermal_conductivity(t, &y_perm)) < 1e-12);
            let mut d_fwd = [0.0; Species::COUNT];
            let mut d_perm = [0.0; Species::COUNT];
            forward.diffusivities(t, 1e5, &y, &mut d_fwd);
            permuted.diffusivities(t, 1e5, &y_perm, &mut d_perm);
            for (k, &i) in order.iter().enumerate() {
                prop_assert!(rel(d_fwd[i], d_perm[k]) < 1e-10);
            }
        }

        #[test]
        fn mass_and_mole_fractions_convert_both_ways(y in composition()) {
            let mix = GasMixture::new(&Species::ALL).unwrap();
            let mut x = [0.0; Species::COUNT];
            let mut back = [0.0; Species::COUNT];
            mix.mole_fractions(&y, &mut x);
            let x_sum: Real = x.iter().sum();
            prop_assert!((x_sum - 1.0).abs() < 1e-12);
            mix.mass_fractions_from_mole(&x, &mut back);
            for (a, b) in y.iter().zip(&back) {
                prop_assert!((a - b).abs() < 1e-12);
            }
        }

        #[test]
        fn mixture_dh_dt_equals_cp(y in composition(), t in 300.0f64..3000.0) {
            let mix = GasMixture::new(&Species::ALL).unwrap();
            let dt = 1e-3;
            let numeric = (mix.enthalpy_mass(t + dt, &y) - mix.enthalpy_mass(t - dt, &y)) / (2.0 * dt);
            let cp = mix.cp_mass(t, &y);
            prop_assert!((numeric - cp).abs() / cp < 2e-4);
        }
    }
}
