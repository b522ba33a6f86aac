//! A pressure-like solve: `laplacian(1, p) = s` on a 40³ box (64,000 cells), assembled on the
//! face addressing and solved by CG with DIC to 1e-6 from rest, the work of one pressure
//! corrector of the 3-D cavity (`bench/README.md` §2): `cargo bench -p xdem-cfd --bench
//! pressure_solve`. `cfd_cavity3d_bench` is the figure compared with OpenFOAM; this one follows
//! the assembly and the Krylov solver between commits.

// criterion_group! defines an undocumented public `benches` function.
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use xdem_cfd::boundary::BoundaryCondition;
use xdem_cfd::field::VolScalarField;
use xdem_cfd::fvm;
use xdem_cfd::linear::{LinearSolverParams, Preconditioner, SolverKind, SolverWorkspace};
use xdem_cfd::mesh::block::BoxMesh;
use xdem_core::Vec3;

fn pressure_solve(c: &mut Criterion) {
    let n = 40;
    let mesh = BoxMesh {
        lengths: Vec3::new(0.1, 0.1, 0.1),
        cells: [n, n, n],
        ..BoxMesh::default()
    }
    .build()
    .expect("a valid box");
    let conditions = vec![
        ("xmin", BoundaryCondition::FixedValue(0.0)),
        ("xmax", BoundaryCondition::ZeroGradient),
        ("ymin", BoundaryCondition::ZeroGradient),
        ("ymax", BoundaryCondition::ZeroGradient),
        ("zmin", BoundaryCondition::ZeroGradient),
        ("zmax", BoundaryCondition::ZeroGradient),
    ];
    let mut p = VolScalarField::new("p", &mesh, 0.0, conditions).expect("a valid field");
    let gamma = vec![1.0; mesh.n_faces()];
    let source: Vec<f64> = mesh
        .cell_centres()
        .iter()
        .map(|x| (40.0 * x.x).sin() * (30.0 * x.y).cos() + x.z)
        .collect();
    let params = LinearSolverParams {
        kind: SolverKind::Cg(Preconditioner::Incomplete),
        tolerance: 1e-6,
        rel_tol: 0.0,
        max_iterations: 2000,
        ..LinearSolverParams::default()
    };
    let mut workspaces = vec![SolverWorkspace::default()];
    c.bench_function("pressure_laplacian_cg_dic_40cubed", |b| {
        b.iter(|| {
            p.values.iter_mut().for_each(|v| *v = 0.0);
            let equation = fvm::laplacian(&mesh, &gamma, &p, false).equals_field(&mesh, &source);
            black_box(
                equation
                    .solve(&mesh, &mut p, &params, &mut workspaces, None)
                    .expect("the solve converges"),
            )
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = pressure_solve
}
criterion_main!(benches);
