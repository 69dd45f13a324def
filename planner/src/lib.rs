//! UAV search planner: the paper's assessment (P1) and search (P2) MILPs on HiGHS.
//!
//! Layout: `model` (geometry, dynamics, camera, cuboids: no solver), `milp` (a solver-independent
//! MILP and its HiGHS backend, the only module that knows HiGHS), `assessment` (P1), `search`
//! (P2 formulations, guidance, warm start, the MPC), `simulate` (closed loop), `report` (CSV, SVG, summary).

pub mod assessment;
pub mod milp;
pub mod mission;
pub mod report;
pub mod safety;
pub mod search;
pub mod simulate;

pub use world::{model, scenario};
