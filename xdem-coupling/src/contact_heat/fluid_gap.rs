//! Particle–fluid–particle conduction through the gas lens between near or touching particles.
//!
//! Rong & Horio (1999), "DEM simulation of char combustion in a fluidized bed", 2nd Int. Conf.
//! on CFD in the Minerals and Process Industries, Melbourne, 65–70; used by Zhou, Yu & Zulli,
//! *AIChE J.* 55 (2009) 868–884, and implemented in MFiX `des_thermo_cond_mod.f`
//! (`DES_CONDUCTION`), which this follows. Heat flows along lines parallel to the line of
//! centres through the gas, across the local gap between the two surfaces:
//!
//! ```text
//! H_pfp = k_f ∫_{r_in}^{r_out} 2π r dr / max(D − √(R₁² − r²) − √(R₂² − r²), s_min)
//! ```
//!
//! - the gas lens is a shell of thickness c·R_large around the larger particle (MFiX `FLPC`,
//!   default c = 0.2); r_out is the radius of the circle where the lens surface cuts the smaller
//!   particle (no exchange if it does not reach it);
//! - r_in is the contact radius when the particles overlap, 0 otherwise;
//! - s_min (MFiX `DES_MIN_COND_DIST`, default 4e-10 m) keeps the integrand finite where the
//!   surfaces touch (Rong & Horio's assumption that surfaces never touch exactly).
//!
//! The part with gap ≤ s_min is integrated in closed form; the rest by Gauss–Legendre on panels
//! graded towards the steep end (fixed cost of about 500 integrand evaluations, no allocation).

use super::check_pair;
use super::contact::intersection_circle_radius;
use crate::CouplingError;
use std::f64::consts::PI;
use xdem_core::{Real, validate};

/// Parameters of the gas lens.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FluidLens {
    /// Lens thickness as a fraction c of the larger radius (MFiX `FLPC`), default 0.2.
    pub thickness_ratio: Real,
    /// Smallest gap s_min the heat crosses, m (MFiX `DES_MIN_COND_DIST`), default 4e-10.
    pub minimum_gap: Real,
}

impl Default for FluidLens {
    fn default() -> Self {
        Self {
            thickness_ratio: 0.2,
            minimum_gap: 4e-10,
        }
    }
}

/// The gap (m) between the two surfaces along the line parallel to the centre line at radial
/// distance `r` from it.
fn gap(r: Real, small: Real, large: Real, distance: Real) -> Real {
    distance - (large * large - r * r).max(0.0).sqrt() - (small * small - r * r).max(0.0).sqrt()
}

/// The particle–fluid–particle conductance H_pfp (W/K) for spheres of radii `radius_1`,
/// `radius_2` (m) with centres `centre_distance` (m) apart, in gas of conductivity
/// `gas_conductivity` (W/(m K)).
pub fn fluid_gap_conductance(
    lens: &FluidLens,
    radius_1: Real,
    radius_2: Real,
    centre_distance: Real,
    gas_conductivity: Real,
) -> Result<Real, CouplingError> {
    check_pair(radius_1, radius_2, centre_distance)?;
    validate::positive("gas_conductivity", gas_conductivity)?;
    validate::non_negative("thickness_ratio", lens.thickness_ratio)?;
    validate::positive("minimum_gap", lens.minimum_gap)?;
    let small = radius_1.min(radius_2);
    let large = radius_1.max(radius_2);
    let lens_radius = large * (1.0 + lens.thickness_ratio);
    // Where the lens surface cuts the smaller sphere; the smaller sphere may also lie wholly
    // inside the lens, then the whole facing hemisphere takes part.
    let outer = if centre_distance + small <= lens_radius {
        small
    } else {
        match intersection_circle_radius(lens_radius, small, centre_distance) {
            Some(r) => r.min(small),
            None => return Ok(0.0),
        }
    };
    let inner = if centre_distance < small + large {
        intersection_circle_radius(large, small, centre_distance)
            .unwrap_or(0.0)
            .min(outer)
    } else {
        0.0
    };
    if outer <= inner {
        return Ok(0.0);
    }
    // The gap grows with r; below r_clip it is clipped to s_min and the integrand is 2πr/s_min.
    let s_min = lens.minimum_gap;
    let clip = if gap(inner, small, large, centre_distance) >= s_min {
        inner
    } else if gap(outer, small, large, centre_distance) <= s_min {
        outer
    } else {
        let (mut lo, mut hi) = (inner, outer);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if gap(mid, small, large, centre_distance) < s_min {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    let clipped_part = PI * (clip * clip - inner * inner) / s_min;
    let integrand = |r: Real| 2.0 * PI * r / gap(r, small, large, centre_distance).max(s_min);
    let open_part = if outer > clip {
        graded_quadrature(&integrand, clip, outer)
    } else {
        0.0
    };
    Ok(gas_conductivity * (clipped_part + open_part))
}

/// Heat flow (W) into particle 1 through the gas lens, H_pfp (T₂ − T₁).
#[allow(clippy::too_many_arguments)]
pub fn fluid_gap_conduction(
    lens: &FluidLens,
    radius_1: Real,
    radius_2: Real,
    centre_distance: Real,
    gas_conductivity: Real,
    temperature_1: Real,
    temperature_2: Real,
) -> Result<Real, CouplingError> {
    validate::positive("temperature_1", temperature_1)?;
    validate::positive("temperature_2", temperature_2)?;
    let conductance =
        fluid_gap_conductance(lens, radius_1, radius_2, centre_distance, gas_conductivity)?;
    Ok(conductance * (temperature_2 - temperature_1))
}

/// Nodes of the 8-point Gauss–Legendre rule on [−1, 1] (positive half; the rule is symmetric).
const GAUSS_NODES: [Real; 4] = [
    0.183_434_642_495_649_8,
    0.525_532_409_916_329,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_3,
];
/// Weights of the 8-point Gauss–Legendre rule, matching [`GAUSS_NODES`].
const GAUSS_WEIGHTS: [Real; 4] = [
    0.362_683_783_378_362,
    0.313_706_645_877_887_3,
    0.222_381_034_453_374_5,
    0.101_228_536_290_376_3,
];

/// 8-point Gauss–Legendre on [a, b].
fn gauss_legendre(f: &impl Fn(Real) -> Real, a: Real, b: Real) -> Real {
    let half = 0.5 * (b - a);
    let middle = 0.5 * (a + b);
    let mut sum = 0.0;
    for (x, w) in GAUSS_NODES.iter().zip(GAUSS_WEIGHTS) {
        sum += w * (f(middle - half * x) + f(middle + half * x));
    }
    half * sum
}

/// ∫ f over [a, b] for an integrand that may be steep (≈ 1/(r − a)) near `a`: Gauss–Legendre on
/// panels whose widths halve towards `a` (60 levels, down to 1e-18 of the interval), plus a
/// one-point estimate of the innermost sliver. Fixed cost, no allocation, and accurate to
/// round-off for the gap integrals here because every panel is at least its own width away
/// from the steep point.
fn graded_quadrature(f: &impl Fn(Real) -> Real, a: Real, b: Real) -> Real {
    const LEVELS: i32 = 60;
    let length = b - a;
    let mut total = 0.0;
    let mut upper = b;
    for level in 1..=LEVELS {
        let lower = a + length * 0.5_f64.powi(level);
        total += gauss_legendre(f, lower, upper);
        upper = lower;
    }
    total + f(0.5 * (a + upper)) * (upper - a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn no_exchange_when_the_lens_does_not_reach() {
        let lens = FluidLens::default();
        assert_eq!(
            fluid_gap_conductance(&lens, 0.01, 0.01, 0.0221, 0.05).unwrap(),
            0.0
        );
        assert!(fluid_gap_conductance(&lens, 0.01, 0.01, 0.0219, 0.05).unwrap() > 0.0);
    }

    #[test]
    fn gauss_rule_is_exact_to_degree_15_and_grading_handles_a_log_singularity() {
        for degree in 0..=15 {
            let exact = (1.0 - (-1.0_f64).powi(degree + 1)) / (degree + 1) as Real;
            let v = gauss_legendre(&|x: Real| x.powi(degree), -1.0, 1.0);
            assert!((v - exact).abs() < 1e-14, "degree {degree}: {v} vs {exact}");
        }
        // ∫₀¹ 1/(x + 1e-12) dx = ln(1 + 1e12), steep at 0 like the touching gap.
        let v = graded_quadrature(&|x: Real| 1.0 / (x + 1e-12), 0.0, 1.0);
        assert_relative_eq!(v, (1.0 + 1e12_f64).ln(), max_relative = 1e-10);
    }

    #[test]
    fn a_sphere_inside_another_is_an_error() {
        let err =
            fluid_gap_conductance(&FluidLens::default(), 0.01, 0.002, 0.005, 0.05).unwrap_err();
        assert!(err.to_string().contains("centre_distance"), "{err}");
    }

    #[test]
    fn symmetric_in_the_pair() {
        let lens = FluidLens::default();
        let a = fluid_gap_conductance(&lens, 0.01, 0.006, 0.0159, 0.05).unwrap();
        let b = fluid_gap_conductance(&lens, 0.006, 0.01, 0.0159, 0.05).unwrap();
        assert_eq!(a, b);
    }
}
