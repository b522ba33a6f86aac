//! The standard k–ε transport equations with wall functions, solved after the pressure and the
//! scalars of the last outer corrector, and the eddy viscosity μ_t they give (it enters the
//! diffusivities of Eqs 17–19); rhoPimpleFoam's `turbulence->correct()`. The model is
//! [`StandardKEpsilon`], one [`TurbulenceClosure`].

use super::domain::{SerialGas, TransportDomain};
use super::params::GasBoundary;
use super::turbulence::{
    KEpsilonParams, TransportControls, TurbulenceClosure, TurbulenceSnapshot, TurbulenceState,
    TurbulentFlow, bound,
};
use crate::boundary::BoundaryCondition;
use crate::error::CfdResult;
use crate::field::VolScalarField;
use crate::fvc;
use crate::fvm;
use crate::mesh::Mesh;
use xdem_core::{Real, Vec3};

/// The k–ε state: fields, eddy viscosity per cell and on wall faces. Its field names are the
/// checkpoint's (`k`, `epsilon`, `mu_t`, `mu_t_wall`).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub(super) struct TurbulenceFields {
    pub(super) k: VolScalarField,
    pub(super) epsilon: VolScalarField,
    /// μ_t per cell (Pa·s).
    pub(super) mu_t: Vec<Real>,
    /// μ_t,w per face (Pa·s), non-zero only on wall faces.
    pub(super) mu_t_wall: Vec<Real>,
}

/// The standard k–ε model (Launder & Spalding 1974) with OpenFOAM's wall functions, in the
/// porous form (see [`super::turbulence`] for the equations).
#[derive(Debug, Clone)]
pub struct StandardKEpsilon {
    params: KEpsilonParams,
    fields: TurbulenceFields,
}

impl StandardKEpsilon {
    /// The model on `mesh` with the solver's gas conditions `boundaries` (one per patch, in
    /// patch order; `None` for cyclic, empty and symmetry patches): k and ϵ start at
    /// `initial_k`, `initial_epsilon`; velocity inlets fix them from the inlet speed and the
    /// inlet intensity and mixing length, mass-flow inlets from the initial values (then from the
    /// velocity on each outer corrector), the other patches have zero gradient.
    ///
    /// # Errors
    /// Constants that are not positive (naming the constant); `boundaries` that do not fit the
    /// mesh's patches.
    pub fn new(
        params: KEpsilonParams,
        mesh: &Mesh,
        boundaries: &[Option<GasBoundary>],
    ) -> CfdResult<Self> {
        Self::on_domain(params, mesh, boundaries, &SerialGas)
    }

    /// [`StandardKEpsilon::new`] on `domain`'s mesh `mesh` (its fields with processor
    /// conditions when decomposed).
    pub(super) fn on_domain(
        params: KEpsilonParams,
        mesh: &Mesh,
        boundaries: &[Option<GasBoundary>],
        domain: &dyn TransportDomain,
    ) -> CfdResult<Self> {
        let tp = params;
        tp.validate()?;
        if boundaries.len() != mesh.patches().len() {
            return Err(xdem_core::CoreError::LengthMismatch {
                name: "boundaries".into(),
                expected: mesh.patches().len(),
                actual: boundaries.len(),
            }
            .into());
        }
        let mut k_conditions = Vec::new();
        let mut epsilon_conditions = Vec::new();
        for (patch, condition) in mesh.patches().iter().zip(boundaries) {
            let Some(condition) = condition else { continue };
            let (k, e) = match condition {
                GasBoundary::VelocityInlet { velocity, .. } => {
                    let k = tp.inlet_k(velocity.norm());
                    (
                        BoundaryCondition::FixedValue(k),
                        BoundaryCondition::FixedValue(tp.inlet_epsilon(k)),
                    )
                }
                GasBoundary::MassFlowInlet { .. }
                | GasBoundary::SuperficialVelocityInlet { .. } => (
                    BoundaryCondition::FixedValues(vec![tp.initial_k; patch.size]),
                    BoundaryCondition::FixedValues(vec![tp.initial_epsilon; patch.size]),
                ),
                _ => (
                    BoundaryCondition::ZeroGradient,
                    BoundaryCondition::ZeroGradient,
                ),
            };
            k_conditions.push((patch.name.as_str(), k));
            epsilon_conditions.push((patch.name.as_str(), e));
        }
        let fields = TurbulenceFields {
            k: domain.scalar_field("k", mesh, tp.initial_k, k_conditions)?,
            epsilon: domain.scalar_field(
                "epsilon",
                mesh,
                tp.initial_epsilon,
                epsilon_conditions,
            )?,
            mu_t: vec![0.0; mesh.n_cells()],
            mu_t_wall: vec![0.0; mesh.n_faces()],
        };
        Ok(StandardKEpsilon { params, fields })
    }

    /// The model's constants.
    pub fn params(&self) -> &KEpsilonParams {
        &self.params
    }

    /// Turbulent kinetic energy k per cell (m²/s²).
    pub fn k(&self) -> &[Real] {
        &self.fields.k.values
    }

    /// Dissipation rate ϵ per cell (m²/s³).
    pub fn epsilon(&self) -> &[Real] {
        &self.fields.epsilon.values
    }
}

impl TurbulenceClosure for StandardKEpsilon {
    fn eddy_viscosity(&self) -> Option<&[Real]> {
        Some(&self.fields.mu_t)
    }

    fn wall_viscosity(&self) -> Option<&[Real]> {
        Some(&self.fields.mu_t_wall)
    }

    fn prandtl_turbulent(&self) -> Real {
        self.params.prandtl_turbulent
    }

    fn schmidt_turbulent(&self) -> Real {
        self.params.schmidt_turbulent
    }

    fn store_old_time(&mut self) {
        self.fields.k.store_old_time();
        self.fields.epsilon.store_old_time();
    }

    /// k = 1.5 (I |u|)², ϵ = C_μ^¾ k^{3/2}/l on each face of the inlet.
    fn set_inlet_velocity(&mut self, patch: usize, velocity: &[Vec3]) {
        let tp = self.params;
        let t = &mut self.fields;
        let k: Vec<Real> = velocity.iter().map(|u| tp.inlet_k(u.norm())).collect();
        let e: Vec<Real> = k.iter().map(|&k| tp.inlet_epsilon(k)).collect();
        t.k.boundary[patch].condition = BoundaryCondition::FixedValues(k);
        t.epsilon.boundary[patch].condition = BoundaryCondition::FixedValues(e);
    }

    fn correct_boundaries(&mut self, mesh: &Mesh, flux: &[Real]) {
        self.fields.k.correct_boundary(mesh, Some(flux));
        self.fields.epsilon.correct_boundary(mesh, Some(flux));
    }

    fn refresh_boundaries(&mut self, flow: &TurbulentFlow<'_>) -> CfdResult<()> {
        let (mesh, flux) = (flow.mesh, Some(flow.flux));
        flow.domain.refresh_scalar(mesh, &mut self.fields.k, flux)?;
        flow.domain
            .refresh_scalar(mesh, &mut self.fields.epsilon, flux)
    }

    /// μ_t = ρ C_μ k²/ϵ per cell and the wall-function μ_t,w per wall face.
    fn update_viscosity(&mut self, flow: &TurbulentFlow<'_>) {
        let tp = self.params;
        let mesh = flow.mesh;
        let y_plus_lam = tp.y_plus_laminar();
        let walls = flow.walls;
        let t = &mut self.fields;
        for c in 0..mesh.n_cells() {
            let k = t.k.values[c];
            let e = t.epsilon.values[c];
            t.mu_t[c] = flow.density[c] * tp.c_mu * k * k / e;
        }
        for (p, patch) in mesh.patches().iter().enumerate() {
            if !walls[p] {
                continue;
            }
            for f in patch.faces() {
                let o = mesh.owner()[f];
                let y = 1.0 / mesh.delta_coeffs()[f];
                t.mu_t_wall[f] = tp.wall_viscosity(
                    t.k.values[o],
                    y,
                    flow.viscosity[o],
                    flow.density[o],
                    y_plus_lam,
                );
            }
        }
    }

    /// One pass of the ϵ then the k equation, then μ_t.
    fn correct(
        &mut self,
        flow: &TurbulentFlow<'_>,
        dt: Real,
        controls: TransportControls<'_>,
        residuals: &mut Vec<(String, Real)>,
    ) -> CfdResult<()> {
        let tp = self.params;
        let mesh = flow.mesh;
        let n = mesh.n_cells();
        const K_MIN: Real = 1e-15;
        const EPSILON_MIN: Real = 1e-15;
        let grad_u = fvc::grad(mesh, flow.velocity, crate::fvc::GradScheme::GaussLinear);
        let TurbulenceFields {
            k: k_field,
            epsilon: epsilon_field,
            mu_t,
            mu_t_wall,
        } = &mut self.fields;
        // k and ϵ at the start of the pass, read in place: each is read only before its own
        // solve overwrites it.
        let k_now: &[Real] = &k_field.values;
        let mut production = vec![0.0; n];
        let mut divergence = vec![0.0; n];
        for c in 0..n {
            let g = &grad_u[c];
            let trace = g.trace();
            let two_symm_dot = (g + g.transpose()).component_mul(g).sum();
            production[c] = mu_t[c] * (two_symm_dot - 2.0 / 3.0 * trace * trace);
            divergence[c] = trace;
        }
        // Wall cells: G and ϵ from the log law, averaged over the cell's wall faces.
        let mut wall_faces_of_cell = vec![0usize; n];
        for (p, patch) in mesh.patches().iter().enumerate() {
            if flow.walls[p] {
                for f in patch.faces() {
                    wall_faces_of_cell[mesh.owner()[f]] += 1;
                }
            }
        }
        let mut wall_production = vec![0.0; n];
        let mut wall_epsilon = vec![0.0; n];
        let c_mu_quarter = tp.c_mu.powf(0.25);
        for (p, patch) in mesh.patches().iter().enumerate() {
            if !flow.walls[p] {
                continue;
            }
            for (i, f) in patch.faces().enumerate() {
                let o = mesh.owner()[f];
                let weight = 1.0 / wall_faces_of_cell[o] as Real;
                let y = 1.0 / mesh.delta_coeffs()[f];
                let normal = mesh.face_areas()[f] / mesh.face_area_magnitudes()[f];
                let relative = flow.velocity.values[o] - flow.velocity.boundary[p].values[i];
                let tangential = relative - normal * relative.dot(&normal);
                let shear_rate = tangential.norm() / y;
                let k = k_now[o].max(K_MIN);
                wall_production[o] += weight
                    * (flow.viscosity[o] + mu_t_wall[f])
                    * shear_rate
                    * c_mu_quarter
                    * k.sqrt()
                    / (tp.kappa * y);
                wall_epsilon[o] += weight * tp.c_mu.powf(0.75) * k.powf(1.5) / (tp.kappa * y);
            }
        }
        for c in 0..n {
            if wall_faces_of_cell[c] > 0 {
                production[c] = wall_production[c];
            }
        }
        let gas_mass = flow.gas_mass_per_volume;
        let diffusivity = |sigma: Real| -> CfdResult<Vec<Real>> {
            let cells: Vec<Real> = (0..n)
                .map(|c| flow.porosity[c] * (flow.viscosity[c] + mu_t[c] / sigma))
                .collect();
            flow.interpolate(&cells)
        };
        let gamma_epsilon = diffusivity(tp.sigma_epsilon)?;
        let gamma_k = diffusivity(tp.sigma_k)?;

        // ϵ equation.
        let epsilon_now: &[Real] = &epsilon_field.values;
        let mut implicit = vec![0.0; n];
        let mut explicit = vec![0.0; n];
        for c in 0..n {
            let ratio = epsilon_now[c] / k_now[c].max(K_MIN);
            explicit[c] = flow.porosity[c] * tp.c1 * production[c] * ratio;
            implicit[c] = flow.porosity[c] * tp.c2 * flow.density[c] * ratio;
            let compression = 2.0 / 3.0 * tp.c1 * gas_mass[c] * divergence[c];
            if compression > 0.0 {
                implicit[c] += compression;
            } else {
                explicit[c] -= compression * epsilon_now[c];
            }
        }
        let scheme = controls.convection;
        let corrected = controls.non_orthogonal_correction;
        let (convection, diffusion) = flow.domain.scalar_div_and_laplacian(
            mesh,
            flow.flux,
            &gamma_epsilon,
            epsilon_field,
            scheme,
            corrected,
        )?;
        let mut eqn = (fvm::ddt_conservative(
            mesh,
            gas_mass,
            flow.gas_mass_per_volume_old,
            epsilon_field,
            dt,
        ) + convection
            - diffusion
            + fvm::sp(mesh, &implicit, epsilon_field))
        .equals_field(mesh, &explicit);
        // Wall cells: ϵ fixed to its log-law value by a dominant implicit source.
        for c in 0..n {
            if wall_faces_of_cell[c] > 0 {
                let penalty = 1e10 * eqn.diag[c].abs().max(Real::MIN_POSITIVE);
                eqn.diag[c] += penalty;
                eqn.source[c] += penalty * wall_epsilon[c];
            }
        }
        let performance = flow.domain.solve(
            &eqn,
            mesh,
            epsilon_field,
            controls.solver,
            controls.workspaces,
            Some(flow.flux),
        )?;
        residuals.push(("epsilon".into(), performance[0].initial_residual));
        bound(mesh, epsilon_field, EPSILON_MIN);
        flow.domain.agree_all(epsilon_field.check_finite())?;

        // k equation (ϵ/k from the new ϵ, implicit in k).
        for c in 0..n {
            explicit[c] = flow.porosity[c] * production[c];
            implicit[c] = gas_mass[c] * epsilon_field.values[c] / k_now[c].max(K_MIN);
            let compression = 2.0 / 3.0 * gas_mass[c] * divergence[c];
            if compression > 0.0 {
                implicit[c] += compression;
            } else {
                explicit[c] -= compression * k_now[c];
            }
        }
        let (convection, diffusion) = flow
            .domain
            .scalar_div_and_laplacian(mesh, flow.flux, &gamma_k, k_field, scheme, corrected)?;
        let eqn =
            (fvm::ddt_conservative(mesh, gas_mass, flow.gas_mass_per_volume_old, k_field, dt)
                + convection
                - diffusion
                + fvm::sp(mesh, &implicit, k_field))
            .equals_field(mesh, &explicit);
        let performance = flow.domain.solve(
            &eqn,
            mesh,
            k_field,
            controls.solver,
            controls.workspaces,
            Some(flow.flux),
        )?;
        residuals.push(("k".into(), performance[0].initial_residual));
        bound(mesh, k_field, K_MIN);
        flow.domain.agree_all(k_field.check_finite())?;
        flow.domain.refresh_scalar(mesh, k_field, Some(flow.flux))?;
        flow.domain
            .refresh_scalar(mesh, epsilon_field, Some(flow.flux))?;
        self.update_viscosity(flow);
        Ok(())
    }

    fn field(&self, name: &str) -> Option<&[Real]> {
        match name {
            "k" => Some(&self.fields.k.values),
            "epsilon" => Some(&self.fields.epsilon.values),
            "mut" => Some(&self.fields.mu_t),
            _ => None,
        }
    }

    /// The k–ε fields under the checkpoint's names: `k`, `epsilon` (with their boundary
    /// conditions and old time levels), `mu_t`, `mu_t_wall`.
    fn save_state(&self) -> Result<Option<TurbulenceState>, String> {
        TurbulenceState::encode(&self.fields).map(Some)
    }

    fn restore_state(&mut self, mesh: &Mesh, saved: Option<TurbulenceState>) -> Result<(), String> {
        let Some(saved) = saved else {
            return Err("saved and restoring solver differ in turbulence model".into());
        };
        let fields: TurbulenceFields = saved.decode()?;
        check_fits(&fields, mesh)?;
        self.fields = fields;
        Ok(())
    }

    /// A clone of the fields (the same bits as the encoded state, without the encoding).
    fn snapshot(&self) -> Result<TurbulenceSnapshot, String> {
        Ok(TurbulenceSnapshot::native(self.fields.clone()))
    }

    fn restore_snapshot(
        &mut self,
        mesh: &Mesh,
        snapshot: &TurbulenceSnapshot,
    ) -> Result<(), String> {
        if let Some(fields) = snapshot.downcast_ref::<TurbulenceFields>() {
            check_fits(fields, mesh)?;
            self.fields.clone_from(fields);
            return Ok(());
        }
        match snapshot.as_encoded() {
            Some(state) => self.restore_state(mesh, state.clone()),
            None => Err("the snapshot was not taken by a k–ε model".into()),
        }
    }
}

/// Checks that saved k–ε fields have one value per cell (and μ_t,w one per face) of `mesh`.
fn check_fits(fields: &TurbulenceFields, mesh: &Mesh) -> Result<(), String> {
    let (n, n_faces) = (mesh.n_cells(), mesh.n_faces());
    if fields.k.values.len() != n || fields.epsilon.values.len() != n || fields.mu_t.len() != n {
        return Err(format!("k–ε cell fields do not have {n} values"));
    }
    if fields.mu_t_wall.len() != n_faces {
        return Err(format!(
            "mu_t_wall has {} values, {n_faces} faces",
            fields.mu_t_wall.len()
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::block::BoxMesh;

    /// The ϵ upstream of a peak, convected with central differencing (unbounded: its deferred
    /// correction takes more out of the cell than flows in), solves to a negative value. It
    /// must then be bounded as OpenFOAM's `bound(epsilon_, epsilonMin_)` does, to the average of
    /// its faces' values, not clipped to ϵ_min = 10⁻¹⁵: clipped, μ_t = ρ C_μ k²/ϵ is about
    /// 10¹⁰ Pa·s in that cell, and in the packed bed such a cell made the next k system stall.
    #[test]
    fn negative_epsilon_is_bounded_by_its_neighbours() {
        use crate::boundary::BoundaryCondition;
        use crate::field::VolVectorField;
        use crate::fvm::{ConvectionScheme, DivScheme};
        use crate::linear::{LinearSolverParams, SolverWorkspace};
        let n = 20;
        let mesh = BoxMesh::column(0, 0.2, [0.01, 0.01], n)
            .unwrap()
            .build()
            .unwrap();
        let outlet = || Some(GasBoundary::PressureOutlet { pressure: 101325.0 });
        let boundaries: Vec<Option<GasBoundary>> = mesh
            .patches()
            .iter()
            .map(|p| (p.name != "sides").then(outlet).flatten())
            .collect();
        let params = KEpsilonParams {
            initial_k: 1e-2,
            initial_epsilon: 1e-3,
            ..KEpsilonParams::default()
        };
        let mut model = StandardKEpsilon::new(params, &mesh, &boundaries).unwrap();
        let peak = 10;
        model.fields.epsilon.values[peak] = 1.0;
        model.fields.epsilon.correct_boundary(&mesh, None);
        model.store_old_time();
        let u = Vec3::new(10.0, 0.0, 0.0);
        let velocity = VolVectorField::new(
            "U",
            &mesh,
            u,
            vec![
                ("inlet", BoundaryCondition::FixedValue(u)),
                ("outlet", BoundaryCondition::ZeroGradient),
            ],
        )
        .unwrap();
        let ones = vec![1.0; n];
        let viscosity = vec![1.8e-5; n];
        let flux: Vec<Real> = mesh.face_areas().iter().map(|s| u.dot(s)).collect();
        let walls = vec![false; mesh.patches().len()];
        let flow = TurbulentFlow {
            mesh: &mesh,
            walls: &walls,
            velocity: &velocity,
            density: &ones,
            viscosity: &viscosity,
            porosity: &ones,
            flux: &flux,
            gas_mass_per_volume: &ones,
            gas_mass_per_volume_old: &ones,
            domain: &SerialGas,
        };
        model.update_viscosity(&flow);
        let solver = LinearSolverParams {
            tolerance: 1e-12,
            rel_tol: 0.0,
            ..LinearSolverParams::default()
        };
        let mut workspaces = vec![SolverWorkspace::default()];
        let controls = TransportControls {
            convection: DivScheme {
                interpolation: ConvectionScheme::Linear,
                ..DivScheme::default()
            },
            non_orthogonal_correction: false,
            solver: &solver,
            workspaces: &mut workspaces,
        };
        let mut residuals = Vec::new();
        model
            .correct(&flow, 1e-4, controls, &mut residuals)
            .unwrap();
        let e = model.epsilon();
        let minimum = 1e-15;
        // The cell before the peak: two equal x faces, each the mean of its two cells (the
        // sides are empty), the cell itself counted as ϵ_min.
        let up = peak - 1;
        let average = (0.5 * (e[up - 1] + minimum) + 0.5 * (minimum + e[peak])) / 2.0;
        assert!(
            (e[up] - average).abs() <= 1e-12 * average,
            "ϵ before the peak {:e}, its faces' average {average:e}",
            e[up]
        );
        let mu_t_max = model.fields.mu_t.iter().cloned().fold(0.0, Real::max);
        assert!(mu_t_max < 1.0, "largest μ_t {mu_t_max:e} Pa·s");
        assert!(e.iter().all(|&v| v > 0.0 && v.is_finite()));
    }

    #[test]
    fn checkpoint_state_has_the_bytes_of_the_fields() {
        // The gas section kept `Option<TurbulenceFields>` before the seam: the state through
        // `TurbulenceState` must encode to the same CBOR bytes, and decode back.
        let mesh = BoxMesh {
            cells: [3, 2, 2],
            ..BoxMesh::default()
        }
        .build()
        .unwrap();
        let boundaries: Vec<Option<GasBoundary>> = (0..mesh.patches().len())
            .map(|p| {
                Some(if p == 0 {
                    GasBoundary::MassFlowInlet {
                        mass_flow: 1e-3,
                        temperature: 300.0,
                        mass_fractions: vec![1.0],
                    }
                } else {
                    GasBoundary::Wall { temperature: None }
                })
            })
            .collect();
        let mut model =
            StandardKEpsilon::new(KEpsilonParams::default(), &mesh, &boundaries).unwrap();
        model.store_old_time();
        for (c, m) in model.fields.mu_t.iter_mut().enumerate() {
            *m = 1e-5 * (c as Real + 0.1).sqrt();
        }
        model.fields.mu_t_wall[mesh.n_faces() - 1] = 2.5e-6;
        let mut direct = Vec::new();
        ciborium::into_writer(&Some(&model.fields), &mut direct).unwrap();
        let state = model.save_state().unwrap();
        let mut through_state = Vec::new();
        ciborium::into_writer(&state, &mut through_state).unwrap();
        assert_eq!(direct, through_state);
        let mut restored =
            StandardKEpsilon::new(KEpsilonParams::default(), &mesh, &boundaries).unwrap();
        restored.restore_state(&mesh, state).unwrap();
        assert_eq!(restored.fields.mu_t, model.fields.mu_t);
        assert_eq!(restored.fields.mu_t_wall, model.fields.mu_t_wall);
        assert!(restored.restore_state(&mesh, None).is_err());
    }

    /// The in-memory snapshot of the sub-step retry must give back the bits the encoded
    /// checkpoint state gives (what the retry used before), and refuse a foreign snapshot.
    #[test]
    fn snapshot_restores_the_bits_of_the_encoded_state() {
        let mesh = BoxMesh {
            cells: [3, 2, 2],
            ..BoxMesh::default()
        }
        .build()
        .unwrap();
        let boundaries: Vec<Option<GasBoundary>> = (0..mesh.patches().len())
            .map(|_| Some(GasBoundary::Wall { temperature: None }))
            .collect();
        let fresh = || StandardKEpsilon::new(KEpsilonParams::default(), &mesh, &boundaries);
        let mut model = fresh().unwrap();
        model.store_old_time();
        for (c, (k, m)) in model
            .fields
            .k
            .values
            .iter_mut()
            .zip(&mut model.fields.mu_t)
            .enumerate()
        {
            *k = 1e-3 / (c as Real + 0.3);
            *m = 1e-5 * (c as Real + 0.1).sqrt();
        }
        model.fields.mu_t_wall[2] = -0.0;
        model.fields.mu_t_wall[mesh.n_faces() - 1] = 2.5e-6;
        let snapshot = model.snapshot().unwrap();
        let state = model.save_state().unwrap();
        let mut through_state = fresh().unwrap();
        through_state.restore_state(&mesh, state.clone()).unwrap();
        let mut through_snapshot = fresh().unwrap();
        through_snapshot.restore_snapshot(&mesh, &snapshot).unwrap();
        let bytes = |m: &StandardKEpsilon| {
            let mut out = Vec::new();
            ciborium::into_writer(&m.fields, &mut out).unwrap();
            out
        };
        assert_eq!(bytes(&through_snapshot), bytes(&through_state));
        assert_eq!(bytes(&through_snapshot), bytes(&model));
        assert_eq!(
            through_snapshot.fields.mu_t_wall[2].to_bits(),
            (-0.0 as Real).to_bits()
        );
        // An encoded snapshot (a user model's default) still restores a k–ε model.
        let mut through_encoded = fresh().unwrap();
        through_encoded
            .restore_snapshot(&mesh, &TurbulenceSnapshot::encoded(state))
            .unwrap();
        assert_eq!(bytes(&through_encoded), bytes(&model));
        // A snapshot of something else is refused by name, the model left as it was.
        let error = through_snapshot
            .restore_snapshot(&mesh, &TurbulenceSnapshot::native(1_u8))
            .unwrap_err();
        assert!(error.contains("k–ε"), "{error}");
        assert_eq!(bytes(&through_snapshot), bytes(&model));
        // A snapshot from another mesh does not fit.
        let other = BoxMesh {
            cells: [2, 2, 2],
            ..BoxMesh::default()
        }
        .build()
        .unwrap();
        let error = through_snapshot
            .restore_snapshot(&other, &snapshot)
            .unwrap_err();
        assert!(error.contains("8 values"), "{error}");
    }
}
