//! The decomposed mesh (issue #20): sub-domains cut from block meshes by every decomposition
//! method on 1–4 ranks hold the global mesh's faces and geometry to the bit, every internal
//! face is internal on one rank or a processor face on two, both sides of a processor patch
//! list the same faces in the same order, and the halo names the right cells.

use xdem_cfd::CfdError;
use xdem_cfd::mesh::{BoxMesh, CyclicTransform, CylinderSector, Mesh, PatchKind};
use xdem_cfd::parallel::{CellDecomposition, HaloExchange, HaloUpdate, LocalMesh};
use xdem_core::CoreError;
use xdem_core::Vec3;
use xdem_core::comm::{CommError, Communicator, LocalRanks};

/// A graded box (so that weights and deltas are not all equal) of `cells` cells.
fn block(cells: [usize; 3]) -> Mesh {
    BoxMesh {
        lengths: Vec3::new(1.0, 0.7, 0.4),
        grading: [1.7, 0.6, 1.3],
        cells,
        ..BoxMesh::default()
    }
    .build()
    .unwrap()
}

fn bits(v: &Vec3) -> [u64; 3] {
    [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
}

fn decompositions(mesh: &Mesh) -> Vec<(String, CellDecomposition)> {
    let mut all = Vec::new();
    for counts in [[2, 1, 1], [1, 3, 1], [2, 2, 1], [1, 2, 2], [1, 1, 4]] {
        all.push((
            format!("simple {counts:?}"),
            CellDecomposition::simple(mesh, counts).unwrap(),
        ));
    }
    for (counts, order) in [([2, 1, 1], "xyz"), ([3, 1, 1], "zyx"), ([2, 1, 2], "zxy")] {
        all.push((
            format!("hierarchical {counts:?} {order}"),
            CellDecomposition::hierarchical(mesh, counts, order).unwrap(),
        ));
    }
    for ranks in [3, 4] {
        all.push((
            format!("bisection {ranks}"),
            CellDecomposition::bisection(mesh, ranks).unwrap(),
        ));
    }
    // Scattered owners: many small processor patches, cells with several neighbour ranks.
    let owners = (0..mesh.n_cells()).map(|c| (c * 7 + c / 5) % 4).collect();
    all.push((
        "manual scattered".into(),
        CellDecomposition::from_owners(mesh, owners, 4).unwrap(),
    ));
    all
}

/// Checks everything the sub-domains of `decomposition` promise; returns them.
fn check(global: &Mesh, decomposition: &CellDecomposition, what: &str) -> Vec<LocalMesh> {
    let ranks = decomposition.ranks();
    let locals: Vec<LocalMesh> = (0..ranks)
        .map(|r| LocalMesh::new(global, decomposition, r).unwrap())
        .collect();
    let n_global_patches = global.patches().len();
    let mut volumes = vec![None; global.n_cells()];
    let mut internal = vec![0usize; global.n_faces()];
    let mut processor = vec![Vec::new(); global.n_faces()];
    let mut boundary = vec![0usize; global.n_faces()];
    for local in &locals {
        let mesh = local.mesh();
        assert_eq!(mesh.n_cells(), local.n_owned());
        assert_eq!(local.cell_to_global(), decomposition.cells_of(local.rank()));
        for (l, &g) in local.cell_to_global().iter().enumerate() {
            assert_eq!(
                mesh.cell_volumes()[l].to_bits(),
                global.cell_volumes()[g].to_bits()
            );
            assert_eq!(
                bits(&mesh.cell_centres()[l]),
                bits(&global.cell_centres()[g])
            );
            assert!(volumes[g].replace(mesh.cell_volumes()[l]).is_none());
        }
        for (l, (&g, &flipped)) in local
            .face_to_global()
            .iter()
            .zip(local.face_flipped())
            .enumerate()
        {
            let sign = if flipped { -1.0 } else { 1.0 };
            assert_eq!(
                bits(&mesh.face_centres()[l]),
                bits(&global.face_centres()[g])
            );
            let through = local
                .processor_patches()
                .iter()
                .find(|p| p.faces().contains(&l))
                .and_then(|p| p.through);
            if let Some(p) = through {
                // A cyclic face cut by the decomposition: the coupled geometry across it.
                let coupling = global.cyclic(p).unwrap();
                let i = g - global.patches()[p].start;
                assert!(!flipped);
                assert_eq!(bits(&mesh.face_areas()[l]), bits(&global.face_areas()[g]));
                assert_eq!(mesh.weights()[l].to_bits(), coupling.weights[i].to_bits());
                assert_eq!(
                    mesh.non_orth_delta_coeffs()[l].to_bits(),
                    coupling.delta_coeffs[i].to_bits()
                );
                assert_eq!(local.cell_to_global()[mesh.owner()[l]], global.owner()[g]);
                boundary[g] += 1;
                continue;
            }
            assert_eq!(
                bits(&mesh.face_areas()[l]),
                bits(&(sign * global.face_areas()[g]))
            );
            let w = global.weights()[g];
            let w = if flipped { 1.0 - w } else { w };
            assert_eq!(mesh.weights()[l].to_bits(), w.to_bits(), "{what}: face {g}");
            assert_eq!(
                mesh.delta_coeffs()[l].to_bits(),
                global.delta_coeffs()[g].to_bits()
            );
            assert_eq!(
                mesh.non_orth_delta_coeffs()[l].to_bits(),
                global.non_orth_delta_coeffs()[g].to_bits()
            );
            assert_eq!(
                bits(&mesh.non_orth_correction()[l]),
                bits(&(sign * global.non_orth_correction()[g]))
            );
            // The point loop is the global one, reversed (first point kept) where flipped.
            let mut points: Vec<usize> = mesh.faces()[l]
                .iter()
                .map(|&p| local.point_to_global()[p])
                .collect();
            if flipped {
                points[1..].reverse();
            }
            assert_eq!(points, global.faces()[g]);
            let own = local.cell_to_global()[mesh.owner()[l]];
            if l < mesh.n_internal_faces() {
                assert!(!flipped);
                assert_eq!(own, global.owner()[g]);
                let other = local.cell_to_global()[mesh.neighbour()[l]];
                assert_eq!(other, global.neighbour()[g]);
                internal[g] += 1;
            } else {
                let patch = mesh.patches().iter().position(|p| p.faces().contains(&l));
                let patch = patch.unwrap();
                if patch < n_global_patches {
                    assert!(!flipped);
                    assert_eq!(own, global.owner()[g]);
                    let global_patch = &global.patches()[patch];
                    assert!(global_patch.faces().contains(&g));
                    assert_eq!(mesh.patches()[patch].name, global_patch.name);
                    boundary[g] += 1;
                } else {
                    let expected = if flipped {
                        global.neighbour()[g]
                    } else {
                        global.owner()[g]
                    };
                    assert_eq!(own, expected);
                    processor[g].push((local.rank(), flipped));
                }
            }
        }
        // Processor patches pair up face by face, in the same order on both sides.
        let mut slot = 0;
        for patch in local.processor_patches() {
            assert_eq!(patch.halo_start, slot);
            slot += patch.size;
        }
        for r in local.neighbour_ranks() {
            let other = &locals[r];
            let mine: Vec<_> = local
                .processor_patches()
                .iter()
                .filter(|p| p.neighbour_rank == r)
                .collect();
            let back: Vec<_> = other
                .processor_patches()
                .iter()
                .filter(|p| p.neighbour_rank == local.rank())
                .collect();
            assert_eq!(mine.len(), back.len(), "{what}");
            for (patch, back) in mine.into_iter().zip(back) {
                let name = &mesh.patches()[patch.patch].name;
                let expected = format!("procBoundary{}to{r}", local.rank());
                let ours = &local.face_to_global()[patch.faces()];
                let theirs = &other.face_to_global()[back.faces()];
                match patch.through {
                    None => {
                        assert_eq!(name, &expected);
                        assert_eq!(ours, theirs, "{what}");
                        assert!(ours.windows(2).all(|w| w[0] < w[1]));
                        for (a, b) in patch.faces().zip(back.faces()) {
                            assert_ne!(local.face_flipped()[a], other.face_flipped()[b]);
                        }
                    }
                    Some(p) => {
                        let cyclic = &global.patches()[p];
                        assert_eq!(name, &format!("{expected}through{}", cyclic.name));
                        let partner = global.patches()[back.through.unwrap()].clone();
                        let PatchKind::Cyclic {
                            neighbour_patch, ..
                        } = &cyclic.kind
                        else {
                            panic!("{what}: `{}` is not cyclic", cyclic.name)
                        };
                        assert_eq!(neighbour_patch, &partner.name);
                        let ours: Vec<usize> = ours.iter().map(|f| f - cyclic.start).collect();
                        let theirs: Vec<usize> = theirs.iter().map(|f| f - partner.start).collect();
                        assert_eq!(ours, theirs, "{what}");
                    }
                }
            }
        }
        assert_eq!(slot, local.halo_len());
        for (s, h) in local.halo().iter().enumerate() {
            let patch = local
                .processor_patches()
                .iter()
                .find(|p| p.slots().contains(&s))
                .unwrap();
            assert_eq!(h.rank, patch.neighbour_rank);
            assert_eq!(h.face, patch.start + (s - patch.halo_start));
            assert_eq!(mesh.owner()[h.face], h.own_cell);
            let g = local.face_to_global()[h.face];
            let (across, centre) = match patch.through {
                Some(p) => {
                    let i = g - global.patches()[p].start;
                    let across = global.cyclic(p).unwrap().neighbour_cells[i];
                    let PatchKind::Cyclic { transform, .. } = &global.patches()[p].kind else {
                        panic!("not cyclic")
                    };
                    assert_eq!(h.rotation.is_some(), !global.cyclic(p).unwrap().is_identity);
                    let centre = transform.apply_to_point(global.cell_centres()[across]);
                    (across, centre)
                }
                None => {
                    let across = if local.face_flipped()[h.face] {
                        global.owner()[g]
                    } else {
                        global.neighbour()[g]
                    };
                    assert!(h.rotation.is_none());
                    (across, global.cell_centres()[across])
                }
            };
            assert_eq!(h.global_cell, across);
            assert_eq!(locals[h.rank].cell_to_global()[h.remote_cell], across);
            assert_eq!(bits(&h.centre), bits(&centre));
            assert_eq!(h.volume.to_bits(), global.cell_volumes()[across].to_bits());
        }
    }
    // Σ volumes over the ranks, in global cell order, is the global volume to the bit.
    let total: f64 = volumes.iter().map(|v| v.unwrap()).sum();
    assert_eq!(total.to_bits(), global.total_volume().to_bits(), "{what}");
    let mut processor_faces = 0;
    for f in 0..global.n_faces() {
        if f < global.n_internal_faces() {
            let p = &processor[f];
            match (internal[f], p.len()) {
                (1, 0) => {}
                (0, 2) => {
                    processor_faces += 1;
                    assert_ne!(p[0].0, p[1].0);
                    assert_ne!(p[0].1, p[1].1);
                }
                other => panic!("{what}: internal face {f} seen as {other:?}"),
            }
            assert_eq!(boundary[f], 0);
        } else {
            assert_eq!((boundary[f], internal[f]), (1, 0), "{what}: face {f}");
            assert!(processor[f].is_empty());
        }
    }
    assert_eq!(processor_faces, decomposition.processor_faces(), "{what}");
    locals
}

#[test]
fn block_meshes_decomposed_two_to_four_ways_keep_every_face_and_its_geometry() {
    let mesh = block([6, 5, 4]);
    for (what, d) in decompositions(&mesh) {
        let locals = check(&mesh, &d, &what);
        assert!(locals.iter().all(|l| l.halo_len() > 0), "{what}");
    }
}

#[test]
fn one_rank_is_the_global_mesh_itself() {
    let mesh = block([4, 3, 2]);
    let d = CellDecomposition::from_owners(&mesh, vec![0; mesh.n_cells()], 1).unwrap();
    let local = &check(&mesh, &d, "one rank")[0];
    let m = local.mesh();
    assert_eq!(m.points(), mesh.points());
    assert_eq!(m.faces(), mesh.faces());
    assert_eq!(m.owner(), mesh.owner());
    assert_eq!(m.neighbour(), mesh.neighbour());
    assert_eq!(m.patches(), mesh.patches());
    assert_eq!(local.halo_len(), 0);
    assert!(local.processor_patches().is_empty());
    let same = |a: &[f64], b: &[f64]| {
        a.iter()
            .map(|x| x.to_bits())
            .eq(b.iter().map(|x| x.to_bits()))
    };
    let same3 = |a: &[Vec3], b: &[Vec3]| a.iter().map(bits).eq(b.iter().map(bits));
    assert!(same(m.cell_volumes(), mesh.cell_volumes()));
    assert!(same(m.weights(), mesh.weights()));
    assert!(same(m.delta_coeffs(), mesh.delta_coeffs()));
    assert!(same(m.face_area_magnitudes(), mesh.face_area_magnitudes()));
    assert!(same3(m.cell_centres(), mesh.cell_centres()));
    assert!(same3(m.face_areas(), mesh.face_areas()));
    assert!(same3(m.non_orth_correction(), mesh.non_orth_correction()));
}

/// Checks the cyclic couplings of every sub-domain against the global ones, to the bit;
/// returns the number of cyclic patches.
fn check_cyclic_couplings(mesh: &Mesh, locals: &[LocalMesh]) -> usize {
    let cyclic: Vec<usize> = (0..mesh.patches().len())
        .filter(|&p| mesh.cyclic(p).is_some())
        .collect();
    for &p in &cyclic {
        let global = mesh.cyclic(p).unwrap();
        for local in locals {
            let m = local.mesh();
            let coupling = m.cyclic(p).unwrap();
            assert_eq!(coupling.weights.len(), m.patches()[p].size);
            assert_eq!(coupling.rotation, global.rotation);
            for (i, f) in m.patches()[p].faces().enumerate() {
                let k = local.face_to_global()[f] - mesh.patches()[p].start;
                assert_eq!(coupling.weights[i].to_bits(), global.weights[k].to_bits());
                assert_eq!(
                    coupling.delta_coeffs[i].to_bits(),
                    global.delta_coeffs[k].to_bits()
                );
                assert_eq!(bits(&coupling.delta[i]), bits(&global.delta[k]));
                let far = local.cell_to_global()[coupling.neighbour_cells[i]];
                assert_eq!(far, global.neighbour_cells[k]);
            }
        }
    }
    cyclic.len()
}

/// Runs the scalar and vector halo exchanges of `locals` and checks every slot: the owner's
/// value, vectors rotated across a rotational cyclic; returns the largest distance between a
/// halo cell centre seen from this side and the far centre as exchanged (zero for a field
/// that turns with the mesh, as positions about the rotation axis do).
fn exchange_checks(mesh: &Mesh, locals: &[LocalMesh], what: &str) -> f64 {
    let results = LocalRanks::run(locals.len(), |comm| {
        let local = &locals[comm.rank()];
        let exchange = HaloExchange::new(local, comm).unwrap();
        let cells = local.cell_to_global();
        let owned: Vec<f64> = cells.iter().map(|&c| value(mesh, c)).collect();
        let mut halo = vec![0.0; local.halo_len()];
        exchange.update(&owned, &mut halo).unwrap();
        for (slot, h) in local.halo().iter().zip(&halo) {
            assert_eq!(
                h.to_bits(),
                value(mesh, slot.global_cell).to_bits(),
                "{what}"
            );
        }
        let owned: Vec<Vec3> = cells.iter().map(|&c| mesh.cell_centres()[c]).collect();
        let mut halo = vec![Vec3::zeros(); local.halo_len()];
        exchange.update_vectors(&owned, &mut halo).unwrap();
        let mut worst: f64 = 0.0;
        for (slot, h) in local.halo().iter().zip(&halo) {
            let far = mesh.cell_centres()[slot.global_cell];
            assert_eq!(
                bits(h),
                bits(&slot.rotation.map_or(far, |r| r * far)),
                "{what}"
            );
            if slot.rotation.is_some() {
                worst = worst.max((h - slot.centre).norm());
            }
        }
        worst
    })
    .unwrap();
    results.into_iter().fold(0.0, f64::max)
}

#[test]
fn a_cylinder_sector_with_rotational_cyclics_decomposed_every_way() {
    // Non-orthogonal O-grid cells, an inlet patch, rotational cyclic sides.
    let mesh = CylinderSector::paper_geometry_1().build().unwrap();
    let layered = |ranks: usize| {
        CellDecomposition::from_regions(&mesh, ranks, |_, x| {
            ((x.z / 0.300 * ranks as f64) as usize).min(ranks - 1)
        })
        .unwrap()
    };
    assert!(mesh.non_orth_correction().iter().any(|k| k.norm() > 1e-3));
    // Along the axis the cyclic pairs stay on one rank; across the angle (x, y, bisection)
    // they are cut and become processorCyclic patches.
    let all = [
        (
            "hierarchical z 2",
            CellDecomposition::hierarchical(&mesh, [1, 1, 2], "zxy").unwrap(),
            false,
        ),
        (
            "simple z 3",
            CellDecomposition::simple(&mesh, [1, 1, 3]).unwrap(),
            false,
        ),
        ("regions z 4", layered(4), false),
        (
            "simple x 2",
            CellDecomposition::simple(&mesh, [2, 1, 1]).unwrap(),
            true,
        ),
        (
            "simple xy 4",
            CellDecomposition::simple(&mesh, [2, 2, 1]).unwrap(),
            true,
        ),
        (
            "bisection 3",
            CellDecomposition::bisection(&mesh, 3).unwrap(),
            true,
        ),
    ];
    for (what, d, cut) in all {
        let locals = check(&mesh, &d, what);
        assert_eq!(check_cyclic_couplings(&mesh, &locals), 2);
        let through = locals
            .iter()
            .flat_map(|l| l.processor_patches())
            .filter(|p| p.through.is_some())
            .count();
        assert_eq!(through > 0, cut, "{what}");
        let turned = exchange_checks(&mesh, &locals, what);
        assert!(turned < 1e-15, "{what}: {turned}");
    }
}

/// A box periodic in x (patches `left`/`right`), walls elsewhere.
fn periodic_box() -> Mesh {
    let cyclic = |partner: &str, dx: f64| PatchKind::Cyclic {
        neighbour_patch: partner.into(),
        transform: CyclicTransform::Translation(Vec3::new(dx, 0.0, 0.0)),
    };
    let mut b = BoxMesh {
        cells: [4, 4, 2],
        grading: [1.0, 1.4, 1.0],
        ..BoxMesh::default()
    };
    b.sides[0] = ("left".into(), cyclic("right", -1.0));
    b.sides[1] = ("right".into(), cyclic("left", 1.0));
    b.build().unwrap()
}

#[test]
fn periodic_pairs_keep_their_coupling_on_one_rank_and_across_two() {
    let mesh = periodic_box();
    // Cut along y: every left face and its right partner stay together.
    let d = CellDecomposition::simple(&mesh, [1, 2, 1]).unwrap();
    let locals = check(&mesh, &d, "periodic, cut along y");
    assert_eq!(check_cyclic_couplings(&mesh, &locals), 2);
    exchange_checks(&mesh, &locals, "periodic, cut along y");
    // Cut along x: the pairs end on ranks 0 and 1, coupled through processorCyclic patches.
    for counts in [[2, 1, 1], [4, 1, 1], [2, 2, 1]] {
        let what = format!("periodic {counts:?}");
        let d = CellDecomposition::simple(&mesh, counts).unwrap();
        let locals = check(&mesh, &d, &what);
        let names: Vec<&str> = locals[0]
            .processor_patches()
            .iter()
            .map(|p| locals[0].mesh().patches()[p.patch].name.as_str())
            .collect();
        assert!(names.contains(&"procBoundary0to1"), "{names:?}");
        let last = counts[0] - 1;
        assert!(
            names.contains(&format!("procBoundary0to{last}throughleft").as_str()),
            "{names:?}"
        );
        exchange_checks(&mesh, &locals, &what);
    }
    // A checkerboard: each rank holds part of both sides, so each has two processorCyclic
    // patches to the other, which pair up crosswise (left here with right there).
    let d =
        CellDecomposition::from_regions(&mesh, 2, |_, x| usize::from((x.x < 0.5) != (x.y < 0.5)))
            .unwrap();
    let locals = check(&mesh, &d, "periodic checkerboard");
    for local in &locals {
        let through: Vec<Option<usize>> = local
            .processor_patches()
            .iter()
            .map(|p| p.through)
            .collect();
        assert_eq!(through.len(), 3, "{through:?}");
    }
    exchange_checks(&mesh, &locals, "periodic checkerboard");
    // Two ranks, each holding one side: the two processorCyclic patches pair up crosswise.
    let d = CellDecomposition::simple(&mesh, [2, 1, 1]).unwrap();
    let rank1 = LocalMesh::new(&mesh, &d, 1).unwrap();
    let names: Vec<&str> = rank1
        .mesh()
        .patches()
        .iter()
        .map(|p| p.name.as_str())
        .collect();
    assert!(names.contains(&"procBoundary1to0throughright"), "{names:?}");
}

#[test]
fn a_rank_beyond_the_decomposition_or_another_mesh_is_refused() {
    let mesh = block([4, 2, 1]);
    let d = CellDecomposition::simple(&mesh, [2, 1, 1]).unwrap();
    match LocalMesh::new(&mesh, &d, 2).unwrap_err() {
        CfdError::InvalidDecomposition { ranks, reason } => {
            assert_eq!(ranks, 2);
            assert!(reason.contains("rank 2"), "{reason}");
        }
        other => panic!("unexpected {other}"),
    }
    let other = block([4, 3, 1]);
    let error = LocalMesh::new(&other, &d, 0).unwrap_err();
    assert!(matches!(
        error,
        CfdError::Core(xdem_core::CoreError::LengthMismatch {
            expected: 12,
            actual: 8,
            ..
        })
    ));
}

/// The value every test field takes in global cell `cell`: distinct per cell, not an integer.
fn value(mesh: &Mesh, cell: usize) -> f64 {
    cell as f64 + mesh.cell_centres()[cell].x.sqrt()
}

#[test]
fn the_halo_exchange_brings_the_owners_values_on_two_to_four_ranks() {
    let mesh = block([6, 5, 4]);
    let mut all = decompositions(&mesh);
    all.push((
        "one rank".into(),
        CellDecomposition::simple(&mesh, [1, 1, 1]).unwrap(),
    ));
    for (what, d) in all {
        let results = LocalRanks::run(d.ranks(), |comm| -> xdem_cfd::CfdResult<()> {
            let local = LocalMesh::new(&mesh, &d, comm.rank())?;
            let exchange = HaloExchange::new(&local, comm)?;
            assert_eq!(exchange.halo_len(), local.halo_len());
            let cells = local.cell_to_global();
            let owned: Vec<f64> = cells.iter().map(|&c| value(&mesh, c)).collect();
            let mut halo = vec![f64::NAN; local.halo_len()];
            exchange.update(&owned, &mut halo)?;
            for (h, slot) in halo.iter().zip(local.halo()) {
                assert_eq!(h.to_bits(), value(&mesh, slot.global_cell).to_bits());
            }
            let owned: Vec<Vec3> = cells.iter().map(|&c| mesh.cell_centres()[c]).collect();
            let mut halo = vec![Vec3::repeat(f64::NAN); local.halo_len()];
            exchange.update_vectors(&owned, &mut halo)?;
            for (h, slot) in halo.iter().zip(local.halo()) {
                let far = mesh.cell_centres()[slot.global_cell];
                assert_eq!(bits(h), bits(&slot.rotation.map_or(far, |r| r * far)));
            }
            Ok(())
        })
        .unwrap();
        for r in results {
            r.unwrap_or_else(|e| panic!("{what}: {e}"));
        }
    }
}

#[test]
fn a_wrong_length_on_one_rank_fails_every_rank() {
    let mesh = block([6, 5, 4]);
    for ranks in [2, 3, 4] {
        let d = CellDecomposition::hierarchical(&mesh, [ranks, 1, 1], "xyz").unwrap();
        let results = LocalRanks::run(ranks, |comm| {
            let local = LocalMesh::new(&mesh, &d, comm.rank()).unwrap();
            let exchange = HaloExchange::new(&local, comm).unwrap();
            let short = usize::from(comm.rank() == 1);
            let owned = vec![0.0; local.n_owned() - short];
            let mut halo = vec![0.0; local.halo_len()];
            let scalar = exchange.update(&owned, &mut halo).unwrap_err();
            let owned = vec![Vec3::zeros(); local.n_owned()];
            let mut halo = vec![Vec3::zeros(); local.halo_len() + short];
            let vector = exchange.update_vectors(&owned, &mut halo).unwrap_err();
            // Still usable afterwards: every rank took the same path.
            let owned = vec![1.0; local.n_owned()];
            let mut halo = vec![0.0; local.halo_len()];
            exchange.update(&owned, &mut halo).unwrap();
            assert!(halo.iter().all(|&h| h == 1.0));
            (scalar, vector, local.n_owned(), local.halo_len())
        })
        .unwrap();
        for (rank, (scalar, vector, owned, halo)) in results.into_iter().enumerate() {
            if rank == 1 {
                match scalar {
                    CfdError::Core(CoreError::LengthMismatch {
                        name,
                        expected,
                        actual,
                    }) => {
                        assert!(name.starts_with("owned"));
                        assert_eq!((expected, actual), (owned, owned - 1));
                    }
                    other => panic!("unexpected {other}"),
                }
                assert!(vector.to_string().contains(&format!("got {}", halo + 1)));
            } else {
                for e in [scalar, vector] {
                    match e {
                        CfdError::Comm(CommError::Remote { rank, message }) => {
                            assert_eq!(rank, 1);
                            assert!(message.contains("length mismatch"), "{message}");
                        }
                        other => panic!("unexpected {other}"),
                    }
                }
            }
        }
    }
}

#[test]
fn a_communicator_of_other_ranks_is_refused_on_every_rank() {
    let mesh = block([4, 2, 1]);
    let d = CellDecomposition::simple(&mesh, [2, 1, 1]).unwrap();
    let results = LocalRanks::run(3, |comm| {
        let local = LocalMesh::new(&mesh, &d, comm.rank().min(1)).unwrap();
        HaloExchange::new(&local, comm).map(|_| ()).unwrap_err()
    })
    .unwrap();
    for error in results {
        assert!(error.to_string().contains("3 ranks"), "{error}");
    }
}

/// Writes the sub-domains of `d` as `decomposePar` lays them out: `processor<N>/constant/
/// polyMesh` with the three addressing files.
fn write_decomposed(case: &std::path::Path, mesh: &Mesh, d: &CellDecomposition) {
    use std::fmt::Write as _;
    use xdem_cfd::mesh::polymesh::{write_label_list, write_polymesh};
    for rank in 0..d.ranks() {
        let local = LocalMesh::new(mesh, d, rank).unwrap();
        let dir = case.join(format!("processor{rank}/constant/polyMesh"));
        write_polymesh(local.mesh(), &dir).unwrap();
        // Processor patches as decomposePar writes them.
        let boundary = dir.join("boundary");
        let mut text = std::fs::read_to_string(&boundary).unwrap();
        for patch in local.processor_patches() {
            let name = &local.mesh().patches()[patch.patch].name;
            let (kind, refer) = match patch.through {
                Some(p) => (
                    "processorCyclic",
                    format!("\n        referPatch      {};", mesh.patches()[p].name),
                ),
                None => ("processor", String::new()),
            };
            text = text.replace(
                &format!("{name}\n    {{\n        type            patch;"),
                &format!(
                    "{name}\n    {{\n        type            {kind};\n        inGroups        \
                     List<word> 1({kind});\n        matchTolerance  0.0001;\n        \
                     transform       unknown;\n        myProcNo        {rank};\n        \
                     neighbProcNo    {};{refer}",
                    patch.neighbour_rank
                ),
            );
        }

        assert_eq!(
            text.matches("type            processor").count(),
            local.processor_patches().len()
        );
        std::fs::write(&boundary, text).unwrap();
        let at = "constant/polyMesh";
        write_label_list(dir.join("cellProcAddressing"), at, local.cell_to_global()).unwrap();
        write_label_list(dir.join("pointProcAddressing"), at, local.point_to_global()).unwrap();
        let mut s = format!(
            "FoamFile {{ class labelList; }}\n{}\n(\n",
            local.face_to_global().len()
        );
        for (&f, &flipped) in local.face_to_global().iter().zip(local.face_flipped()) {
            let label = f as i64 + 1;
            let _ = writeln!(s, "{}", if flipped { -label } else { label });
        }
        s.push_str(")\n");
        std::fs::write(dir.join("faceProcAddressing"), s).unwrap();
    }
}

#[test]
fn a_decomposed_case_reads_back_into_the_global_mesh_and_its_decomposition() {
    let case = std::env::temp_dir().join(format!("meshpart-case-{}", std::process::id()));
    let periodic = periodic_box();
    let block = block([5, 4, 3]);
    let cases = [
        (
            &block,
            CellDecomposition::hierarchical(&block, [3, 1, 1], "yxz").unwrap(),
        ),
        (&block, decompositions(&block).pop().unwrap().1),
        (
            &periodic,
            CellDecomposition::simple(&periodic, [1, 2, 2]).unwrap(),
        ),
        (
            &periodic,
            CellDecomposition::simple(&periodic, [2, 2, 1]).unwrap(),
        ),
    ];
    for (mesh, d) in cases {
        let _ = std::fs::remove_dir_all(&case);
        write_decomposed(&case, mesh, &d);
        let (read, decomposition) = xdem_cfd::parallel::read_decomposed_case(&case).unwrap();
        assert_eq!(decomposition, d);
        assert_eq!(read.points(), mesh.points());
        assert_eq!(read.faces(), mesh.faces());
        assert_eq!(read.owner(), mesh.owner());
        assert_eq!(read.neighbour(), mesh.neighbour());
        assert_eq!(read.patches(), mesh.patches());
        assert_eq!(read.total_volume().to_bits(), mesh.total_volume().to_bits());
    }
    // A cell claimed by two processors is named.
    let cells = case.join("processor1/constant/polyMesh/cellProcAddressing");
    let mut labels = xdem_cfd::mesh::polymesh::read_label_list(&cells).unwrap();
    labels[0] = 0;
    xdem_cfd::mesh::polymesh::write_label_list(&cells, "constant/polyMesh", &labels).unwrap();
    let error = xdem_cfd::parallel::read_decomposed_case(&case).unwrap_err();
    assert!(matches!(error, CfdError::MeshFile { .. }));
    assert!(
        error.to_string().contains("cell 0 is on two ranks"),
        "{error}"
    );
    std::fs::remove_dir_all(&case).unwrap();
    let error = xdem_cfd::parallel::read_decomposed_case(&case).unwrap_err();
    assert!(error.to_string().contains("processor0"), "{error}");
}

#[test]
fn the_serial_communicator_exchanges_nothing() {
    let mesh = block([3, 2, 2]);
    let d = CellDecomposition::simple(&mesh, [1, 1, 1]).unwrap();
    let local = LocalMesh::new(&mesh, &d, 0).unwrap();
    let exchange = HaloExchange::new(&local, &xdem_core::comm::SingleRank).unwrap();
    let mut halo: Vec<f64> = Vec::new();
    exchange
        .update(&vec![1.0; mesh.n_cells()], &mut halo)
        .unwrap();
    let error = exchange.update(&[1.0], &mut halo).unwrap_err();
    assert!(error.to_string().contains("expected 12, got 1"), "{error}");
}
