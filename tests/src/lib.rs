//! Multi-process integration tests of the pipeline (real processes, real iceoryx2 shared memory)
//! are in `tests/tests/`. They run the release binaries in `target/release/`: build them first
//! (`./sar test` runs `cargo build --release --workspace --bins` before `cargo test`).
//! The single-process planner tests are in `planner/tests/`.
