//! The real-time pipeline: planner, estimator and controller as separate processes over iceoryx2
//! (`docs/interfaces.md` has the wire contract).
//!
//! - [`planner_node`]: the planner process, a thin IPC loop around [`planner_node::PlannerNode`]
//!   (plain logic with the clock passed in) and the solver thread ([`solver`]).
//! - [`launch`]: `planner launch`: starts the planner and the vehicle's processes (stubs or PX4)
//!   under one supervisor, records the flown path, merges the reports into the CSV, the plots and
//!   the summary JSON.
//! - [`checkpoint`]: the planner's mission progress on disk, for a restart after a crash.
//!
//! The process runtime (waiting, waking, real-time scheduling, liveness, reports, arguments) is the
//! `runtime` crate, which the stubs and drivers link without the solver.

pub mod checkpoint;

pub mod launch;
pub mod planner_node;
pub mod solver;
