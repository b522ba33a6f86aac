//! Mixed shapes discharging from an STL hopper: spheres, cubes (convex polyhedra), two-sphere
//! clumps and ellipsoids fall into a square bin with a pyramidal funnel read from
//! `data/hopper.stl` (ASCII STL, mm) from random positions and orientations, settle on a gate
//! across the outlet, and flow out when the gate opens.
//!
//! ```text
//! cargo run --release --example dem_shapes_hopper -- --quick
//! ```
//! The bin is 200 mm wide, the funnel narrows to a 60 mm outlet at z = 100 mm; bodies are about
//! 10–15 mm across (Hertz–Mindlin with tangential history, E = 5 MPa, e = 0.3, μ = 0.5,
//! ρ = 1000 kg/m³, dt = 20 µs). The gate (a plane at the outlet) is removed at t = 0.5 s;
//! bodies that fall below z = 0 are taken out of the run and counted as discharged.
//! Options (see `--help`): `--end-time SECONDS` (default 3 s, 704 bodies; `--quick` 1.2 s with
//! 192 bodies), `--threads N`, `--output DIR` (particle VTK series `DIR/particles.pvd`
//! every `--output-interval` seconds, default 0.05 s, with each body's shape index (−1 for a
//! sphere), its first and third principal axes and whether it is still in the hopper, for
//! glyphs in ParaView), `--checkpoint-interval SECONDS` (`DIR/checkpoint.xdem`, default folder
//! `output/dem_shapes_hopper/`) and `--restart FILE` (continues bit for bit). The last line is
//! `discharged_kg=VALUE`.

use xdem::core::checkpoint::Checkpoint;
use xdem::core::{Real, SolidMaterial, Vec3};
use xdem::dynamics::{
    BodyInsertionSpec, DemParams, DemWorld, HertzMindlin, InsertionRegion, InsertionSpec,
    InsertionTarget, MaterialTable, ParticleSet, Rng, Shape, TriangleMesh, Wall, insert_random,
    insert_random_bodies,
};
use xdem::dynamics::{MaterialId, ShapeId};
use xdem_app::vtk::{ParticleFields, ParticleSeries};
use xdem_app::{CaseSpec, Progress, RunArgs};

/// Time step, s.
const DT: Real = 2e-5;
/// When the gate across the outlet opens, s.
const GATE_OPENS: Real = 0.5;
/// Bodies below this height have left the hopper, m.
const DISCHARGE_HEIGHT: Real = 0.0;

const CASE: CaseSpec = CaseSpec {
    name: "dem_shapes_hopper",
    about: "Spheres, cubes, clumps and ellipsoids discharging from an STL hopper (issue #4); \
            prints the discharged mass as discharged_kg.",
    end_time: 3.0,
    quick_end_time: 1.2,
    output_interval: 0.05,
    quick_output_interval: 0.05,
    default_output: None,
    default_threads: None,
};

/// The command line: the shared options only.
#[derive(clap::Parser)]
struct Cli {
    #[command(flatten)]
    run: RunArgs,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let options = CASE.parse_or_exit::<Cli>().run.resolve(&CASE);
    let pool = options.thread_pool()?;
    let density = 1000.0;
    let mut material = SolidMaterial::coke_table1();
    material.density = density;
    material.youngs_modulus = 5e6;
    material.poisson_ratio = 0.3;
    material.restitution = 0.3;
    material.friction = 0.5;
    let params = DemParams {
        dt: DT,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        skin: 0.002,
        ..Default::default()
    };
    let mut world = DemWorld::new(
        HertzMindlin::default(),
        MaterialTable::single(material)?,
        params,
    )?;
    let stl = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/hopper.stl");
    let hopper = TriangleMesh::read_stl(&stl, 1e-3)?;
    world.walls.extend(hopper.walls(0, MaterialId::new(0))?);
    // The gate: a plane across the outlet, removed when the discharge starts (the last wall).
    world.walls.push(Wall::plane(
        Vec3::new(0.0, 0.0, 0.1),
        Vec3::z(),
        MaterialId::new(0),
    )?);

    let half = 0.005;
    let mut cube = Vec::new();
    for k in [-half, half] {
        for j in [-half, half] {
            for i in [-half, half] {
                cube.push(Vec3::new(i, j, k));
            }
        }
    }
    let shapes = [
        world.particles.add_shape(&Shape::convex_hull(&cube)?)?,
        world.particles.add_shape(&Shape::clump(&[
            (Vec3::new(-0.0035, 0.0, 0.0), 0.005),
            (Vec3::new(0.0035, 0.0, 0.0), 0.005),
        ])?)?,
        world
            .particles
            .add_shape(&Shape::ellipsoid(0.008, 0.006, 0.0045)?)?,
    ];
    // Poured from random positions and orientations in the bin (spheres first, then the
    // bodies by template weight 1 : 1 : 1), kept apart by their bounding spheres.
    let (spheres, bodies) = if options.quick { (48, 144) } else { (176, 528) };
    let region = InsertionRegion::Box {
        min: Vec3::new(-0.095, -0.095, 0.26),
        max: Vec3::new(0.095, 0.095, 0.5),
    };
    let mut rng = Rng::seed_from_u64(2026);
    insert_random(
        &mut world.particles,
        &region,
        InsertionTarget::Count(spheres),
        &InsertionSpec {
            radius_min: 0.006,
            radius_max: 0.006,
            density,
            ..Default::default()
        },
        &mut rng,
    )?;
    insert_random_bodies(
        &mut world.particles,
        &region,
        InsertionTarget::Count(bodies),
        &BodyInsertionSpec {
            templates: shapes.iter().map(|&s| (s, 1.0)).collect(),
            density,
            material: MaterialId::new(0),
            velocity: Vec3::zeros(),
            max_attempts: 1_000_000,
        },
        &mut rng,
    )?;
    let mut kinds = [0usize; 4];
    for &shape in world.particles.shape_ids() {
        kinds[if shape == ShapeId::SPHERE {
            3
        } else {
            shape.index()
        }] += 1;
    }
    if let Some(path) = &options.restart {
        world = DemWorld::from_checkpoint(&Checkpoint::read(path)?)?;
        println!(
            "restarting from {} at t = {} s",
            path.display(),
            world.clock.time()
        );
    }
    // Bodies that left are inactive: what was discharged before a restart is their mass.
    let total_mass: Real = world.particles.masses().iter().sum();
    let mut discharged = total_mass - world.particles.total_mass();
    println!(
        "bodies={} (cubes {}, clumps {}, ellipsoids {}, spheres {}), mass {total_mass:.4} kg, \
         hopper {} triangles from {}, threads={}",
        world.particles.len(),
        kinds[0],
        kinds[1],
        kinds[2],
        kinds[3],
        hopper.len(),
        stl.display(),
        options.threads
    );

    let mut series = match (&options.output, &options.restart) {
        (Some(dir), None) => Some(ParticleSeries::new(dir, "particles")?),
        (Some(dir), Some(_)) => Some(ParticleSeries::resume(
            dir,
            "particles",
            world.clock.time(),
        )?),
        (None, _) => None,
    };
    let checkpoint_path = options
        .output
        .clone()
        .unwrap_or_else(|| "output/dem_shapes_hopper".into())
        .join("checkpoint.xdem");
    let steps_per_checkpoint = options
        .checkpoint_interval
        .map(|t| ((t / DT).round() as u64).max(1));
    let steps_total = (options.end_time / DT).round() as u64;
    let steps_per_output = ((options.output_interval / DT).round() as u64).max(1);
    let steps_per_check = ((0.01 / DT).round() as u64).max(1);
    let gate_step = (GATE_OPENS / DT).round() as u64;
    let mut progress = Progress::new(CASE.name, world.clock.time(), options.end_time);
    let mut done = world.clock.step;
    pool.install(|| -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        if let Some(series) = series.as_mut()
            && options.restart.is_none()
        {
            write_frame(series, &world.particles, 0.0)?;
        }
        while done < steps_total {
            let mut next = (done / steps_per_check + 1) * steps_per_check;
            if let Some(every) = steps_per_checkpoint {
                next = next.min((done / every + 1) * every);
            }
            if done < gate_step {
                next = next.min(gate_step);
            }
            let chunk = next.min(steps_total) - done;
            world.run(chunk)?;
            done += chunk;
            if done == gate_step {
                world.walls.pop();
                world.pipeline.invalidate();
                progress.println(format!("t = {:.3} s: the gate opens", world.clock.time()));
            }
            // Take out what has left the hopper.
            let particles = &mut world.particles;
            let mut removed = 0;
            for k in 0..particles.len() {
                if particles.flags()[k].is_active() && particles.positions()[k].z < DISCHARGE_HEIGHT
                {
                    particles.deactivate(k)?;
                    discharged += particles.masses()[k];
                    removed += 1;
                }
            }
            if removed > 0 {
                world.pipeline.invalidate();
            }
            progress.steps(chunk, world.clock.time());
            if done % steps_per_output == 0
                && let Some(series) = series.as_mut()
            {
                write_frame(series, &world.particles, world.clock.time())?;
            }
            if steps_per_checkpoint.is_some_and(|every| done % every == 0) {
                let mut checkpoint = Checkpoint::new();
                checkpoint.set_metadata("program", CASE.name);
                world.save_checkpoint(&mut checkpoint)?;
                if let Some(dir) = checkpoint_path.parent() {
                    std::fs::create_dir_all(dir)?;
                }
                checkpoint.write_atomic(&checkpoint_path)?;
            }
            if done % (10 * steps_per_check) == 0 {
                progress.println(format!(
                    "t = {:.2} s: discharged {discharged:.4} kg of {total_mass:.4} kg, \
                     {} body–body pairs through the narrow phase, kinetic energy {:.3e} J",
                    world.clock.time(),
                    world.contacts.shaped_pair_count(),
                    world.kinetic_energy() + 0.0
                ));
            }
        }
        Ok(())
    })
    .map_err(|e| e as Box<dyn std::error::Error>)?;
    progress.note(
        "discharged",
        format!("{discharged:.4} kg of {total_mass:.4} kg"),
    );
    let summary = progress.finish();
    if let Some(series) = &series {
        println!("wrote {}", series.pvd_path().display());
    }
    println!("{summary}");
    let stats = world.pipeline.stats;
    println!(
        "steps={} rebuilds={} contact_s={:.1} gather_s={:.1} neighbour_s={:.1}",
        stats.steps,
        stats.rebuilds,
        stats.contact_seconds,
        stats.gather_seconds,
        stats.neighbour_seconds
    );
    println!("discharged_kg={discharged:.6}");
    Ok(())
}

/// One frame of the particle series: the DEM arrays plus shape index, principal axes and
/// whether the body is still in the run.
fn write_frame(
    series: &mut ParticleSeries,
    particles: &ParticleSet,
    time: Real,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let shape: Vec<Real> = (0..particles.len())
        .map(|k| match particles.shape_ids()[k] {
            ShapeId::SPHERE => -1.0,
            index => index.get() as Real,
        })
        .collect();
    let active: Vec<Real> = particles
        .flags()
        .iter()
        .map(|f| if f.is_active() { 1.0 } else { 0.0 })
        .collect();
    let axis = |a: usize| -> Vec<Vec3> {
        particles
            .orientations()
            .iter()
            .map(|q| q * Vec3::ith(a, 1.0))
            .collect()
    };
    let (first, third) = (axis(0), axis(2));
    let scalars = [("shape", shape.as_slice()), ("active", active.as_slice())];
    let vectors = [
        ("principal_axis_1", first.as_slice()),
        ("principal_axis_3", third.as_slice()),
    ];
    let fields = ParticleFields {
        extra_scalars: &scalars,
        extra_vectors: &vectors,
        ..ParticleFields::from_particles(particles)
    };
    series.write(time, &fields)?;
    Ok(())
}
