//! [`ParticleSet`]: the particle state as a structure of arrays.
//!
//! Every column is a `Vec` of the same length, private to the crate so that the pipeline's hot
//! loops index it directly while everyone else reads it through slices
//! ([`ParticleSet::positions`], …) and changes it only through methods that keep the columns
//! consistent: no column can be resized from outside, and columns tied together (radius, mass
//! and inertia; flags and shape) change together. Index `k` in every column is the same
//! particle. Indices change when the pipeline re-sorts the particles spatially (see
//! [`ParticleSet::layout_version`]); the persistent id ([`ParticleSet::ids`]) never changes.

use crate::body_shape::BodyShape;
use crate::error::DemError;
use crate::materials::MaterialId;
use crate::shape::Shape;
use std::collections::HashMap;
use xdem_core::{CoreError, Real, UnitQuat, Vec3};

/// Which registered shape a non-spherical body has ([`ParticleSet::add_shape`] returns it):
/// its position in [`ParticleSet::shapes`]; [`ShapeId::SPHERE`] for a plain sphere.
///
/// Saved as the bare index (`serde(transparent)`), so checkpoints keep their bytes.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(transparent)]
pub struct ShapeId(u32);

impl ShapeId {
    /// The shape of a plain sphere (no registered shape).
    pub const SPHERE: Self = Self(u32::MAX);

    /// The shape at position `index` of [`ParticleSet::shapes`].
    #[inline]
    pub const fn new(index: u32) -> Self {
        Self(index)
    }

    /// Position in [`ParticleSet::shapes`] (`u32::MAX` for [`ShapeId::SPHERE`]).
    #[inline]
    pub const fn index(self) -> usize {
        self.0 as usize
    }

    /// Position in [`ParticleSet::shapes`], as stored.
    #[inline]
    pub const fn get(self) -> u32 {
        self.0
    }

    /// Whether this is [`ShapeId::SPHERE`].
    #[inline]
    pub const fn is_sphere(self) -> bool {
        self.0 == u32::MAX
    }
}

impl std::fmt::Display for ShapeId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

/// Bit flags of one particle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct ParticleFlags(pub u8);

impl ParticleFlags {
    /// The particle takes part in contacts and integration.
    pub const ACTIVE: u8 = 1;
    /// The particle is held in place (not integrated) but still exerts contact forces.
    pub const FIXED: u8 = 2;
    /// The particle is a non-spherical body ([`ParticleSet::shape_ids`] names its shape): its
    /// contacts go through the narrow phase and its rotation through the full inertia tensor.
    pub const SHAPED: u8 = 4;
    /// The particle is a ghost: a copy of a particle owned by another rank of a decomposed run
    /// (always together with [`ParticleFlags::FIXED`]: this rank does not integrate it).
    pub const GHOST: u8 = 8;

    /// Active and free: the default for a new particle.
    pub const fn free() -> Self {
        Self(Self::ACTIVE)
    }
    /// Active and fixed in place.
    pub const fn fixed() -> Self {
        Self(Self::ACTIVE | Self::FIXED)
    }
    /// Whether the particle takes part in the simulation.
    #[inline]
    pub const fn is_active(self) -> bool {
        self.0 & Self::ACTIVE != 0
    }
    /// Whether the particle is held in place.
    #[inline]
    pub const fn is_fixed(self) -> bool {
        self.0 & Self::FIXED != 0
    }
    /// Whether the particle is a non-spherical body.
    #[inline]
    pub const fn is_shaped(self) -> bool {
        self.0 & Self::SHAPED != 0
    }
    /// Whether the particle is a ghost copy of another rank's particle.
    #[inline]
    pub const fn is_ghost(self) -> bool {
        self.0 & Self::GHOST != 0
    }
    /// Whether the integrator moves the particle (active and not fixed).
    #[inline]
    pub const fn is_moving(self) -> bool {
        self.0 & (Self::ACTIVE | Self::FIXED) == Self::ACTIVE
    }
}

/// Every column of one particle, as a decomposed run sends it to another rank.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct ParticleRecord {
    pub(crate) id: u64,
    pub(crate) position: Vec3,
    pub(crate) velocity: Vec3,
    pub(crate) orientation: UnitQuat,
    pub(crate) angular_velocity: Vec3,
    pub(crate) force: Vec3,
    pub(crate) torque: Vec3,
    pub(crate) radius: Real,
    pub(crate) mass: Real,
    pub(crate) inertia: Real,
    pub(crate) principal_inertia: Vec3,
    pub(crate) shape: ShapeId,
    pub(crate) material: MaterialId,
    pub(crate) flags: ParticleFlags,
    pub(crate) external_force: Vec3,
    pub(crate) external_torque: Vec3,
    pub(crate) heat_input: Real,
}

/// Everything needed to add one sphere; mass and moment of inertia follow from radius and
/// density.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SphereSpec {
    /// Centre, m.
    pub position: Vec3,
    /// Radius, m (> 0).
    pub radius: Real,
    /// Apparent density, kg/m³ (> 0).
    pub density: Real,
    /// Translational velocity, m/s.
    pub velocity: Vec3,
    /// Angular velocity in the world frame, rad/s.
    pub angular_velocity: Vec3,
    /// Orientation (body frame → world frame).
    pub orientation: UnitQuat,
    /// Material in the [`crate::MaterialTable`].
    pub material: MaterialId,
    /// Hold the particle in place.
    pub fixed: bool,
}

impl Default for SphereSpec {
    fn default() -> Self {
        Self {
            position: Vec3::zeros(),
            radius: 0.01,
            density: 1000.0,
            velocity: Vec3::zeros(),
            angular_velocity: Vec3::zeros(),
            orientation: UnitQuat::identity(),
            material: MaterialId::default(),
            fixed: false,
        }
    }
}

/// A particle already placed, for the overlap check of [`ParticleSet::add_spheres`]: centre,
/// (bounding) radius, id, and the index of an existing shaped body (checked exactly).
type Placed = (Vec3, Real, u64, Option<usize>);

/// Everything needed to add one non-spherical body ([`ParticleSet::add_body`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BodySpec {
    /// The shape, as [`ParticleSet::add_shape`] returned it.
    pub shape: ShapeId,
    /// Centre of mass, m.
    pub position: Vec3,
    /// Rotation of the shape's own frame (the frame its points were given in) into the world.
    pub orientation: UnitQuat,
    /// Density, kg/m³ (> 0).
    pub density: Real,
    /// Velocity of the centre of mass, m/s.
    pub velocity: Vec3,
    /// Angular velocity in the world frame, rad/s.
    pub angular_velocity: Vec3,
    /// Material in the [`crate::MaterialTable`].
    pub material: MaterialId,
    /// Hold the body in place.
    pub fixed: bool,
}

impl Default for BodySpec {
    fn default() -> Self {
        Self {
            shape: ShapeId::new(0),
            position: Vec3::zeros(),
            orientation: UnitQuat::identity(),
            density: 1000.0,
            velocity: Vec3::zeros(),
            angular_velocity: Vec3::zeros(),
            material: MaterialId::default(),
            fixed: false,
        }
    }
}

/// The particle state, one column per quantity (structure of arrays). All SI.
///
/// The state lives here and only here: pipelines own scratch memory, so a restart needs only
/// the sets. Non-spherical bodies ([`ParticleSet::add_body`]) are particles too: their radius
/// is the bounding radius the broad phase uses, their [`ShapeId`] ([`ParticleSet::shape_ids`])
/// names their [`BodyShape`] in [`ParticleSet::shapes`], their orientation turns their
/// principal frame into the world and [`ParticleSet::principal_inertias`] holds their
/// principal moments.
///
/// The columns are read through slices and changed through methods that keep them
/// consistent (see the module documentation); a set read from a file is checked as it is
/// decoded.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "SavedParticleSet")]
pub struct ParticleSet {
    /// Persistent particle id (never reused, unchanged by re-sorting).
    pub(crate) id: Vec<u64>,
    /// Centre of mass, m.
    pub(crate) position: Vec<Vec3>,
    /// Velocity of the centre of mass, m/s.
    pub(crate) velocity: Vec<Vec3>,
    /// Orientation, body frame → world frame.
    pub(crate) orientation: Vec<UnitQuat>,
    /// Angular velocity in the world frame, rad/s.
    pub(crate) angular_velocity: Vec<Vec3>,
    /// Total force of the last step (contacts, walls, gravity, external), N.
    pub(crate) force: Vec<Vec3>,
    /// Total torque about the centre of the last step, N m.
    pub(crate) torque: Vec<Vec3>,
    /// Radius, m.
    pub(crate) radius: Vec<Real>,
    /// Mass, kg.
    pub(crate) mass: Vec<Real>,
    /// Scalar moment of inertia about the centre, kg m² (2/5 m r² for a solid sphere; the
    /// mean principal moment of a non-spherical body, used by rolling laws and time-step
    /// checks).
    pub(crate) inertia: Vec<Real>,
    /// Principal moments of inertia, kg m² (all equal for a sphere).
    pub(crate) principal_inertia: Vec<Vec3>,
    /// Shape in [`ParticleSet::shapes`], or [`ShapeId::SPHERE`] for a plain sphere.
    pub(crate) shape: Vec<ShapeId>,
    /// Material index into the [`crate::MaterialTable`].
    pub(crate) material: Vec<MaterialId>,
    /// Active / fixed flags.
    pub(crate) flags: Vec<ParticleFlags>,
    /// Force applied from outside the DEM (drag, buoyancy from the coupling), N. Kept until
    /// overwritten.
    pub(crate) external_force: Vec<Vec3>,
    /// Torque applied from outside the DEM, N m. Kept until overwritten.
    pub(crate) external_torque: Vec<Vec3>,
    /// Heat input from outside (convection, radiation, contact conduction), W. The DEM only
    /// carries it (through re-sorts) for the coupling and conversion crates.
    pub(crate) heat_input: Vec<Real>,
    /// The shapes of the non-spherical bodies (shared by every particle that names them).
    pub(crate) shapes: Vec<BodyShape>,
    next_id: u64,
    layout_version: u64,
    /// Admissible overlap of a newly added particle with existing ones, m.
    pub overlap_tolerance: Real,
}

/// A [`ParticleSet`] as read from a file (a checkpoint), before its columns are checked: the
/// same fields in the same order, so the encoding is the set's own.
#[derive(serde::Deserialize)]
struct SavedParticleSet {
    id: Vec<u64>,
    position: Vec<Vec3>,
    velocity: Vec<Vec3>,
    orientation: Vec<UnitQuat>,
    angular_velocity: Vec<Vec3>,
    force: Vec<Vec3>,
    torque: Vec<Vec3>,
    radius: Vec<Real>,
    mass: Vec<Real>,
    inertia: Vec<Real>,
    principal_inertia: Vec<Vec3>,
    shape: Vec<ShapeId>,
    material: Vec<MaterialId>,
    flags: Vec<ParticleFlags>,
    external_force: Vec<Vec3>,
    external_torque: Vec<Vec3>,
    heat_input: Vec<Real>,
    shapes: Vec<BodyShape>,
    next_id: u64,
    layout_version: u64,
    overlap_tolerance: Real,
}

impl TryFrom<SavedParticleSet> for ParticleSet {
    type Error = DemError;

    /// The set, if its columns fit together: one entry per particle in every column, and every
    /// non-spherical body naming a registered shape. This is the only way into a set other
    /// than its own methods, so the pipeline may index every column by any particle index.
    fn try_from(saved: SavedParticleSet) -> Result<Self, DemError> {
        let set = Self {
            id: saved.id,
            position: saved.position,
            velocity: saved.velocity,
            orientation: saved.orientation,
            angular_velocity: saved.angular_velocity,
            force: saved.force,
            torque: saved.torque,
            radius: saved.radius,
            mass: saved.mass,
            inertia: saved.inertia,
            principal_inertia: saved.principal_inertia,
            shape: saved.shape,
            material: saved.material,
            flags: saved.flags,
            external_force: saved.external_force,
            external_torque: saved.external_torque,
            heat_input: saved.heat_input,
            shapes: saved.shapes,
            next_id: saved.next_id,
            layout_version: saved.layout_version,
            overlap_tolerance: saved.overlap_tolerance,
        };
        set.check_columns()?;
        if let Some(k) = (0..set.len())
            .find(|&k| set.flags[k].is_shaped() && set.shape[k].index() >= set.shapes.len())
        {
            return Err(DemError::InvalidShape(format!(
                "body {} names shape {} but the set has {} shapes",
                set.id[k],
                set.shape[k],
                set.shapes.len()
            )));
        }
        Ok(set)
    }
}

impl ParticleSet {
    /// An empty set with overlap tolerance 1 nm.
    pub fn new() -> Self {
        Self {
            overlap_tolerance: 1e-9,
            ..Self::default()
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Persistent particle ids, one per particle (never reused, unchanged by re-sorting).
    #[inline]
    pub fn ids(&self) -> &[u64] {
        &self.id
    }

    /// Centres of mass, m.
    #[inline]
    pub fn positions(&self) -> &[Vec3] {
        &self.position
    }

    /// Centres of mass, m, for moving particles by hand. The set caches nothing that depends
    /// on them; the pipeline notices the displacement at its next step (and rebuilds its
    /// neighbour list if a particle moved more than half the skin), but the force columns
    /// stay those of the old positions until then (call [`crate::DemPipeline::invalidate`] to
    /// have them re-evaluated). Non-finite values are reported by the next step.
    #[inline]
    pub fn positions_mut(&mut self) -> &mut [Vec3] {
        &mut self.position
    }

    /// Velocities of the centres of mass, m/s.
    #[inline]
    pub fn velocities(&self) -> &[Vec3] {
        &self.velocity
    }

    /// Velocities of the centres of mass, m/s, to set by hand (any finite value; a
    /// non-finite one is reported by the next step).
    #[inline]
    pub fn velocities_mut(&mut self) -> &mut [Vec3] {
        &mut self.velocity
    }

    /// Orientations, body frame → world frame.
    #[inline]
    pub fn orientations(&self) -> &[UnitQuat] {
        &self.orientation
    }

    /// Angular velocities in the world frame, rad/s.
    #[inline]
    pub fn angular_velocities(&self) -> &[Vec3] {
        &self.angular_velocity
    }

    /// Angular velocities in the world frame, rad/s, to set by hand (any finite value).
    #[inline]
    pub fn angular_velocities_mut(&mut self) -> &mut [Vec3] {
        &mut self.angular_velocity
    }

    /// Total forces of the last step (contacts, walls, gravity, external), N.
    #[inline]
    pub fn forces(&self) -> &[Vec3] {
        &self.force
    }

    /// Total torques about the centres of the last step, N m.
    #[inline]
    pub fn torques(&self) -> &[Vec3] {
        &self.torque
    }

    /// Radii, m (the bounding radius of a non-spherical body).
    #[inline]
    pub fn radii(&self) -> &[Real] {
        &self.radius
    }

    /// Masses, kg.
    #[inline]
    pub fn masses(&self) -> &[Real] {
        &self.mass
    }

    /// Scalar moments of inertia about the centres, kg m² (2/5 m r² for a solid sphere; the
    /// mean principal moment of a non-spherical body).
    #[inline]
    pub fn inertias(&self) -> &[Real] {
        &self.inertia
    }

    /// Principal moments of inertia, kg m² (all equal for a sphere).
    #[inline]
    pub fn principal_inertias(&self) -> &[Vec3] {
        &self.principal_inertia
    }

    /// Shape of each particle in [`ParticleSet::shapes`], [`ShapeId::SPHERE`] for a plain
    /// sphere.
    #[inline]
    pub fn shape_ids(&self) -> &[ShapeId] {
        &self.shape
    }

    /// Material of each particle in the [`crate::MaterialTable`].
    #[inline]
    pub fn material_ids(&self) -> &[MaterialId] {
        &self.material
    }

    /// Active / fixed / shaped flags.
    #[inline]
    pub fn flags(&self) -> &[ParticleFlags] {
        &self.flags
    }

    /// Forces applied from outside the DEM (drag, buoyancy from the coupling), N. Kept until
    /// overwritten.
    #[inline]
    pub fn external_forces(&self) -> &[Vec3] {
        &self.external_force
    }

    /// Forces applied from outside the DEM, N, to set (any finite value).
    #[inline]
    pub fn external_forces_mut(&mut self) -> &mut [Vec3] {
        &mut self.external_force
    }

    /// Torques applied from outside the DEM, N m. Kept until overwritten.
    #[inline]
    pub fn external_torques(&self) -> &[Vec3] {
        &self.external_torque
    }

    /// Torques applied from outside the DEM, N m, to set (any finite value).
    #[inline]
    pub fn external_torques_mut(&mut self) -> &mut [Vec3] {
        &mut self.external_torque
    }

    /// Heat inputs from outside (convection, radiation, contact conduction), W. The DEM only
    /// carries them (through re-sorts) for the coupling and conversion crates.
    #[inline]
    pub fn heat_inputs(&self) -> &[Real] {
        &self.heat_input
    }

    /// Heat inputs from outside, W, to set (any finite value).
    #[inline]
    pub fn heat_inputs_mut(&mut self) -> &mut [Real] {
        &mut self.heat_input
    }

    /// The registered shapes of the non-spherical bodies ([`ParticleSet::add_shape`]), shared
    /// by every particle that names them.
    #[inline]
    pub fn shapes(&self) -> &[BodyShape] {
        &self.shapes
    }

    /// The id of particle `k`, or an error naming the index if it is past the set.
    fn check_index(&self, k: usize) -> Result<u64, DemError> {
        self.id.get(k).copied().ok_or_else(|| {
            CoreError::invalid(
                "particle index",
                k as Real,
                format!("an index below the particle count {}", self.len()),
            )
            .into()
        })
    }

    /// Takes particle `k` out of the simulation (it keeps its index and its columns, but no
    /// longer moves, touches or counts in the totals): a particle that left the domain. Call
    /// [`crate::DemPipeline::invalidate`] afterwards so the neighbour list forgets it.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] for an index past the set.
    pub fn deactivate(&mut self, k: usize) -> Result<(), DemError> {
        self.check_index(k)?;
        self.flags[k].0 &= !ParticleFlags::ACTIVE;
        Ok(())
    }

    /// Gives sphere `k` a new radius `radius` (m) and mass `mass` (kg), and the moment of
    /// inertia of a solid sphere, I = 0.4 m r² (also as its three principal moments): a
    /// particle shrinking or growing by conversion.
    ///
    /// # Errors
    /// [`CoreError::InvalidParameter`] for an index past the set; [`DemError::InvalidParticle`]
    /// naming the particle for a non-spherical body or a radius or mass that is not finite and
    /// > 0. The set is then unchanged.
    pub fn set_sphere_size(&mut self, k: usize, radius: Real, mass: Real) -> Result<(), DemError> {
        let id = self.check_index(k)?;
        let bad = |quantity, value, expected| DemError::InvalidParticle {
            id,
            quantity,
            value,
            expected,
        };
        if self.flags[k].is_shaped() {
            return Err(bad("radius", radius, "a sphere, not a non-spherical body"));
        }
        if !(radius.is_finite() && radius > 0.0) {
            return Err(bad("radius", radius, "a finite value > 0"));
        }
        if !(mass.is_finite() && mass > 0.0) {
            return Err(bad("mass", mass, "a finite value > 0"));
        }
        let inertia = 0.4 * mass * radius * radius;
        self.radius[k] = radius;
        self.mass[k] = mass;
        self.inertia[k] = inertia;
        self.principal_inertia[k] = Vec3::repeat(inertia);
        Ok(())
    }

    /// Counter that changes whenever indices change (re-sort, removal). Code that caches
    /// indices compares it with the value it saw.
    pub fn layout_version(&self) -> u64 {
        self.layout_version
    }

    /// Current index of the particle with persistent id `id` (linear search).
    pub fn index_of(&self, id: u64) -> Option<usize> {
        self.id.iter().position(|&x| x == id)
    }

    /// Checks that every column has one entry per particle (a set read from a file; the
    /// methods keep it so).
    ///
    /// # Errors
    /// [`CoreError::LengthMismatch`] naming the first column of the wrong length.
    fn check_columns(&self) -> Result<(), DemError> {
        let n = self.id.len();
        let lengths = [
            ("position", self.position.len()),
            ("velocity", self.velocity.len()),
            ("orientation", self.orientation.len()),
            ("angular_velocity", self.angular_velocity.len()),
            ("force", self.force.len()),
            ("torque", self.torque.len()),
            ("radius", self.radius.len()),
            ("mass", self.mass.len()),
            ("inertia", self.inertia.len()),
            ("principal_inertia", self.principal_inertia.len()),
            ("shape", self.shape.len()),
            ("material", self.material.len()),
            ("flags", self.flags.len()),
            ("external_force", self.external_force.len()),
            ("external_torque", self.external_torque.len()),
            ("heat_input", self.heat_input.len()),
        ];
        for (name, len) in lengths {
            if len != n {
                return Err(CoreError::LengthMismatch {
                    name: name.into(),
                    expected: n,
                    actual: len,
                }
                .into());
            }
        }
        Ok(())
    }

    /// The id the next added particle will get.
    pub fn next_id(&self) -> u64 {
        self.next_id
    }

    /// Validates `spec` as if it became particle `id`.
    fn check_spec(id: u64, spec: &SphereSpec) -> Result<(), DemError> {
        let bad = |quantity, value, expected| DemError::InvalidParticle {
            id,
            quantity,
            value,
            expected,
        };
        if !(spec.radius.is_finite() && spec.radius > 0.0) {
            return Err(bad("radius", spec.radius, "a finite value > 0"));
        }
        if !(spec.density.is_finite() && spec.density > 0.0) {
            return Err(bad("density", spec.density, "a finite value > 0"));
        }
        for (quantity, v) in [
            ("position", &spec.position),
            ("velocity", &spec.velocity),
            ("angular_velocity", &spec.angular_velocity),
        ] {
            if let Some(&c) = v.iter().find(|c| !c.is_finite()) {
                return Err(bad(quantity, c, "finite components"));
            }
        }
        if let Some(&c) = spec.orientation.coords.iter().find(|c| !c.is_finite()) {
            return Err(bad("orientation", c, "finite components"));
        }
        Ok(())
    }

    fn push_unchecked(&mut self, spec: &SphereSpec) -> u64 {
        let id = self.next_id;
        self.next_id += 1;
        let mass = spec.density * 4.0 / 3.0 * std::f64::consts::PI * spec.radius.powi(3);
        self.id.push(id);
        self.position.push(spec.position);
        self.velocity.push(spec.velocity);
        self.orientation.push(spec.orientation);
        self.angular_velocity.push(spec.angular_velocity);
        self.force.push(Vec3::zeros());
        self.torque.push(Vec3::zeros());
        self.radius.push(spec.radius);
        self.mass.push(mass);
        let inertia = 0.4 * mass * spec.radius * spec.radius;
        self.inertia.push(inertia);
        self.principal_inertia.push(Vec3::repeat(inertia));
        self.shape.push(ShapeId::SPHERE);
        self.material.push(spec.material);
        self.flags.push(if spec.fixed {
            ParticleFlags::fixed()
        } else {
            ParticleFlags::free()
        });
        self.external_force.push(Vec3::zeros());
        self.external_torque.push(Vec3::zeros());
        self.heat_input.push(0.0);
        id
    }

    /// Adds one solid sphere (m = ρ 4/3 π r³, I = 2/5 m r²) and returns its id.
    ///
    /// Checks the new sphere against every existing active particle (O(n)); use
    /// [`ParticleSet::add_spheres`] for many at once.
    ///
    /// # Errors
    /// [`DemError::InvalidParticle`] for a non-positive or non-finite radius or density or a
    /// non-finite vector; [`DemError::Overlap`] if it overlaps an existing particle by more than
    /// [`ParticleSet::overlap_tolerance`].
    pub fn add_sphere(&mut self, spec: SphereSpec) -> Result<u64, DemError> {
        let id = self.next_id;
        Self::check_spec(id, &spec)?;
        for k in 0..self.len() {
            if !self.flags[k].is_active() {
                continue;
            }
            let mut overlap =
                spec.radius + self.radius[k] - (spec.position - self.position[k]).norm();
            if overlap > 0.0 && self.flags[k].is_shaped() {
                overlap = self.sphere_overlap(k, &spec.position, spec.radius);
            }
            if overlap > self.overlap_tolerance {
                return Err(DemError::Overlap {
                    id,
                    other: self.id[k],
                    overlap,
                    tolerance: self.overlap_tolerance,
                });
            }
        }
        Ok(self.push_unchecked(&spec))
    }

    /// Largest overlap of a sphere (centre `x`, radius `r`) with the shaped body `k`, m.
    fn sphere_overlap(&self, k: usize, x: &Vec3, r: Real) -> Real {
        let sphere = crate::narrow_phase::BodyPose {
            shape: None,
            radius: r,
            position: *x,
            orientation: UnitQuat::identity(),
        };
        self.overlap_with(k, &sphere)
    }

    /// Largest overlap of the body at `pose` with particle `k` through the narrow phase, m.
    fn overlap_with(&self, k: usize, pose: &crate::narrow_phase::BodyPose<'_>) -> Real {
        let particle = crate::narrow_phase::BodyPose {
            shape: self.shape_of(k),
            radius: self.radius[k],
            position: self.position[k],
            orientation: self.orientation[k],
        };
        let mut touching = Vec::new();
        crate::narrow_phase::body_contacts(pose, &particle, &mut touching);
        touching.iter().map(|c| c.depth).fold(0.0, Real::max)
    }

    /// Adds many spheres at once, checking overlaps with a hash grid (O(n)). Either all are
    /// added or none.
    ///
    /// # Errors
    /// As [`ParticleSet::add_sphere`], for the first offending sphere.
    pub fn add_spheres(&mut self, specs: &[SphereSpec]) -> Result<Vec<u64>, DemError> {
        let first_id = self.next_id;
        let mut max_radius: Real = 0.0;
        for (k, spec) in specs.iter().enumerate() {
            Self::check_spec(first_id + k as u64, spec)?;
            max_radius = max_radius.max(spec.radius);
        }
        for k in 0..self.len() {
            if self.flags[k].is_active() {
                max_radius = max_radius.max(self.radius[k]);
            }
        }
        let cell = (2.0 * max_radius).max(Real::MIN_POSITIVE);
        let key = |x: &Vec3| {
            [
                (x.x / cell).floor() as i64,
                (x.y / cell).floor() as i64,
                (x.z / cell).floor() as i64,
            ]
        };
        // Everything placed so far, bucketed by cell.
        let mut grid: HashMap<[i64; 3], Vec<Placed>> = HashMap::new();
        for k in 0..self.len() {
            if self.flags[k].is_active() {
                grid.entry(key(&self.position[k])).or_default().push((
                    self.position[k],
                    self.radius[k],
                    self.id[k],
                    self.flags[k].is_shaped().then_some(k),
                ));
            }
        }
        for (k, spec) in specs.iter().enumerate() {
            let id = first_id + k as u64;
            let c = key(&spec.position);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let Some(bucket) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) else {
                            continue;
                        };
                        for &(x, r, other, shaped) in bucket {
                            let mut overlap = spec.radius + r - (spec.position - x).norm();
                            if let Some(body) = shaped
                                && overlap > 0.0
                            {
                                overlap = self.sphere_overlap(body, &spec.position, spec.radius);
                            }
                            if overlap > self.overlap_tolerance {
                                return Err(DemError::Overlap {
                                    id,
                                    other,
                                    overlap,
                                    tolerance: self.overlap_tolerance,
                                });
                            }
                        }
                    }
                }
            }
            grid.entry(c)
                .or_default()
                .push((spec.position, spec.radius, id, None));
        }
        Ok(specs.iter().map(|s| self.push_unchecked(s)).collect())
    }

    /// Every column of particle `k` (for sending it to another rank).
    pub(crate) fn record(&self, k: usize) -> ParticleRecord {
        ParticleRecord {
            id: self.id[k],
            position: self.position[k],
            velocity: self.velocity[k],
            orientation: self.orientation[k],
            angular_velocity: self.angular_velocity[k],
            force: self.force[k],
            torque: self.torque[k],
            radius: self.radius[k],
            mass: self.mass[k],
            inertia: self.inertia[k],
            principal_inertia: self.principal_inertia[k],
            shape: self.shape[k],
            material: self.material[k],
            flags: self.flags[k],
            external_force: self.external_force[k],
            external_torque: self.external_torque[k],
            heat_input: self.heat_input[k],
        }
    }

    /// Appends a particle with its own id (one received from another rank); ids handed out
    /// later stay above it.
    pub(crate) fn push_record(&mut self, r: &ParticleRecord) {
        self.id.push(r.id);
        self.position.push(r.position);
        self.velocity.push(r.velocity);
        self.orientation.push(r.orientation);
        self.angular_velocity.push(r.angular_velocity);
        self.force.push(r.force);
        self.torque.push(r.torque);
        self.radius.push(r.radius);
        self.mass.push(r.mass);
        self.inertia.push(r.inertia);
        self.principal_inertia.push(r.principal_inertia);
        self.shape.push(r.shape);
        self.material.push(r.material);
        self.flags.push(r.flags);
        self.external_force.push(r.external_force);
        self.external_torque.push(r.external_torque);
        self.heat_input.push(r.heat_input);
        self.next_id = self.next_id.max(r.id + 1);
        self.layout_version += 1;
    }

    /// Makes the next handed-out id at least `next_id` (a set gathered from ranks).
    pub(crate) fn raise_next_id(&mut self, next_id: u64) {
        self.next_id = self.next_id.max(next_id);
    }

    /// Keeps the particles whose `keep` entry is true, in their order.
    pub(crate) fn retain(&mut self, keep: &[bool]) {
        let order: Vec<u32> = (0..self.len() as u32)
            .filter(|&k| keep[k as usize])
            .collect();
        self.permute(&order);
    }

    /// Reorders every column so that new index `k` holds the particle that was at
    /// `order[k]`. `order` must be a permutation of `0..len()`, or (for [`ParticleSet::retain`])
    /// a selection of distinct indices.
    pub(crate) fn permute(&mut self, order: &[u32]) {
        fn apply<T: Copy>(column: &mut Vec<T>, order: &[u32]) {
            let reordered: Vec<T> = order.iter().map(|&k| column[k as usize]).collect();
            *column = reordered;
        }
        apply(&mut self.id, order);
        apply(&mut self.position, order);
        apply(&mut self.velocity, order);
        apply(&mut self.orientation, order);
        apply(&mut self.angular_velocity, order);
        apply(&mut self.force, order);
        apply(&mut self.torque, order);
        apply(&mut self.radius, order);
        apply(&mut self.mass, order);
        apply(&mut self.inertia, order);
        apply(&mut self.principal_inertia, order);
        apply(&mut self.shape, order);
        apply(&mut self.material, order);
        apply(&mut self.flags, order);
        apply(&mut self.external_force, order);
        apply(&mut self.external_torque, order);
        apply(&mut self.heat_input, order);
        self.layout_version += 1;
    }

    /// Total mass of the active particles, kg.
    pub fn total_mass(&self) -> Real {
        (0..self.len())
            .filter(|&k| self.flags[k].is_active())
            .map(|k| self.mass[k])
            .sum()
    }

    /// Total linear momentum of the active particles, kg m/s (summed in index order).
    pub fn momentum(&self) -> Vec3 {
        (0..self.len())
            .filter(|&k| self.flags[k].is_active())
            .fold(Vec3::zeros(), |acc, k| {
                acc + self.velocity[k] * self.mass[k]
            })
    }

    /// Volume of particle `k`, m³.
    pub fn volume(&self, k: usize) -> Real {
        match self.shape_of(k) {
            Some(shape) => shape.volume(),
            None => 4.0 / 3.0 * std::f64::consts::PI * self.radius[k].powi(3),
        }
    }

    /// Volume of the active particles, m³.
    pub fn solid_volume(&self) -> Real {
        (0..self.len())
            .filter(|&k| self.flags[k].is_active())
            .map(|k| self.volume(k))
            .sum()
    }

    /// The shape of particle `k`, `None` for a plain sphere.
    #[inline]
    pub fn shape_of(&self, k: usize) -> Option<&BodyShape> {
        self.shapes.get(self.shape[k].index())
    }

    /// Whether any particle is a non-spherical body.
    pub fn has_shaped(&self) -> bool {
        !self.shapes.is_empty() && self.flags.iter().any(|f| f.is_shaped())
    }

    /// Registers `shape` for bodies added with [`BodySpec::shape`] and returns its id.
    ///
    /// # Errors
    /// [`DemError::InvalidShape`] if the principal-frame geometry cannot be built, or if the
    /// set already has 2³² − 1 shapes.
    pub fn add_shape(&mut self, shape: &Shape) -> Result<ShapeId, DemError> {
        let id = u32::try_from(self.shapes.len())
            .ok()
            .filter(|&k| k != u32::MAX)
            .ok_or_else(|| DemError::InvalidShape("the set has 2^32 - 1 shapes already".into()))?;
        let body = BodyShape::new(shape)?;
        self.shapes.push(body);
        Ok(ShapeId::new(id))
    }

    /// Rotational kinetic energy of particle `k`, J (½ Σ I_a ω_a² in the principal frame).
    pub fn rotational_energy(&self, k: usize) -> Real {
        let body = self.orientation[k].inverse_transform_vector(&self.angular_velocity[k]);
        0.5 * body
            .component_mul(&body)
            .component_mul(&self.principal_inertia[k])
            .sum()
    }

    /// Adds one non-spherical rigid body and returns its id.
    ///
    /// The body's centre of mass goes to `spec.position` and its shape frame is turned by
    /// `spec.orientation`; mass and inertia follow from the shape and the density. The new body
    /// is checked for overlap against the existing particles through the narrow phase.
    ///
    /// # Errors
    /// [`DemError::InvalidParticle`] for a bad density or a non-finite vector,
    /// [`DemError::InvalidShape`] for an unknown shape index, [`DemError::Overlap`] if it
    /// overlaps an existing particle by more than [`ParticleSet::overlap_tolerance`].
    pub fn add_body(&mut self, spec: BodySpec) -> Result<u64, DemError> {
        let id = self.next_id;
        let Some(shape) = self.shapes.get(spec.shape.index()) else {
            return Err(DemError::InvalidShape(format!(
                "body {id} names shape {} but the set has {} shapes",
                spec.shape,
                self.shapes.len()
            )));
        };
        let sphere_like = SphereSpec {
            position: spec.position,
            radius: shape.bounding_radius(),
            density: spec.density,
            velocity: spec.velocity,
            angular_velocity: spec.angular_velocity,
            orientation: spec.orientation,
            material: spec.material,
            fixed: spec.fixed,
        };
        Self::check_spec(id, &sphere_like)?;
        let record = shape.record().clone();
        let orientation = spec.orientation * record.principal_to_shape;
        let pose = crate::narrow_phase::BodyPose {
            shape: Some(shape),
            radius: shape.bounding_radius(),
            position: spec.position,
            orientation,
        };
        for k in 0..self.len() {
            if !self.flags[k].is_active()
                || (self.position[k] - spec.position).norm() >= self.radius[k] + pose.radius
            {
                continue;
            }
            let overlap = self.overlap_with(k, &pose);
            if overlap > self.overlap_tolerance {
                return Err(DemError::Overlap {
                    id,
                    other: self.id[k],
                    overlap,
                    tolerance: self.overlap_tolerance,
                });
            }
        }
        let id = self.push_unchecked(&sphere_like);
        let k = self.len() - 1;
        let mass = spec.density * record.volume;
        let moments = record.unit_moments * spec.density;
        self.mass[k] = mass;
        self.principal_inertia[k] = moments;
        self.inertia[k] = moments.mean();
        self.shape[k] = spec.shape;
        self.orientation[k] = orientation;
        self.flags[k].0 |= ParticleFlags::SHAPED;
        Ok(id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_radius_names_particle_and_value() {
        let mut set = ParticleSet::new();
        let err = set
            .add_sphere(SphereSpec {
                radius: -0.1,
                ..Default::default()
            })
            .unwrap_err();
        assert_eq!(
            err,
            DemError::InvalidParticle {
                id: 0,
                quantity: "radius",
                value: -0.1,
                expected: "a finite value > 0"
            }
        );
        let err = set
            .add_sphere(SphereSpec {
                velocity: Vec3::new(0.0, Real::NAN, 0.0),
                ..Default::default()
            })
            .unwrap_err();
        assert!(matches!(
            err,
            DemError::InvalidParticle {
                quantity: "velocity",
                ..
            }
        ));
        assert!(set.is_empty());
    }

    #[test]
    fn overlap_is_rejected_with_both_ids() {
        let mut set = ParticleSet::new();
        set.add_sphere(SphereSpec::default()).unwrap();
        let err = set
            .add_sphere(SphereSpec {
                position: Vec3::new(0.015, 0.0, 0.0),
                ..Default::default()
            })
            .unwrap_err();
        match err {
            DemError::Overlap {
                id, other, overlap, ..
            } => {
                assert_eq!((id, other), (1, 0));
                approx::assert_relative_eq!(overlap, 0.005, epsilon = 1e-12);
            }
            e => panic!("unexpected {e}"),
        }
        // The batch version finds overlaps among the new spheres too, and adds nothing.
        let specs = [
            SphereSpec {
                position: Vec3::new(1.0, 0.0, 0.0),
                ..Default::default()
            },
            SphereSpec {
                position: Vec3::new(1.0, 0.019, 0.0),
                ..Default::default()
            },
        ];
        assert!(matches!(
            set.add_spheres(&specs),
            Err(DemError::Overlap {
                id: 2,
                other: 1,
                ..
            })
        ));
        assert_eq!(set.len(), 1);
    }

    #[test]
    fn sphere_mass_and_inertia() {
        let mut set = ParticleSet::new();
        set.add_sphere(SphereSpec {
            radius: 0.01,
            density: 1050.0,
            ..Default::default()
        })
        .unwrap();
        let m = 1050.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-6;
        approx::assert_relative_eq!(set.mass[0], m, max_relative = 1e-14);
        approx::assert_relative_eq!(set.inertia[0], 0.4 * m * 1e-4, max_relative = 1e-14);
    }

    #[test]
    fn sphere_size_keeps_mass_and_inertia_together() {
        let mut set = ParticleSet::new();
        set.add_sphere(SphereSpec::default()).unwrap();
        let (r, m) = (0.008, 2.1e-3);
        set.set_sphere_size(0, r, m).unwrap();
        assert_eq!((set.radii()[0], set.masses()[0]), (r, m));
        assert_eq!(set.inertias()[0].to_bits(), (0.4 * m * r * r).to_bits());
        assert_eq!(set.principal_inertias()[0], Vec3::repeat(0.4 * m * r * r));
        let before = set.clone();
        for (radius, mass, quantity) in [
            (Real::NAN, m, "radius"),
            (-r, m, "radius"),
            (r, 0.0, "mass"),
            (r, Real::INFINITY, "mass"),
        ] {
            let err = set.set_sphere_size(0, radius, mass).unwrap_err();
            assert!(
                matches!(err, DemError::InvalidParticle { id: 0, quantity: q, .. } if q == quantity),
                "{err}"
            );
        }
        assert!(matches!(
            set.set_sphere_size(1, r, m),
            Err(DemError::Core(CoreError::InvalidParameter { ref name, .. })) if name == "particle index"
        ));
        assert!(set.deactivate(1).is_err());
        assert_eq!(set, before);
        set.deactivate(0).unwrap();
        assert!(!set.flags()[0].is_active());
        assert_eq!(set.total_mass(), 0.0);
    }

    #[test]
    fn typed_ids_encode_as_bare_indices() {
        fn cbor<T: serde::Serialize>(value: &T) -> Vec<u8> {
            let mut out = Vec::new();
            ciborium::into_writer(value, &mut out).unwrap();
            out
        }
        assert_eq!(cbor(&ShapeId::new(3)), cbor(&3u32));
        assert_eq!(cbor(&ShapeId::SPHERE), cbor(&u32::MAX));
        assert_eq!(cbor(&MaterialId::new(2)), cbor(&2u32));
    }

    #[test]
    fn a_decoded_set_with_a_short_column_is_refused() {
        use ciborium::Value;
        let mut set = ParticleSet::new();
        set.add_sphere(SphereSpec::default()).unwrap();
        set.add_sphere(SphereSpec {
            position: Vec3::new(0.1, 0.0, 0.0),
            ..Default::default()
        })
        .unwrap();
        let mut bytes = Vec::new();
        ciborium::into_writer(&set, &mut bytes).unwrap();
        let decoded: ParticleSet = ciborium::from_reader(bytes.as_slice()).unwrap();
        assert_eq!(decoded, set);
        let mut value: Value = ciborium::from_reader(bytes.as_slice()).unwrap();
        let Value::Map(fields) = &mut value else {
            panic!("a set encodes as a map")
        };
        let (_, mass) = fields
            .iter_mut()
            .find(|(key, _)| key.as_text() == Some("mass"))
            .unwrap();
        let Value::Array(mass) = mass else {
            panic!("a column encodes as an array")
        };
        mass.pop();
        let mut bytes = Vec::new();
        ciborium::into_writer(&value, &mut bytes).unwrap();
        let err = ciborium::from_reader::<ParticleSet, _>(bytes.as_slice()).unwrap_err();
        assert!(err.to_string().contains("mass"), "{err}");
    }
}
