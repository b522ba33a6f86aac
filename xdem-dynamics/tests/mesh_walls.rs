//! Triangle-mesh walls (issue #4): STL reading (ASCII and binary, scale, errors), one contact
//! where triangles of a flat mesh meet and two in a concave crease, a sphere rolling down an
//! STL ramp as fast as down the analytic plane, a rotating mesh dragging a sphere, and a bed on
//! a rotating mesh giving the same bits on 1 and 2 threads and across a checkpoint restart.

mod common;
use common::in_pool;
use std::path::PathBuf;
use xdem_core::checkpoint::Checkpoint;
use xdem_core::{CoreError, Real, SolidMaterial, Vec3};
use xdem_dynamics::MaterialId;
use xdem_dynamics::{
    CylinderSide, DemError, DemParams, DemWorld, HertzMindlin, MaterialTable, Rng, SphereSpec,
    TriangleMesh, Wall, WallShape,
};

const RADIUS: Real = 0.01;
const DENSITY: Real = 1000.0;

fn material() -> SolidMaterial {
    let mut m = SolidMaterial::coke_table1();
    m.youngs_modulus = 1e7;
    m.poisson_ratio = 0.3;
    m.density = DENSITY;
    m.restitution = 0.5;
    m.friction = 0.5;
    m
}

fn world(gravity: Vec3, dt: Real) -> DemWorld<HertzMindlin> {
    let params = DemParams {
        dt,
        gravity,
        skin: 0.002,
        ..Default::default()
    };
    DemWorld::new(
        HertzMindlin::default(),
        MaterialTable::single(material()).unwrap(),
        params,
    )
    .unwrap()
}

fn sphere(position: Vec3) -> SphereSpec {
    SphereSpec {
        position,
        radius: RADIUS,
        density: DENSITY,
        ..Default::default()
    }
}

/// A fresh directory for this test's files (the test removes it when it passes).
fn temp_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("xdem-mesh-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn vertex(v: &Vec3) -> stl_io::Vertex {
    stl_io::Vertex::new([v.x as f32, v.y as f32, v.z as f32])
}

/// Writes `triangles` as binary STL (through `stl_io`).
fn write_binary(path: &std::path::Path, triangles: &[[Vec3; 3]]) {
    let stl: Vec<stl_io::Triangle> = triangles
        .iter()
        .map(|[a, b, c]| stl_io::Triangle {
            normal: stl_io::Normal::new([0.0, 0.0, 0.0]),
            vertices: [vertex(a), vertex(b), vertex(c)],
        })
        .collect();
    let mut file = std::fs::File::create(path).unwrap();
    stl_io::write_stl(&mut file, stl.iter()).unwrap();
}

/// Writes `triangles` as ASCII STL (f32 coordinates, shortest exact form).
fn write_ascii(path: &std::path::Path, triangles: &[[Vec3; 3]]) {
    let mut text = String::from("solid test\n");
    for t in triangles {
        text.push_str("  facet normal 0 0 0\n    outer loop\n");
        for v in t {
            let [x, y, z] = vertex(v).0;
            text.push_str(&format!("      vertex {x:e} {y:e} {z:e}\n"));
        }
        text.push_str("    endloop\n  endfacet\n");
    }
    text.push_str("endsolid test\n");
    std::fs::write(path, text).unwrap();
}

/// The square [−half, half]² at z = 0 as two triangles sharing the diagonal from (−half,
/// −half) to (half, half).
fn square(half: Real) -> Vec<[Vec3; 3]> {
    let p = |x: Real, y: Real| Vec3::new(x * half, y * half, 0.0);
    vec![
        [p(-1.0, -1.0), p(1.0, -1.0), p(1.0, 1.0)],
        [p(-1.0, -1.0), p(1.0, 1.0), p(-1.0, 1.0)],
    ]
}

/// The square [−half, half]² at z = 0 as four triangles around its centre.
fn fan(half: Real) -> Vec<[Vec3; 3]> {
    let p = |x: Real, y: Real| Vec3::new(x * half, y * half, 0.0);
    let corners = [p(-1.0, -1.0), p(1.0, -1.0), p(1.0, 1.0), p(-1.0, 1.0)];
    (0..4)
        .map(|k| [Vec3::zeros(), corners[k], corners[(k + 1) % 4]])
        .collect()
}

#[test]
fn ascii_and_binary_stl_give_the_same_triangles_and_scale_applies() {
    let dir = temp_dir("formats");
    // A tetrahedron in millimetres, with coordinates that are not exact in binary.
    let (a, b, c, d) = (
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(10.1, 0.0, 0.0),
        Vec3::new(0.0, 20.3, 0.0),
        Vec3::new(0.0, 0.0, 30.7),
    );
    let triangles = vec![[a, c, b], [a, b, d], [a, d, c], [b, c, d]];
    let (ascii, binary) = (dir.join("tet_ascii.stl"), dir.join("tet_binary.stl"));
    write_ascii(&ascii, &triangles);
    write_binary(&binary, &triangles);
    let from_ascii = TriangleMesh::read_stl(&ascii, 1e-3).unwrap();
    let from_binary = TriangleMesh::read_stl(&binary, 1e-3).unwrap();
    assert_eq!(from_ascii, from_binary);
    assert_eq!(from_ascii.len(), 4);
    for (read, written) in from_ascii.triangles.iter().zip(&triangles) {
        for (r, w) in read.iter().zip(written) {
            assert!((r - w * 1e-3).norm() < 1e-9, "{r} vs {w} mm");
        }
    }
    let walls = from_binary.walls(7, MaterialId::new(0)).unwrap();
    assert_eq!(walls.len(), 4);
    assert!(matches!(
        walls[3].shape,
        WallShape::Triangle { mesh: 7, .. }
    ));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_stl_input_is_a_typed_error_naming_the_value() {
    let dir = temp_dir("errors");
    let missing = dir.join("no_such_mesh.stl");
    match TriangleMesh::read_stl(&missing, 1.0) {
        Err(DemError::MeshFile { path, .. }) => assert!(path.contains("no_such_mesh.stl")),
        other => panic!("expected a file error, got {other:?}"),
    }
    // A NaN vertex in triangle 1.
    let mut triangles = square(1.0);
    triangles[1][2].y = Real::NAN;
    let nan_file = dir.join("nan.stl");
    write_binary(&nan_file, &triangles);
    match TriangleMesh::read_stl(&nan_file, 1.0) {
        Err(DemError::Core(CoreError::InvalidValueAt {
            value, location, ..
        })) => {
            assert!(value.is_nan());
            assert!(location.to_string().contains("triangle 1"), "{location}");
        }
        other => panic!("expected a non-finite vertex error, got {other:?}"),
    }
    // An infinite one: in binary found by the mesh check, in ASCII already by the parser.
    let mut triangles = square(1.0);
    triangles[0][0].x = Real::INFINITY;
    let inf_file = dir.join("inf.stl");
    write_binary(&inf_file, &triangles);
    match TriangleMesh::read_stl(&inf_file, 1.0) {
        Err(DemError::Core(CoreError::InvalidValueAt {
            value, location, ..
        })) => {
            assert_eq!(value, Real::INFINITY);
            assert!(location.to_string().contains("triangle 0"), "{location}");
        }
        other => panic!("expected a non-finite vertex error, got {other:?}"),
    }
    let inf_ascii = dir.join("inf_ascii.stl");
    write_ascii(&inf_ascii, &triangles);
    match TriangleMesh::read_stl(&inf_ascii, 1.0) {
        Err(DemError::MeshFile { path, message }) => {
            assert!(path.contains("inf_ascii.stl"));
            assert!(message.contains("inf"), "{message}");
        }
        other => panic!("expected a parse error, got {other:?}"),
    }
    // A zero-area triangle (three collinear corners) at index 2.
    let mut triangles = square(1.0);
    triangles.push([Vec3::zeros(), Vec3::x(), Vec3::x() * 2.0]);
    let flat_file = dir.join("degenerate.stl");
    write_binary(&flat_file, &triangles);
    match TriangleMesh::read_stl(&flat_file, 1.0) {
        Err(DemError::Core(CoreError::InvalidValueAt { name, location, .. })) => {
            assert_eq!(name, "triangle area");
            assert!(location.to_string().contains("triangle 2"), "{location}");
        }
        other => panic!("expected a degenerate triangle error, got {other:?}"),
    }
    // No triangles at all.
    let empty_file = dir.join("empty.stl");
    write_binary(&empty_file, &[]);
    match TriangleMesh::read_stl(&empty_file, 1.0) {
        Err(DemError::Core(CoreError::InvalidValueAt { name, value, .. })) => {
            assert_eq!(name, "triangle count");
            assert_eq!(value, 0.0);
        }
        other => panic!("expected an empty mesh error, got {other:?}"),
    }
    // Text that is not STL, and a bad scale.
    let junk_file = dir.join("junk.stl");
    std::fs::write(&junk_file, "solid junk\n facet normal 0 0 1\n garbage\n").unwrap();
    assert!(matches!(
        TriangleMesh::read_stl(&junk_file, 1.0),
        Err(DemError::MeshFile { .. })
    ));
    let good_file = dir.join("good.stl");
    write_binary(&good_file, &square(1.0));
    assert!(matches!(
        TriangleMesh::read_stl(&good_file, 0.0),
        Err(DemError::Core(CoreError::InvalidParameter { .. }))
    ));
    std::fs::remove_dir_all(&dir).ok();
}

/// Force and number of wall contacts on a sphere pressed into `walls` at `position` (no
/// gravity, at rest), after one step.
fn resting_force(walls: Vec<Wall>, position: Vec3) -> (Vec3, usize) {
    let mut w = world(Vec3::zeros(), 1e-5);
    w.walls = walls;
    w.particles.overlap_tolerance = 1.0;
    w.particles.add_sphere(sphere(position)).unwrap();
    w.step().unwrap();
    (w.particles.forces()[0], w.wall_contacts().len())
}

fn assert_same_force(mesh: (Vec3, usize), analytic: (Vec3, usize), contacts: usize, what: &str) {
    assert_eq!(mesh.1, contacts, "{what}: mesh contacts");
    assert_eq!(analytic.1, contacts, "{what}: analytic contacts");
    let error = (mesh.0 - analytic.0).norm() / analytic.0.norm();
    assert!(
        error < 1e-12,
        "{what}: mesh force {} vs analytic {} (relative error {error:e})",
        mesh.0,
        analytic.0
    );
}

#[test]
fn a_flat_mesh_pushes_like_a_plane_on_shared_edges_and_vertices() {
    let depth = 2e-4;
    let floor = || vec![Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap()];
    let height = RADIUS - depth;
    let square = TriangleMesh::new(square(0.05), "square").unwrap();
    let fan = TriangleMesh::new(fan(0.05), "fan").unwrap();
    for (what, mesh, at) in [
        ("diagonal edge", &square, Vec3::new(0.013, 0.013, height)),
        ("corner vertex", &square, Vec3::new(-0.05, -0.05, height)),
        (
            "end of the diagonal",
            &square,
            Vec3::new(0.05, 0.05, height),
        ),
        ("centre vertex of a fan", &fan, Vec3::new(0.0, 0.0, height)),
        ("edge of a fan", &fan, Vec3::new(0.0, 0.02, height)),
        // Over one triangle, near the neighbour's edge: no second, tilted contact.
        (
            "near the diagonal",
            &square,
            Vec3::new(0.013, 0.011, height),
        ),
        ("interior", &square, Vec3::new(0.03, -0.02, height)),
    ] {
        assert_same_force(
            resting_force(mesh.walls(0, MaterialId::new(0)).unwrap(), at),
            resting_force(floor(), at),
            1,
            what,
        );
    }
}

#[test]
fn a_mesh_split_into_two_runs_of_walls_is_a_typed_error() {
    // Triangles of mesh 0, then a plane, then more triangles of mesh 0: the force pass could
    // not de-duplicate across the two runs, so the step refuses the wall list.
    let mesh = TriangleMesh::new(square(0.05), "square").unwrap();
    let triangles = mesh.walls(0, MaterialId::new(0)).unwrap();
    let mut w = world(Vec3::zeros(), 1e-5);
    w.walls = vec![
        triangles[0],
        Wall::plane(Vec3::new(0.0, 0.0, -1.0), Vec3::z(), MaterialId::new(0)).unwrap(),
        triangles[1],
    ];
    w.particles
        .add_sphere(sphere(Vec3::new(0.0, 0.0, 0.5)))
        .unwrap();
    match w.step() {
        Err(DemError::Core(CoreError::InvalidParameter { name, value, .. })) => {
            assert_eq!(name, "mesh id of wall 2");
            assert_eq!(value, 0.0);
        }
        other => panic!("expected a typed error naming the wall, got {other:?}"),
    }
    // Listed as one run (the plane after it), the same walls are accepted.
    w.walls = vec![
        triangles[0],
        triangles[1],
        Wall::plane(Vec3::new(0.0, 0.0, -1.0), Vec3::z(), MaterialId::new(0)).unwrap(),
    ];
    w.step().unwrap();
}

#[test]
fn a_concave_crease_gives_two_face_contacts() {
    // Floor z = 0 for x in [0, 0.1] and a side x = 0 for z in [0, 0.1], one mesh, sharing the
    // edge along y at x = z = 0 (a hopper corner).
    let (lo, hi) = (-0.05, 0.05);
    let floor = [
        Vec3::new(0.0, lo, 0.0),
        Vec3::new(0.1, lo, 0.0),
        Vec3::new(0.1, hi, 0.0),
        Vec3::new(0.0, hi, 0.0),
    ];
    let side = [
        Vec3::new(0.0, lo, 0.0),
        Vec3::new(0.0, hi, 0.0),
        Vec3::new(0.0, hi, 0.1),
        Vec3::new(0.0, lo, 0.1),
    ];
    let quad = |q: &[Vec3; 4]| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]];
    let mut triangles = quad(&floor).to_vec();
    triangles.extend(quad(&side));
    let mesh = TriangleMesh::new(triangles, "crease").unwrap();
    let planes = vec![
        Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap(),
        Wall::plane(Vec3::zeros(), Vec3::x(), MaterialId::new(0)).unwrap(),
    ];
    let at = Vec3::new(RADIUS - 1e-4, 0.013, RADIUS - 2e-4);
    assert_same_force(
        resting_force(mesh.walls(0, MaterialId::new(0)).unwrap(), at),
        resting_force(planes, at),
        2,
        "crease",
    );
}

/// Force on a sphere held in place, pressed into `walls` (which may slide under it), at each
/// of `steps` steps.
fn forces_on_a_held_sphere(walls: Vec<Wall>, position: Vec3, steps: usize) -> Vec<Vec3> {
    let mut w = world(Vec3::zeros(), 1e-5);
    w.walls = walls;
    w.particles.overlap_tolerance = 1.0;
    w.particles
        .add_sphere(SphereSpec {
            fixed: true,
            ..sphere(position)
        })
        .unwrap();
    (0..steps)
        .map(|_| {
            w.step().unwrap();
            w.particles.forces()[0]
        })
        .collect()
}

#[test]
fn the_tangential_spring_carries_over_a_shared_edge() {
    // The square mesh slides along −x under a sphere held near its diagonal: the contact
    // passes from one triangle to the other half-way, and the force (sliding friction after a
    // short stick) must stay that of a sliding plane throughout.
    let velocity = Vec3::new(-0.05, 0.0, 0.0);
    let at = Vec3::new(0.011, 0.013, RADIUS - 2e-4);
    let mesh: Vec<Wall> = TriangleMesh::new(square(0.05), "square")
        .unwrap()
        .walls(0, MaterialId::new(0))
        .unwrap()
        .into_iter()
        .map(|w| w.moving(velocity))
        .collect();
    let plane = Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0))
        .unwrap()
        .moving(velocity);
    let steps = 8000;
    let on_mesh = forces_on_a_held_sphere(mesh, at, steps);
    let on_plane = forces_on_a_held_sphere(vec![plane], at, steps);
    let tangential = on_plane.last().unwrap().xy().norm();
    assert!(
        tangential > 0.1 * on_plane.last().unwrap().z,
        "friction acts"
    );
    let worst = on_mesh
        .iter()
        .zip(&on_plane)
        .map(|(m, p)| (m - p).norm() / p.norm())
        .fold(0.0, Real::max);
    println!("held sphere on a sliding mesh vs plane: largest relative force difference {worst:e}");
    assert!(worst < 1e-9, "largest relative force difference {worst:e}");
}

/// Speed of a sphere, starting at rest `start` m down a ramp tilted by `angle` and rolling
/// down it, when its centre passes the ramp's lower end `length` m down the slope; and the
/// height its centre fell, m.
fn exit_speed(walls: Vec<Wall>, angle: Real, start: Real, length: Real) -> (Real, Real) {
    let downhill = Vec3::new(angle.cos(), 0.0, -angle.sin());
    let normal = Vec3::new(angle.sin(), 0.0, angle.cos());
    let mut w = world(Vec3::new(0.0, 0.0, -9.81), 2e-5);
    w.walls = walls;
    let x0 = downhill * start + normal * RADIUS;
    w.particles.add_sphere(sphere(x0)).unwrap();
    for _ in 0..200_000 {
        w.step().unwrap();
        let x = w.particles.positions()[0];
        if x.dot(&downhill) >= length {
            return (w.particles.velocities()[0].norm(), x0.z - x.z);
        }
    }
    panic!("the sphere did not leave the ramp");
}

#[test]
fn a_sphere_leaves_an_stl_ramp_as_fast_as_an_analytic_one() {
    let angle: Real = 20.0_f64.to_radians();
    let (length, width) = (0.3, 0.1);
    let downhill = Vec3::new(angle.cos(), 0.0, -angle.sin());
    // The ramp in millimetres: top edge along y through the origin, two triangles whose
    // shared diagonal the sphere crosses half-way down.
    let (t1, t2) = (
        Vec3::new(0.0, -width / 2.0, 0.0),
        Vec3::new(0.0, width / 2.0, 0.0),
    );
    let (b1, b2) = (t1 + downhill * length, t2 + downhill * length);
    let dir = temp_dir("ramp");
    let file = dir.join("ramp_mm.stl");
    write_binary(
        &file,
        &[[t1, b1, b2], [t1, b2, t2]].map(|t| t.map(|v| v * 1e3)),
    );
    let ramp = TriangleMesh::read_stl(&file, 1e-3).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    let walls = ramp.walls(0, MaterialId::new(0)).unwrap();
    // The analytic plane through the triangles as read (f32 corners).
    let WallShape::Triangle { a, normal, .. } = walls[0].shape else {
        unreachable!()
    };
    let plane = Wall::plane(a, normal, MaterialId::new(0)).unwrap();
    let start = 0.02;
    let (mesh_speed, mesh_drop) = exit_speed(walls, angle, start, length);
    let (plane_speed, plane_drop) = exit_speed(vec![plane], angle, start, length);
    let rolling = (10.0 / 7.0 * 9.81 * plane_drop).sqrt();
    println!(
        "ramp exit speed: STL {mesh_speed:.6} m/s, plane {plane_speed:.6} m/s, \
         rolling without slip {rolling:.6} m/s (drops {mesh_drop:.6}, {plane_drop:.6} m)"
    );
    let mesh_vs_plane = (mesh_speed - plane_speed).abs() / plane_speed;
    assert!(mesh_vs_plane < 0.01, "STL vs plane: {mesh_vs_plane:e}");
    let plane_vs_rolling = (plane_speed - rolling).abs() / rolling;
    assert!(
        plane_vs_rolling < 0.02,
        "plane vs √(10/7 g h): {plane_vs_rolling:e}"
    );
}

#[test]
fn a_spinning_mesh_drags_a_resting_sphere_along() {
    let spin = 2.0;
    let walls: Vec<Wall> = TriangleMesh::new(fan(0.1), "turntable")
        .unwrap()
        .walls(0, MaterialId::new(0))
        .unwrap()
        .into_iter()
        .map(|w| w.rotating(Vec3::new(0.0, 0.0, spin), Vec3::zeros()))
        .collect();
    let mut w = world(Vec3::new(0.0, 0.0, -9.81), 2e-5);
    w.walls = walls;
    // Off the axis, on the +x side: the surface under it moves along +y.
    w.particles
        .add_sphere(sphere(Vec3::new(0.05, 0.0, RADIUS)))
        .unwrap();
    let corner_before = w.walls[0].shape;
    w.run(5000).unwrap();
    let v = w.particles.velocities()[0];
    assert!(v.y > 0.01, "dragged along +y: {v}");
    assert!(w.wall_contacts().len() == 1, "one contact on the fan");
    assert_ne!(w.walls[0].shape, corner_before, "the mesh turned");
    // The centre of the fan stays put; its corners turned by spin · t.
    let WallShape::Triangle { a, b, .. } = w.walls[0].shape else {
        unreachable!()
    };
    assert!(a.norm() < 1e-15);
    let turned = b.y.atan2(b.x) - (-0.1_f64).atan2(-0.1);
    assert!(
        (turned - spin * 5000.0 * 2e-5).abs() < 1e-9,
        "turned {turned}"
    );
}

/// A bed of spheres falling into a V-shaped trough mesh (two faces meeting in a concave crease,
/// 144 triangles) that spins about the vertical inside a cylinder.
fn trough_bed() -> DemWorld<HertzMindlin> {
    let mut w = world(Vec3::new(0.0, 0.0, -9.81), 2e-5);
    w.params.skin = 0.001;
    let slope: Real = 15.0_f64.to_radians().tan();
    let surface = |x: Real, y: Real| Vec3::new(x, y, x.abs() * slope);
    let (half, cells) = (0.06, 6);
    let step = half / cells as Real;
    let mut triangles = Vec::new();
    for i in 0..2 * cells {
        for j in 0..2 * cells {
            let (x0, y0) = (-half + i as Real * step, -half + j as Real * step);
            let (x1, y1) = (x0 + step, y0 + step);
            triangles.push([surface(x0, y0), surface(x1, y0), surface(x1, y1)]);
            triangles.push([surface(x0, y0), surface(x1, y1), surface(x0, y1)]);
        }
    }
    let mesh = TriangleMesh::new(triangles, "trough").unwrap();
    w.walls.push(
        Wall::cylinder(
            Vec3::zeros(),
            Vec3::z(),
            0.05,
            CylinderSide::Inside,
            None,
            MaterialId::new(0),
        )
        .unwrap(),
    );
    w.walls.extend(
        mesh.walls(0, MaterialId::new(0))
            .unwrap()
            .into_iter()
            .map(|t| t.rotating(Vec3::new(0.0, 0.0, 3.0), Vec3::zeros())),
    );
    let mut rng = Rng::seed_from_u64(11);
    let mut specs = Vec::new();
    let (radius, spacing) = (0.003, 0.0066);
    for k in 0..5 {
        for j in -7..=7 {
            for i in -7..=7 {
                let (x, y) = (i as Real * spacing, j as Real * spacing);
                if (x * x + y * y).sqrt() > 0.045 {
                    continue;
                }
                let z = x.abs() * slope + radius + 0.002 + k as Real * spacing;
                specs.push(SphereSpec {
                    position: Vec3::new(x + rng.range(-5e-5, 5e-5), y + rng.range(-5e-5, 5e-5), z),
                    radius: radius + rng.range(0.0, 1e-4),
                    density: DENSITY,
                    velocity: Vec3::new(rng.range(-0.2, 0.2), rng.range(-0.2, 0.2), -0.3),
                    ..Default::default()
                });
            }
        }
    }
    w.particles.add_spheres(&specs).unwrap();
    w
}

#[test]
fn a_bed_on_a_spinning_mesh_gives_the_same_bits_on_one_and_two_threads() {
    let run = |threads| {
        in_pool(threads, || {
            let mut w = trough_bed();
            w.run(1500).unwrap();
            w
        })
    };
    let (one, two) = (run(1), run(2));
    assert!(
        one.particles.len() > 512,
        "more than one block of particles"
    );
    let touching_mesh = one.wall_contacts().iter().filter(|c| c.wall > 0).count();
    assert!(touching_mesh > 20, "{touching_mesh} mesh contacts");
    assert!(one.pipeline.stats.rebuilds > 2);
    assert_eq!(one.particles.ids(), two.particles.ids());
    assert_eq!(one.particles.positions(), two.particles.positions());
    assert_eq!(one.particles.velocities(), two.particles.velocities());
    assert_eq!(
        one.particles.angular_velocities(),
        two.particles.angular_velocities()
    );
    assert_eq!(one.contacts, two.contacts);
    assert_eq!(one.walls, two.walls);
}

#[test]
fn a_bed_on_a_spinning_mesh_restarts_bitwise_from_a_checkpoint() {
    let (n, m) = (700, 900);
    let (straight, restarted, rebuilds) = in_pool(2, || {
        let mut straight = trough_bed();
        straight.run(n + m).unwrap();
        let mut first = trough_bed();
        first.run(n).unwrap();
        let mut checkpoint = Checkpoint::new();
        first.save_checkpoint(&mut checkpoint).unwrap();
        let bytes = checkpoint.to_bytes().unwrap();
        drop(first);
        let mut restarted =
            DemWorld::<HertzMindlin>::from_checkpoint(&Checkpoint::from_bytes(&bytes).unwrap())
                .unwrap();
        let before = restarted.pipeline.stats.rebuilds;
        restarted.run(m).unwrap();
        let rebuilds = restarted.pipeline.stats.rebuilds - before;
        (straight, restarted, rebuilds)
    });
    assert!(rebuilds > 0, "the continued segment crosses rebuilds");
    let (a, b) = (&straight.particles, &restarted.particles);
    assert_eq!(a.ids(), b.ids());
    assert_eq!(a.positions(), b.positions());
    assert_eq!(a.velocities(), b.velocities());
    assert_eq!(a.angular_velocities(), b.angular_velocities());
    assert_eq!(a.forces(), b.forces());
    assert_eq!(straight.contacts, restarted.contacts);
    assert_eq!(straight.walls, restarted.walls);
    assert_eq!(
        straight.energy().dissipated.to_bits(),
        restarted.energy().dissipated.to_bits()
    );
}
