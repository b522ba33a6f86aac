//! Gas volume fraction (void fraction, porosity) ε_f per cell from the particles.
//!
//! ε_f,c = 1 − V_s,c / V_c, where the solid volume V_s,c of cell c collects the particles by one
//! of two methods ([`VoidFractionMethod`]):
//!
//! - **centre**: each particle's whole volume goes to the cell holding its centre (cheap; needs
//!   cells much larger than the particles);
//! - **divided**: each particle's volume is split over the cells it overlaps by sub-sampling the
//!   sphere with a fixed, deterministic point set ([`SpherePoints`]: equal-volume shells times a
//!   Fibonacci lattice on each). Every sample carries V_p / (samples inside the mesh), so the
//!   particle's total solid volume is conserved to round-off even where part of the sphere pokes
//!   through a wall, and samples beyond a cyclic patch land on the partner side.
//!
//! Optionally the solid volume is then **smoothed** ([`VoidFractionParams::smoothing_length`]):
//! an explicit diffusion of the solid fraction across internal and cyclic faces whose face
//! exchanges are exactly antisymmetric, so total solid volume is conserved to round-off. This is
//! the remedy for cells small relative to the particles (the solid fraction is spread over a
//! length L instead of piling up in one small cell).
//!
//! Finally ε_f is clamped to at least [`VoidFractionParams::minimum_gas_volume_fraction`]; every
//! cell where the clamp bites is reported in [`VoidFractionField::clamped`], together with the
//! solid volume that the clamp removed (the clamp is the only step that does not conserve it).
//!
//! The per-particle cell weights are kept ([`VoidFractionField::weights_of`]) so the particle
//! sources of the gas equations are distributed with exactly the same kernel.

use crate::CouplingError;
use crate::location::{BallScratch, CellLocator, Located};
use xdem_cfd::mesh::Mesh;
use xdem_core::{Real, Vec3, validate};

/// How the particles' volume is assigned to cells.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum VoidFractionMethod {
    /// The whole particle in the cell of its centre.
    Centre,
    /// The particle split over the cells its sample points fall in.
    Divided {
        /// Number of equal-volume radial shells (≥ 1).
        shells: usize,
        /// Points per shell on a Fibonacci lattice (≥ 1).
        points_per_shell: usize,
    },
}

impl VoidFractionMethod {
    /// The divided method with 4 shells × 16 points (64 samples per particle).
    pub const fn divided() -> Self {
        VoidFractionMethod::Divided {
            shells: 4,
            points_per_shell: 16,
        }
    }

    /// Name used in errors.
    pub fn name(&self) -> &'static str {
        match self {
            VoidFractionMethod::Centre => "centre",
            VoidFractionMethod::Divided { .. } => "divided",
        }
    }

    /// The smallest cell-to-particle volume ratio the method resolves: 1 for the centre method
    /// (a single particle must fit in its cell, or ε_f ≤ 0), and for the divided method the
    /// volume of four samples, 4/(samples) (fewer samples per cell make ε_f mostly noise).
    pub fn default_minimum_ratio(&self) -> Real {
        match *self {
            VoidFractionMethod::Centre => 1.0,
            VoidFractionMethod::Divided {
                shells,
                points_per_shell,
            } => 4.0 / (shells * points_per_shell).max(1) as Real,
        }
    }
}

/// Settings of the void-fraction computation. All SI.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VoidFractionParams {
    /// The method. Default [`VoidFractionMethod::divided`].
    pub method: VoidFractionMethod,
    /// Smallest cell volume / particle volume accepted for the cell holding a particle's centre
    /// (`None`: the method's [`VoidFractionMethod::default_minimum_ratio`], divided by
    /// (1 + (L/d)³) when smoothing over a length L spreads the particle). Default `None`.
    pub minimum_cell_to_particle_volume: Option<Real>,
    /// Smoothing length L of the conservative diffusion of the solid fraction, m (0 = off).
    /// Default 0.
    pub smoothing_length: Real,
    /// Lower clamp of ε_f, in (0, 1). Default 0.05.
    pub minimum_gas_volume_fraction: Real,
    /// Most explicit smoothing sweeps allowed (the sweep count follows from L and the smallest
    /// cell; more is an error). Default 10 000.
    pub max_smoothing_sweeps: usize,
}

impl Default for VoidFractionParams {
    fn default() -> Self {
        Self {
            method: VoidFractionMethod::divided(),
            minimum_cell_to_particle_volume: None,
            smoothing_length: 0.0,
            minimum_gas_volume_fraction: 0.05,
            max_smoothing_sweeps: 10_000,
        }
    }
}

impl VoidFractionParams {
    /// Checks every field.
    ///
    /// # Errors
    /// [`CouplingError::Core`] naming the bad field.
    pub fn validate(&self) -> Result<(), CouplingError> {
        if let VoidFractionMethod::Divided {
            shells,
            points_per_shell,
        } = self.method
        {
            validate::positive("shells", shells as Real)?;
            validate::positive("points_per_shell", points_per_shell as Real)?;
        }
        if let Some(r) = self.minimum_cell_to_particle_volume {
            validate::non_negative("minimum_cell_to_particle_volume", r)?;
        }
        validate::non_negative("smoothing_length", self.smoothing_length)?;
        validate::open_interval(
            "minimum_gas_volume_fraction",
            self.minimum_gas_volume_fraction,
            0.0,
            1.0,
        )?;
        Ok(())
    }
}

/// A fixed point set in the unit ball with equal weights: `shells` shells at the radii that split
/// the ball into equal volumes (midpoints in r³), each carrying a Fibonacci lattice of
/// `points_per_shell` points turned by the golden angle from shell to shell.
#[derive(Debug, Clone, PartialEq)]
pub struct SpherePoints {
    /// Offsets in units of the radius.
    pub points: Vec<Vec3>,
}

impl SpherePoints {
    /// The set for `shells × points_per_shell` points (both ≥ 1).
    pub fn new(shells: usize, points_per_shell: usize) -> Self {
        let golden = std::f64::consts::PI * (3.0 - 5.0_f64.sqrt());
        let mut points = Vec::with_capacity(shells * points_per_shell);
        for s in 0..shells {
            let r = ((s as Real + 0.5) / shells as Real).cbrt();
            let turn = s as Real * golden;
            for k in 0..points_per_shell {
                let z = 1.0 - (2.0 * k as Real + 1.0) / points_per_shell as Real;
                let rho = (1.0 - z * z).max(0.0).sqrt();
                let phi = k as Real * golden + turn;
                points.push(r * Vec3::new(rho * phi.cos(), rho * phi.sin(), z));
            }
        }
        Self { points }
    }
}

/// ε_f per cell and how each particle was split over cells.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VoidFractionField {
    /// ε_f per cell after smoothing and clamping.
    pub gas_volume_fraction: Vec<Real>,
    /// Solid volume per cell before the clamp (after smoothing), m³.
    pub solid_volume: Vec<Real>,
    /// Cells where the clamp bit: (cell, unclamped ε_f).
    pub clamped: Vec<(usize, Real)>,
    /// Solid volume the clamp removed, m³.
    pub clamped_solid_volume: Real,
    /// CSR offsets of [`Self::weight_cells`] / [`Self::weight_values`] per particle.
    pub weight_offsets: Vec<usize>,
    /// Cells of each particle's split (before smoothing).
    pub weight_cells: Vec<usize>,
    /// Fraction of the particle in each of those cells (sum 1 per particle).
    pub weight_values: Vec<Real>,
}

impl VoidFractionField {
    /// The (cell, fraction) pairs particle `p` was split into.
    pub fn weights_of(&self, p: usize) -> impl Iterator<Item = (usize, Real)> + '_ {
        let range = self.weight_offsets[p]..self.weight_offsets[p + 1];
        self.weight_cells[range.clone()]
            .iter()
            .copied()
            .zip(self.weight_values[range].iter().copied())
    }

    /// Total solid volume in the cells (before the clamp), summed in cell order, m³.
    pub fn total_solid_volume(&self) -> Real {
        self.solid_volume.iter().sum()
    }
}

/// ∂ε_f/∂t per cell by the backward difference (ε_new − ε_old)/dt, 1/s.
///
/// # Errors
/// [`CouplingError::Core`] for dt ≤ 0 or slices of different lengths.
pub fn gas_volume_fraction_rate(
    old: &[Real],
    new: &[Real],
    dt: Real,
) -> Result<Vec<Real>, CouplingError> {
    validate::positive("dt", dt)?;
    if old.len() != new.len() {
        return Err(xdem_core::CoreError::LengthMismatch {
            name: "old gas volume fraction".into(),
            expected: new.len(),
            actual: old.len(),
        }
        .into());
    }
    Ok(old.iter().zip(new).map(|(o, n)| (n - o) / dt).collect())
}

/// Computes ε_f on `mesh` for spheres located at `located[k]` (see
/// [`CellLocator::locate_all`]) with radii `radii` and persistent `ids` (for errors).
///
/// # Errors
/// [`CouplingError::CellTooSmall`] for the first particle whose centre cell is below the
/// method's volume ratio; [`CouplingError::Core`] for bad parameters or lengths, or when the
/// smoothing would need more than `max_smoothing_sweeps` sweeps.
pub fn compute_void_fraction(
    mesh: &Mesh,
    locator: &CellLocator,
    params: &VoidFractionParams,
    radii: &[Real],
    ids: &[u64],
    located: &[Located],
) -> Result<VoidFractionField, CouplingError> {
    let largest_radius = radii.iter().copied().fold(0.0, Real::max);
    let splits = split_particles(mesh, locator, params, radii, ids, located, largest_radius)?;
    let n_cells = mesh.n_cells();
    let mut solid_volume = vec![0.0; n_cells];
    let mut weight_offsets = Vec::with_capacity(located.len() + 1);
    let mut weight_cells = Vec::new();
    let mut weight_values = Vec::new();
    weight_offsets.push(0);
    // Fixed particle order: same bits on any thread count.
    for (k, split) in splits.into_iter().enumerate() {
        let vp = sphere_volume(radii[k]);
        for (c, w) in split {
            solid_volume[c] += w * vp;
            weight_cells.push(c);
            weight_values.push(w);
        }
        weight_offsets.push(weight_cells.len());
    }
    if params.smoothing_length > 0.0 {
        let links = SmoothingLinks::of(mesh);
        smooth_solid_volume(
            mesh.cell_volumes(),
            &links,
            params,
            &mut solid_volume,
            &NoHalo,
        )?;
    }
    Ok(clamped_field(
        mesh.cell_volumes(),
        params,
        solid_volume,
        weight_offsets,
        weight_cells,
        weight_values,
    ))
}

/// Splits every particle over the cells of `mesh` by `params.method` (a list of (cell,
/// fraction) per particle, fractions summing to 1, cells ascending), after checking the
/// lengths and every particle's centre cell against the method's volume ratio (for the
/// default ratio with smoothing, `largest_radius` is the largest radius of all particles, m).
///
/// # Errors
/// As [`compute_void_fraction`].
pub(crate) fn split_particles(
    mesh: &Mesh,
    locator: &CellLocator,
    params: &VoidFractionParams,
    radii: &[Real],
    ids: &[u64],
    located: &[Located],
    largest_radius: Real,
) -> Result<Vec<Vec<(usize, Real)>>, CouplingError> {
    use rayon::prelude::*;
    params.validate()?;
    let np = located.len();
    for (name, len) in [("radii", radii.len()), ("ids", ids.len())] {
        if len != np {
            return Err(xdem_core::CoreError::LengthMismatch {
                name: name.into(),
                expected: np,
                actual: len,
            }
            .into());
        }
    }
    let volumes = mesh.cell_volumes();
    let minimum_ratio = params.minimum_cell_to_particle_volume.unwrap_or_else(|| {
        let base = params.method.default_minimum_ratio();
        let d_ref = largest_radius * 2.0;
        if params.smoothing_length > 0.0 && d_ref > 0.0 {
            base / (1.0 + (params.smoothing_length / d_ref).powi(3))
        } else {
            base
        }
    });
    for k in 0..np {
        validate::positive("particle radius", radii[k])?;
        let vp = sphere_volume(radii[k]);
        let c = located[k].cell;
        if volumes[c] < minimum_ratio * vp {
            return Err(CouplingError::CellTooSmall {
                cell: c,
                cell_volume: volumes[c],
                particle: ids[k],
                particle_volume: vp,
                method: params.method.name(),
                minimum_ratio,
            });
        }
    }

    // Split each particle over cells (parallel, each particle writes only its own list).
    Ok(match params.method {
        VoidFractionMethod::Centre => located.iter().map(|l| vec![(l.cell, 1.0)]).collect(),
        VoidFractionMethod::Divided {
            shells,
            points_per_shell,
        } => {
            let set = SpherePoints::new(shells, points_per_shell);
            (0..np)
                .into_par_iter()
                .map_init(BallScratch::default, |ball, k| {
                    let mut counts: Vec<(usize, usize)> = Vec::new();
                    let mut inside = 0usize;
                    // The samples all lie in this ball: its faces are classified once.
                    ball.reset(located[k].cell, located[k].point, radii[k]);
                    for offset in &set.points {
                        // Walk from the particle's own cell, in the frame it was located in
                        // (the same cell as `locator.update(mesh, located[k].cell, x)`).
                        let x = located[k].point + radii[k] * offset;
                        if let Some(l) = locator.update_in_ball(mesh, ball, x) {
                            inside += 1;
                            match counts.iter_mut().find(|(c, _)| *c == l.cell) {
                                Some(entry) => entry.1 += 1,
                                None => counts.push((l.cell, 1)),
                            }
                        }
                    }
                    if inside == 0 {
                        return vec![(located[k].cell, 1.0)];
                    }
                    counts.sort_unstable_by_key(|(c, _)| *c);
                    counts
                        .into_iter()
                        .map(|(c, n)| (c, n as Real / inside as Real))
                        .collect()
                })
                .collect()
        }
    })
}

/// The field from the (smoothed) solid volume per cell: ε_f = 1 − V_s/V clamped to
/// `params.minimum_gas_volume_fraction` (the cells where the clamp bit reported), with the
/// particles' weights.
pub(crate) fn clamped_field(
    volumes: &[Real],
    params: &VoidFractionParams,
    solid_volume: Vec<Real>,
    weight_offsets: Vec<usize>,
    weight_cells: Vec<usize>,
    weight_values: Vec<Real>,
) -> VoidFractionField {
    let mut clamped = Vec::new();
    let mut clamped_solid_volume = 0.0;
    let floor = params.minimum_gas_volume_fraction;
    let gas_volume_fraction = (0..volumes.len())
        .map(|c| {
            let epsilon = 1.0 - solid_volume[c] / volumes[c];
            if epsilon < floor {
                clamped.push((c, epsilon));
                clamped_solid_volume += (floor - epsilon) * volumes[c];
                floor
            } else {
                epsilon.min(1.0)
            }
        })
        .collect();
    VoidFractionField {
        gas_volume_fraction,
        solid_volume,
        clamped,
        clamped_solid_volume,
        weight_offsets,
        weight_cells,
        weight_values,
    }
}

/// Volume of a sphere of radius `r`, m³.
pub fn sphere_volume(r: Real) -> Real {
    4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

/// The faces the smoothing moves solid volume across, with D = |S_f| / |d_PN| (m).
#[derive(Debug, Clone, Default)]
pub(crate) struct SmoothingLinks {
    /// (P, N, D) for every internal face and every cyclic face pair (once) of the mesh.
    pub cells: Vec<(usize, usize, Real)>,
    /// (P, halo slot, D) for every processor face of a sub-domain (the far cell's value is
    /// the halo's).
    pub halo: Vec<(usize, usize, Real)>,
}

impl SmoothingLinks {
    /// The links between the cells of `mesh` (no halo).
    pub fn of(mesh: &Mesh) -> Self {
        let mut links = Vec::new();
        for f in 0..mesh.n_internal_faces() {
            let d = mesh.face_area_magnitudes()[f] * mesh.delta_coeffs()[f];
            links.push((mesh.owner()[f], mesh.neighbour()[f], d));
        }
        for (p, patch) in mesh.patches().iter().enumerate() {
            let (
                Some(coupling),
                xdem_cfd::mesh::PatchKind::Cyclic {
                    neighbour_patch, ..
                },
            ) = (mesh.cyclic(p), &patch.kind)
            else {
                continue;
            };
            let Some(q) = mesh.patch_index(neighbour_patch) else {
                continue;
            };
            if q < p {
                continue; // the pair is handled from its lower-index side
            }
            for i in 0..patch.size {
                let f = patch.start + i;
                let d = mesh.face_area_magnitudes()[f] * coupling.delta_coeffs[i];
                links.push((mesh.owner()[f], coupling.neighbour_cells[i], d));
            }
        }
        Self {
            cells: links,
            halo: Vec::new(),
        }
    }
}

/// What the smoothing needs from the other ranks of a decomposed mesh: the far side of the
/// processor faces and global minima ([`NoHalo`] on a whole mesh).
pub(crate) trait SmoothingHalo {
    /// Whether the mesh is a sub-domain (every rank then takes part in every sweep's update).
    fn is_decomposed(&self) -> bool;
    /// Number of halo slots.
    fn halo_len(&self) -> usize;
    /// The smallest `value` over the ranks.
    fn global_min(&self, value: Real) -> Result<Real, CouplingError>;
    /// `halo[s]` ← the owning rank's `owned` value of the cell behind slot `s`.
    fn update(&self, owned: &[Real], halo: &mut [Real]) -> Result<(), CouplingError>;
}

/// A whole mesh: no halo, minima are local.
pub(crate) struct NoHalo;

impl SmoothingHalo for NoHalo {
    fn is_decomposed(&self) -> bool {
        false
    }
    fn halo_len(&self) -> usize {
        0
    }
    fn global_min(&self, value: Real) -> Result<Real, CouplingError> {
        Ok(value)
    }
    fn update(&self, _owned: &[Real], _halo: &mut [Real]) -> Result<(), CouplingError> {
        Ok(())
    }
}

/// Explicit diffusion of the solid fraction α = V_s/V over pseudo time L²/2 (so a point source
/// spreads with a standard deviation L per axis). Each face moves D (α_P − α_N) dτ of solid
/// volume from P to N with D = |S_f| / |d_PN| (m), exactly antisymmetric, so the total is
/// conserved to round-off; dτ ≤ ½ min V_c / Σ_f D_f keeps α non-negative (monotone scheme).
/// On a sub-domain the processor faces take α_N from the halo, both sides move the same
/// amount (the same D and the negated difference), and the sweep count is the whole mesh's.
pub(crate) fn smooth_solid_volume(
    volumes: &[Real],
    links: &SmoothingLinks,
    params: &VoidFractionParams,
    solid_volume: &mut [Real],
    halo: &dyn SmoothingHalo,
) -> Result<(), CouplingError> {
    let n_cells = volumes.len();
    let mut conductance_sum = vec![0.0; n_cells];
    for &(a, b, d) in &links.cells {
        conductance_sum[a] += d;
        conductance_sum[b] += d;
    }
    for &(a, _, d) in &links.halo {
        conductance_sum[a] += d;
    }
    let mut dtau_max = Real::INFINITY;
    for c in 0..n_cells {
        if conductance_sum[c] > 0.0 {
            dtau_max = dtau_max.min(0.5 * volumes[c] / conductance_sum[c]);
        }
    }
    let dtau_max = halo.global_min(dtau_max)?;
    if !dtau_max.is_finite() {
        return Ok(()); // a single cell: nothing to smooth
    }
    let total = 0.5 * params.smoothing_length * params.smoothing_length;
    let sweeps = (total / dtau_max).ceil().max(1.0);
    if sweeps > params.max_smoothing_sweeps as Real {
        return Err(xdem_core::CoreError::invalid(
            "smoothing_length",
            params.smoothing_length,
            format!(
                "a length needing at most max_smoothing_sweeps = {} sweeps on this mesh (needs {sweeps})",
                params.max_smoothing_sweeps
            ),
        )
        .into());
    }
    let dtau = total / sweeps;
    let mut change = vec![0.0; n_cells];
    let decomposed = halo.is_decomposed();
    let mut fraction = vec![0.0; if decomposed { n_cells } else { 0 }];
    let mut far = vec![0.0; halo.halo_len()];
    for _ in 0..sweeps as usize {
        change.iter_mut().for_each(|x| *x = 0.0);
        for &(a, b, d) in &links.cells {
            let moved = d * dtau * (solid_volume[a] / volumes[a] - solid_volume[b] / volumes[b]);
            change[a] -= moved;
            change[b] += moved;
        }
        if decomposed {
            for c in 0..n_cells {
                fraction[c] = solid_volume[c] / volumes[c];
            }
            halo.update(&fraction, &mut far)?;
        }
        for &(a, s, d) in &links.halo {
            change[a] -= d * dtau * (fraction[a] - far[s]);
        }
        for c in 0..n_cells {
            solid_volume[c] += change[c];
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::location::LocatorParams;
    use xdem_cfd::mesh::block::BoxMesh;

    #[test]
    fn sphere_points_fill_the_ball_evenly() {
        let set = SpherePoints::new(4, 16);
        assert_eq!(set.points.len(), 64);
        let mean: Vec3 = set.points.iter().sum::<Vec3>() / 64.0;
        assert!(mean.norm() < 0.05);
        // ⟨r²⟩ over the ball is 3/5.
        let r2: Real = set.points.iter().map(|p| p.norm_squared()).sum::<Real>() / 64.0;
        assert!((r2 - 0.6).abs() < 0.02);
        assert!(set.points.iter().all(|p| p.norm() < 1.0));
    }

    #[test]
    fn centre_and_divided_agree_on_the_total_and_divided_splits_across_a_face() {
        let mesh = BoxMesh {
            cells: [4, 4, 4],
            ..BoxMesh::default()
        }
        .build()
        .unwrap();
        let locator = CellLocator::new(&mesh, LocatorParams::default()).unwrap();
        let centres = vec![Vec3::new(0.5, 0.375, 0.375)]; // on the face x = 0.5
        let radii = vec![0.1];
        let mut located = Vec::new();
        locator
            .locate_all(&mesh, &centres, &[1], &[], &mut located)
            .unwrap();
        for method in [VoidFractionMethod::Centre, VoidFractionMethod::divided()] {
            let params = VoidFractionParams {
                method,
                ..VoidFractionParams::default()
            };
            let field =
                compute_void_fraction(&mesh, &locator, &params, &radii, &[1], &located).unwrap();
            let vp = sphere_volume(0.1);
            assert!((field.total_solid_volume() - vp).abs() < 1e-15);
            let occupied = field.solid_volume.iter().filter(|&&v| v > 0.0).count();
            match method {
                VoidFractionMethod::Centre => assert_eq!(occupied, 1),
                _ => assert_eq!(occupied, 2),
            }
        }
    }

    /// The divided split is the point-by-point one: on the paper's quarter cylinder, for
    /// particles from a fifth of a cell to two cells across (some pushed against the walls
    /// and across the cyclic sides), each particle's cells and fractions are exactly those
    /// of locating every sample with `CellLocator::update` from the particle's cell.
    #[test]
    fn divided_split_is_the_point_by_point_split() {
        let mesh = xdem_cfd::mesh::cylinder::CylinderSector::paper_geometry_1()
            .build()
            .unwrap();
        let locator = CellLocator::new(&mesh, LocatorParams::default()).unwrap();
        let mut state = 5u64;
        let mut next = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as Real / (1u64 << 53) as Real
        };
        let (mut centres, mut radii) = (Vec::new(), Vec::new());
        while centres.len() < 200 {
            let phi = 1.7 * next() - 0.07;
            let (r, z) = (0.228 * next(), 0.3 * next());
            let x = Vec3::new(r * phi.cos(), r * phi.sin(), z);
            if locator.locate(&mesh, x).is_some() {
                centres.push(x);
                radii.push(0.002 + 0.02 * next());
            }
        }
        let ids: Vec<u64> = (0..centres.len() as u64).collect();
        let mut located = Vec::new();
        locator
            .locate_all(&mesh, &centres, &ids, &[], &mut located)
            .unwrap();
        let params = VoidFractionParams {
            minimum_cell_to_particle_volume: Some(0.0),
            ..VoidFractionParams::default()
        };
        let field =
            compute_void_fraction(&mesh, &locator, &params, &radii, &ids, &located).unwrap();
        let set = SpherePoints::new(4, 16);
        for (k, l) in located.iter().enumerate() {
            let mut counts: Vec<(usize, usize)> = Vec::new();
            for o in &set.points {
                if let Some(s) = locator.update(&mesh, l.cell, l.point + radii[k] * o) {
                    match counts.iter_mut().find(|(c, _)| *c == s.cell) {
                        Some(entry) => entry.1 += 1,
                        None => counts.push((s.cell, 1)),
                    }
                }
            }
            let inside: usize = counts.iter().map(|(_, n)| n).sum();
            counts.sort_unstable();
            let expected: Vec<(usize, Real)> = counts
                .iter()
                .map(|&(c, n)| (c, n as Real / inside as Real))
                .collect();
            assert_eq!(
                field.weights_of(k).collect::<Vec<_>>(),
                expected,
                "particle {k}"
            );
        }
        assert!(field.weight_cells.len() > 2 * centres.len());
    }

    #[test]
    fn too_small_cells_are_a_typed_error_and_the_clamp_reports() {
        let mesh = BoxMesh {
            cells: [10, 10, 10],
            ..BoxMesh::default()
        }
        .build()
        .unwrap();
        let locator = CellLocator::new(&mesh, LocatorParams::default()).unwrap();
        let centres = vec![Vec3::new(0.55, 0.55, 0.55)];
        let mut located = Vec::new();
        locator
            .locate_all(&mesh, &centres, &[42], &[], &mut located)
            .unwrap();
        let centre = VoidFractionParams {
            method: VoidFractionMethod::Centre,
            ..VoidFractionParams::default()
        };
        let err =
            compute_void_fraction(&mesh, &locator, &centre, &[0.1], &[42], &located).unwrap_err();
        assert!(matches!(
            err,
            CouplingError::CellTooSmall { particle: 42, .. }
        ));
        // A particle of 0.97 cell volumes: accepted, and the clamp bites in its cell.
        let r = (0.97 * 1e-3 / sphere_volume(1.0)).cbrt();
        let field = compute_void_fraction(&mesh, &locator, &centre, &[r], &[42], &located).unwrap();
        assert_eq!(field.clamped.len(), 1);
        assert!((field.clamped[0].1 - 0.03).abs() < 1e-12);
        assert!((field.clamped_solid_volume - 0.02 * 1e-3).abs() < 1e-15);
        assert_eq!(field.gas_volume_fraction[field.clamped[0].0], 0.05);
    }

    #[test]
    fn smoothing_conserves_and_spreads() {
        let mesh = BoxMesh {
            cells: [12, 12, 12],
            ..BoxMesh::default()
        }
        .build()
        .unwrap();
        let locator = CellLocator::new(&mesh, LocatorParams::default()).unwrap();
        let centres = vec![Vec3::new(0.5, 0.5, 0.5)];
        let mut located = Vec::new();
        locator
            .locate_all(&mesh, &centres, &[1], &[], &mut located)
            .unwrap();
        let r = 0.08;
        let plain = VoidFractionParams::default();
        let smooth = VoidFractionParams {
            smoothing_length: 0.15,
            ..plain
        };
        let a = compute_void_fraction(&mesh, &locator, &plain, &[r], &[1], &located).unwrap();
        let b = compute_void_fraction(&mesh, &locator, &smooth, &[r], &[1], &located).unwrap();
        let vp = sphere_volume(r);
        assert!((b.total_solid_volume() - vp).abs() < 1e-14 * vp.max(1.0));
        let peak = |f: &VoidFractionField| f.solid_volume.iter().copied().fold(0.0, Real::max);
        assert!(peak(&b) < 0.5 * peak(&a));
        assert!(b.solid_volume.iter().all(|&v| v >= 0.0));
    }
}
