//! The narrow phase of non-spherical bodies: contact points between the convex parts of two
//! bodies, or of a body and a plane or a triangle, through parry3d's contact queries.
//!
//! Every contact point is its own contact ([`PartContact`]), keyed by the two part indices and
//! the touching features so that its history (tangential and rolling springs) follows it from
//! step to step:
//! - ball–ball and ball–plane: closed form, one point;
//! - polyhedron–polyhedron: the separating-axis test (faces and edge pairs) for the normal,
//!   then parry3d's feature clipping for the points: a face resting on a face touches at the
//!   corners of the clipped polygon, each with its own normal force, damping and friction,
//!   which is what damps rocking and spinning on a face; polyhedron–ball: parry3d's manifold;
//! - polyhedron–plane: one point per penetrating vertex (the exact contact set); polyhedron–
//!   triangle: the same for vertices whose foot lies in the triangle, else parry3d's GJK/EPA
//!   point;
//! - ellipsoid–anything: parry3d's GJK/EPA on the ellipsoid's support function (a smooth body
//!   touches at one point); ellipsoid–plane: the support point against the plane's normal.
//!
//! A clump is one ball per sphere, so clumps touch through one contact per pair of touching
//! spheres (the multi-sphere method). Normal laws see each point's own depth and the part's
//! radius of curvature ([`crate::body_shape`]); a face resting on a face is therefore stiffer
//! than a corner, as a flat punch is.

use crate::body_shape::{BodyShape, ConvexPart, PartGeometry};
use parry3d_f64::math::Isometry;
use parry3d_f64::query::ContactManifold;
use parry3d_f64::query::details::{
    contact_manifold_convex_ball, contact_manifold_pfm_pfm, contact_support_map_support_map,
};
use parry3d_f64::shape::{ConvexPolyhedron, PolygonalFeature, PolygonalFeatureMap, Triangle};
use xdem_core::nalgebra::Unit;
use xdem_core::{Point3, Real, UnitQuat, Vec3};

/// A body as the narrow phase sees it: its shape (or a plain sphere) and its pose.
#[derive(Debug, Clone, Copy)]
pub struct BodyPose<'a> {
    /// `None` for a plain sphere of `radius`.
    pub shape: Option<&'a BodyShape>,
    /// Radius of a plain sphere (bounding radius of a shaped body), m.
    pub radius: Real,
    /// Centre of mass, m.
    pub position: Vec3,
    /// Principal frame → world.
    pub orientation: UnitQuat,
}

/// One contact between two parts, in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PartContact {
    /// Contact point (midway between the two surfaces), m.
    pub point: Vec3,
    /// Unit normal from the first body towards the second (or the wall).
    pub normal: Vec3,
    /// Overlap depth, m (> 0).
    pub depth: Real,
    /// (part of the first body) << 32 | (part of the second body, or 0 for a wall).
    pub parts: u64,
    /// Which features of the parts touch (vertex index, parry3d feature pair, 0 for smooth
    /// parts), so that a face resting on a face keeps one history per corner.
    pub feature: u64,
    /// Radius of curvature of the first part, m.
    pub radius_a: Real,
    /// Radius of curvature of the second part, m (infinite for a wall).
    pub radius_b: Real,
}

/// Manifold points closer than this fraction of the part radius are the same point (parry3d
/// adds the GJK point next to the clipped ones).
const SAME_POINT: Real = 1e-6;

fn isometry(position: &Vec3, orientation: &UnitQuat) -> Isometry<Real> {
    Isometry::from_parts((*position).into(), *orientation)
}

/// Calls `f` with each part of `body` (a plain sphere is one ball): index, part, world pose.
fn for_each_part(body: &BodyPose<'_>, mut f: impl FnMut(u32, &ConvexPart, Isometry<Real>)) {
    match body.shape {
        None => f(
            0,
            &ConvexPart::ball(Vec3::zeros(), body.radius),
            isometry(&body.position, &body.orientation),
        ),
        Some(shape) => {
            for (k, part) in shape.parts().iter().enumerate() {
                let centre = body.position + body.orientation * part.offset;
                f(k as u32, part, isometry(&centre, &body.orientation));
            }
        }
    }
}

/// A contact found between two parts, before it is tagged with the parts: world point, world
/// normal from the first towards the second, depth and feature key.
type Found = (Vec3, Vec3, Real, u64);

/// The feature key of a point parry3d could not attribute to features (the GJK point).
pub(crate) const UNKNOWN_FEATURE: u64 = u64::MAX;

/// Pushes the penetrating points of one manifold (points in the first part's frame, normal
/// from the first towards the second), each with its feature pair as key; a point closer than
/// [`SAME_POINT`] to one already kept is the same point.
fn push_manifold(
    manifold: &ContactManifold<(), ()>,
    iso_a: &Isometry<Real>,
    pos12: &Isometry<Real>,
    scale: Real,
    flip: bool,
    out: &mut Vec<Found>,
) {
    let first = out.len();
    let normal = iso_a.rotation * manifold.local_n1 * if flip { -1.0 } else { 1.0 };
    // parry3d adds the GJK point (unknown features) to the clipped feature points; it is a
    // contact of its own only when clipping found none (it would otherwise add an off-centre
    // force to a face resting on a face).
    let unknown = parry3d_f64::shape::PackedFeatureId::UNKNOWN;
    let clipped = manifold
        .points
        .iter()
        .any(|p| p.dist < 0.0 && p.fid1 != unknown);
    for p in manifold
        .points
        .iter()
        .filter(|p| p.dist < 0.0 && !(clipped && p.fid1 == unknown))
    {
        let mid = 0.5 * (p.local_p1.coords + (pos12 * p.local_p2).coords);
        let point = (iso_a * Point3::from(mid)).coords;
        if out[first..]
            .iter()
            .any(|k| (k.0 - point).norm() <= SAME_POINT * scale)
        {
            continue;
        }
        let (f1, f2) = if flip {
            (p.fid2.0, p.fid1.0)
        } else {
            (p.fid1.0, p.fid2.0)
        };
        let feature = if p.fid1 == unknown {
            UNKNOWN_FEATURE
        } else {
            (u64::from(f1) << 32) | u64::from(f2)
        };
        out.push((point, normal, -p.dist, feature));
    }
}

/// Contacts between two convex parts at poses `iso_a`, `iso_b` (normal from a to b), appended
/// to `out`.
fn part_pair(
    a: &PartGeometry,
    iso_a: &Isometry<Real>,
    b: &PartGeometry,
    iso_b: &Isometry<Real>,
    scale: Real,
    out: &mut Vec<Found>,
) {
    use PartGeometry::{Ball as B, Ellipsoid as E, Polyhedron as P};
    if let (B(ba), B(bb)) = (a, b) {
        let d = iso_b.translation.vector - iso_a.translation.vector;
        let distance = d.norm();
        let depth = ba.radius + bb.radius - distance;
        if depth > 0.0 && distance > 0.0 {
            let normal = d / distance;
            let point = iso_a.translation.vector + normal * (ba.radius - 0.5 * depth);
            out.push((point, normal, depth, 0));
        }
        return;
    }
    let pos12 = iso_a.inv_mul(iso_b);
    // A single GJK/EPA point: anything with an ellipsoid.
    let mut single = |contact: Option<parry3d_f64::query::Contact>| {
        if let Some(c) = contact.filter(|c| c.dist < 0.0) {
            let mid = 0.5 * (c.point1.coords + (pos12 * c.point2).coords);
            out.push((
                (iso_a * Point3::from(mid)).coords,
                iso_a.rotation * c.normal1.into_inner(),
                -c.dist,
                0,
            ));
        }
    };
    let mut manifold = ContactManifold::<(), ()>::new();
    match (a, b) {
        (E(ea), E(eb)) => single(contact_support_map_support_map(&pos12, ea, eb, 0.0)),
        (E(ea), B(bb)) => match ellipsoid_ball(ea, &pos12.translation.vector, bb.radius) {
            Some(None) => {}
            Some(Some((point, normal, depth))) => out.push((
                (iso_a * Point3::from(point)).coords,
                iso_a.rotation * normal,
                depth,
                0,
            )),
            None => single(contact_support_map_support_map(&pos12, ea, bb, 0.0)),
        },
        (E(ea), P(pb)) => single(contact_support_map_support_map(&pos12, ea, pb, 0.0)),
        (B(ba), E(eb)) => {
            let pos21 = pos12.inverse();
            match ellipsoid_ball(eb, &pos21.translation.vector, ba.radius) {
                Some(None) => {}
                Some(Some((point, normal, depth))) => out.push((
                    (iso_b * Point3::from(point)).coords,
                    -(iso_b.rotation * normal),
                    depth,
                    0,
                )),
                None => single(contact_support_map_support_map(&pos12, ba, eb, 0.0)),
            }
        }
        (P(pa), E(eb)) => single(contact_support_map_support_map(&pos12, pa, eb, 0.0)),
        (P(pa), P(pb)) => {
            match least_penetration_axis(pa, pb, &pos12) {
                Some(None) => return,
                Some(Some(axis)) => {
                    let (mut feature_a, mut feature_b) =
                        (PolygonalFeature::default(), PolygonalFeature::default());
                    let axis_b = pos12.inverse_transform_unit_vector(&-axis);
                    pa.local_support_feature(&axis, &mut feature_a);
                    pb.local_support_feature(&axis_b, &mut feature_b);
                    PolygonalFeature::contacts(
                        &pos12,
                        &pos12.inverse(),
                        &axis,
                        &axis_b,
                        &feature_a,
                        &feature_b,
                        &mut manifold,
                        false,
                    );
                    manifold.local_n1 = axis.into_inner();
                }
                None => {}
            }
            if !manifold.points.iter().any(|p| p.dist < 0.0) {
                // No clipped points (a degenerate touch): parry3d's GJK/EPA manifold.
                manifold.clear();
                contact_manifold_pfm_pfm(&pos12, pa, 0.0, None, pb, 0.0, None, 0.0, &mut manifold);
            }
            push_manifold(&manifold, iso_a, &pos12, scale, false, out);
        }
        (P(pa), B(bb)) => {
            contact_manifold_convex_ball(&pos12, pa, bb, None, None, 0.0, &mut manifold, false);
            push_manifold(&manifold, iso_a, &pos12, scale, false, out);
        }
        (B(ba), P(pb)) => {
            // Computed as polyhedron–ball and turned round.
            let pos21 = pos12.inverse();
            contact_manifold_convex_ball(&pos21, pb, ba, None, None, 0.0, &mut manifold, false);
            push_manifold(&manifold, iso_b, &pos21, scale, true, out);
        }
        (B(_), B(_)) => unreachable!("handled above"),
    }
}

/// Contact of the ellipsoid `e` (at the origin of its frame) with a ball of `radius` centred
/// at `centre` (in that frame) whose centre lies outside it: the closest point of the ellipsoid
/// x_i = a_i² p_i/(a_i² + t), with t > 0 the root of Σ a_i² p_i²/(a_i² + t)² = 1 (Newton from
/// t = 0 converges monotonically: the function is convex and decreasing). Returns (contact
/// point, normal from the ellipsoid to the ball, depth) in the ellipsoid's frame, `Some(None)`
/// if they do not overlap, and `None` if the centre is inside the ellipsoid (left to GJK/EPA).
fn ellipsoid_ball(
    e: &crate::body_shape::EllipsoidSupport,
    centre: &Vec3,
    radius: Real,
) -> Option<Option<(Vec3, Vec3, Real)>> {
    let a2 = e.semi_axes.component_mul(&e.semi_axes);
    let scaled = centre.component_div(&e.semi_axes);
    if scaled.norm_squared() <= 1.0 {
        return None;
    }
    let mut t: Real = 0.0;
    for _ in 0..100 {
        let (mut f, mut df) = (-1.0, 0.0);
        for i in 0..3 {
            let q = e.semi_axes[i] * centre[i] / (a2[i] + t);
            f += q * q;
            df -= 2.0 * q * q / (a2[i] + t);
        }
        let step = f / df;
        t -= step;
        if step.abs() <= 1e-15 * (t.abs() + a2.max()) {
            break;
        }
    }
    let closest = Vec3::new(
        a2.x * centre.x / (a2.x + t),
        a2.y * centre.y / (a2.y + t),
        a2.z * centre.z / (a2.z + t),
    );
    let offset = centre - closest;
    let distance = offset.norm();
    let depth = radius - distance;
    if depth <= 0.0 || distance == 0.0 {
        return Some(None);
    }
    let normal = offset / distance;
    Some(Some((closest + normal * (-0.5 * depth), normal, depth)))
}

/// The separating-axis test of two convex polyhedra (`b` at `pos12` in `a`'s frame): over
/// the face normals of both and the cross products of their edge directions, the axis (from
/// `a` towards `b`, in `a`'s frame) of least penetration. `Some(None)` if an axis separates
/// them; `None` if no axis could be formed. Exact for polyhedra, unlike EPA, which can settle
/// on a wrong face of the Minkowski difference when faces are aligned.
fn least_penetration_axis(
    a: &ConvexPolyhedron,
    b: &ConvexPolyhedron,
    pos12: &Isometry<Real>,
) -> Option<Option<Unit<Vec3>>> {
    use parry3d_f64::shape::SupportMap;
    let separation = |axis: &Vec3| {
        let on_a = a.local_support_point(axis);
        let on_b = pos12 * b.local_support_point(&pos12.inverse_transform_vector(&-axis));
        (on_b - on_a).dot(axis)
    };
    let towards_b = pos12.translation.vector;
    let mut best: Option<(Real, Unit<Vec3>)> = None;
    let mut consider = |axis: Vec3| -> bool {
        let Some(mut axis) = Unit::try_new(axis, 1e-9) else {
            return false;
        };
        if axis.dot(&towards_b) < 0.0 {
            axis = -axis;
        }
        let s = separation(&axis);
        if s > 0.0 {
            return true;
        }
        if best.is_none_or(|(b, _)| s > b) {
            best = Some((s, axis));
        }
        false
    };
    for face in a.faces() {
        if consider(face.normal.into_inner()) {
            return Some(None);
        }
    }
    for face in b.faces() {
        if consider(pos12.rotation * face.normal.into_inner()) {
            return Some(None);
        }
    }
    let distinct = |hull: &ConvexPolyhedron, rotation: &UnitQuat| {
        let mut directions: Vec<Vec3> = Vec::new();
        for e in hull.edges() {
            let d: Vec3 = rotation * e.dir.into_inner();
            if directions.iter().all(|k| k.dot(&d).abs() < 1.0 - 1e-12) {
                directions.push(d);
            }
        }
        directions
    };
    let (edges_a, edges_b) = (
        distinct(a, &UnitQuat::identity()),
        distinct(b, &pos12.rotation),
    );
    for ea in &edges_a {
        for eb in &edges_b {
            if consider(ea.cross(eb)) {
                return Some(None);
            }
        }
    }
    best.map(|(_, axis)| Some(axis))
}

/// Contacts between two bodies, appended to `out` (the normal from `a` towards `b`).
pub fn body_contacts(a: &BodyPose<'_>, b: &BodyPose<'_>, out: &mut Vec<PartContact>) {
    let mut found = Vec::new();
    for_each_part(a, |index_a, part_a, iso_a| {
        for_each_part(b, |index_b, part_b, iso_b| {
            // Bounding-sphere test of the two parts first: most part pairs of two clumps miss.
            let reach = part_a.reach + part_b.reach;
            if (iso_b.translation.vector - iso_a.translation.vector).norm_squared() >= reach * reach
            {
                return;
            }
            found.clear();
            part_pair(
                &part_a.geometry,
                &iso_a,
                &part_b.geometry,
                &iso_b,
                part_a.contact_radius.min(part_b.contact_radius),
                &mut found,
            );
            for &(point, normal, depth, feature) in &found {
                out.push(PartContact {
                    point,
                    normal,
                    depth,
                    parts: (u64::from(index_a) << 32) | u64::from(index_b),
                    feature,
                    radius_a: part_a.contact_radius,
                    radius_b: part_b.contact_radius,
                });
            }
        });
    });
}

/// Contacts of a body with the plane through `point` whose unit `normal` points towards the
/// body's side, appended to `out` (the contact normal is `−normal`, towards the wall).
pub fn plane_contacts(
    body: &BodyPose<'_>,
    point: &Vec3,
    normal: &Vec3,
    out: &mut Vec<PartContact>,
) {
    for_each_part(body, |index, part, iso| {
        let height = |x: &Vec3| (x - point).dot(normal);
        let mut push = |at: Vec3, depth: Real, feature: u64| {
            out.push(PartContact {
                point: at + normal * (0.5 * depth),
                normal: -normal,
                depth,
                parts: u64::from(index) << 32,
                feature,
                radius_a: part.contact_radius,
                radius_b: Real::INFINITY,
            })
        };
        match &part.geometry {
            PartGeometry::Ball(ball) => {
                let centre = iso.translation.vector;
                let depth = ball.radius - height(&centre);
                if depth > 0.0 {
                    push(centre - normal * ball.radius, depth, 0);
                }
            }
            PartGeometry::Ellipsoid(e) => {
                use parry3d_f64::shape::SupportMap;
                let local = iso.rotation.inverse_transform_vector(&-normal);
                let deepest = (iso * e.local_support_point(&local)).coords;
                let depth = -height(&deepest);
                if depth > 0.0 {
                    push(deepest, depth, 0);
                }
            }
            PartGeometry::Polyhedron(hull) => {
                // The penetrating vertices are the exact contact set of a convex polyhedron
                // against a plane: one contact per vertex.
                for (k, v) in hull.points().iter().enumerate() {
                    let x = (iso * v).coords;
                    let depth = -height(&x);
                    if depth > 0.0 {
                        push(x, depth, k as u64);
                    }
                }
            }
        }
    });
}

/// Contacts of a body with the triangle `corners`, appended to `out` (normal towards the
/// triangle). A polyhedron touches through its vertices that lie behind the triangle's plane
/// with their foot inside the triangle (one contact per vertex, as on a plane, so a face
/// resting across the triangles of a flat mesh meets each vertex once); if none does, through
/// parry3d's GJK/EPA point (an edge or corner of the triangle touching it).
pub fn triangle_contacts(
    body: &BodyPose<'_>,
    corners: [Vec3; 3],
    face_normal: &Vec3,
    out: &mut Vec<PartContact>,
) {
    let triangle = Triangle::new(corners[0].into(), corners[1].into(), corners[2].into());
    for_each_part(body, |index, part, iso| {
        // The triangle sits at the world origin: the part's pose is its pose relative to it.
        let pos12 = iso;
        let mut push = |point: Vec3, normal: Vec3, depth: Real, feature: u64| {
            out.push(PartContact {
                point,
                normal,
                depth,
                parts: u64::from(index) << 32,
                feature,
                radius_a: part.contact_radius,
                radius_b: Real::INFINITY,
            })
        };
        // The triangle is the first shape of parry3d's queries: its normal points to the body.
        let single = |contact: Option<parry3d_f64::query::Contact>,
                      push: &mut dyn FnMut(Vec3, Vec3, Real, u64)| {
            if let Some(c) = contact.filter(|c| c.dist < 0.0) {
                let mid = 0.5 * (c.point1.coords + (pos12 * c.point2).coords);
                push(mid, -c.normal1.into_inner(), -c.dist, UNKNOWN_FEATURE);
            }
        };
        match &part.geometry {
            PartGeometry::Ball(ball) => {
                let mut manifold = ContactManifold::<(), ()>::new();
                contact_manifold_convex_ball(
                    &pos12,
                    &triangle,
                    ball,
                    None,
                    None,
                    0.0,
                    &mut manifold,
                    false,
                );
                if let Some(p) = manifold.points.iter().find(|p| p.dist < 0.0) {
                    let mid = 0.5 * (p.local_p1.coords + (pos12 * p.local_p2).coords);
                    push(mid, -manifold.local_n1, -p.dist, 0);
                }
            }
            PartGeometry::Ellipsoid(e) => single(
                contact_support_map_support_map(&pos12, &triangle, e, 0.0),
                &mut push,
            ),
            PartGeometry::Polyhedron(hull) => {
                let centre = iso.translation.vector;
                let side = if (centre - corners[0]).dot(face_normal) >= 0.0 {
                    *face_normal
                } else {
                    -face_normal
                };
                let mut any = false;
                for (k, v) in hull.points().iter().enumerate() {
                    let x = (iso * v).coords;
                    let depth = -(x - corners[0]).dot(&side);
                    if depth <= 0.0 || depth > part.reach {
                        continue;
                    }
                    let foot = x + side * depth;
                    if inside_triangle(&foot, &corners, face_normal) {
                        push(foot - side * (0.5 * depth), -side, depth, k as u64);
                        any = true;
                    }
                }
                if !any {
                    single(
                        contact_support_map_support_map(&pos12, &triangle, hull, 0.0),
                        &mut push,
                    );
                }
            }
        }
    });
}

/// Whether `point` (in the triangle's plane) lies inside the triangle or on its edges.
fn inside_triangle(point: &Vec3, corners: &[Vec3; 3], normal: &Vec3) -> bool {
    (0..3).all(|k| {
        let (a, b) = (corners[k], corners[(k + 1) % 3]);
        (b - a).cross(&(point - a)).dot(normal) >= 0.0
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body_shape::EllipsoidSupport;
    use parry3d_f64::shape::Ball;

    #[test]
    fn ellipsoid_ball_closed_form_agrees_with_gjk_epa_and_the_sphere_case() {
        // A sphere written as an ellipsoid: depth r + a − |p| exactly.
        let round = EllipsoidSupport {
            semi_axes: Vec3::repeat(0.01),
        };
        let centre = Vec3::new(0.009, 0.004, -0.006);
        let (_, normal, depth) = ellipsoid_ball(&round, &centre, 0.005).unwrap().unwrap();
        assert!((depth - (0.015 - centre.norm())).abs() < 1e-15);
        assert!((normal - centre.normalize()).norm() < 1e-14);
        // A general ellipsoid against parry3d's GJK/EPA on the same pair.
        let e = EllipsoidSupport {
            semi_axes: Vec3::new(0.015, 0.01, 0.006),
        };
        let ball = Ball::new(0.004);
        for centre in [
            Vec3::new(0.017, 0.002, 0.001),
            Vec3::new(0.003, -0.011, 0.004),
            Vec3::new(-0.006, 0.004, 0.008),
            Vec3::new(0.01, 0.007, -0.004),
        ] {
            let (point, normal, depth) = ellipsoid_ball(&e, &centre, ball.radius)
                .expect("centre outside")
                .expect("overlapping");
            let pos12 = Isometry::translation(centre.x, centre.y, centre.z);
            let c = contact_support_map_support_map(&pos12, &e, &ball, 0.0).unwrap();
            let mid = 0.5 * (c.point1.coords + (pos12 * c.point2).coords);
            println!("depth {depth:.9e} vs EPA {:.9e}", -c.dist);
            assert!(
                (depth + c.dist).abs() < 1e-6 * depth,
                "depth {depth} vs {}",
                -c.dist
            );
            assert!((normal - c.normal1.into_inner()).norm() < 1e-5);
            assert!((point - mid).norm() < 1e-6 * 0.01);
        }
    }
}
