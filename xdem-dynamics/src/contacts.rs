//! [`ContactSet`]: the Verlet neighbour list of particle pairs and particle–wall pairs, with the
//! contact history of each stored alongside.
//!
//! The list holds every pair whose surfaces were closer than the skin at the last rebuild, so
//! it stays valid until some particle (or wall) has moved more than half the skin. It is state,
//! not scratch: the histories are the memory of the tangential and rolling springs. At each
//! rebuild the history of a pair is carried over by the pair's persistent particle ids, so it
//! survives rebuilds and spatial re-sorts.

use crate::contact::ContactHistory;
use xdem_core::{Real, Vec3};

/// A particle–particle neighbour pair: `first` and `second` are current particle indices, the
/// first with the lower persistent id; `image` is the boundary image of the second seen from
/// the first ([`crate::boundary::IDENTITY_IMAGE`] without periodic or cyclic boundaries).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct PairEntry {
    /// Index of the first particle (the one with the lower id). Saved as `i`.
    #[serde(rename = "i")]
    pub first: u32,
    /// Index of the second particle. Saved as `j`.
    #[serde(rename = "j")]
    pub second: u32,
    /// Image code of the second particle (see [`crate::boundary::ImageTable`]).
    pub image: u16,
}

/// A particle–wall neighbour pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct WallEntry {
    /// Particle index.
    pub particle: u32,
    /// Wall index in the wall slice passed to the pipeline.
    pub wall: u32,
}

/// Neighbour pairs with their contact histories (`H` is the model's
/// [`crate::ContactModel::History`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactSet<H> {
    /// Particle–particle neighbour pairs, grouped by `first` in index order (read through
    /// [`ContactSet::pairs`]: the force pass relies on every index being below
    /// `indexed_for`, which only the pipeline and the checkpoint reader establish).
    pub(crate) pairs: Vec<PairEntry>,
    /// History of each pair (default when the pair is not in contact).
    pub history: Vec<H>,
    /// Particle–wall neighbour pairs, grouped by particle in index order.
    pub wall_pairs: Vec<WallEntry>,
    /// History of each particle–wall pair.
    pub wall_history: Vec<H>,
    /// `pairs[i_start[p]..i_start[p+1]]` are the pairs with `first == p`.
    #[serde(skip)]
    pub(crate) i_start: Vec<u32>,
    /// `j_pairs[j_start[p]..j_start[p+1]]` are the indices of the pairs with `second == p`,
    /// ascending.
    #[serde(skip)]
    pub(crate) j_start: Vec<u32>,
    #[serde(skip)]
    pub(crate) j_pairs: Vec<u32>,
    /// `j_slot[k]` is the position of pair `k` in `j_pairs` (the inverse permutation).
    #[serde(skip)]
    pub(crate) j_slot: Vec<u32>,
    /// `wall_pairs[wall_start[p]..wall_start[p+1]]` belong to particle `p`.
    #[serde(skip)]
    pub(crate) wall_start: Vec<u32>,
    /// Neighbour pairs with a non-spherical body (evaluated by the narrow phase, not the
    /// sphere pass), grouped by `first` in index order.
    pub(crate) shaped_pairs: Vec<PairEntry>,
    /// Wall neighbours of non-spherical bodies, grouped by particle in index order.
    pub(crate) shaped_wall_pairs: Vec<WallEntry>,
    /// Histories of the touching parts of non-spherical pairs, sorted by key (they are keyed
    /// by ids, so they need no carrying across rebuilds).
    pub part_history: Vec<PartHistory<H>>,
    /// Histories of the touching parts of non-spherical bodies and walls, sorted by key.
    pub part_wall_history: Vec<PartHistory<H>>,
    /// Histories handed in by [`ContactSet::restore`], applied at the next rebuild.
    pub(crate) restored: Option<Restored<H>>,
    /// The particle count the pairs were indexed for (every pair index is below it).
    #[serde(skip)]
    pub(crate) indexed_for: Option<usize>,
}

impl<H> Default for ContactSet<H> {
    fn default() -> Self {
        Self {
            pairs: Vec::new(),
            history: Vec::new(),
            wall_pairs: Vec::new(),
            wall_history: Vec::new(),
            i_start: Vec::new(),
            j_start: Vec::new(),
            j_pairs: Vec::new(),
            j_slot: Vec::new(),
            wall_start: Vec::new(),
            shaped_pairs: Vec::new(),
            shaped_wall_pairs: Vec::new(),
            part_history: Vec::new(),
            part_wall_history: Vec::new(),
            restored: None,
            indexed_for: None,
        }
    }
}

/// Keyed particle–particle and particle–wall histories waiting for the next rebuild.
pub(crate) type Restored<H> = (Vec<KeyedHistory<H>>, Vec<KeyedHistory<H>>);

/// A contact history keyed by the ids of the bodies (for carrying across rebuilds and for
/// restarts).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct KeyedHistory<H> {
    /// (lower particle id, higher particle id), or (particle id, wall index) for walls.
    pub key: (u64, u64),
    /// The history.
    pub history: H,
}

/// Which contact of a non-spherical body a [`PartHistory`] belongs to.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
pub struct PartKey {
    /// Id of the first body (the lower id of a pair, the particle of a wall contact).
    pub first: u64,
    /// Id of the second body, or the wall index.
    pub second: u64,
    /// (part of the first body) << 32 | (part of the second body; 0 for a wall).
    pub parts: u64,
    /// Which features of the two parts touch (see the narrow phase).
    pub feature: u64,
}

/// The history of one contact between parts of non-spherical bodies.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PartHistory<H> {
    /// Which contact.
    pub key: PartKey,
    /// Its history.
    pub history: H,
}

/// The history stored under `key` in the sorted `histories`, or the default.
pub(crate) fn find_part_history<H: ContactHistory>(
    histories: &[PartHistory<H>],
    key: &PartKey,
) -> H {
    histories
        .binary_search_by(|h| h.key.cmp(key))
        .map_or_else(|_| H::default(), |found| histories[found].history)
}

impl<H: ContactHistory> ContactSet<H> {
    /// Number of neighbour pairs involving a non-spherical body.
    pub fn shaped_pair_count(&self) -> usize {
        self.shaped_pairs.len()
    }

    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of particle–particle neighbour pairs.
    pub fn pair_count(&self) -> usize {
        self.pairs.len()
    }

    /// The particle–particle neighbour pairs, grouped by first particle in index order.
    pub fn pairs(&self) -> &[PairEntry] {
        &self.pairs
    }

    /// Non-default particle–particle histories keyed by (lower id, higher id), sorted by key.
    pub fn keyed_pair_history(&self, ids: &[u64]) -> Vec<KeyedHistory<H>> {
        let mut out: Vec<KeyedHistory<H>> = self
            .pairs
            .iter()
            .zip(&self.history)
            .filter(|(_, h)| **h != H::default())
            .map(|(p, h)| KeyedHistory {
                key: (ids[p.first as usize], ids[p.second as usize]),
                history: *h,
            })
            .collect();
        out.sort_unstable_by_key(|k| k.key);
        out
    }

    /// Non-default particle–wall histories keyed by (particle id, wall index), sorted by key.
    pub fn keyed_wall_history(&self, ids: &[u64]) -> Vec<KeyedHistory<H>> {
        let mut out: Vec<KeyedHistory<H>> = self
            .wall_pairs
            .iter()
            .zip(&self.wall_history)
            .filter(|(_, h)| **h != H::default())
            .map(|(p, h)| KeyedHistory {
                key: (ids[p.particle as usize], u64::from(p.wall)),
                history: *h,
            })
            .collect();
        out.sort_unstable_by_key(|k| k.key);
        out
    }

    /// A set that will pick up the given keyed histories at its first rebuild (a restart:
    /// save [`ContactSet::keyed_pair_history`] and [`ContactSet::keyed_wall_history`] with the
    /// particle set, restore them here).
    pub fn restore(pair_history: Vec<KeyedHistory<H>>, wall_history: Vec<KeyedHistory<H>>) -> Self {
        let mut pair_history = pair_history;
        let mut wall_history = wall_history;
        pair_history.sort_unstable_by_key(|k| k.key);
        wall_history.sort_unstable_by_key(|k| k.key);
        Self {
            restored: Some((pair_history, wall_history)),
            ..Self::default()
        }
    }

    /// Rebuilds the per-particle index ranges after `pairs` and `wall_pairs` were refilled;
    /// `ids` are the particles' ids, in storage order.
    ///
    /// The reactions a particle receives are slotted in ascending id of the other body, so
    /// that their sum has an order that does not depend on where the particles are stored
    /// (which follows the neighbour grid, and so the domain's bounding box or, on MPI, the
    /// decomposition).
    pub(crate) fn index(&mut self, ids: &[u64]) {
        let n = ids.len();
        debug_assert!(
            self.pairs
                .iter()
                .all(|p| (p.first as usize) < n && (p.second as usize) < n)
        );
        self.indexed_for = Some(n);
        self.i_start.clear();
        self.i_start.resize(n + 1, 0);
        self.j_start.clear();
        self.j_start.resize(n + 1, 0);
        for p in &self.pairs {
            self.i_start[p.first as usize + 1] += 1;
            self.j_start[p.second as usize + 1] += 1;
        }
        for k in 0..n {
            self.i_start[k + 1] += self.i_start[k];
            self.j_start[k + 1] += self.j_start[k];
        }
        self.j_pairs.clear();
        self.j_pairs.resize(self.pairs.len(), 0);
        self.j_slot.clear();
        self.j_slot.resize(self.pairs.len(), 0);
        let mut fill: Vec<u32> = self.j_start[..n].to_vec();
        // The pairs of one first body are contiguous: visit the first bodies by id (ids are
        // unique, so the unstable sort is deterministic).
        let mut by_id: Vec<u32> = (0..n as u32).collect();
        by_id.sort_unstable_by_key(|&k| ids[k as usize]);
        for &first in &by_id {
            let first = first as usize;
            for k in self.i_start[first] as usize..self.i_start[first + 1] as usize {
                let slot = &mut fill[self.pairs[k].second as usize];
                self.j_pairs[*slot as usize] = k as u32;
                self.j_slot[k] = *slot;
                *slot += 1;
            }
        }
        self.wall_start.clear();
        self.wall_start.resize(n + 1, 0);
        for w in &self.wall_pairs {
            self.wall_start[w.particle as usize + 1] += 1;
        }
        for k in 0..n {
            self.wall_start[k + 1] += self.wall_start[k];
        }
    }
}

/// A particle–particle contact with positive overlap, as exposed to other crates (contact heat
/// conduction, force-chain output).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ParticleContact {
    /// Index of the first particle (serialised as `i`).
    #[serde(rename = "i")]
    pub first: usize,
    /// Index of the second particle (serialised as `j`).
    #[serde(rename = "j")]
    pub second: usize,
    /// Persistent id of the first particle (serialised as `id_i`).
    #[serde(rename = "id_i")]
    pub first_id: u64,
    /// Persistent id of the second particle (serialised as `id_j`).
    #[serde(rename = "id_j")]
    pub second_id: u64,
    /// Unit normal from the first particle towards the second (its image across a boundary),
    /// in the first particle's frame.
    pub normal: Vec3,
    /// Overlap δ, m.
    pub overlap: Real,
    /// Hertzian contact radius √(R* δ), m.
    pub contact_radius: Real,
    /// Image code of the second particle.
    pub image: u16,
}

/// A particle–wall contact with positive overlap.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WallContact {
    /// Particle index.
    pub particle: usize,
    /// Persistent particle id.
    pub id: u64,
    /// Wall index.
    pub wall: usize,
    /// Unit normal from the particle towards the wall.
    pub normal: Vec3,
    /// Overlap δ, m.
    pub overlap: Real,
    /// Contact radius √(r δ), m.
    pub contact_radius: Real,
}
