//! The trajectory does not depend on where the particles are stored (issue #19's groundwork for
//! the same answer on any number of MPI ranks).
//!
//! The rebuild re-sorts the particles by the cells of a grid laid over their bounding box, so
//! the storage order, and with it the order in which pairs were found, follows the box — and on
//! MPI it would follow the decomposition. Pairs are oriented by id and every per-particle sum
//! is taken in ascending id of the other body, so a particle's forces are the same whatever the
//! grid. Checked here by adding one fixed sphere far above the bed: it touches nothing, but it
//! stretches the bounding box, which coarsens the grid and reorders the storage. The other
//! particles must follow the same trajectory to the last bit.

mod worlds;

use worlds::{cyclic_sector, mixed_box, periodic_bed, state_by_id};
use xdem_core::Vec3;
use xdem_dynamics::{ContactModel, DemWorld, SphereSpec};

/// Runs `make()` and `make()` plus a fixed sphere at `far` for `steps` steps; asserts the
/// storage orders differ and the trajectories do not.
fn same_trajectory_whatever_the_storage<M: ContactModel>(
    make: impl Fn() -> DemWorld<M>,
    far: Vec3,
    steps: u64,
) {
    let mut plain = make();
    let mut stretched = make();
    let extra = stretched
        .particles
        .add_sphere(SphereSpec {
            position: far,
            radius: 0.005,
            density: 1000.0,
            fixed: true,
            ..Default::default()
        })
        .unwrap();
    let report = plain.run(steps).unwrap();
    stretched.run(steps).unwrap();
    assert!(
        report.rebuilds > 1,
        "the run must rebuild the neighbour lists"
    );
    let order = |w: &DemWorld<M>| -> Vec<u64> {
        w.particles
            .ids()
            .iter()
            .copied()
            .filter(|&id| id != extra)
            .collect()
    };
    assert_ne!(
        order(&plain),
        order(&stretched),
        "the stretched box must store the particles in another order"
    );
    let (a, b) = (
        state_by_id(&plain, None),
        state_by_id(&stretched, Some(extra)),
    );
    assert_eq!(a.len(), b.len());
    for ((id, x), (_, y)) in a.iter().zip(&b) {
        assert_eq!(x, y, "particle {id} left the trajectory of the plain run");
    }
}

#[test]
fn periodic_bed_follows_the_same_trajectory_in_any_storage_order() {
    same_trajectory_whatever_the_storage(periodic_bed, Vec3::new(0.05, 0.04, 3.0), 3000);
}

#[test]
fn cyclic_sector_follows_the_same_trajectory_in_any_storage_order() {
    same_trajectory_whatever_the_storage(cyclic_sector, Vec3::new(0.03, 0.03, 3.0), 3000);
}

#[test]
fn mixed_spheres_and_bodies_follow_the_same_trajectory_in_any_storage_order() {
    same_trajectory_whatever_the_storage(mixed_box, Vec3::new(0.0, 0.0, 3.0), 12_000);
}
