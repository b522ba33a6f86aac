//! [`DecomposedCoupling`]: one rank's part of a coupled world whose gas is decomposed
//! (co-located partitions: the rank holds the gas cells of its sub-domain and the particles
//! whose centre lies in them).
//!
//! Every rank keeps the whole mesh to locate its particles and split them over cells exactly
//! as the serial world does (the same bits); the parts of a particle that fall in another
//! rank's cells — its volume for ε_f, its drag, heat and species for the gas — are sent to that
//! rank as rows (global cell, weight, values) and added there in a fixed order (this rank's
//! particles in storage order, then the rows of the other ranks in rank order), so a run on a
//! given number of ranks is reproducible to the bit and runs on different numbers agree to
//! round-off. The smoothing of the solid fraction crosses the processor faces through the
//! gas's halo, and the heat the gas held back goes back to the particles the same way it came.

use super::rows::{Rows, parse_words, send_to_owners, words};
use super::{CouplingDomain, PartnerParticle, local_withheld_shares, sealed};
use crate::CouplingError;
use crate::exchange::{ExchangeSums, ExchangeTotals, ParticleExchange, check_exchange_lengths};
use crate::interpolation::{InterpolationMethod, SpeciesMap};
use crate::ledger::StepLedger;
use crate::location::{CellLocator, Located, LocatorParams};
use crate::void_fraction::{
    SmoothingHalo, SmoothingLinks, VoidFractionField, VoidFractionParams, clamped_field,
    smooth_solid_volume, sphere_volume, split_particles,
};
use crate::world::{CouplingParams, CouplingParts, FixedPair, Motion};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use xdem_cfd::fluid::Exchange;
use xdem_cfd::mesh::Mesh;
use xdem_cfd::parallel::{CellDecomposition, HaloExchange, HaloUpdate, LocalMesh};
use xdem_core::comm::{CommError, Communicator, agree_outcome as agree};
use xdem_core::{Mat3, Real, Species, Vec3};

/// Not a cell of this rank (in [`DecomposedCoupling`]'s global → local map).
const ELSEWHERE: usize = usize::MAX;

/// Values per exchange row after the weight: β, F (3), heat, G, M, then the species.
const EXCHANGE_WIDTH: usize = 8;

/// One rank of a coupled world on a decomposed gas (see the module docs). Made by
/// [`crate::CoupledWorldBuilder::build_decomposed`].
pub struct DecomposedCoupling<'c, C: Communicator + ?Sized> {
    comm: &'c C,
    /// The whole mesh, on every rank.
    global: Mesh,
    /// A locator on the whole mesh.
    locator: CellLocator,
    /// The rank owning every global cell.
    owners: Vec<usize>,
    /// Global cell → this rank's cell ([`ELSEWHERE`] if another rank's).
    local_of: Vec<usize>,
    local: LocalMesh,
    halo: HaloExchange<'c, C>,
    /// The smoothing's faces: the sub-domain's and its processor faces.
    links: SmoothingLinks,
    /// This rank's particles in the whole mesh (global cells).
    global_located: Vec<Located>,
    /// Per particle, its weights in other ranks' cells: CSR offsets and (global cell, w).
    remote_offsets: Vec<usize>,
    remote_weights: Vec<(usize, Real)>,
    /// The last exchange's rows: per destination rank, the (particle, weight) of each row.
    sent: Vec<(usize, Vec<(usize, Real)>)>,
    /// The last exchange's rows received: per source rank, this rank's cell of each row.
    received: Vec<(usize, Vec<usize>)>,
    /// The static bed's contact list made from the whole bed, until the world takes it.
    fixed_pairs: Option<Vec<FixedPair>>,
    /// The other ranks' particles in this rank's pairs, by (rank, id).
    partners: Vec<PartnerParticle>,
    partner_slots: HashMap<u64, usize>,
    /// Per rank, the ids of this rank's particles whose radius and surface temperature it
    /// needs (ascending).
    partner_sends: Vec<(usize, Vec<u64>)>,
    /// Per rank, the partner slots its values fill, in its order.
    partner_receives: Vec<(usize, Vec<usize>)>,
    /// Per rank, this rank's second particles of the pairs whose first particle is that
    /// rank's, in the contact list's order: their heat arrives in that order.
    heat_from: Vec<(usize, Vec<u64>)>,
}

impl<C: Communicator + ?Sized> std::fmt::Debug for DecomposedCoupling<'_, C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DecomposedCoupling")
            .field("rank", &self.local.rank())
            .field("ranks", &self.local.ranks())
            .field("cells", &self.local.n_owned())
            .field("halo", &self.local.halo_len())
            .finish_non_exhaustive()
    }
}

impl<'c, C: Communicator + ?Sized> DecomposedCoupling<'c, C> {
    /// This rank's coupling on `global` decomposed by `decomposition` (the decomposition of
    /// the gas solver's sub-domains), with a particle locator of `locator` settings on the
    /// whole mesh. Collective: every rank calls it with the same mesh and decomposition.
    ///
    /// # Errors
    /// On every rank: [`CouplingError::Decomposition`] if the decomposition has another
    /// number of sub-domains than `comm` ranks, or is not of `global`'s cells; the locator's
    /// and the halo's errors.
    pub fn new(
        global: &Mesh,
        decomposition: &CellDecomposition,
        comm: &'c C,
        locator: LocatorParams,
    ) -> Result<Self, CouplingError> {
        let rank = comm.rank();
        let check = if decomposition.ranks() != comm.size() {
            Err(CouplingError::Decomposition {
                reason: format!(
                    "the gas is decomposed into {} sub-domains for {} ranks",
                    decomposition.ranks(),
                    comm.size()
                ),
            })
        } else if decomposition.n_cells() != global.n_cells() {
            Err(CouplingError::Decomposition {
                reason: format!(
                    "the decomposition is of {} cells, the mesh has {}",
                    decomposition.n_cells(),
                    global.n_cells()
                ),
            })
        } else {
            Ok(())
        };
        agree(comm, check)?;
        let built = LocalMesh::new(global, decomposition, rank)
            .map_err(CouplingError::from)
            .and_then(|local| Ok((local, CellLocator::new(global, locator)?)));
        let (local, locator) = agree(comm, built)?;
        let halo = HaloExchange::new(&local, comm)?;
        let mut local_of = vec![ELSEWHERE; global.n_cells()];
        for (c, &g) in local.cell_to_global().iter().enumerate() {
            local_of[g] = c;
        }
        let mut links = SmoothingLinks::of(local.mesh());
        let mesh = local.mesh();
        for patch in local.processor_patches() {
            for (f, slot) in patch.faces().zip(patch.slots()) {
                let d = mesh.face_area_magnitudes()[f] * mesh.delta_coeffs()[f];
                links.halo.push((mesh.owner()[f], slot, d));
            }
        }
        Ok(Self {
            comm,
            global: global.clone(),
            locator,
            owners: decomposition.owners().to_vec(),
            local_of,
            local,
            halo,
            links,
            global_located: Vec::new(),
            remote_offsets: vec![0],
            remote_weights: Vec::new(),
            sent: Vec::new(),
            received: Vec::new(),
            fixed_pairs: None,
            partners: Vec::new(),
            partner_slots: HashMap::new(),
            partner_sends: Vec::new(),
            partner_receives: Vec::new(),
            heat_from: Vec::new(),
        })
    }

    /// Keeps the pairs of the whole bed's contact list `pairs` that hold one of this rank's
    /// particles (`owner_of`: every particle's rank; `positions`: every particle's centre) and
    /// sets up the partners: the other ranks' particles in them, whose radius and surface
    /// temperature come each step, and the pairs whose heat comes from the rank owning their
    /// first particle (which evaluates them).
    pub(crate) fn set_contact_list(
        &mut self,
        pairs: Vec<FixedPair>,
        owner_of: &HashMap<u64, usize>,
        position_of: &HashMap<u64, Vec3>,
    ) {
        let me = self.local.rank();
        let kept: Vec<FixedPair> = pairs
            .into_iter()
            .filter(|f| owner_of[&f.first] == me || owner_of[&f.second] == me)
            .collect();
        let mut partners: Vec<(usize, u64)> = Vec::new();
        let mut sends: BTreeMap<usize, BTreeSet<u64>> = BTreeMap::new();
        let mut heat_from: BTreeMap<usize, Vec<u64>> = BTreeMap::new();
        for f in &kept {
            let (first, second) = (owner_of[&f.first], owner_of[&f.second]);
            if first == me && second != me {
                partners.push((second, f.second));
            } else if second == me && first != me {
                sends.entry(first).or_default().insert(f.second);
                heat_from.entry(first).or_default().push(f.second);
            }
        }
        partners.sort_unstable();
        partners.dedup();
        self.partners = partners
            .iter()
            .map(|&(rank, id)| PartnerParticle {
                id,
                rank,
                position: position_of[&id],
                radius: 0.0,
                surface_temperature: 0.0,
            })
            .collect();
        self.partner_slots = partners
            .iter()
            .enumerate()
            .map(|(s, &(_, id))| (id, s))
            .collect();
        self.partner_receives.clear();
        for (s, &(rank, _)) in partners.iter().enumerate() {
            match self.partner_receives.last_mut() {
                Some((r, slots)) if *r == rank => slots.push(s),
                _ => self.partner_receives.push((rank, vec![s])),
            }
        }
        self.partner_sends = sends
            .into_iter()
            .map(|(rank, ids)| (rank, ids.into_iter().collect()))
            .collect();
        self.heat_from = heat_from.into_iter().collect();
        self.fixed_pairs = Some(kept);
    }

    /// This rank's sub-domain of the gas mesh.
    pub fn local(&self) -> &LocalMesh {
        &self.local
    }

    /// The whole gas mesh (every rank holds it).
    pub fn global_mesh(&self) -> &Mesh {
        &self.global
    }

    /// The rank owning global cell `cell` (`None` past the mesh).
    pub fn owner(&self, cell: usize) -> Option<usize> {
        self.owners.get(cell).copied()
    }

    /// The communicator.
    pub fn comm(&self) -> &'c C {
        self.comm
    }

    /// This rank's particles located in the whole mesh (global cells; the world's own
    /// locations are in the sub-domain's cells).
    pub fn global_locations(&self) -> &[Located] {
        &self.global_located
    }

    /// Where each of `positions` lies in the whole mesh (global cells), as every rank finds it:
    /// the particles of a world every rank read whole, before it is split.
    ///
    /// # Errors
    /// [`CouplingError::ParticleOutsideMesh`] naming the first particle outside the mesh.
    pub(crate) fn locate_globally(
        &self,
        positions: &[Vec3],
        ids: &[u64],
    ) -> Result<Vec<Located>, CouplingError> {
        let mut out = Vec::new();
        self.locator
            .locate_all(&self.global, positions, ids, &[], &mut out)?;
        Ok(out)
    }

    /// The weights of particle `p` in other ranks' cells: (global cell, w).
    fn remote_of(&self, p: usize) -> &[(usize, Real)] {
        &self.remote_weights[self.remote_offsets[p]..self.remote_offsets[p + 1]]
    }

    /// This rank's cell of global `cell` sent by `peer`.
    ///
    /// # Errors
    /// [`CommError::Malformed`] if the cell is not this rank's.
    fn own_cell(&self, cell: usize, peer: usize) -> Result<usize, CommError> {
        match self.local_of.get(cell) {
            Some(&c) if c != ELSEWHERE => Ok(c),
            _ => Err(CommError::Malformed {
                peer,
                detail: format!("a row for cell {cell}, which is not this rank's"),
            }),
        }
    }
}

impl<C: Communicator + ?Sized> SmoothingHalo for DecomposedCoupling<'_, C> {
    fn is_decomposed(&self) -> bool {
        true
    }

    fn halo_len(&self) -> usize {
        self.local.halo_len()
    }

    fn global_min(&self, value: Real) -> Result<Real, CouplingError> {
        Ok(-self.comm.all_reduce_max(-value)?)
    }

    fn update(&self, owned: &[Real], halo: &mut [Real]) -> Result<(), CouplingError> {
        Ok(self.halo.update(owned, halo)?)
    }
}

impl<C: Communicator + ?Sized> sealed::Sealed for DecomposedCoupling<'_, C> {}

impl<C: Communicator + ?Sized> CouplingDomain for DecomposedCoupling<'_, C> {
    fn supports(&self, parts: CouplingParts, params: &CouplingParams) -> Result<(), CouplingError> {
        let missing = if parts.motion == Motion::Moving {
            Some("a moving DEM (the particles of a decomposed world are a static bed)")
        } else if params.interpolation != InterpolationMethod::CellValue {
            Some("the gradient-corrected gas sampling (use InterpolationMethod::CellValue)")
        } else {
            None
        };
        match missing {
            Some(feature) => Err(CouplingError::NotDecomposed {
                feature: feature.into(),
            }),
            None => Ok(()),
        }
    }

    fn locate(
        &mut self,
        _locator: &CellLocator,
        _mesh: &Mesh,
        positions: &[Vec3],
        ids: &[u64],
        previous: &[usize],
        out: &mut Vec<Located>,
    ) -> Result<(), CouplingError> {
        let to_global = self.local.cell_to_global();
        let previous: Vec<usize> = previous.iter().map(|&c| to_global[c]).collect();
        let mut global = std::mem::take(&mut self.global_located);
        self.locator
            .locate_all(&self.global, positions, ids, &previous, &mut global)?;
        out.clear();
        for (k, l) in global.iter().enumerate() {
            let cell = self.local_of[l.cell];
            if cell == ELSEWHERE {
                return Err(CouplingError::Decomposition {
                    reason: format!(
                        "particle {} lies in cell {} of rank {}, not of rank {}",
                        ids[k],
                        l.cell,
                        self.owners[l.cell],
                        self.local.rank()
                    ),
                });
            }
            out.push(Located { cell, ..*l });
        }
        self.global_located = global;
        Ok(())
    }

    fn void_fraction(
        &mut self,
        _mesh: &Mesh,
        _locator: &CellLocator,
        params: &VoidFractionParams,
        radii: &[Real],
        ids: &[u64],
        _located: &[Located],
    ) -> Result<VoidFractionField, CouplingError> {
        let largest = self
            .comm
            .all_reduce_max(radii.iter().copied().fold(0.0, Real::max))?;
        let splits = split_particles(
            &self.global,
            &self.locator,
            params,
            radii,
            ids,
            &self.global_located,
            largest,
        );
        let splits = agree(self.comm, splits)?;
        let n = self.local.n_owned();
        let mut solid_volume = vec![0.0; n];
        let mut weight_offsets = vec![0];
        let (mut weight_cells, mut weight_values) = (Vec::new(), Vec::new());
        self.remote_offsets.clear();
        self.remote_offsets.push(0);
        self.remote_weights.clear();
        let mut rows: Vec<(usize, Rows)> = Vec::new();
        for (k, split) in splits.into_iter().enumerate() {
            let vp = sphere_volume(radii[k]);
            for (g, w) in split {
                match self.local_of[g] {
                    ELSEWHERE => {
                        self.remote_weights.push((g, w));
                        rows_for(&mut rows, self.owners[g], 1).push(g, &[w * vp]);
                    }
                    c => {
                        solid_volume[c] += w * vp;
                        weight_cells.push(c);
                        weight_values.push(w);
                    }
                }
            }
            weight_offsets.push(weight_cells.len());
            self.remote_offsets.push(self.remote_weights.len());
        }
        rows.sort_by_key(|(rank, _)| *rank);
        for (peer, bytes) in send_to_owners(self.comm, rows)? {
            for (g, v) in Rows::parse(&bytes, 1, peer)? {
                solid_volume[self.own_cell(g, peer)?] += v[0];
            }
        }
        if params.smoothing_length > 0.0 {
            let volumes = self.local.mesh().cell_volumes();
            smooth_solid_volume(volumes, &self.links, params, &mut solid_volume, &*self)?;
        }
        Ok(clamped_field(
            self.local.mesh().cell_volumes(),
            params,
            solid_volume,
            weight_offsets,
            weight_cells,
            weight_values,
        ))
    }

    fn exchange(
        &mut self,
        mesh: &Mesh,
        field: &VoidFractionField,
        rotations: &[Mat3],
        gas_velocity: &[Vec3],
        particles: &[ParticleExchange],
        species: Option<&SpeciesMap>,
        gas_volume_fraction_rate: Vec<Real>,
    ) -> Result<(Exchange, ExchangeTotals), CouplingError> {
        let lengths = check_exchange_lengths(mesh, field, rotations, gas_velocity, particles)
            .and_then(|()| {
                if self.remote_offsets.len() == particles.len() + 1 {
                    Ok(())
                } else {
                    Err(xdem_core::CoreError::LengthMismatch {
                        name: "particle weights in other ranks' cells".into(),
                        expected: particles.len(),
                        actual: self.remote_offsets.len().saturating_sub(1),
                    }
                    .into())
                }
            });
        agree(self.comm, lengths)?;
        let n_species = species.map_or(0, |m| m.gas_index.len());
        let heat_conductance = self.any(particles.iter().any(|x| x.heat_conductance != 0.0))?;
        let mass_conductance =
            species.is_some() && self.any(particles.iter().any(|x| x.mass_conductance != 0.0))?;
        let mut sums = ExchangeSums::new(
            mesh.n_cells(),
            heat_conductance,
            mass_conductance,
            n_species,
        );
        let width = EXCHANGE_WIDTH + n_species;
        let mut rows: Vec<(usize, Rows)> = Vec::new();
        let mut sent: Vec<(usize, Vec<(usize, Real)>)> = Vec::new();
        let mut values = Vec::with_capacity(width);
        for (p, x) in particles.iter().enumerate() {
            let x = sums.add_particle(&rotations[p], x);
            for (c, w) in field.weights_of(p) {
                sums.add(c, w, &x, gas_velocity);
            }
            for &(g, w) in self.remote_of(p) {
                values.clear();
                values.extend([w, x.drag_coefficient]);
                values.extend(x.drag_force.iter());
                values.extend([x.heat_to_gas, x.heat_conductance, x.mass_conductance]);
                values.extend(&x.species_to_gas[..n_species]);
                let owner = self.owners[g];
                rows_for(&mut rows, owner, width).push(g, &values);
                match sent.iter_mut().find(|(rank, _)| *rank == owner) {
                    Some((_, list)) => list.push((p, w)),
                    None => sent.push((owner, vec![(p, w)])),
                }
            }
        }
        rows.sort_by_key(|(rank, _)| *rank);
        sent.sort_by_key(|(rank, _)| *rank);
        self.sent = sent;
        self.received.clear();
        for (peer, bytes) in send_to_owners(self.comm, rows)? {
            let mut cells = Vec::new();
            for (g, v) in Rows::parse(&bytes, width, peer)? {
                let c = self.own_cell(g, peer)?;
                let mut species_to_gas = [0.0; Species::COUNT];
                species_to_gas[..n_species].copy_from_slice(&v[EXCHANGE_WIDTH..]);
                let x = ParticleExchange {
                    drag_coefficient: v[1],
                    drag_force: Vec3::new(v[2], v[3], v[4]),
                    heat_to_gas: v[5],
                    heat_conductance: v[6],
                    mass_conductance: v[7],
                    species_to_gas,
                };
                sums.add(c, v[0], &x, gas_velocity);
                cells.push(c);
            }
            self.received.push((peer, cells));
        }
        Ok(sums.finish(
            mesh.cell_volumes(),
            gas_velocity,
            field,
            species,
            gas_volume_fraction_rate,
        ))
    }

    fn heat_withheld(
        &mut self,
        field: &VoidFractionField,
        particles: &[ParticleExchange],
        cell_conductance: &[Real],
        withheld: &[Real],
    ) -> Result<Vec<(usize, Real)>, CouplingError> {
        let here = !withheld.is_empty() && !cell_conductance.is_empty();
        if !self.any(here)? {
            return Ok(Vec::new());
        }
        let value = |values: &[Real], c: usize| values.get(c).copied().unwrap_or(0.0);
        // The owners answer every row they received: the held-back heat and the conductance.
        let answers: Vec<(usize, Vec<u8>)> = self
            .received
            .iter()
            .map(|(peer, cells)| {
                let pairs: Vec<Real> = cells
                    .iter()
                    .flat_map(|&c| [value(withheld, c), value(cell_conductance, c)])
                    .collect();
                (*peer, words(&pairs))
            })
            .collect();
        let sources: Vec<usize> = self.sent.iter().map(|(rank, _)| *rank).collect();
        let replies = self.comm.exchange(&answers, &sources)?;
        // Per particle: its own cells' share, then the other ranks' answers in row order.
        let mut share = vec![0.0; particles.len()];
        if here {
            for (p, s) in local_withheld_shares(field, particles, cell_conductance, withheld) {
                share[p] = s;
            }
        }
        for ((peer, list), bytes) in self.sent.iter().zip(replies) {
            let pairs = parse_words(&bytes, 2 * list.len(), *peer)?;
            for (&(p, w), answer) in list.iter().zip(pairs.chunks_exact(2)) {
                let g = particles[p].heat_conductance;
                if g != 0.0 {
                    share[p] += w * g * answer[0] / answer[1];
                }
            }
        }
        Ok(particles
            .iter()
            .enumerate()
            .filter(|(_, x)| x.heat_conductance != 0.0)
            .map(|(p, _)| (p, share[p]))
            .collect())
    }

    fn any(&self, flag: bool) -> Result<bool, CouplingError> {
        Ok(self.comm.all_reduce_max(if flag { 1.0 } else { 0.0 })? > 0.0)
    }

    fn agree(&self, local: Result<(), CouplingError>) -> Result<(), CouplingError> {
        agree(self.comm, local)
    }

    fn take_fixed_pairs(&mut self) -> Option<Vec<FixedPair>> {
        self.fixed_pairs.take()
    }

    fn partners(&self) -> &[PartnerParticle] {
        &self.partners
    }

    fn partner_slot(&self, id: u64) -> Option<usize> {
        self.partner_slots.get(&id).copied()
    }

    fn exchange_partners(
        &mut self,
        ids: &[u64],
        radii: &[Real],
        surface: &[Real],
    ) -> Result<(), CouplingError> {
        let index_of = index_by_id(ids);
        let outgoing: Result<Vec<(usize, Vec<u8>)>, CouplingError> = self
            .partner_sends
            .iter()
            .map(|(rank, list)| {
                let mut values = Vec::with_capacity(2 * list.len());
                for id in list {
                    let k = own_particle(&index_of, *id)?;
                    values.extend([radii[k], surface[k]]);
                }
                Ok((*rank, words(&values)))
            })
            .collect();
        let outgoing = agree(self.comm, outgoing)?;
        let sources: Vec<usize> = self.partner_receives.iter().map(|(r, _)| *r).collect();
        let received = self.comm.exchange(&outgoing, &sources)?;
        for ((peer, slots), bytes) in self.partner_receives.iter().zip(received) {
            let values = parse_words(&bytes, 2 * slots.len(), *peer)?;
            for (&s, pair) in slots.iter().zip(values.chunks_exact(2)) {
                self.partners[s].radius = pair[0];
                self.partners[s].surface_temperature = pair[1];
            }
        }
        Ok(())
    }

    fn settle_pair_heat(
        &mut self,
        pairs: &[(usize, usize, u16)],
        flows: &[Real],
        ids: &[u64],
        contact: &mut [Real],
    ) -> Result<(), CouplingError> {
        let n = contact.len();
        let mut by_rank: BTreeMap<usize, Vec<Real>> = BTreeMap::new();
        for (&(_, j, _), &q) in pairs.iter().zip(flows) {
            if let Some(s) = j.checked_sub(n) {
                by_rank.entry(self.partners[s].rank).or_default().push(q);
            }
        }
        let outgoing: Vec<(usize, Vec<u8>)> = by_rank
            .into_iter()
            .map(|(rank, q)| (rank, words(&q)))
            .collect();
        // Every second particle must still be here (the DEM is public: one may be removed).
        let index_of = index_by_id(ids);
        let present = self
            .heat_from
            .iter()
            .flat_map(|(_, seconds)| seconds)
            .try_for_each(|&id| own_particle(&index_of, id).map(|_| ()));
        agree(self.comm, present)?;
        let sources: Vec<usize> = self.heat_from.iter().map(|(r, _)| *r).collect();
        let received = self.comm.exchange(&outgoing, &sources)?;
        for ((peer, seconds), bytes) in self.heat_from.iter().zip(received) {
            let flows = parse_words(&bytes, seconds.len(), *peer)?;
            for (&id, q) in seconds.iter().zip(flows) {
                contact[own_particle(&index_of, id)?] -= q;
            }
        }
        Ok(())
    }

    fn sum_ledger(&self, ledger: StepLedger) -> Result<StepLedger, CouplingError> {
        let mine = ledger_words(&ledger);
        let mut total = vec![0.0; mine.len()];
        for (peer, bytes) in self.comm.all_gather(&words(&mine))?.iter().enumerate() {
            for (t, v) in total.iter_mut().zip(parse_words(bytes, mine.len(), peer)?) {
                *t += v;
            }
        }
        Ok(ledger_from_words(ledger.time, &total))
    }
}

/// Storage index by particle id.
fn index_by_id(ids: &[u64]) -> HashMap<u64, usize> {
    ids.iter().enumerate().map(|(k, &id)| (id, k)).collect()
}

/// The storage index of this rank's particle `id` of the contact list.
///
/// # Errors
/// [`CouplingError::ParticleMismatch`] if the particle is gone (removed since the world was
/// built).
fn own_particle(index_of: &HashMap<u64, usize>, id: u64) -> Result<usize, CouplingError> {
    index_of
        .get(&id)
        .copied()
        .ok_or_else(|| CouplingError::ParticleMismatch {
            reason: format!(
                "particle {id} of the decomposed contact list is gone (a static bed keeps its \
                 particles)"
            ),
        })
}

/// The rows for `rank` in `rows` (made if new).
fn rows_for(rows: &mut Vec<(usize, Rows)>, rank: usize, width: usize) -> &mut Rows {
    let at = match rows.iter().position(|(r, _)| *r == rank) {
        Some(at) => at,
        None => {
            rows.push((rank, Rows::new(width)));
            rows.len() - 1
        }
    };
    &mut rows[at].1
}

/// The ledger's sums as one row of words (all but the time).
fn ledger_words(l: &StepLedger) -> Vec<Real> {
    let mut w = Vec::with_capacity(22);
    w.extend(l.impulse_on_particles.iter());
    w.extend(l.impulse_on_gas.iter());
    w.extend([
        l.heat_from_particles,
        l.heat_to_gas,
        l.heat_deferred,
        l.heat_returned,
        l.heat_to_ambient,
        l.contact_heat_sum,
        l.contact_heat_scale,
        l.heat_into_particles,
    ]);
    w.extend(l.elements_from_particles);
    w.extend(l.elements_to_gas);
    w
}

/// The inverse of [`ledger_words`].
fn ledger_from_words(time: Real, w: &[Real]) -> StepLedger {
    let four = |at: usize| [w[at], w[at + 1], w[at + 2], w[at + 3]];
    StepLedger {
        time,
        impulse_on_particles: Vec3::new(w[0], w[1], w[2]),
        impulse_on_gas: Vec3::new(w[3], w[4], w[5]),
        heat_from_particles: w[6],
        heat_to_gas: w[7],
        heat_deferred: w[8],
        heat_returned: w[9],
        heat_to_ambient: w[10],
        contact_heat_sum: w[11],
        contact_heat_scale: w[12],
        heat_into_particles: w[13],
        elements_from_particles: four(14),
        elements_to_gas: four(18),
    }
}
