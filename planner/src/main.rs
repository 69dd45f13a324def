//! `planner`: the search planner's command line.
//!
//! Commands: `simulate` (closed loop in one process), `launch` (the three-process pipeline),
//! `node` (the planner process), `bench` (benchmarks), `gen-world` (random scenarios). Each is a
//! function of the library (`planner::commands`).

use clap::Parser;

fn main() -> std::process::ExitCode {
    planner::commands::main(planner::cli::PlannerCli::parse())
}
