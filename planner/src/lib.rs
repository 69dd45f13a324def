//! UAV search planner, the planning: the mission core and the paper's assessment (P1) and search
//! (P2) MILPs on HiGHS.
//!
//! Layout: `mission` (the one core both drivers run: phases, visits, fallback, summary),
//! `assessment` (P1), `search` (P2 formulations, guidance, warm start, the MPC), `milp` (a
//! solver-independent MILP and its HiGHS backend, the only module that knows HiGHS), `safety` (the
//! one safety check of a plan), `simulate` (the closed loop in one process) and `report` (the
//! records a run leaves). Geometry, dynamics, cameras and cuboids are the `world` crate; the command
//! line, the processes and the pictures are the `app` crate.

pub mod assessment;
pub mod milp;
pub mod mission;
pub mod report;
pub(crate) mod safety;
pub mod search;
pub mod simulate;
