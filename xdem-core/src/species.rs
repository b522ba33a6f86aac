//! Gas species: molar masses, element content, NASA 7-coefficient thermodynamics and the
//! kinetic-theory data behind the transport properties.
//!
//! Thermodynamic data are the GRI-Mech 3.0 NASA polynomials (two ranges, common temperature
//! 1000 K), valid 300–3000 K and beyond. Outside the fitted range cp is held at its value at the
//! range end and h, s are continued consistently (dh/dT = cp, ds/dT = cp/T), so property
//! evaluation never fails during a Newton iteration that overshoots.
//!
//! Transport data:
//! - viscosity: Sutherland's law per species, μ = μ_ref (T/T_ref)^{3/2} (T_ref + S)/(T + S),
//!   constants from F. M. White, *Viscous Fluid Flow*, 3rd ed. (2006), Table 1-2 (CH4 and H2O,
//!   not in that table, from the same form fitted to their tabulated viscosities, see
//!   [`Species::sutherland`]);
//! - thermal conductivity: Eucken's relation λ = μ (c_p + 5/4 R/M);
//! - binary diffusivity: Fuller–Schettler–Giddings with the diffusion volumes of Poling,
//!   Prausnitz & O'Connell, *The Properties of Gases and Liquids*, 5th ed., Table 11-1.

use crate::Real;
use crate::constants::{GAS_CONSTANT, REFERENCE_TEMPERATURE};
use crate::error::CoreError;

/// The gas species xdem knows. The set covers air, coke combustion and gasification
/// (C + ½O₂ → CO, C + CO₂ → 2CO, C + H₂O → CO + H₂) and methane.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum Species {
    /// Oxygen, O₂.
    O2,
    /// Nitrogen, N₂.
    N2,
    /// Carbon monoxide, CO.
    CO,
    /// Carbon dioxide, CO₂.
    CO2,
    /// Water vapour, H₂O.
    H2O,
    /// Hydrogen, H₂.
    H2,
    /// Methane, CH₄.
    CH4,
    /// Argon, Ar.
    Ar,
}

/// Chemical elements tracked in conservation ledgers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Element {
    /// Carbon.
    C,
    /// Hydrogen.
    H,
    /// Oxygen.
    O,
    /// Nitrogen.
    N,
    /// Argon.
    Ar,
}

impl Element {
    /// All tracked elements, in ledger order.
    pub const ALL: [Element; 5] = [Element::C, Element::H, Element::O, Element::N, Element::Ar];

    /// Atomic mass, kg/mol (IUPAC conventional values).
    pub const fn atomic_mass(self) -> Real {
        match self {
            Element::C => 12.011e-3,
            Element::H => 1.008e-3,
            Element::O => 15.999e-3,
            Element::N => 14.007e-3,
            Element::Ar => 39.948e-3,
        }
    }
}

/// NASA 7-coefficient polynomial in two temperature ranges:
/// cp/R = a0 + a1 T + a2 T² + a3 T³ + a4 T⁴,
/// h/(RT) = a0 + a1 T/2 + a2 T²/3 + a3 T³/4 + a4 T⁴/5 + a5/T,
/// s/R = a0 ln T + a1 T + a2 T²/2 + a3 T³/3 + a4 T⁴/4 + a6.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Nasa7 {
    /// Lowest temperature of the fit, K.
    pub t_low: Real,
    /// Temperature where the two ranges meet, K.
    pub t_mid: Real,
    /// Highest temperature of the fit, K.
    pub t_high: Real,
    /// Coefficients for `t_low ≤ T ≤ t_mid`.
    pub low: [Real; 7],
    /// Coefficients for `t_mid < T ≤ t_high`.
    pub high: [Real; 7],
}

impl Nasa7 {
    fn coefficients(&self, t: Real) -> &[Real; 7] {
        if t <= self.t_mid {
            &self.low
        } else {
            &self.high
        }
    }

    fn cp_over_r_raw(&self, t: Real) -> Real {
        let a = self.coefficients(t);
        a[0] + t * (a[1] + t * (a[2] + t * (a[3] + t * a[4])))
    }

    fn h_over_r_raw(&self, t: Real) -> Real {
        let a = self.coefficients(t);
        t * (a[0] + t * (a[1] / 2.0 + t * (a[2] / 3.0 + t * (a[3] / 4.0 + t * a[4] / 5.0)))) + a[5]
    }

    fn s_over_r_raw(&self, t: Real) -> Real {
        let a = self.coefficients(t);
        a[0] * t.ln() + t * (a[1] + t * (a[2] / 2.0 + t * (a[3] / 3.0 + t * a[4] / 4.0))) + a[6]
    }

    fn clamp(&self, t: Real) -> Real {
        t.clamp(self.t_low, self.t_high)
    }

    /// [`Nasa7::h_over_r`] (K) and [`Nasa7::cp_over_r`] at `t` (K) together, the same values
    /// to the bit, with the range chosen and cp/R evaluated once for both (h/R continues with
    /// cp/R beyond the fit).
    #[inline]
    pub fn h_and_cp_over_r(&self, t: Real) -> (Real, Real) {
        let tc = self.clamp(t);
        let cp = self.cp_over_r_raw(tc);
        (self.h_over_r_raw(tc) + cp * (t - tc), cp)
    }

    /// Dimensionless heat capacity cp/R at temperature `t` (K).
    pub fn cp_over_r(&self, t: Real) -> Real {
        self.cp_over_r_raw(self.clamp(t))
    }

    /// h/R in kelvin (absolute enthalpy including formation, divided by R).
    pub fn h_over_r(&self, t: Real) -> Real {
        let tc = self.clamp(t);
        self.h_over_r_raw(tc) + self.cp_over_r_raw(tc) * (t - tc)
    }

    /// s/R at the standard pressure.
    pub fn s_over_r(&self, t: Real) -> Real {
        let tc = self.clamp(t);
        self.s_over_r_raw(tc) + self.cp_over_r_raw(tc) * (t / tc).ln()
    }
}

/// Sutherland's law constants: μ = μ_ref (T/T_ref)^{3/2} (T_ref + S)/(T + S).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sutherland {
    /// Viscosity at the reference temperature, Pa s.
    pub mu_ref: Real,
    /// Reference temperature, K.
    pub t_ref: Real,
    /// Sutherland temperature S, K.
    pub s: Real,
}

impl Sutherland {
    /// Dynamic viscosity at `t` kelvin, Pa s.
    pub fn viscosity(&self, t: Real) -> Real {
        self.mu_ref * (t / self.t_ref).powf(1.5) * (self.t_ref + self.s) / (t + self.s)
    }
}

impl Species {
    /// Number of species xdem knows.
    pub const COUNT: usize = 8;
    /// Every species, in declaration order.
    pub const ALL: [Species; Species::COUNT] = [
        Species::O2,
        Species::N2,
        Species::CO,
        Species::CO2,
        Species::H2O,
        Species::H2,
        Species::CH4,
        Species::Ar,
    ];

    /// Conventional formula, e.g. `"CO2"`.
    pub fn name(self) -> &'static str {
        match self {
            Species::O2 => "O2",
            Species::N2 => "N2",
            Species::CO => "CO",
            Species::CO2 => "CO2",
            Species::H2O => "H2O",
            Species::H2 => "H2",
            Species::CH4 => "CH4",
            Species::Ar => "Ar",
        }
    }

    /// Looks a species up by formula (case-insensitive: `"co2"`, `"CO2"`, `"AR"`).
    ///
    /// # Errors
    /// [`CoreError::UnknownSpecies`] for a name xdem does not know.
    pub fn from_name(name: &str) -> Result<Species, CoreError> {
        Species::ALL
            .into_iter()
            .find(|s| s.name().eq_ignore_ascii_case(name.trim()))
            .ok_or_else(|| CoreError::UnknownSpecies(name.to_string()))
    }

    /// Atoms of `element` in one molecule.
    pub const fn atoms(self, element: Element) -> u32 {
        use Element as E;
        match (self, element) {
            (Species::O2, E::O) => 2,
            (Species::N2, E::N) => 2,
            (Species::CO, E::C) | (Species::CO, E::O) => 1,
            (Species::CO2, E::C) => 1,
            (Species::CO2, E::O) => 2,
            (Species::H2O, E::H) => 2,
            (Species::H2O, E::O) => 1,
            (Species::H2, E::H) => 2,
            (Species::CH4, E::C) => 1,
            (Species::CH4, E::H) => 4,
            (Species::Ar, E::Ar) => 1,
            _ => 0,
        }
    }

    /// Molar mass, kg/mol, summed from the atomic masses (once, at compile time).
    #[inline]
    pub fn molar_mass(self) -> Real {
        MOLAR_MASSES[self as usize]
    }

    /// Mass fraction of `element` in this species, kg element per kg species.
    pub fn element_mass_fraction(self, element: Element) -> Real {
        self.atoms(element) as Real * element.atomic_mass() / self.molar_mass()
    }

    /// Specific gas constant R/M, J/(kg K) (divided once, at compile time).
    #[inline]
    pub fn gas_constant(self) -> Real {
        GAS_CONSTANTS[self as usize]
    }

    /// GRI-Mech 3.0 NASA 7-coefficient polynomial of this species.
    pub fn nasa7(self) -> &'static Nasa7 {
        match self {
            Species::O2 => &O2_NASA,
            Species::N2 => &N2_NASA,
            Species::CO => &CO_NASA,
            Species::CO2 => &CO2_NASA,
            Species::H2O => &H2O_NASA,
            Species::H2 => &H2_NASA,
            Species::CH4 => &CH4_NASA,
            Species::Ar => &AR_NASA,
        }
    }

    /// Molar heat capacity at constant pressure, J/(mol K).
    pub fn cp_molar(self, t: Real) -> Real {
        GAS_CONSTANT * self.nasa7().cp_over_r(t)
    }

    /// Molar enthalpy (formation enthalpy at 298.15 K included), J/mol.
    pub fn enthalpy_molar(self, t: Real) -> Real {
        GAS_CONSTANT * self.nasa7().h_over_r(t)
    }

    /// Sensible molar enthalpy h(T) − h(298.15 K), J/mol.
    pub fn sensible_enthalpy_molar(self, t: Real) -> Real {
        self.enthalpy_molar(t) - self.enthalpy_molar(REFERENCE_TEMPERATURE)
    }

    /// Molar entropy at the standard pressure (1 bar), J/(mol K).
    pub fn entropy_molar(self, t: Real) -> Real {
        GAS_CONSTANT * self.nasa7().s_over_r(t)
    }

    /// Mass-specific heat capacity at constant pressure, J/(kg K).
    pub fn cp_mass(self, t: Real) -> Real {
        self.cp_molar(t) / self.molar_mass()
    }

    /// Mass-specific enthalpy (formation included), J/kg.
    pub fn enthalpy_mass(self, t: Real) -> Real {
        self.enthalpy_molar(t) / self.molar_mass()
    }

    /// [`Species::enthalpy_mass`] (J/kg) and [`Species::cp_mass`] (J/(kg K)) at `t` (K)
    /// together, the same values to the bit, from one evaluation of the polynomial's cp/R.
    #[inline]
    pub fn enthalpy_and_cp_mass(self, t: Real) -> (Real, Real) {
        let (h, cp) = self.nasa7().h_and_cp_over_r(t);
        let m = self.molar_mass();
        (GAS_CONSTANT * h / m, GAS_CONSTANT * cp / m)
    }

    /// Sutherland constants of this species.
    ///
    /// White's Table 1-2 for O₂, N₂, CO, CO₂, H₂ and Ar. CH₄: μ = 1.024e-5 Pa s at 273 K with
    /// S = 164 K; H₂O vapour: μ = 1.12e-5 Pa s at 350 K with S = 1064 K (the form used for steam in
    /// the combustion literature). These two are less accurate (±5 %) than White's entries.
    pub fn sutherland(self) -> Sutherland {
        let (mu_ref, t_ref, s) = match self {
            Species::O2 => (1.919e-5, 273.0, 139.0),
            Species::N2 => (1.663e-5, 273.0, 107.0),
            Species::CO => (1.657e-5, 273.0, 136.0),
            Species::CO2 => (1.370e-5, 273.0, 222.0),
            Species::H2 => (8.411e-6, 273.0, 97.0),
            Species::Ar => (2.125e-5, 273.0, 114.0),
            Species::CH4 => (1.024e-5, 273.0, 164.0),
            Species::H2O => (1.12e-5, 350.0, 1064.0),
        };
        Sutherland { mu_ref, t_ref, s }
    }

    /// Dynamic viscosity of the pure gas, Pa s (Sutherland).
    pub fn viscosity(self, t: Real) -> Real {
        self.sutherland().viscosity(t)
    }

    /// Thermal conductivity of the pure gas, W/(m K), by Eucken's relation λ = μ (c_p + 5/4 R/M).
    pub fn thermal_conductivity(self, t: Real) -> Real {
        self.eucken_conductivity(self.viscosity(t), t)
    }

    /// Eucken's λ = μ (c_p + 5/4 R/M), W/(m K), for this gas's viscosity `viscosity` (Pa s) at
    /// `t` (K).
    pub fn eucken_conductivity(self, viscosity: Real, t: Real) -> Real {
        viscosity * (self.cp_mass(t) + 1.25 * self.gas_constant())
    }

    /// Fuller diffusion volume Σv, dimensionless (cm³/mol scale in the correlation).
    pub fn diffusion_volume(self) -> Real {
        match self {
            Species::O2 => 16.3,
            Species::N2 => 18.5,
            Species::CO => 18.0,
            Species::CO2 => 26.7,
            Species::H2O => 13.1,
            Species::H2 => 6.12,
            Species::Ar => 16.2,
            // From the atomic increments C 15.9, H 2.31.
            Species::CH4 => 15.9 + 4.0 * 2.31,
        }
    }

    /// Binary diffusion coefficient of `self` in `other`, m²/s, at `t` kelvin and `p` pascal
    /// (Fuller–Schettler–Giddings).
    pub fn binary_diffusivity(self, other: Species, t: Real, p: Real) -> Real {
        self.diffusivity_prefactor(other) * t.powf(1.75) / p
    }

    /// The temperature- and pressure-free part A of the Fuller correlation, D = A T^1.75 / p,
    /// in m² Pa/(s K^1.75). Mixtures cache it per species pair.
    pub fn diffusivity_prefactor(self, other: Species) -> Real {
        let ma = self.molar_mass() * 1e3;
        let mb = other.molar_mass() * 1e3;
        let mab = 2.0 / (1.0 / ma + 1.0 / mb);
        let va = self.diffusion_volume().cbrt();
        let vb = other.diffusion_volume().cbrt();
        // Poling Eq. 11-4.1: D [cm²/s] = 0.00143 T^1.75 / (p[bar] M_AB^½ (Σv_A^⅓ + Σv_B^⅓)²);
        // the factor 10 converts cm²/s·bar to m²/s·Pa (1e-4 · 1e5).
        0.00143 * 10.0 / (mab.sqrt() * (va + vb).powi(2))
    }
}

/// Molar mass of `species`, kg/mol: Σ_e atoms × atomic mass in the order of [`Element::ALL`],
/// summed from −0.0 as `Iterator::sum` does (the formula the tables below are built with).
const fn molar_mass_from_atoms(species: Species) -> Real {
    let mut sum = -0.0;
    let mut k = 0;
    while k < Element::ALL.len() {
        let e = Element::ALL[k];
        sum += species.atoms(e) as Real * e.atomic_mass();
        k += 1;
    }
    sum
}

/// [`molar_mass_from_atoms`] of every species, indexed by declaration order.
const MOLAR_MASSES: [Real; Species::COUNT] = {
    let mut m = [0.0; Species::COUNT];
    let mut k = 0;
    while k < Species::COUNT {
        m[k] = molar_mass_from_atoms(Species::ALL[k]);
        k += 1;
    }
    m
};

/// R/M of every species, J/(kg K), indexed by declaration order.
const GAS_CONSTANTS: [Real; Species::COUNT] = {
    let mut r = [0.0; Species::COUNT];
    let mut k = 0;
    while k < Species::COUNT {
        r[k] = GAS_CONSTANT / MOLAR_MASSES[k];
        k += 1;
    }
    r
};

impl std::fmt::Display for Species {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Species {
    type Err = CoreError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Species::from_name(s)
    }
}

// GRI-Mech 3.0 thermodynamic data (gri30_thermo.dat).
const O2_NASA: Nasa7 = Nasa7 {
    t_low: 200.0,
    t_mid: 1000.0,
    t_high: 3500.0,
    low: [
        3.78245636,
        -2.99673416e-03,
        9.84730201e-06,
        -9.68129509e-09,
        3.24372837e-12,
        -1063.94356,
        3.65767573,
    ],
    high: [
        3.28253784,
        1.48308754e-03,
        -7.57966669e-07,
        2.09470555e-10,
        -2.16717794e-14,
        -1088.45772,
        5.45323129,
    ],
};
const N2_NASA: Nasa7 = Nasa7 {
    t_low: 300.0,
    t_mid: 1000.0,
    t_high: 5000.0,
    low: [
        3.298677,
        1.4082404e-03,
        -3.963222e-06,
        5.641515e-09,
        -2.444854e-12,
        -1020.8999,
        3.950372,
    ],
    high: [
        2.92664,
        1.4879768e-03,
        -5.68476e-07,
        1.0097038e-10,
        -6.753351e-15,
        -922.7977,
        5.980528,
    ],
};
const CO_NASA: Nasa7 = Nasa7 {
    t_low: 200.0,
    t_mid: 1000.0,
    t_high: 3500.0,
    low: [
        3.57953347,
        -6.1035368e-04,
        1.01681433e-06,
        9.07005884e-10,
        -9.04424499e-13,
        -1.4344086e+04,
        3.50840928,
    ],
    high: [
        2.71518561,
        2.06252743e-03,
        -9.98825771e-07,
        2.30053008e-10,
        -2.03647716e-14,
        -1.41518724e+04,
        7.81868772,
    ],
};
const CO2_NASA: Nasa7 = Nasa7 {
    t_low: 200.0,
    t_mid: 1000.0,
    t_high: 3500.0,
    low: [
        2.35677352,
        8.98459677e-03,
        -7.12356269e-06,
        2.45919022e-09,
        -1.43699548e-13,
        -4.83719697e+04,
        9.90105222,
    ],
    high: [
        3.85746029,
        4.41437026e-03,
        -2.21481404e-06,
        5.23490188e-10,
        -4.72084164e-14,
        -4.8759166e+04,
        2.27163806,
    ],
};
const H2O_NASA: Nasa7 = Nasa7 {
    t_low: 200.0,
    t_mid: 1000.0,
    t_high: 3500.0,
    low: [
        4.19864056,
        -2.0364341e-03,
        6.52040211e-06,
        -5.48797062e-09,
        1.77197817e-12,
        -3.02937267e+04,
        -0.849032208,
    ],
    high: [
        3.03399249,
        2.17691804e-03,
        -1.64072518e-07,
        -9.7041987e-11,
        1.68200992e-14,
        -3.00042971e+04,
        4.9667701,
    ],
};
const H2_NASA: Nasa7 = Nasa7 {
    t_low: 200.0,
    t_mid: 1000.0,
    t_high: 3500.0,
    low: [
        2.34433112,
        7.98052075e-03,
        -1.9478151e-05,
        2.01572094e-08,
        -7.37611761e-12,
        -917.935173,
        0.683010238,
    ],
    high: [
        3.3372792,
        -4.94024731e-05,
        4.99456778e-07,
        -1.79566394e-10,
        2.00255376e-14,
        -950.158922,
        -3.20502331,
    ],
};
const CH4_NASA: Nasa7 = Nasa7 {
    t_low: 200.0,
    t_mid: 1000.0,
    t_high: 3500.0,
    low: [
        5.14987613,
        -0.0136709788,
        4.91800599e-05,
        -4.84743026e-08,
        1.66693956e-11,
        -1.02466476e+04,
        -4.64130376,
    ],
    high: [
        0.074851495,
        0.0133909467,
        -5.73285809e-06,
        1.22292535e-09,
        -1.0181523e-13,
        -9468.34459,
        18.437318,
    ],
};
const AR_NASA: Nasa7 = Nasa7 {
    t_low: 300.0,
    t_mid: 1000.0,
    t_high: 5000.0,
    low: [2.5, 0.0, 0.0, 0.0, 0.0, -745.375, 4.366],
    high: [2.5, 0.0, 0.0, 0.0, 0.0, -745.375, 4.366],
};

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    /// One JANAF row: temperature (K), cp (J/(mol K)), H°(T) − H°(298.15 K) (kJ/mol).
    type JanafRow = (Real, Real, Real);

    /// NIST-JANAF Thermochemical Tables, 4th ed. (Chase 1998) at 300, 1000 and 2000 K.
    const JANAF: [(Species, [JanafRow; 3]); 4] = [
        (
            Species::N2,
            [
                (300.0, 29.125, 0.054),
                (1000.0, 32.697, 21.463),
                (2000.0, 36.011, 56.137),
            ],
        ),
        (
            Species::O2,
            [
                (300.0, 29.385, 0.054),
                (1000.0, 34.870, 22.703),
                (2000.0, 37.741, 59.175),
            ],
        ),
        (
            Species::CO,
            [
                (300.0, 29.142, 0.054),
                (1000.0, 33.183, 21.686),
                (2000.0, 36.250, 56.744),
            ],
        ),
        (
            Species::CO2,
            [
                (300.0, 37.221, 0.069),
                (1000.0, 54.308, 33.397),
                (2000.0, 60.350, 91.439),
            ],
        ),
    ];

    #[test]
    fn cp_matches_janaf_within_half_a_percent() {
        for (s, rows) in JANAF {
            for (t, cp, _) in rows {
                let got = s.cp_molar(t);
                assert!(
                    ((got - cp) / cp).abs() < 5e-3,
                    "{s} cp({t}) = {got}, JANAF {cp}"
                );
            }
        }
    }

    #[test]
    fn enthalpy_matches_janaf() {
        for (s, rows) in JANAF {
            for (t, _, dh_kj) in rows {
                let got = s.sensible_enthalpy_molar(t);
                let want = dh_kj * 1e3;
                if t < 301.0 {
                    // JANAF gives 3 decimals in kJ/mol: at 300 K the difference is ~54 J/mol, so
                    // compare to the table's resolution (1 J/mol) instead of 0.5 %.
                    assert!(
                        (got - want).abs() < 1.0,
                        "{s} dh({t}) = {got}, JANAF {want}"
                    );
                } else {
                    assert!(
                        ((got - want) / want).abs() < 5e-3,
                        "{s} dh({t}) = {got}, JANAF {want}"
                    );
                }
            }
        }
        // Absolute enthalpies of the carbon oxides include their formation enthalpies
        // (JANAF: CO −110.527 kJ/mol, CO2 −393.522 kJ/mol at 298.15 K).
        for (s, hf) in [(Species::CO, -110.527e3), (Species::CO2, -393.522e3)] {
            let h1000 = s.enthalpy_molar(1000.0);
            let want = hf + if s == Species::CO { 21.686e3 } else { 33.397e3 };
            assert!(
                ((h1000 - want) / want).abs() < 5e-3,
                "{s}: {h1000} vs {want}"
            );
        }
    }

    #[test]
    fn molar_masses() {
        assert_relative_eq!(Species::O2.molar_mass(), 31.998e-3, max_relative = 1e-9);
        assert_relative_eq!(Species::CO2.molar_mass(), 44.009e-3, max_relative = 1e-9);
        assert_relative_eq!(Species::H2O.molar_mass(), 18.015e-3, max_relative = 1e-9);
    }

    #[test]
    fn names_round_trip() {
        for s in Species::ALL {
            assert_eq!(Species::from_name(s.name()).unwrap(), s);
            assert_eq!(s.name().to_lowercase().parse::<Species>().unwrap(), s);
        }
        assert_eq!(
            Species::from_name("Xe"),
            Err(CoreError::UnknownSpecies("Xe".into()))
        );
    }

    #[test]
    fn diffusivity_of_co2_in_n2() {
        // Poling et al. quote D(CO2–N2) = 0.16 cm²/s at 298 K, 1 atm (Table 11-2, ±5 %).
        let d = Species::CO2.binary_diffusivity(Species::N2, 298.0, 101_325.0);
        assert!((d - 0.165e-4).abs() / 0.165e-4 < 0.06, "D = {d}");
        assert_relative_eq!(
            d,
            Species::N2.binary_diffusivity(Species::CO2, 298.0, 101_325.0),
            max_relative = 1e-14
        );
    }

    /// The compile-time tables hold what the formulas give at run time, to the bit.
    #[test]
    fn tabulated_molar_masses_and_gas_constants_are_the_formulas() {
        for (k, s) in Species::ALL.into_iter().enumerate() {
            assert_eq!(s as usize, k, "declaration order indexes the tables");
            let atoms: Vec<(u32, Real)> = Element::ALL
                .iter()
                .map(|&e| (std::hint::black_box(s.atoms(e)), e.atomic_mass()))
                .collect();
            let m: Real = atoms.iter().map(|&(n, a)| n as Real * a).sum();
            assert_eq!(s.molar_mass().to_bits(), m.to_bits(), "{s}");
            let r = std::hint::black_box(GAS_CONSTANT) / m;
            assert_eq!(s.gas_constant().to_bits(), r.to_bits(), "{s}");
        }
    }

    proptest! {
        #[test]
        fn enthalpy_and_cp_together_are_those_apart_to_the_bit(
            si in 0usize..Species::COUNT,
            t in prop_oneof![100.0f64..6000.0, Just(1000.0), Just(300.0), Just(3500.0)],
        ) {
            let s = Species::ALL[si];
            let (h, cp) = s.nasa7().h_and_cp_over_r(t);
            prop_assert_eq!(h.to_bits(), s.nasa7().h_over_r(t).to_bits());
            prop_assert_eq!(cp.to_bits(), s.nasa7().cp_over_r(t).to_bits());
            let (h, cp) = s.enthalpy_and_cp_mass(t);
            prop_assert_eq!(h.to_bits(), s.enthalpy_mass(t).to_bits());
            prop_assert_eq!(cp.to_bits(), s.cp_mass(t).to_bits());
        }

        #[test]
        fn dh_dt_equals_cp(si in 0usize..Species::COUNT, t in 250.0f64..3400.0) {
            let s = Species::ALL[si];
            let dt = 1e-3;
            let numeric = (s.enthalpy_molar(t + dt) - s.enthalpy_molar(t - dt)) / (2.0 * dt);
            let cp = s.cp_molar(t);
            // Central difference error plus the 1000 K seam, where the fits join to ~1e-4.
            prop_assert!((numeric - cp).abs() / cp < 2e-4, "{} at {}: {} vs {}", s, t, numeric, cp);
        }

        #[test]
        fn extrapolation_stays_consistent(si in 0usize..Species::COUNT, t in 3600.0f64..6000.0) {
            let s = Species::ALL[si];
            let dt = 1e-2;
            let numeric = (s.enthalpy_molar(t + dt) - s.enthalpy_molar(t - dt)) / (2.0 * dt);
            prop_assert!((numeric - s.cp_molar(t)).abs() / s.cp_molar(t) < 1e-6);
            let ds = (s.entropy_molar(t + dt) - s.entropy_molar(t - dt)) / (2.0 * dt);
            prop_assert!((ds - s.cp_molar(t) / t).abs() / (s.cp_molar(t) / t) < 1e-6);
        }
    }
}
