//! Conduction through the contact spot of two touching particles.
//!
//! Batchelor & O'Brien (1977), "Thermal or electrical conduction through a granular material",
//! *Proc. R. Soc. Lond. A* 355, 313–333: for two spheres of conductivity k_s touching over a
//! circle of radius a small compared with the spheres, the constriction conductance of the
//! contact is H = 2 k_s a (W/K). For two different solids the effective conductivity is the
//! harmonic mean k_eff = 2 k₁ k₂/(k₁ + k₂) (as in MFiX `des_thermo_cond_mod.f`, `K_eff`, and
//! LIGGGHTS `fix heat/gran/conduction`, which writes 4 k₁k₂/(k₁+k₂)·a). Hence
//!
//! ```text
//! Q₁ = 2 k_eff a (T₂ − T₁)     into particle 1,  Q₂ = −Q₁.
//! ```
//!
//! The contact radius comes from the DEM overlap δ = R₁ + R₂ − D, either as the radius of the
//! circle where the two sphere surfaces intersect (what MFiX and LIGGGHTS use) or from Hertz
//! theory, a = √(R* δ) with R* = R₁R₂/(R₁+R₂) (Johnson, *Contact Mechanics*, 1985). Soft DEM
//! springs inflate δ; MFiX optionally corrects it with the ratio of real to simulated Young's
//! moduli — that correction is left to the caller (pass a corrected centre distance).

use super::check_pair;
use crate::CouplingError;
use xdem_core::{Real, validate};

/// How the contact radius a follows from the overlap.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum ContactRadiusModel {
    /// Radius of the circle where the two sphere surfaces intersect (law of cosines).
    #[default]
    Geometric,
    /// Hertz: a = √(R* δ), R* = R₁R₂/(R₁+R₂).
    Hertz,
}

/// The harmonic-mean effective conductivity 2 k₁ k₂ / (k₁ + k₂), W/(m K).
pub fn harmonic_mean_conductivity(
    conductivity_1: Real,
    conductivity_2: Real,
) -> Result<Real, CouplingError> {
    validate::positive("conductivity_1", conductivity_1)?;
    validate::positive("conductivity_2", conductivity_2)?;
    Ok(2.0 * conductivity_1 * conductivity_2 / (conductivity_1 + conductivity_2))
}

/// The contact radius a (m) of spheres of radii `radius_1`, `radius_2` (m) whose centres are
/// `centre_distance` (m) apart; 0 when they do not overlap.
pub fn contact_radius(
    model: ContactRadiusModel,
    radius_1: Real,
    radius_2: Real,
    centre_distance: Real,
) -> Result<Real, CouplingError> {
    check_pair(radius_1, radius_2, centre_distance)?;
    let overlap = radius_1 + radius_2 - centre_distance;
    if overlap <= 0.0 {
        return Ok(0.0);
    }
    Ok(match model {
        ContactRadiusModel::Hertz => (radius_1 * radius_2 / (radius_1 + radius_2) * overlap).sqrt(),
        ContactRadiusModel::Geometric => {
            intersection_circle_radius(radius_1, radius_2, centre_distance).unwrap_or(0.0)
        }
    })
}

/// The radius of the circle in which spheres of radii `r1` and `r2` with centres `distance`
/// apart intersect, or `None` when the surfaces do not intersect. Heron-type form
/// a = √((D+r1+r2)(D+r1−r2)(D−r1+r2)(r1+r2−D)) / (2D), free of the acos of the law of cosines.
pub(crate) fn intersection_circle_radius(r1: Real, r2: Real, distance: Real) -> Option<Real> {
    // Ordered so that swapping the two spheres gives the same bits.
    let (r1, r2) = (r1.min(r2), r1.max(r2));
    let product =
        (distance + r1 + r2) * (distance + r1 - r2) * (distance - r1 + r2) * (r1 + r2 - distance);
    if product > 0.0 {
        Some(product.sqrt() / (2.0 * distance))
    } else {
        None
    }
}

/// Batchelor–O'Brien contact conductance H = 2 k_eff a (W/K) for conductivities k₁, k₂
/// (W/(m K)) and contact radius a (m).
pub fn contact_conductance(
    conductivity_1: Real,
    conductivity_2: Real,
    contact_radius: Real,
) -> Result<Real, CouplingError> {
    validate::non_negative("contact_radius", contact_radius)?;
    Ok(2.0 * harmonic_mean_conductivity(conductivity_1, conductivity_2)? * contact_radius)
}

/// Heat flow (W) into particle 1 through the contact, H (T₂ − T₁). Particle 2 receives the
/// exact negative.
pub fn contact_conduction(
    conductance: Real,
    temperature_1: Real,
    temperature_2: Real,
) -> Result<Real, CouplingError> {
    validate::non_negative("conductance", conductance)?;
    validate::positive("temperature_1", temperature_1)?;
    validate::positive("temperature_2", temperature_2)?;
    Ok(conductance * (temperature_2 - temperature_1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn contact_radius_models() {
        let r = 0.01;
        let overlap = 1e-4;
        let geometric =
            contact_radius(ContactRadiusModel::Geometric, r, r, 2.0 * r - overlap).unwrap();
        // Equal spheres: each cap has height δ/2, a² = 2R(δ/2) − (δ/2)².
        assert_relative_eq!(
            geometric,
            (r * overlap - overlap * overlap / 4.0).sqrt(),
            max_relative = 1e-12
        );
        let hertz = contact_radius(ContactRadiusModel::Hertz, r, r, 2.0 * r - overlap).unwrap();
        assert_relative_eq!(hertz, (r / 2.0 * overlap).sqrt(), max_relative = 1e-14);
        assert_eq!(
            contact_radius(ContactRadiusModel::Hertz, r, r, 2.0 * r).unwrap(),
            0.0
        );
        // Unequal spheres against the law of cosines (MFiX's RADIUS).
        let (r1, r2, d): (Real, Real, Real) = (0.01, 0.004, 0.0139);
        let beta = ((r1 * r1 - r2 * r2 + d * d) / (2.0 * r1 * d)).acos();
        assert_relative_eq!(
            contact_radius(ContactRadiusModel::Geometric, r1, r2, d).unwrap(),
            r1 * beta.sin(),
            max_relative = 1e-10
        );
    }

    #[test]
    fn harmonic_mean_and_bad_input() {
        assert_relative_eq!(harmonic_mean_conductivity(1.0, 3.0).unwrap(), 1.5);
        assert_eq!(harmonic_mean_conductivity(2.0, 2.0).unwrap(), 2.0);
        let err = contact_conductance(1.0, -1.0, 1e-3).unwrap_err();
        assert!(err.to_string().contains("conductivity_2"));
    }
}
