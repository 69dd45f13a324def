//! Faults with real processes: `kill -9` of each process and its restart, stale and malformed
//! samples, a solver failing on every tick. Each test uses its own iceoryx2 prefix, checks that
//! nothing of that prefix is left under `/dev/shm` afterwards, and runs its processes in one
//! process group that a watchdog kills if the test hangs. Bounds are generous (a loaded 2-core
//! CI machine): the tests assert behaviour, not speed. `docs/reliability.md` maps each fault to
//! its test.

mod crashes;
mod launches;
mod samples;
mod support;
