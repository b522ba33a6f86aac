//! Which particle–triangle contacts count: a sphere touching several triangles of one mesh at
//! the same point (a shared edge or corner of a triangulated surface) must feel one contact,
//! while a sphere in a concave crease touches two faces and feels both.
//!
//! The rule, applied to the contiguous run of one particle's entries that belong to one mesh:
//! every touching contact is kept, except one whose contact point coincides (within
//! [`COINCIDENT_FRACTION`] of the radius) with that of another touching contact that ranks
//! before it (face before edge or corner, then lower wall index), and except an edge or corner
//! contact whose point lies on a triangle the particle touches in its face region (the face
//! contact already accounts for the surface there).

use crate::contacts::WallEntry;
use crate::mesh::{ClosestPoint, TriangleRegion, closest_point_on_triangle, triangle_distance};
use crate::walls::{Wall, WallShape};
use xdem_core::{Real, Vec3};

/// Two contact points closer than this fraction of the particle radius are the same point.
pub(crate) const COINCIDENT_FRACTION: Real = 1e-6;

/// One particle–triangle entry of a mesh run: the closest point and what it gives.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TriangleTouch {
    closest: ClosestPoint,
    distance: Real,
    normal: Vec3,
}

/// Calls `visit(slot, wall, contact)` for each of one particle's wall entries (`entries`,
/// ascending by wall index) in order, with `contact` = `Some((distance, normal))` (see
/// [`Wall::distance`]) for a contact that counts and `None` for one that does not exist or is
/// a duplicate. `x` and `radius` are the particle's centre and radius, m; `scratch` is reused
/// between calls.
#[inline(always)]
pub(crate) fn for_each_wall_contact(
    walls: &[Wall],
    entries: &[WallEntry],
    x: &Vec3,
    radius: Real,
    scratch: &mut Vec<TriangleTouch>,
    mut visit: impl FnMut(usize, &Wall, Option<(Real, Vec3)>),
) {
    let mut s = 0;
    while s < entries.len() {
        let wall = &walls[entries[s].wall as usize];
        let WallShape::Triangle { mesh, .. } = wall.shape else {
            visit(s, wall, wall.distance(x));
            s += 1;
            continue;
        };
        let same_mesh = |e: &WallEntry| matches!(walls[e.wall as usize].shape, WallShape::Triangle { mesh: m, .. } if m == mesh);
        let end = s + entries[s..].iter().take_while(|e| same_mesh(e)).count();
        scratch.clear();
        for e in &entries[s..end] {
            let WallShape::Triangle {
                a, b, c, normal, ..
            } = walls[e.wall as usize].shape
            else {
                unreachable!("a mesh run holds triangles only");
            };
            let closest = closest_point_on_triangle(x, &a, &b, &c);
            let (distance, normal) = triangle_distance(x, &closest, &a, &normal);
            scratch.push(TriangleTouch {
                closest,
                distance,
                normal,
            });
        }
        let run = &entries[s..end];
        for (g, touch) in scratch.iter().enumerate() {
            let counts = touch.distance < radius && !is_duplicate(walls, run, scratch, g, radius);
            visit(
                s + g,
                &walls[run[g].wall as usize],
                counts.then_some((touch.distance, touch.normal)),
            );
        }
        s = end;
    }
}

/// Whether the touching contact `g` of a mesh run is accounted for by another (module rule).
fn is_duplicate(
    walls: &[Wall],
    run: &[WallEntry],
    touches: &[TriangleTouch],
    g: usize,
    radius: Real,
) -> bool {
    let tolerance = COINCIDENT_FRACTION * radius;
    let me = &touches[g];
    let rank = |t: &TriangleTouch| u8::from(t.closest.region != TriangleRegion::Face);
    for (t, other) in touches.iter().enumerate() {
        if t == g || other.distance >= radius {
            continue;
        }
        if (other.closest.point - me.closest.point).norm() <= tolerance
            && (rank(other), t) < (rank(me), g)
        {
            return true;
        }
        if me.closest.region != TriangleRegion::Face
            && other.closest.region == TriangleRegion::Face
            && let WallShape::Triangle { a, b, c, .. } = walls[run[t].wall as usize].shape
        {
            let on_other = closest_point_on_triangle(&me.closest.point, &a, &b, &c);
            if (on_other.point - me.closest.point).norm() <= tolerance {
                return true;
            }
        }
    }
    false
}
