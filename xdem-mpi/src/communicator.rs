//! [`MpiCommunicator`]: the seam's operations as MPI calls on `MPI_COMM_WORLD`.

use mpi::Count;
use mpi::datatype::PartitionMut;
use mpi::environment::Universe;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use xdem_core::comm::{CommError, Communicator as Seam};

/// Tag of the point-to-point messages of [`Seam::exchange`] (collectives use their
/// own MPI context, so they cannot be confused with it).
const EXCHANGE_TAG: i32 = 19;

/// The ranks of `MPI_COMM_WORLD` ([`MpiCommunicator::initialize`]), or of a part of them
/// ([`MpiCommunicator::split`]). The world's communicator owns the MPI environment: dropping
/// it finalizes MPI, so drop the parts first.
pub struct MpiCommunicator {
    world: SimpleCommunicator,
    _universe: Option<Universe>,
}

impl std::fmt::Debug for MpiCommunicator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MpiCommunicator")
            .field("rank", &self.rank())
            .field("size", &self.size())
            .finish()
    }
}

impl MpiCommunicator {
    /// Initializes MPI (once per process) and returns the world communicator.
    ///
    /// # Errors
    /// [`CommError::Transport`] if MPI was already initialized in this process.
    pub fn initialize() -> Result<Self, CommError> {
        let universe = mpi::initialize()
            .ok_or_else(|| CommError::Transport("MPI is already initialized".into()))?;
        Ok(MpiCommunicator {
            world: universe.world(),
            _universe: Some(universe),
        })
    }

    /// The ranks that pass the same `Some(group)`, as a communicator of their own (ranks
    /// numbered in the order of this one's); `None` for a rank that passes `None`. Every rank
    /// of this communicator calls it (`MPI_Comm_split`): a run restarted on fewer ranks than
    /// it was started on, or a test of several rank counts in one `mpirun`.
    pub fn split(&self, group: Option<u16>) -> Option<MpiCommunicator> {
        let color = group.map_or_else(mpi::topology::Color::undefined, |g| {
            mpi::topology::Color::with_value(i32::from(g))
        });
        self.world
            .split_by_color(color)
            .map(|world| MpiCommunicator {
                world,
                _universe: None,
            })
    }

    fn check_rank(&self, rank: usize) -> Result<i32, CommError> {
        let size = self.size();
        if rank >= size {
            return Err(CommError::NoSuchRank { rank, size });
        }
        Ok(rank as i32)
    }

    fn count(length: usize) -> Result<Count, CommError> {
        Count::try_from(length).map_err(|_| {
            CommError::Transport(format!("a message of {length} bytes exceeds MPI's count"))
        })
    }
}

impl Seam for MpiCommunicator {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    fn size(&self) -> usize {
        self.world.size() as usize
    }

    fn exchange(
        &self,
        outgoing: &[(usize, Vec<u8>)],
        sources: &[usize],
    ) -> Result<Vec<Vec<u8>>, CommError> {
        // Check every rank first, so that nothing is half sent.
        let destinations = outgoing
            .iter()
            .map(|(rank, _)| self.check_rank(*rank))
            .collect::<Result<Vec<_>, _>>()?;
        let sources = sources
            .iter()
            .map(|&rank| self.check_rank(rank))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(mpi::request::scope(|scope| {
            // Non-blocking sends first (self-sends included), then the blocking receives.
            let requests: Vec<_> = destinations
                .iter()
                .zip(outgoing)
                .map(|(&rank, (_, bytes))| {
                    self.world.process_at_rank(rank).immediate_send_with_tag(
                        scope,
                        &bytes[..],
                        EXCHANGE_TAG,
                    )
                })
                .collect();
            let received: Vec<Vec<u8>> = sources
                .iter()
                .map(|&rank| {
                    self.world
                        .process_at_rank(rank)
                        .receive_vec_with_tag::<u8>(EXCHANGE_TAG)
                        .0
                })
                .collect();
            for request in requests {
                request.wait();
            }
            received
        }))
    }

    fn all_gather(&self, bytes: &[u8]) -> Result<Vec<Vec<u8>>, CommError> {
        let size = self.size();
        let mine = Self::count(bytes.len())?;
        let mut counts = vec![0 as Count; size];
        self.world.all_gather_into(&mine, &mut counts[..]);
        let mut displacements = Vec::with_capacity(size);
        let mut total: usize = 0;
        for &c in &counts {
            displacements.push(Self::count(total)?);
            total += c as usize;
        }
        if total == 0 {
            // Every rank knows all counts are zero; MPI would see two equal dangling pointers
            // (empty slices) and refuse them as an aliased buffer.
            return Ok(vec![Vec::new(); size]);
        }
        let mut buffer = vec![0u8; total];
        {
            let mut partition = PartitionMut::new(&mut buffer[..], &counts[..], &displacements[..]);
            self.world.all_gather_varcount_into(bytes, &mut partition);
        }
        Ok(counts
            .iter()
            .zip(&displacements)
            .map(|(&c, &d)| buffer[d as usize..(d + c) as usize].to_vec())
            .collect())
    }

    fn barrier(&self) -> Result<(), CommError> {
        self.world.barrier();
        Ok(())
    }
}
