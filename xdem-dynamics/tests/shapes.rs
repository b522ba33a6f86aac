//! Non-spherical bodies, first part (issue #4): mass properties of polyhedra, clumps and
//! ellipsoids against analytic values, and the free rotation of an asymmetric rigid body.

use approx::assert_relative_eq;
use std::f64::consts::PI;
use xdem_core::{Mat3, Real, UnitQuat, Vec3};
use xdem_dynamics::{DemError, RotationState, Shape};

const DENSITY: Real = 1050.0;

fn box_corners(origin: Vec3, size: Vec3) -> Vec<Vec3> {
    let mut out = Vec::new();
    for k in 0..2 {
        for j in 0..2 {
            for i in 0..2 {
                out.push(origin + Vec3::new(i as Real, j as Real, k as Real).component_mul(&size));
            }
        }
    }
    out
}

fn assert_tensor(actual: &Mat3, expected: &Mat3, scale: Real, tolerance: Real) {
    for (a, e) in actual.iter().zip(expected.iter()) {
        assert!((a - e).abs() <= tolerance * scale, "{actual} vs {expected}");
    }
}

#[test]
fn cube_and_cuboid_inertia_are_analytic() {
    for size in [Vec3::repeat(0.02), Vec3::new(0.01, 0.02, 0.035)] {
        let origin = Vec3::new(0.3, -0.1, 2.0);
        let shape = Shape::convex_hull(&box_corners(origin, size)).unwrap();
        let p = shape.mass_properties(DENSITY).unwrap();
        let m = DENSITY * size.x * size.y * size.z;
        assert_relative_eq!(p.mass, m, max_relative = 1e-9);
        assert_relative_eq!(p.centre_of_mass, origin + size / 2.0, max_relative = 1e-9);
        let (a, b, c) = (size.x, size.y, size.z);
        let expected = Mat3::from_diagonal(&Vec3::new(
            m * (b * b + c * c) / 12.0,
            m * (a * a + c * c) / 12.0,
            m * (a * a + b * b) / 12.0,
        ));
        assert_tensor(&p.inertia, &expected, expected.max(), 1e-9);
    }
}

#[test]
fn principal_frame_of_a_rotated_cuboid_recovers_its_moments() {
    let size = Vec3::new(0.01, 0.02, 0.035);
    let rotation = UnitQuat::from_euler_angles(0.3, -1.1, 2.0);
    let points: Vec<Vec3> = box_corners(-size / 2.0, size)
        .iter()
        .map(|p| rotation * p)
        .collect();
    let p = Shape::convex_hull(&points)
        .unwrap()
        .mass_properties(DENSITY)
        .unwrap();
    let (moments, frame) = p.principal();
    let m = p.mass;
    let (a, b, c) = (size.x, size.y, size.z);
    let mut expected = [
        m * (b * b + c * c) / 12.0,
        m * (a * a + c * c) / 12.0,
        m * (a * a + b * b) / 12.0,
    ];
    expected.sort_by(Real::total_cmp);
    for k in 0..3 {
        assert_relative_eq!(moments[k], expected[k], max_relative = 1e-9);
    }
    // The principal frame diagonalises the tensor.
    let r = frame.to_rotation_matrix();
    let diagonal = r.matrix().transpose() * p.inertia * r.matrix();
    assert_tensor(
        &diagonal,
        &Mat3::from_diagonal(&moments),
        moments.max(),
        1e-9,
    );
}

/// Volume, axial first moment and the two second moments of a solid of revolution about z
/// whose slice at height z is a disc of radius ρ(z), by Gauss–Legendre on pieces where ρ² is
/// a polynomial of degree ≤ 2 (exact): (V, ∫z dV, ∫z² dV, ∫(x² + y²) dV).
fn revolution(rho2: impl Fn(Real) -> Real, breaks: &[Real]) -> [Real; 4] {
    let nodes = [-0.774_596_669_241_483_4, 0.0, 0.774_596_669_241_483_4];
    let weights = [5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0];
    let mut out = [0.0; 4];
    for w in breaks.windows(2) {
        let (a, b) = (w[0], w[1]);
        for (x, wt) in nodes.iter().zip(weights) {
            let z = 0.5 * (a + b) + 0.5 * (b - a) * x;
            let r2 = rho2(z).max(0.0);
            let h = 0.5 * (b - a) * wt * PI;
            out[0] += h * r2;
            out[1] += h * r2 * z;
            out[2] += h * r2 * z * z;
            out[3] += h * 0.5 * r2 * r2;
        }
    }
    out
}

/// A collinear clump on the z axis integrated slice by slice: the union of coaxial discs is
/// the largest disc, so ρ²(z) = max over spheres, with breaks where the maximum switches.
fn collinear_clump_reference(spheres: &[(Real, Real)]) -> (Real, Real, Real, Real) {
    let rho2 = |z: Real| {
        spheres
            .iter()
            .map(|(c, r)| r * r - (z - c) * (z - c))
            .fold(0.0, Real::max)
    };
    let mut breaks: Vec<Real> = spheres.iter().flat_map(|(c, r)| [c - r, c + r]).collect();
    for (i, (ci, ri)) in spheres.iter().enumerate() {
        for (cj, rj) in &spheres[i + 1..] {
            // r_i² − (z − c_i)² = r_j² − (z − c_j)²: linear in z.
            let z = (ri * ri - rj * rj + cj * cj - ci * ci) / (2.0 * (cj - ci));
            breaks.push(z);
        }
    }
    breaks.sort_by(Real::total_cmp);
    let [v, z1, z2, radial] = revolution(rho2, &breaks);
    let com = z1 / v;
    let axial = DENSITY * radial; // about z: ∫(x² + y²) dm
    let transverse = DENSITY * (0.5 * radial + z2 - com * com * v); // about x through the COM
    (DENSITY * v, com, axial, transverse)
}

#[test]
fn two_sphere_clump_is_the_union_not_the_sum() {
    let (r1, r2, d) = (0.01, 0.007, 0.012);
    let shape = Shape::clump(&[(Vec3::zeros(), r1), (Vec3::new(0.0, 0.0, d), r2)]).unwrap();
    let p = shape.mass_properties(DENSITY).unwrap();
    let (m, com, axial, transverse) = collinear_clump_reference(&[(0.0, r1), (d, r2)]);
    assert_relative_eq!(p.mass, m, max_relative = 1e-9);
    assert!(p.mass < DENSITY * 4.0 / 3.0 * PI * (r1.powi(3) + r2.powi(3)) * 0.99);
    assert_relative_eq!(p.centre_of_mass.z, com, max_relative = 1e-9);
    assert!(p.centre_of_mass.xy().norm() < 1e-15);
    assert_relative_eq!(p.inertia[(2, 2)], axial, max_relative = 1e-9);
    assert_relative_eq!(p.inertia[(0, 0)], transverse, max_relative = 1e-9);
    assert_relative_eq!(p.inertia[(1, 1)], transverse, max_relative = 1e-9);
    assert!(p.inertia[(0, 1)].abs() < 1e-12 * axial);
}

#[test]
fn chain_of_three_spheres_and_oblique_pairs_are_exact() {
    // A chain whose outer spheres do not touch: only pairwise overlaps.
    let chain = [(0.0, 0.01), (0.016, 0.009), (0.03, 0.008)];
    let spheres: Vec<(Vec3, Real)> = chain
        .iter()
        .map(|(z, r)| (Vec3::new(0.0, 0.0, *z), *r))
        .collect();
    let p = Shape::clump(&spheres)
        .unwrap()
        .mass_properties(DENSITY)
        .unwrap();
    let (m, com, axial, transverse) = collinear_clump_reference(&chain);
    assert_relative_eq!(p.mass, m, max_relative = 1e-9);
    assert_relative_eq!(p.centre_of_mass.z, com, max_relative = 1e-9);
    assert_relative_eq!(p.inertia[(2, 2)], axial, max_relative = 1e-9);
    assert_relative_eq!(p.inertia[(0, 0)], transverse, max_relative = 1e-9);

    // The same clump turned in space has the turned tensor.
    let turn = UnitQuat::from_euler_angles(0.7, 0.2, -1.3);
    let turned: Vec<(Vec3, Real)> = spheres.iter().map(|(c, r)| (turn * c, *r)).collect();
    let q = Shape::clump(&turned)
        .unwrap()
        .mass_properties(DENSITY)
        .unwrap();
    let r = turn.to_rotation_matrix();
    let expected = r.matrix() * p.inertia * r.matrix().transpose();
    assert_tensor(&q.inertia, &expected, axial, 1e-9);
    assert_relative_eq!(
        q.centre_of_mass,
        turn * p.centre_of_mass,
        max_relative = 1e-9
    );
}

#[test]
fn unsupported_and_bad_shapes_are_typed_errors() {
    let triple = [
        (Vec3::zeros(), 0.01),
        (Vec3::new(0.01, 0.0, 0.0), 0.01),
        (Vec3::new(0.005, 0.008, 0.0), 0.01),
    ];
    assert!(matches!(
        Shape::clump(&triple),
        Err(DemError::InvalidShape(message)) if message.contains("0, 1 and 2")
    ));
    assert!(matches!(Shape::clump(&[]), Err(DemError::InvalidShape(_))));
    assert!(matches!(
        Shape::clump(&[(Vec3::zeros(), -1.0)]),
        Err(DemError::Core(_))
    ));
    let flat = [
        Vec3::zeros(),
        Vec3::x(),
        Vec3::y(),
        Vec3::new(1.0, 1.0, 0.0),
    ];
    assert!(matches!(
        Shape::convex_hull(&flat),
        Err(DemError::InvalidShape(_))
    ));
    assert!(matches!(
        Shape::ellipsoid(0.01, 0.0, 0.02),
        Err(DemError::Core(_))
    ));
}

#[test]
fn ellipsoid_moments_and_principal_order() {
    let (a, b, c) = (0.03, 0.01, 0.02);
    let p = Shape::ellipsoid(a, b, c)
        .unwrap()
        .mass_properties(DENSITY)
        .unwrap();
    let m = DENSITY * 4.0 / 3.0 * PI * a * b * c;
    assert_relative_eq!(p.mass, m, max_relative = 1e-12);
    let (moments, _) = p.principal();
    // Smallest moment about the longest axis (a, along x), largest about the shortest (b).
    assert_relative_eq!(moments[0], m * (b * b + c * c) / 5.0, max_relative = 1e-12);
    assert_relative_eq!(moments[2], m * (a * a + c * c) / 5.0, max_relative = 1e-12);
}

fn spin(moments: Vec3, omega_body: Vec3, dt: Real, steps: usize) -> (RotationState, Vec<Real>) {
    let mut state = RotationState {
        orientation: UnitQuat::from_euler_angles(0.4, -0.3, 1.2),
        angular_momentum: Vec3::zeros(),
    };
    state.angular_momentum = state
        .orientation
        .transform_vector(&omega_body.component_mul(&moments));
    let mut along_axis = Vec::with_capacity(steps);
    for _ in 0..steps {
        state.step(&moments, &Vec3::zeros(), dt);
        let body = state
            .orientation
            .inverse_transform_vector(&state.angular_momentum);
        along_axis.push(body.dot(&omega_body.normalize()));
    }
    (state, along_axis)
}

#[test]
fn torque_free_asymmetric_body_conserves_momentum_and_energy() {
    let moments = Vec3::new(1.0, 2.0, 3.0) * 1e-6;
    let omega = Vec3::new(3.0, 1.0, -2.0);
    let start = {
        let q = UnitQuat::from_euler_angles(0.4, -0.3, 1.2);
        RotationState {
            orientation: q,
            angular_momentum: q.transform_vector(&omega.component_mul(&moments)),
        }
    };
    let (end, _) = spin(moments, omega, 1e-4, 100_000);
    let l0 = start.angular_momentum;
    assert!((end.angular_momentum - l0).norm() <= 1e-8 * l0.norm());
    let (e0, e1) = (start.kinetic_energy(&moments), end.kinetic_energy(&moments));
    assert!(
        (e1 - e0).abs() <= 1e-6 * e0,
        "energy drift {}",
        (e1 - e0) / e0
    );
    assert_relative_eq!(end.orientation.norm(), 1.0, epsilon = 1e-12);
}

#[test]
fn rotation_about_the_intermediate_axis_is_unstable() {
    let moments = Vec3::new(1.0, 2.0, 3.0) * 1e-6;
    let perturbation = 1e-3;
    for (axis, unstable) in [(0, false), (1, true), (2, false)] {
        let mut omega = Vec3::repeat(perturbation);
        omega[axis] = 2.0;
        let (_, along) = spin(moments, omega, 1e-3, 40_000);
        let flipped = along.iter().any(|&c| c < 0.0);
        assert_eq!(
            flipped,
            unstable,
            "axis {axis}: the momentum along the spin axis {} sign",
            if flipped { "changed" } else { "kept its" }
        );
    }
}
