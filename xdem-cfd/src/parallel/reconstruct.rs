//! Reading a case decomposed by OpenFOAM's `decomposePar`: the `processor<N>/constant/polyMesh`
//! directories with their `cellProcAddressing`, `faceProcAddressing` and
//! `pointProcAddressing`, put back together (as `reconstructParMesh` does) into the global
//! [`Mesh`] and the [`CellDecomposition`] that cut it.
//!
//! Processor patches are recognised by their name, as `decomposePar` writes them:
//! `procBoundary<me>to<nbr>` for faces internal to the global mesh, and
//! `procBoundary<me>to<nbr>through<cyclic>` (`processorCyclic`) for the faces of a cyclic patch
//! whose partner faces are on another processor. Those faces go back into `<cyclic>`.

use super::CellDecomposition;
use crate::error::{CfdError, CfdResult};
use crate::mesh::polymesh::{read_label_list, read_polymesh, read_signed_label_list};
use crate::mesh::{Mesh, Patch, PatchKind};
use std::path::{Path, PathBuf};
use xdem_core::Vec3;

/// Name prefix of the processor patches `decomposePar` writes.
const PROCESSOR_PREFIX: &str = "procBoundary";
/// What joins a processorCyclic patch's name to its cyclic patch's
/// (`procBoundary0to1throughleft`).
const THROUGH: &str = "through";

/// One processor's sub-domain as read.
struct Part {
    dir: PathBuf,
    mesh: Mesh,
    cells: Vec<usize>,
    faces: Vec<i64>,
    points: Vec<usize>,
}

fn bad(path: &Path, reason: String) -> CfdError {
    CfdError::MeshFile {
        path: path.display().to_string(),
        reason,
    }
}

fn read_part(dir: PathBuf) -> CfdResult<Part> {
    let mesh = read_polymesh(&dir)?;
    let cells = read_label_list(dir.join("cellProcAddressing"))?;
    let faces = read_signed_label_list(dir.join("faceProcAddressing"))?;
    let points = read_label_list(dir.join("pointProcAddressing"))?;
    for (name, got, expected) in [
        ("cellProcAddressing", cells.len(), mesh.n_cells()),
        ("faceProcAddressing", faces.len(), mesh.n_faces()),
        ("pointProcAddressing", points.len(), mesh.points().len()),
    ] {
        if got != expected {
            return Err(bad(
                &dir.join(name),
                format!("{got} labels for the {expected} of the processor mesh"),
            ));
        }
    }
    Ok(Part {
        dir,
        mesh,
        cells,
        faces,
        points,
    })
}

/// What is known of one global face.
#[derive(Clone, Default)]
struct FaceInfo {
    points: Option<Vec<usize>>,
    owner: Option<usize>,
    neighbour: Option<usize>,
    patch: Option<usize>,
}

/// Sets `slot` to `value`, refusing a different value already there.
fn set(slot: &mut Option<usize>, value: usize, path: &Path, what: String) -> CfdResult<()> {
    match *slot {
        Some(old) if old != value => Err(bad(path, format!("{what}: {old} and {value}"))),
        _ => {
            *slot = Some(value);
            Ok(())
        }
    }
}

/// Reads the decomposed case in `case` (the directory holding `processor0`, `processor1`, …):
/// the global mesh and the owner rank of each of its cells (processor `N` = rank `N`).
///
/// # Errors
/// [`CfdError::MeshFile`] naming the file for a missing `processor0`, an unreadable processor
/// mesh or addressing file, addressing that does not cover the global mesh exactly once, a
/// processor whose patches differ from `processor0`'s, or a `processorCyclic` patch through
/// an unknown patch; then as
/// [`Mesh::new`] and [`CellDecomposition::from_owners`].
pub fn read_decomposed_case(case: impl AsRef<Path>) -> CfdResult<(Mesh, CellDecomposition)> {
    let case = case.as_ref();
    let mut parts = Vec::new();
    loop {
        let dir = case
            .join(format!("processor{}", parts.len()))
            .join("constant/polyMesh");
        if !dir.is_dir() {
            break;
        }
        parts.push(read_part(dir)?);
    }
    let Some(first) = parts.first() else {
        return Err(bad(
            &case.join("processor0/constant/polyMesh"),
            "no decomposed mesh (run decomposePar first)".into(),
        ));
    };
    // The global patches: the first processor's non-processor patches, on every processor.
    let global_patches: Vec<(String, PatchKind)> = first
        .mesh
        .patches()
        .iter()
        .filter(|p| !p.name.starts_with(PROCESSOR_PREFIX))
        .map(|p| (p.name.clone(), p.kind.clone()))
        .collect();
    // Every global cell, face and point is on some processor: the totals bound the sizes
    // before a corrupted label can size an array.
    let total = |f: fn(&Part) -> usize| parts.iter().map(f).sum::<usize>();
    let bound = |count: Option<usize>, limit: usize, part: &Part, file: &str| {
        let n = count.map_or(0, |m| m.saturating_add(1));
        if n > limit {
            Err(bad(
                &part.dir.join(file),
                format!(
                    "label {} is beyond the {limit} entries of all processors",
                    n - 1
                ),
            ))
        } else {
            Ok(n)
        }
    };
    let mut n_cells = 0;
    let mut n_faces = 0;
    let mut n_points = 0;
    for part in &parts {
        let max_cell = part.cells.iter().copied().max();
        n_cells = n_cells.max(bound(
            max_cell,
            total(|p| p.cells.len()),
            part,
            "cellProcAddressing",
        )?);
        let max_face = part.faces.iter().map(|a| a.unsigned_abs() as usize).max();
        let max_face = max_face.and_then(|m| m.checked_sub(1));
        n_faces = n_faces.max(bound(
            max_face,
            total(|p| p.faces.len()),
            part,
            "faceProcAddressing",
        )?);
        let max_point = part.points.iter().copied().max();
        n_points = n_points.max(bound(
            max_point,
            total(|p| p.points.len()),
            part,
            "pointProcAddressing",
        )?);
    }

    let mut owners: Vec<Option<usize>> = vec![None; n_cells];
    let mut points: Vec<Option<Vec3>> = vec![None; n_points];
    let mut faces: Vec<FaceInfo> = vec![FaceInfo::default(); n_faces];
    for (rank, part) in parts.iter().enumerate() {
        let cell_file = part.dir.join("cellProcAddressing");
        for &cell in &part.cells {
            set(
                &mut owners[cell],
                rank,
                &cell_file,
                format!("cell {cell} is on two ranks"),
            )?;
        }
        for (&global, point) in part.points.iter().zip(part.mesh.points()) {
            points[global].get_or_insert(*point);
        }
        let names: Vec<&str> = part
            .mesh
            .patches()
            .iter()
            .map(|p| p.name.as_str())
            .filter(|n| !n.starts_with(PROCESSOR_PREFIX))
            .collect();
        if !names.iter().eq(global_patches.iter().map(|(n, _)| n)) {
            return Err(bad(
                &part.dir.join("boundary"),
                format!("patches {names:?} differ from processor0's"),
            ));
        }
        let face_file = part.dir.join("faceProcAddressing");
        let mesh = &part.mesh;
        for (local, &address) in part.faces.iter().enumerate() {
            if address == 0 {
                return Err(bad(
                    &face_file,
                    format!("face {local} has address 0 (labels are ±(face + 1))"),
                ));
            }
            let global = address.unsigned_abs() as usize - 1;
            let flipped = address < 0;
            let own = part.cells[mesh.owner()[local]];
            let other = mesh.neighbour().get(local).map(|&n| part.cells[n]);
            let info = &mut faces[global];
            let what = |side: &str| format!("face {global} gets two {side} cells");
            let (owner_side, neighbour_side) = if flipped {
                (other, Some(own))
            } else {
                (Some(own), other)
            };
            if local >= mesh.n_internal_faces() {
                let patch = mesh
                    .patches()
                    .iter()
                    .find(|p| p.faces().contains(&local))
                    .ok_or_else(|| {
                        bad(
                            &part.dir.join("boundary"),
                            format!("face {local} is in no patch"),
                        )
                    })?;
                // A processorCyclic face is a face of the cyclic patch it is named after.
                let global_name = match patch.name.find(THROUGH) {
                    Some(at) if patch.name.starts_with(PROCESSOR_PREFIX) => {
                        Some(&patch.name[at + THROUGH.len()..])
                    }
                    _ if patch.name.starts_with(PROCESSOR_PREFIX) => None,
                    _ => Some(patch.name.as_str()),
                };
                if let Some(global_name) = global_name {
                    let index = global_patches
                        .iter()
                        .position(|(n, _)| n == global_name)
                        .ok_or_else(|| {
                            bad(
                                &part.dir.join("boundary"),
                                format!(
                                    "patch `{}` refers to `{global_name}`, not a patch of \
                                     processor0",
                                    patch.name
                                ),
                            )
                        })?;
                    set(
                        &mut info.patch,
                        index,
                        &face_file,
                        format!("face {global} is in two patches"),
                    )?;
                }
            }
            if let Some(cell) = owner_side {
                set(&mut info.owner, cell, &face_file, what("owner"))?;
            }
            if let Some(cell) = neighbour_side {
                if local < mesh.n_internal_faces() || info.patch.is_none() {
                    set(&mut info.neighbour, cell, &face_file, what("neighbour"))?;
                }
            }
            if info.points.is_none() || !flipped {
                let mut loop_: Vec<usize> = mesh.faces()[local]
                    .iter()
                    .map(|&p| part.points[p])
                    .collect();
                if flipped {
                    loop_[1..].reverse();
                }
                info.points = Some(loop_);
            }
        }
    }

    let path = case.join("processor*/constant/polyMesh");
    let owners: Vec<usize> = owners
        .into_iter()
        .enumerate()
        .map(|(c, o)| o.ok_or_else(|| bad(&path, format!("cell {c} is on no processor"))))
        .collect::<CfdResult<_>>()?;
    let points: Vec<Vec3> = points
        .into_iter()
        .enumerate()
        .map(|(p, x)| x.ok_or_else(|| bad(&path, format!("point {p} is on no processor"))))
        .collect::<CfdResult<_>>()?;
    let n_internal = faces.iter().take_while(|f| f.neighbour.is_some()).count();
    let mut owner = Vec::with_capacity(n_faces);
    let mut neighbour = Vec::with_capacity(n_internal);
    let mut loops = Vec::with_capacity(n_faces);
    let mut sizes = vec![0usize; global_patches.len()];
    let mut last_patch = 0;
    for (f, info) in faces.into_iter().enumerate() {
        let missing = |what: &str| bad(&path, format!("face {f} has no {what}"));
        owner.push(info.owner.ok_or_else(|| missing("owner"))?);
        loops.push(info.points.ok_or_else(|| missing("points"))?);
        if f < n_internal {
            neighbour.extend(info.neighbour);
        } else {
            let patch = info
                .patch
                .ok_or_else(|| missing("patch (an internal face after the boundary faces)"))?;
            if patch < last_patch {
                return Err(bad(
                    &path,
                    format!(
                        "face {f} of patch `{}` comes after faces of a later patch",
                        global_patches[patch].0
                    ),
                ));
            }
            last_patch = patch;
            sizes[patch] += 1;
        }
    }
    let mut start = n_internal;
    let patches: Vec<Patch> = global_patches
        .into_iter()
        .zip(sizes)
        .map(|((name, kind), size)| {
            let patch = Patch {
                name,
                kind,
                start,
                size,
            };
            start += size;
            patch
        })
        .collect();
    let mesh = match Mesh::new(
        points.clone(),
        loops.clone(),
        owner.clone(),
        neighbour.clone(),
        patches.clone(),
    ) {
        // As the serial reader: the cyclic transform's direction is the one that fits.
        Err(CfdError::InvalidCyclic { .. }) => {
            let turned = patches
                .into_iter()
                .map(|mut p| {
                    if let PatchKind::Cyclic { transform, .. } = &mut p.kind {
                        *transform = transform.inverse();
                    }
                    p
                })
                .collect();
            Mesh::new(points, loops, owner, neighbour, turned)?
        }
        other => other?,
    };
    let decomposition = CellDecomposition::from_owners(&mesh, owners, parts.len())?;
    Ok((mesh, decomposition))
}
