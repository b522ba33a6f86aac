//! VTK output for ParaView: XML unstructured grids (`.vtu`) of the mesh with cell data, and
//! `.pvd` collections for time series.
//!
//! The files are VTK XML (format version 1.0, little-endian, `UInt64` block headers) with every
//! `DataArray` inline in binary form: base64 of the array's byte length followed by its values,
//! uncompressed. They are written with quick-xml's writer by [`write_vtk_xml`], which the
//! particle output of `xdem-app` (`.vtp` point polydata) uses as well.
//!
//! Hexahedral cells (every mesh the built-in generators and `blockMesh` produce) are written
//! as `VTK_HEXAHEDRON`. General polyhedra would need `VTK_POLYHEDRON` face streams, which this
//! writer does not support; such meshes give [`CfdError::Output`] naming the cell.

use crate::error::{CfdError, CfdResult};
use crate::mesh::Mesh;
use base64::Engine as _;
use quick_xml::Writer;
use quick_xml::events::{BytesEnd, BytesStart, BytesText, Event};
use std::borrow::Cow;
use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::Path;
use xdem_core::{Real, Vec3};

/// The VTK cell type of a hexahedron (`VTK_HEXAHEDRON`).
const VTK_HEXAHEDRON: u8 = 12;

/// The values of one VTK `DataArray`, by type; written little-endian.
#[derive(Debug, Clone, PartialEq)]
pub enum ArrayValues<'a> {
    /// `Float64` values.
    Float64(Cow<'a, [f64]>),
    /// `UInt64` values (ids, connectivity, offsets).
    UInt64(Cow<'a, [u64]>),
    /// `UInt32` values (material indices).
    UInt32(Cow<'a, [u32]>),
    /// `UInt8` values (cell types).
    UInt8(Cow<'a, [u8]>),
}

impl ArrayValues<'_> {
    /// The VTK type name (`Float64`, `UInt64`, `UInt32`, `UInt8`), as in the `type` attribute.
    pub fn type_name(&self) -> &'static str {
        match self {
            ArrayValues::Float64(_) => "Float64",
            ArrayValues::UInt64(_) => "UInt64",
            ArrayValues::UInt32(_) => "UInt32",
            ArrayValues::UInt8(_) => "UInt8",
        }
    }

    /// The binary form: the byte length as a little-endian `u64`, then the values.
    fn block(&self) -> Vec<u8> {
        fn with_header<const N: usize, T: Copy>(
            values: &[T],
            bytes: impl Fn(T) -> [u8; N],
        ) -> Vec<u8> {
            let length = (values.len() * N) as u64;
            let mut out = Vec::with_capacity(8 + values.len() * N);
            out.extend_from_slice(&length.to_le_bytes());
            for &v in values {
                out.extend_from_slice(&bytes(v));
            }
            out
        }
        match self {
            ArrayValues::Float64(v) => with_header(v, f64::to_le_bytes),
            ArrayValues::UInt64(v) => with_header(v, u64::to_le_bytes),
            ArrayValues::UInt32(v) => with_header(v, u32::to_le_bytes),
            ArrayValues::UInt8(v) => with_header(v, |b: u8| [b]),
        }
    }
}

/// One `DataArray` of a VTK XML file.
#[derive(Debug, Clone, PartialEq)]
pub struct DataArray<'a> {
    /// The array's `Name` (`None` for the unnamed `Points` array).
    pub name: Option<&'a str>,
    /// Components per tuple (1 for scalars, 3 for vectors and points).
    pub components: usize,
    /// The values, `components` per tuple.
    pub values: ArrayValues<'a>,
}

impl<'a> DataArray<'a> {
    /// A named array of one `Float64` per tuple.
    pub fn scalars(name: &'a str, values: &'a [f64]) -> Self {
        DataArray {
            name: Some(name),
            components: 1,
            values: ArrayValues::Float64(Cow::Borrowed(values)),
        }
    }

    /// A named (or, with `None`, unnamed) array of 3-vectors, as `Float64` triples.
    pub fn vectors(name: Option<&'a str>, values: &[Vec3]) -> Self {
        DataArray {
            name,
            components: 3,
            values: ArrayValues::Float64(Cow::Owned(
                values.iter().flat_map(|v| [v.x, v.y, v.z]).collect(),
            )),
        }
    }
}

/// One child element of a `Piece` (`PointData`, `CellData`, `Points`, `Verts`, `Cells`) with
/// its arrays; an element without arrays is written empty (`<CellData/>`).
#[derive(Debug, Clone, PartialEq)]
pub struct Section<'a> {
    /// The element's name.
    pub element: &'a str,
    /// Its attributes, e.g. the active arrays (`Scalars`, `Vectors`) of point or cell data.
    pub attributes: Vec<(&'a str, &'a str)>,
    /// Its arrays in order.
    pub arrays: Vec<DataArray<'a>>,
}

/// The VTK XML text of one dataset of type `kind` (`PolyData`, `UnstructuredGrid`) with one
/// `Piece` of attributes `piece` (`NumberOfPoints`, …) and child elements `sections`. No
/// declaration, no indentation: the layout the files have always had.
pub fn vtk_xml(kind: &str, piece: &[(&str, usize)], sections: &[Section<'_>]) -> Vec<u8> {
    // Writing into a Vec<u8> cannot fail: the io::Write of Vec never errors.
    fn put(writer: &mut Writer<Vec<u8>>, event: Event<'_>) {
        let _ = writer.write_event(event);
    }
    let mut writer = Writer::new(Vec::new());
    put(
        &mut writer,
        Event::Start(BytesStart::new("VTKFile").with_attributes([
            ("type", kind),
            ("version", "1.0"),
            ("byte_order", "LittleEndian"),
            ("header_type", "UInt64"),
        ])),
    );
    put(&mut writer, Event::Start(BytesStart::new(kind)));
    let counts: Vec<(&str, String)> = piece.iter().map(|&(k, n)| (k, n.to_string())).collect();
    put(
        &mut writer,
        Event::Start(
            BytesStart::new("Piece").with_attributes(counts.iter().map(|(k, v)| (*k, v.as_str()))),
        ),
    );
    let engine = base64::engine::general_purpose::STANDARD;
    for section in sections {
        let start =
            BytesStart::new(section.element).with_attributes(section.attributes.iter().copied());
        if section.arrays.is_empty() {
            put(&mut writer, Event::Empty(start));
            continue;
        }
        put(&mut writer, Event::Start(start));
        for array in &section.arrays {
            let components = array.components.to_string();
            let mut attributes = vec![("type", array.values.type_name())];
            if let Some(name) = array.name {
                attributes.push(("Name", name));
            }
            attributes.push(("format", "binary"));
            attributes.push(("NumberOfComponents", &components));
            put(
                &mut writer,
                Event::Start(BytesStart::new("DataArray").with_attributes(attributes)),
            );
            let text = engine.encode(array.values.block());
            put(&mut writer, Event::Text(BytesText::new(&text)));
            put(&mut writer, Event::End(BytesEnd::new("DataArray")));
        }
        put(&mut writer, Event::End(BytesEnd::new(section.element)));
    }
    put(&mut writer, Event::End(BytesEnd::new("Piece")));
    put(&mut writer, Event::End(BytesEnd::new(kind)));
    put(&mut writer, Event::End(BytesEnd::new("VTKFile")));
    writer.into_inner()
}

/// The active-array attributes of point or cell data: `Scalars` names the first array of one
/// component, `Vectors` the first of three (as ParaView expects; none if there is none).
pub fn active_arrays<'a>(arrays: &[DataArray<'a>]) -> Vec<(&'static str, &'a str)> {
    let first = |components: usize| {
        arrays
            .iter()
            .find(|a| a.components == components)
            .and_then(|a| a.name)
    };
    let mut out = Vec::new();
    if let Some(name) = first(1) {
        out.push(("Scalars", name));
    }
    if let Some(name) = first(3) {
        out.push(("Vectors", name));
    }
    out
}

/// Writes `kind`/`piece`/`sections` (see [`vtk_xml`]) to `path`.
///
/// Errors: an I/O failure, as [`CfdError::Output`] naming the file.
pub fn write_vtk_xml(
    path: impl AsRef<Path>,
    kind: &str,
    piece: &[(&str, usize)],
    sections: &[Section<'_>],
) -> CfdResult<()> {
    let path = path.as_ref();
    std::fs::write(path, vtk_xml(kind, piece, sections)).map_err(|e| CfdError::Output {
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}

/// A cell field to be written, by reference.
#[derive(Debug, Clone, Copy)]
pub enum CellData<'a> {
    /// One value per cell.
    Scalar(&'a [Real]),
    /// One 3-vector per cell.
    Vector(&'a [Vec3]),
}

impl CellData<'_> {
    fn len(&self) -> usize {
        match self {
            CellData::Scalar(v) => v.len(),
            CellData::Vector(v) => v.len(),
        }
    }
}

/// The 8 points of cell `cell` in VTK hexahedron order, if it is a hexahedron.
fn hexahedron_points(mesh: &Mesh, cell: usize) -> Option<[usize; 8]> {
    let faces = mesh.cell_faces(cell);
    if faces.len() != 6 || faces.iter().any(|&f| mesh.faces()[f].len() != 4) {
        return None;
    }
    let oriented = |f: usize| -> Vec<usize> {
        let mut loop_ = mesh.faces()[f].clone();
        if mesh.owner()[f] != cell {
            loop_.reverse();
        }
        loop_ // outward
    };
    let mut edges: HashSet<(usize, usize)> = HashSet::new();
    for &f in faces {
        let l = &mesh.faces()[f];
        for i in 0..4 {
            let (a, b) = (l[i], l[(i + 1) % 4]);
            edges.insert((a.min(b), a.max(b)));
        }
    }
    // VTK's bottom quad has its right-hand normal pointing into the cell: reverse an outward face.
    let mut bottom = oriented(faces[0]);
    bottom.reverse();
    let mut top = [0usize; 4];
    for (i, &p) in bottom.iter().enumerate() {
        let above = edges.iter().find_map(|&(a, b)| {
            let other = if a == p {
                b
            } else if b == p {
                a
            } else {
                return None;
            };
            (!bottom.contains(&other)).then_some(other)
        })?;
        top[i] = above;
    }
    let unique: HashSet<usize> = bottom.iter().chain(top.iter()).copied().collect();
    if unique.len() != 8 {
        return None;
    }
    Some([
        bottom[0], bottom[1], bottom[2], bottom[3], top[0], top[1], top[2], top[3],
    ])
}

/// The cell data arrays [`write_vtu`] writes: the given fields in order, then `cellVolume`
/// (m³).
pub(crate) fn cell_arrays<'a>(
    mesh: &'a Mesh,
    fields: &[(&'a str, CellData<'a>)],
) -> Vec<DataArray<'a>> {
    let mut arrays = Vec::with_capacity(fields.len() + 1);
    for (name, data) in fields {
        arrays.push(match data {
            CellData::Scalar(v) => DataArray::scalars(name, v),
            CellData::Vector(v) => DataArray::vectors(Some(name), v),
        });
    }
    arrays.push(DataArray::scalars("cellVolume", mesh.cell_volumes()));
    arrays
}

/// The text of a VTK XML parallel file that joins pieces written one per rank: `kind` is the
/// pieces' dataset type (`UnstructuredGrid` for `.vtu` pieces, giving a `.pvtu` of
/// `PUnstructuredGrid`; `PolyData` for `.vtp`, giving a `.pvtp`), `point_data` and
/// `cell_data` the arrays every piece holds (declared by type, name and components, the
/// active ones marked as in [`active_arrays`]; an element without arrays is left out),
/// `pieces` the pieces' file names relative to the parallel file, in rank order. Points are
/// declared `Float64` triples. Names are XML-escaped.
pub fn parallel_vtk_xml(
    kind: &str,
    point_data: &[DataArray<'_>],
    cell_data: &[DataArray<'_>],
    pieces: &[String],
) -> String {
    use quick_xml::escape::escape;
    let mut text = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"P{kind}\" version=\"1.0\" \
         byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <P{kind} GhostLevel=\"0\">\n"
    );
    for (element, arrays) in [("PPointData", point_data), ("PCellData", cell_data)] {
        if arrays.is_empty() {
            continue;
        }
        let _ = write!(text, "    <{element}");
        for (key, name) in active_arrays(arrays) {
            let _ = write!(text, " {key}=\"{}\"", escape(name));
        }
        text.push_str(">\n");
        for a in arrays {
            let _ = writeln!(
                text,
                "      <PDataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\"/>",
                a.values.type_name(),
                escape(a.name.unwrap_or("")),
                a.components
            );
        }
        let _ = writeln!(text, "    </{element}>");
    }
    text.push_str(
        "    <PPoints>\n      <PDataArray type=\"Float64\" NumberOfComponents=\"3\"/>\n    </PPoints>\n",
    );
    for piece in pieces {
        let _ = writeln!(text, "    <Piece Source=\"{}\"/>", escape(piece.as_str()));
    }
    let _ = write!(text, "  </P{kind}>\n</VTKFile>\n");
    text
}

/// Writes `mesh` and the given cell fields to an XML `.vtu` file at `path`.
///
/// Errors: a field whose length is not the number of cells, a non-hexahedral cell, or an I/O
/// failure — each naming the file and what was wrong.
pub fn write_vtu(
    path: impl AsRef<Path>,
    mesh: &Mesh,
    fields: &[(&str, CellData<'_>)],
) -> CfdResult<()> {
    let path = path.as_ref();
    let shown = path.display().to_string();
    for (name, data) in fields {
        if data.len() != mesh.n_cells() {
            return Err(CfdError::Output {
                path: shown,
                reason: format!(
                    "field `{name}` has {} values for {} cells",
                    data.len(),
                    mesh.n_cells()
                ),
            });
        }
    }
    let mut connectivity = Vec::with_capacity(8 * mesh.n_cells());
    let mut offsets = Vec::with_capacity(mesh.n_cells());
    for c in 0..mesh.n_cells() {
        let points = hexahedron_points(mesh, c).ok_or_else(|| CfdError::Output {
            path: shown.clone(),
            reason: format!(
                "cell {c} is not a hexahedron (polyhedral VTK cells are not supported)"
            ),
        })?;
        connectivity.extend(points.iter().map(|&p| p as u64));
        offsets.push(connectivity.len() as u64);
    }
    let cell_arrays = cell_arrays(mesh, fields);
    let n_cells = mesh.n_cells();
    let active = active_arrays(&cell_arrays);
    let sections = [
        Section {
            element: "PointData",
            attributes: Vec::new(),
            arrays: Vec::new(),
        },
        Section {
            element: "CellData",
            attributes: active,
            arrays: cell_arrays,
        },
        Section {
            element: "Points",
            attributes: Vec::new(),
            arrays: vec![DataArray::vectors(None, mesh.points())],
        },
        Section {
            element: "Cells",
            attributes: Vec::new(),
            arrays: vec![
                DataArray {
                    name: Some("connectivity"),
                    components: 1,
                    values: ArrayValues::UInt64(Cow::Owned(connectivity)),
                },
                DataArray {
                    name: Some("offsets"),
                    components: 1,
                    values: ArrayValues::UInt64(Cow::Owned(offsets)),
                },
                DataArray {
                    name: Some("types"),
                    components: 1,
                    values: ArrayValues::UInt8(Cow::Owned(vec![VTK_HEXAHEDRON; n_cells])),
                },
            ],
        },
    ];
    write_vtk_xml(
        path,
        "UnstructuredGrid",
        &[
            ("NumberOfPoints", mesh.points().len()),
            ("NumberOfCells", n_cells),
            ("NumberOfLines", 0),
            ("NumberOfStrips", 0),
            ("NumberOfPolys", 0),
            ("NumberOfVerts", 0),
        ],
        &sections,
    )
}

/// A ParaView `.pvd` collection: a list of (time, file) entries written as one XML file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PvdCollection {
    /// (time in s, file name relative to the `.pvd` file).
    pub entries: Vec<(Real, String)>,
}

impl PvdCollection {
    /// Adds a time step.
    pub fn add(&mut self, time: Real, file: impl Into<String>) {
        self.entries.push((time, file.into()));
    }

    /// Writes the collection to `path`.
    pub fn write(&self, path: impl AsRef<Path>) -> CfdResult<()> {
        let path = path.as_ref();
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for (time, file) in &self.entries {
            let _ = writeln!(
                s,
                "    <DataSet timestep=\"{time:e}\" group=\"\" part=\"0\" file=\"{file}\"/>"
            );
        }
        s.push_str("  </Collection>\n</VTKFile>\n");
        std::fs::write(path, s).map_err(|e| CfdError::Output {
            path: path.display().to_string(),
            reason: e.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::block::BoxMesh;

    #[test]
    fn hexahedron_order_gives_positive_vtk_volume() {
        let mesh = BoxMesh {
            cells: [2, 2, 2],
            ..BoxMesh::default()
        }
        .build()
        .unwrap();
        for c in 0..mesh.n_cells() {
            let p = hexahedron_points(&mesh, c).unwrap();
            let x = |i: usize| mesh.points()[p[i]];
            // VTK hexahedron: (1−0) × (3−0) points towards 4.
            let normal = (x(1) - x(0)).cross(&(x(3) - x(0)));
            assert!(normal.dot(&(x(4) - x(0))) > 0.0);
        }
    }

    #[test]
    fn binary_arrays_carry_their_byte_length_and_values_little_endian() {
        let values = [1.5f64, -2.0];
        let array = DataArray::scalars("x", &values);
        let block = array.values.block();
        assert_eq!(block[..8], 16u64.to_le_bytes());
        assert_eq!(block[8..16], 1.5f64.to_le_bytes());
        assert_eq!(block[16..], (-2.0f64).to_le_bytes());
        let text = String::from_utf8(vtk_xml(
            "PolyData",
            &[("NumberOfPoints", 2)],
            &[
                Section {
                    element: "PointData",
                    attributes: active_arrays(std::slice::from_ref(&array)),
                    arrays: vec![array.clone()],
                },
                Section {
                    element: "CellData",
                    attributes: Vec::new(),
                    arrays: Vec::new(),
                },
            ],
        ))
        .unwrap();
        let encoded = base64::engine::general_purpose::STANDARD.encode(&block);
        assert_eq!(
            text,
            format!(
                "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" \
                 header_type=\"UInt64\"><PolyData><Piece NumberOfPoints=\"2\"><PointData \
                 Scalars=\"x\"><DataArray type=\"Float64\" Name=\"x\" format=\"binary\" \
                 NumberOfComponents=\"1\">{encoded}</DataArray></PointData><CellData/></Piece>\
                 </PolyData></VTKFile>"
            )
        );
    }

    #[test]
    fn the_parallel_file_declares_the_arrays_and_names_the_pieces_escaped() {
        let (p, u) = ([0.0], [Vec3::zeros()]);
        let arrays = [
            DataArray::scalars("p&q", &p),
            DataArray::vectors(Some("U"), &u),
        ];
        let text = parallel_vtk_xml(
            "UnstructuredGrid",
            &[],
            &arrays,
            &["a_0.vtu".into(), "a_1.vtu".into()],
        );
        assert_eq!(
            text,
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"PUnstructuredGrid\" version=\"1.0\" \
             byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <PUnstructuredGrid \
             GhostLevel=\"0\">\n    <PCellData Scalars=\"p&amp;q\" Vectors=\"U\">\n      \
             <PDataArray type=\"Float64\" Name=\"p&amp;q\" NumberOfComponents=\"1\"/>\n      \
             <PDataArray type=\"Float64\" Name=\"U\" NumberOfComponents=\"3\"/>\n    \
             </PCellData>\n    <PPoints>\n      <PDataArray type=\"Float64\" \
             NumberOfComponents=\"3\"/>\n    </PPoints>\n    <Piece Source=\"a_0.vtu\"/>\n    \
             <Piece Source=\"a_1.vtu\"/>\n  </PUnstructuredGrid>\n</VTKFile>\n"
        );
    }

    #[test]
    fn writes_vtu_and_pvd() {
        let mesh = BoxMesh {
            cells: [3, 2, 1],
            ..BoxMesh::default()
        }
        .build()
        .unwrap();
        let dir = std::env::temp_dir().join(format!("xdem-cfd-vtk-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p: Vec<Real> = (0..mesh.n_cells()).map(|c| c as Real).collect();
        let u = vec![Vec3::new(1.0, 2.0, 3.0); mesh.n_cells()];
        let file = dir.join("step_0.vtu");
        write_vtu(
            &file,
            &mesh,
            &[("p", CellData::Scalar(&p)), ("U", CellData::Vector(&u))],
        )
        .unwrap();
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(text.contains("UnstructuredGrid"));
        assert!(text.contains("NumberOfCells=\"6\""));
        let mut pvd = PvdCollection::default();
        pvd.add(0.0, "step_0.vtu");
        pvd.write(dir.join("series.pvd")).unwrap();
        assert!(
            std::fs::read_to_string(dir.join("series.pvd"))
                .unwrap()
                .contains("step_0.vtu")
        );
        let short = vec![0.0; 2];
        assert!(matches!(
            write_vtu(
                dir.join("bad.vtu"),
                &mesh,
                &[("short", CellData::Scalar(&short))]
            ),
            Err(CfdError::Output { .. })
        ));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
