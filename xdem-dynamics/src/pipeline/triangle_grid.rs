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
        let mut extent_sum = 0.0;
        for (w, wall) in walls.iter().enumerate() {
            if let WallShape::Triangle { a, b, c, .. } = wall.shape {
                let box_lo = a.inf(&b).inf(&c).add_scalar(-reach);
                let box_hi = a.sup(&b).sup(&c).add_scalar(reach);
                lo = lo.inf(&box_lo);
                hi = hi.sup(&box_hi);
                extent_sum += (box_hi - box_lo).max();
                boxes.push((w as u32, box_lo, box_hi));
            } else {
                other_walls.push(w as u32);
            }
        }
        if boxes.is_empty() {
            return None;
        }
        // Cells about as large as a typical grown triangle: each triangle then spans a few
        // cells, and each cell lists a few triangles.
        let typical = extent_sum / boxes.len() as Real;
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
