//! A user's turbulence model plugged into the porous gas solver: a constant eddy viscosity
//! μ_t (no transport equations, no wall function). Momentum must then diffuse with μ + μ_t, so a
//! lid-driven box run with it matches, to round-off, a laminar run whose viscosity is raised by
//! μ_t, and differs clearly from the laminar run with μ alone. The model's correction step runs
//! once per step, and its field and checkpoint state go through the solver.

use std::sync::Arc;
use xdem_cfd::error::CfdResult;
use xdem_cfd::fluid::{Exchange, FluidSolver};
use xdem_cfd::mesh::{Mesh, block::BoxMesh};
use xdem_cfd::reacting::{
    ConstantGas, GasBoundary, InitialGas, PorousReactingParams, PorousReactingSolver,
    TransportControls, TurbulenceClosure, TurbulenceModel, TurbulenceState, TurbulentFlow,
};
use xdem_core::checkpoint::Checkpoint;
use xdem_core::{GasMixture, Real, Species, Vec3};

const MU: Real = 1.0e-3; // Pa·s, laminar
const MU_T: Real = 2.0e-3; // Pa·s, the user's eddy viscosity
const DT: Real = 0.01; // s
const STEPS: usize = 8;

/// μ_t constant in space and time; counts its corrections (its checkpoint state).
#[derive(Debug)]
struct ConstantEddyViscosity {
    mu_t: Vec<Real>,
    corrections: u64,
}

impl ConstantEddyViscosity {
    fn new(mesh: &Mesh) -> Self {
        ConstantEddyViscosity {
            mu_t: vec![MU_T; mesh.n_cells()],
            corrections: 0,
        }
    }
}

impl TurbulenceClosure for ConstantEddyViscosity {
    fn eddy_viscosity(&self) -> Option<&[Real]> {
        Some(&self.mu_t)
    }
    fn wall_viscosity(&self) -> Option<&[Real]> {
        None
    }
    fn prandtl_turbulent(&self) -> Real {
        0.9
    }
    fn schmidt_turbulent(&self) -> Real {
        0.7
    }
    fn store_old_time(&mut self) {}
    fn set_inlet_velocity(&mut self, _patch: usize, _velocity: &[Vec3]) {}
    fn correct_boundaries(&mut self, _mesh: &Mesh, _flux: &[Real]) {}
    fn update_viscosity(&mut self, flow: &TurbulentFlow<'_>) {
        self.mu_t.resize(flow.mesh.n_cells(), MU_T);
    }
    fn correct(
        &mut self,
        _flow: &TurbulentFlow<'_>,
        _dt: Real,
        _controls: TransportControls<'_>,
        residuals: &mut Vec<(String, Real)>,
    ) -> CfdResult<()> {
        self.corrections += 1;
        residuals.push(("mut".into(), 0.0));
        Ok(())
    }
    fn field(&self, name: &str) -> Option<&[Real]> {
        (name == "mut").then_some(self.mu_t.as_slice())
    }
    fn save_state(&self) -> Result<Option<TurbulenceState>, String> {
        TurbulenceState::encode(&self.corrections).map(Some)
    }
    fn restore_state(
        &mut self,
        _mesh: &Mesh,
        saved: Option<TurbulenceState>,
    ) -> Result<(), String> {
        let saved = saved.ok_or("no turbulence state saved")?;
        self.corrections = saved.decode()?;
        Ok(())
    }
}

/// A 0.1 m box of nitrogen at rest, its lid (`ymax`) moving at 0.05 m/s along x, with constant
/// properties of viscosity `mu`; no heat conduction (so μ_t enters only the momentum).
fn lid_box(mu: Real) -> PorousReactingSolver {
    let mesh = Arc::new(
        BoxMesh {
            lengths: Vec3::new(0.1, 0.1, 0.1),
            cells: [5, 5, 2],
            ..BoxMesh::default()
        }
        .build()
        .unwrap(),
    );
    let boundaries = ["xmin", "xmax", "ymin", "ymax", "zmin", "zmax"]
        .into_iter()
        .map(|p| {
            let wall = if p == "ymax" {
                GasBoundary::MovingWall {
                    velocity: Vec3::new(0.05, 0.0, 0.0),
                    temperature: None,
                }
            } else {
                GasBoundary::Wall { temperature: None }
            };
            (p, wall)
        })
        .collect();
    let params = PorousReactingParams {
        heat_conduction: false,
        turbulence: TurbulenceModel::Laminar,
        constant_properties: Some(ConstantGas {
            molar_mass: 0.028,
            heat_capacity: 1040.0,
            viscosity: mu,
            prandtl: 0.7,
        }),
        ..PorousReactingParams::default()
    };
    PorousReactingSolver::new(
        mesh,
        GasMixture::new(&[Species::N2]).unwrap(),
        InitialGas {
            pressure: 1.0e5,
            temperature: 300.0,
            velocity: Vec3::zeros(),
            mass_fractions: vec![1.0],
        },
        boundaries,
        params,
        0.01,
    )
    .unwrap()
}

fn run(solver: &mut PorousReactingSolver, steps: usize) -> Vec<Vec3> {
    for _ in 0..steps {
        let report = solver.advance(DT, &Exchange::default()).unwrap();
        assert!(report.time > 0.0);
    }
    solver.state().velocity.to_vec()
}

fn max_difference(a: &[Vec3], b: &[Vec3]) -> Real {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).amax())
        .fold(0.0, Real::max)
}

#[test]
fn constant_eddy_viscosity_diffuses_momentum_like_a_larger_laminar_viscosity() {
    let plain = lid_box(MU);
    let model = ConstantEddyViscosity::new(plain.mesh());
    let mut user = plain.with_turbulence_model(model).unwrap();
    let u_user = run(&mut user, STEPS);
    let u_raised = run(&mut lid_box(MU + MU_T), STEPS);
    let u_laminar = run(&mut lid_box(MU), STEPS);

    let speed = u_user.iter().map(|u| u.norm()).fold(0.0, Real::max);
    assert!(speed > 1e-3, "the lid set no gas in motion: {speed}");
    let same = max_difference(&u_user, &u_raised);
    assert!(
        same <= 1e-12 * speed,
        "μ_t = {MU_T} differs from μ + μ_t by {same:e} (speed {speed:e})"
    );
    let apart = max_difference(&u_user, &u_laminar);
    assert!(
        apart > 1e-2 * speed,
        "the model had no effect: {apart:e} against μ alone (speed {speed:e})"
    );

    // The model is what the solver reports and corrects.
    assert!(
        user.cell_field("mut").is_ok(),
        "the model's field is not reachable"
    );
    let mut checkpoint = Checkpoint::default();
    user.save_checkpoint(&mut checkpoint).unwrap();
    let mut restored = lid_box(MU)
        .with_turbulence_model(ConstantEddyViscosity::new(user.mesh()))
        .unwrap();
    restored.restore_checkpoint(&checkpoint).unwrap();
    let saved: u64 = restored
        .turbulence()
        .save_state()
        .unwrap()
        .unwrap()
        .decode()
        .unwrap();
    assert_eq!(saved, STEPS as u64, "one correction per step");
    // The restored run continues on the same bits as the original.
    let next_user = run(&mut user, 1);
    let next_restored = run(&mut restored, 1);
    assert_eq!(next_user, next_restored);
}

#[test]
fn a_user_model_of_the_wrong_size_is_refused() {
    let plain = lid_box(MU);
    let model = ConstantEddyViscosity {
        mu_t: vec![MU_T; 3],
        corrections: 0,
    };
    // update_viscosity resizes to the mesh, so give one that does not: wrap it.
    #[derive(Debug)]
    struct Short(ConstantEddyViscosity);
    impl TurbulenceClosure for Short {
        fn eddy_viscosity(&self) -> Option<&[Real]> {
            self.0.eddy_viscosity()
        }
        fn wall_viscosity(&self) -> Option<&[Real]> {
            None
        }
        fn prandtl_turbulent(&self) -> Real {
            1.0
        }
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
            _saved: Option<TurbulenceState>,
        ) -> Result<(), String> {
            Ok(())
        }
    }
    let error = plain.with_turbulence_model(Short(model)).unwrap_err();
    assert!(error.to_string().contains("eddy_viscosity"), "{error}");
}
