//! Neighbour-list rebuilds: wrapping through periodic and cyclic boundaries, the spatial
//! re-sort by grid cell, the linked-cell search within the skin, and the carry-over of contact
//! histories by particle id.

use super::triangle_grid::TriangleGrid;
use super::*;

/// Uniform grid of cubic cells over a bounding box.
pub(super) struct Grid {
    origin: Vec3,
    inv_cell: Real,
    pub(super) dims: [usize; 3],
}

impl Grid {
    pub(super) fn new(lo: Vec3, hi: Vec3, min_cell: Real, entries: usize) -> Self {
        let extent = (hi - lo).map(|e| e.max(min_cell));
        let mut cell = min_cell;
        let limit = (4 * entries + 64) as Real;
        for _ in 0..4 {
            let count: Real = extent.iter().map(|e| (e / cell).ceil().max(1.0)).product();
            if count <= limit {
                break;
            }
            cell *= (count / limit).cbrt() * 1.01;
        }
        let dims = [0, 1, 2].map(|a| ((extent[a] / cell).ceil() as usize).max(1));
        Self {
            origin: lo,
            inv_cell: 1.0 / cell,
            dims,
        }
    }
    #[inline]
    pub(super) fn coords(&self, x: &Vec3) -> [usize; 3] {
        [0, 1, 2].map(|a| {
            let c = ((x[a] - self.origin[a]) * self.inv_cell).floor();
            (c.max(0.0) as usize).min(self.dims[a] - 1)
        })
    }
    #[inline]
    pub(super) fn linear(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }
    pub(super) fn cell_count(&self) -> usize {
        self.dims.iter().product()
    }
}

impl DemPipeline {
    /// Wraps particles into the primary domain, re-sorts them by grid cell, and rebuilds the
    /// particle and wall neighbour lists, carrying histories over by id.
    #[allow(clippy::needless_range_loop)] // many columns indexed by the same particle
    pub(super) fn rebuild<H: ContactHistory>(
        &mut self,
        particles: &mut ParticleSet,
        contacts: &mut ContactSet<H>,
        walls: &[Wall],
        materials: &MaterialTable,
        params: &DemParams,
    ) -> Result<(), DemError> {
        let clock = Instant::now();
        let images = self.images.as_ref().expect("image table built in step");
        for w in walls {
            materials.check_id(w.material)?;
        }
        check_mesh_runs(walls)?;
        let n = particles.len();
        if n >= u32::MAX as usize {
            return Err(
                CoreError::invalid("particle count", n as Real, "fewer than 2^32 - 1").into(),
            );
        }
        // 1. Old histories by id, valid only if the indices still mean what they meant.
        let indices_valid = match self.built_for {
            Some((count, version)) => version == particles.layout_version() && count <= n,
            None => contacts.i_start.len() == n + 1,
        };
        let (old_pairs, old_walls) = if let Some(restored) = contacts.restored.take() {
            restored
        } else if indices_valid {
            (
                contacts.keyed_pair_history(&particles.id),
                contacts.keyed_wall_history(&particles.id),
            )
        } else {
            (Vec::new(), Vec::new())
        };
        // 2. Wrap through periodic / cyclic boundaries.
        let mut wrap_rotation = vec![IDENTITY_IMAGE; n];
        let mut max_radius: Real = 0.0;
        let mut lo = Vec3::repeat(Real::INFINITY);
        let mut hi = Vec3::repeat(Real::NEG_INFINITY);
        for k in 0..n {
            if !particles.flags[k].is_active() {
                continue;
            }
            materials.check_id(particles.material[k])?;
            wrap_rotation[k] = wrap_into_domain(images, particles, k);
            particles.orientation[k].renormalize();
            let x = particles.position[k];
            if !x.iter().all(|c| c.is_finite()) {
                return Err(self.non_finite(particles));
            }
            max_radius = max_radius.max(particles.radius[k]);
            lo = lo.inf(&x);
            hi = hi.sup(&x);
        }
        let cutoff = 2.0 * max_radius + params.skin;
        if let Some(period) = images.shortest_period()
            && period < 2.0 * cutoff
        {
            return Err(DemError::InvalidBoundary(format!(
                "periodic length {period} m is shorter than two neighbour cut-offs ({cutoff} m)"
            )));
        }
        // 3. Spatial re-sort by cell (inactive particles last); stable counting sort.
        if n > 0 && lo.x.is_finite() {
            let grid = Grid::new(lo, hi, cutoff, n);
            let cells = grid.cell_count();
            let cell_of: Vec<usize> = (0..n)
                .map(|k| {
                    if particles.flags[k].is_active() {
                        grid.linear(grid.coords(&particles.position[k]))
                    } else {
                        cells
                    }
                })
                .collect();
            let mut start = vec![0u32; cells + 2];
            for &c in &cell_of {
                start[c + 1] += 1;
            }
            for c in 0..=cells {
                start[c + 1] += start[c];
            }
            let mut order = vec![0u32; n];
            for (k, &c) in cell_of.iter().enumerate() {
                order[start[c] as usize] = k as u32;
                start[c] += 1;
            }
            if order.iter().enumerate().any(|(k, &o)| o as usize != k) {
                particles.permute(&order);
                wrap_rotation = order.iter().map(|&k| wrap_rotation[k as usize]).collect();
                // Published (composed over the run) for data kept outside the set.
                self.last_reorder = Some(match self.last_reorder.take() {
                    Some(before) => order.iter().map(|&k| before[k as usize]).collect(),
                    None => order.iter().map(|&k| k as usize).collect(),
                });
            }
        }
        // 4. Grid entries: real particles and their ghost images.
        let mut entry_pos = Vec::with_capacity(n);
        let mut entry_index = Vec::with_capacity(n);
        let mut entry_image = Vec::with_capacity(n);
        let mut codes = Vec::new();
        for k in 0..n {
            if !particles.flags[k].is_active() {
                continue;
            }
            let x = particles.position[k];
            entry_pos.push(x);
            entry_index.push(k as u32);
            entry_image.push(IDENTITY_IMAGE);
            if images.boundaries().has_images() {
                codes.clear();
                images.ghost_codes(&x, cutoff, &mut codes);
                for &c in &codes {
                    let g = images.apply_point(c, &x);
                    lo = lo.inf(&g);
                    hi = hi.sup(&g);
                    entry_pos.push(g);
                    entry_index.push(k as u32);
                    entry_image.push(c);
                }
            }
        }
        let entries = entry_pos.len();
        let grid = Grid::new(lo, hi, cutoff, entries.max(1));
        let cells = grid.cell_count();
        let entry_cell: Vec<usize> = entry_pos
            .iter()
            .map(|x| grid.linear(grid.coords(x)))
            .collect();
        let mut cell_start = vec![0u32; cells + 1];
        for &c in &entry_cell {
            cell_start[c + 1] += 1;
        }
        for c in 0..cells {
            cell_start[c + 1] += cell_start[c];
        }
        let mut fill = cell_start.clone();
        let mut sorted_pos = vec![Vec3::zeros(); entries];
        let mut sorted_index = vec![0u32; entries];
        let mut sorted_image = vec![0u16; entries];
        for e in 0..entries {
            let slot = &mut fill[entry_cell[e]];
            sorted_pos[*slot as usize] = entry_pos[e];
            sorted_index[*slot as usize] = entry_index[e];
            sorted_image[*slot as usize] = entry_image[e];
            *slot += 1;
        }
        // 5. Pair search, in parallel over particles; chunks concatenated in order.
        let skin = params.skin;
        let p: &ParticleSet = particles;
        let chunks: Vec<Vec<PairEntry>> = (0..n)
            .into_par_iter()
            .chunks(PARTICLE_CHUNK)
            .map(|ks| {
                let mut out = Vec::with_capacity(ks.len() * 8);
                for k in ks {
                    if !p.flags[k].is_active() {
                        continue;
                    }
                    let x = p.position[k];
                    let (rk, idk) = (p.radius[k], p.id[k]);
                    // On a decomposed run a pair of two ghosts is another rank's.
                    let ghost_k = p.flags[k].is_ghost();
                    let run_start = out.len();
                    let c = grid.coords(&x);
                    for cz in c[2].saturating_sub(1)..=(c[2] + 1).min(grid.dims[2] - 1) {
                        for cy in c[1].saturating_sub(1)..=(c[1] + 1).min(grid.dims[1] - 1) {
                            let row = grid.linear([0, cy, cz]);
                            let first = row + c[0].saturating_sub(1);
                            let last = row + (c[0] + 1).min(grid.dims[0] - 1);
                            for e in cell_start[first] as usize..cell_start[last + 1] as usize {
                                let q = sorted_index[e] as usize;
                                if p.id[q] <= idk || (ghost_k && p.flags[q].is_ghost()) {
                                    continue;
                                }
                                let reach = rk + p.radius[q] + skin;
                                if (sorted_pos[e] - x).norm_squared() < reach * reach {
                                    out.push(PairEntry {
                                        first: k as u32,
                                        second: q as u32,
                                        image: sorted_image[e],
                                    });
                                }
                            }
                        }
                    }
                    // The run in ascending (id, image) of the second body, not in grid order:
                    // the sum of the pair forces then has an order that does not depend on the
                    // grid (the bounding box, or on MPI the decomposition). The key is unique.
                    out[run_start..].sort_unstable_by_key(|e| (p.id[e.second as usize], e.image));
                }
                out
            })
            .collect();
        contacts.pairs.clear();
        for c in &chunks {
            contacts.pairs.extend_from_slice(c);
        }
        // Pairs with a non-spherical body go to the narrow phase, the rest stay on the sphere
        // pass; both keep their order.
        let shaped = p.has_shaped();
        contacts.shaped_pairs.clear();
        if shaped {
            let flags = &p.flags;
            let (narrow, plain): (Vec<PairEntry>, Vec<PairEntry>) =
                contacts.pairs.iter().partition(|e| {
                    flags[e.first as usize].is_shaped() || flags[e.second as usize].is_shaped()
                });
            contacts.pairs = plain;
            contacts.shaped_pairs = narrow;
            // The shaped pass adds its totals in this order: make it one of ids.
            let ids = &p.id;
            contacts
                .shaped_pairs
                .sort_unstable_by_key(|e| (ids[e.first as usize], ids[e.second as usize], e.image));
        }
        // 6. Carry histories over by id, rotating those whose first body was wrapped.
        let lookup = |old: &[KeyedHistory<H>], key: (u64, u64), rotation_code: u16| -> H {
            match old.binary_search_by_key(&key, |k| k.key) {
                Ok(found) => {
                    let mut h = old[found].history;
                    if rotation_code != IDENTITY_IMAGE {
                        h.rotate(&images.get(rotation_code).rotation);
                    }
                    h
                }
                Err(_) => H::default(),
            }
        };
        contacts.history = contacts
            .pairs
            .par_iter()
            .with_min_len(PAIR_CHUNK)
            .map(|e| {
                lookup(
                    &old_pairs,
                    (p.id[e.first as usize], p.id[e.second as usize]),
                    wrap_rotation[e.first as usize],
                )
            })
            .collect();
        // 7. Particle–wall pairs.
        // Triangles are binned so that each particle tests only those near it; the other walls
        // are tested by every particle. Either way a particle's entries ascend by wall index,
        // which keeps the triangles of one mesh contiguous for the force pass.
        contacts.wall_pairs.clear();
        let triangles = TriangleGrid::new(walls, max_radius + skin);
        let mut near = Vec::new();
        for k in 0..n {
            // A ghost's wall contacts are its owner's.
            if !p.flags[k].is_active() || p.flags[k].is_ghost() {
                continue;
            }
            let x = p.position[k];
            let mut test = |w: usize| {
                if let Some((distance, _)) = walls[w].distance(&x)
                    && distance < p.radius[k] + skin
                {
                    contacts.wall_pairs.push(WallEntry {
                        particle: k as u32,
                        wall: w as u32,
                    });
                }
            };
            match &triangles {
                None => (0..walls.len()).for_each(&mut test),
                Some(grid) => {
                    grid.candidates(&x, &mut near);
                    near.iter().for_each(|&w| test(w as usize));
                }
            }
        }
        contacts.shaped_wall_pairs.clear();
        if shaped {
            let (narrow, plain): (Vec<WallEntry>, Vec<WallEntry>) = contacts
                .wall_pairs
                .iter()
                .partition(|e| p.flags[e.particle as usize].is_shaped());
            contacts.wall_pairs = plain;
            contacts.shaped_wall_pairs = narrow;
        }
        // The part histories are keyed by id; those of a body wrapped through a rotational
        // boundary turn with it.
        if wrap_rotation.iter().any(|&c| c != IDENTITY_IMAGE)
            && !(contacts.part_history.is_empty() && contacts.part_wall_history.is_empty())
        {
            let index: std::collections::HashMap<u64, usize> =
                p.id.iter().enumerate().map(|(k, &id)| (id, k)).collect();
            for h in contacts
                .part_history
                .iter_mut()
                .chain(contacts.part_wall_history.iter_mut())
            {
                if let Some(&k) = index.get(&h.key.first)
                    && wrap_rotation[k] != IDENTITY_IMAGE
                {
                    h.history.rotate(&images.get(wrap_rotation[k]).rotation);
                }
            }
        }
        contacts.wall_history = contacts
            .wall_pairs
            .iter()
            .map(|e| {
                lookup(
                    &old_walls,
                    (p.id[e.particle as usize], u64::from(e.wall)),
                    wrap_rotation[e.particle as usize],
                )
            })
            .collect();
        contacts.index(&p.id);
        self.reference_positions.clone_from(&particles.position);
        self.reference_wall_origins = walls
            .iter()
            .flat_map(|w| {
                let (points, count) = w.tracked_points();
                points.into_iter().take(count)
            })
            .collect();
        self.built_for = Some((n, particles.layout_version()));
        self.stats.rebuilds += 1;
        self.stats.neighbour_seconds += clock.elapsed().as_secs_f64();
        Ok(())
    }
}

/// Brings particle `k` back into the primary domain through the periodic and cyclic
/// boundaries (at most three wraps), turning its vectors with a rotational boundary. Returns
/// the code of the last rotating wrap (its histories turn with it), or the identity. (The
/// rebuild renormalises the orientation afterwards, once.)
pub(crate) fn wrap_into_domain(images: &ImageTable, particles: &mut ParticleSet, k: usize) -> u16 {
    let mut rotation = IDENTITY_IMAGE;
    for _ in 0..3 {
        let code = images.wrap_code(&particles.position[k]);
        if code == IDENTITY_IMAGE {
            break;
        }
        let t = images.get(code);
        particles.position[k] = images.apply_point(code, &particles.position[k]);
        if t.rotates {
            particles.velocity[k] = t.rotation * particles.velocity[k];
            particles.angular_velocity[k] = t.rotation * particles.angular_velocity[k];
            particles.orientation[k] = t.rotation_quat * particles.orientation[k];
            particles.force[k] = t.rotation * particles.force[k];
            particles.torque[k] = t.rotation * particles.torque[k];
            particles.external_force[k] = t.rotation * particles.external_force[k];
            particles.external_torque[k] = t.rotation * particles.external_torque[k];
            rotation = code;
        }
    }
    rotation
}

/// Checks that the triangles of each mesh form one contiguous run of the wall list: the force
/// pass de-duplicates a particle's contacts within such a run, so a mesh split into two runs
/// would count a shared edge twice.
fn check_mesh_runs(walls: &[Wall]) -> Result<(), DemError> {
    let mut finished: Vec<u32> = Vec::new();
    let mut current: Option<u32> = None;
    for (index, wall) in walls.iter().enumerate() {
        let mesh = match wall.shape {
            crate::walls::WallShape::Triangle { mesh, .. } => Some(mesh),
            _ => None,
        };
        if mesh != current {
            if let Some(done) = current {
                finished.push(done);
            }
            if let Some(m) = mesh
                && finished.contains(&m)
            {
                return Err(CoreError::invalid(
                    format!("mesh id of wall {index}"),
                    Real::from(m),
                    "the triangles of one mesh listed as one contiguous run of walls",
                )
                .into());
            }
            current = mesh;
        }
    }
    Ok(())
}
