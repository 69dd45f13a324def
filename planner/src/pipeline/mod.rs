//! The real-time pipeline: planner, estimator and controller as separate processes over iceoryx2
//! (`docs/interfaces.md` has the wire contract).
//!
//! - [`planner_node`]: the planner process, a thin IPC loop around [`planner_node::PlannerNode`]
//!   (plain logic with the clock passed in) and the solver thread ([`solver`]).
//! - [`launcher`]: `planner launch`: spawns the three processes, shows progress, merges their
//!   reports into the trajectory CSV, the plots and the summary JSON.
//! - [`checkpoint`]: the planner's mission progress on disk, for a restart after a crash.
//!
//! The process runtime (waiting, waking, real-time scheduling, liveness, reports, arguments) is the
//! `runtime` crate, which the stubs and drivers link without the solver.

pub mod checkpoint;

pub use runtime::{args, liveness, realtime, run_report, wait, wake, Timing};
pub mod launcher;
pub mod planner_node;
pub mod solver;
