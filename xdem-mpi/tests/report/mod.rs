//! The closing report of an MPI test binary: every rank's outcome of every case counts (a
//! case fails if it failed on any rank), rank 0 prints one line per case and
//! `NAME: N passed, N failed`.

use xdem_core::comm::Communicator;

/// Agrees every case's outcome over the ranks and prints the report on rank 0; returns the
/// number of failed cases (the same on every rank).
pub fn agree_and_print<C: Communicator>(
    comm: &C,
    binary: &str,
    cases: &[(String, Result<String, String>)],
) -> usize {
    let mut failed = 0;
    let mut lines = Vec::new();
    for (name, outcome) in cases {
        let agreed = comm.agree(outcome.as_ref().map(|_| ()).map_err(Clone::clone));
        if agreed.is_err() {
            failed += 1;
        }
        lines.push(match (outcome, agreed) {
            (Ok(detail), Ok(())) => format!("ok: {name} ({detail})"),
            (_, Err(e)) => format!("FAILED: {name}: {e}"),
            (Err(e), Ok(())) => format!("FAILED: {name}: {e}"),
        });
    }
    if comm.rank() == 0 {
        for l in &lines {
            println!("{l}");
        }
        println!("{binary}: {} passed, {failed} failed", cases.len() - failed);
    }
    failed
}
