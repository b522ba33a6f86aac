//! The radial finite-volume grid of paper Eqs 3–4 for the three geometries.
//!
//! The radial coordinate r runs from the centre (r = 0, symmetry, Eq. 10) to the surface r = R.
//! The grid has `cells` equal-width cells; cell `c` spans [r_c, r_{c+1}] with r_f = R f / cells.
//! Face areas and cell volumes are the exact integrals of the metric r^n of Eq. 3, per unit
//! *solid-angle measure* (per radian of a cylinder and unit length, per steradian of a sphere,
//! per unit face area of a plate):
//!
//! - face area A(r) = r^n,
//! - cell volume V = ∫ r^n dr = (r_{c+1}^{n+1} − r_c^{n+1}) / (n + 1).
//!
//! Multiplying by [`Geometry::measure`] gives the whole body (m², m³).

use crate::Real;

/// The body shape of paper Eq. 3, fixing the exponent n of r^n.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Geometry {
    /// Infinite plate (slab of thickness 2R, symmetric about its mid-plane), n = 0.
    Plate,
    /// Infinite cylinder of radius R, n = 1.
    Cylinder,
    /// Sphere of radius R, n = 2.
    #[default]
    Sphere,
}

impl Geometry {
    /// The exponent n of paper Eq. 3: 0 plate, 1 cylinder, 2 sphere.
    pub fn exponent(self) -> u32 {
        match self {
            Geometry::Plate => 0,
            Geometry::Cylinder => 1,
            Geometry::Sphere => 2,
        }
    }

    /// Factor that turns per-unit-measure areas and volumes into the whole body: 4π for a
    /// sphere (m², m³), 2π for a cylinder (per metre of length), 2 for a plate (both halves, per
    /// m² of face).
    pub fn measure(self) -> Real {
        match self {
            Geometry::Plate => 2.0,
            Geometry::Cylinder => 2.0 * std::f64::consts::PI,
            Geometry::Sphere => 4.0 * std::f64::consts::PI,
        }
    }

    /// Face area r^n per unit measure at radius `r`, m^n.
    #[inline]
    pub fn face_area(self, r: Real) -> Real {
        match self {
            Geometry::Plate => 1.0,
            Geometry::Cylinder => r,
            Geometry::Sphere => r * r,
        }
    }

    /// Volume ∫_{r_in}^{r_out} r^n dr per unit measure between two radii, m^{n+1}.
    #[inline]
    pub fn shell_volume(self, r_in: Real, r_out: Real) -> Real {
        match self {
            Geometry::Plate => r_out - r_in,
            Geometry::Cylinder => 0.5 * (r_out * r_out - r_in * r_in),
            Geometry::Sphere => (r_out * r_out * r_out - r_in * r_in * r_in) / 3.0,
        }
    }

    /// Surface area of the whole body of radius `r`: 4πr² (sphere), 2πr per metre (cylinder),
    /// 2 per m² of face (plate).
    pub fn surface_area(self, r: Real) -> Real {
        self.measure() * self.face_area(r)
    }

    /// Volume of the whole body of radius `r` (same units as [`Geometry::surface_area`] × m).
    pub fn volume(self, r: Real) -> Real {
        self.measure() * self.shell_volume(0.0, r)
    }
}

/// Radius of face `face` (0 = centre, `cells` = surface) of a uniform grid of `cells` cells on
/// [0, `radius`], m.
#[inline]
pub fn face_radius(radius: Real, cells: usize, face: usize) -> Real {
    radius * face as Real / cells as Real
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    #[test]
    fn whole_body_volumes_and_areas() {
        let r: Real = 0.3;
        assert_relative_eq!(
            Geometry::Sphere.volume(r),
            4.0 / 3.0 * std::f64::consts::PI * r.powi(3),
            max_relative = 1e-15
        );
        assert_relative_eq!(
            Geometry::Sphere.surface_area(r),
            4.0 * std::f64::consts::PI * r * r,
            max_relative = 1e-15
        );
        assert_relative_eq!(
            Geometry::Cylinder.volume(r),
            std::f64::consts::PI * r * r,
            max_relative = 1e-15
        );
        assert_relative_eq!(Geometry::Plate.volume(r), 2.0 * r, max_relative = 1e-15);
    }

    proptest! {
        #[test]
        fn cell_volumes_sum_to_body_and_obey_divergence_theorem(radius in 1e-4f64..1.0, cells in 1usize..60, g in 0usize..3) {
            let geometry = [Geometry::Plate, Geometry::Cylinder, Geometry::Sphere][g];
            let total: Real = (0..cells)
                .map(|c| geometry.shell_volume(face_radius(radius, cells, c), face_radius(radius, cells, c + 1)))
                .sum();
            prop_assert!((total - geometry.shell_volume(0.0, radius)).abs() <= 1e-12 * total);
            // ∫ (1/r^n) d(r^n r / (n+1))/dr r^n dr: the divergence of r/(n+1) is 1, so the net
            // outflow of the field r/(n+1) through each cell equals its volume.
            let n1 = geometry.exponent() as Real + 1.0;
            for c in 0..cells {
                let (a, b) = (face_radius(radius, cells, c), face_radius(radius, cells, c + 1));
                let outflow = geometry.face_area(b) * b / n1 - geometry.face_area(a) * a / n1;
                let v = geometry.shell_volume(a, b);
                prop_assert!((outflow - v).abs() <= 1e-12 * v.max(1e-300));
            }
        }
    }
}
