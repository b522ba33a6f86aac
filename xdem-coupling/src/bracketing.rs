//! A robust bracketing root finder for monotone scalar residuals (terminal velocity, U_mf).

use crate::CouplingError;
use xdem_core::Real;

/// Finds `x > 0` with `residual(x) = 0` for a residual that is negative at 0 and becomes positive
/// for large `x` (a force balance that the drag eventually wins).
///
/// The bracket starts at `[0, first_guess]` and the upper end doubles until the residual turns
/// positive (at most 2000 doublings are allowed, far beyond any physical velocity); then bisection
/// runs until the bracket is narrower than `relative_tolerance · upper`. Bisection is used on
/// purpose: the drag laws may jump (Schiller–Naumann at Re = 1000), which defeats secant-type
/// methods but not bisection.
pub(crate) fn positive_root(
    quantity: &'static str,
    first_guess: Real,
    relative_tolerance: Real,
    mut residual: impl FnMut(Real) -> Result<Real, CouplingError>,
) -> Result<Real, CouplingError> {
    let mut lower = 0.0;
    let mut upper = first_guess;
    let mut doublings = 0;
    while residual(upper)? <= 0.0 {
        lower = upper;
        upper *= 2.0;
        doublings += 1;
        if doublings > 2000 || !upper.is_finite() {
            return Err(CouplingError::NoBracket { quantity, upper });
        }
    }
    // 200 halvings take any finite bracket below one ulp.
    for _ in 0..200 {
        let middle = 0.5 * (lower + upper);
        if upper - lower <= relative_tolerance * upper || middle <= lower || middle >= upper {
            break;
        }
        if residual(middle)? <= 0.0 {
            lower = middle;
        } else {
            upper = middle;
        }
    }
    Ok(0.5 * (lower + upper))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_square_root_and_reports_missing_bracket() {
        let r = positive_root("x", 1e-3, 1e-14, |x| Ok(x * x - 2.0)).unwrap();
        assert!((r - 2.0_f64.sqrt()).abs() < 1e-13);
        let err = positive_root("x", 1.0, 1e-14, |_| Ok(-1.0)).unwrap_err();
        assert!(matches!(err, CouplingError::NoBracket { .. }));
    }
}
