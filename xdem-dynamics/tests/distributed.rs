//! The DEM over a domain decomposition follows the serial trajectory to the last bit, on 1, 2
//! and 3 ranks (threads standing in for MPI ranks: `LocalRanks`; the same code runs under
//! `mpirun` in `xdem-mpi`'s tests), with walls, periodic and rotational-cyclic boundaries;
//! particles migrate many times and keep their contact histories, and the energy ledger summed
//! over the ranks is the serial one.

mod worlds;

use worlds::{
    cyclic_sector, mixed_box, mixed_hopper, periodic_bed, sphere_box, state_bits,
    through_checkpoint,
};
use xdem_core::Vec3;
use xdem_core::comm::{Communicator, LocalRanks};
use xdem_dynamics::{
    ContactModel, Decomposition, DemError, DemWorld, DistributedDem, DistributedStats,
    EnergyReport, Region,
};

/// Runs `make()` for `steps` steps on `counts` sub-domains of `domain` (one rank each) and
/// returns rank 0's gathered particles and every rank's counters.
fn run_decomposed<M>(
    make: &(impl Fn() -> DemWorld<M> + Sync),
    domain: Region,
    counts: [usize; 3],
    steps: u64,
) -> (
    xdem_dynamics::ParticleSet,
    Vec<DistributedStats>,
    EnergyReport,
)
where
    M: ContactModel,
    M::History: serde::Serialize + serde::de::DeserializeOwned,
{
    let ranks = counts.iter().product();
    let results = LocalRanks::run(ranks, |comm| {
        let decomposition = Decomposition::grid(domain, counts, comm.size(), 0.011).unwrap();
        let mut dem = DistributedDem::new(comm, decomposition, make()).unwrap();
        dem.run(steps).unwrap();
        // This rank's piece of an output: its own particles, no ghosts.
        let piece = dem.owned_particles();
        assert_eq!(piece.len(), dem.owned_count());
        assert!(piece.flags().iter().all(|f| !f.is_ghost()));
        (
            dem.gather_particles().unwrap(),
            dem.stats(),
            dem.energy().unwrap(),
        )
    })
    .unwrap();
    let stats = results.iter().map(|(_, s, _)| *s).collect();
    let energies: Vec<EnergyReport> = results.iter().map(|(_, _, e)| *e).collect();
    assert!(
        energies.windows(2).all(|w| w[0] == w[1]),
        "every rank gets the same report"
    );
    let (set, _, energy) = results.into_iter().next().unwrap();
    (set.unwrap(), stats, energy)
}

/// Asserts the decomposed runs on every grid of `grids` end on the serial run's bits, and
/// that particles migrated on the multi-rank runs.
fn same_bits_on_any_ranks<M>(
    make: impl Fn() -> DemWorld<M> + Sync,
    domain: Region,
    grids: &[[usize; 3]],
    steps: u64,
) where
    M: ContactModel,
    M::History: serde::Serialize + serde::de::DeserializeOwned,
{
    let mut serial = make();
    let report = serial.run(steps).unwrap();
    assert!(report.rebuilds > 3, "the run must rebuild the lists");
    let expected = state_bits(&serial.particles, None);
    let ledger = serial.energy();
    for &counts in grids {
        let (set, stats, energy) = run_decomposed(&make, domain, counts, steps);
        // Every particle and contact counted once: the serial ledger, to rounding (the ranks'
        // partial sums are added in another order).
        for (name, a, b) in [
            ("kinetic", ledger.kinetic, energy.kinetic),
            ("rotational", ledger.rotational, energy.rotational),
            ("potential", ledger.potential, energy.potential),
            ("elastic", ledger.elastic, energy.elastic),
            ("dissipated", ledger.dissipated, energy.dissipated),
        ] {
            assert!(
                (a - b).abs() <= 1e-11 * a.abs().max(1e-9),
                "grid {counts:?}: {name} energy {b} J, serial {a} J"
            );
        }
        let got = state_bits(&set, None);
        assert_eq!(got.len(), expected.len(), "grid {counts:?}: particle count");
        for ((id, a), (id_b, b)) in expected.iter().zip(&got) {
            assert_eq!(id, id_b, "grid {counts:?}: ids");
            assert_eq!(
                a, b,
                "grid {counts:?}: particle {id} left the serial trajectory"
            );
        }
        if stats.len() > 1 {
            let migrated: u64 = stats.iter().map(|s| s.migrants_received).sum();
            assert!(migrated > 5, "grid {counts:?}: only {migrated} migrations");
            let ghosts: usize = stats.iter().map(|s| s.peak_ghosts).sum();
            assert!(ghosts > 0, "grid {counts:?}: no ghosts");
        }
    }
}

#[test]
fn a_bed_settling_in_a_box_follows_the_serial_bits_on_one_to_three_ranks() {
    // The lattice's top layer starts at z = 0.039 m and the spheres fly up to 0.3 m/s: the
    // cuts at z = 0.04 m (two ranks) and 0.027 m (three) are crossed both ways.
    let domain = Region {
        lo: Vec3::new(-0.06, -0.06, 0.0),
        hi: Vec3::new(0.06, 0.06, 0.08),
    };
    same_bits_on_any_ranks(
        sphere_box,
        domain,
        &[
            [1, 1, 1],
            [2, 1, 1],
            [1, 1, 2],
            [3, 1, 1],
            [1, 3, 1],
            [1, 1, 3],
        ],
        2500,
    );
}

#[test]
fn a_periodic_bed_follows_the_serial_bits_on_one_to_three_ranks() {
    let domain = Region {
        lo: Vec3::zeros(),
        hi: Vec3::new(0.1, 0.08, 0.2),
    };
    same_bits_on_any_ranks(
        periodic_bed,
        domain,
        &[[2, 1, 1], [1, 2, 1], [3, 1, 1]],
        2500,
    );
}

#[test]
fn a_rotational_cyclic_sector_follows_the_serial_bits_on_one_to_three_ranks() {
    let domain = Region {
        lo: Vec3::zeros(),
        hi: Vec3::new(0.08, 0.08, 0.2),
    };
    same_bits_on_any_ranks(
        cyclic_sector,
        domain,
        &[[2, 1, 1], [1, 2, 1], [3, 1, 1]],
        2500,
    );
}

#[test]
fn spheres_and_bodies_in_a_box_follow_the_serial_bits_on_two_and_three_ranks() {
    let domain = Region {
        lo: Vec3::new(-0.06, -0.06, 0.0),
        hi: Vec3::new(0.06, 0.06, 0.15),
    };
    same_bits_on_any_ranks(mixed_box, domain, &[[2, 1, 1], [1, 1, 3], [1, 3, 1]], 8000);
}

#[test]
fn spheres_and_bodies_in_an_stl_hopper_follow_the_serial_bits_on_two_three_and_four_ranks() {
    let domain = Region {
        lo: Vec3::new(-0.1, -0.1, 0.0),
        hi: Vec3::new(0.1, 0.1, 0.3),
    };
    same_bits_on_any_ranks(
        mixed_hopper,
        domain,
        &[[1, 1, 2], [1, 1, 3], [2, 2, 1]],
        10_000,
    );
}

#[test]
fn spheres_and_bodies_restart_across_rank_counts_on_the_same_bits() {
    let domain = Region {
        lo: Vec3::new(-0.06, -0.06, 0.0),
        hi: Vec3::new(0.06, 0.06, 0.15),
    };
    restarts_continue_on_the_same_bits(
        mixed_box,
        domain,
        &[[2, 1, 1], [1, 1, 3]],
        &[3000, 2000, 2000, 1000],
    );
}

#[test]
fn a_decomposition_for_another_rank_count_is_refused_on_every_rank() {
    let domain = Region {
        lo: Vec3::new(-0.06, -0.06, 0.0),
        hi: Vec3::new(0.06, 0.06, 0.2),
    };
    let errors = LocalRanks::run(2, |comm| {
        let decomposition = Decomposition::grid(domain, [3, 1, 1], 3, 0.011).unwrap();
        DistributedDem::new(comm, decomposition, sphere_box()).err()
    })
    .unwrap();
    for e in errors {
        let e = e.expect("every rank refuses");
        assert!(
            matches!(e, DemError::InvalidDecomposition { ranks: 2, .. }),
            "{e}"
        );
        assert!(e.to_string().contains("3 sub-domains for 2 ranks"), "{e}");
    }
}

#[test]
fn a_particle_outside_the_domain_is_named_on_every_rank() {
    let domain = Region {
        lo: Vec3::new(-0.06, -0.06, 0.0),
        hi: Vec3::new(0.06, 0.06, 0.03),
    };
    let errors = LocalRanks::run(2, |comm| {
        let decomposition = Decomposition::grid(domain, [2, 1, 1], 2, 0.011).unwrap();
        DistributedDem::new(comm, decomposition, sphere_box()).err()
    })
    .unwrap();
    for e in errors {
        let e = e.expect("every rank refuses");
        // The lattice's fourth layer (z = 0.039 m) lies above the domain's top.
        match e {
            DemError::OutsideDomain { id, position, .. } => {
                assert!(position[2] > 0.03, "particle {id} at {position:?}");
            }
            other => panic!("expected OutsideDomain, got {other}"),
        }
    }
}

#[test]
fn a_particle_leaving_the_domain_mid_run_stops_every_rank() {
    // The top layer starts at z = 0.039 m with up to 0.3 m/s upwards (a rise of 4.6 mm): the
    // domain's top at 0.041 m is crossed within the run.
    let domain = Region {
        lo: Vec3::new(-0.06, -0.06, 0.0),
        hi: Vec3::new(0.06, 0.06, 0.041),
    };
    let outcomes = LocalRanks::run(2, |comm| {
        let decomposition = Decomposition::grid(domain, [1, 1, 2], 2, 0.011).unwrap();
        let mut dem = DistributedDem::new(comm, decomposition, sphere_box()).unwrap();
        dem.run(5000).err().map(|e| e.to_string())
    })
    .unwrap();
    for o in outcomes {
        let message = o.expect("every rank stops");
        assert!(
            message.contains("outside the decomposed domain"),
            "{message}"
        );
    }
}

/// Runs `world` for `steps` on `counts` sub-domains of `domain` and returns the gathered
/// world (rank 0's).
fn run_and_gather<M>(
    world: &DemWorld<M>,
    domain: Region,
    counts: [usize; 3],
    steps: u64,
) -> DemWorld<M>
where
    M: ContactModel + Clone + Send + Sync,
    M::History: serde::Serialize + serde::de::DeserializeOwned,
{
    let ranks = counts.iter().product();
    let mut worlds = LocalRanks::run(ranks, |comm| {
        let decomposition = Decomposition::grid(domain, counts, comm.size(), 0.011).unwrap();
        let mut dem = DistributedDem::new(comm, decomposition, world.clone()).unwrap();
        dem.run(steps).unwrap();
        dem.gather_world().unwrap()
    })
    .unwrap();
    worlds.swap_remove(0).unwrap()
}

/// Serial for `steps[0]`, then through a checkpoint on each grid of `grids` in turn for the
/// next entries of `steps`, then serial again from a checkpoint: the same bits as one
/// uninterrupted serial run.
fn restarts_continue_on_the_same_bits<M>(
    make: impl Fn() -> DemWorld<M>,
    domain: Region,
    grids: &[[usize; 3]],
    steps: &[u64],
) where
    M: ContactModel + Clone + Send + Sync + serde::Serialize + serde::de::DeserializeOwned,
    M::History: serde::Serialize + serde::de::DeserializeOwned,
{
    assert_eq!(steps.len(), grids.len() + 2);
    let mut uninterrupted = make();
    uninterrupted.run(steps.iter().sum()).unwrap();
    let mut world = make();
    world.run(steps[0]).unwrap();
    for (counts, &n) in grids.iter().zip(&steps[1..]) {
        world = run_and_gather(&through_checkpoint(&world), domain, *counts, n);
    }
    let mut last = through_checkpoint(&world);
    last.run(steps[steps.len() - 1]).unwrap();
    assert_eq!(last.clock.step, uninterrupted.clock.step);
    let (a, b) = (
        state_bits(&uninterrupted.particles, None),
        state_bits(&last.particles, None),
    );
    assert_eq!(a.len(), b.len());
    for ((id, x), (_, y)) in a.iter().zip(&b) {
        assert_eq!(x, y, "particle {id} left the uninterrupted trajectory");
    }
}

#[test]
fn a_bed_restarts_from_one_rank_to_two_to_three_to_one_on_the_same_bits() {
    let domain = Region {
        lo: Vec3::new(-0.06, -0.06, 0.0),
        hi: Vec3::new(0.06, 0.06, 0.08),
    };
    restarts_continue_on_the_same_bits(
        sphere_box,
        domain,
        &[[1, 1, 2], [3, 1, 1]],
        &[700, 900, 800, 600],
    );
}

#[test]
fn a_periodic_bed_with_rolling_springs_restarts_across_rank_counts_on_the_same_bits() {
    let domain = Region {
        lo: Vec3::zeros(),
        hi: Vec3::new(0.1, 0.08, 0.2),
    };
    restarts_continue_on_the_same_bits(
        periodic_bed,
        domain,
        &[[2, 1, 1], [1, 3, 1]],
        &[700, 900, 800, 600],
    );
}

#[test]
fn a_cyclic_sector_restarts_across_rank_counts_on_the_same_bits() {
    let domain = Region {
        lo: Vec3::zeros(),
        hi: Vec3::new(0.08, 0.08, 0.2),
    };
    restarts_continue_on_the_same_bits(
        cyclic_sector,
        domain,
        &[[3, 1, 1], [1, 2, 1]],
        &[700, 900, 800, 600],
    );
}

#[test]
fn a_settling_bed_rebalanced_by_bisection_follows_the_serial_bits() {
    // Tall domain: the bisection cuts along z, and as the bed falls and packs the counts
    // below and above the cuts drift apart.
    let domain = Region {
        lo: Vec3::new(-0.06, -0.06, 0.0),
        hi: Vec3::new(0.06, 0.06, 0.3),
    };
    let steps = 2500;
    let mut serial = sphere_box();
    serial.run(steps).unwrap();
    let expected = state_bits(&serial.particles, None);
    for ranks in [2, 3] {
        let results = LocalRanks::run(ranks, |comm| {
            let world = sphere_box();
            let points: Vec<(u64, Vec3)> = world
                .particles
                .ids()
                .iter()
                .copied()
                .zip(world.particles.positions().iter().copied())
                .collect();
            let decomposition = Decomposition::bisection(domain, &points, ranks, 0.011).unwrap();
            let mut dem = DistributedDem::new(comm, decomposition, world).unwrap();
            assert!(
                dem.set_rebalancing(0.9, 0.011).is_err(),
                "a threshold below 1"
            );
            dem.set_rebalancing(1.02, 0.011).unwrap();
            dem.run(steps).unwrap();
            (dem.gather_particles().unwrap(), dem.stats())
        })
        .unwrap();
        assert!(
            results.iter().all(|(_, s)| s.rebalances > 0),
            "{ranks} ranks: the load never drifted past 1.02"
        );
        let got = state_bits(results[0].0.as_ref().unwrap(), None);
        assert_eq!(got, expected, "{ranks} ranks: left the serial bits");
    }
}
