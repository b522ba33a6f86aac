//! # xdem-coupling
//!
//! The Euler–Lagrange coupling of xdem: what the particles see of the gas and what the gas sees
//! of the particles (paper Eq. 22).
//!
//! This part of the crate holds the fluid–particle *closures*, written so the coupled step can
//! evaluate them per particle inside a rayon loop (`Send + Sync`, `&self`, no allocation):
//!
//! - [`drag`]: the [`DragLaw`] seam returning the implicit drag coefficient β_p (kg/s) with
//!   Di Felice (the paper's), Ergun, Wen–Yu, Gidaspow (switch or arctan blend),
//!   Beetstra–van der Hoef–Kuipers and Koch–Hill; the pressure-gradient (buoyancy) force.
//! - [`heat_transfer`]: the [`HeatTransferCorrelation`] seam (Nusselt number, h·A in W/K) with
//!   Ranz–Marshall, Gunn and Wakao–Kaguei; mass transfer by the Sherwood analogy
//!   ([`MassTransferCorrelation`], [`SherwoodAnalogy`]).
//! - [`settling`]: terminal velocity of a single sphere for any drag law and a small
//!   semi-implicit integrator of one particle under gravity, buoyancy and drag.
//! - [`fluidisation`]: minimum fluidisation velocity from the Ergun balance, from the
//!   Wen–Yu family of correlations and from a drag law's bed force balance.
//! - [`contact_heat`]: heat between neighbouring particles (paper Eq. 11's contact terms):
//!   contact conduction (Batchelor–O'Brien), particle–fluid–particle conduction across the gas
//!   gap (Rong–Horio) and grey-body radiation between neighbours.
//!
//! The coupling itself:
//!
//! - [`location`]: particle-to-cell location on unstructured meshes ([`location::CellLocator`]:
//!   bucket grid built once, incremental face walk, cyclic seams, wall tolerance);
//! - [`void_fraction`]: ε_f per cell by the centre or divided method, conservative smoothing,
//!   reported clamp, ∂ε_f/∂t;
//! - [`interpolation`]: the gas at the particles (cell value or bounded gradient correction) and
//!   the species map between gas and conversion;
//! - [`exchange`]: the particles' drag, heat and species assembled into
//!   [`xdem_cfd::fluid::Exchange`] (implicit β and explicit part, equal and opposite);
//! - [`world`]: [`CoupledWorld`] and its builder, one gas step with N DEM sub-steps and the
//!   conversion step, decoupled modes in [`CouplingParams`]; `stages`: the stages of that
//!   step, one function each; [`ledger`]: the per-step conservation ledger;
//! - [`prescribed_gas`]: a gas with given fields (one-way coupling, tests);
//! - [`static_bed`]: the porous gas solver's static bed of spheres from a heat-transfer correlation;
//! - [`checkpoint`]: the coupled world's own checkpoint section.
//!
//! All quantities are SI.
//!
//! ## A coupled simulation in a few lines
//!
//! A DEM world, a gas (here [`prescribed_gas::PrescribedGas`], still air in a 0.1 m box; the
//! porous reacting solver of `xdem-cfd` plugs in the same way), the models, and the builder:
//! each particle goes to the DEM and to the conversion in one call, so its id, radius and
//! mass are the same in both.
//!
//! ```
//! use std::sync::Arc;
//! use xdem_cfd::mesh::block::BoxMesh;
//! use xdem_conversion::{ConversionModel, ConversionParams, NoReactions};
//! use xdem_core::{SolidMaterial, Vec3};
//! use xdem_coupling::drag::DiFelice;
//! use xdem_coupling::heat_transfer::RanzMarshall;
//! use xdem_coupling::prescribed_gas::PrescribedGas;
//! use xdem_coupling::{CoupledWorld, CouplingModels, CouplingParams, InitialConversion};
//! use xdem_dynamics::{DemParams, DemWorld, HertzMindlin, MaterialTable, SphereSpec};
//!
//! let mesh = BoxMesh {
//!     lengths: Vec3::new(0.1, 0.1, 0.1),
//!     cells: [4, 4, 4],
//!     ..BoxMesh::default()
//! };
//! let gas = PrescribedGas::uniform(Arc::new(mesh.build()?), 1.2, 1.8e-5, 600.0, 101_325.0);
//! let dem = DemWorld::new(
//!     HertzMindlin::default(),
//!     MaterialTable::single(SolidMaterial::coke_table1())?,
//!     DemParams { dt: 1e-6, gravity: Vec3::new(0.0, 0.0, -9.81), ..DemParams::default() },
//! )?;
//! let models = CouplingModels {
//!     conversion: ConversionModel::new(ConversionParams::default(), NoReactions)?,
//!     drag: DiFelice::default(),
//!     heat_transfer: RanzMarshall::default(),
//! };
//! let params = CouplingParams { fluid_dt: 1e-5, ..CouplingParams::default() };
//! let mut builder = CoupledWorld::builder(dem, gas, models, params);
//! // Cold coke spheres, 10 mm across; the conversion state takes the sphere's id and radius.
//! let cold_coke = InitialConversion {
//!     temperature: 300.0,
//!     pressure: 101_325.0,
//!     porosity: 0.2,
//!     solid_density: vec![1050.0], // = the sphere's density: one mass
//!     gas_mass_fractions: vec![0.233, 0.767, 0.0, 0.0],
//!     inner_surface: 0.0,
//! };
//! for k in 0..4 {
//!     let position = Vec3::new(0.02 + 0.02 * k as f64, 0.05, 0.05);
//!     let sphere = SphereSpec { position, radius: 0.005, density: 1050.0, ..SphereSpec::default() };
//!     builder.add_particle(sphere, &cold_coke)?;
//! }
//! let mut world = builder.build()?;
//! for _ in 0..2 {
//!     let report = world.step()?;
//!     assert_eq!(report.dem_substeps, 10);
//!     // What the particles and the gas exchanged, measured on both sides.
//!     assert!(report.ledger.heat_into_particles > 0.0);
//! }
//! // The hot gas warms the particles.
//! assert!(world.conversion_outputs.iter().all(|o| o.surface_temperature > 300.0));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## The closures alone
//!
//! ```
//! use xdem_core::Vec3;
//! use xdem_coupling::drag::{DiFelice, DragInput, drag_force, pressure_gradient_force};
//! use xdem_coupling::heat_transfer::{HeatTransferInput, WakaoKaguei, heat_transfer_coefficient};
//!
//! // A 20 mm coke particle at rest in a bed of porosity 0.4, air at 1200 K blowing upwards.
//! let input = DragInput {
//!     diameter: 0.02,
//!     gas_volume_fraction: 0.4,
//!     gas_density: 0.29,
//!     gas_viscosity: 4.6e-5,
//!     ..DragInput::default()
//! };
//! let gas_velocity = Vec3::new(0.0, 0.0, 2.0);
//! let drag = drag_force(&DiFelice::default(), &input, &gas_velocity, &Vec3::zeros())?;
//! // Semi-implicit split for the gas: β on the diagonal, β·u_p in the source.
//! assert!(drag.coefficient > 0.0 && drag.force.z > 0.0);
//! let buoyancy = pressure_gradient_force(input.particle_volume(), &Vec3::new(0.0, 0.0, -2.8));
//! assert!(buoyancy.z > 0.0);
//!
//! let heat = heat_transfer_coefficient(
//!     &WakaoKaguei::default(),
//!     &HeatTransferInput {
//!         diameter: 0.02,
//!         gas_volume_fraction: 0.4,
//!         slip_speed: 2.0,
//!         gas_density: 0.29,
//!         gas_viscosity: 4.6e-5,
//!         gas_conductivity: 0.076,
//!         gas_heat_capacity: 1175.0,
//!     },
//! )?;
//! // Q = h A (T_f − T_p) in W.
//! let q = heat.conductance * (1200.0 - 600.0);
//! assert!(q > 0.0);
//! # Ok::<(), xdem_coupling::CouplingError>(())
//! ```
#![warn(missing_docs)]

mod bracketing;
pub mod checkpoint;
pub mod contact_heat;
pub mod domain;
pub mod drag;
pub mod error;
pub mod exchange;
pub mod fluidisation;
pub mod heat_transfer;
pub mod interpolation;
pub mod ledger;
pub mod location;
pub mod prescribed_gas;
pub mod settling;
mod stages;
pub mod static_bed;
pub mod void_fraction;
pub mod world;

pub use drag::{
    BeetstraVanDerHoefKuipers, DiFelice, DragInput, DragLaw, DragModel, Ergun, Gidaspow, KochHill,
};
pub use error::CouplingError;
pub use heat_transfer::{
    ConstantCoefficient, ConstantMassTransfer, Gunn, HeatTransferCorrelation, HeatTransferModel,
    MassTransferCorrelation, RanzMarshall, SherwoodAnalogy, WakaoKaguei,
};
pub use ledger::StepLedger;
pub use prescribed_gas::PrescribedGas;
pub use world::{
    Ambient, CoupledWorld, CoupledWorldBuilder, CouplingModels, CouplingParams, CouplingParts,
    CouplingReport, DecomposedWorld, InitialConversion, Motion,
};
