//! Bad input gives typed errors that name what was wrong.

use std::sync::Arc;
use xdem_cfd::CfdError;
use xdem_cfd::boundary::BoundaryCondition;
use xdem_cfd::field::{VolScalarField, VolVectorField};
use xdem_cfd::fluid::{Exchange, FluidSolver};
use xdem_cfd::linear::{LinearSolverParams, Preconditioner, SolverKind};
use xdem_cfd::mesh::Mesh;
use xdem_cfd::mesh::block::BoxMesh;
use xdem_cfd::pimple::{IncompressibleFluid, PimpleParams, PimpleSolver, cavity_case};
use xdem_core::{CoreError, Location, Vec3};

fn cavity_mesh() -> Arc<Mesh> {
    Arc::new(BoxMesh::cavity(4, 1.0, 0.1).build().unwrap())
}

#[test]
fn unknown_patch_in_boundary_condition() {
    let mesh = cavity_mesh();
    let err = VolVectorField::new(
        "U",
        &mesh,
        Vec3::zeros(),
        vec![
            ("movingWall", BoundaryCondition::NoSlip),
            ("fixedWalls", BoundaryCondition::NoSlip),
            ("lid", BoundaryCondition::NoSlip),
        ],
    )
    .unwrap_err();
    assert!(
        matches!(&err, CfdError::UnknownPatch { name, .. } if name == "lid"),
        "{err}"
    );
    assert!(err.to_string().contains("lid") && err.to_string().contains("`U`"));
}

#[test]
fn missing_and_misplaced_boundary_conditions() {
    let mesh = cavity_mesh();
    let err = VolScalarField::new(
        "p",
        &mesh,
        0.0,
        vec![("movingWall", BoundaryCondition::ZeroGradient)],
    )
    .unwrap_err();
    assert!(
        matches!(&err, CfdError::MissingBoundaryCondition { field, patch } if field == "p" && patch == "fixedWalls"),
        "{err}"
    );
    let err = VolScalarField::new(
        "p",
        &mesh,
        0.0,
        vec![
            ("movingWall", BoundaryCondition::ZeroGradient),
            ("fixedWalls", BoundaryCondition::Empty),
        ],
    )
    .unwrap_err();
    assert!(
        matches!(&err, CfdError::IncompatibleBoundaryCondition { patch, .. } if patch == "fixedWalls"),
        "{err}"
    );
}

#[test]
fn inverted_cell_is_rejected() {
    let good = BoxMesh {
        cells: [2, 1, 1],
        ..BoxMesh::default()
    }
    .build()
    .unwrap();
    // Mirror the mesh through x = 0 without reordering faces: every cell turns inside out.
    let mirrored: Vec<Vec3> = good
        .points()
        .iter()
        .map(|p| Vec3::new(-p.x, p.y, p.z))
        .collect();
    let err = Mesh::new(
        mirrored,
        good.faces().to_vec(),
        good.owner().to_vec(),
        good.neighbour().to_vec(),
        good.patches().to_vec(),
    )
    .unwrap_err();
    assert!(
        matches!(err, CfdError::NonPositiveVolume { cell: 0, .. }),
        "{err}"
    );
}

#[test]
fn open_cell_is_rejected() {
    let good = BoxMesh {
        cells: [1, 1, 1],
        ..BoxMesh::default()
    }
    .build()
    .unwrap();
    // Drop the last boundary face (and shrink its patch): the cell is no longer closed.
    let mut faces = good.faces().to_vec();
    let mut owner = good.owner().to_vec();
    faces.pop();
    owner.pop();
    let mut patches = good.patches().to_vec();
    patches.last_mut().unwrap().size -= 1;
    let err = Mesh::new(
        good.points().to_vec(),
        faces,
        owner,
        good.neighbour().to_vec(),
        patches,
    )
    .unwrap_err();
    assert!(matches!(err, CfdError::OpenCell { cell: 0, .. }), "{err}");
}

#[test]
fn negative_viscosity_is_rejected() {
    let mesh = cavity_mesh();
    let u = VolVectorField::new(
        "U",
        &mesh,
        Vec3::zeros(),
        vec![
            ("movingWall", BoundaryCondition::MovingWall(Vec3::x())),
            ("fixedWalls", BoundaryCondition::NoSlip),
        ],
    )
    .unwrap();
    let p = VolScalarField::new(
        "p",
        &mesh,
        0.0,
        vec![
            ("movingWall", BoundaryCondition::ZeroGradient),
            ("fixedWalls", BoundaryCondition::ZeroGradient),
        ],
    )
    .unwrap();
    let fluid = IncompressibleFluid {
        viscosity: -1e-5,
        ..IncompressibleFluid::default()
    };
    let err = PimpleSolver::new(mesh, fluid, u, p, PimpleParams::default()).unwrap_err();
    assert!(
        matches!(&err, CfdError::Core(CoreError::InvalidParameter { name, .. }) if name == "viscosity"),
        "{err}"
    );
}

#[test]
fn missing_output_field_is_named() {
    let solver = cavity_case(4, 100.0, PimpleParams::default()).unwrap();
    let err = solver.cell_field("k").unwrap_err();
    assert_eq!(err, CfdError::MissingField("k".into()));
}

#[test]
fn bad_exchange_is_named() {
    let mut solver = cavity_case(4, 100.0, PimpleParams::default()).unwrap();
    let n = solver.mesh().n_cells();
    let mut bad = vec![Vec3::zeros(); n];
    bad[5].x = f64::NAN;
    let err = solver
        .advance(
            0.01,
            &Exchange {
                momentum_explicit: bad,
                ..Exchange::default()
            },
        )
        .unwrap_err();
    assert!(
        matches!(
            &err,
            CfdError::Core(CoreError::NonFinite {
                location: Location::Cell(5),
                ..
            })
        ),
        "{err}"
    );
    let err = solver
        .advance(
            0.01,
            &Exchange {
                gas_volume_fraction: vec![0.5; n - 1],
                ..Exchange::default()
            },
        )
        .unwrap_err();
    assert!(
        matches!(&err, CfdError::Core(CoreError::LengthMismatch { .. })),
        "{err}"
    );
}

#[test]
fn non_converging_pressure_solve_names_field_iterations_and_residual() {
    let params = PimpleParams {
        p_solver: LinearSolverParams {
            kind: SolverKind::Cg(Preconditioner::Jacobi),
            tolerance: 1e-14,
            rel_tol: 0.0,
            max_iterations: 2,
            ..LinearSolverParams::default()
        },
        ..PimpleParams::default()
    };
    let mut solver = cavity_case(16, 100.0, params).unwrap();
    let err = solver.advance(0.01, &Exchange::default()).unwrap_err();
    match err {
        CfdError::NoConvergence {
            field,
            iterations,
            residual,
        } => {
            assert_eq!(field, "p");
            assert_eq!(iterations, 2);
            assert!(residual > 1e-14);
        }
        other => panic!("unexpected {other}"),
    }
}

/// The coupling crate drives solvers through `dyn FluidSolver`; the read accessors have one
/// value per cell.
#[test]
fn solver_is_usable_as_a_trait_object() {
    let mut solver: Box<dyn FluidSolver> =
        Box::new(cavity_case(8, 100.0, PimpleParams::default()).unwrap());
    let n = solver.mesh().n_cells();
    let report = solver.advance(0.01, &Exchange::default()).unwrap();
    assert_eq!(report.outer_iterations, 1);
    assert!((report.time - 0.01).abs() < 1e-15);
    assert_eq!(solver.state().velocity.len(), n);
    assert_eq!(solver.state().pressure.len(), n);
    assert_eq!(solver.state().pressure_gradient.len(), n);
    assert_eq!(solver.state().temperature.len(), n);
    assert_eq!(solver.state().density.len(), n);
    assert_eq!(solver.state().viscosity.len(), n);
    assert!(solver.state().species_names.is_empty());
    assert!(solver.state().mass_fraction(0).is_none());
    // The lid has started to drag the fluid along.
    assert!(solver.state().velocity.iter().any(|u| u.x > 0.0));
}
