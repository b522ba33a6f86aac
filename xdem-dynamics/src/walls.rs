//! Walls: infinite planes, finite or infinite cylinders and triangles (one wall per triangle of
//! a [`crate::TriangleMesh`]), each optionally translating and rotating with a prescribed
//! velocity. Particles touch them through the same [`crate::ContactModel`] as each other, with
//! their own contact history.

use crate::error::DemError;
use crate::materials::MaterialId;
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
    /// Triangle with corners `a`, `b`, `c`, touched from either side at its closest point
    /// (face interior, edge or corner). Triangles of one mesh share a `mesh` id, so a sphere
    /// touching several of them at one point feels one contact (see [`crate::mesh`]).
    Triangle {
        /// First corner, m.
        a: Vec3,
        /// Second corner, m.
        b: Vec3,
        /// Third corner, m.
        c: Vec3,
        /// Unit normal (b − a) × (c − a) / |…|.
        normal: Vec3,
        /// Id of the mesh the triangle belongs to.
        mesh: u32,
    },
}

/// A prescribed rotation of a wall: constant angular velocity about a centre that moves with
/// the wall's translation velocity.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WallRotation {
    /// Angular velocity, rad/s.
    pub angular_velocity: Vec3,
    /// A point on the rotation axis at the current time, m.
    pub centre: Vec3,
}

/// A wall: a shape, a translation velocity and a material.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Wall {
    /// The geometry at the current time.
    pub shape: WallShape,
    /// Prescribed translation velocity, m/s (the wall moves by `velocity · dt` each step).
    pub velocity: Vec3,
    /// Material in the [`crate::MaterialTable`].
    pub material: MaterialId,
    /// Prescribed rotation, if any (the surface velocity at x is then
    /// `velocity + angular_velocity × (x − centre)`).
    #[serde(default)]
    pub rotation: Option<WallRotation>,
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
    pub fn plane(point: Vec3, normal: Vec3, material: MaterialId) -> Result<Self, DemError> {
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
            rotation: None,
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
        material: MaterialId,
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
            rotation: None,
        })
    }

    /// A fixed triangle with corners `a`, `b`, `c`, m, belonging to mesh `mesh` (see
    /// [`WallShape::Triangle`]); usually built through [`crate::TriangleMesh::walls`].
    ///
    /// # Errors
    /// [`DemError::Core`] for a non-finite corner or a degenerate (zero-area) triangle.
    pub fn triangle(
        a: Vec3,
        b: Vec3,
        c: Vec3,
        mesh: u32,
        material: MaterialId,
    ) -> Result<Self, DemError> {
        for (name, corner) in [
            ("triangle corner a", a),
            ("triangle corner b", b),
            ("triangle corner c", c),
        ] {
            validate::finite_vec_at(name, &corner, xdem_core::Location::Other("wall".into()))?;
        }
        Ok(Self {
            shape: WallShape::Triangle {
                a,
                b,
                c,
                normal: crate::mesh::triangle_normal(&a, &b, &c).ok_or_else(|| {
                    let area = 0.5 * (b - a).cross(&(c - a)).norm();
                    CoreError::invalid("triangle area", area, "a non-degenerate triangle")
                })?,
                mesh,
            },
            velocity: Vec3::zeros(),
            material,
            rotation: None,
        })
    }

    /// The same wall moving with `velocity` m/s.
    pub fn moving(mut self, velocity: Vec3) -> Self {
        self.velocity = velocity;
        self
    }

    /// The same wall rotating with `angular_velocity` rad/s about the axis through `centre`
    /// (m). The neighbour list follows a rotating triangle by its corners; a plane or a
    /// cylinder is followed by its reference point only, so rotate those only about their own
    /// normal or axis.
    pub fn rotating(mut self, angular_velocity: Vec3, centre: Vec3) -> Self {
        self.rotation = Some(WallRotation {
            angular_velocity,
            centre,
        });
        self
    }

    /// Velocity of the wall surface at `point` (m), m/s.
    #[inline(always)]
    pub fn velocity_at(&self, point: &Vec3) -> Vec3 {
        match &self.rotation {
            None => self.velocity,
            Some(r) => self.velocity + r.angular_velocity.cross(&(point - r.centre)),
        }
    }

    /// Moves the wall by one step of `dt`: rotates it about its centre by `angular_velocity ·
    /// dt`, then shifts it (and the centre) by `velocity · dt`.
    pub fn advance(&mut self, dt: Real) {
        if let Some(rotation) = &mut self.rotation {
            let turn = xdem_core::UnitQuat::from_scaled_axis(rotation.angular_velocity * dt);
            let centre = rotation.centre;
            let about = |x: &mut Vec3| *x = centre + turn * (*x - centre);
            match &mut self.shape {
                WallShape::Plane { point, normal } => {
                    about(point);
                    *normal = turn * *normal;
                }
                WallShape::Cylinder { point, axis, .. } => {
                    about(point);
                    *axis = turn * *axis;
                }
                WallShape::Triangle {
                    a, b, c, normal, ..
                } => {
                    about(a);
                    about(b);
                    about(c);
                    *normal = turn * *normal;
                }
            }
            rotation.centre += self.velocity * dt;
        }
        let shift = self.velocity * dt;
        match &mut self.shape {
            WallShape::Plane { point, .. } | WallShape::Cylinder { point, .. } => *point += shift,
            WallShape::Triangle { a, b, c, .. } => {
                *a += shift;
                *b += shift;
                *c += shift;
            }
        }
    }

    /// The reference point of the shape, m (tracks the wall's displacement; a triangle's
    /// first corner).
    pub fn origin(&self) -> Vec3 {
        match self.shape {
            WallShape::Plane { point, .. } | WallShape::Cylinder { point, .. } => point,
            WallShape::Triangle { a, .. } => a,
        }
    }

    /// The points whose displacement since the last rebuild decides when the neighbour list is
    /// rebuilt, m: the origin of a plane or cylinder, the corners of a triangle (every point of
    /// a triangle moves less than its farthest corner). Returns the points and their count.
    pub fn tracked_points(&self) -> ([Vec3; 3], usize) {
        match self.shape {
            WallShape::Plane { point, .. } | WallShape::Cylinder { point, .. } => {
                ([point, point, point], 1)
            }
            WallShape::Triangle { a, b, c, .. } => ([a, b, c], 3),
        }
    }

    /// Whether the wall is one triangle of a mesh (its contacts are de-duplicated with those of
    /// the other triangles of the same mesh).
    #[inline]
    pub fn is_triangle(&self) -> bool {
        matches!(self.shape, WallShape::Triangle { .. })
    }

    /// Distance from a sphere centre `x` to the wall surface, m, and the unit normal from the
    /// centre towards the wall; `None` where the wall does not exist (outside a finite
    /// cylinder's extent, or on its axis). The overlap of a sphere of radius r is r − distance.
    /// For a triangle this is its closest point, without the de-duplication among the
    /// triangles of a mesh that the force pass applies.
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
            WallShape::Triangle {
                a, b, c, normal, ..
            } => {
                let closest = crate::mesh::closest_point_on_triangle(x, &a, &b, &c);
                Some(crate::mesh::triangle_distance(x, &closest, &a, &normal))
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
        let floor =
            Wall::plane(Vec3::zeros(), Vec3::new(0.0, 0.0, 2.0), MaterialId::new(0)).unwrap();
        let (d, n) = floor.distance(&Vec3::new(1.0, 2.0, 0.3)).unwrap();
        assert_relative_eq!(d, 0.3);
        assert_relative_eq!(n, -Vec3::z());
        let tube = Wall::cylinder(
            Vec3::zeros(),
            Vec3::z(),
            1.0,
            CylinderSide::Inside,
            Some((0.0, 2.0)),
            MaterialId::new(0),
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
            MaterialId::new(0),
        )
        .unwrap();
        let (d, n) = rod.distance(&Vec3::new(0.0, 0.5, 0.0)).unwrap();
        assert_relative_eq!(d, 0.4);
        assert_relative_eq!(n, -Vec3::y());
        assert!(Wall::plane(Vec3::zeros(), Vec3::zeros(), MaterialId::new(0)).is_err());
    }

    #[test]
    fn triangles_are_touched_from_both_sides_and_rotate() {
        let t = Wall::triangle(Vec3::zeros(), Vec3::x(), Vec3::y(), 0, MaterialId::new(0)).unwrap();
        let (d, n) = t.distance(&Vec3::new(0.2, 0.2, 0.5)).unwrap();
        assert_relative_eq!(d, 0.5);
        assert_relative_eq!(n, -Vec3::z());
        let (d, n) = t.distance(&Vec3::new(0.2, 0.2, -0.5)).unwrap();
        assert_relative_eq!(d, 0.5);
        assert_relative_eq!(n, Vec3::z());
        let (d, n) = t.distance(&Vec3::new(-0.3, -0.4, 0.0)).unwrap();
        assert_relative_eq!(d, 0.5);
        assert_relative_eq!(n, Vec3::new(0.6, 0.8, 0.0));
        assert!(
            Wall::triangle(
                Vec3::zeros(),
                Vec3::x(),
                Vec3::x() * 3.0,
                0,
                MaterialId::new(0)
            )
            .is_err()
        );
        let mut spinning = t.rotating(Vec3::new(0.0, 0.0, 1.0), Vec3::zeros());
        assert_relative_eq!(spinning.velocity_at(&Vec3::x()), Vec3::y());
        spinning.advance(std::f64::consts::FRAC_PI_2);
        let WallShape::Triangle { b, c, normal, .. } = spinning.shape else {
            unreachable!()
        };
        assert_relative_eq!(b, Vec3::y(), epsilon = 1e-15);
        assert_relative_eq!(c, -Vec3::x(), epsilon = 1e-15);
        assert_relative_eq!(normal, Vec3::z(), epsilon = 1e-15);
        assert_eq!(spinning.tracked_points().1, 3);
    }

    #[test]
    fn moving_wall_advances() {
        let mut w = Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0))
            .unwrap()
            .moving(Vec3::new(0.0, 0.0, 1.0));
        w.advance(0.5);
        assert_relative_eq!(w.origin(), Vec3::new(0.0, 0.0, 0.5));
    }
}
