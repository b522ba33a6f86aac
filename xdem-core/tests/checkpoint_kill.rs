//! A process killed with SIGKILL while it writes checkpoints leaves the previous checkpoint (or
//! the new one) intact and loadable — never a torn file (issue #10).
//!
//! The test re-runs its own binary as a child that writes checkpoints of about 2 MB in a loop,
//! kills it at staggered moments (many of them during a write), and reads what is on disk.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use xdem_core::checkpoint::Checkpoint;

const CHILD_ENV: &str = "XDEM_CHECKPOINT_KILL_CHILD";
const BASE_ENV: &str = "XDEM_CHECKPOINT_KILL_BASE";

/// Section content that identifies the generation `k` it was written in.
fn generation(k: u64) -> Vec<f64> {
    (0..250_000).map(|i| (k * 1_000_003 + i) as f64).collect()
}

/// The child: write generation after generation until killed.
#[test]
#[ignore = "runs only as the child process of `sigkill_leaves_a_loadable_checkpoint`"]
fn child_writes_checkpoints_until_killed() {
    let Ok(path) = std::env::var(CHILD_ENV) else {
        return;
    };
    let base: u64 = std::env::var(BASE_ENV).unwrap().parse().unwrap();
    for k in base.. {
        let mut c = Checkpoint::new();
        c.set_metadata("generation", k.to_string());
        c.insert("data", 1, &generation(k)).unwrap();
        c.write_atomic(&path).unwrap();
    }
}

#[test]
fn sigkill_leaves_a_loadable_checkpoint() {
    let dir = std::env::temp_dir().join(format!("xdem-kill-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path: PathBuf = dir.join("state.xdem");
    let exe = std::env::current_exe().unwrap();
    let mut generations_seen = Vec::new();
    for round in 0..12u64 {
        let mut child = Command::new(&exe)
            .args([
                "--exact",
                "child_writes_checkpoints_until_killed",
                "--ignored",
                "--test-threads=1",
            ])
            .env(CHILD_ENV, &path)
            .env(BASE_ENV, (round * 1000).to_string())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        // Let the child write at least one complete file in this round, then kill it at a
        // staggered moment (the writes take milliseconds, so most kills land inside one).
        let start = Instant::now();
        loop {
            let current = Checkpoint::read(&path)
                .ok()
                .and_then(|c| c.metadata("generation").map(str::to_owned))
                .and_then(|g| g.parse::<u64>().ok());
            if current.is_some_and(|g| g >= round * 1000) {
                break;
            }
            assert!(
                start.elapsed() < Duration::from_secs(60),
                "the child writes no checkpoint"
            );
            std::thread::sleep(Duration::from_millis(1));
        }
        std::thread::sleep(Duration::from_millis(7 * round + 3));
        child.kill().unwrap(); // SIGKILL on Unix
        child.wait().unwrap();

        let c = Checkpoint::read(&path).expect("the checkpoint on disk loads after SIGKILL");
        let k: u64 = c.metadata("generation").unwrap().parse().unwrap();
        let data: Vec<f64> = c.get("data", 1).unwrap();
        assert_eq!(data, generation(k), "a complete generation, not a mixture");
        assert!(k >= round * 1000, "this round's writes are on disk");
        generations_seen.push(k - round * 1000);
    }
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(
        generations_seen.iter().any(|&k| k > 0),
        "some children were killed after rewriting (generations per round: {generations_seen:?})"
    );
}
