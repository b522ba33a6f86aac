//! # xdem-dynamics
//!
//! The Discrete Element Method of xdem (the paper's XDEM-Dynamics module, Eqs 13–15): spheres
//! and non-spherical rigid bodies (ellipsoids, convex polyhedra, multi-sphere clumps) with six
//! degrees of freedom, pluggable contact laws, walls and STL meshes, periodic and rotational
//! cyclic boundaries, Verlet neighbour lists, random insertion and packing, energy
//! bookkeeping, all deterministic and parallel (one and two threads give the same bits).
//!
//! Spheres and bodies share one [`ParticleSet`] and one broad phase (a body is listed by its
//! bounding sphere). At each rebuild the pairs and wall neighbours with a body are set aside:
//! sphere pairs keep the batched sphere pass, the others go through the [`narrow_phase`]
//! (parry3d) with one contact per touching point, and bodies rotate with their full inertia
//! tensor ([`rigid_body`]); a run without bodies pays one flag test per particle for this.
//!
//! ## Layout
//! | module | what |
//! |---|---|
//! | [`particles`] | [`ParticleSet`], the state as a structure of arrays |
//! | [`shape`], [`body_shape`] | shapes, their mass properties, their principal-frame parts |
//! | [`narrow_phase`] | contact points of non-spherical bodies through parry3d |
//! | [`rigid_body`] | rotation with a full inertia tensor (Euler's equations) |
//! | [`materials`] | [`MaterialTable`]: pair parameters Y*, G*, μ, e from [`xdem_core::SolidMaterial`] |
//! | [`contact`] | the [`ContactModel`] seam; linear spring–dashpot, Hertz–Mindlin, rolling resistance |
//! | [`contacts`] | [`ContactSet`]: neighbour pairs with contact history, exposed contact lists |
//! | [`walls`] | planes, cylinders and triangles, optionally translating and rotating |
//! | [`mesh`] | [`TriangleMesh`]: STL reading, sphere–triangle closest points |
//! | [`boundary`] | periodic and cyclic boundaries and their image transforms |
//! | [`decomposition`] | [`Decomposition`]: sub-domains per MPI rank (regular grid, recursive bisection) |
//! | [`pipeline`] | [`DemParams`] and [`DemPipeline`]: the velocity-Verlet step |
//! | [`timestep`] | Rayleigh and Hertz critical times and the safety check |
//! | [`insertion`] | random insertion into box, cylinder or sector |
//! | [`packing`] | lattice beds (simple and face-centred cubic) and poured, settled beds |
//! | [`energy`] | [`EnergyReport`] |
//! | [`rng`] | a seeded, serialisable random generator |
//! | [`world`] | [`DemWorld`], everything bundled |
//!
//! ## A minimal run
//! ```
//! use xdem_dynamics::{DemParams, DemWorld, HertzMindlin, MaterialId, MaterialTable, SphereSpec, Wall};
//! use xdem_core::{SolidMaterial, Vec3};
//!
//! let mut material = SolidMaterial::coke_table1();
//! material.youngs_modulus = 5e7;
//! let materials = MaterialTable::single(material).unwrap();
//! let mut world = DemWorld::new(HertzMindlin::default(), materials, DemParams::default()).unwrap();
//! world.walls.push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap());
//! world.particles.add_sphere(SphereSpec {
//!     position: Vec3::new(0.0, 0.0, 0.05),
//!     radius: 0.01,
//!     density: 1050.0,
//!     ..Default::default()
//! }).unwrap();
//! world.run(1000).unwrap();
//! assert!(world.particles.positions()[0].z < 0.05);
//! ```
//!
//! ## A non-spherical body
//! ```
//! use xdem_dynamics::{
//!     BodySpec, DemParams, DemWorld, HertzMindlin, MaterialId, MaterialTable, Shape, Wall,
//! };
//! use xdem_core::{SolidMaterial, UnitQuat, Vec3};
//!
//! let mut material = SolidMaterial::coke_table1();
//! material.youngs_modulus = 5e7;
//! let materials = MaterialTable::single(material).unwrap();
//! let mut world = DemWorld::new(HertzMindlin::default(), materials, DemParams::default()).unwrap();
//! world.walls.push(Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap());
//! // A shape is registered once and shared by every body made of it.
//! let ellipsoid = world.particles.add_shape(&Shape::ellipsoid(0.015, 0.01, 0.006).unwrap()).unwrap();
//! world.particles.add_body(BodySpec {
//!     shape: ellipsoid,
//!     position: Vec3::new(0.0, 0.0, 0.03),
//!     orientation: UnitQuat::from_euler_angles(0.5, 0.4, 0.2),
//!     density: 1050.0,
//!     ..Default::default()
//! }).unwrap();
//! world.run(2000).unwrap();
//! assert!(world.particles.positions()[0].z < 0.03);
//! ```
#![warn(missing_docs)]

pub mod body_shape;
pub mod boundary;
pub mod checkpoint;
pub mod contact;
pub mod contacts;
pub mod decomposition;
pub mod distributed;
pub mod energy;
pub mod error;
pub mod insertion;
pub mod materials;
pub mod mesh;
pub mod narrow_phase;
pub mod packing;
pub mod particles;
pub mod pipeline;
pub mod rigid_body;
pub mod rng;
pub mod shape;
pub mod timestep;
pub mod walls;
pub mod world;

pub use body_shape::{BodyShape, BodyShapeRecord, PrincipalGeometry};
pub use boundary::{Boundaries, CyclicSector};
pub use checkpoint::{DYNAMICS_SECTION, DYNAMICS_SECTION_VERSION};
pub use contact::{
    ConstantDirectionalTorque, ContactForce, ContactGeometry, ContactHistory, ContactModel,
    ElasticPlasticRolling, HertzMindlin, LinearSpringDashpot, NoRolling, RollingResistance,
    TangentialSpring, WithRolling,
};
pub use contacts::{ContactSet, PartHistory, PartKey, ParticleContact, WallContact};
pub use decomposition::{Decomposition, DecompositionKind, Region};
pub use distributed::{DistributedDem, DistributedStats};
pub use energy::EnergyReport;
pub use error::DemError;
pub use insertion::{
    BodyInsertionSpec, InsertionRegion, InsertionSpec, InsertionTarget, insert_random,
    insert_random_bodies, random_orientation,
};
pub use materials::{MaterialId, MaterialTable, PairParameters};
pub use mesh::{ClosestPoint, TriangleMesh, TriangleRegion};
pub use packing::{
    Lattice, LatticeSpec, MAX_LATTICE_SPHERES, PourReport, PourSpec, lattice_spheres, pour_bed,
};
pub use particles::{BodySpec, ParticleFlags, ParticleSet, ShapeId, SphereSpec};
pub use pipeline::{DemParams, DemPipeline, NeighbourState, PipelineStats, RunReport, StepReport};
pub use rigid_body::RotationState;
pub use rng::Rng;
pub use shape::{MassProperties, Shape};
pub use timestep::{
    CriticalTime, TimeStepLimits, TimeStepReport, check_model_time_step, check_time_step,
    material_critical_times,
};
pub use walls::{CylinderSide, Wall, WallRotation, WallShape};
pub use world::DemWorld;
