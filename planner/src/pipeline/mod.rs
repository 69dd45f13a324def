//! The real-time pipeline: planner, estimator and controller as separate processes over iceoryx2
//! (`docs/interfaces.md` has the wire contract).
//!
//! - [`planner_node`]: the planner process, a thin IPC loop around [`planner_node::PlannerNode`]
//!   (plain logic with the clock passed in) and the solver thread ([`solver`]).
//! - [`launcher`]: `planner launch`: spawns the three processes, shows progress, merges their
//!   reports into the trajectory CSV, the plots and the summary JSON.
//! - [`run_report`]: the per-process reports the launcher merges.
//! - [`wake`]: the solver thread's wake-up of the IPC thread's `WaitSet`.
//! - [`realtime`]: `SCHED_FIFO` for the IPC threads, when permitted.
//! - [`checkpoint`]: the planner's mission progress on disk, for a restart after a crash.
//! - [`liveness`]: notices (and reports) an input that stopped arriving.
//! - [`wait`]: how the IPC threads wait (`--wake event|spin-then-block`).
//!
//! The estimator and controller stubs (`estimator_stub/`, `controller_stub/`) use this module's
//! map conversion and reports.

pub mod args;
pub mod checkpoint;
pub mod launcher;
pub mod liveness;
pub mod planner_node;
pub mod realtime;
pub mod run_report;
pub mod solver;
pub mod wait;
pub mod wake;

/// Timing of one run, shared by all three processes (the launcher passes the same values).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Wall time per tick (one `dT` of simulated time) [ms].
    pub tick_ms: f64,
    /// The command for a state is due `deadline_fraction * tick_ms` after the state's timestamp.
    pub deadline_fraction: f64,
}

impl Timing {
    pub fn tick_ns(&self) -> u64 {
        (self.tick_ms * 1e6) as u64
    }
    pub fn deadline_offset_ns(&self) -> u64 {
        (self.tick_ms * self.deadline_fraction * 1e6) as u64
    }
}
