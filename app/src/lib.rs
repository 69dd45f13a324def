//! The search planner's application: the `planner` command line and what it drives.
//!
//! Layout: `cli` and `commands` (the command line and one function per command), `pipeline` (the
//! planner process, the launcher and its supervisor, the checkpoint), `bench` (the benchmarks),
//! `report` (the trajectory CSV and the SVG pictures), `world_gen` (random scenarios). The planning
//! itself (mission core, P1, P2, the MILP backend) is the `planner` library.

pub mod bench;
pub mod cli;
pub mod commands;
pub mod pipeline;
pub mod report;
pub mod world_gen;
