//! The paper's gas phase: a compressible, multi-species gas in the void space of a packed bed
//! (Eqs 16–21), solved by PIMPLE on the finite-volume core.
//!
//! - [`solver::PorousReactingSolver`]: the solver, implementing [`crate::fluid::FluidSolver`];
//!   its equations are laid out one per file as in rhoPimpleFoam: the time and PIMPLE loops
//!   (`pimple_loop.rs`), momentum (`momentum.rs`, Eq. 17, `UEqn.H`), the pressure correction
//!   (`pressure.rs`, Eq. 16, `pEqn.H`), species (`species.rs`, Eq. 19, `YEqn.H`), enthalpy
//!   (`energy.rs`, Eq. 18, `EEqn.H`), thermo and transport (`thermo.rs`), k–ε (`k_epsilon.rs`),
//!   face values and state-dependent boundary conditions (`gas_boundaries.rs`) and the
//!   balances of a step (`balances.rs`);
//! - [`params`]: controls ([`params::PorousReactingParams`]), the initial state and the
//!   reactor's boundary conditions ([`params::GasBoundary`]);
//! - [`resistance`]: the porous resistance seam ([`resistance::PorousResistance`]) with Ergun's
//!   law of Eqs 20–21;
//! - [`bed`]: a static bed's solid temperature as a cell field, exchanging heat with the gas
//!   through a volumetric coefficient (the Schumann model), implicit with the gas enthalpy;
//! - [`turbulence`]: the turbulence seam ([`turbulence::TurbulenceClosure`]) with the laminar
//!   closure and the standard k–ε with wall functions; `params.turbulence` chooses one, and
//!   [`PorousReactingSolver::with_turbulence_model`] plugs in a user's model;
//! - [`conductivity`]: the packed bed's effective conductivity for the enthalpy equation
//!   (Zehner–Schlünder's stagnant λ₀ with axial and radial thermal dispersion), an option of
//!   `params.bed_conductivity`;
//! - [`domain`]: where the gas is solved ([`GasDomain`]): the whole mesh ([`SerialGas`]) or
//!   one rank's sub-domain on a communicator ([`DecomposedGas`]);
//! - [`ledger`]: the per-step conservation report (gas mass, elements C, H, O, N, Ar, energy).

mod balances;
pub mod bed;
pub mod conductivity;
pub mod domain;
mod energy;
mod gas_boundaries;
mod k_epsilon;
pub mod ledger;
mod momentum;
pub mod params;
mod pimple_loop;
mod pressure;
pub mod resistance;
pub mod solver;
mod species;
mod thermo;
pub mod turbulence;

pub use bed::StaticBedHeat;
pub use conductivity::{BedConductivity, PackedBedConductivity, ThermalDispersion};
pub use domain::{DecomposedGas, GasDomain, SerialGas, TransportDomain};
pub use ledger::{Balance, ConservationReport, EnergyBalance};
pub use params::{
    ConstantGas, DEFAULT_SUB_STEP_RETRIES, GasBoundary, InitialGas, MAX_SUB_STEP_RETRIES,
    PorousReactingParams, TimeStepControl,
};
pub use resistance::{ErgunResistance, PorousResistance};
pub use solver::PorousReactingSolver;
pub use solver::checkpoint::{GAS_SECTION, GAS_SECTION_VERSION};
pub use turbulence::{
    KEpsilonParams, LaminarClosure, StandardKEpsilon, TransportControls, TurbulenceClosure,
    TurbulenceModel, TurbulenceSnapshot, TurbulenceState, TurbulentFlow, bound,
};
