//! Fields on a sub-domain: every processor patch carries a [`BoundaryCondition::Processor`]
//! holding the halo cells' values (OpenFOAM's `processorFvPatchField`), so that the serial
//! explicit operators ([`crate::fvc`]) give on every own cell what they give on the global
//! mesh: the face value of a processor face is the weighted average of the own and the halo
//! cell with the global internal face's weight.
//!
//! A solver calls [`refresh`] once per change of a field's cell values (it communicates);
//! then `fvc::interpolate`, `fvc::grad` (Gauss linear, cell-limited), `fvc::sn_grad`,
//! `fvc::flux`, `fvc::div` and `fvc::surface_sum` on [`LocalMesh::mesh`] are those of the
//! global mesh on the own cells.

use super::{HaloExchange, HaloUpdate, LocalMesh};
use crate::boundary::BoundaryCondition;
use crate::error::{CfdError, CfdResult};
use crate::field::VolField;
use crate::value::FieldValue;
use xdem_core::comm::Communicator;
use xdem_core::{Mat3, Real, Vec3};

/// A value that the halo exchange can carry: scalars, vectors (rotated across a rotational
/// processorCyclic) and tensors such as a vector's gradient (turned as `R G Rᵀ`).
pub trait HaloValue: Copy {
    /// The zero value (fills a halo before the exchange).
    fn halo_zero() -> Self;

    /// `halo[s]` ← the owning rank's `owned` value of the cell behind halo slot `s`, turned to
    /// this side. Collective.
    ///
    /// # Errors
    /// As [`HaloUpdate::update`], on every rank.
    fn exchange<C: Communicator + ?Sized>(
        halo: &HaloExchange<'_, C>,
        local: &LocalMesh,
        owned: &[Self],
        out: &mut [Self],
    ) -> CfdResult<()>;
}

impl HaloValue for Real {
    fn halo_zero() -> Self {
        0.0
    }

    fn exchange<C: Communicator + ?Sized>(
        halo: &HaloExchange<'_, C>,
        _: &LocalMesh,
        owned: &[Self],
        out: &mut [Self],
    ) -> CfdResult<()> {
        halo.update(owned, out)
    }
}

impl HaloValue for Vec3 {
    fn halo_zero() -> Self {
        Vec3::zeros()
    }

    fn exchange<C: Communicator + ?Sized>(
        halo: &HaloExchange<'_, C>,
        _: &LocalMesh,
        owned: &[Self],
        out: &mut [Self],
    ) -> CfdResult<()> {
        halo.update_vectors(owned, out)
    }
}

impl HaloValue for Mat3 {
    fn halo_zero() -> Self {
        Mat3::zeros()
    }

    /// Column by column (each column rotated as a vector: `R G`), then `· Rᵀ` where a slot
    /// has a rotation.
    fn exchange<C: Communicator + ?Sized>(
        halo: &HaloExchange<'_, C>,
        local: &LocalMesh,
        owned: &[Self],
        out: &mut [Self],
    ) -> CfdResult<()> {
        let mut column = vec![Vec3::zeros(); out.len()];
        for j in 0..3 {
            let mine: Vec<Vec3> = owned.iter().map(|g| g.column(j).into_owned()).collect();
            halo.update_vectors(&mine, &mut column)?;
            for (o, c) in out.iter_mut().zip(&column) {
                o.set_column(j, c);
            }
        }
        for (o, slot) in out.iter_mut().zip(local.halo()) {
            if let Some(r) = slot.rotation {
                *o *= r.transpose();
            }
        }
        Ok(())
    }
}

/// [`VolField::new`] on a sub-domain: `conditions` for the global patches (as on the global
/// mesh; a patch may have no faces here), and a [`BoundaryCondition::Processor`] on every
/// processor patch, its halo values `initial` until the first [`refresh`].
///
/// # Errors
/// As [`VolField::new`]; [`CfdError::IncompatibleBoundaryCondition`] if `conditions` name a
/// processor patch.
pub fn local_field<T: FieldValue>(
    local: &LocalMesh,
    name: &str,
    initial: T,
    conditions: Vec<(&str, BoundaryCondition<T>)>,
) -> CfdResult<VolField<T>> {
    let patches = local.mesh().patches();
    let mut all = conditions;
    for pp in local.processor_patches() {
        let patch = &patches[pp.patch].name;
        if let Some((_, c)) = all.iter().find(|(p, _)| p == patch) {
            return Err(CfdError::IncompatibleBoundaryCondition {
                field: name.to_string(),
                patch: patch.clone(),
                kind: "processor".into(),
                condition: c.keyword().to_string(),
            });
        }
    }
    for pp in local.processor_patches() {
        all.push((
            patches[pp.patch].name.as_str(),
            BoundaryCondition::Processor {
                neighbour: vec![initial; pp.size],
                weights: local.halo()[pp.slots()].iter().map(|s| s.weight).collect(),
            },
        ));
    }
    VolField::new(name, local.mesh(), initial, all)
}

/// The halo values of `field`, per halo slot, as its processor conditions hold them.
///
/// # Errors
/// [`CfdError::IncompatibleBoundaryCondition`] naming the field and the first processor patch
/// without a [`BoundaryCondition::Processor`] of the patch's size.
pub fn halo_values<T: FieldValue>(local: &LocalMesh, field: &VolField<T>) -> CfdResult<Vec<T>> {
    let mut out = Vec::with_capacity(local.halo_len());
    for pp in local.processor_patches() {
        out.extend_from_slice(processor_values(local, field, pp.patch)?);
    }
    Ok(out)
}

/// The neighbour values of processor patch `patch` of `field`.
fn processor_values<'f, T: FieldValue>(
    local: &LocalMesh,
    field: &'f VolField<T>,
    patch: usize,
) -> CfdResult<&'f [T]> {
    let size = local.mesh().patches()[patch].size;
    match field.boundary.get(patch).map(|b| &b.condition) {
        Some(BoundaryCondition::Processor { neighbour, weights })
            if neighbour.len() == size && weights.len() == size =>
        {
            Ok(neighbour)
        }
        other => Err(CfdError::IncompatibleBoundaryCondition {
            field: field.name.clone(),
            patch: local.mesh().patches()[patch].name.clone(),
            kind: "processor".into(),
            condition: other.map_or("none", |c| c.keyword()).to_string(),
        }),
    }
}

/// Refreshes the halo of `field`: its processor conditions get the neighbour ranks' current
/// cell values, then every boundary value is re-evaluated ([`VolField::correct_boundary`],
/// `face_flux` per local face deciding inlet/outlet as there). Collective: every rank calls
/// it for the same field at the same point.
///
/// # Errors
/// On every rank: [`CfdError::IncompatibleBoundaryCondition`] (this rank's, or
/// [`CfdError::Comm`] naming the rank) for a processor patch without its processor condition
/// or a field not of this sub-domain; [`CfdError::Comm`] if the exchange fails.
pub fn refresh<T: FieldValue + HaloValue, C: Communicator + ?Sized>(
    local: &LocalMesh,
    halo: &HaloExchange<'_, C>,
    field: &mut VolField<T>,
    face_flux: Option<&[Real]>,
) -> CfdResult<()> {
    let check = check_field(local, field);
    halo.agree(check)?;
    let mut values = vec![T::halo_zero(); local.halo_len()];
    T::exchange(halo, local, &field.values, &mut values)?;
    for pp in local.processor_patches() {
        if let BoundaryCondition::Processor { neighbour, .. } =
            &mut field.boundary[pp.patch].condition
        {
            neighbour.copy_from_slice(&values[pp.slots()]);
        }
    }
    field.correct_boundary(local.mesh(), face_flux);
    Ok(())
}

/// `field` is of `local`'s mesh (cells, patches) and has its processor conditions.
pub(crate) fn check_field<T: FieldValue>(local: &LocalMesh, field: &VolField<T>) -> CfdResult<()> {
    let mesh = local.mesh();
    for (what, expected, actual) in [
        ("cells", mesh.n_cells(), field.values.len()),
        ("patches", mesh.patches().len(), field.boundary.len()),
    ] {
        if expected != actual {
            return Err(xdem_core::CoreError::LengthMismatch {
                name: format!("{what} of field `{}` on rank {}", field.name, local.rank()),
                expected,
                actual,
            }
            .into());
        }
    }
    for pp in local.processor_patches() {
        processor_values(local, field, pp.patch)?;
    }
    Ok(())
}

/// The halo values of a per-cell quantity (e.g. a gradient): `out[s]` for halo slot `s`.
/// Collective.
///
/// # Errors
/// As [`HaloUpdate::update`], on every rank.
pub fn exchange<V: HaloValue, C: Communicator + ?Sized>(
    local: &LocalMesh,
    halo: &HaloExchange<'_, C>,
    owned: &[V],
) -> CfdResult<Vec<V>> {
    let mut out = vec![V::halo_zero(); halo.halo_len()];
    V::exchange(halo, local, owned, &mut out)?;
    Ok(out)
}
