//! Multi-process integration tests of the pipeline (real processes, real iceoryx2 shared memory):
//! `tests/pipeline.rs`, `tests/faults/` (crashes, samples, launches), `tests/bench.rs`. The single-process planner tests are in
//! `planner/tests/`. This library holds what the test files share.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// `target/release` (or `target/debug`): the directory above the running test's `deps/`, where
/// `cargo build --release --workspace --bins` put the three binaries.
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe.parent().and_then(Path::parent).expect("target profile directory").to_path_buf();
    for bin in ["planner", "estimator_stub", "controller_stub"] {
        assert!(
            dir.join(bin).exists(),
            "{} missing: build the binaries first (cargo build --release --workspace --bins)",
            dir.join(bin).display()
        );
    }
    dir
}

/// The workspace root (scenario paths are relative to it).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace root").to_path_buf()
}

/// Runs `wait` (which waits for a child started in its own process group `pgid`) and kills the
/// whole group with SIGKILL if it has not returned after `limit`; a killed run fails the test,
/// naming `what`.
pub fn under_watchdog<T>(pgid: i32, limit: Duration, what: &str, wait: impl FnOnce() -> T) -> T {
    let finished = Arc::new(AtomicBool::new(false));
    let flag = finished.clone();
    let watchdog = std::thread::spawn(move || {
        let t0 = Instant::now();
        while !flag.load(Ordering::Relaxed) {
            if t0.elapsed() > limit {
                // SAFETY: kill(2) on the process group of the child the caller started.
                unsafe { libc::kill(-pgid, libc::SIGKILL) };
                return true;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        false
    });
    let out = wait();
    finished.store(true, Ordering::Relaxed);
    assert!(!watchdog.join().unwrap_or(true), "watchdog: {what} did not finish within {limit:?} and was killed");
    out
}

/// A state sample that passes every check of `interfaces::validate_state`: stamped now, at rest
/// at `position`, `sim_time_s` equal to `sequence` (1 s steps), exact (`position_sigma_m` 0).
pub fn valid_state(sequence: u64, position: [f64; 3]) -> interfaces::StateSample {
    interfaces::StateSample {
        layout_version: interfaces::LAYOUT_VERSION,
        valid: 1,
        sequence,
        monotonic_ns: interfaces::monotonic_ns(),
        sim_time_s: sequence as f64,
        position,
        velocity: [0.0; 3],
        position_sigma_m: 0.0,
    }
}
