//! Helpers shared by the DEM integration tests.

/// Runs `f` inside a rayon pool of exactly `threads` threads (the 1-versus-2-thread checks).
pub fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}
