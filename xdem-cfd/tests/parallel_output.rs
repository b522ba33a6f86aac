//! VTK output of a decomposed gas phase (`parallel::output`) on 1–3 in-process ranks: the
//! pieces together hold every cell once with its values to the bit, the `.pvtu` is XML that
//! names the pieces and the arrays, the `.pvd` lists the series, and a bad field or path on
//! one rank fails every rank.

use base64::Engine as _;
use quick_xml::Reader;
use quick_xml::events::Event;
use std::path::{Path, PathBuf};
use xdem_cfd::CfdError;
use xdem_cfd::mesh::{BoxMesh, Mesh};
use xdem_cfd::parallel::{CellDecomposition, LocalMesh, ParallelVtuSeries, write_pvtu};
use xdem_cfd::vtk::CellData;
use xdem_core::Vec3;
use xdem_core::comm::{CommError, Communicator, LocalRanks};

fn block() -> Mesh {
    BoxMesh {
        lengths: Vec3::new(1.0, 0.7, 0.4),
        grading: [1.7, 0.6, 1.3],
        cells: [5, 4, 3],
        ..BoxMesh::default()
    }
    .build()
    .unwrap()
}

fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("xdem-cfd-pvtu-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The values of the binary `DataArray` named `name` in the VTK XML `text`.
fn array(text: &str, name: &str) -> Vec<f64> {
    let key = format!("Name=\"{name}\"");
    let start = text.find(&key).unwrap_or_else(|| panic!("no array {name}"));
    let open = start + text[start..].find('>').unwrap() + 1;
    let close = open + text[open..].find("</DataArray>").unwrap();
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(&text[open..close])
        .unwrap();
    let length = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    assert_eq!(length, bytes.len() - 8, "{name}: block header");
    bytes[8..]
        .chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
        .collect()
}

/// The `Piece Source` and `PDataArray Name` attributes of a parallel file, parsed as XML.
fn pvtu_names(path: &Path) -> (Vec<String>, Vec<String>, String) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut reader = Reader::from_str(&text);
    let (mut pieces, mut arrays, mut root) = (Vec::new(), Vec::new(), String::new());
    loop {
        match reader.read_event().unwrap() {
            Event::Eof => break,
            Event::Start(e) | Event::Empty(e) => {
                let tag = e.name().as_ref().to_string();
                let attribute = |key: &str| {
                    e.attributes()
                        .map(|a| a.unwrap())
                        .find(|a| a.key.as_ref() == key)
                        .map(|a| a.value.to_string())
                };
                match tag.as_str() {
                    "VTKFile" => root = attribute("type").unwrap(),
                    "Piece" => pieces.push(attribute("Source").unwrap()),
                    "PDataArray" => arrays.extend(attribute("Name")),
                    _ => {}
                }
            }
            _ => {}
        }
    }
    (pieces, arrays, root)
}

fn decompositions(mesh: &Mesh) -> Vec<(&'static str, CellDecomposition)> {
    vec![
        (
            "one rank",
            CellDecomposition::simple(mesh, [1, 1, 1]).unwrap(),
        ),
        (
            "simple 2",
            CellDecomposition::simple(mesh, [2, 1, 1]).unwrap(),
        ),
        (
            "hierarchical 3",
            CellDecomposition::hierarchical(mesh, [1, 3, 1], "yxz").unwrap(),
        ),
        (
            "bisection 3",
            CellDecomposition::bisection(mesh, 3).unwrap(),
        ),
    ]
}

#[test]
fn the_pieces_hold_every_cell_once_with_its_values_and_the_pvtu_names_them() {
    let mesh = block();
    for (what, d) in decompositions(&mesh) {
        let dir = scratch(&what.replace(' ', "-"));
        let paths = LocalRanks::run(d.ranks(), |comm| {
            let local = LocalMesh::new(&mesh, &d, comm.rank()).unwrap();
            let cells = local.cell_to_global();
            let id: Vec<f64> = cells.iter().map(|&c| c as f64).collect();
            let u: Vec<Vec3> = cells.iter().map(|&c| mesh.cell_centres()[c]).collect();
            write_pvtu(
                comm,
                &dir,
                "gas",
                &local,
                &[("id", CellData::Scalar(&id)), ("U", CellData::Vector(&u))],
            )
            .unwrap()
        })
        .unwrap();
        let pvtu = dir.join("gas.pvtu");
        assert!(paths.iter().all(|p| p == &pvtu), "{what}");
        let mut seen = vec![0usize; mesh.n_cells()];
        for rank in 0..d.ranks() {
            let text = std::fs::read_to_string(dir.join(format!("gas_{rank}.vtu"))).unwrap();
            let ids = array(&text, "id");
            assert!(
                text.contains(&format!("NumberOfCells=\"{}\"", ids.len())),
                "{what}"
            );
            let u = array(&text, "U");
            let volumes = array(&text, "cellVolume");
            assert_eq!(u.len(), 3 * ids.len(), "{what}");
            for (k, &id) in ids.iter().enumerate() {
                let c = id as usize;
                assert_eq!(d.owner(c), Some(rank), "{what}: cell {c}");
                seen[c] += 1;
                let x = mesh.cell_centres()[c];
                assert_eq!(
                    [u[3 * k], u[3 * k + 1], u[3 * k + 2]].map(f64::to_bits),
                    [x.x, x.y, x.z].map(f64::to_bits),
                    "{what}: cell {c}"
                );
                assert_eq!(volumes[k].to_bits(), mesh.cell_volumes()[c].to_bits());
            }
        }
        assert!(seen.iter().all(|&n| n == 1), "{what}: {seen:?}");
        let (pieces, arrays, root) = pvtu_names(&pvtu);
        assert_eq!(root, "PUnstructuredGrid", "{what}");
        let expected: Vec<String> = (0..d.ranks()).map(|r| format!("gas_{r}.vtu")).collect();
        assert_eq!(pieces, expected, "{what}");
        assert_eq!(arrays, ["id", "U", "cellVolume"], "{what}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn a_series_lists_every_output_in_its_pvd() {
    let mesh = block();
    let d = CellDecomposition::bisection(&mesh, 3).unwrap();
    let dir = scratch("series");
    LocalRanks::run(3, |comm| {
        let local = LocalMesh::new(&mesh, &d, comm.rank()).unwrap();
        let mut series = ParallelVtuSeries::new(dir.join("out"), "gas", comm).unwrap();
        for (i, time) in [0.0, 0.25].into_iter().enumerate() {
            let p = vec![i as f64; local.n_owned()];
            let path = series
                .write(comm, time, &local, &[("p", CellData::Scalar(&p))])
                .unwrap();
            assert_eq!(path, dir.join("out").join(format!("gas_{i:05}.pvtu")));
        }
        assert_eq!(series.pvd_path(), dir.join("out/gas.pvd"));
    })
    .unwrap();
    let pvd = std::fs::read_to_string(dir.join("out/gas.pvd")).unwrap();
    assert!(pvd.contains("file=\"gas_00000.pvtu\""), "{pvd}");
    assert!(pvd.contains("file=\"gas_00001.pvtu\""), "{pvd}");
    let (pieces, _, _) = pvtu_names(&dir.join("out/gas_00001.pvtu"));
    assert_eq!(
        pieces,
        ["gas_00001_0.vtu", "gas_00001_1.vtu", "gas_00001_2.vtu"]
    );
    let text = std::fs::read_to_string(dir.join("out/gas_00001_2.vtu")).unwrap();
    assert!(array(&text, "p").iter().all(|&p| p == 1.0));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Rank 1's error is `Output` naming `needle`; every other rank's is `Comm` from rank 1 with
/// the same message.
fn failed_on_rank_one(outcomes: Vec<xdem_cfd::CfdResult<PathBuf>>, needle: &str) {
    let own = match &outcomes[1] {
        Err(e @ CfdError::Output { path, .. }) => {
            let message = e.to_string();
            assert!(
                path.contains(needle) || message.contains(needle),
                "{message}"
            );
            message
        }
        other => panic!("rank 1: {other:?}"),
    };
    for (rank, outcome) in outcomes.iter().enumerate() {
        if rank == 1 {
            continue;
        }
        match outcome {
            Err(CfdError::Comm(CommError::Remote { rank: 1, message })) => {
                assert_eq!(message, &own)
            }
            other => panic!("rank {rank}: {other:?}"),
        }
    }
}

#[test]
fn a_short_field_or_an_unwritable_folder_on_one_rank_fails_every_rank() {
    let mesh = block();
    let dir = scratch("bad");
    for ranks in [2, 3] {
        let d = CellDecomposition::simple(&mesh, [ranks, 1, 1]).unwrap();
        let outcomes = LocalRanks::run(ranks, |comm| {
            let local = LocalMesh::new(&mesh, &d, comm.rank()).unwrap();
            let short = usize::from(comm.rank() == 1);
            let p = vec![0.0; local.n_owned() - short];
            write_pvtu(comm, &dir, "short", &local, &[("p", CellData::Scalar(&p))])
        })
        .unwrap();
        failed_on_rank_one(outcomes, "field `p` has");
        let missing = dir.join("no-such-folder");
        let outcomes = LocalRanks::run(ranks, |comm| {
            let local = LocalMesh::new(&mesh, &d, comm.rank()).unwrap();
            let p = vec![0.0; local.n_owned()];
            let target = if comm.rank() == 1 { &missing } else { &dir };
            write_pvtu(
                comm,
                target,
                "nowhere",
                &local,
                &[("p", CellData::Scalar(&p))],
            )
        })
        .unwrap();
        failed_on_rank_one(outcomes, "no-such-folder/nowhere_1.vtu");
        // Field names differing between ranks: the same error on every rank, naming the .pvtu.
        let outcomes = LocalRanks::run(ranks, |comm| {
            let local = LocalMesh::new(&mesh, &d, comm.rank()).unwrap();
            let p = vec![0.0; local.n_owned()];
            let name = if comm.rank() == 1 { "q" } else { "p" };
            write_pvtu(comm, &dir, "mixed", &local, &[(name, CellData::Scalar(&p))])
        })
        .unwrap();
        for outcome in outcomes {
            match outcome {
                Err(CfdError::Output { path, reason }) => {
                    assert!(path.ends_with("mixed.pvtu"), "{path}");
                    assert!(reason.contains("rank 1"), "{reason}");
                }
                other => panic!("{other:?}"),
            }
        }
        assert!(!dir.join("mixed.pvtu").exists());
    }
    // A bad series name, on every rank, naming it.
    let outcomes =
        LocalRanks::run(2, |comm| ParallelVtuSeries::new(&dir, "a/b", comm).err()).unwrap();
    for e in outcomes {
        let e = e.unwrap();
        assert!(matches!(e, CfdError::Output { .. }), "{e:?}");
        assert!(e.to_string().contains("`a/b`"), "{e}");
    }
    // A communicator of other ranks than the sub-domain's.
    let d = CellDecomposition::simple(&mesh, [3, 1, 1]).unwrap();
    let outcomes = LocalRanks::run(2, |comm| {
        let local = LocalMesh::new(&mesh, &d, comm.rank()).unwrap();
        write_pvtu(comm, &dir, "wrong", &local, &[]).err()
    })
    .unwrap();
    for e in outcomes {
        assert!(
            matches!(e, Some(CfdError::InvalidDecomposition { ranks: 3, .. })),
            "{e:?}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
