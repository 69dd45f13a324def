//! `planner`: the search planner's command line.
//!
//! Commands: `simulate` (closed loop in one process), `launch` (the three-process pipeline),
//! `node` (the planner process), `bench` (benchmarks), `gen-world` (random scenarios). Each is a
//! function of the application library (`app::commands`).

use clap::Parser;

fn main() -> std::process::ExitCode {
    app::commands::main(app::cli::PlannerCli::parse())
}
