//! Bad input to the DEM becomes a typed error naming the value (issue 22), and a contact law
//! written outside the crate reports its own critical time step.

use std::f64::consts::PI;
use xdem_core::{CoreError, Mat3, Real, SolidMaterial, Vec3};
use xdem_dynamics::{
    ContactForce, ContactGeometry, ContactHistory, ContactModel, CriticalTime, CylinderSide,
    DemError, DemParams, DemWorld, HertzMindlin, LinearSpringDashpot, MaterialId, MaterialTable,
    PairParameters, ParticleSet, SphereSpec, TimeStepLimits, Wall,
};

/// Asserts that `error` is a [`DemError::Core`] whose message names `name` and `value`.
fn assert_names(error: &DemError, name: &str, value: &str) {
    assert!(
        matches!(error, DemError::Core(_)),
        "not a Core error: {error:?}"
    );
    let message = error.to_string();
    assert!(message.contains(name), "`{message}` does not name `{name}`");
    assert!(
        message.contains(value),
        "`{message}` does not name `{value}`"
    );
}

/// A named way of spoiling the limits.
type SpoilLimits = (&'static str, fn(&mut TimeStepLimits));
/// A field name, the value as printed, and a way of spoiling the parameters.
type SpoilParams = (&'static str, &'static str, fn(&mut DemParams));

fn material(youngs_modulus: Real) -> SolidMaterial {
    let mut m = SolidMaterial::coke_table1();
    m.youngs_modulus = youngs_modulus;
    m
}

fn world_of<M: ContactModel>(model: M, youngs_modulus: Real, dt: Real) -> DemWorld<M> {
    let params = DemParams {
        dt,
        ..Default::default()
    };
    let mut w = DemWorld::new(
        model,
        MaterialTable::single(material(youngs_modulus)).unwrap(),
        params,
    )
    .unwrap();
    w.particles
        .add_sphere(SphereSpec {
            radius: 0.01,
            density: 1050.0,
            ..Default::default()
        })
        .unwrap();
    w
}

#[test]
fn nan_time_step_limits_are_refused_naming_the_field() {
    let fields: [SpoilLimits; 3] = [
        ("time_step_limits.rayleigh_fraction", |l| {
            l.rayleigh_fraction = Real::NAN
        }),
        ("time_step_limits.hertz_fraction", |l| {
            l.hertz_fraction = Real::NAN
        }),
        ("time_step_limits.impact_velocity", |l| {
            l.impact_velocity = Real::NAN
        }),
    ];
    for (name, spoil) in fields {
        let mut params = DemParams::default();
        spoil(&mut params.time_step_limits);
        let err = params.validate().unwrap_err();
        assert_names(&err, name, "NaN");
        let materials = MaterialTable::single(material(5e7)).unwrap();
        let err = DemWorld::new(HertzMindlin::default(), materials, params).unwrap_err();
        assert_names(&err, name, "NaN");
        // Also when the limits are handed to the check directly.
        let err = xdem_dynamics::check_time_step(
            1e-5,
            &ParticleSet::new(),
            &MaterialTable::single(material(5e7)).unwrap(),
            &params.time_step_limits,
        )
        .unwrap_err();
        assert_names(&err, name, "NaN");
    }
    // A negative fraction is out of range, not only a NaN.
    let mut params = DemParams::default();
    params.time_step_limits.rayleigh_fraction = -0.3;
    assert_names(&params.validate().unwrap_err(), "rayleigh_fraction", "-0.3");
}

#[test]
fn every_dem_params_field_is_validated() {
    let cases: [SpoilParams; 5] = [
        ("dt", "NaN", |p| p.dt = Real::NAN),
        ("dt", "-0.001", |p| p.dt = -1e-3),
        ("skin", "inf", |p| p.skin = Real::INFINITY),
        ("gravity", "NaN", |p| p.gravity.y = Real::NAN),
        ("impact_velocity", "0", |p| {
            p.time_step_limits.impact_velocity = 0.0
        }),
    ];
    for (name, value, spoil) in cases {
        let mut params = DemParams::default();
        spoil(&mut params);
        assert_names(&params.validate().unwrap_err(), name, value);
    }
    let mut params = DemParams::default();
    params.boundaries.periodic[2] = Some((0.0, Real::NAN));
    let err = params.validate().unwrap_err();
    assert!(matches!(err, DemError::InvalidBoundary(_)));
    assert!(err.to_string().contains("NaN"), "{err}");
}

#[test]
fn wall_constructors_refuse_non_finite_geometry() {
    let m = MaterialId::new(0);
    let nan = Vec3::new(Real::NAN, 0.0, 0.0);
    let inside = CylinderSide::Inside;
    let err = Wall::cylinder(nan, Vec3::z(), 0.1, inside, None, m).unwrap_err();
    assert_names(&err, "cylinder point", "NaN");
    let err = Wall::cylinder(Vec3::zeros(), nan, 0.1, inside, None, m).unwrap_err();
    assert_names(&err, "cylinder axis", "NaN");
    let err =
        Wall::cylinder(Vec3::zeros(), Vec3::z(), Real::INFINITY, inside, None, m).unwrap_err();
    assert_names(&err, "cylinder radius", "inf");
    let err = Wall::cylinder(
        Vec3::zeros(),
        Vec3::z(),
        0.1,
        inside,
        Some((0.0, Real::NAN)),
        m,
    )
    .unwrap_err();
    assert_names(&err, "cylinder extent", "NaN");
    assert_names(
        &Wall::plane(nan, Vec3::z(), m).unwrap_err(),
        "wall point",
        "NaN",
    );
    assert_names(
        &Wall::plane(Vec3::zeros(), nan, m).unwrap_err(),
        "wall normal",
        "NaN",
    );
    assert_names(
        &Wall::triangle(Vec3::zeros(), nan, Vec3::y(), 0, m).unwrap_err(),
        "triangle corner b",
        "NaN",
    );
    let err =
        xdem_dynamics::TriangleMesh::new(vec![[Vec3::zeros(), Vec3::x(), nan]], "t").unwrap_err();
    assert_names(&err, "corner 2", "NaN");
}

#[test]
fn wall_motion_setters_refuse_non_finite_values() {
    let plane = Wall::plane(Vec3::zeros(), Vec3::z(), MaterialId::new(0)).unwrap();
    let nan = Vec3::new(0.0, 0.0, Real::NAN);
    assert_names(&plane.moving(nan).unwrap_err(), "wall velocity", "NaN");
    assert_names(
        &plane.rotating(nan, Vec3::zeros()).unwrap_err(),
        "wall angular velocity",
        "NaN",
    );
    assert_names(
        &plane.rotating(Vec3::z(), nan).unwrap_err(),
        "wall rotation centre",
        "NaN",
    );
    // The fields are public: a NaN written into them is refused before the first step, naming
    // the wall, not found later as a non-finite force at a particle.
    let mut w = world_of(HertzMindlin::default(), 5e7, 1e-5);
    let mut moving = plane;
    moving.velocity = nan;
    w.walls.push(moving);
    let err = w.step().unwrap_err();
    assert_names(&err, "wall velocity", "NaN");
    assert!(err.to_string().contains("wall 0"), "{err}");
}

#[test]
fn the_unsafe_step_error_names_the_real_option() {
    let mut w = world_of(HertzMindlin::default(), 22e9, 1e-3);
    let err = w.step().unwrap_err();
    assert!(matches!(err, DemError::UnsafeTimeStep { .. }), "{err:?}");
    let message = err.to_string();
    assert!(
        message.contains("DemParams::time_step_limits.allow_unsafe"),
        "{message}"
    );
    assert!(message.contains("0.001"), "{message}");
}

/// A linear spring written outside xdem that knows its own contact time.
struct UserSpring {
    stiffness: Real,
}

#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct NoHistory;

impl ContactHistory for NoHistory {
    fn rotate(&mut self, _rotation: &Mat3) {}
}

impl ContactModel for UserSpring {
    type History = NoHistory;

    fn contact(
        &self,
        _pair: &PairParameters,
        geometry: &ContactGeometry,
        _history: &mut NoHistory,
        _dt: Real,
    ) -> ContactForce {
        let normal_force = self.stiffness * geometry.overlap;
        ContactForce {
            force: -geometry.normal * normal_force,
            normal_force,
            normal_stiffness: self.stiffness,
            ..Default::default()
        }
        .with_arm_torques(geometry)
    }

    fn elastic_energy(
        &self,
        _: &PairParameters,
        geometry: &ContactGeometry,
        _: &NoHistory,
    ) -> Real {
        0.5 * self.stiffness * geometry.overlap * geometry.overlap
    }

    fn critical_times(
        &self,
        particles: &ParticleSet,
        _materials: &MaterialTable,
        limits: &TimeStepLimits,
    ) -> Result<Vec<CriticalTime>, DemError> {
        // Half a period of two equal smallest spheres: π √(m*/k), m* = m/2.
        let smallest = particles
            .masses()
            .iter()
            .copied()
            .fold(Real::INFINITY, Real::min);
        Ok(vec![CriticalTime {
            criterion: "user spring",
            time: PI * (0.5 * smallest / self.stiffness).sqrt(),
            fraction: limits.hertz_fraction,
        }])
    }

    fn validate(&self) -> Result<(), DemError> {
        xdem_core::validate::positive("user spring stiffness", self.stiffness)?;
        Ok(())
    }
}

/// The same spring without its own estimate: the material-based default applies.
struct UserSpringWithoutEstimate(UserSpring);

impl ContactModel for UserSpringWithoutEstimate {
    type History = NoHistory;

    fn contact(
        &self,
        pair: &PairParameters,
        geometry: &ContactGeometry,
        history: &mut NoHistory,
        dt: Real,
    ) -> ContactForce {
        self.0.contact(pair, geometry, history, dt)
    }

    fn elastic_energy(
        &self,
        pair: &PairParameters,
        geometry: &ContactGeometry,
        h: &NoHistory,
    ) -> Real {
        self.0.elastic_energy(pair, geometry, h)
    }
}

#[test]
fn a_user_law_is_checked_against_its_own_critical_time() {
    // Sphere of 10 mm, 1050 kg/m³: m = 4.4e-3 kg. The coke preset's E = 22 GPa gives a
    // Rayleigh time of about 1.2e-5 s, so the material-based check refuses dt = 1e-4 s.
    let dt = 1e-4;
    let mut material_based = world_of(
        UserSpringWithoutEstimate(UserSpring { stiffness: 100.0 }),
        22e9,
        dt,
    );
    assert!(matches!(
        material_based.step().unwrap_err(),
        DemError::UnsafeTimeStep {
            criterion: "Rayleigh",
            ..
        }
    ));
    // A soft spring of 100 N/m lasts π√(2.2e-3/100) = 0.015 s: dt = 1e-4 s is safe for it.
    let mut soft = world_of(UserSpring { stiffness: 100.0 }, 22e9, dt);
    soft.step().unwrap();
    let report = soft.pipeline.time_step_report().unwrap();
    assert_eq!(report.limiting.criterion, "user spring");
    assert!(
        report.rayleigh_ratio > 1.0,
        "the material alone would refuse"
    );
    // A stiff spring of 1e8 N/m lasts 1.5e-5 s: dt = 1e-5 s is unsafe for it, although a soft
    // material (E = 1 MPa, Rayleigh time about 1.8e-3 s) would allow it.
    let mut stiff = world_of(UserSpring { stiffness: 1e8 }, 1e6, 1e-5);
    let err = stiff.step().unwrap_err();
    assert!(
        matches!(
            err,
            DemError::UnsafeTimeStep {
                criterion: "user spring",
                ..
            }
        ),
        "{err:?}"
    );
    assert!(
        err.to_string().contains("1e-5") || err.to_string().contains("0.00001"),
        "{err}"
    );
    let mut material_allows = world_of(HertzMindlin::default(), 1e6, 1e-5);
    material_allows.step().unwrap();
    // The law's own parameters are validated too.
    let mut broken = world_of(
        UserSpring {
            stiffness: Real::NAN,
        },
        1e6,
        1e-5,
    );
    assert_names(&broken.step().unwrap_err(), "user spring stiffness", "NaN");
}

#[test]
fn the_built_in_linear_law_reports_its_own_contact_time() {
    let soft = LinearSpringDashpot::new(100.0).unwrap();
    let mut w = world_of(soft, 22e9, 1e-4);
    w.step().unwrap();
    let report = w.pipeline.time_step_report().unwrap();
    assert_eq!(report.limiting.criterion, "linear contact");
    let beta = w
        .materials
        .pair(MaterialId::new(0), MaterialId::new(0))
        .beta;
    let m = w.particles.masses()[0];
    let expected = PI / (100.0 / (0.5 * m) * (1.0 - beta * beta)).sqrt();
    assert!((report.limiting.time - expected).abs() <= 1e-12 * expected);
    let stiff = LinearSpringDashpot::new(1e8).unwrap();
    let err = world_of(stiff, 1e6, 1e-5).step().unwrap_err();
    assert!(matches!(
        err,
        DemError::UnsafeTimeStep {
            criterion: "linear contact",
            ..
        }
    ));
    let mut bad = LinearSpringDashpot::new(100.0).unwrap();
    bad.tangential_stiffness_ratio = Real::NAN;
    let err = world_of(bad, 22e9, 1e-4).step().unwrap_err();
    assert_names(&err, "tangential_stiffness_ratio", "NaN");
}

/// A sphere of mass `mass` hitting a wall at 1 m/s while sliding at 0.5 m/s, integrated through
/// the law alone; returns (normal force, |tangential force|, μ) of every step in contact.
fn damped_wall_impact<M: ContactModel>(model: &M, mass: Real) -> (Vec<(Real, Real)>, Real) {
    let mut m = material(5e7);
    m.restitution = 0.05;
    m.friction = 0.5;
    let pair = PairParameters::from_materials(&m, &m);
    let radius = 0.01;
    let (dt, mut overlap, mut vn) = (1e-7, 0.0, 1.0);
    let vt = 0.5;
    let mut history = M::History::default();
    let mut out = Vec::new();
    loop {
        overlap += vn * dt;
        if overlap <= 0.0 {
            break;
        }
        let geometry = ContactGeometry {
            normal: -Vec3::z(),
            overlap,
            relative_velocity: Vec3::new(vt, 0.0, -vn),
            relative_angular_velocity: Vec3::zeros(),
            effective_radius: radius,
            effective_mass: mass,
            contact_radius: (radius * overlap).sqrt(),
            arm_i: -Vec3::z() * (radius - overlap),
            arm_j: Vec3::zeros(),
            radius_i: radius,
            radius_j: Real::INFINITY,
            mass_i: mass,
            mass_j: Real::INFINITY,
            inertia_i: 0.4 * mass * radius * radius,
            inertia_j: Real::INFINITY,
        };
        let f = model.contact(&pair, &geometry, &mut history, dt);
        let tangential = (f.force + geometry.normal * f.normal_force).norm();
        out.push((f.normal_force, tangential));
        vn -= f.normal_force / mass * dt;
        assert!(out.len() < 10_000_000, "contact never ended");
    }
    (out, m.friction)
}

#[test]
fn limit_damping_keeps_the_normal_force_repulsive() {
    let mass = 1050.0 * 4.0 / 3.0 * PI * 1e-6;
    let linear = LinearSpringDashpot::new(1e4).unwrap();
    let hertz = HertzMindlin::default();
    // Without the option, the strongly damped contacts pull at their end (the case the option
    // is for); with it, never, and the friction stays within μ F_n ≥ 0.
    let (plain, _) = damped_wall_impact(&linear, mass);
    assert!(plain.iter().any(|&(fn_, _)| fn_ < 0.0));
    let (plain, _) = damped_wall_impact(&hertz, mass);
    assert!(plain.iter().any(|&(fn_, _)| fn_ < 0.0));
    for steps in [
        damped_wall_impact(&linear.with_limit_damping(true), mass),
        damped_wall_impact(&HertzMindlin::new(1.0, true).unwrap(), mass),
    ] {
        let (steps, mu) = steps;
        assert!(steps.len() > 10);
        for (normal, tangential) in steps {
            assert!(normal >= 0.0, "attractive normal force {normal} N");
            assert!(
                tangential <= mu * normal * (1.0 + 1e-12),
                "friction {tangential} N above the Coulomb limit {} N",
                mu * normal
            );
        }
    }
    // Default off: the checkpointed law without the field reads back as today's law.
    assert!(!HertzMindlin::default().limit_damping);
    assert!(!LinearSpringDashpot::new(1e4).unwrap().limit_damping);
    assert!(matches!(
        HertzMindlin::new(Real::NAN, false),
        Err(CoreError::InvalidParameter { .. })
    ));
}
