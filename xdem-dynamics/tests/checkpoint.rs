//! Checkpoint and restart of a DEM world (issue #10): N steps, checkpoint through the file
//! format, restore, M more steps equals N + M uninterrupted steps bit for bit — on 1 and 2
//! threads, with rebuilds, re-sorts, walls in motion, rolling springs and a cyclic seam.

mod common;
use common::in_pool;
use xdem_core::checkpoint::{Checkpoint, CheckpointError};
use xdem_core::{Real, SolidMaterial, Vec3};
use xdem_dynamics::MaterialId;
use xdem_dynamics::{
    Boundaries, CyclicSector, CylinderSide, DemParams, DemWorld, ElasticPlasticRolling,
    HertzMindlin, LinearSpringDashpot, MaterialTable, Rng, SphereSpec, Wall, WithRolling,
};

type Model = WithRolling<HertzMindlin, ElasticPlasticRolling>;

fn material() -> SolidMaterial {
    let mut m = SolidMaterial::coke_table1();
    m.youngs_modulus = 1e7;
    m.poisson_ratio = 0.3;
    m.density = 1000.0;
    m.restitution = 0.5;
    m.friction = 0.5;
    m.rolling_friction = 0.2;
    m
}

/// A dense frictional box, periodic in x, with a lid moving down (walls in motion), loose
/// spheres on a jittered lattice falling under gravity.
fn periodic_box() -> DemWorld<Model> {
    let params = DemParams {
        dt: 2e-5,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        skin: 0.001,
        boundaries: Boundaries {
            periodic: [Some((0.0, 0.1)), None, None],
            cyclic: None,
        },
        ..Default::default()
    };
    let model = WithRolling {
        model: HertzMindlin::default(),
        rolling: ElasticPlasticRolling::new(0.3).unwrap(),
    };
    let mut w = DemWorld::new(model, MaterialTable::single(material()).unwrap(), params).unwrap();
    w.walls = vec![
        Wall::plane(Vec3::zeros(), Vec3::y(), MaterialId::new(0)).unwrap(),
        Wall::plane(Vec3::new(0.0, 0.1, 0.0), -Vec3::y(), MaterialId::new(0)).unwrap(),
        Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap(),
    ];
    let mut lid = Wall::plane(Vec3::new(0.0, 0.0, 0.09), -Vec3::z(), MaterialId::new(0)).unwrap();
    lid.velocity = Vec3::new(0.0, 0.0, -0.05);
    w.walls.push(lid);
    let mut rng = Rng::seed_from_u64(7);
    let mut specs = Vec::new();
    for k in 0..6 {
        for j in 0..9 {
            for i in 0..9 {
                let jitter = Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), 0.0);
                specs.push(SphereSpec {
                    position: Vec3::new(
                        0.0055 + 0.011 * i as Real,
                        0.0055 + 0.011 * j as Real,
                        0.0055 + 0.0105 * k as Real,
                    ) + jitter * 2e-4,
                    radius: 0.005 + rng.range(0.0, 4e-4),
                    density: 1000.0,
                    velocity: Vec3::new(
                        rng.range(-0.3, 0.3),
                        rng.range(-0.3, 0.3),
                        rng.range(-0.3, 0.3),
                    ),
                    ..Default::default()
                });
            }
        }
    }
    w.particles.overlap_tolerance = 1e-3;
    w.particles.add_spheres(&specs).unwrap();
    w
}

/// A quarter-cylinder sector with cyclic sides (the paper's geometry), linear spring–dashpot.
fn cyclic_sector() -> DemWorld<LinearSpringDashpot> {
    let params = DemParams {
        dt: 2e-5,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        skin: 0.001,
        boundaries: Boundaries {
            periodic: [None, None, None],
            cyclic: Some(CyclicSector {
                angle: std::f64::consts::FRAC_PI_2,
            }),
        },
        ..Default::default()
    };
    let model = LinearSpringDashpot::new(2e3).unwrap();
    let mut w = DemWorld::new(model, MaterialTable::single(material()).unwrap(), params).unwrap();
    w.walls = vec![
        Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap(),
        Wall::cylinder(
            Vec3::zeros(),
            Vec3::z(),
            0.08,
            CylinderSide::Inside,
            None,
            MaterialId::new(0),
        )
        .unwrap(),
    ];
    let mut rng = Rng::seed_from_u64(11);
    let mut specs = Vec::new();
    for k in 0..5 {
        for j in 0..6 {
            for i in 0..6 {
                specs.push(SphereSpec {
                    position: Vec3::new(
                        0.006 + 0.0105 * i as Real,
                        0.006 + 0.0105 * j as Real,
                        0.006 + 0.0105 * k as Real,
                    ),
                    radius: 0.005,
                    density: 1000.0,
                    // Swirl about the axis so particles cross the seams.
                    velocity: Vec3::new(-0.4 * (j as Real), 0.4 * (i as Real), 0.0) * 0.3
                        + Vec3::new(rng.range(-0.1, 0.1), rng.range(-0.1, 0.1), 0.0),
                    ..Default::default()
                });
            }
        }
    }
    specs.retain(|s| s.position.xy().norm() < 0.07);
    w.particles.add_spheres(&specs).unwrap();
    w
}

/// Runs `n` steps, saves through the byte format, restores, runs `m` more; and runs `n + m`
/// uninterrupted; asserts the two end states are identical bit for bit.
fn restart_is_exact<M>(make: impl Fn() -> DemWorld<M> + Sync, n: u64, m: u64, threads: usize)
where
    M: xdem_dynamics::ContactModel + serde::Serialize + serde::de::DeserializeOwned + Send,
    M::History: serde::Serialize + serde::de::DeserializeOwned + Send,
{
    let (straight, restarted, rebuilds) = in_pool(threads, || {
        let mut straight = make();
        straight.run(n + m).unwrap();

        let mut first = make();
        first.run(n).unwrap();
        let mut checkpoint = Checkpoint::new();
        first.save_checkpoint(&mut checkpoint).unwrap();
        let bytes = checkpoint.to_bytes().unwrap();
        drop(first);
        let mut restarted =
            DemWorld::<M>::from_checkpoint(&Checkpoint::from_bytes(&bytes).unwrap()).unwrap();
        let before = restarted.pipeline.stats.rebuilds;
        restarted.run(m).unwrap();
        let rebuilds = restarted.pipeline.stats.rebuilds - before;
        (straight, restarted, rebuilds)
    });
    assert!(
        rebuilds > 0,
        "the continued segment crosses neighbour-list rebuilds"
    );
    assert!(straight.contacts.pair_count() > 100, "a dense bed");
    let (a, b) = (&straight.particles, &restarted.particles);
    assert_eq!(a.ids(), b.ids(), "same order after re-sorts");
    assert_eq!(a.positions(), b.positions());
    assert_eq!(a.velocities(), b.velocities());
    assert_eq!(a.orientations(), b.orientations());
    assert_eq!(a.angular_velocities(), b.angular_velocities());
    assert_eq!(a.forces(), b.forces());
    assert_eq!(a.torques(), b.torques());
    assert_eq!(straight.contacts, restarted.contacts);
    assert_eq!(straight.walls, restarted.walls);
    assert_eq!(straight.clock, restarted.clock);
    let (ea, eb) = (straight.energy(), restarted.energy());
    assert_eq!(ea.dissipated.to_bits(), eb.dissipated.to_bits());
    assert!(ea.dissipated > 0.0);
}

#[test]
fn periodic_box_restart_is_bitwise_exact_on_one_thread() {
    restart_is_exact(periodic_box, 700, 900, 1);
}

#[test]
fn periodic_box_restart_is_bitwise_exact_on_two_threads() {
    restart_is_exact(periodic_box, 700, 900, 2);
}

#[test]
fn cyclic_sector_restart_is_bitwise_exact() {
    restart_is_exact(cyclic_sector, 500, 1500, 2);
}

#[test]
fn checkpoint_before_the_first_step_restarts_exactly() {
    restart_is_exact(periodic_box, 0, 300, 1);
}

#[test]
fn restarting_with_another_contact_model_is_refused() {
    let mut w = periodic_box();
    w.run(10).unwrap();
    let mut checkpoint = Checkpoint::new();
    w.save_checkpoint(&mut checkpoint).unwrap();
    let err = DemWorld::<LinearSpringDashpot>::from_checkpoint(&checkpoint).unwrap_err();
    assert!(matches!(err, CheckpointError::Decode { .. }), "{err}");
    let err = DemWorld::<Model>::from_checkpoint(&Checkpoint::new()).unwrap_err();
    assert!(
        matches!(&err, CheckpointError::MissingSection(name) if name == "dynamics"),
        "{err}"
    );
}

#[test]
fn metadata_records_time_and_step() {
    let mut w = periodic_box();
    w.run(25).unwrap();
    let mut checkpoint = Checkpoint::new();
    w.save_checkpoint(&mut checkpoint).unwrap();
    assert_eq!(checkpoint.metadata("dynamics.step"), Some("25"));
    let t: Real = checkpoint
        .metadata("dynamics.time")
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(t.to_bits(), w.clock.time().to_bits());
}

/// A blow-up provoked on purpose: a time step 12× the Rayleigh limit, allowed explicitly, in a
/// driver loop that checkpoints every 5 steps. The run stops with an error naming a particle,
/// and the checkpoint on disk loads and holds a finite state that had not yet failed.
#[test]
fn blow_up_names_the_particle_and_the_saved_state_loads() {
    use xdem_core::{CoreError, Location, RunFailure, RunProgress};
    use xdem_dynamics::DemError;

    let mut w = periodic_box();
    w.params.time_step_limits.allow_unsafe = true;
    let limit = w.pipeline.time_step_report().map_or_else(
        || {
            xdem_dynamics::check_time_step(
                1e-9,
                &w.particles,
                &w.materials,
                &w.params.time_step_limits,
            )
            .unwrap()
            .rayleigh_time
        },
        |r| r.rayleigh_time,
    );
    w.params.dt = 12.0 * limit;
    let dir = std::env::temp_dir().join(format!("xdem-blowup-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("dem.xdem");
    let mut run = RunProgress::default();
    let mut saved = None;
    let failure = loop {
        let time = w.clock.time();
        if let Err(error) = w.step() {
            break RunFailure {
                error,
                time,
                saved: saved.clone(),
            };
        }
        run.advance(w.clock.time());
        if run.step % 5 == 0 {
            let mut c = Checkpoint::new();
            run.checkpoints_written += 1;
            run.save(&mut c).unwrap();
            w.save_checkpoint(&mut c).unwrap();
            c.write_atomic(&path).unwrap();
            saved = Some((path.clone(), w.clock.time()));
        }
        assert!(run.step < 100_000, "the run should blow up");
    };
    let DemError::Core(CoreError::NonFinite {
        location: Location::Particle(id),
        ..
    }) = failure.error
    else {
        panic!(
            "expected a non-finite particle state, got {}",
            failure.error
        );
    };
    let message = failure.to_string();
    eprintln!("{message}");
    assert!(message.contains(&format!("particle {id}")), "{message}");
    let (saved_path, saved_time) = failure.saved.clone().expect("a checkpoint was written");
    assert!(
        message.contains(&saved_path.display().to_string()),
        "{message}"
    );

    let c = Checkpoint::read(&saved_path).unwrap();
    let restored = DemWorld::<Model>::from_checkpoint(&c).unwrap();
    assert_eq!(restored.clock.time().to_bits(), saved_time.to_bits());
    assert!(
        restored
            .particles
            .positions()
            .iter()
            .chain(restored.particles.velocities())
            .all(|v| v.iter().all(|x| x.is_finite()))
    );
    assert_eq!(
        RunProgress::load(&c).unwrap().time.to_bits(),
        saved_time.to_bits()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
