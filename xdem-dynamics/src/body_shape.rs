//! [`BodyShape`]: a [`Shape`] placed in its principal frame with its centre of mass at the
//! origin, cut into the convex parts the narrow phase ([`crate::narrow_phase`]) queries.
//!
//! A particle carrying a body shape has its `orientation` column as the rotation from this
//! principal frame to the world and its `position` column at the centre of mass, so the
//! rigid-body integrator ([`crate::rigid_body`]) works with diagonal moments. Parts: a sphere
//! or an ellipsoid is one part, a convex polyhedron one, a clump one ball per sphere.

use crate::error::DemError;
use crate::shape::{MassProperties, Shape};
use parry3d_f64::shape::{Ball, ConvexPolyhedron, SupportMap};
use std::f64::consts::PI;
use xdem_core::{Point3, Real, UnitQuat, Vec3};

/// The geometry of a body in its principal frame, as saved in checkpoints (everything else of a
/// [`BodyShape`] is rebuilt from it deterministically).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum PrincipalGeometry {
    /// A sphere of this radius, m.
    Sphere(Real),
    /// An ellipsoid with these semi-axes along the principal axes, m.
    Ellipsoid(Vec3),
    /// The convex hull of these points, m.
    Polyhedron(Vec<Vec3>),
    /// Spheres (centre, radius), m.
    Clump(Vec<(Vec3, Real)>),
}

/// What a [`BodyShape`] saves: the principal-frame geometry and the mass properties computed
/// from the shape as given (so a restart does not recompute them).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BodyShapeRecord {
    /// Principal-frame geometry.
    pub geometry: PrincipalGeometry,
    /// Volume, m³.
    pub volume: Real,
    /// Principal moments of inertia per unit density, m⁵ (multiply by ρ for kg m²).
    pub unit_moments: Vec3,
    /// Centre of mass in the frame the shape was given in, m.
    pub centre_of_mass: Vec3,
    /// Rotation from the principal frame to the frame the shape was given in.
    pub principal_to_shape: UnitQuat,
}

/// An ellipsoid centred at the origin, for parry3d's GJK/EPA (its support function).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct EllipsoidSupport {
    /// Semi-axes along x, y, z, m.
    pub semi_axes: Vec3,
}

impl SupportMap for EllipsoidSupport {
    /// The point of the ellipsoid farthest along `dir`: A² d / |A d| with A = diag(a, b, c).
    fn local_support_point(&self, dir: &Vec3) -> Point3 {
        let scaled = dir.component_mul(&self.semi_axes);
        let norm = scaled.norm();
        if norm == 0.0 {
            return Point3::new(self.semi_axes.x, 0.0, 0.0);
        }
        Point3::from(scaled.component_mul(&self.semi_axes) / norm)
    }
}

/// The geometry of one convex part, in the part's own frame.
#[derive(Debug, Clone)]
pub(crate) enum PartGeometry {
    /// A ball.
    Ball(Ball),
    /// An ellipsoid along the principal axes.
    Ellipsoid(EllipsoidSupport),
    /// A convex polyhedron.
    Polyhedron(ConvexPolyhedron),
}

/// One convex part of a body: its geometry, where it sits in the principal frame, and the
/// radius of curvature its contacts use for R* (the ball radius, else the body's
/// volume-equivalent radius).
#[derive(Debug, Clone)]
pub(crate) struct ConvexPart {
    /// Offset of the part's origin in the principal frame, m.
    pub offset: Vec3,
    /// The part's geometry.
    pub geometry: PartGeometry,
    /// Radius used in R* for this part's contacts, m.
    pub contact_radius: Real,
    /// Radius of the sphere about the part's origin that holds the part, m.
    pub reach: Real,
}

impl ConvexPart {
    /// A ball of radius `r` at `offset`.
    pub fn ball(offset: Vec3, r: Real) -> Self {
        Self {
            offset,
            geometry: PartGeometry::Ball(Ball::new(r)),
            contact_radius: r,
            reach: r,
        }
    }
}

/// Radius of the sphere of volume `volume` (m³), m.
fn equivalent_radius(volume: Real) -> Real {
    (3.0 * volume / (4.0 * PI)).cbrt()
}

/// A body's geometry in its principal frame (see the module documentation).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "BodyShapeRecord", into = "BodyShapeRecord")]
pub struct BodyShape {
    record: BodyShapeRecord,
    parts: Vec<ConvexPart>,
    bounding_radius: Real,
}

impl PartialEq for BodyShape {
    fn eq(&self, other: &Self) -> bool {
        self.record == other.record
    }
}

impl From<BodyShape> for BodyShapeRecord {
    fn from(shape: BodyShape) -> Self {
        shape.record
    }
}

impl TryFrom<BodyShapeRecord> for BodyShape {
    type Error = DemError;
    fn try_from(record: BodyShapeRecord) -> Result<Self, DemError> {
        Self::from_record(record)
    }
}

impl BodyShape {
    /// The body of `shape`: its mass properties, principal frame and convex parts.
    ///
    /// # Errors
    /// [`DemError::InvalidShape`] if the principal-frame hull of a polyhedron cannot be built.
    pub fn new(shape: &Shape) -> Result<Self, DemError> {
        // Unit density: the moments scale with it.
        let properties = shape.mass_properties(1.0)?;
        let (unit_moments, principal_to_shape) = match shape {
            // Already principal, in the order given (no re-sorting of equal moments).
            Shape::Sphere { .. } | Shape::Ellipsoid { .. } => (
                Vec3::new(
                    properties.inertia[(0, 0)],
                    properties.inertia[(1, 1)],
                    properties.inertia[(2, 2)],
                ),
                UnitQuat::identity(),
            ),
            _ => properties.principal(),
        };
        let to_principal = |p: &Vec3| {
            principal_to_shape.inverse_transform_vector(&(p - properties.centre_of_mass))
        };
        let geometry = match shape {
            Shape::Sphere { radius } => PrincipalGeometry::Sphere(*radius),
            Shape::Ellipsoid { semi_axes } => PrincipalGeometry::Ellipsoid(*semi_axes),
            Shape::ConvexPolyhedron(hull) => PrincipalGeometry::Polyhedron(
                hull.points()
                    .iter()
                    .map(|p| to_principal(&p.coords))
                    .collect(),
            ),
            Shape::Clump(spheres) => PrincipalGeometry::Clump(
                spheres.iter().map(|(c, r)| (to_principal(c), *r)).collect(),
            ),
        };
        Self::from_record(BodyShapeRecord {
            geometry,
            volume: properties.volume,
            unit_moments,
            centre_of_mass: properties.centre_of_mass,
            principal_to_shape,
        })
    }

    fn from_record(record: BodyShapeRecord) -> Result<Self, DemError> {
        let equivalent = equivalent_radius(record.volume);
        let parts = match &record.geometry {
            PrincipalGeometry::Sphere(r) => vec![ConvexPart::ball(Vec3::zeros(), *r)],
            PrincipalGeometry::Ellipsoid(s) => vec![ConvexPart {
                offset: Vec3::zeros(),
                geometry: PartGeometry::Ellipsoid(EllipsoidSupport { semi_axes: *s }),
                contact_radius: equivalent,
                reach: s.max(),
            }],
            PrincipalGeometry::Polyhedron(points) => {
                let points: Vec<Point3> = points.iter().map(|p| Point3::from(*p)).collect();
                let hull = ConvexPolyhedron::from_convex_hull(&points).ok_or_else(|| {
                    DemError::InvalidShape("principal-frame hull could not be built".into())
                })?;
                vec![ConvexPart {
                    offset: Vec3::zeros(),
                    geometry: PartGeometry::Polyhedron(hull),
                    contact_radius: equivalent,
                    reach: points.iter().map(|p| p.coords.norm()).fold(0.0, Real::max),
                }]
            }
            PrincipalGeometry::Clump(spheres) => spheres
                .iter()
                .map(|(c, r)| ConvexPart::ball(*c, *r))
                .collect(),
        };
        let bounding_radius = parts
            .iter()
            .map(|part| part.offset.norm() + part.reach)
            .fold(0.0, Real::max);
        Ok(Self {
            record,
            parts,
            bounding_radius,
        })
    }

    /// The saved form.
    pub fn record(&self) -> &BodyShapeRecord {
        &self.record
    }

    /// Radius of the smallest sphere about the centre of mass that holds the body, m (the
    /// broad phase treats the body as this sphere).
    pub fn bounding_radius(&self) -> Real {
        self.bounding_radius
    }

    /// Volume, m³.
    pub fn volume(&self) -> Real {
        self.record.volume
    }

    /// Radius of the sphere of equal volume, m.
    pub fn equivalent_radius(&self) -> Real {
        equivalent_radius(self.record.volume)
    }

    /// Mass properties at `density` in the principal frame (diagonal inertia, centre of mass at
    /// the origin).
    pub fn principal_mass_properties(&self, density: Real) -> MassProperties {
        MassProperties {
            mass: density * self.record.volume,
            volume: self.record.volume,
            centre_of_mass: Vec3::zeros(),
            inertia: xdem_core::Mat3::from_diagonal(&(self.record.unit_moments * density)),
        }
    }

    pub(crate) fn parts(&self) -> &[ConvexPart] {
        &self.parts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn principal_frame_of_a_turned_cuboid_and_a_clump() {
        let size = Vec3::new(0.01, 0.02, 0.035);
        let turn = UnitQuat::from_euler_angles(0.3, -1.1, 2.0);
        let offset = Vec3::new(0.1, -0.2, 0.3);
        let mut points = Vec::new();
        for k in [-0.5, 0.5] {
            for j in [-0.5, 0.5] {
                for i in [-0.5, 0.5] {
                    points.push(offset + turn * Vec3::new(i, j, k).component_mul(&size));
                }
            }
        }
        let body = BodyShape::new(&Shape::convex_hull(&points).unwrap()).unwrap();
        let p = body.principal_mass_properties(1000.0);
        let m = 1000.0 * size.x * size.y * size.z;
        let (a, b, c) = (size.x, size.y, size.z);
        let mut expected = [
            m * (b * b + c * c) / 12.0,
            m * (a * a + c * c) / 12.0,
            m * (a * a + b * b) / 12.0,
        ];
        expected.sort_by(Real::total_cmp);
        assert!((p.mass - m).abs() < 1e-12 * m);
        for (k, moment) in expected.iter().enumerate() {
            assert!((p.inertia[(k, k)] - moment).abs() < 1e-9 * moment);
        }
        assert!((body.record().centre_of_mass - offset).norm() < 1e-12);
        // The hull sits about the centre of mass: its farthest corner is half the diagonal.
        assert!((body.bounding_radius() - 0.5 * size.norm()).abs() < 1e-12);
        assert!((body.equivalent_radius() - (3.0 * a * b * c / (4.0 * PI)).cbrt()).abs() < 1e-12);

        let clump = BodyShape::new(
            &Shape::clump(&[
                (Vec3::new(0.0, 0.0, 0.0), 0.01),
                (Vec3::new(0.015, 0.0, 0.0), 0.01),
            ])
            .unwrap(),
        )
        .unwrap();
        assert_eq!(clump.parts().len(), 2);
        // Symmetric: the centre of mass is midway, each ball 7.5 mm from it.
        assert!((clump.record().centre_of_mass.x - 0.0075).abs() < 1e-12);
        assert!((clump.bounding_radius() - 0.0175).abs() < 1e-12);
    }
}
