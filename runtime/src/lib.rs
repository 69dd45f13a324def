//! The pipeline's process runtime, solver-free: what the planner node, the stubs and any real driver
//! (a PX4 bridge) link, so that none of them needs HiGHS.
//!
//! - [`wait`]: how an IPC thread waits (`--wake event|spin-then-block`), the tick deadline timer.
//! - [`wake`]: a worker thread's wake-up of the IPC thread's `WaitSet`.
//! - [`realtime`]: `SCHED_FIFO` for the IPC threads when permitted, CPU pinning, the CPU layout.
//! - [`inbox`]: one way to read an input: receive, validate, sequence, count rejects, measure
//!   latency and watch liveness, per subscription.
//! - [`liveness`]: notices (and reports) an input that stopped arriving.
//! - [`run_report`]: each process's report schema, its flight log (JSON lines from a writer
//!   thread) and the fixed-size latency histograms.
//! - [`cli`]: the processes' typed command lines (clap), and their way back into an argv.
//! - [`resume_point`]: a process's latest published state, where its restarted successor finds it.
//! - [`process`]: [`process::ProcessSet`], the supervisor that starts, restarts and stops them.

pub mod atomic_write;
pub mod cli;
pub mod inbox;
pub mod liveness;
pub mod process;
pub mod quantile;
pub mod realtime;
pub mod resume_point;
pub mod run_report;
pub mod wait;
pub mod wake;

pub use atomic_write::write_atomic;
pub use quantile::{percentile, Quantiles};

/// A position or velocity [m, m/s, ENU].
pub type Vec3 = [f64; 3];

/// Timing of one run, shared by all three processes (the launcher passes the same values).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Wall time per tick (one `dT` of simulated time) [ms].
    pub tick_ms: f64,
    /// The command for a state is due `deadline_fraction * tick_ms` after the state's timestamp.
    pub deadline_fraction: f64,
}

/// `--tick-ms` or `--deadline-fraction` out of range.
#[derive(Debug, PartialEq, thiserror::Error)]
#[error("--tick-ms must be > 0 and --deadline-fraction within (0, 1) (got {tick_ms} and {deadline_fraction})")]
pub struct TimingError {
    pub tick_ms: f64,
    pub deadline_fraction: f64,
}

impl Timing {
    /// The timing of `--tick-ms` and `--deadline-fraction`, checked (the same rule in every process).
    pub fn checked(tick_ms: f64, deadline_fraction: f64) -> Result<Self, TimingError> {
        if !(tick_ms > 0.0 && deadline_fraction > 0.0 && deadline_fraction < 1.0) {
            return Err(TimingError { tick_ms, deadline_fraction });
        }
        Ok(Timing { tick_ms, deadline_fraction })
    }

    pub fn tick_ns(&self) -> u64 {
        (self.tick_ms * 1e6) as u64
    }
    pub fn deadline_offset_ns(&self) -> u64 {
        (self.tick_ms * self.deadline_fraction * 1e6) as u64
    }
}
