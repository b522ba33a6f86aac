//! The lid-driven cavity against Ghia, Ghia & Shin (1982), Re = 100, with the decomposed porous
//! reacting solver (issue #20) on 1, 2 and 3 `LocalRanks`, decomposed `simple` and
//! `bisection`, and with the same solver serial on the whole mesh (the case is in
//! `ghia_case/mod.rs`, shared with `xdem-mpi/tests/mpi_cfd.rs`).
//!
//! The case: the unit cavity of `cavity_ghia.rs`, 32² cells, one cell thick with `empty` front
//! and back; air as a perfect gas with constant properties at 1 bar, 300 K, μ = ρ·0.01 m²/s so
//! that Re = 100 for the 1 m/s lid (Mach ≤ 0.003, checked); adiabatic walls. Transient PIMPLE
//! (1 outer, 2 correctors, Euler, linear-upwind convection as in the serial SIMPLEC test,
//! Δt = 1/16 s: lid Courant number 2) from rest until the largest velocity change per unit
//! time is below 1e-4 s⁻¹: 224 steps, t = 14 s. The approach is about e^(−0.5 t), so the
//! profile is then within ~1e-4 of the steady one (marching on to 1e-6 s⁻¹ moves the Ghia
//! error by 1.1e-4).
//!
//! Measured (serial), max(|Δu|, |Δv|) against the table: 0.0104 on 32² (|Δu| 0.0039, the
//! maximum is v), 0.033 on 16², 0.0094 on 64²; the steady SIMPLEC solver of `cavity_ghia.rs`
//! gets 0.0097 (32²) and 0.0094 (64²), so the compressible transient lands on it at 64² and
//! within 7e-4 at 32². Δt barely matters (0.01037–0.01044 for lid Courant 0.5–4);
//! limited-linear convection instead gives 0.0117. The bound is 0.012 at 32² (15 % above
//! what is measured). It discriminates: the Re = 400 table against the Re = 100 run gives
//! 0.218, a 0.8 m/s lid (Re = 80, compared in lid units) 0.020, a 1.25 m/s lid 0.032.
//!
//! Decomposed against serial: one rank gives the serial bits; 2 and 3 ranks differ from the
//! serial run by at most 1.4e-10 m/s in any cell and 9e-11 in the sampled profiles with the
//! tolerances here (p 1e-10, U and h 1e-12; 5e-10 with 1e-8 and 1e-10), and take the same
//! 224 steps. The bound 1e-9 is ten times the pressure tolerance. The whole binary takes
//! about 22 s in `--release` on 2 shared cores.

#[path = "ghia_case/mod.rs"]
mod ghia_case;

use ghia_case::*;
use std::sync::{Arc, OnceLock};
use std::time::Instant;
use xdem_cfd::fluid::FluidSolver;
use xdem_cfd::mesh::Mesh;
use xdem_cfd::parallel::{CellDecomposition, LocalMesh};
use xdem_cfd::reacting::PorousReactingSolver;
use xdem_core::comm::{Communicator, LocalRanks};
use xdem_core::{Real, Vec3};

/// A run to the steady state: the velocity per global cell, the steps, the wall time.
#[derive(Debug, Clone)]
struct Steady {
    velocity: Vec<Vec3>,
    steps: u64,
    seconds: f64,
}

fn serial(lid: Real) -> Steady {
    let start = Instant::now();
    let mut solver = PorousReactingSolver::new(
        Arc::new(mesh().unwrap()),
        mixture().unwrap(),
        initial(),
        boundaries(lid),
        params(),
        1e-3,
    )
    .unwrap();
    let steps = march(&mut solver, &Ok).unwrap().unwrap();
    Steady {
        velocity: solver.state().velocity.to_vec(),
        steps,
        seconds: start.elapsed().as_secs_f64(),
    }
}

/// The serial run with the 1 m/s lid, shared by the tests.
fn reference() -> &'static Steady {
    static SERIAL: OnceLock<Steady> = OnceLock::new();
    SERIAL.get_or_init(|| serial(LID))
}

/// The run on the ranks of `d`, the velocity gathered to global cell order.
fn decomposed(global: &Mesh, d: &CellDecomposition) -> Steady {
    let start = Instant::now();
    let parts = LocalRanks::run(d.ranks(), |comm| {
        let local = LocalMesh::new(global, d, comm.rank()).unwrap();
        let cells = local.cell_to_global()[..local.n_owned()].to_vec();
        let mut solver = PorousReactingSolver::decomposed(
            local,
            comm,
            mixture().unwrap(),
            initial(),
            boundaries(LID),
            params(),
            1e-3,
        )
        .unwrap();
        let max = |x| Ok(comm.all_reduce_max(x)?);
        let steps = march(&mut solver, &max).unwrap().unwrap();
        (cells, solver.state().velocity.to_vec(), steps)
    })
    .unwrap();
    let mut velocity = vec![Vec3::repeat(Real::NAN); global.n_cells()];
    for (cells, u, steps) in &parts {
        assert_eq!(*steps, parts[0].2, "every rank takes the same steps");
        for (&c, &u) in cells.iter().zip(u) {
            velocity[c] = u;
        }
    }
    assert!(velocity.iter().all(|u| u.x.is_finite()), "every cell owned");
    Steady {
        velocity,
        steps: parts[0].2,
        seconds: start.elapsed().as_secs_f64(),
    }
}

#[test]
fn serial_and_decomposed_cavities_match_ghia_and_each_other() {
    let global = mesh().unwrap();
    let serial = reference();
    let expected = compare(&global, &serial.velocity, LID, RE100).unwrap();
    println!(
        "serial: {} steps, {:.2} s: max|du| {:.5} max|dv| {:.5}",
        serial.steps, serial.seconds, expected.max_du, expected.max_dv
    );
    assert!(ghia_error(&expected) < GHIA_BOUND, "serial: {expected:?}");
    // Mach number: the speed of sound of the perfect gas at 300 K.
    let r = xdem_core::constants::GAS_CONSTANT / MOLAR_MASS;
    let sound = (HEAT_CAPACITY / (HEAT_CAPACITY - r) * r * TEMPERATURE).sqrt();
    let fastest = serial
        .velocity
        .iter()
        .map(|u| u.norm())
        .fold(0.0, Real::max);
    assert!(fastest / sound < 0.01, "Mach {}", fastest / sound);

    // On the square, bisection into 2 is the 2x1x1 cut: the slabs run the other way.
    let decompositions = [
        (
            "simple 1x1x1",
            CellDecomposition::simple(&global, [1, 1, 1]),
        ),
        (
            "simple 1x2x1",
            CellDecomposition::simple(&global, [1, 2, 1]),
        ),
        ("bisection 2", CellDecomposition::bisection(&global, 2)),
        (
            "simple 3x1x1",
            CellDecomposition::simple(&global, [3, 1, 1]),
        ),
        ("bisection 3", CellDecomposition::bisection(&global, 3)),
    ];
    for (name, d) in decompositions {
        let d = d.unwrap();
        let run = decomposed(&global, &d);
        let c = compare(&global, &run.velocity, LID, RE100).unwrap();
        let cells = cell_difference(&run.velocity, &serial.velocity);
        let profiles = profile_difference(&c, &expected);
        println!(
            "{name}: {} steps, {:.2} s: Ghia {:.5}, against serial: cells {cells:.1e}, \
             profiles {profiles:.1e}",
            run.steps,
            run.seconds,
            ghia_error(&c)
        );
        assert_eq!(run.steps, serial.steps, "{name}: the serial steps");
        assert!(ghia_error(&c) < GHIA_BOUND, "{name}: {c:?}");
        assert!(cells < SERIAL_BOUND, "{name}: |ΔU| {cells:e}");
        assert!(profiles < SERIAL_BOUND, "{name}: profiles {profiles:e}");
        if d.ranks() == 1 {
            assert_eq!(run.velocity, serial.velocity, "one rank: the serial bits");
        }
    }
}

#[test]
fn a_wrong_setup_fails_the_ghia_check() {
    let global = mesh().unwrap();
    // The Re = 400 table against the Re = 100 flow.
    let re400 = ghia_error(&compare(&global, &reference().velocity, LID, RE400).unwrap());
    // A 0.8 m/s lid (Re = 80), in its own lid-speed units, against the Re = 100 table.
    let slow = serial(0.8);
    let re80 = ghia_error(&compare(&global, &slow.velocity, 0.8, RE100).unwrap());
    println!("Re = 400 table: {re400:.4}; Re = 80 run: {re80:.4}");
    assert!(re400 > 10.0 * GHIA_BOUND, "{re400}");
    assert!(re80 > 1.5 * GHIA_BOUND, "{re80}");
}
