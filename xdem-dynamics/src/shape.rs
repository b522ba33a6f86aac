//! Rigid-body shapes and their mass properties: spheres, ellipsoids, convex polyhedra (convex
//! hull of points, through parry3d) and multi-sphere clumps (the union of overlapping spheres,
//! not the sum of its parts).
//!
//! [`Shape::mass_properties`] gives the mass, the centre of mass and the full inertia tensor
//! about the centre of mass in the shape's own frame; [`MassProperties::principal`] the principal
//! moments and the rotation from the principal frame to the shape frame, which the rigid-body
//! integrator ([`crate::rigid_body`]) works in.
//!
//! Clumps are integrated exactly by inclusion–exclusion: the union's volume and moments are the
//! spheres' minus those of every pairwise lens (two spherical caps, polynomial slice integrals).
//! That is exact while no point lies in three spheres; clumps with triple overlaps are refused
//! with [`DemError::InvalidShape`] rather than approximated.

use crate::error::DemError;
use parry3d_f64::shape::{ConvexPolyhedron, Shape as _};
use std::f64::consts::PI;
use xdem_core::{Mat3, Point3, Real, UnitQuat, Vec3, validate};

/// A rigid body's geometry in its own frame (m).
#[derive(Debug, Clone)]
pub enum Shape {
    /// A sphere centred at the origin.
    Sphere {
        /// Radius, m.
        radius: Real,
    },
    /// An ellipsoid centred at the origin with its semi-axes along x, y, z.
    Ellipsoid {
        /// Semi-axes (a, b, c), m.
        semi_axes: Vec3,
    },
    /// A convex polyhedron (the convex hull of the points it was built from).
    ConvexPolyhedron(ConvexPolyhedron),
    /// The union of spheres (centre, radius), m.
    Clump(Vec<(Vec3, Real)>),
}

/// Mass, centre of mass and inertia tensor of a body in its shape frame (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties {
    /// Mass, kg.
    pub mass: Real,
    /// Volume, m³.
    pub volume: Real,
    /// Centre of mass in the shape frame, m.
    pub centre_of_mass: Vec3,
    /// Inertia tensor about the centre of mass, shape-frame axes, kg m².
    pub inertia: Mat3,
}

impl MassProperties {
    /// Principal moments (ascending, kg m²) and the rotation taking principal-frame vectors to
    /// shape-frame vectors (a proper rotation).
    pub fn principal(&self) -> (Vec3, UnitQuat) {
        let eigen = self.inertia.symmetric_eigen();
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| eigen.eigenvalues[a].total_cmp(&eigen.eigenvalues[b]));
        let moments = Vec3::new(
            eigen.eigenvalues[order[0]],
            eigen.eigenvalues[order[1]],
            eigen.eigenvalues[order[2]],
        );
        let mut axes = Mat3::from_columns(&[
            eigen.eigenvectors.column(order[0]).into_owned(),
            eigen.eigenvectors.column(order[1]).into_owned(),
            eigen.eigenvectors.column(order[2]).into_owned(),
        ]);
        if axes.determinant() < 0.0 {
            axes.set_column(2, &(-axes.column(2)));
        }
        let rotation = xdem_core::nalgebra::Rotation3::from_matrix_unchecked(axes);
        (moments, UnitQuat::from_rotation_matrix(&rotation))
    }
}

/// Volume, first moment ∫ r dV and second moment ∫ r rᵀ dV (about the origin) of a solid.
#[derive(Debug, Clone, Copy)]
struct Moments {
    volume: Real,
    first: Vec3,
    second: Mat3,
}

impl Moments {
    fn zero() -> Self {
        Self {
            volume: 0.0,
            first: Vec3::zeros(),
            second: Mat3::zeros(),
        }
    }

    fn add(&mut self, other: &Moments, sign: Real) {
        self.volume += sign * other.volume;
        self.first += other.first * sign;
        self.second += other.second * sign;
    }

    /// A ball of radius `r` at `centre`.
    fn ball(centre: &Vec3, r: Real) -> Self {
        let volume = 4.0 / 3.0 * PI * r.powi(3);
        let own = Mat3::identity() * (volume * r * r / 5.0);
        Self::shifted(volume, &Vec3::zeros(), &own, centre)
    }

    /// Moments of a body given about `centre`: volume, first moment and second moment relative
    /// to `centre`, moved to the origin.
    fn shifted(volume: Real, first: &Vec3, second: &Mat3, centre: &Vec3) -> Self {
        Self {
            volume,
            first: first + centre * volume,
            second: second
                + centre * first.transpose()
                + first * centre.transpose()
                + centre * centre.transpose() * volume,
        }
    }

    /// The cap of the ball (`centre`, `r`) beyond the plane at distance `from` along the unit
    /// `axis` from the centre (the points with (x − c)·axis ≥ from), `from` ∈ [−r, r].
    fn cap(centre: &Vec3, r: Real, axis: &Vec3, from: Real) -> Self {
        let (a, b) = (from.clamp(-r, r), r);
        let r2 = r * r;
        // Slices z ∈ [a, b] of area π(r² − z²): ∫dV, ∫z dV, ∫z² dV, ∫(x² + y²) dV = ∫π ρ⁴/2 dz.
        let p = |z: Real| r2 * z - z.powi(3) / 3.0;
        let p1 = |z: Real| r2 * z * z / 2.0 - z.powi(4) / 4.0;
        let p2 = |z: Real| r2 * z.powi(3) / 3.0 - z.powi(5) / 5.0;
        let p4 = |z: Real| r2 * r2 * z - 2.0 * r2 * z.powi(3) / 3.0 + z.powi(5) / 5.0;
        let volume = PI * (p(b) - p(a));
        let axial_first = PI * (p1(b) - p1(a));
        let axial_second = PI * (p2(b) - p2(a));
        let radial_second = 0.5 * PI * (p4(b) - p4(a));
        let along = axis * axis.transpose();
        let second = along * axial_second + (Mat3::identity() - along) * (0.5 * radial_second);
        Self::shifted(volume, &(axis * axial_first), &second, centre)
    }

    /// The intersection of two balls, or `None` if they do not overlap.
    fn lens(c1: &Vec3, r1: Real, c2: &Vec3, r2: Real) -> Option<Self> {
        let d_vec = c2 - c1;
        let d = d_vec.norm();
        if d >= r1 + r2 {
            return None;
        }
        if d <= (r1 - r2).abs() {
            // One ball inside the other: the lens is the smaller ball.
            return Some(if r1 < r2 {
                Self::ball(c1, r1)
            } else {
                Self::ball(c2, r2)
            });
        }
        let axis = d_vec / d;
        // Plane of the intersection circle, at distance `a` from c1 along the axis.
        let a = (d * d + r1 * r1 - r2 * r2) / (2.0 * d);
        let mut lens = Self::cap(c1, r1, &axis, a);
        lens.add(&Self::cap(c2, r2, &(-axis), d - a), 1.0);
        Some(lens)
    }

    fn mass_properties(&self, density: Real) -> MassProperties {
        let com = self.first / self.volume;
        let about_com = self.second - com * com.transpose() * self.volume;
        let inertia = (Mat3::identity() * about_com.trace() - about_com) * density;
        MassProperties {
            mass: density * self.volume,
            volume: self.volume,
            centre_of_mass: com,
            inertia,
        }
    }
}

fn invalid_shape(reason: String) -> DemError {
    DemError::InvalidShape(reason)
}

impl Shape {
    /// A sphere.
    ///
    /// # Errors
    /// [`DemError::Core`] for a radius that is not positive and finite.
    pub fn sphere(radius: Real) -> Result<Self, DemError> {
        validate::positive("sphere radius", radius)?;
        Ok(Shape::Sphere { radius })
    }

    /// An ellipsoid with semi-axes `a`, `b`, `c` along x, y, z.
    ///
    /// # Errors
    /// [`DemError::Core`] for a semi-axis that is not positive and finite.
    pub fn ellipsoid(a: Real, b: Real, c: Real) -> Result<Self, DemError> {
        validate::positive("ellipsoid semi-axis a", a)?;
        validate::positive("ellipsoid semi-axis b", b)?;
        validate::positive("ellipsoid semi-axis c", c)?;
        Ok(Shape::Ellipsoid {
            semi_axes: Vec3::new(a, b, c),
        })
    }

    /// The convex hull of `points`.
    ///
    /// # Errors
    /// [`DemError::InvalidShape`] for non-finite points or a degenerate (flat) hull.
    pub fn convex_hull(points: &[Vec3]) -> Result<Self, DemError> {
        if let Some(p) = points.iter().find(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(invalid_shape(format!("non-finite hull point {p:?}")));
        }
        let points: Vec<Point3> = points.iter().map(|p| Point3::from(*p)).collect();
        let hull = ConvexPolyhedron::from_convex_hull(&points).ok_or_else(|| {
            invalid_shape(format!(
                "the {} points do not span a solid convex hull",
                points.len()
            ))
        })?;
        // parry3d returns flat hulls of coplanar points too: require a volume.
        let (lo, hi) = points.iter().fold(
            (
                Vec3::repeat(Real::INFINITY),
                Vec3::repeat(Real::NEG_INFINITY),
            ),
            |(lo, hi), p| (lo.inf(&p.coords), hi.sup(&p.coords)),
        );
        let extent = (hi - lo).max();
        let volume = hull.mass_properties(1.0).mass();
        if volume.is_nan() || volume <= 1e-9 * extent.powi(3) {
            return Err(invalid_shape(format!(
                "the {} points span a hull of volume {volume} m³ (flat)",
                points.len()
            )));
        }
        Ok(Shape::ConvexPolyhedron(hull))
    }

    /// A clump: the union of the spheres (centre, radius).
    ///
    /// # Errors
    /// [`DemError::Core`] for a bad radius or centre, [`DemError::InvalidShape`] for an empty
    /// list or a point covered by three spheres (see the module documentation).
    pub fn clump(spheres: &[(Vec3, Real)]) -> Result<Self, DemError> {
        if spheres.is_empty() {
            return Err(invalid_shape("a clump needs at least one sphere".into()));
        }
        for (k, (c, r)) in spheres.iter().enumerate() {
            validate::positive("clump sphere radius", *r)?;
            validate::finite_vec_at(
                "clump sphere centre",
                c,
                xdem_core::Location::Other(format!("clump sphere {k}")),
            )?;
        }
        if let Some((i, j, k)) = triple_overlap(spheres) {
            return Err(invalid_shape(format!(
                "clump spheres {i}, {j} and {k} share volume; only pairwise overlaps are \
                 integrated exactly"
            )));
        }
        Ok(Shape::Clump(spheres.to_vec()))
    }

    /// Mass properties for a uniform `density` (kg/m³).
    ///
    /// # Errors
    /// [`DemError::Core`] for a density that is not positive and finite.
    pub fn mass_properties(&self, density: Real) -> Result<MassProperties, DemError> {
        validate::positive("density", density)?;
        Ok(match self {
            Shape::Sphere { radius } => {
                Moments::ball(&Vec3::zeros(), *radius).mass_properties(density)
            }
            Shape::Ellipsoid { semi_axes: s } => {
                let volume = 4.0 / 3.0 * PI * s.x * s.y * s.z;
                let mass = density * volume;
                MassProperties {
                    mass,
                    volume,
                    centre_of_mass: Vec3::zeros(),
                    inertia: Mat3::from_diagonal(&Vec3::new(
                        mass * (s.y * s.y + s.z * s.z) / 5.0,
                        mass * (s.x * s.x + s.z * s.z) / 5.0,
                        mass * (s.x * s.x + s.y * s.y) / 5.0,
                    )),
                }
            }
            Shape::ConvexPolyhedron(hull) => {
                let p = hull.mass_properties(density);
                MassProperties {
                    mass: p.mass(),
                    volume: p.mass() / density,
                    centre_of_mass: p.local_com.coords,
                    inertia: p.reconstruct_inertia_matrix(),
                }
            }
            Shape::Clump(spheres) => {
                let mut union = Moments::zero();
                for (c, r) in spheres {
                    union.add(&Moments::ball(c, *r), 1.0);
                }
                for (i, (ci, ri)) in spheres.iter().enumerate() {
                    for (cj, rj) in &spheres[i + 1..] {
                        if let Some(lens) = Moments::lens(ci, *ri, cj, *rj) {
                            union.add(&lens, -1.0);
                        }
                    }
                }
                union.mass_properties(density)
            }
        })
    }
}

/// The first triple of spheres sharing volume, if any.
///
/// For each triple whose pairs all overlap, alternating projections onto the three balls
/// (shrunk by 1e-9 relative) converge to a common point when there is one; the triple shares
/// volume if the point found lies inside all three.
fn triple_overlap(spheres: &[(Vec3, Real)]) -> Option<(usize, usize, usize)> {
    let n = spheres.len();
    let overlap =
        |a: usize, b: usize| (spheres[a].0 - spheres[b].0).norm() < spheres[a].1 + spheres[b].1;
    for i in 0..n {
        for j in i + 1..n {
            if !overlap(i, j) {
                continue;
            }
            for k in j + 1..n {
                if !(overlap(i, k) && overlap(j, k)) {
                    continue;
                }
                let balls = [spheres[i], spheres[j], spheres[k]];
                let mut p = (balls[0].0 + balls[1].0 + balls[2].0) / 3.0;
                for _ in 0..2000 {
                    for (c, r) in &balls {
                        let shrunk = r * (1.0 - 1e-9);
                        let offset = p - c;
                        let distance = offset.norm();
                        if distance > shrunk {
                            p = c + offset * (shrunk / distance);
                        }
                    }
                }
                if balls.iter().all(|(c, r)| (p - c).norm() < *r) {
                    return Some((i, j, k));
                }
            }
        }
    }
    None
}
