//! Plans the paper's Fig. 5 through the library API: load the scenario, run the closed loop in
//! one process (`planner simulate` without the outputs), print the outcome.
//!
//! `cargo run --release -p planner --example plan_fig5`

use std::path::Path;
use std::process::ExitCode;

use planner::mission::PlannerOptions;
use planner::simulate::simulate;
use world::scenario::Scenario;

fn main() -> ExitCode {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper-fig5.toml");
    let scn = match Scenario::load(&path) {
        Ok(scn) => scn,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let s = simulate(&scn, &PlannerOptions::default(), false).summary;
    println!("{}: {}", scn.name, s.status.as_str());
    println!("steps: {}", s.search_steps);
    println!("cuboids visited: {}/{}", s.cuboids_visited, s.cuboids_total);
    println!("coverage: {:.1} %", 100.0 * s.coverage);
    println!("min clearance: {:.2} m", s.min_clearance_m);
    ExitCode::SUCCESS
}
