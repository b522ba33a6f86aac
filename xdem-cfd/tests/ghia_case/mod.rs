//! The Re = 100 lid-driven cavity of the porous reacting solver against Ghia et al. (1982),
//! shared by `parallel_ghia.rs` (serial and `LocalRanks`) and `xdem-mpi/tests/mpi_cfd.rs`
//! (under mpirun). The figures behind the constants are in `parallel_ghia.rs`'s docs.
#![allow(dead_code)] // each test file uses some of it

use xdem_cfd::CfdResult;
use xdem_cfd::boundary::BoundaryCondition;
use xdem_cfd::field::VolField;
use xdem_cfd::fluid::{Exchange, FluidSolver};
use xdem_cfd::fvc::GradScheme;
use xdem_cfd::fvm::{ConvectionScheme, DivScheme};
use xdem_cfd::linear::{LinearSolverParams, Preconditioner, SolverKind};
use xdem_cfd::mesh::Mesh;
use xdem_cfd::mesh::block::BoxMesh;
use xdem_cfd::reacting::{
    ConstantGas, ErgunResistance, GasBoundary, GasDomain, InitialGas, PorousReactingParams,
    PorousReactingSolver,
};
use xdem_cfd::sample::{GhiaComparison, ghia_compare};
use xdem_core::{GasMixture, Real, Species, Vec3};

/// Cells per side.
pub const N: usize = 32;
pub const PRESSURE: Real = 1.0e5;
pub const TEMPERATURE: Real = 300.0;
pub const MOLAR_MASS: Real = 28.9e-3;
pub const HEAT_CAPACITY: Real = 1007.0;
/// Kinematic viscosity (m²/s): Re = 100 for the 1 m/s lid on the 1 m cavity.
pub const NU: Real = 0.01;
/// Lid speed (m/s).
pub const LID: Real = 1.0;
/// Time step (s): lid Courant number 2.
pub const DT: Real = 2.0 / N as Real;
/// Steady when max |ΔU|/Δt over the cells is below this (s⁻¹).
pub const STEADY: Real = 1e-4;
/// Steps after which the run counts as not steady.
pub const MAX_STEPS: u64 = 2000;
/// Bound on max(|Δu|, |Δv|) against the table at 32² (lid-speed units).
pub const GHIA_BOUND: Real = 0.012;
/// Bound on decomposed against serial (m/s per cell, lid-speed units on the profiles).
pub const SERIAL_BOUND: Real = 1e-9;
/// The Re = 100 table of [`xdem_cfd::sample::ghia`].
pub const RE100: usize = 0;
/// The Re = 400 table.
pub const RE400: usize = 1;

/// The unit cavity, one cell (0.1 m) thick, `empty` front and back.
pub fn mesh() -> CfdResult<Mesh> {
    BoxMesh::cavity(N, 1.0, 0.1).build()
}

/// Transient PIMPLE: 1 outer, 2 correctors, linear-upwind convection, tight solves; air with
/// constant properties, μ = ρ ν.
pub fn params() -> PorousReactingParams {
    let scheme = DivScheme {
        interpolation: ConvectionScheme::LinearUpwind,
        bounded: false,
        gradient: GradScheme::GaussLinear,
    };
    let p_solver = LinearSolverParams {
        kind: SolverKind::Cg(Preconditioner::Incomplete),
        tolerance: 1e-10,
        rel_tol: 0.0,
        ..LinearSolverParams::default()
    };
    let transport = LinearSolverParams {
        kind: SolverKind::BiCgStab,
        preconditioner: Preconditioner::Incomplete,
        tolerance: 1e-12,
        rel_tol: 0.0,
        ..LinearSolverParams::default()
    };
    let density = PRESSURE * MOLAR_MASS / (xdem_core::constants::GAS_CONSTANT * TEMPERATURE);
    PorousReactingParams {
        momentum_convection: scheme,
        scalar_convection: scheme,
        n_outer_correctors: 1,
        n_correctors: 2,
        u_solver: transport,
        p_solver,
        p_final_solver: p_solver,
        scalar_solver: transport,
        porous_resistance: false,
        non_orthogonal_correction: false,
        species_diffusion: false,
        constant_properties: Some(ConstantGas {
            molar_mass: MOLAR_MASS,
            heat_capacity: HEAT_CAPACITY,
            viscosity: density * NU,
            prandtl: 0.7,
        }),
        ..PorousReactingParams::default()
    }
}

pub fn initial() -> InitialGas {
    InitialGas {
        pressure: PRESSURE,
        temperature: TEMPERATURE,
        velocity: Vec3::zeros(),
        mass_fractions: vec![1.0],
    }
}

/// The lid moving at `lid` (m/s) along x; adiabatic walls.
pub fn boundaries(lid: Real) -> Vec<(&'static str, GasBoundary)> {
    vec![
        (
            "movingWall",
            GasBoundary::MovingWall {
                velocity: Vec3::new(lid, 0.0, 0.0),
                temperature: None,
            },
        ),
        ("fixedWalls", GasBoundary::Wall { temperature: None }),
    ]
}

pub fn mixture() -> CfdResult<GasMixture> {
    Ok(GasMixture::new(&[Species::N2])?)
}

/// Marches until max |ΔU|/Δt over the domain (`global_max` of this rank's) is below
/// [`STEADY`]; the steps taken, or `Err` if not steady after [`MAX_STEPS`].
pub fn march<D: GasDomain>(
    solver: &mut PorousReactingSolver<ErgunResistance, D>,
    global_max: &dyn Fn(Real) -> CfdResult<Real>,
) -> CfdResult<Result<u64, String>> {
    let mut previous = solver.state().velocity.to_vec();
    loop {
        solver.advance(DT, &Exchange::default())?;
        let velocity = solver.state().velocity;
        let change = previous
            .iter()
            .zip(velocity)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, Real::max);
        previous.copy_from_slice(velocity);
        let steps = solver.steps();
        let rate = global_max(change)? / DT;
        if rate < STEADY {
            return Ok(Ok(steps));
        }
        if steps >= MAX_STEPS {
            return Ok(Err(format!("not steady after {steps} steps: {rate:e} /s")));
        }
    }
}

/// `velocity` per global cell, in units of the lid speed `lid`, against Ghia's `table`.
pub fn compare(
    global: &Mesh,
    velocity: &[Vec3],
    lid: Real,
    table: usize,
) -> CfdResult<GhiaComparison> {
    let mut field = VolField::new(
        "U",
        global,
        Vec3::zeros(),
        vec![
            (
                "movingWall",
                BoundaryCondition::MovingWall(Vec3::new(1.0, 0.0, 0.0)),
            ),
            ("fixedWalls", BoundaryCondition::NoSlip),
        ],
    )?;
    for (f, u) in field.values.iter_mut().zip(velocity) {
        *f = u / lid;
    }
    field.correct_boundary(global, None);
    Ok(ghia_compare(global, &field, table, 0.05))
}

/// max(|Δu|, |Δv|) against the table; infinite if a sampled value is not finite (the
/// comparison's maxima would skip a NaN).
pub fn ghia_error(c: &GhiaComparison) -> Real {
    if c.u.iter().chain(&c.v).all(|x| x.is_finite()) {
        c.max_du.max(c.max_dv)
    } else {
        Real::INFINITY
    }
}

/// The largest of `values`, a NaN counting as infinite.
fn largest(values: impl Iterator<Item = Real>) -> Real {
    values
        .map(|d| if d.is_nan() { Real::INFINITY } else { d })
        .fold(0.0, Real::max)
}

/// The largest |ΔU| per cell of two velocity fields (a NaN counts as infinite).
pub fn cell_difference(a: &[Vec3], b: &[Vec3]) -> Real {
    largest(a.iter().zip(b).map(|(x, y)| (x - y).norm()))
}

/// The largest difference of the sampled profiles (u then v; a NaN counts as infinite).
pub fn profile_difference(a: &GhiaComparison, b: &GhiaComparison) -> Real {
    largest(
        a.u.iter()
            .chain(&a.v)
            .zip(b.u.iter().chain(&b.v))
            .map(|(x, y)| (x - y).abs()),
    )
}
