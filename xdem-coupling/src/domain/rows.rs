//! Rows for the ranks owning cells: what a rank's particles put into another rank's cells
//! (their volume, their sources), sent to the owner as raw little-endian words — a global
//! cell index (`u64`) and a fixed number of `f64` per row — and the owner's answers back.

use crate::CouplingError;
use xdem_core::Real;
use xdem_core::comm::{CommError, Communicator};

/// Rows for one destination rank, `width` values after each cell index.
#[derive(Debug, Clone)]
pub(crate) struct Rows {
    width: usize,
    bytes: Vec<u8>,
}

impl Rows {
    /// No rows yet, `width` values each.
    pub fn new(width: usize) -> Self {
        Self {
            width,
            bytes: Vec::new(),
        }
    }

    /// Appends one row for global `cell`.
    pub fn push(&mut self, cell: usize, values: &[Real]) {
        debug_assert_eq!(values.len(), self.width);
        self.bytes.extend_from_slice(&(cell as u64).to_le_bytes());
        for v in values {
            self.bytes.extend_from_slice(&v.to_le_bytes());
        }
    }

    /// The rows of a received message from rank `peer`: (global cell, values).
    ///
    /// # Errors
    /// [`CommError::Malformed`] if the message is not whole rows.
    pub fn parse(
        bytes: &[u8],
        width: usize,
        peer: usize,
    ) -> Result<Vec<(usize, Vec<Real>)>, CommError> {
        let row = 8 * (1 + width);
        if bytes.len() % row != 0 {
            return Err(CommError::Malformed {
                peer,
                detail: format!("{} bytes are not rows of {row} bytes", bytes.len()),
            });
        }
        Ok(bytes
            .chunks_exact(row)
            .map(|r| {
                let word = |i: usize| -> [u8; 8] { r[8 * i..8 * i + 8].try_into().expect("8") };
                let cell = u64::from_le_bytes(word(0)) as usize;
                let values = (1..=width).map(|i| Real::from_le_bytes(word(i))).collect();
                (cell, values)
            })
            .collect())
    }
}

/// Sends every rank its rows (`outgoing`: destination, rows; destinations ascending, none
/// twice) and returns the rows this rank received as (source rank, message), sources
/// ascending. Collective: every rank calls it, with or without rows. Who sends to whom is
/// agreed first (one gather of the destination lists), so no rank waits for a message that
/// never comes.
///
/// # Errors
/// [`CouplingError::Comm`] if the transport fails.
pub(crate) fn send_to_owners<C: Communicator + ?Sized>(
    comm: &C,
    outgoing: Vec<(usize, Rows)>,
) -> Result<Vec<(usize, Vec<u8>)>, CouplingError> {
    let destinations: Vec<u8> = outgoing
        .iter()
        .flat_map(|(rank, _)| (*rank as u64).to_le_bytes())
        .collect();
    let me = comm.rank() as u64;
    let sources: Vec<usize> = comm
        .all_gather(&destinations)?
        .iter()
        .enumerate()
        .filter(|(_, list)| {
            list.chunks_exact(8)
                .any(|w| u64::from_le_bytes(w.try_into().expect("8")) == me)
        })
        .map(|(rank, _)| rank)
        .collect();
    let messages: Vec<(usize, Vec<u8>)> = outgoing
        .into_iter()
        .map(|(rank, rows)| (rank, rows.bytes))
        .collect();
    let received = comm.exchange(&messages, &sources)?;
    Ok(sources.into_iter().zip(received).collect())
}

/// Raw little-endian `f64`s.
pub(crate) fn words(values: &[Real]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// The `f64`s of a message from rank `peer`, exactly `expected` of them.
///
/// # Errors
/// [`CommError::Malformed`] for another length.
pub(crate) fn parse_words(
    bytes: &[u8],
    expected: usize,
    peer: usize,
) -> Result<Vec<Real>, CommError> {
    if bytes.len() != 8 * expected {
        return Err(CommError::Malformed {
            peer,
            detail: format!("{} bytes for {expected} values", bytes.len()),
        });
    }
    Ok(bytes
        .chunks_exact(8)
        .map(|w| Real::from_le_bytes(w.try_into().expect("8")))
        .collect())
}
