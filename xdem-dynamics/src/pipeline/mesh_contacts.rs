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
//!
//! When the contact passes from one triangle to another (a sphere rolling over a shared edge),
//! the new contact takes over the tangential and rolling springs of the one that just ended,
//! if their normals agree within [`HANDOVER_ALIGNMENT`]: a triangulated plane then keeps the
//! springs an analytic one keeps.

use crate::contact::ContactHistory;
use crate::contacts::WallEntry;
use crate::mesh::{ClosestPoint, TriangleRegion, closest_point_on_triangle, triangle_distance};
use crate::walls::{Wall, WallShape};
use xdem_core::{Real, Vec3};

/// Two contact points closer than this fraction of the particle radius are the same point.
pub(crate) const COINCIDENT_FRACTION: Real = 1e-6;

/// Least cosine between the normals of an ending and a starting contact for the springs to be
/// handed over (about 25°: across a gently bent surface, not from one side of a crease to the
/// other).
pub(crate) const HANDOVER_ALIGNMENT: Real = 0.9;

/// One particle–triangle entry of a mesh run: the closest point and what it gives.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TriangleTouch {
    closest: ClosestPoint,
    distance: Real,
    normal: Vec3,
    /// Whether the contact exists and is not a duplicate.
    counts: bool,
}

/// Calls `visit(slot, wall, contact, history)` for each of one particle's wall entries
/// (`entries`, ascending by wall index, with their `histories`) in order, with `contact` =
/// `Some((distance, normal))` (see [`Wall::distance`]) for a contact that counts and `None`
/// for one that does not exist or is a duplicate. With `hand_over`, springs pass from ending to
/// starting contacts of a mesh first (module documentation). `x` and `radius` are the
/// particle's centre and radius, m; `scratch` is reused between calls.
#[allow(clippy::too_many_arguments)]
pub(crate) fn for_each_wall_contact<H: ContactHistory>(
    walls: &[Wall],
    entries: &[WallEntry],
    histories: &mut [H],
    hand_over: bool,
    x: &Vec3,
    radius: Real,
    scratch: &mut Vec<TriangleTouch>,
    mut visit: impl FnMut(usize, &Wall, Option<(Real, Vec3)>, &mut H),
) {
    assert_eq!(entries.len(), histories.len(), "one history per wall entry");
    let mut s = 0;
    while s < entries.len() {
        let wall = &walls[entries[s].wall as usize];
        if !wall.is_triangle() {
            visit(s, wall, wall.distance(x), &mut histories[s]);
            s += 1;
            continue;
        }
        let end = mesh_run(walls, entries, histories, s, hand_over, x, radius, scratch);
        for (g, touch) in scratch.iter().enumerate() {
            visit(
                s + g,
                &walls[entries[s + g].wall as usize],
                touch.contact(),
                &mut histories[s + g],
            );
        }
        s = end;
    }
}

/// Evaluates the run of one particle's wall entries that starts at `entries[start]` (a
/// triangle) and holds the triangles of the same mesh: fills `scratch` with one
/// [`TriangleTouch`] per entry of the run (which contacts count, module rule), hands springs
/// over if `hand_over`, and returns the index one past the run.
#[allow(clippy::too_many_arguments)]
pub(crate) fn mesh_run<H: ContactHistory>(
    walls: &[Wall],
    entries: &[WallEntry],
    histories: &mut [H],
    start: usize,
    hand_over: bool,
    x: &Vec3,
    radius: Real,
    scratch: &mut Vec<TriangleTouch>,
) -> usize {
    let WallShape::Triangle { mesh, .. } = walls[entries[start].wall as usize].shape else {
        unreachable!("a mesh run starts at a triangle");
    };
    let same_mesh = |e: &WallEntry| matches!(walls[e.wall as usize].shape, WallShape::Triangle { mesh: m, .. } if m == mesh);
    let end = start + entries[start..].iter().take_while(|e| same_mesh(e)).count();
    scratch.clear();
    for e in &entries[start..end] {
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
            counts: false,
        });
    }
    let run = &entries[start..end];
    for g in 0..run.len() {
        scratch[g].counts =
            scratch[g].distance < radius && !is_duplicate(walls, run, scratch, g, radius);
    }
    if hand_over {
        hand_over_springs(scratch, &mut histories[start..end]);
    }
    end
}

impl TriangleTouch {
    /// `Some((distance, unit normal))` for a contact that counts (as [`Wall::distance`]).
    #[inline]
    pub(crate) fn contact(&self) -> Option<(Real, Vec3)> {
        self.counts.then_some((self.distance, self.normal))
    }
}

/// Gives each starting contact of a mesh run (counts, default history) the history of the
/// first ending one (does not count, history set) whose normal agrees with it.
fn hand_over_springs<H: ContactHistory>(touches: &[TriangleTouch], histories: &mut [H]) {
    for g in 0..touches.len() {
        if !touches[g].counts || histories[g] != H::default() {
            continue;
        }
        let ended = (0..touches.len()).find(|&t| {
            !touches[t].counts
                && histories[t] != H::default()
                && touches[t].normal.dot(&touches[g].normal) >= HANDOVER_ALIGNMENT
        });
        if let Some(t) = ended {
            histories[g] = std::mem::take(&mut histories[t]);
        }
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
