//! Property tests of the void fraction: the divided method (with and without smoothing) conserves
//! the total solid volume to round-off for any set of spheres, including spheres poking through
//! walls and spheres straddling a cyclic seam; every located particle lies in its cell.

use proptest::prelude::*;
use xdem_cfd::mesh::block::BoxMesh;
use xdem_cfd::mesh::{CyclicTransform, Mesh, PatchKind};
use xdem_core::Vec3;
use xdem_coupling::location::{CellLocator, LocatorParams};
use xdem_coupling::void_fraction::{
    VoidFractionMethod, VoidFractionParams, compute_void_fraction, sphere_volume,
};

fn mesh() -> Mesh {
    let mut b = BoxMesh {
        lengths: Vec3::new(1.0, 0.6, 0.5),
        cells: [7, 5, 4],
        grading: [2.0, 1.0, 0.7],
        ..BoxMesh::default()
    };
    b.sides[0] = (
        "left".into(),
        PatchKind::Cyclic {
            neighbour_patch: "right".into(),
            transform: CyclicTransform::Translation(Vec3::new(-1.0, 0.0, 0.0)),
        },
    );
    b.sides[1] = (
        "right".into(),
        PatchKind::Cyclic {
            neighbour_patch: "left".into(),
            transform: CyclicTransform::Translation(Vec3::new(1.0, 0.0, 0.0)),
        },
    );
    b.build().unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, .. ProptestConfig::default() })]

    #[test]
    fn solid_volume_is_conserved(
        spheres in prop::collection::vec(
            ((0.0f64..1.0, 0.0f64..0.6, 0.0f64..0.5), 0.01f64..0.06),
            1..40,
        ),
        smoothing in prop::sample::select(vec![0.0, 0.05, 0.12]),
        centre in any::<bool>(),
    ) {
        let mesh = mesh();
        let locator = CellLocator::new(&mesh, LocatorParams::default()).unwrap();
        let centres: Vec<Vec3> = spheres.iter().map(|((x, y, z), _)| Vec3::new(*x, *y, *z)).collect();
        let radii: Vec<f64> = spheres.iter().map(|(_, r)| *r).collect();
        let ids: Vec<u64> = (0..centres.len() as u64).collect();
        let mut located = Vec::new();
        locator.locate_all(&mesh, &centres, &ids, &[], &mut located).unwrap();
        for l in &located {
            prop_assert!(mesh.cell_contains(l.cell, l.point));
        }
        let params = VoidFractionParams {
            method: if centre { VoidFractionMethod::Centre } else { VoidFractionMethod::divided() },
            smoothing_length: smoothing,
            minimum_cell_to_particle_volume: Some(0.0),
            minimum_gas_volume_fraction: 1e-9,
            ..VoidFractionParams::default()
        };
        let field = compute_void_fraction(&mesh, &locator, &params, &radii, &ids, &located).unwrap();
        let total: f64 = radii.iter().map(|&r| sphere_volume(r)).sum();
        let error = (field.total_solid_volume() - total).abs() / total;
        prop_assert!(error < 1e-12, "relative error {error:e}");
        for p in 0..radii.len() {
            let w: f64 = field.weights_of(p).map(|(_, w)| w).sum();
            prop_assert!((w - 1.0).abs() < 1e-14);
        }
        prop_assert!(field.solid_volume.iter().all(|&v| v >= 0.0));
    }
}
