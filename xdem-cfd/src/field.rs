//! Cell-centred fields with per-patch boundary conditions and boundary face values.

use crate::boundary::BoundaryCondition;
use crate::error::{CfdError, CfdResult};
use crate::mesh::{Mesh, PatchKind};
use crate::value::FieldValue;
use xdem_core::{Real, Vec3};

/// A volume scalar field.
pub type VolScalarField = VolField<Real>;
/// A volume vector field.
pub type VolVectorField = VolField<Vec3>;

/// The boundary part of a field on one patch.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PatchField<T> {
    /// Condition imposed on the patch.
    pub condition: BoundaryCondition<T>,
    /// Current face values, one per patch face.
    pub values: Vec<T>,
}

/// A cell-centred field: one value per cell plus boundary values per patch face, and the
/// values of the two previous time levels for the time derivative.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VolField<T> {
    /// Field name (used in error messages and output).
    pub name: String,
    /// Cell values.
    pub values: Vec<T>,
    /// Boundary fields, one per mesh patch, in patch order.
    pub boundary: Vec<PatchField<T>>,
    /// Values at the previous time level (t − Δt).
    pub old: Vec<T>,
    /// Values two levels back (t − 2Δt), once two steps have been stored.
    pub old_old: Option<Vec<T>>,
    /// How many times [`VolField::store_old_time`] has been called.
    pub stored_levels: usize,
}

impl<T: FieldValue> VolField<T> {
    /// Creates a uniform field with boundary conditions given per patch name.
    ///
    /// Patches of kind `empty` and `cyclic` get their (only possible) condition automatically if
    /// not listed. Errors: an unknown patch name, a patch without a condition, or a condition
    /// that does not fit the patch kind.
    pub fn new(
        name: &str,
        mesh: &Mesh,
        initial: T,
        conditions: Vec<(&str, BoundaryCondition<T>)>,
    ) -> CfdResult<Self> {
        // A non-finite value would surface later as a diverged solve about something else.
        let check = |what: String, value: &T, location: xdem_core::Location| -> CfdResult<()> {
            match (0..T::COMPONENTS)
                .map(|i| value.component(i))
                .find(|c| !c.is_finite())
            {
                Some(bad) => Err(xdem_core::CoreError::NonFinite {
                    quantity: what,
                    value: bad,
                    location,
                }
                .into()),
                None => Ok(()),
            }
        };
        check(
            format!("initial value of field `{name}`"),
            &initial,
            xdem_core::Location::Other(format!("field `{name}`")),
        )?;
        for (patch, condition) in &conditions {
            let values: &[T] = match condition {
                BoundaryCondition::FixedValue(v)
                | BoundaryCondition::FixedGradient(v)
                | BoundaryCondition::MovingWall(v)
                | BoundaryCondition::InletOutlet { inlet_value: v } => std::slice::from_ref(v),
                BoundaryCondition::FixedValues(v) => v,
                _ => &[],
            };
            for v in values {
                check(
                    format!("{} value of field `{name}`", condition.keyword()),
                    v,
                    xdem_core::Location::Patch(patch.to_string()),
                )?;
            }
        }
        for (patch, _) in &conditions {
            if mesh.patch_index(patch).is_none() {
                return Err(CfdError::UnknownPatch {
                    name: patch.to_string(),
                    context: format!("boundary conditions of field `{name}`"),
                });
            }
        }
        let mut boundary = Vec::with_capacity(mesh.patches().len());
        for patch in mesh.patches() {
            let given = conditions
                .iter()
                .find(|(p, _)| *p == patch.name)
                .map(|(_, c)| c.clone());
            let condition = match (&patch.kind, given) {
                (PatchKind::Empty, None) => BoundaryCondition::Empty,
                (PatchKind::Cyclic { .. }, None) => BoundaryCondition::Cyclic,
                (PatchKind::Symmetry, None) => BoundaryCondition::Symmetry,
                (_, None) => {
                    return Err(CfdError::MissingBoundaryCondition {
                        field: name.to_string(),
                        patch: patch.name.clone(),
                    });
                }
                (_, Some(c)) => c,
            };
            let fits = match (&patch.kind, &condition) {
                (PatchKind::Empty, c) => matches!(c, BoundaryCondition::Empty),
                (PatchKind::Cyclic { .. }, c) => matches!(c, BoundaryCondition::Cyclic),
                (_, BoundaryCondition::Empty | BoundaryCondition::Cyclic) => false,
                (_, BoundaryCondition::FixedValues(v)) => v.len() == patch.size,
                (
                    _,
                    BoundaryCondition::Processor {
                        neighbour, weights, ..
                    },
                ) => neighbour.len() == patch.size && weights.len() == patch.size,
                _ => true,
            };
            if !fits {
                return Err(CfdError::IncompatibleBoundaryCondition {
                    field: name.to_string(),
                    patch: patch.name.clone(),
                    kind: patch.kind.keyword().to_string(),
                    condition: condition.keyword().to_string(),
                });
            }
            boundary.push(PatchField {
                condition,
                values: vec![initial; patch.size],
            });
        }
        let values = vec![initial; mesh.n_cells()];
        let mut field = VolField {
            name: name.to_string(),
            old: values.clone(),
            values,
            boundary,
            old_old: None,
            stored_levels: 0,
        };
        field.correct_boundary(mesh, None);
        Ok(field)
    }

    /// Re-evaluates the boundary face values from the cell values; `face_flux` (per mesh face)
    /// decides inlet/outlet switching (no flux: every such face counts as an outlet).
    pub fn correct_boundary(&mut self, mesh: &Mesh, face_flux: Option<&[Real]>) {
        for (p, patch) in mesh.patches().iter().enumerate() {
            if let Some(coupling) = mesh.cyclic(p) {
                for i in 0..patch.size {
                    let f = patch.start + i;
                    let w = coupling.weights[i];
                    let far = self.values[coupling.neighbour_cells[i]].rotate(&coupling.rotation);
                    self.boundary[p].values[i] = self.values[mesh.owner()[f]] * w + far * (1.0 - w);
                }
                continue;
            }
            if let BoundaryCondition::Processor { neighbour, weights } = &self.boundary[p].condition
            {
                // The internal face's linear interpolate, the neighbour from the halo.
                let values: Vec<T> = (0..patch.size)
                    .map(|i| {
                        let f = patch.start + i;
                        self.values[mesh.owner()[f]] * mesh.weights()[f] + neighbour[i] * weights[i]
                    })
                    .collect();
                self.boundary[p].values = values;
                continue;
            }
            let patch_field = &mut self.boundary[p];
            for i in 0..patch.size {
                let f = patch.start + i;
                let flux = face_flux.map_or(0.0, |phi| phi[f]);
                let normal = mesh.face_areas()[f] / mesh.face_area_magnitudes()[f];
                patch_field.values[i] = patch_field.condition.face_value(
                    i,
                    self.values[mesh.owner()[f]],
                    flux,
                    mesh.delta_coeffs()[f],
                    &normal,
                );
            }
        }
    }

    /// Value on boundary face `face` (global index), or `None` for an internal or unknown face.
    pub fn boundary_face_value(&self, mesh: &Mesh, face: usize) -> Option<T> {
        let p = mesh
            .patches()
            .iter()
            .position(|patch| patch.faces().contains(&face))?;
        Some(self.boundary[p].values[face - mesh.patches()[p].start])
    }

    /// Shifts the time levels: old-old ← old, old ← current.
    pub fn store_old_time(&mut self) {
        // The old-old level that drops out lends its buffer to the new old level.
        let mut buffer = self.old_old.take().unwrap_or_default();
        buffer.clone_from(&self.values);
        let previous = std::mem::replace(&mut self.old, buffer);
        self.old_old = (self.stored_levels > 0).then_some(previous);
        self.stored_levels += 1;
    }

    /// A copy of the name, cell values and boundary (conditions and values) without the old
    /// time levels (`old` empty, none stored): for a field derived in a step, such as H/A,
    /// whose history is never read.
    pub fn clone_without_history(&self) -> Self {
        VolField {
            name: self.name.clone(),
            values: self.values.clone(),
            boundary: self.boundary.clone(),
            old: Vec::new(),
            old_old: None,
            stored_levels: 0,
        }
    }

    /// Checks every cell value is finite; errors name the first bad cell.
    pub fn check_finite(&self) -> CfdResult<()> {
        for (c, v) in self.values.iter().enumerate() {
            if !v.is_finite() {
                return Err(xdem_core::CoreError::NonFinite {
                    quantity: self.name.clone(),
                    value: v.max_abs(),
                    location: xdem_core::Location::Cell(c),
                }
                .into());
            }
        }
        Ok(())
    }
}

/// A value per mesh face (internal and boundary), e.g. a face flux.
pub type SurfaceField<T> = Vec<T>;
