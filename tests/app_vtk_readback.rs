//! Reads the VTK files written by `xdem_app::vtk` back with an independent reader — a plain XML
//! parse (roxmltree) and a base64 decode following the VTK XML file-format specification — and
//! checks types, counts and every value; then the `.pvd` collections; then the command-line
//! errors of `xdem_app::options`.

use base64::Engine as _;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use xdem::cfd::mesh::block::BoxMesh;
use xdem::cfd::vtk::CellData;
use xdem::core::{Real, Vec3};
use xdem::dynamics::MaterialId;
use xdem_app::vtk::{GasSeries, ParticleFields, ParticleSeries};
use xdem_app::{CaseSpec, RunArgs};

fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("xdem-app-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// One decoded `DataArray`: its type name, components and values (integers widened to f64
/// only where exact; ids are kept as u64).
#[derive(Debug, Clone, PartialEq)]
struct Array {
    scalar_type: String,
    components: usize,
    floats: Vec<f64>,
    unsigned: Vec<u64>,
}

/// Decodes a `DataArray` element per the VTK XML format: `format="ascii"` is whitespace-
/// separated text; `format="binary"` is base64 of a header (one `header_type` integer,
/// UInt32 if absent, giving the byte count) followed by the raw values in `byte_order`.
fn decode(node: roxmltree::Node, header_type: &str, little_endian: bool) -> Array {
    let scalar_type = node.attribute("type").expect("DataArray type").to_string();
    let components: usize = node
        .attribute("NumberOfComponents")
        .unwrap_or("1")
        .parse()
        .unwrap();
    let text = node.text().unwrap_or("").trim();
    let format = node.attribute("format").expect("DataArray format");
    let size = match scalar_type.as_str() {
        "Float64" | "UInt64" | "Int64" => 8,
        "Float32" | "UInt32" | "Int32" => 4,
        "UInt8" | "Int8" => 1,
        other => panic!("unexpected type {other}"),
    };
    let mut floats = Vec::new();
    let mut unsigned = Vec::new();
    match format {
        "ascii" => {
            for word in text.split_whitespace() {
                match scalar_type.as_str() {
                    "Float64" | "Float32" => floats.push(word.parse().unwrap()),
                    _ => unsigned.push(word.parse().unwrap()),
                }
            }
        }
        "binary" => {
            let bytes = base64::engine::general_purpose::STANDARD
                .decode(text)
                .expect("valid base64");
            let header = if header_type == "UInt64" { 8 } else { 4 };
            let word = |b: &[u8]| -> u64 {
                let mut buf = [0u8; 8];
                if little_endian {
                    buf[..b.len()].copy_from_slice(b);
                    u64::from_le_bytes(buf)
                } else {
                    buf[8 - b.len()..].copy_from_slice(b);
                    u64::from_be_bytes(buf)
                }
            };
            let count = word(&bytes[..header]) as usize;
            let body = &bytes[header..];
            assert_eq!(count, body.len(), "header byte count");
            for chunk in body.chunks_exact(size) {
                let bits = word(chunk);
                match scalar_type.as_str() {
                    "Float64" => floats.push(f64::from_bits(bits)),
                    "Float32" => floats.push(f32::from_bits(bits as u32) as f64),
                    _ => unsigned.push(bits),
                }
            }
        }
        other => panic!("unexpected DataArray format {other}"),
    }
    Array {
        scalar_type,
        components,
        floats,
        unsigned,
    }
}

/// A parsed VTK XML file: the piece's attributes and its arrays by section and name.
struct VtkXml {
    file_type: String,
    piece: BTreeMap<String, String>,
    arrays: BTreeMap<(String, String), Array>,
}

fn read_vtk_xml(path: &Path) -> VtkXml {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("well-formed XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "VTKFile");
    let file_type = root.attribute("type").unwrap().to_string();
    let header_type = root.attribute("header_type").unwrap_or("UInt32");
    let little = root.attribute("byte_order").unwrap_or("LittleEndian") == "LittleEndian";
    let piece_node = root
        .descendants()
        .find(|n| n.has_tag_name("Piece"))
        .expect("a Piece");
    let piece = piece_node
        .attributes()
        .map(|a| (a.name().to_string(), a.value().to_string()))
        .collect();
    let mut arrays = BTreeMap::new();
    for section in piece_node.children().filter(|n| n.is_element()) {
        for array in section.children().filter(|n| n.has_tag_name("DataArray")) {
            let name = array.attribute("Name").unwrap_or("").to_string();
            let key = (section.tag_name().name().to_string(), name);
            arrays.insert(key, decode(array, header_type, little));
        }
    }
    VtkXml {
        file_type,
        piece,
        arrays,
    }
}

/// The (time, file) entries of a `.pvd`, read with the XML parser.
fn read_collection(path: &Path) -> Vec<(f64, String)> {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("well-formed pvd");
    assert_eq!(doc.root_element().attribute("type"), Some("Collection"));
    doc.descendants()
        .filter(|n| n.has_tag_name("DataSet"))
        .map(|n| {
            (
                n.attribute("timestep").unwrap().parse().unwrap(),
                n.attribute("file").unwrap().to_string(),
            )
        })
        .collect()
}

fn flat(v: &[Vec3]) -> Vec<f64> {
    v.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

#[test]
fn particle_series_reads_back_exactly() {
    let dir = scratch("particles");
    let n = 37;
    let times = [0.0, 0.1, 0.25];
    let mut series = ParticleSeries::new(&dir, "particles").unwrap();
    let mut written = Vec::new();
    for (frame, &time) in times.iter().enumerate() {
        let s = frame as Real;
        let position: Vec<Vec3> = (0..n)
            .map(|i| Vec3::new(0.01 * i as Real, 0.3 - 1e-3 * s, 1.0 / (i as Real + 1.0)))
            .collect();
        let radius: Vec<Real> = (0..n).map(|i| 0.01 + 1e-5 * i as Real).collect();
        let id: Vec<u64> = (0..n).map(|i| 1_000_000_007 * i as u64 + 3).collect();
        let material: Vec<MaterialId> = (0..n).map(|i| MaterialId::new((i % 3) as u32)).collect();
        let velocity: Vec<Vec3> = (0..n).map(|i| Vec3::new(-(i as Real), s, 1e-300)).collect();
        let angular: Vec<Vec3> = (0..n)
            .map(|i| Vec3::new(0.0, 0.0, i as Real * 0.5))
            .collect();
        let surface: Vec<Real> = (0..n).map(|i| 600.0 + 1.7 * i as Real + s).collect();
        let centre: Vec<Real> = (0..n).map(|i| 600.0 + 0.3 * i as Real).collect();
        let fraction: Vec<Real> = (0..n).map(|i| 1.0 - (i as Real) / 97.0).collect();
        let fields = ParticleFields {
            id: Some(&id),
            material: Some(&material),
            velocity: Some(&velocity),
            angular_velocity: Some(&angular),
            ..ParticleFields {
                position: &position,
                radius: &radius,
                ..Default::default()
            }
        }
        .with_conversion(&surface, &centre, &fraction);
        let path = series.write(time, &fields).unwrap();
        written.push((
            path, position, radius, id, material, velocity, angular, surface, centre, fraction,
        ));
    }

    for (path, position, radius, id, material, velocity, angular, surface, centre, fraction) in
        &written
    {
        let file = read_vtk_xml(path);
        assert_eq!(file.file_type, "PolyData");
        assert_eq!(file.piece["NumberOfPoints"], n.to_string());
        assert_eq!(file.piece["NumberOfVerts"], n.to_string());
        let get =
            |section: &str, name: &str| &file.arrays[&(section.to_string(), name.to_string())];
        let points = file
            .arrays
            .iter()
            .find(|((section, _), _)| section == "Points")
            .map(|(_, a)| a)
            .expect("Points");
        assert_eq!(points.components, 3);
        assert_eq!(points.floats, flat(position));
        let check_float = |name: &str, components: usize, expected: Vec<f64>| {
            let a = get("PointData", name);
            assert_eq!(a.scalar_type, "Float64", "{name}");
            assert_eq!(a.components, components, "{name}");
            assert_eq!(a.floats, expected, "{name}");
        };
        check_float("radius", 1, radius.clone());
        check_float("velocity", 3, flat(velocity));
        check_float("angular_velocity", 3, flat(angular));
        check_float("surface_temperature", 1, surface.clone());
        check_float("centre_temperature", 1, centre.clone());
        check_float("mass_fraction", 1, fraction.clone());
        let ids = get("PointData", "id");
        assert_eq!(ids.scalar_type, "UInt64");
        assert_eq!(&ids.unsigned, id);
        let materials = get("PointData", "material");
        assert_eq!(materials.scalar_type, "UInt32");
        let expected: Vec<u64> = material.iter().map(|&m| u64::from(m.get())).collect();
        assert_eq!(materials.unsigned, expected);
        let connectivity = get("Verts", "connectivity");
        let offsets = get("Verts", "offsets");
        assert_eq!(connectivity.unsigned, (0..n as u64).collect::<Vec<_>>());
        assert_eq!(offsets.unsigned, (1..=n as u64).collect::<Vec<_>>());
        assert_eq!(
            file.arrays.keys().filter(|(s, _)| s == "PointData").count(),
            8,
            "exactly the eight particle arrays"
        );
    }

    let entries = read_collection(&series.pvd_path());
    assert_eq!(entries.len(), times.len());
    for ((time, file), (&expected, written)) in entries.iter().zip(times.iter().zip(&written)) {
        assert_eq!(*time, expected);
        assert_eq!(dir.join(file), written.0);
    }
    // Nothing half-written is left behind.
    assert!(
        std::fs::read_dir(&dir)
            .unwrap()
            .all(|e| { !e.unwrap().file_name().to_string_lossy().contains("partial") })
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn gas_series_reads_back_with_cell_fields() {
    let dir = scratch("gas");
    let mesh = BoxMesh {
        cells: [3, 2, 2],
        lengths: Vec3::new(0.3, 0.2, 0.2),
        ..BoxMesh::default()
    }
    .build()
    .unwrap();
    let cells = mesh.n_cells();
    let mut series = GasSeries::new(&dir, "gas").unwrap();
    for (k, time) in [0.0, 120.0].into_iter().enumerate() {
        let temperature: Vec<Real> = (0..cells).map(|c| 600.0 + c as Real + k as Real).collect();
        let velocity: Vec<Vec3> = (0..cells)
            .map(|c| Vec3::new(c as Real, 0.0, -1.0))
            .collect();
        let path = series
            .write(
                time,
                &mesh,
                &[
                    ("T", CellData::Scalar(&temperature)),
                    ("U", CellData::Vector(&velocity)),
                ],
            )
            .unwrap();
        let file = read_vtk_xml(&path);
        assert_eq!(file.file_type, "UnstructuredGrid");
        assert_eq!(file.piece["NumberOfCells"], cells.to_string());
        assert_eq!(
            file.piece["NumberOfPoints"],
            mesh.points().len().to_string()
        );
        let types = &file.arrays[&("Cells".to_string(), "types".to_string())];
        assert_eq!(types.unsigned, vec![12; cells], "VTK_HEXAHEDRON");
        let t = &file.arrays[&("CellData".to_string(), "T".to_string())];
        assert_eq!(t.floats, temperature);
        let u = &file.arrays[&("CellData".to_string(), "U".to_string())];
        assert_eq!((u.components, u.floats.clone()), (3, flat(&velocity)));
    }
    let entries = read_collection(&series.pvd_path());
    assert_eq!(
        entries,
        [
            (0.0, "gas_00000.vtu".to_string()),
            (120.0, "gas_00001.vtu".to_string())
        ]
    );
    // A field of the wrong length is refused and the collection is unchanged.
    let short = vec![0.0; 2];
    assert!(
        series
            .write(400.0, &mesh, &[("T", CellData::Scalar(&short))])
            .is_err()
    );
    assert_eq!(read_collection(&series.pvd_path()).len(), 2);
    assert!(!dir.join("gas_00002.vtu").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

const CASE: CaseSpec = CaseSpec {
    name: "readback",
    about: "Option tests.",
    end_time: 800.0,
    quick_end_time: 60.0,
    output_interval: 40.0,
    quick_output_interval: 10.0,
    default_output: Some("output/readback"),
    default_threads: Some(1),
};

/// A case's command line: the shared options and a flag of its own.
#[derive(Debug, clap::Parser)]
struct Cli {
    #[command(flatten)]
    run: RunArgs,
    /// A flag
    #[arg(long)]
    orientation: bool,
}

fn parse(args: &[&str]) -> Result<Cli, clap::Error> {
    CASE.try_parse_from(std::iter::once("readback").chain(args.iter().copied()))
}

#[test]
fn options_parse_and_refuse_bad_values_by_name() {
    let cli = parse(&["--quick", "--threads", "2", "--orientation"]).unwrap();
    assert!(cli.orientation);
    let o = cli.run.resolve(&CASE);
    assert_eq!((o.end_time, o.output_interval, o.threads), (60.0, 10.0, 2));
    assert_eq!(o.output, Some(PathBuf::from("output/readback")));
    let help = parse(&["--help"]).unwrap_err();
    assert_eq!(help.kind(), clap::error::ErrorKind::DisplayHelp);
    let cases: [(&[&str], &str); 7] = [
        (
            &["--end-time", "ten"],
            "invalid value 'ten' for '--end-time <SECONDS>'",
        ),
        (
            &["--output-interval", "-5"],
            "invalid value '-5' for '--output-interval <SECONDS>'",
        ),
        (
            &["--checkpoint-interval", "0"],
            "invalid value '0' for '--checkpoint-interval <SECONDS>'",
        ),
        (
            &["--threads", "1.5"],
            "invalid value '1.5' for '--threads <N>'",
        ),
        (
            &["--end-time"],
            "a value is required for '--end-time <SECONDS>'",
        ),
        (&["--speed", "3"], "unexpected argument '--speed'"),
        (
            &["--restart", "/no/such/checkpoint.xdem"],
            "invalid value '/no/such/checkpoint.xdem' for '--restart <FILE>': no file at that path",
        ),
    ];
    for (args, message) in cases {
        let e = parse(args).unwrap_err();
        assert!(e.to_string().contains(message), "{args:?}: {e}");
    }
}
