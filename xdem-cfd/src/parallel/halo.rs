//! The halo exchange of a decomposed field (OpenFOAM's `processorFvPatchField` swap): every
//! rank sends each neighbour rank the values of its own cells next to their shared processor
//! faces and receives the neighbour's values into the halo slots of those faces.
//!
//! One message per neighbour rank and direction, raw little-endian `f64` in the face order of
//! the processor patch (the same order on both sides, see [`super::local_mesh`]); vectors as
//! `x, y, z` per face. No encoding overhead and the same bytes on every transport.

use super::{HaloUpdate, LocalMesh};
use crate::error::{CfdError, CfdResult};
use std::ops::Range;
use xdem_core::comm::{CommError, Communicator, agree_outcome as agree};
use xdem_core::{CoreError, Mat3, Real, Vec3};

/// What this rank exchanges with one neighbour rank.
#[derive(Debug, Clone)]
struct Neighbour {
    rank: usize,
    /// Own cells to send, in face order.
    send: Vec<usize>,
    /// Halo slots to fill, in face order.
    slots: Range<usize>,
}

/// The halo exchange of one rank's sub-domain over a communicator (MPI or
/// [`xdem_core::comm::LocalRanks`]).
#[derive(Debug)]
pub struct HaloExchange<'c, C: Communicator + ?Sized> {
    comm: &'c C,
    neighbours: Vec<Neighbour>,
    /// Slots across a rotational cyclic, with the rotation of their vectors.
    rotations: Vec<(usize, Mat3)>,
    n_owned: usize,
    halo_len: usize,
}

fn length(name: &str, expected: usize, actual: usize) -> CfdResult<()> {
    if expected == actual {
        Ok(())
    } else {
        Err(CoreError::LengthMismatch {
            name: name.into(),
            expected,
            actual,
        }
        .into())
    }
}

impl<'c, C: Communicator + ?Sized> HaloExchange<'c, C> {
    /// The exchange of `local` on `comm`. Collective: every rank calls it.
    ///
    /// # Errors
    /// On every rank, [`CfdError::InvalidDecomposition`] if `comm` is not of `local`'s ranks
    /// or rank (naming both), as this rank's error or [`CfdError::Comm`] naming the rank that
    /// failed.
    pub fn new(local: &LocalMesh, comm: &'c C) -> CfdResult<Self> {
        let check = if comm.size() != local.ranks() || comm.rank() != local.rank() {
            Err(CfdError::InvalidDecomposition {
                ranks: local.ranks(),
                reason: format!(
                    "the sub-domain of rank {} is exchanged on rank {} of a communicator of {} \
                     ranks",
                    local.rank(),
                    comm.rank(),
                    comm.size()
                ),
            })
        } else {
            Ok(())
        };
        agree(comm, check)?;
        let owner = local.mesh().owner();
        // One message per neighbour rank: its patches are consecutive, and so are their slots.
        let mut neighbours: Vec<Neighbour> = Vec::new();
        for p in local.processor_patches() {
            match neighbours.last_mut() {
                Some(n) if n.rank == p.neighbour_rank => {
                    n.send.extend(p.faces().map(|f| owner[f]));
                    n.slots.end = p.slots().end;
                }
                _ => neighbours.push(Neighbour {
                    rank: p.neighbour_rank,
                    send: p.faces().map(|f| owner[f]).collect(),
                    slots: p.slots(),
                }),
            }
        }
        let rotations = local
            .halo()
            .iter()
            .enumerate()
            .filter_map(|(s, slot)| slot.rotation.map(|r| (s, r)))
            .collect();
        Ok(HaloExchange {
            comm,
            neighbours,
            rotations,
            n_owned: local.n_owned(),
            halo_len: local.halo_len(),
        })
    }

    /// The communicator the exchange runs on.
    pub fn comm(&self) -> &'c C {
        self.comm
    }

    /// Every rank returns an error if any rank passes one: its own where it has one, else
    /// [`CfdError::Comm`] naming the failed rank. Collective: call it before a collective that
    /// a rank could otherwise skip.
    ///
    /// # Errors
    /// As described.
    pub fn agree(&self, local: CfdResult<()>) -> CfdResult<()> {
        agree(self.comm, local)
    }

    /// [`HaloUpdate::update`] for a vector field: `halo[s]` ← the owning rank's value of the
    /// cell behind halo slot `s`, rotated to this side across a rotational cyclic cut by the
    /// decomposition ([`super::HaloSlot::rotation`]).
    ///
    /// # Errors
    /// As [`HaloUpdate::update`].
    pub fn update_vectors(&self, owned: &[Vec3], halo: &mut [Vec3]) -> CfdResult<()> {
        self.swap(
            owned.len(),
            halo.len(),
            3,
            |cell, bytes| {
                for v in owned[cell].iter() {
                    bytes.extend_from_slice(&v.to_le_bytes());
                }
            },
            |slot, values| halo[slot] = Vec3::new(values[0], values[1], values[2]),
        )?;
        for &(slot, rotation) in &self.rotations {
            halo[slot] = rotation * halo[slot];
        }
        Ok(())
    }

    /// Checks the lengths on every rank, then sends `width` values per face packed by `pack`
    /// and unpacks the received ones per slot with `unpack`.
    fn swap(
        &self,
        owned_len: usize,
        halo_len: usize,
        width: usize,
        pack: impl Fn(usize, &mut Vec<u8>),
        mut unpack: impl FnMut(usize, &[Real]),
    ) -> CfdResult<()> {
        let check = length("owned (values per own cell)", self.n_owned, owned_len)
            .and_then(|()| length("halo (values per halo slot)", self.halo_len, halo_len));
        agree(self.comm, check)?;
        let outgoing: Vec<(usize, Vec<u8>)> = self
            .neighbours
            .iter()
            .map(|n| {
                let mut bytes = Vec::with_capacity(8 * width * n.send.len());
                for &cell in &n.send {
                    pack(cell, &mut bytes);
                }
                (n.rank, bytes)
            })
            .collect();
        let sources: Vec<usize> = self.neighbours.iter().map(|n| n.rank).collect();
        let received = self.comm.exchange(&outgoing, &sources)?;
        let mut values = vec![0.0; width];
        for (n, bytes) in self.neighbours.iter().zip(&received) {
            let expected = 8 * width * n.slots.len();
            if bytes.len() != expected {
                return Err(CommError::Malformed {
                    peer: n.rank,
                    detail: format!("{} bytes of halo values, expected {expected}", bytes.len()),
                }
                .into());
            }
            for (slot, chunk) in n.slots.clone().zip(bytes.chunks_exact(8 * width)) {
                for (value, b) in values.iter_mut().zip(chunk.chunks_exact(8)) {
                    let mut le = [0u8; 8];
                    le.copy_from_slice(b);
                    *value = Real::from_le_bytes(le);
                }
                unpack(slot, &values);
            }
        }
        Ok(())
    }
}

impl<C: Communicator + ?Sized> HaloUpdate for HaloExchange<'_, C> {
    fn halo_len(&self) -> usize {
        self.halo_len
    }

    /// Checks the lengths on every rank (so that a wrong length on one rank fails every rank
    /// instead of leaving its neighbours waiting), then exchanges.
    fn update(&self, owned: &[Real], halo: &mut [Real]) -> CfdResult<()> {
        self.swap(
            owned.len(),
            halo.len(),
            1,
            |cell, bytes| bytes.extend_from_slice(&owned[cell].to_le_bytes()),
            |slot, values| halo[slot] = values[0],
        )
    }
}
