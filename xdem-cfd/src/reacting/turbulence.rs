//! Turbulence of the porous gas: the seam [`TurbulenceClosure`] (what the solver needs from a
//! model: μ_t per cell and on wall faces, Pr_t and Sc_t for the derived diffusivities, the
//! correction after the pressure and scalars, fields for output, checkpoint state), the
//! [`LaminarClosure`], and the standard k–ε (Launder & Spalding 1974) with wall functions,
//! [`StandardKEpsilon`] (its equations in `k_epsilon.rs`), whose constants are
//! [`KEpsilonParams`].
//!
//! In the porous form every term carries ε_f (here `porosity`), as in Eqs 16–19:
//!
//! - `∂(ε ρ k)/∂t + ∇·(φ k) − ∇·(ε (μ + μ_t/σ_k) ∇k) = ε G − ε ρ ϵ − ⅔ ε ρ (∇·u) k`
//! - `∂(ε ρ ϵ)/∂t + ∇·(φ ϵ) − ∇·(ε (μ + μ_t/σ_ϵ) ∇ϵ) = ε (C₁ G − C₂ ρ ϵ) ϵ/k − ⅔ C₁ ε ρ (∇·u) ϵ`
//! - `μ_t = ρ C_μ k²/ϵ`, `G = μ_t (dev(∇u + ∇uᵀ) : ∇u)`.
//!
//! Walls (OpenFOAM's `kqRWallFunction`, `epsilonWallFunction`, `nutkWallFunction`): k has zero
//! gradient; in wall cells ϵ is fixed to `C_μ^¾ k^{3/2}/(κ y)` and G replaced by
//! `(μ + μ_t,w) |∂u/∂n|_w C_μ^¼ √k/(κ y)` (averaged over the cell's wall faces); the wall
//! viscosity is `μ_t,w = μ (κ y⁺/ln(E y⁺) − 1)` for `y⁺ = C_μ^¼ √k y/ν` above the laminar
//! sublayer edge `y⁺_lam` (`y⁺_lam = ln(E y⁺_lam)/κ`, 11.53), zero below.

use super::domain::TransportDomain;
pub use super::k_epsilon::StandardKEpsilon;
use crate::error::CfdResult;
use crate::field::{VolScalarField, VolVectorField};
use crate::fvm::DivScheme;
use crate::linear::{LinearSolverParams, SolverWorkspace};
use crate::mesh::{Mesh, PatchKind};
use xdem_core::{Real, Vec3};

/// Constants and inlet values of the standard k–ε model.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct KEpsilonParams {
    /// C_μ (–).
    pub c_mu: Real,
    /// C₁ (–).
    pub c1: Real,
    /// C₂ (–).
    pub c2: Real,
    /// σ_k (–).
    pub sigma_k: Real,
    /// σ_ϵ (–).
    pub sigma_epsilon: Real,
    /// von Kármán constant κ (–).
    pub kappa: Real,
    /// Log-law constant E (–).
    pub e: Real,
    /// Turbulent Prandtl number for the enthalpy flux (–).
    pub prandtl_turbulent: Real,
    /// Turbulent Schmidt number for the species fluxes (–).
    pub schmidt_turbulent: Real,
    /// Turbulence intensity I of the gas entering through inlets: `k = 1.5 (I |u|)²` (–);
    /// the paper's 3 %.
    pub inlet_intensity: Real,
    /// Mixing length of the inlet turbulence: `ϵ = C_μ^¾ k^{3/2}/l` (m).
    pub inlet_mixing_length: Real,
    /// Initial k in the domain (m²/s²).
    pub initial_k: Real,
    /// Initial ϵ in the domain (m²/s³).
    pub initial_epsilon: Real,
}

impl Default for KEpsilonParams {
    /// Launder–Spalding constants C_μ = 0.09, C₁ = 1.44, C₂ = 1.92, σ_k = 1, σ_ϵ = 1.3;
    /// κ = 0.41, E = 9.8; Pr_t = 0.85, Sc_t = 0.7; 3 % inlet intensity with a 10 mm mixing
    /// length; initial k = 10⁻⁴ m²/s², ϵ = 10⁻⁵ m²/s³.
    fn default() -> Self {
        KEpsilonParams {
            c_mu: 0.09,
            c1: 1.44,
            c2: 1.92,
            sigma_k: 1.0,
            sigma_epsilon: 1.3,
            kappa: 0.41,
            e: 9.8,
            prandtl_turbulent: 0.85,
            schmidt_turbulent: 0.7,
            inlet_intensity: 0.03,
            inlet_mixing_length: 0.01,
            initial_k: 1e-4,
            initial_epsilon: 1e-5,
        }
    }
}

impl KEpsilonParams {
    /// y⁺ at the edge of the viscous sublayer, where the linear and log laws meet:
    /// `y⁺ = ln(E y⁺)/κ` by fixed-point iteration (11.53 for κ = 0.41, E = 9.8).
    pub fn y_plus_laminar(&self) -> Real {
        let mut y = 11.0;
        for _ in 0..20 {
            y = (self.e * y).max(1.0).ln() / self.kappa;
        }
        y
    }

    /// Inlet k (m²/s²) for a speed (m/s).
    pub fn inlet_k(&self, speed: Real) -> Real {
        1.5 * (self.inlet_intensity * speed).powi(2)
    }

    /// Inlet ϵ (m²/s³) for an inlet k (m²/s²).
    pub fn inlet_epsilon(&self, k: Real) -> Real {
        self.c_mu.powf(0.75) * k.powf(1.5) / self.inlet_mixing_length
    }

    /// Wall turbulent viscosity μ_t,w (Pa·s) for a wall-cell k (m²/s²), wall distance `y` (m),
    /// laminar viscosity `mu` (Pa·s) and density `rho` (kg/m³).
    pub fn wall_viscosity(&self, k: Real, y: Real, mu: Real, rho: Real, y_plus_lam: Real) -> Real {
        let y_plus = self.c_mu.powf(0.25) * k.max(0.0).sqrt() * y * rho / mu;
        if y_plus > y_plus_lam {
            mu * (y_plus * self.kappa / (self.e * y_plus).ln() - 1.0)
        } else {
            0.0
        }
    }

    /// Checks the constants are positive.
    pub fn validate(&self) -> Result<(), xdem_core::CoreError> {
        use xdem_core::validate::{non_negative, positive};
        positive("c_mu", self.c_mu)?;
        positive("c1", self.c1)?;
        positive("c2", self.c2)?;
        positive("sigma_k", self.sigma_k)?;
        positive("sigma_epsilon", self.sigma_epsilon)?;
        positive("kappa", self.kappa)?;
        positive("e", self.e)?;
        positive("prandtl_turbulent", self.prandtl_turbulent)?;
        positive("schmidt_turbulent", self.schmidt_turbulent)?;
        non_negative("inlet_intensity", self.inlet_intensity)?;
        positive("inlet_mixing_length", self.inlet_mixing_length)?;
        positive("initial_k", self.initial_k)?;
        positive("initial_epsilon", self.initial_epsilon)?;
        Ok(())
    }
}

/// Which built-in turbulence model the gas uses (read when the solver is built and when it is
/// restored from a checkpoint; a user's model is given to
/// [`PorousReactingSolver::with_turbulence_model`](super::PorousReactingSolver::with_turbulence_model)
/// instead).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub enum TurbulenceModel {
    /// No model: μ_eff = μ.
    #[default]
    Laminar,
    /// Standard k–ε with wall functions.
    KEpsilon(KEpsilonParams),
}

/// The gas flow a turbulence model reads: the mesh, which patches are walls, and the gas
/// fields of the current outer corrector. Borrowed from the solver for one call.
#[derive(Debug, Clone, Copy)]
pub struct TurbulentFlow<'a> {
    /// The mesh.
    pub mesh: &'a Mesh,
    /// Per patch: whether it is a no-slip wall (wall functions apply).
    pub walls: &'a [bool],
    /// Interstitial gas velocity u (m/s) with its boundary values.
    pub velocity: &'a VolVectorField,
    /// Gas density ρ per cell (kg/m³).
    pub density: &'a [Real],
    /// Laminar dynamic viscosity μ per cell (Pa·s).
    pub viscosity: &'a [Real],
    /// Gas volume fraction ε_f per cell (–).
    pub porosity: &'a [Real],
    /// Face mass fluxes φ = ε ρ u·S (kg/s).
    pub flux: &'a [Real],
    /// ε_f ρ per cell now (kg of gas per m³ of bed).
    pub gas_mass_per_volume: &'a [Real],
    /// ε_f⁰ ρ⁰ per cell at the old time level of the current step (kg/m³).
    pub gas_mass_per_volume_old: &'a [Real],
    /// Where the gas is solved: the whole mesh, or one rank's sub-domain whose halo refresh,
    /// operators, solves and reductions are collective (every rank calls them together).
    pub domain: &'a dyn TransportDomain,
}

impl TurbulentFlow<'_> {
    /// Linear interpolation of a cell quantity to the faces, as the solver interpolates its
    /// diffusivities: boundary faces take the owner value, cyclic faces interpolate with the far
    /// cell. One value per face, in the quantity's units.
    /// On a decomposed mesh processor faces take the owner value here; use
    /// [`TurbulentFlow::interpolate`] there.
    pub fn interpolate_cells(&self, values: &[Real]) -> Vec<Real> {
        interpolate_cells(self.mesh, values)
    }

    /// [`TurbulentFlow::interpolate_cells`] on the domain: processor faces of a decomposed mesh
    /// interpolate with the halo cell (the global face value). Collective.
    ///
    /// # Errors
    /// [`crate::CfdError::Comm`] if the halo exchange fails.
    pub fn interpolate(&self, values: &[Real]) -> CfdResult<Vec<Real>> {
        self.domain.interpolate(self.mesh, values)
    }
}

/// Bounds a turbulence quantity from below after its solve, as OpenFOAM's
/// `bound(psi, psiMin)` does for k and ϵ: a cell value ≤ 0 becomes the face-area-weighted
/// average over the cell's faces of `max(ψ, ψ_min)` interpolated to them (`fvc::average`),
/// but at least `minimum`; a value in (0, `minimum`) or NaN becomes `minimum`; larger values are
/// kept bit for bit. Returns how many cells had a value ≤ 0. `minimum` is in the field's units
/// (m²/s² for k, m²/s³ for ϵ).
///
/// Why not `max(ψ, ψ_min)` alone: an explicit correction (non-orthogonal Laplacian, deferred
/// convection) can push ϵ below zero in a cell where it is small; clipped to ψ_min ≈ 10⁻¹⁵ it
/// makes `μ_t = ρ C_μ k²/ϵ` some 10¹³ k² Pa·s there, and the next k and ϵ systems, dominated by
/// that one diffusivity, lose all precision (their solves stall, the run fails). The
/// neighbours' average is what the flow around the cell says ϵ is.
///
/// The field's boundary values must be those of its cell values (as after a solve); `empty`
/// patches do not count, cyclic faces interpolate with the far cell.
pub fn bound(mesh: &Mesh, field: &mut VolScalarField, minimum: Real) -> usize {
    let cells: Vec<usize> = (0..field.values.len())
        .filter(|&c| field.values[c] <= 0.0)
        .collect();
    let averages: Vec<Real> = cells
        .iter()
        .map(|&c| face_average_bounded(mesh, field, minimum, c))
        .collect();
    for (&c, average) in cells.iter().zip(averages) {
        field.values[c] = average.max(minimum);
    }
    for v in &mut field.values {
        *v = v.max(minimum);
    }
    cells.len()
}

/// `fvc::average(max(ψ, ψ_min))` in cell `cell`: Σ_f |S_f| ψ_f / Σ_f |S_f| over its faces,
/// `empty` faces left out.
fn face_average_bounded(mesh: &Mesh, field: &VolScalarField, minimum: Real, cell: usize) -> Real {
    let bounded = |c: usize| field.values[c].max(minimum);
    let (mut weighted, mut area) = (0.0, 0.0);
    for &f in mesh.cell_faces(cell) {
        let value = if f < mesh.n_internal_faces() {
            let w = mesh.weights()[f];
            w * bounded(mesh.owner()[f]) + (1.0 - w) * bounded(mesh.neighbour()[f])
        } else {
            let Some(p) = mesh
                .patches()
                .iter()
                .position(|patch| patch.faces().contains(&f))
            else {
                continue;
            };
            let patch = &mesh.patches()[p];
            if matches!(patch.kind, PatchKind::Empty) {
                continue;
            }
            let i = f - patch.start;
            match mesh.cyclic(p) {
                Some(c) => {
                    let w = c.weights[i];
                    w * bounded(mesh.owner()[f]) + (1.0 - w) * bounded(c.neighbour_cells[i])
                }
                // A processor face: the global internal face's interpolate, as above.
                None => match &field.boundary[p].condition {
                    crate::boundary::BoundaryCondition::Processor { neighbour, weights } => {
                        mesh.weights()[f] * bounded(mesh.owner()[f])
                            + weights[i] * neighbour[i].max(minimum)
                    }
                    _ => field.boundary[p].values[i].max(minimum),
                },
            }
        };
        let magnitude = mesh.face_area_magnitudes()[f];
        weighted += magnitude * value;
        area += magnitude;
    }
    if area > 0.0 { weighted / area } else { minimum }
}

/// Linear interpolation of a cell quantity to faces (see [`TurbulentFlow::interpolate_cells`]).
pub(crate) fn interpolate_cells(mesh: &Mesh, values: &[Real]) -> Vec<Real> {
    let mut out = Vec::with_capacity(mesh.n_faces());
    let w = mesh.weights();
    for f in 0..mesh.n_internal_faces() {
        out.push(w[f] * values[mesh.owner()[f]] + (1.0 - w[f]) * values[mesh.neighbour()[f]]);
    }
    for (p, patch) in mesh.patches().iter().enumerate() {
        let coupling = mesh.cyclic(p);
        for i in 0..patch.size {
            let own = values[mesh.owner()[patch.start + i]];
            out.push(match coupling {
                Some(c) => c.weights[i] * own + (1.0 - c.weights[i]) * values[c.neighbour_cells[i]],
                None => own,
            });
        }
    }
    out
}

/// The solver's controls and scratch for the transport equations a model solves (its k and
/// ϵ), the same as for the species and enthalpy.
#[derive(Debug)]
pub struct TransportControls<'a> {
    /// Convection scheme of the scalars.
    pub convection: DivScheme,
    /// Whether the Laplacians carry the non-orthogonal correction.
    pub non_orthogonal_correction: bool,
    /// Linear-solver controls of the scalars.
    pub solver: &'a LinearSolverParams,
    /// Linear-solver scratch (one workspace per component solved).
    pub workspaces: &'a mut [SolverWorkspace],
}

/// A turbulence model's checkpoint state: whatever the model serialises, kept as a CBOR value
/// inside the gas section (a model's own struct round-trips to the same bytes as writing the
/// struct directly).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(transparent)]
pub struct TurbulenceState(ciborium::Value);

impl TurbulenceState {
    /// Encodes a model's state.
    ///
    /// # Errors
    /// The value's `Serialize` failed (the message says why).
    pub fn encode<T: serde::Serialize>(value: &T) -> Result<Self, String> {
        ciborium::Value::serialized(value)
            .map(TurbulenceState)
            .map_err(|e| e.to_string())
    }

    /// Decodes a model's state saved by [`TurbulenceState::encode`].
    ///
    /// # Errors
    /// The state does not decode as a `T` (the message says why).
    pub fn decode<T: serde::de::DeserializeOwned>(&self) -> Result<T, String> {
        self.0.deserialized().map_err(|e| e.to_string())
    }
}

/// A turbulence model's state held in memory while a sub-step is tried, to go back to if it
/// fails ([`TurbulenceClosure::snapshot`]): either the checkpoint state of
/// [`TurbulenceClosure::save_state`] (what a model gives by default) or a model's own copy of
/// its fields (what the built-in models give: a clone, no encoding).
pub struct TurbulenceSnapshot(SnapshotKind);

enum SnapshotKind {
    Encoded(Option<TurbulenceState>),
    Native(Box<dyn std::any::Any + Send + Sync>),
}

impl std::fmt::Debug for TurbulenceSnapshot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.0 {
            SnapshotKind::Encoded(state) => f.debug_tuple("Encoded").field(state).finish(),
            SnapshotKind::Native(_) => f.write_str("Native(..)"),
        }
    }
}

impl TurbulenceSnapshot {
    /// A snapshot holding a state written by [`TurbulenceClosure::save_state`].
    pub fn encoded(state: Option<TurbulenceState>) -> Self {
        TurbulenceSnapshot(SnapshotKind::Encoded(state))
    }

    /// A snapshot holding a model's own copy of its state (e.g. a clone of its fields).
    pub fn native<T: std::any::Any + Send + Sync>(value: T) -> Self {
        TurbulenceSnapshot(SnapshotKind::Native(Box::new(value)))
    }

    /// The state of [`TurbulenceClosure::save_state`], if this snapshot holds one.
    pub fn as_encoded(&self) -> Option<&Option<TurbulenceState>> {
        match &self.0 {
            SnapshotKind::Encoded(state) => Some(state),
            SnapshotKind::Native(_) => None,
        }
    }

    /// The model's own copy, if this snapshot holds a `T`.
    pub fn downcast_ref<T: std::any::Any>(&self) -> Option<&T> {
        match &self.0 {
            SnapshotKind::Encoded(_) => None,
            SnapshotKind::Native(value) => value.downcast_ref(),
        }
    }
}

/// A turbulence closure of the porous gas: the eddy viscosity μ_t that enters the diffusivities
/// of Eqs 17–19, and the equations (if any) that carry it; rhoPimpleFoam's
/// `compressible::momentumTransportModel`.
///
/// The solver uses it as follows, with dynamic dispatch per call (never per cell):
///
/// - momentum (Eq. 17): face diffusivity `ε (μ + μ_t)` interpolated from the cells, and on wall
///   faces `ε_P (μ_P + μ_t,w)` when [`TurbulenceClosure::wall_viscosity`] gives one;
/// - enthalpy (Eq. 18): `ε (λ/c_p + μ_t/Pr_t)`; species (Eq. 19): `ε ρ D_i + ε μ_t/Sc_t`;
/// - at the start of each step [`store_old_time`](TurbulenceClosure::store_old_time), on each
///   outer corrector [`set_inlet_velocity`](TurbulenceClosure::set_inlet_velocity) for the
///   mass-flow inlets, and after the pressure, species, enthalpy and thermo of the last outer
///   corrector [`correct`](TurbulenceClosure::correct) (`turbulence->correct()`);
/// - after the state is replaced (construction, new temperature, porosity…)
///   [`correct_boundaries`](TurbulenceClosure::correct_boundaries) then
///   [`update_viscosity`](TurbulenceClosure::update_viscosity).
///
/// The two built in are [`LaminarClosure`] (μ_t = 0) and
/// [`StandardKEpsilon`]; `params.turbulence`
/// ([`TurbulenceModel`]) chooses between them, and
/// [`PorousReactingSolver::with_turbulence_model`](super::PorousReactingSolver::with_turbulence_model)
/// plugs in a user's model.
pub trait TurbulenceClosure: std::fmt::Debug + Send + Sync {
    /// Eddy viscosity μ_t per cell (Pa·s), `n_cells` values; `None` for a laminar gas (the
    /// solver then adds nothing).
    fn eddy_viscosity(&self) -> Option<&[Real]>;

    /// Wall-function viscosity μ_t,w per face (Pa·s), `n_faces` values (only wall faces are
    /// read); `None` when the model has no wall treatment (wall faces then take the owner
    /// cell's `ε (μ + μ_t)`).
    fn wall_viscosity(&self) -> Option<&[Real]>;

    /// Turbulent Prandtl number Pr_t of the enthalpy flux (–).
    fn prandtl_turbulent(&self) -> Real;

    /// Turbulent Schmidt number Sc_t of the species fluxes (–).
    fn schmidt_turbulent(&self) -> Real;

    /// Keeps the transported fields as the old time level of the step that starts.
    fn store_old_time(&mut self);

    /// The gas enters through patch `patch` with these face velocities (m/s, one per face of
    /// the patch): a mass-flow inlet whose velocity follows the state. Sets the inlet values of
    /// the transported fields.
    fn set_inlet_velocity(&mut self, patch: usize, velocity: &[Vec3]);

    /// Re-evaluates the boundary values of the transported fields with face fluxes `flux`
    /// (kg/s).
    fn correct_boundaries(&mut self, mesh: &Mesh, flux: &[Real]);

    /// [`TurbulenceClosure::correct_boundaries`] with the gas `flow` (its mesh and fluxes): on
    /// a decomposed mesh a model refreshes its fields' halos here (collective). The default
    /// calls `correct_boundaries(flow.mesh, flow.flux)`.
    ///
    /// # Errors
    /// [`crate::CfdError::Comm`] if a halo exchange fails.
    fn refresh_boundaries(&mut self, flow: &TurbulentFlow<'_>) -> CfdResult<()> {
        self.correct_boundaries(flow.mesh, flow.flux);
        Ok(())
    }

    /// Recomputes μ_t (and μ_t,w) from the model's fields and the gas `flow`.
    fn update_viscosity(&mut self, flow: &TurbulentFlow<'_>);

    /// One pass of the model's equations over a step of `dt` (s) after the pressure and
    /// scalars of the last outer corrector, then μ_t; pushes each equation's initial residual
    /// to `residuals` under the field's name.
    ///
    /// # Errors
    /// A linear solve that fails, or a field that becomes non-finite.
    fn correct(
        &mut self,
        flow: &TurbulentFlow<'_>,
        dt: Real,
        controls: TransportControls<'_>,
        residuals: &mut Vec<(String, Real)>,
    ) -> CfdResult<()>;

    /// A cell field of the model by name for output and sampling (for k–ε `k` (m²/s²),
    /// `epsilon` (m²/s³), `mut` (μ_t, Pa·s)); `None` if the model has no such field.
    fn field(&self, name: &str) -> Option<&[Real]>;

    /// The state a checkpoint must keep for the next step to take the same bits; `None` when
    /// the model has none.
    ///
    /// # Errors
    /// The state does not encode (the message says why).
    fn save_state(&self) -> Result<Option<TurbulenceState>, String>;

    /// Takes back a state written by [`TurbulenceClosure::save_state`] of the same model on the
    /// same mesh. Must check everything before changing anything: on error the model is left as
    /// it was.
    ///
    /// # Errors
    /// The state is missing, present for a model that keeps none, does not decode, or does not
    /// fit the mesh (the message says which).
    fn restore_state(&mut self, mesh: &Mesh, saved: Option<TurbulenceState>) -> Result<(), String>;

    /// The state to go back to if the sub-step about to be taken fails, kept in memory (taken
    /// before every sub-step when retries are on). By default the checkpoint state of
    /// [`TurbulenceClosure::save_state`]; a model overrides it (with
    /// [`TurbulenceClosure::restore_snapshot`]) by a plain copy of its fields, which restores the
    /// same bits without encoding them.
    ///
    /// # Errors
    /// The state cannot be taken (the message says why); the solver then retries nothing.
    fn snapshot(&self) -> Result<TurbulenceSnapshot, String> {
        self.save_state().map(TurbulenceSnapshot::encoded)
    }

    /// Takes back a snapshot of [`TurbulenceClosure::snapshot`] of the same model on the same
    /// mesh; by default through [`TurbulenceClosure::restore_state`]. On error the model is left
    /// as it was.
    ///
    /// # Errors
    /// The snapshot is not one this model takes, or does not fit (the message says which).
    fn restore_snapshot(
        &mut self,
        mesh: &Mesh,
        snapshot: &TurbulenceSnapshot,
    ) -> Result<(), String> {
        match snapshot.as_encoded() {
            Some(state) => self.restore_state(mesh, state.clone()),
            None => Err("the snapshot was not taken by this turbulence model".into()),
        }
    }
}

/// No turbulence model: μ_t = 0, nothing transported, nothing to correct.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LaminarClosure;

impl TurbulenceClosure for LaminarClosure {
    fn eddy_viscosity(&self) -> Option<&[Real]> {
        None
    }

    fn wall_viscosity(&self) -> Option<&[Real]> {
        None
    }

    /// 1 (unused: μ_t = 0).
    fn prandtl_turbulent(&self) -> Real {
        1.0
    }

    /// 1 (unused: μ_t = 0).
    fn schmidt_turbulent(&self) -> Real {
        1.0
    }

    fn store_old_time(&mut self) {}

    fn set_inlet_velocity(&mut self, _patch: usize, _velocity: &[Vec3]) {}

    fn correct_boundaries(&mut self, _mesh: &Mesh, _flux: &[Real]) {}

    fn update_viscosity(&mut self, _flow: &TurbulentFlow<'_>) {}

    fn correct(
        &mut self,
        _flow: &TurbulentFlow<'_>,
        _dt: Real,
        _controls: TransportControls<'_>,
        _residuals: &mut Vec<(String, Real)>,
    ) -> CfdResult<()> {
        Ok(())
    }

    fn field(&self, _name: &str) -> Option<&[Real]> {
        None
    }

    fn save_state(&self) -> Result<Option<TurbulenceState>, String> {
        Ok(None)
    }

    fn restore_state(
        &mut self,
        _mesh: &Mesh,
        saved: Option<TurbulenceState>,
    ) -> Result<(), String> {
        match saved {
            None => Ok(()),
            Some(_) => Err("saved and restoring solver differ in turbulence model".into()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn laminar_sublayer_edge_is_openfoams() {
        let p = KEpsilonParams::default();
        let y = p.y_plus_laminar();
        assert_relative_eq!(y, (p.e * y).ln() / p.kappa, max_relative = 1e-10);
        assert!((y - 11.53).abs() < 0.01, "{y}");
    }

    /// OpenFOAM's `bound(psi, psiMin)` (src/finiteVolume/cfdTools/general/bound/bound.C): a
    /// value ≤ 0 becomes `max(fvc::average(max(psi, psiMin)), psiMin)`, the area-weighted
    /// mean of the faces' values; here on a column of four equal cells, where each internal
    /// face value is the mean of its two cells and the `empty` sides do not count.
    #[test]
    fn bound_replaces_values_at_or_below_zero_by_the_face_average() {
        use crate::boundary::BoundaryCondition;
        use crate::mesh::block::BoxMesh;
        let mesh = BoxMesh::column(0, 0.04, [0.01, 0.01], 4)
            .unwrap()
            .build()
            .unwrap();
        let mut field = VolScalarField::new(
            "k",
            &mesh,
            1.0,
            vec![
                ("inlet", BoundaryCondition::FixedValue(3.0)),
                ("outlet", BoundaryCondition::ZeroGradient),
            ],
        )
        .unwrap();
        let minimum = 1e-15;
        field.values = vec![-1.0, 2.0, -0.5, 1e-20];
        field.correct_boundary(&mesh, None);
        assert_eq!(bound(&mesh, &mut field, minimum), 2);
        // Cell 0: the inlet face (3) and the face to cell 1 ((ψ_min + 2)/2).
        assert_relative_eq!(field.values[0], (3.0 + 1.0) / 2.0, max_relative = 1e-14);
        assert_eq!(field.values[1], 2.0);
        // Cell 2: faces (2 + ψ_min)/2 and (ψ_min + ψ_min)/2.
        assert_relative_eq!(field.values[2], 0.5, max_relative = 1e-14);
        // Positive but below the minimum: the minimum.
        assert_eq!(field.values[3], minimum);
        // Nothing at or below zero: only the clip.
        let mut positive = field.clone();
        positive.values = vec![1.0, 1e-16, 0.5, 2.0];
        assert_eq!(bound(&mesh, &mut positive, minimum), 0);
        assert_eq!(positive.values, vec![1.0, minimum, 0.5, 2.0]);
    }

    #[test]
    fn wall_viscosity_gives_log_law_shear() {
        // In the log layer τ_w = (μ + μ_t,w) u_P / y must equal ρ u_τ² when u_P follows the
        // log law and k = u_τ²/√C_μ.
        let p = KEpsilonParams::default();
        let (rho, mu, u_tau, y) = (1.2, 1.8e-5, 0.5, 0.002);
        let k = u_tau * u_tau / p.c_mu.sqrt();
        let y_plus = rho * u_tau * y / mu;
        let u_p = u_tau * (p.e * y_plus).ln() / p.kappa;
        let mu_w = p.wall_viscosity(k, y, mu, rho, p.y_plus_laminar());
        assert_relative_eq!(
            (mu + mu_w) * u_p / y,
            rho * u_tau * u_tau,
            max_relative = 1e-10
        );
    }
}
