//! The DEM step of a settled bed, dominated by its pair pass (Hertz–Mindlin with tangential
//! history over the Verlet list): `cargo bench -p xdem-dynamics --bench dem_pair_pass`.
//!
//! The bed: 4,096 spheres of 20 mm on a cubic lattice of 20.5 mm in a walled box, settled for
//! 0.15 s; each measured iteration is one step of 10 µs (no neighbour-list rebuild in most).
//! The settled-bed benchmark of `bench/README.md` §1 (`dem_settled_bed`) is the figure compared
//! with LAMMPS; this one follows changes to the pair pass between commits.

// criterion_group! defines an undocumented public `benches` function.
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use xdem_core::{SolidMaterial, Vec3};
use xdem_dynamics::{
    DemParams, DemWorld, HertzMindlin, MaterialId, MaterialTable, SphereSpec, Wall,
};

fn settled_bed() -> DemWorld<HertzMindlin> {
    let mut material = SolidMaterial::coke_table1();
    material.youngs_modulus = 5e7;
    material.restitution = 0.5;
    material.friction = 0.5;
    let params = DemParams {
        dt: 1e-5,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        skin: 0.002,
        ..Default::default()
    };
    let table = MaterialTable::single(material).expect("valid material");
    let mut world = DemWorld::new(HertzMindlin::default(), table, params).expect("valid world");
    let side = 16;
    let spacing = 0.0205;
    let size = side as f64 * spacing + 0.001;
    for (point, normal) in [
        (Vec3::zeros(), Vec3::x()),
        (Vec3::new(size, 0.0, 0.0), -Vec3::x()),
        (Vec3::zeros(), Vec3::y()),
        (Vec3::new(0.0, size, 0.0), -Vec3::y()),
        (Vec3::zeros(), Vec3::z()),
    ] {
        world
            .walls
            .push(Wall::plane(point, normal, MaterialId::new(0)).expect("valid wall"));
    }
    for k in 0..side {
        for j in 0..side {
            for i in 0..side {
                let at = |n: usize| (n as f64 + 0.5) * spacing;
                world
                    .particles
                    .add_sphere(SphereSpec {
                        position: Vec3::new(at(i), at(j), at(k)),
                        radius: 0.01,
                        density: 1050.0,
                        ..SphereSpec::default()
                    })
                    .expect("valid sphere");
            }
        }
    }
    world.run(15_000).expect("the bed settles");
    world
}

fn pair_pass(c: &mut Criterion) {
    let mut world = settled_bed();
    c.bench_function("dem_step_settled_bed_4096", |b| {
        b.iter(|| black_box(world.step().expect("a step")))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = pair_pass
}
criterion_main!(benches);
