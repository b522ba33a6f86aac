//! All heat exchanged by one pair of neighbouring particles, for the contact list of the DEM
//! (or the fixed contact list of a static bed).
//!
//! Evaluate [`pair_heat`] once per pair, add [`PairHeat::total`] to the first particle's surface
//! heat and subtract it from the second's: the pair then conserves energy to round-off whatever
//! the evaluation order.

use super::{
    ContactRadiusModel, FluidLens, contact_conductance, contact_radius, fluid_gap_conductance,
    neighbour_radiation,
};
use crate::CouplingError;
use xdem_core::{Real, validate};

/// Which inter-particle mechanisms to evaluate, and how.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PairHeatParams {
    /// Contact radius from the overlap (default [`ContactRadiusModel::Geometric`]).
    pub contact_radius: ContactRadiusModel,
    /// Particle–fluid–particle conduction through the gas lens; `None` switches it off (vacuum).
    /// Default: `Some(FluidLens::default())`.
    pub fluid_lens: Option<FluidLens>,
    /// Whether to evaluate grey-body radiation between the two particles. Default `true`.
    pub radiation: bool,
}

impl Default for PairHeatParams {
    fn default() -> Self {
        Self {
            contact_radius: ContactRadiusModel::Geometric,
            fluid_lens: Some(FluidLens::default()),
            radiation: true,
        }
    }
}

/// The surface state of one particle of the pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceState {
    /// Radius, m.
    pub radius: Real,
    /// Thermal conductivity of the solid near the surface, W/(m K).
    pub conductivity: Real,
    /// Surface emissivity, in (0, 1].
    pub emissivity: Real,
    /// Surface temperature T_R (paper Eq. 11), K.
    pub temperature: Real,
}

/// Heat flows (W) into the first particle of a pair, by mechanism.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PairHeat {
    /// Conduction through the contact spot, W.
    pub contact: Real,
    /// Conduction through the gas lens, W.
    pub fluid_gap: Real,
    /// Radiation, W.
    pub radiation: Real,
}

impl PairHeat {
    /// The sum of the three mechanisms, W.
    pub fn total(&self) -> Real {
        self.contact + self.fluid_gap + self.radiation
    }
}

/// Heat flows into `first` from `second` (centres `centre_distance` m apart) through gas of
/// conductivity `gas_conductivity` (W/(m K); unused when the fluid lens is off).
pub fn pair_heat(
    params: &PairHeatParams,
    first: &SurfaceState,
    second: &SurfaceState,
    centre_distance: Real,
    gas_conductivity: Real,
) -> Result<PairHeat, CouplingError> {
    validate::positive("first.temperature", first.temperature)?;
    validate::positive("second.temperature", second.temperature)?;
    let temperature_difference = second.temperature - first.temperature;
    let a = contact_radius(
        params.contact_radius,
        first.radius,
        second.radius,
        centre_distance,
    )?;
    let contact = if a > 0.0 {
        contact_conductance(first.conductivity, second.conductivity, a)? * temperature_difference
    } else {
        0.0
    };
    let fluid_gap = match &params.fluid_lens {
        Some(lens) => {
            fluid_gap_conductance(
                lens,
                first.radius,
                second.radius,
                centre_distance,
                gas_conductivity,
            )? * temperature_difference
        }
        None => 0.0,
    };
    let radiation = if params.radiation {
        neighbour_radiation(
            first.radius,
            second.radius,
            centre_distance,
            first.emissivity,
            second.emissivity,
            first.temperature,
            second.temperature,
        )?
    } else {
        0.0
    };
    Ok(PairHeat {
        contact,
        fluid_gap,
        radiation,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn coke(radius: Real, temperature: Real) -> SurfaceState {
        SurfaceState {
            radius,
            conductivity: 1.0,
            emissivity: 0.9,
            temperature,
        }
    }

    #[test]
    fn components_and_swap() {
        let params = PairHeatParams::default();
        let (a, b) = (coke(0.01, 900.0), coke(0.008, 1200.0));
        let distance = 0.018 - 2e-5;
        let ab = pair_heat(&params, &a, &b, distance, 0.07).unwrap();
        let ba = pair_heat(&params, &b, &a, distance, 0.07).unwrap();
        assert!(ab.contact > 0.0 && ab.fluid_gap > 0.0 && ab.radiation > 0.0);
        assert_eq!(ab.contact, -ba.contact);
        assert_eq!(ab.fluid_gap, -ba.fluid_gap);
        assert_eq!(ab.radiation, -ba.radiation);
        let vacuum = PairHeatParams {
            fluid_lens: None,
            radiation: false,
            ..params
        };
        let only_contact = pair_heat(&vacuum, &a, &b, distance, 0.07).unwrap();
        assert_eq!(only_contact.total(), ab.contact);
        // Apart beyond the lens: only radiation.
        let far = pair_heat(&params, &a, &b, 0.03, 0.07).unwrap();
        assert_eq!(far.contact, 0.0);
        assert_eq!(far.fluid_gap, 0.0);
        assert!(far.radiation > 0.0);
    }
}
