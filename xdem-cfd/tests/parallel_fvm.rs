//! The finite-volume operators across processor patches (issue #20): on 1–4 ranks
//! (`LocalRanks`), decomposed `simple`, `hierarchical` and `bisection` on a graded block
//! mesh, a periodic box and the non-orthogonal cylinder sector with rotational cyclics, the
//! explicit operators give on every own cell what the serial mesh gives — to the bit on cells
//! without a processor face (the same face sums in the same order), to 1e-14 of the largest
//! face term on the others (their processor faces are summed last) — and the implicit
//! operators solved with `solve_decomposed` agree with the serial solution within the bound
//! the solver tolerance gives; one rank gives the serial bits, two runs the same bits.

use xdem_cfd::CfdError;
use xdem_cfd::boundary::BoundaryCondition;
use xdem_cfd::field::VolField;
use xdem_cfd::fvc::{self, GradScheme};
use xdem_cfd::fvm::{self, ConvectionScheme, DdtScheme, DivScheme};
use xdem_cfd::linear::{LinearSolverParams, Preconditioner, SolverKind, SolverWorkspace};
use xdem_cfd::matrix::FvMatrix;
use xdem_cfd::mesh::{BoxMesh, CyclicTransform, CylinderSector, Mesh, PatchKind};
use xdem_cfd::parallel::assembly::{self, DecomposedMatrix};
use xdem_cfd::parallel::fields::{local_field, refresh};
use xdem_cfd::parallel::{CellDecomposition, HaloExchange, LocalMesh};
use xdem_core::comm::{Communicator, LocalRanks};
use xdem_core::{Real, Vec3};

fn block() -> Mesh {
    BoxMesh {
        lengths: Vec3::new(1.0, 0.7, 0.4),
        grading: [1.7, 0.6, 1.3],
        cells: [7, 5, 3],
        ..BoxMesh::default()
    }
    .build()
    .unwrap()
}

fn periodic_box() -> Mesh {
    let cyclic = |partner: &str, dx: f64| PatchKind::Cyclic {
        neighbour_patch: partner.into(),
        transform: CyclicTransform::Translation(Vec3::new(dx, 0.0, 0.0)),
    };
    let mut b = BoxMesh {
        cells: [6, 4, 2],
        grading: [1.0, 1.4, 1.0],
        ..BoxMesh::default()
    };
    b.sides[0] = ("left".into(), cyclic("right", -1.0));
    b.sides[1] = ("right".into(), cyclic("left", 1.0));
    b.build().unwrap()
}

fn cylinder() -> Mesh {
    CylinderSector::paper_geometry_1().build().unwrap()
}

fn decompositions(mesh: &Mesh) -> Vec<(String, CellDecomposition)> {
    vec![
        (
            "simple 1".into(),
            CellDecomposition::simple(mesh, [1, 1, 1]).unwrap(),
        ),
        (
            "simple x 2".into(),
            CellDecomposition::simple(mesh, [2, 1, 1]).unwrap(),
        ),
        (
            "simple y 2".into(),
            CellDecomposition::simple(mesh, [1, 2, 1]).unwrap(),
        ),
        (
            "hierarchical 3 zyx".into(),
            CellDecomposition::hierarchical(mesh, [3, 1, 1], "zyx").unwrap(),
        ),
        (
            "simple xy 4".into(),
            CellDecomposition::simple(mesh, [2, 2, 1]).unwrap(),
        ),
        (
            "bisection 3".into(),
            CellDecomposition::bisection(mesh, 3).unwrap(),
        ),
        (
            "bisection 4".into(),
            CellDecomposition::bisection(mesh, 4).unwrap(),
        ),
    ]
}

/// Mixed conditions: the first plain patch a fixed value, the second a fixed gradient, the
/// others zero gradient (cyclic, empty and symmetry patches keep their own).
fn conditions(mesh: &Mesh) -> Vec<(String, BoundaryCondition<Real>)> {
    let mut out = Vec::new();
    for patch in mesh.patches() {
        if matches!(
            patch.kind,
            PatchKind::Cyclic { .. } | PatchKind::Empty | PatchKind::Symmetry
        ) {
            continue;
        }
        let c = match out.len() {
            0 => BoundaryCondition::FixedValue(1.0),
            1 => BoundaryCondition::FixedGradient(-0.5),
            _ => BoundaryCondition::ZeroGradient,
        };
        out.push((patch.name.clone(), c));
    }
    out
}

fn vector_conditions(mesh: &Mesh) -> Vec<(String, BoundaryCondition<Vec3>)> {
    let mut out = Vec::new();
    for patch in mesh.patches() {
        if matches!(
            patch.kind,
            PatchKind::Cyclic { .. } | PatchKind::Empty | PatchKind::Symmetry
        ) {
            continue;
        }
        let c = match out.len() {
            0 => BoundaryCondition::FixedValue(Vec3::new(0.4, -0.1, 0.2)),
            _ => BoundaryCondition::ZeroGradient,
        };
        out.push((patch.name.clone(), c));
    }
    out
}

fn refs<T: Clone>(c: &[(String, BoundaryCondition<T>)]) -> Vec<(&str, BoundaryCondition<T>)> {
    c.iter().map(|(n, b)| (n.as_str(), b.clone())).collect()
}

/// A rough scalar (the index jitter makes the limiter act).
fn scalar(x: &Vec3, cell: usize) -> Real {
    (3.0 * x.x).sin() + x.x * x.y - 0.5 * x.z * x.z + 0.05 * ((cell * 7) % 5) as Real
}

fn vector(x: &Vec3, cell: usize) -> Vec3 {
    Vec3::new(
        x.y + 0.3 * x.z,
        (2.0 * x.x).cos(),
        x.x * x.z + 0.01 * (cell % 3) as Real,
    )
}

/// Per own cell, in global numbering, and per local face with its global face and flip.
struct Explicit {
    cells: Vec<usize>,
    adjacent: Vec<bool>,
    /// Cells next to a processorCyclic face.
    through: Vec<bool>,
    faces: Vec<(usize, bool)>,
    interpolate: Vec<Real>,
    sn_grad: Vec<Real>,
    grad: Vec<Vec3>,
    limited: Vec<Vec3>,
    div: Vec<Real>,
    flux: Vec<Real>,
    vector_grad: Vec<xdem_core::Mat3>,
}

fn explicit(mesh: &Mesh, field: &VolField<Real>, velocity: &VolField<Vec3>) -> Explicit {
    let flux = fvc::flux(mesh, velocity);
    Explicit {
        cells: Vec::new(),
        adjacent: Vec::new(),
        through: Vec::new(),
        faces: Vec::new(),
        interpolate: fvc::interpolate(mesh, field),
        sn_grad: fvc::sn_grad(mesh, field),
        grad: fvc::grad(mesh, field, GradScheme::GaussLinear),
        limited: fvc::grad(mesh, field, GradScheme::CellLimited),
        div: fvc::div(mesh, &flux, field),
        vector_grad: fvc::gauss_grad(mesh, velocity),
        flux,
    }
}

fn serial_fields(mesh: &Mesh) -> (VolField<Real>, VolField<Vec3>) {
    let mut t = VolField::new("T", mesh, 0.0, refs(&conditions(mesh))).unwrap();
    let mut u = VolField::new("U", mesh, Vec3::zeros(), refs(&vector_conditions(mesh))).unwrap();
    for (c, x) in mesh.cell_centres().iter().enumerate() {
        t.values[c] = scalar(x, c);
        u.values[c] = vector(x, c);
    }
    t.correct_boundary(mesh, None);
    u.correct_boundary(mesh, None);
    (t, u)
}

fn local_fields<C: Communicator + ?Sized>(
    global: &Mesh,
    local: &LocalMesh,
    halo: &HaloExchange<'_, C>,
) -> (VolField<Real>, VolField<Vec3>) {
    let mut t = local_field(local, "T", 0.0, refs(&conditions(global))).unwrap();
    let mut u = local_field(local, "U", Vec3::zeros(), refs(&vector_conditions(global))).unwrap();
    for (l, &g) in local.cell_to_global().iter().enumerate() {
        let x = &global.cell_centres()[g];
        t.values[l] = scalar(x, g);
        u.values[l] = vector(x, g);
    }
    refresh(local, halo, &mut t, None).unwrap();
    refresh(local, halo, &mut u, None).unwrap();
    (t, u)
}

fn decomposed_explicit(global: &Mesh, d: &CellDecomposition) -> Vec<Explicit> {
    LocalRanks::run(d.ranks(), |comm| {
        let local = LocalMesh::new(global, d, comm.rank()).unwrap();
        let halo = HaloExchange::new(&local, comm).unwrap();
        let (t, u) = local_fields(global, &local, &halo);
        let mesh = local.mesh();
        let mut e = explicit(mesh, &t, &u);
        e.cells = local.cell_to_global().to_vec();
        e.adjacent = vec![false; mesh.n_cells()];
        e.through = vec![false; mesh.n_cells()];
        for pp in local.processor_patches() {
            for f in pp.faces() {
                e.adjacent[mesh.owner()[f]] = true;
                e.through[mesh.owner()[f]] |= pp.through.is_some();
            }
        }
        e.faces = local
            .face_to_global()
            .iter()
            .copied()
            .zip(local.face_flipped().iter().copied())
            .collect();
        e
    })
    .unwrap()
}

/// `a` equals `b` to the bit, or within `tol` where `exact` is false; returns whether bitwise.
fn same(a: Real, b: Real, exact: bool, tol: Real, what: &str) -> bool {
    if exact {
        assert_eq!(a.to_bits(), b.to_bits(), "{what}: {a} vs serial {b}");
    } else {
        assert!(
            (a - b).abs() <= tol,
            "{what}: {a} vs serial {b} (tolerance {tol})"
        );
    }
    a.to_bits() == b.to_bits()
}

fn max_abs(v: impl Iterator<Item = Real>) -> Real {
    v.fold(0.0, |m, x| m.max(x.abs()))
}

/// Compares every rank's operators with the serial ones. The cell-limited gradient is not
/// compared next to a processorCyclic face: the serial cyclic bounds by the face value, the
/// processor face by the neighbour cell, as OpenFOAM's coupled patches do.
/// Returns how many cells were compared to the bit.
fn compare_explicit(global: &Mesh, d: &CellDecomposition, what: &str) -> usize {
    let (t, u) = serial_fields(global);
    let s = explicit(global, &t, &u);
    // 1e-14 of the largest face term of each sum.
    let area_over_volume = max_abs(global.face_area_magnitudes().iter().copied())
        / global
            .cell_volumes()
            .iter()
            .fold(Real::INFINITY, |m, &v| m.min(v));
    let t_scale = max_abs(t.values.iter().copied());
    let u_scale = max_abs(u.values.iter().map(|v| v.amax()));
    let flux_scale = max_abs(s.flux.iter().copied());
    let tol_grad = 1e-14 * t_scale * area_over_volume;
    let tol_div = 1e-14 * t_scale * flux_scale
        / global
            .cell_volumes()
            .iter()
            .fold(Real::INFINITY, |m, &v| m.min(v));
    let mut exact_cells = 0;
    let mut limited_cells = 0;
    for e in decomposed_explicit(global, d) {
        limited_cells += e.through.iter().filter(|t| !**t).count();
        for (l, &g) in e.cells.iter().enumerate() {
            let exact = !e.adjacent[l];
            let w = |q: &str| format!("{what}: {q} of cell {g}");
            for k in 0..3 {
                same(e.grad[l][k], s.grad[g][k], exact, tol_grad, &w("grad"));
                if !e.through[l] {
                    same(
                        e.limited[l][k],
                        s.limited[g][k],
                        exact,
                        tol_grad,
                        &w("limited grad"),
                    );
                }
                for j in 0..3 {
                    let tol = 1e-14 * u_scale * area_over_volume;
                    same(
                        e.vector_grad[l][(k, j)],
                        s.vector_grad[g][(k, j)],
                        exact,
                        tol,
                        &w("grad U"),
                    );
                }
            }
            same(e.div[l], s.div[g], exact, tol_div, &w("div"));
            exact_cells += usize::from(exact);
        }
        for (f, &(g, flipped)) in e.faces.iter().enumerate() {
            let sign = if flipped { -1.0 } else { 1.0 };
            let w = |q: &str| format!("{what}: {q} of face {g}");
            // To the bit on every face, oriented quantities turned with the face.
            same(
                e.interpolate[f],
                s.interpolate[g],
                true,
                0.0,
                &w("interpolate"),
            );
            same(e.flux[f], sign * s.flux[g], true, 0.0, &w("flux"));
            same(e.sn_grad[f], sign * s.sn_grad[g], true, 0.0, &w("snGrad"));
        }
    }
    assert!(limited_cells > 0, "{what}: no limited gradient compared");
    exact_cells
}

#[test]
fn explicit_operators_on_every_own_cell_equal_the_serial_ones() {
    // The angular cuts of the cylinder (x, y, bisection) and the x cuts of the periodic box
    // make processorCyclic patches.
    for (name, mesh) in [
        ("block", block()),
        ("periodic box", periodic_box()),
        ("cylinder", cylinder()),
    ] {
        let mut exact = 0;
        for (what, d) in decompositions(&mesh) {
            exact += compare_explicit(&mesh, &d, &format!("{name}, {what}"));
        }
        // Every decomposition but the one-rank one has cells next to processor faces.
        assert!(
            exact > mesh.n_cells(),
            "{name}: {exact} cells compared to the bit"
        );
    }
}

fn solver(kind: SolverKind) -> LinearSolverParams {
    LinearSolverParams {
        kind,
        preconditioner: Preconditioner::Incomplete,
        tolerance: 1e-12,
        rel_tol: 0.0,
        max_iterations: 2000,
        ..LinearSolverParams::default()
    }
}

/// Γ per face and a source per cell, functions of position.
fn gamma(mesh: &Mesh) -> Vec<Real> {
    mesh.face_centres()
        .iter()
        .map(|x| 1.0 + 0.5 * x.x + 0.2 * x.y)
        .collect()
}

fn source(x: &Vec3) -> Real {
    2.0 + (4.0 * x.y).sin()
}

/// Steady diffusion `∇·(Γ∇T) + s = 0` with mixed boundaries, three non-orthogonal
/// correctors, serially.
fn diffusion_serial(mesh: &Mesh) -> Vec<Real> {
    let mut t = VolField::new("T", mesh, 0.0, refs(&conditions(mesh))).unwrap();
    let g = gamma(mesh);
    let s: Vec<Real> = mesh.cell_centres().iter().map(source).collect();
    let mut ws = vec![SolverWorkspace::default()];
    for _ in 0..3 {
        let m = -(fvm::laplacian(mesh, &g, &t, true) + fvm::su(mesh, &s, &t));
        m.solve(
            mesh,
            &mut t,
            &solver(SolverKind::Cg(Preconditioner::Incomplete)),
            &mut ws,
            None,
        )
        .unwrap();
    }
    t.values
}

/// The same on the ranks of `d`; the solution in global numbering.
fn diffusion_decomposed(global: &Mesh, d: &CellDecomposition) -> Vec<Real> {
    let parts = LocalRanks::run(d.ranks(), |comm| {
        let local = LocalMesh::new(global, d, comm.rank()).unwrap();
        let halo = HaloExchange::new(&local, comm).unwrap();
        let mesh = local.mesh();
        let mut t = local_field(&local, "T", 0.0, refs(&conditions(global))).unwrap();
        let g = gamma(mesh);
        let s: Vec<Real> = mesh.cell_centres().iter().map(source).collect();
        let mut ws = SolverWorkspace::default();
        for _ in 0..3 {
            let m = -(assembly::laplacian(&local, &halo, &g, &t, true).unwrap()
                + fvm::su(mesh, &s, &t));
            let params = solver(SolverKind::Cg(Preconditioner::Incomplete));
            assembly::solve(&m, &local, &halo, &mut t, &params, &mut ws, None).unwrap();
        }
        (local.cell_to_global().to_vec(), t.values)
    })
    .unwrap();
    gather(global.n_cells(), parts)
}

fn gather(n: usize, parts: Vec<(Vec<usize>, Vec<Real>)>) -> Vec<Real> {
    let mut out = vec![Real::NAN; n];
    for (cells, values) in parts {
        for (g, v) in cells.into_iter().zip(values) {
            out[g] = v;
        }
    }
    out
}

/// The bound on a decomposed solution: both solves stop at a normalised residual below
/// τ = 1e-12 (the global one on N ranks); the difference of two such solutions is below
/// cond(A)·2τ relative, and the condition numbers of these small diffusion-dominated
/// matrices stay below 1e4, so 2e-8 of the solution's magnitude bounds it.
fn assert_agrees(parallel: &[Real], serial: &[Real], what: &str) {
    let scale = max_abs(serial.iter().copied());
    let worst = max_abs(parallel.iter().zip(serial).map(|(a, b)| a - b));
    assert!(
        worst <= 2e-8 * scale,
        "{what}: {worst} (solution up to {scale})"
    );
}

fn bits(v: &[Real]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn steady_diffusion_with_mixed_boundaries_solved_on_n_ranks_agrees_with_serial() {
    for mesh in [block(), periodic_box(), cylinder()] {
        let serial = diffusion_serial(&mesh);
        for (what, d) in decompositions(&mesh) {
            let parallel = diffusion_decomposed(&mesh, &d);
            if d.ranks() == 1 {
                assert_eq!(
                    bits(&parallel),
                    bits(&serial),
                    "{what}: one rank = serial bits"
                );
            } else {
                assert_agrees(&parallel, &serial, &what);
            }
        }
    }
}

/// The flux of a uniform velocity (m³/s per face; out of the own cell on processor faces).
fn uniform_flux(mesh: &Mesh, u: &VolField<Vec3>) -> Vec<Real> {
    fvc::flux(mesh, u)
}

fn velocity_conditions(mesh: &Mesh) -> Vec<(String, BoundaryCondition<Vec3>)> {
    mesh.patches()
        .iter()
        .filter(|p| !matches!(p.kind, PatchKind::Cyclic { .. } | PatchKind::Empty))
        .map(|p| (p.name.clone(), BoundaryCondition::FixedValue(velocity())))
        .collect()
}

fn velocity() -> Vec3 {
    Vec3::new(1.0, 0.3, -0.1)
}

const STEPS: usize = 3;
const DT: Real = 0.05;

fn scheme(interpolation: ConvectionScheme) -> DivScheme {
    DivScheme {
        interpolation,
        bounded: false,
        gradient: GradScheme::GaussLinear,
    }
}

/// `ddt(T) + div(φ, T) − laplacian(D, T) = 0`, a few implicit Euler steps, serially.
fn transport_serial(mesh: &Mesh, interpolation: ConvectionScheme) -> Vec<Real> {
    let mut u = VolField::new("U", mesh, velocity(), refs(&velocity_conditions(mesh))).unwrap();
    u.correct_boundary(mesh, None);
    let phi = uniform_flux(mesh, &u);
    let mut t = VolField::new("T", mesh, 0.0, refs(&conditions(mesh))).unwrap();
    for (c, x) in mesh.cell_centres().iter().enumerate() {
        t.values[c] = scalar(x, c);
    }
    t.correct_boundary(mesh, Some(&phi));
    let diffusivity = vec![0.02; mesh.n_faces()];
    let ones = vec![1.0; mesh.n_cells()];
    let mut ws = vec![SolverWorkspace::default()];
    for _ in 0..STEPS {
        t.store_old_time();
        let m: FvMatrix<Real> = fvm::ddt(mesh, DdtScheme::Euler, &ones, &t, DT)
            + fvm::div(mesh, &phi, &t, scheme(interpolation))
            - fvm::laplacian(mesh, &diffusivity, &t, true);
        m.solve(
            mesh,
            &mut t,
            &solver(SolverKind::BiCgStab),
            &mut ws,
            Some(&phi),
        )
        .unwrap();
    }
    t.values
}

fn transport_decomposed(
    global: &Mesh,
    d: &CellDecomposition,
    interpolation: ConvectionScheme,
) -> Vec<Real> {
    let parts = LocalRanks::run(d.ranks(), |comm| {
        let local = LocalMesh::new(global, d, comm.rank()).unwrap();
        let halo = HaloExchange::new(&local, comm).unwrap();
        let mesh = local.mesh();
        let mut u =
            local_field(&local, "U", velocity(), refs(&velocity_conditions(global))).unwrap();
        refresh(&local, &halo, &mut u, None).unwrap();
        let phi = uniform_flux(mesh, &u);
        let mut t = local_field(&local, "T", 0.0, refs(&conditions(global))).unwrap();
        for (l, &g) in local.cell_to_global().iter().enumerate() {
            t.values[l] = scalar(&global.cell_centres()[g], g);
        }
        refresh(&local, &halo, &mut t, Some(&phi)).unwrap();
        let diffusivity = vec![0.02; mesh.n_faces()];
        let ones = vec![1.0; mesh.n_cells()];
        let mut ws = SolverWorkspace::default();
        for _ in 0..STEPS {
            t.store_old_time();
            let m = fvm::ddt(mesh, DdtScheme::Euler, &ones, &t, DT)
                + assembly::div(&local, &halo, &phi, &t, scheme(interpolation)).unwrap()
                - assembly::laplacian(&local, &halo, &diffusivity, &t, true).unwrap();
            let params = solver(SolverKind::BiCgStab);
            assembly::solve(&m, &local, &halo, &mut t, &params, &mut ws, Some(&phi)).unwrap();
        }
        (local.cell_to_global().to_vec(), t.values)
    })
    .unwrap();
    gather(global.n_cells(), parts)
}

#[test]
fn unsteady_convection_diffusion_on_n_ranks_agrees_with_serial() {
    let schemes = [
        ConvectionScheme::Upwind,
        ConvectionScheme::LinearUpwind,
        ConvectionScheme::LimitedLinear(1.0),
        ConvectionScheme::VanLeer,
    ];
    for mesh in [block(), cylinder()] {
        for interpolation in schemes {
            let serial = transport_serial(&mesh, interpolation);
            for (what, d) in decompositions(&mesh) {
                let what = format!("{interpolation:?}, {what}");
                let parallel = transport_decomposed(&mesh, &d, interpolation);
                if d.ranks() == 1 {
                    assert_eq!(bits(&parallel), bits(&serial), "{what}: one rank = serial");
                } else {
                    assert_agrees(&parallel, &serial, &what);
                }
            }
        }
    }
}

#[test]
fn two_runs_on_n_ranks_give_the_same_bits() {
    let mesh = cylinder();
    for ranks in [2, 3, 4] {
        let d = CellDecomposition::bisection(&mesh, ranks).unwrap();
        let scheme = ConvectionScheme::LimitedLinear(1.0);
        assert_eq!(
            bits(&transport_decomposed(&mesh, &d, scheme)),
            bits(&transport_decomposed(&mesh, &d, scheme)),
            "bisection {ranks}"
        );
        assert_eq!(
            bits(&diffusion_decomposed(&mesh, &d)),
            bits(&diffusion_decomposed(&mesh, &d)),
            "bisection {ranks}"
        );
    }
}

/// The processor interfaces of a decomposed Laplacian pair up: each coefficient equals its
/// partner's on the neighbouring rank (symmetric, as CG needs), and their count is the halo's.
#[test]
fn processor_interfaces_of_a_laplacian_pair_up_across_ranks() {
    let mesh = block();
    let d = CellDecomposition::bisection(&mesh, 3).unwrap();
    let parts = LocalRanks::run(3, |comm| {
        let local = LocalMesh::new(&mesh, &d, comm.rank()).unwrap();
        let halo = HaloExchange::new(&local, comm).unwrap();
        let t = local_field(&local, "T", 0.0, refs(&conditions(&mesh))).unwrap();
        let g = gamma(local.mesh());
        let m = assembly::laplacian(&local, &halo, &g, &t, false).unwrap();
        let a = DecomposedMatrix::new(&m, &local, &t).unwrap();
        assert_eq!(a.processor.len(), local.halo_len());
        a.processor
            .iter()
            .map(|&(row, slot, c)| {
                let own = local.cell_to_global()[row];
                (own, local.halo()[slot].global_cell, c)
            })
            .collect::<Vec<_>>()
    })
    .unwrap();
    let all: Vec<(usize, usize, Real)> = parts.into_iter().flatten().collect();
    assert!(!all.is_empty());
    for &(a, b, c) in &all {
        let partner = all.iter().find(|&&(x, y, _)| x == b && y == a);
        assert_eq!(partner.map(|p| p.2.to_bits()), Some(c.to_bits()), "{a}–{b}");
    }
}

#[test]
fn a_condition_on_a_processor_patch_is_refused_naming_it() {
    let mesh = block();
    let d = CellDecomposition::simple(&mesh, [2, 1, 1]).unwrap();
    let local = LocalMesh::new(&mesh, &d, 0).unwrap();
    let given = conditions(&mesh);
    let mut c = refs(&given);
    c.push(("procBoundary0to1", BoundaryCondition::ZeroGradient));
    let error = local_field(&local, "T", 0.0, c).unwrap_err();
    assert!(
        matches!(error, CfdError::IncompatibleBoundaryCondition { ref patch, .. } if patch == "procBoundary0to1"),
        "{error:?}"
    );
    assert!(error.to_string().contains("procBoundary0to1"), "{error}");
}

/// A field without its processor conditions (built on the mesh alone) fails the refresh on
/// every rank instead of leaving the others waiting: its rank names the patch, the others the
/// rank.
#[test]
fn refreshing_a_field_without_processor_conditions_fails_every_rank() {
    let mesh = block();
    let d = CellDecomposition::simple(&mesh, [2, 1, 1]).unwrap();
    let outcomes = LocalRanks::run(2, |comm| {
        let local = LocalMesh::new(&mesh, &d, comm.rank()).unwrap();
        let halo = HaloExchange::new(&local, comm).unwrap();
        let given = conditions(&mesh);
        let mut c = refs(&given);
        if comm.rank() == 1 {
            c.push(("procBoundary1to0", BoundaryCondition::ZeroGradient));
            let mut t = VolField::new("T", local.mesh(), 0.0, c).unwrap();
            refresh(&local, &halo, &mut t, None)
        } else {
            let mut t = local_field(&local, "T", 0.0, c).unwrap();
            refresh(&local, &halo, &mut t, None)
        }
    })
    .unwrap();
    let mine = outcomes[1].clone().unwrap_err();
    assert!(
        matches!(mine, CfdError::IncompatibleBoundaryCondition { ref patch, ref condition, .. }
            if patch == "procBoundary1to0" && condition == "zeroGradient"),
        "{mine:?}"
    );
    assert!(mine.to_string().contains("procBoundary1to0"), "{mine}");
    let other = outcomes[0].clone().unwrap_err();
    assert!(matches!(other, CfdError::Comm(_)), "{other:?}");
    assert!(other.to_string().contains("rank 1"), "{other}");
}

/// Per own cell (global numbering): full diagonal per component and source of a matrix, and
/// per processor face not across a cyclic: (global face, flipped, interface coefficient).
type Rows<T> = (Vec<usize>, Vec<[Real; 3]>, Vec<T>, Vec<(usize, bool, Real)>);

fn convection_diffusion<T>(
    mesh: &Mesh,
    flux: &[Real],
    field: &VolField<T>,
    interpolation: ConvectionScheme,
) -> FvMatrix<T>
where
    T: xdem_cfd::value::FieldValue,
{
    let gamma = gamma(mesh);
    fvm::div(mesh, flux, field, scheme(interpolation)) - fvm::laplacian(mesh, &gamma, field, true)
}

/// The matrices of `div(φ, ψ) − laplacian(Γ, ψ)` (corrected) for the scalar `T` and the
/// vector `U` equal the serial ones row by row: diagonal and source to 1e-14 of their largest
/// value (sums in another face order next to processor faces), the internal and processor
/// coefficients to the bit.
#[test]
fn decomposed_matrices_equal_the_serial_rows() {
    for mesh in [block(), cylinder()] {
        let (t, u) = serial_fields(&mesh);
        let phi = fvc::flux(&mesh, &u);
        for interpolation in [ConvectionScheme::LinearUpwind, ConvectionScheme::VanLeer] {
            let st = convection_diffusion(&mesh, &phi, &t, interpolation);
            let su = convection_diffusion(&mesh, &phi, &u, interpolation);
            for (what, d) in decompositions(&mesh) {
                let what = format!("{interpolation:?}, {what}");
                let parts = LocalRanks::run(d.ranks(), |comm| {
                    let local = LocalMesh::new(&mesh, &d, comm.rank()).unwrap();
                    let halo = HaloExchange::new(&local, comm).unwrap();
                    let (lt, lu) = local_fields(&mesh, &local, &halo);
                    let lm = local.mesh();
                    let phi = fvc::flux(lm, &lu);
                    let g = gamma(lm);
                    let mt = assembly::div(&local, &halo, &phi, &lt, scheme(interpolation))
                        .unwrap()
                        - assembly::laplacian(&local, &halo, &g, &lt, true).unwrap();
                    let mu = assembly::div(&local, &halo, &phi, &lu, scheme(interpolation))
                        .unwrap()
                        - assembly::laplacian(&local, &halo, &g, &lu, true).unwrap();
                    let rows = |m: &FvMatrix<Real>| {
                        let d0 = m.full_diag(lm, 0);
                        let mut coupled = Vec::new();
                        for pp in local
                            .processor_patches()
                            .iter()
                            .filter(|p| p.through.is_none())
                        {
                            for (i, f) in pp.faces().enumerate() {
                                coupled.push((
                                    local.face_to_global()[f],
                                    local.face_flipped()[f],
                                    m.interface_coeffs[pp.patch][i],
                                ));
                            }
                        }
                        (d0.iter().map(|&x| [x; 3]).collect::<Vec<_>>(), coupled)
                    };
                    let (dt, ct) = rows(&mt);
                    let du: Vec<[Real; 3]> = {
                        let d: Vec<Vec<Real>> = (0..3).map(|k| mu.full_diag(lm, k)).collect();
                        (0..lm.n_cells())
                            .map(|c| [d[0][c], d[1][c], d[2][c]])
                            .collect()
                    };
                    let cells = local.cell_to_global().to_vec();
                    let internal: Vec<(usize, Real, Real)> = (0..lm.n_internal_faces())
                        .map(|f| (local.face_to_global()[f], mt.upper[f], mt.lower[f]))
                        .collect();
                    // H and the face flux evaluated with the field (what PISO reads), and
                    // the under-relaxed diagonal and source.
                    let h = mt.h(lm, &lt);
                    let mut relaxed = mt.clone();
                    relaxed.relax(lm, &lt, 0.7);
                    let relaxed = (relaxed.full_diag(lm, 0), relaxed.source);
                    let face_flux: Vec<(usize, bool, Real)> = mt
                        .flux(lm, &lt)
                        .into_iter()
                        .enumerate()
                        .map(|(f, v)| (local.face_to_global()[f], local.face_flipped()[f], v))
                        .collect();
                    (
                        (cells.clone(), dt, mt.source.clone(), ct),
                        (cells, du, mu.source.clone(), Vec::new()),
                        (internal, h, face_flux, relaxed),
                    )
                })
                .unwrap();
                let mut serial_relaxed = st.clone();
                serial_relaxed.relax(&mesh, &t, 0.7);
                let relaxed_diag = serial_relaxed.full_diag(&mesh, 0);
                let scale_r = max_abs(serial_relaxed.source.iter().copied());
                let serial_h = st.h(&mesh, &t);
                let serial_flux = st.flux(&mesh, &t);
                let scale_h = max_abs(serial_h.iter().copied());
                let scale_flux = max_abs(serial_flux.iter().copied());
                let scale_t = max_abs(st.source.iter().copied());
                let scale_u = max_abs(su.source.iter().map(|v| v.amax()));
                let diag_t = st.full_diag(&mesh, 0);
                let diag_u: Vec<Vec<Real>> = (0..3).map(|k| su.full_diag(&mesh, k)).collect();
                let scale_d = max_abs(diag_t.iter().copied());
                for (rt, ru, (internal, h, face_flux, (rd, rs))) in parts {
                    let (cells, dt, srct, coupled): Rows<Real> = rt;
                    for (l, &g) in cells.iter().enumerate() {
                        let w = format!("{what}: relaxed row of cell {g}");
                        same(rd[l], relaxed_diag[g], false, 1e-14 * scale_d, &w);
                        same(rs[l], serial_relaxed.source[g], false, 1e-14 * scale_r, &w);
                    }
                    for (l, &g) in cells.iter().enumerate() {
                        let w = format!("{what}: H of cell {g}");
                        same(h[l], serial_h[g], false, 1e-14 * scale_h, &w);
                    }
                    for (g, flipped, v) in face_flux {
                        let sign = if flipped { -1.0 } else { 1.0 };
                        let w = format!("{what}: matrix flux of face {g}");
                        same(v, sign * serial_flux[g], false, 1e-14 * scale_flux, &w);
                    }
                    for (l, &g) in cells.iter().enumerate() {
                        let w = format!("{what}: T row of cell {g}");
                        same(dt[l][0], diag_t[g], false, 1e-14 * scale_d, &w);
                        same(srct[l], st.source[g], false, 1e-14 * scale_t, &w);
                    }
                    for (g, flipped, a) in coupled {
                        let serial = if flipped { st.lower[g] } else { st.upper[g] };
                        same(
                            a,
                            serial,
                            true,
                            0.0,
                            &format!("{what}: T coupling of face {g}"),
                        );
                    }
                    for (g, upper, lower) in internal {
                        same(upper, st.upper[g], true, 0.0, &format!("{what}: upper {g}"));
                        same(lower, st.lower[g], true, 0.0, &format!("{what}: lower {g}"));
                    }
                    let (cells, du, srcu, _): Rows<Vec3> = ru;
                    for (l, &g) in cells.iter().enumerate() {
                        let w = format!("{what}: U row of cell {g}");
                        for k in 0..3 {
                            same(du[l][k], diag_u[k][g], false, 1e-14 * scale_d, &w);
                            same(srcu[l][k], su.source[g][k], false, 1e-14 * scale_u, &w);
                        }
                    }
                }
            }
        }
    }
}

/// `ddt(U) + div(φ, U) − laplacian(ν, U) = 0` for a vector, a few implicit steps, serially
/// and on the ranks of `d` (`None`), in global numbering.
fn vector_transport(global: &Mesh, d: Option<&CellDecomposition>) -> Vec<Vec3> {
    let div_scheme = scheme(ConvectionScheme::LinearUpwind);
    let params = solver(SolverKind::BiCgStab);
    let Some(d) = d else {
        let mesh = global;
        let mut w = VolField::new("W", mesh, velocity(), refs(&velocity_conditions(mesh))).unwrap();
        w.correct_boundary(mesh, None);
        let phi = fvc::flux(mesh, &w);
        let (_, mut u) = serial_fields(mesh);
        let nu = gamma(mesh);
        let ones = vec![1.0; mesh.n_cells()];
        let mut ws: Vec<SolverWorkspace> = (0..3).map(|_| SolverWorkspace::default()).collect();
        for _ in 0..STEPS {
            u.store_old_time();
            let m = fvm::ddt(mesh, DdtScheme::Euler, &ones, &u, DT)
                + fvm::div(mesh, &phi, &u, div_scheme)
                - fvm::laplacian(mesh, &nu, &u, true);
            m.solve(mesh, &mut u, &params, &mut ws, Some(&phi)).unwrap();
        }
        return u.values;
    };
    let parts = LocalRanks::run(d.ranks(), |comm| {
        let local = LocalMesh::new(global, d, comm.rank()).unwrap();
        let halo = HaloExchange::new(&local, comm).unwrap();
        let mesh = local.mesh();
        let mut w =
            local_field(&local, "W", velocity(), refs(&velocity_conditions(global))).unwrap();
        refresh(&local, &halo, &mut w, None).unwrap();
        let phi = fvc::flux(mesh, &w);
        let (_, mut u) = local_fields(global, &local, &halo);
        let nu = gamma(mesh);
        let ones = vec![1.0; mesh.n_cells()];
        let mut ws: Vec<SolverWorkspace> = (0..3).map(|_| SolverWorkspace::default()).collect();
        for _ in 0..STEPS {
            u.store_old_time();
            let m = fvm::ddt(mesh, DdtScheme::Euler, &ones, &u, DT)
                + assembly::div(&local, &halo, &phi, &u, div_scheme).unwrap()
                - assembly::laplacian(&local, &halo, &nu, &u, true).unwrap();
            assembly::solve_vector(&m, &local, &halo, &mut u, &params, &mut ws, Some(&phi))
                .unwrap();
        }
        (local.cell_to_global().to_vec(), u.values)
    })
    .unwrap();
    let mut out = vec![Vec3::repeat(Real::NAN); global.n_cells()];
    for (cells, values) in parts {
        for (g, v) in cells.into_iter().zip(values) {
            out[g] = v;
        }
    }
    out
}

/// Rotational processorCyclic patches (the cylinder cut across its angle) turn the halo's
/// vectors; the decomposed vector solve agrees with the serial one within the bound of
/// [`assert_agrees`], and gives its bits on one rank.
#[test]
fn vector_convection_diffusion_on_n_ranks_agrees_with_serial() {
    for mesh in [block(), cylinder()] {
        let serial = vector_transport(&mesh, None);
        for (what, d) in decompositions(&mesh) {
            let parallel = vector_transport(&mesh, Some(&d));
            for k in 0..3 {
                let p: Vec<Real> = parallel.iter().map(|v| v[k]).collect();
                let s: Vec<Real> = serial.iter().map(|v| v[k]).collect();
                if d.ranks() == 1 {
                    assert_eq!(bits(&p), bits(&s), "{what}: one rank = serial bits");
                } else {
                    assert_agrees(&p, &s, &format!("{what}, component {k}"));
                }
            }
        }
    }
}

/// A Γ of the wrong length on one rank fails the decomposed Laplacian on every rank (before
/// the halo gradients are exchanged): that rank names the length, the others the rank.
#[test]
fn a_bad_gamma_on_one_rank_fails_every_rank() {
    let mesh = cylinder();
    let d = CellDecomposition::bisection(&mesh, 3).unwrap();
    let outcomes = LocalRanks::run(3, |comm| {
        let local = LocalMesh::new(&mesh, &d, comm.rank()).unwrap();
        let halo = HaloExchange::new(&local, comm).unwrap();
        let t = local_field(&local, "T", 0.0, refs(&conditions(&mesh))).unwrap();
        let mut g = gamma(local.mesh());
        if comm.rank() == 2 {
            g.pop();
        }
        assembly::laplacian(&local, &halo, &g, &t, true).map(|_| ())
    })
    .unwrap();
    let mine = outcomes[2].clone().unwrap_err();
    assert!(
        matches!(
            mine,
            CfdError::Core(xdem_core::CoreError::LengthMismatch { .. })
        ),
        "{mine:?}"
    );
    assert!(
        mine.to_string().contains("Γ per local face of `T`"),
        "{mine}"
    );
    for other in &outcomes[..2] {
        let error = other.clone().unwrap_err();
        assert!(matches!(error, CfdError::Comm(_)), "{error:?}");
        assert!(error.to_string().contains("rank 2"), "{error}");
    }
}
