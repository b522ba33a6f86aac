//! Walls: infinite planes and finite or infinite cylinders, each optionally translating with a
//! prescribed velocity. Particles touch them through the same [`crate::ContactModel`] as each
//! other, with their own contact history.

use crate::error::DemError;
use xdem_core::{CoreError, Real, Vec3, validate};

/// Which side of a cylinder wall the particles are on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum CylinderSide {
    /// Particles inside the tube (a container).
    Inside,
    /// Particles outside (a pipe or rod in the bed).
    Outside,
}

/// The geometry of a wall.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum WallShape {
    /// Infinite plane through `point` with unit `normal` pointing to the particle side.
    Plane {
        /// A point on the plane, m.
        point: Vec3,
        /// Unit normal pointing into the domain.
        normal: Vec3,
    },
    /// Cylinder of `radius` around the axis through `point` along unit `axis`. With `extent`
    /// = Some((lo, hi)) only the lateral surface with axial coordinate (x − point)·axis in
    /// [lo, hi] exists (no end caps, no rim contact).
    Cylinder {
        /// A point on the axis, m.
        point: Vec3,
        /// Unit axis direction.
        axis: Vec3,
        /// Radius, m.
        radius: Real,
        /// Side the particles are on.
        side: CylinderSide,
        /// Axial extent relative to `point`, m; `None` for an infinite cylinder.
        extent: Option<(Real, Real)>,
    },
}

/// A wall: a shape, a translation velocity and a material.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Wall {
    /// The geometry at the current time.
    pub shape: WallShape,
    /// Prescribed translation velocity, m/s (the wall moves by `velocity · dt` each step).
    pub velocity: Vec3,
    /// Index into the [`crate::MaterialTable`].
    pub material: u32,
}

fn unit(name: &str, v: Vec3) -> Result<Vec3, CoreError> {
    let n = v.norm();
    if n.is_finite() && n > 0.0 {
        Ok(v / n)
    } else {
        Err(CoreError::invalid(name, n, "a non-zero finite vector"))
    }
}

impl Wall {
    /// A fixed infinite plane through `point` whose `normal` (any length) points into the
    /// domain.
    ///
    /// # Errors
    /// [`DemError::Core`] for a zero or non-finite normal or point.
    pub fn plane(point: Vec3, normal: Vec3, material: u32) -> Result<Self, DemError> {
        validate::finite_vec_at(
            "wall point",
            &point,
            xdem_core::Location::Other("wall".into()),
        )?;
        Ok(Self {
            shape: WallShape::Plane {
                point,
                normal: unit("wall normal", normal)?,
            },
            velocity: Vec3::zeros(),
            material,
        })
    }

    /// A fixed cylinder (see [`WallShape::Cylinder`]).
    ///
    /// # Errors
    /// [`DemError::Core`] for a zero axis, non-positive radius or an empty extent.
    pub fn cylinder(
        point: Vec3,
        axis: Vec3,
        radius: Real,
        side: CylinderSide,
        extent: Option<(Real, Real)>,
        material: u32,
    ) -> Result<Self, DemError> {
        validate::positive("cylinder radius", radius)?;
        if let Some((lo, hi)) = extent
            && !(lo.is_finite() && hi.is_finite() && hi > lo)
        {
            return Err(CoreError::invalid("cylinder extent", hi - lo, "finite lo < hi").into());
        }
        Ok(Self {
            shape: WallShape::Cylinder {
                point,
                axis: unit("cylinder axis", axis)?,
                radius,
                side,
                extent,
            },
            velocity: Vec3::zeros(),
            material,
        })
    }

    /// The same wall moving with `velocity` m/s.
    pub fn moving(mut self, velocity: Vec3) -> Self {
        self.velocity = velocity;
        self
    }

    /// Moves the wall by `velocity · dt`.
    pub fn advance(&mut self, dt: Real) {
        let shift = self.velocity * dt;
        match &mut self.shape {
            WallShape::Plane { point, .. } | WallShape::Cylinder { point, .. } => *point += shift,
        }
    }

    /// The reference point of the shape, m (tracks the wall's displacement).
    pub fn origin(&self) -> Vec3 {
        match self.shape {
            WallShape::Plane { point, .. } | WallShape::Cylinder { point, .. } => point,
        }
    }

    /// Distance from a sphere centre `x` to the wall surface, m, and the unit normal from the
    /// centre towards the wall; `None` where the wall does not exist (outside a finite
    /// cylinder's extent, or on its axis). The overlap of a sphere of radius r is r − distance.
    #[inline]
    pub fn distance(&self, x: &Vec3) -> Option<(Real, Vec3)> {
        match self.shape {
            WallShape::Plane { point, normal } => Some(((x - point).dot(&normal), -normal)),
            WallShape::Cylinder {
                point,
                axis,
                radius,
                side,
                extent,
            } => {
                let rel = x - point;
                let s = rel.dot(&axis);
                if let Some((lo, hi)) = extent
                    && (s < lo || s > hi)
                {
                    return None;
                }
                let radial = rel - axis * s;
                let rho = radial.norm();
                if rho <= 0.0 {
                    return None;
                }
                let outward = radial / rho;
                Some(match side {
                    CylinderSide::Inside => (radius - rho, outward),
                    CylinderSide::Outside => (rho - radius, -outward),
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn distances_and_normals() {
        let floor = Wall::plane(Vec3::zeros(), Vec3::new(0.0, 0.0, 2.0), 0).unwrap();
        let (d, n) = floor.distance(&Vec3::new(1.0, 2.0, 0.3)).unwrap();
        assert_relative_eq!(d, 0.3);
        assert_relative_eq!(n, -Vec3::z());
        let tube = Wall::cylinder(
            Vec3::zeros(),
            Vec3::z(),
            1.0,
            CylinderSide::Inside,
            Some((0.0, 2.0)),
            0,
        )
        .unwrap();
        let (d, n) = tube.distance(&Vec3::new(0.6, 0.0, 1.0)).unwrap();
        assert_relative_eq!(d, 0.4);
        assert_relative_eq!(n, Vec3::x());
        assert!(tube.distance(&Vec3::new(0.6, 0.0, 2.5)).is_none());
        let rod = Wall::cylinder(
            Vec3::zeros(),
            Vec3::z(),
            0.1,
            CylinderSide::Outside,
            None,
            0,
        )
        .unwrap();
        let (d, n) = rod.distance(&Vec3::new(0.0, 0.5, 0.0)).unwrap();
        assert_relative_eq!(d, 0.4);
        assert_relative_eq!(n, -Vec3::y());
        assert!(Wall::plane(Vec3::zeros(), Vec3::zeros(), 0).is_err());
    }

    #[test]
    fn moving_wall_advances() {
        let mut w = Wall::plane(Vec3::zeros(), Vec3::z(), 0)
            .unwrap()
            .moving(Vec3::new(0.0, 0.0, 1.0));
        w.advance(0.5);
        assert_relative_eq!(w.origin(), Vec3::new(0.0, 0.0, 0.5));
    }
}
