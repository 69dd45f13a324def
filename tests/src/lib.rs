//! Multi-process integration tests of the pipeline (real processes, real iceoryx2 shared memory):
//! `tests/pipeline.rs`, `tests/faults.rs`, `tests/bench.rs`. The single-process planner tests are in
//! `planner/tests/`. This library holds what the test files share.

use std::path::{Path, PathBuf};

/// `target/release` (or `target/debug`): the directory above the running test's `deps/`, where
/// `cargo build --release --workspace --bins` put the three binaries.
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe.parent().and_then(Path::parent).expect("target profile directory").to_path_buf();
    for bin in ["planner", "estimator_stub", "controller_stub"] {
        assert!(dir.join(bin).exists(), "{} missing: build the binaries first (cargo build --release --workspace --bins)", dir.join(bin).display());
    }
    dir
}

/// The workspace root (scenario paths are relative to it).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace root").to_path_buf()
}
