//! Bad meshes and solver controls are typed errors that name the value (not silent
//! acceptance, not an error about something else later).

use xdem_cfd::CfdError;
use xdem_cfd::linear::{LduSystem, LinearSolverParams, SolverWorkspace, solve};
use xdem_cfd::mesh::Mesh;
use xdem_cfd::mesh::block::BoxMesh;
use xdem_cfd::mesh::polymesh::{read_polymesh, write_polymesh};
use xdem_core::{CoreError, Real, Vec3};

fn one_cell() -> Mesh {
    BoxMesh {
        cells: [1, 1, 1],
        ..BoxMesh::default()
    }
    .build()
    .unwrap()
}

#[test]
fn a_mesh_without_cells_is_refused() {
    let err = Mesh::new(Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new()).unwrap_err();
    assert_eq!(err, CfdError::NoCells { faces: 0 });
    assert!(err.to_string().contains("no cells"), "{err}");
}

#[test]
fn a_boundary_face_of_zero_area_is_named() {
    let good = one_cell();
    let mut faces = good.faces().to_vec();
    let last = faces.len() - 1;
    // All points of the last boundary face on one line: no area, no normal.
    let mut points = good.points().to_vec();
    let (a, b) = (points[faces[last][0]], points[faces[last][1]]);
    for k in 2..faces[last].len() {
        points.push(a + (b - a) * (1.0 + k as Real));
        faces[last][k] = points.len() - 1;
    }
    let err = Mesh::new(
        points,
        faces,
        good.owner().to_vec(),
        good.neighbour().to_vec(),
        good.patches().to_vec(),
    )
    .unwrap_err();
    assert!(
        matches!(&err, CfdError::InvalidFace { face, reason } if *face == last && reason.contains("zero area")),
        "{err}"
    );
}

#[test]
fn a_non_finite_point_is_named() {
    let good = one_cell();
    let mut points = good.points().to_vec();
    points[3].y = Real::NAN;
    let err = Mesh::new(
        points,
        good.faces().to_vec(),
        good.owner().to_vec(),
        good.neighbour().to_vec(),
        good.patches().to_vec(),
    )
    .unwrap_err();
    assert!(
        matches!(err, CfdError::NonFinitePoint { point: 3, y, .. } if y.is_nan()),
        "{err}"
    );
}

#[test]
fn a_box_with_a_nan_origin_names_the_origin() {
    let err = BoxMesh {
        origin: Vec3::new(0.0, Real::NAN, 0.0),
        ..BoxMesh::default()
    }
    .build()
    .unwrap_err();
    assert!(
        matches!(&err, CfdError::Core(CoreError::InvalidParameter { name, .. }) if name == "origin[1]"),
        "{err}"
    );
    assert!(err.to_string().contains("NaN"), "{err}");
}

#[test]
fn linear_solver_controls_are_checked() {
    let bad = [
        (
            "tolerance",
            LinearSolverParams {
                tolerance: Real::NAN,
                ..LinearSolverParams::default()
            },
        ),
        (
            "tolerance",
            LinearSolverParams {
                tolerance: -1e-6,
                ..LinearSolverParams::default()
            },
        ),
        (
            "rel_tol",
            LinearSolverParams {
                rel_tol: Real::NAN,
                ..LinearSolverParams::default()
            },
        ),
        (
            "max_iterations",
            LinearSolverParams {
                max_iterations: 0,
                ..LinearSolverParams::default()
            },
        ),
    ];
    // A 2 × 2 system, so the check is seen where the solve would use the controls.
    let system = LduSystem {
        diag: &[2.0, 2.0],
        upper: &[-1.0],
        lower: &[-1.0],
        owner: &[0],
        neighbour: &[1],
        interfaces: &[],
    };
    for (name, params) in bad {
        let err = params.validate().unwrap_err();
        assert!(
            matches!(&err, CfdError::Core(CoreError::InvalidParameter { name: n, .. }) if n == name),
            "{err}"
        );
        let mut x = [0.0; 2];
        let err = solve(
            &system,
            &mut x,
            &[1.0, 1.0],
            &params,
            &mut SolverWorkspace::default(),
            "T",
        )
        .unwrap_err();
        assert!(err.to_string().contains(name), "{err}");
    }
    LinearSolverParams::default().validate().unwrap();
}

#[test]
fn a_negative_face_count_in_a_polymesh_boundary_is_named() {
    let dir = std::env::temp_dir().join(format!("xdem-cfd-nfaces-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    write_polymesh(&one_cell(), &dir).unwrap();
    let boundary = dir.join("boundary");
    let text = std::fs::read_to_string(&boundary).unwrap();
    let at = text.find("nFaces").unwrap();
    let end = at + text[at..].find(';').unwrap();
    let edited = format!("{}nFaces -1{}", &text[..at], &text[end..]);
    std::fs::write(&boundary, edited).unwrap();
    let err = read_polymesh(&dir).unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, CfdError::MeshFile { .. }), "{err:?}");
    assert!(text.contains("`nFaces`") && text.contains("-1"), "{text}");
    assert!(!text.contains("startFace"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}
