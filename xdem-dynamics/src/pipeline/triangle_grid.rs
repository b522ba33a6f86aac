//! Binning of triangle walls for the neighbour-list rebuild: a uniform grid whose cells list
//! the triangles whose bounding box, grown by the reach of a particle, overlaps the cell, so
//! a particle tests only the triangles listed in its own cell instead of every triangle.

use super::neighbours::Grid;
use crate::walls::{Wall, WallShape};
use xdem_core::{Real, Vec3};

/// Triangles by grid cell, plus the walls that are not triangles (tested by every particle).
pub(super) struct TriangleGrid {
    grid: Grid,
    /// `cell_walls[cell_start[c]..cell_start[c + 1]]` are the triangles of cell `c`, ascending.
    cell_start: Vec<u32>,
    cell_walls: Vec<u32>,
    /// Indices of the walls that are not triangles, ascending.
    other_walls: Vec<u32>,
}

impl TriangleGrid {
    /// Bins the triangles of `walls` with bounding boxes grown by `reach` (largest particle
    /// radius plus skin, m); `None` if there are no triangles.
    pub(super) fn new(walls: &[Wall], reach: Real) -> Option<Self> {
        let mut boxes = Vec::new();
        let mut other_walls = Vec::new();
        let (mut lo, mut hi) = (
            Vec3::repeat(Real::INFINITY),
            Vec3::repeat(Real::NEG_INFINITY),
        );
        let mut extents = Vec::new();
        for (w, wall) in walls.iter().enumerate() {
            if let WallShape::Triangle { a, b, c, .. } = wall.shape {
                let box_lo = a.inf(&b).inf(&c).add_scalar(-reach);
                let box_hi = a.sup(&b).sup(&c).add_scalar(reach);
                lo = lo.inf(&box_lo);
                hi = hi.sup(&box_hi);
                extents.push((box_hi - box_lo).max());
                boxes.push((w as u32, box_lo, box_hi));
            } else {
                other_walls.push(w as u32);
            }
        }
        if boxes.is_empty() {
            return None;
        }
        // Cells about as large as the median grown triangle: most triangles then span a few
        // cells and each cell lists a few triangles, even beside a few very large ones.
        let middle = extents.len() / 2;
        let typical = *extents.select_nth_unstable_by(middle, Real::total_cmp).1;
        let grid = Grid::new(lo, hi, typical.max(2.0 * reach), boxes.len());
        let cells = grid.cell_count();
        let mut cell_start = vec![0u32; cells + 1];
        let mut cell_walls = Vec::new();
        // Two passes over the same cell ranges: count, then fill in triangle order.
        for fill in [false, true] {
            let mut next = cell_start.clone();
            for (w, box_lo, box_hi) in &boxes {
                let (from, to) = (grid.coords(box_lo), grid.coords(box_hi));
                for cz in from[2]..=to[2] {
                    for cy in from[1]..=to[1] {
                        for cx in from[0]..=to[0] {
                            let cell = grid.linear([cx, cy, cz]);
                            if fill {
                                cell_walls[next[cell] as usize] = *w;
                                next[cell] += 1;
                            } else {
                                cell_start[cell + 1] += 1;
                            }
                        }
                    }
                }
            }
            if !fill {
                for c in 0..cells {
                    cell_start[c + 1] += cell_start[c];
                }
                cell_walls = vec![0; cell_start[cells] as usize];
            }
        }
        Some(Self {
            grid,
            cell_start,
            cell_walls,
            other_walls,
        })
    }

    /// The walls a particle centred at `x` may touch, ascending, into `out`: the triangles of
    /// its cell merged with the walls that are not triangles. A centre outside the grid is
    /// clamped to a border cell, a superset of what it can reach.
    pub(super) fn candidates(&self, x: &Vec3, out: &mut Vec<u32>) {
        out.clear();
        let cell = self.grid.linear(self.grid.coords(x));
        let triangles =
            &self.cell_walls[self.cell_start[cell] as usize..self.cell_start[cell + 1] as usize];
        let (mut t, mut o) = (0, 0);
        while t < triangles.len() || o < self.other_walls.len() {
            let take_triangle = o == self.other_walls.len()
                || (t < triangles.len() && triangles[t] < self.other_walls[o]);
            if take_triangle {
                out.push(triangles[t]);
                t += 1;
            } else {
                out.push(self.other_walls[o]);
                o += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::materials::MaterialId;
    use crate::rng::Rng;
    use crate::walls::CylinderSide;

    /// Every wall within reach of a point is among its candidates, ascending, for a mix of
    /// small and large triangles and walls that are not triangles.
    #[test]
    fn candidates_hold_every_wall_within_reach() {
        let mut rng = Rng::seed_from_u64(2);
        let mut point = |scale: Real| {
            Vec3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            ) * scale
        };
        let mut walls = vec![Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap()];
        for k in 0..300 {
            let size = if k % 50 == 0 { 0.8 } else { 0.05 };
            let centre = point(1.0);
            let (a, b, c) = (
                centre + point(size),
                centre + point(size),
                centre + point(size),
            );
            walls.push(Wall::triangle(a, b, c, 0, MaterialId::new(0)).unwrap());
            if k == 150 {
                walls.push(
                    Wall::cylinder(
                        Vec3::zeros(),
                        Vec3::x(),
                        0.3,
                        CylinderSide::Inside,
                        None,
                        MaterialId::new(0),
                    )
                    .unwrap(),
                );
            }
        }
        let reach = 0.02;
        let grid = TriangleGrid::new(&walls, reach).unwrap();
        let mut near = Vec::new();
        for _ in 0..2000 {
            let x = point(1.2);
            grid.candidates(&x, &mut near);
            assert!(near.windows(2).all(|p| p[0] < p[1]));
            for (w, wall) in walls.iter().enumerate() {
                let within = matches!(wall.shape, WallShape::Triangle { .. })
                    && wall.distance(&x).is_some_and(|(d, _)| d < reach);
                if within || !matches!(wall.shape, WallShape::Triangle { .. }) {
                    assert!(near.contains(&(w as u32)), "wall {w} missing at {x}");
                }
            }
        }
    }
}
