//! The one communication seam of a decomposed run (issue #19): what the decomposition logic of
//! the DEM (and later the gas) asks of the ranks it runs on — exchange messages with chosen
//! ranks, gather from all, reduce, and agree on an error so that no rank is left waiting.
//!
//! Implementations:
//! - [`SingleRank`]: one rank, no communication (the serial path; every call is trivial);
//! - [`LocalRanks`]: ranks as threads of one process, for tests of the
//!   decomposition on a machine without MPI (never for production runs);
//! - `xdem_mpi::MpiCommunicator` (crate `xdem-mpi`, feature `mpi`): OpenMPI through rsmpi.
//!
//! Messages are bytes; [`encode`]/[`decode`] turn serde values into them (CBOR, as the
//! checkpoints). Every rank must make the same sequence of collective calls
//! ([`Communicator::all_gather`], [`Communicator::all_reduce_max`], [`Communicator::agree`],
//! [`Communicator::barrier`]); in [`Communicator::exchange`] every message sent must be
//! expected by its receiver, and between two ranks messages arrive in the order sent (MPI's
//! non-overtaking rule). [`conformance`] checks an implementation against these rules.

pub mod conformance;
pub mod local;

pub use local::{LocalCommunicator, LocalRanks};

/// Why a communication failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CommError {
    /// A rank outside `0..size` was named.
    #[error("rank {rank} does not exist (the run has {size} ranks)")]
    NoSuchRank {
        /// The rank named.
        rank: usize,
        /// Ranks in the run.
        size: usize,
    },
    /// The peer rank is gone (its thread ended or the MPI job is tearing down).
    #[error("rank {peer} is gone: {detail}")]
    PeerGone {
        /// The rank that stopped answering.
        peer: usize,
        /// What the transport said.
        detail: String,
    },
    /// A message could not be encoded or decoded.
    #[error("message from rank {peer} could not be decoded: {detail}")]
    Malformed {
        /// The rank it came from (this rank for encoding).
        peer: usize,
        /// What the decoder said.
        detail: String,
    },
    /// Some rank reported an error in [`Communicator::agree`]: every rank returns this, naming
    /// the lowest rank that failed and its message.
    #[error("rank {rank} failed: {message}")]
    Remote {
        /// The lowest rank that reported an error.
        rank: usize,
        /// Its error, as text.
        message: String,
    },
    /// The transport itself failed (MPI error code, …).
    #[error("communication failed: {0}")]
    Transport(String),
}

/// What a decomposed computation needs from the ranks it runs on. See the module docs for the
/// rules every implementation keeps.
pub trait Communicator {
    /// This rank, in `0..size()`.
    fn rank(&self) -> usize;

    /// Number of ranks.
    fn size(&self) -> usize;

    /// Sends `outgoing[k].1` to rank `outgoing[k].0` (at most one message per destination) and
    /// receives one message from each rank in `sources`, returned in the order of `sources`.
    /// A rank may send to and receive from itself.
    ///
    /// # Errors
    /// [`CommError::NoSuchRank`] for a rank outside the run, [`CommError::PeerGone`] or
    /// [`CommError::Transport`] if the transport fails.
    fn exchange(
        &self,
        outgoing: &[(usize, Vec<u8>)],
        sources: &[usize],
    ) -> Result<Vec<Vec<u8>>, CommError>;

    /// Every rank's `bytes`, in rank order (all ranks call it).
    ///
    /// # Errors
    /// As [`Communicator::exchange`].
    fn all_gather(&self, bytes: &[u8]) -> Result<Vec<Vec<u8>>, CommError>;

    /// The largest `value` over the ranks (all ranks call it; exact, so the same on any
    /// number of ranks). NaN on any rank gives NaN.
    ///
    /// # Errors
    /// As [`Communicator::exchange`].
    fn all_reduce_max(&self, value: f64) -> Result<f64, CommError> {
        let all = self.all_gather(&value.to_le_bytes())?;
        let mut max = f64::NEG_INFINITY;
        for (peer, bytes) in all.iter().enumerate() {
            let v = f64::from_le_bytes(bytes.as_slice().try_into().map_err(|_| {
                CommError::Malformed {
                    peer,
                    detail: format!("{} bytes for an f64", bytes.len()),
                }
            })?);
            if v.is_nan() {
                return Ok(f64::NAN);
            }
            max = max.max(v);
        }
        Ok(max)
    }

    /// Waits until every rank has called it.
    ///
    /// # Errors
    /// As [`Communicator::exchange`].
    fn barrier(&self) -> Result<(), CommError> {
        self.all_gather(&[]).map(|_| ())
    }

    /// Agrees on success: every rank passes its own outcome and every rank returns the same
    /// answer — `Ok` if all succeeded, else [`CommError::Remote`] naming the lowest failing rank
    /// and its message. Call it before any collective that a failed rank would skip, so that
    /// no rank is left waiting.
    ///
    /// # Errors
    /// [`CommError::Remote`] as above; transport errors as [`Communicator::exchange`].
    fn agree(&self, local: Result<(), String>) -> Result<(), CommError> {
        let mine = match &local {
            Ok(()) => Vec::new(),
            Err(message) => {
                let mut bytes = vec![1u8];
                bytes.extend_from_slice(message.as_bytes());
                bytes
            }
        };
        let all = self.all_gather(&mine)?;
        for (rank, bytes) in all.iter().enumerate() {
            if let Some((_, message)) = bytes.split_first() {
                return Err(CommError::Remote {
                    rank,
                    message: String::from_utf8_lossy(message).into_owned(),
                });
            }
        }
        Ok(())
    }
}

/// One rank and nothing to talk to: the serial path.
#[derive(Debug, Clone, Copy, Default)]
pub struct SingleRank;

impl Communicator for SingleRank {
    fn rank(&self) -> usize {
        0
    }

    fn size(&self) -> usize {
        1
    }

    fn exchange(
        &self,
        outgoing: &[(usize, Vec<u8>)],
        sources: &[usize],
    ) -> Result<Vec<Vec<u8>>, CommError> {
        if let Some(&(rank, _)) = outgoing.iter().find(|(rank, _)| *rank != 0) {
            return Err(CommError::NoSuchRank { rank, size: 1 });
        }
        sources
            .iter()
            .map(|&rank| match (rank, outgoing.first()) {
                (0, Some((_, bytes))) => Ok(bytes.clone()),
                (0, None) => Err(CommError::PeerGone {
                    peer: 0,
                    detail: "a message from rank 0 was expected but none was sent".into(),
                }),
                (rank, _) => Err(CommError::NoSuchRank { rank, size: 1 }),
            })
            .collect()
    }

    fn all_gather(&self, bytes: &[u8]) -> Result<Vec<Vec<u8>>, CommError> {
        Ok(vec![bytes.to_vec()])
    }
}

/// [`Communicator::agree`] on a computation's outcome, for any error type that can carry a
/// [`CommError`]: the value where every rank succeeded; where this rank failed, its own error;
/// elsewhere the error naming the lowest rank that failed. Collective: every rank calls it
/// (the seam's rule that an error on one rank reaches every rank before the next collective).
///
/// # Errors
/// As described.
pub fn agree_outcome<T, E, C>(comm: &C, local: Result<T, E>) -> Result<T, E>
where
    E: std::fmt::Display + From<CommError>,
    C: Communicator + ?Sized,
{
    let outcome = local.as_ref().map(|_| ()).map_err(ToString::to_string);
    match comm.agree(outcome) {
        Ok(()) => local,
        Err(remote) => Err(match local {
            Err(mine) => mine,
            Ok(_) => remote.into(),
        }),
    }
}

/// A serde value as message bytes (CBOR).
///
/// # Errors
/// [`CommError::Malformed`] if the value cannot be encoded.
pub fn encode<T: serde::Serialize>(value: &T, rank: usize) -> Result<Vec<u8>, CommError> {
    let mut bytes = Vec::new();
    ciborium::into_writer(value, &mut bytes).map_err(|e| CommError::Malformed {
        peer: rank,
        detail: e.to_string(),
    })?;
    Ok(bytes)
}

/// A message's bytes, received from rank `peer`, as a serde value.
///
/// # Errors
/// [`CommError::Malformed`] naming `peer` if the bytes are not a `T`.
pub fn decode<T: serde::de::DeserializeOwned>(bytes: &[u8], peer: usize) -> Result<T, CommError> {
    ciborium::from_reader(bytes).map_err(|e| CommError::Malformed {
        peer,
        detail: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_rank_passes_the_conformance_checks() {
        assert!(conformance::check(&SingleRank).unwrap() > 0);
    }

    #[test]
    fn agreed_outcomes_keep_the_value_or_the_failing_ranks_error() {
        #[derive(Debug, PartialEq)]
        struct Failed(String);
        impl std::fmt::Display for Failed {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(&self.0)
            }
        }
        impl From<CommError> for Failed {
            fn from(e: CommError) -> Self {
                Failed(format!("remote: {e}"))
            }
        }
        assert_eq!(agree_outcome(&SingleRank, Ok::<_, Failed>(7)), Ok(7));
        let mine = agree_outcome(&SingleRank, Err::<u8, _>(Failed("mine".into())));
        assert_eq!(mine, Err(Failed("mine".into())));
        // Two ranks, one failing: the other gets the failing rank's message.
        let outcomes = LocalRanks::run(2, |comm| {
            let local = if comm.rank() == 1 {
                Err(Failed("rank one broke".into()))
            } else {
                Ok(comm.rank())
            };
            agree_outcome(comm, local)
        })
        .unwrap();
        assert_eq!(outcomes[1], Err(Failed("rank one broke".into())));
        let Err(Failed(remote)) = &outcomes[0] else {
            panic!("rank 0 must fail too: {:?}", outcomes[0]);
        };
        assert!(
            remote.starts_with("remote: ") && remote.contains("rank 1"),
            "{remote}"
        );
    }

    #[test]
    fn single_rank_refuses_other_ranks() {
        let error = SingleRank.exchange(&[(1, vec![1])], &[]).unwrap_err();
        assert_eq!(error, CommError::NoSuchRank { rank: 1, size: 1 });
        assert!(error.to_string().contains("rank 1"));
    }
}
