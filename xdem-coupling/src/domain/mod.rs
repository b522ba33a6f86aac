//! Where the particles and the gas of a coupled world are coupled: on one whole mesh
//! ([`SerialCoupling`], the default) or on one rank's sub-domain of a decomposed run
//! ([`DecomposedCoupling`], issue #20).
//!
//! The coupling step ([`crate::CoupledWorld::step`]) is the same code in both; what differs
//! is behind [`CouplingDomain`]: where a particle is located, how its volume and its sources
//! reach the cells (on a sub-domain, the parts of a particle that fall in another rank's cells
//! are sent to that rank), the heat the gas held back handed to the particles, and the
//! agreement of the ranks (an error on one rank reaches every rank before the next
//! collective; the ledger is summed over the ranks). On one whole mesh none of it
//! communicates and the arithmetic is the serial world's, bit for bit.

mod decomposed;
mod rows;

pub use decomposed::DecomposedCoupling;

use crate::CouplingError;
use crate::exchange::{ExchangeTotals, ParticleExchange};
use crate::interpolation::SpeciesMap;
use crate::ledger::StepLedger;
use crate::location::{CellLocator, Located};
use crate::void_fraction::{VoidFractionField, VoidFractionParams};
use crate::world::{CouplingParams, CouplingParts, FixedPair};
use xdem_cfd::fluid::Exchange;
use xdem_cfd::mesh::Mesh;
use xdem_core::{Mat3, Real, Vec3};

mod sealed {
    /// Only this crate's domains implement [`super::CouplingDomain`].
    pub trait Sealed {}
}

/// Where a coupled world couples its particles and its gas: [`SerialCoupling`] (one whole
/// mesh) or [`DecomposedCoupling`] (one rank of a decomposed run). Sealed: the two are this
/// crate's; their methods are the world's business.
pub trait CouplingDomain: sealed::Sealed {
    /// Whether this domain couples a world of `parts` with `params`.
    ///
    /// # Errors
    /// [`CouplingError::NotDecomposed`] naming what a decomposed world cannot do yet.
    #[doc(hidden)]
    fn supports(&self, parts: CouplingParts, params: &CouplingParams) -> Result<(), CouplingError>;

    /// Locates the particles at `positions` in the gas `mesh` (the sub-domain's on a rank),
    /// walking from `previous` cells where given, into `out` (cells of `mesh`).
    ///
    /// # Errors
    /// [`CouplingError::ParticleOutsideMesh`] naming a particle outside the (whole) mesh;
    /// on a rank, [`CouplingError::Decomposition`] for a particle in another rank's cells.
    #[doc(hidden)]
    fn locate(
        &mut self,
        locator: &CellLocator,
        mesh: &Mesh,
        positions: &[Vec3],
        ids: &[u64],
        previous: &[usize],
        out: &mut Vec<Located>,
    ) -> Result<(), CouplingError>;

    /// ε_f of the cells of `mesh` and the particles' weights (see
    /// [`crate::void_fraction::compute_void_fraction`]); collective on ranks.
    ///
    /// # Errors
    /// As [`crate::void_fraction::compute_void_fraction`], on every rank.
    #[doc(hidden)]
    #[allow(clippy::too_many_arguments)]
    fn void_fraction(
        &mut self,
        mesh: &Mesh,
        locator: &CellLocator,
        params: &VoidFractionParams,
        radii: &[Real],
        ids: &[u64],
        located: &[Located],
    ) -> Result<VoidFractionField, CouplingError>;

    /// The gas's exchange terms from the particles' step averages (see
    /// [`crate::exchange::assemble_exchange`]); collective on ranks. The totals are this
    /// rank's particles and cells (summed over the ranks by [`CouplingDomain::sum_ledger`]).
    ///
    /// # Errors
    /// As [`crate::exchange::assemble_exchange`].
    #[doc(hidden)]
    #[allow(clippy::too_many_arguments)]
    fn exchange(
        &mut self,
        mesh: &Mesh,
        field: &VoidFractionField,
        rotations: &[Mat3],
        gas_velocity: &[Vec3],
        particles: &[ParticleExchange],
        species: Option<&SpeciesMap>,
        gas_volume_fraction_rate: Vec<Real>,
    ) -> Result<(Exchange, ExchangeTotals), CouplingError>;

    /// Shares the heat the gas held back per cell (J/m³) among the particles in proportion to
    /// their part w_pc G_p of the cell's conductance G_c V_c: particle p takes
    /// Σ_c w_pc G_p q_c / G_c (J). Returns (particle, J) for the particles with a conductance
    /// (empty without the semi-implicit exchange); collective on ranks.
    ///
    /// # Errors
    /// [`CouplingError::Comm`] on ranks.
    #[doc(hidden)]
    fn heat_withheld(
        &mut self,
        field: &VoidFractionField,
        particles: &[ParticleExchange],
        cell_conductance: &[Real],
        withheld: &[Real],
    ) -> Result<Vec<(usize, Real)>, CouplingError>;

    /// Whether `flag` holds on any rank.
    ///
    /// # Errors
    /// [`CouplingError::Comm`] on ranks.
    #[doc(hidden)]
    fn any(&self, flag: bool) -> Result<bool, CouplingError>;

    /// Every rank returns an error if any rank passes one: its own where it has one, else
    /// [`CouplingError::Comm`] naming the rank that failed.
    ///
    /// # Errors
    /// As described.
    #[doc(hidden)]
    fn agree(&self, local: Result<(), CouplingError>) -> Result<(), CouplingError>;

    /// The fixed contact list of a static bed, when the domain made it (a decomposed world
    /// makes it from the whole bed before it is split); taken once.
    #[doc(hidden)]
    fn take_fixed_pairs(&mut self) -> Option<Vec<FixedPair>>;

    /// The other ranks' particles in the fixed contact list: slot `s` is pair index n + s of a
    /// rank with n particles.
    #[doc(hidden)]
    fn partners(&self) -> &[PartnerParticle];

    /// The slot of particle `id` among [`CouplingDomain::partners`].
    #[doc(hidden)]
    fn partner_slot(&self, id: u64) -> Option<usize>;

    /// Sends this rank's particles' radii and surface temperatures (by `ids`) to the ranks
    /// that hold them as partners, and takes the partners' from their owners. Collective.
    ///
    /// # Errors
    /// [`CouplingError::Comm`] on ranks.
    #[doc(hidden)]
    fn exchange_partners(
        &mut self,
        ids: &[u64],
        radii: &[Real],
        surface: &[Real],
    ) -> Result<(), CouplingError>;

    /// Hands the heat of the pairs whose second particle is a partner (`pairs[k]` with its
    /// second index at least `contact.len()`, flow `flows[k]`, W) to that particle's owner,
    /// and takes −Q of the pairs whose first particle is another rank's into `contact` (this
    /// rank's particles by `ids`). Collective.
    ///
    /// # Errors
    /// [`CouplingError::Comm`] on ranks.
    #[doc(hidden)]
    fn settle_pair_heat(
        &mut self,
        pairs: &[(usize, usize, u16)],
        flows: &[Real],
        ids: &[u64],
        contact: &mut [Real],
    ) -> Result<(), CouplingError>;

    /// The ledger of the whole run from this rank's (summed over the ranks in rank order; the
    /// time is kept).
    ///
    /// # Errors
    /// [`CouplingError::Comm`] on ranks.
    #[doc(hidden)]
    fn sum_ledger(&self, ledger: StepLedger) -> Result<StepLedger, CouplingError>;
}

/// [`CouplingDomain::agree`] on the outcome of a computation: its value where every rank
/// succeeded, this rank's error where it failed, the failed rank's elsewhere.
pub(crate) fn agreed<T, P: CouplingDomain + ?Sized>(
    domain: &P,
    outcome: Result<T, CouplingError>,
) -> Result<T, CouplingError> {
    match outcome {
        Ok(value) => domain.agree(Ok(())).map(|()| value),
        Err(e) => Err(domain.agree(Err(e)).expect_err("an error stays an error")),
    }
}

/// One whole mesh: the particles and the gas coupled on one process (threads through rayon),
/// without communication. The default domain of [`crate::CoupledWorld`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SerialCoupling;

impl sealed::Sealed for SerialCoupling {}

impl CouplingDomain for SerialCoupling {
    fn supports(
        &self,
        _parts: CouplingParts,
        _params: &CouplingParams,
    ) -> Result<(), CouplingError> {
        Ok(())
    }

    fn locate(
        &mut self,
        locator: &CellLocator,
        mesh: &Mesh,
        positions: &[Vec3],
        ids: &[u64],
        previous: &[usize],
        out: &mut Vec<Located>,
    ) -> Result<(), CouplingError> {
        locator.locate_all(mesh, positions, ids, previous, out)
    }

    fn void_fraction(
        &mut self,
        mesh: &Mesh,
        locator: &CellLocator,
        params: &VoidFractionParams,
        radii: &[Real],
        ids: &[u64],
        located: &[Located],
    ) -> Result<VoidFractionField, CouplingError> {
        crate::void_fraction::compute_void_fraction(mesh, locator, params, radii, ids, located)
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
        crate::exchange::assemble_exchange(
            mesh,
            field,
            rotations,
            gas_velocity,
            particles,
            species,
            gas_volume_fraction_rate,
        )
    }

    fn heat_withheld(
        &mut self,
        field: &VoidFractionField,
        particles: &[ParticleExchange],
        cell_conductance: &[Real],
        withheld: &[Real],
    ) -> Result<Vec<(usize, Real)>, CouplingError> {
        if withheld.is_empty() || cell_conductance.is_empty() {
            return Ok(Vec::new());
        }
        Ok(local_withheld_shares(
            field,
            particles,
            cell_conductance,
            withheld,
        ))
    }

    fn any(&self, flag: bool) -> Result<bool, CouplingError> {
        Ok(flag)
    }

    fn agree(&self, local: Result<(), CouplingError>) -> Result<(), CouplingError> {
        local
    }

    fn sum_ledger(&self, ledger: StepLedger) -> Result<StepLedger, CouplingError> {
        Ok(ledger)
    }

    fn take_fixed_pairs(&mut self) -> Option<Vec<FixedPair>> {
        None
    }

    fn partners(&self) -> &[PartnerParticle] {
        &[]
    }

    fn partner_slot(&self, _id: u64) -> Option<usize> {
        None
    }

    fn exchange_partners(
        &mut self,
        _ids: &[u64],
        _radii: &[Real],
        _surface: &[Real],
    ) -> Result<(), CouplingError> {
        Ok(())
    }

    fn settle_pair_heat(
        &mut self,
        _pairs: &[(usize, usize, u16)],
        _flows: &[Real],
        _ids: &[u64],
        _contact: &mut [Real],
    ) -> Result<(), CouplingError> {
        Ok(())
    }
}

/// Another rank's particle next to one of this rank's in a static bed's fixed contact list:
/// what the contact heat of their pair needs of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PartnerParticle {
    /// Its id.
    pub id: u64,
    /// The rank owning it.
    pub rank: usize,
    /// Its centre, m (fixed: a static bed).
    pub position: Vec3,
    /// Its radius at the start of the step, m (it shrinks with its conversion).
    pub radius: Real,
    /// Its surface temperature at the start of the step, K.
    pub surface_temperature: Real,
}

/// The shares of [`CouplingDomain::heat_withheld`] over the cells of `field`'s weights.
fn local_withheld_shares(
    field: &VoidFractionField,
    particles: &[ParticleExchange],
    cell_conductance: &[Real],
    withheld: &[Real],
) -> Vec<(usize, Real)> {
    particles
        .iter()
        .enumerate()
        .filter(|(_, x)| x.heat_conductance != 0.0)
        .map(|(p, x)| {
            let share: Real = field
                .weights_of(p)
                .map(|(c, w)| w * x.heat_conductance * withheld[c] / cell_conductance[c])
                .sum();
            (p, share)
        })
        .collect()
}
