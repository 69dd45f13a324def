//! `planner`: the search planner's command line.
//!
//! Commands: `simulate` (closed loop in one process), `launch` (the three-process pipeline),
//! `node` (the planner process), `bench` (benchmarks), `gen-world` (random scenarios).

use std::process::ExitCode;

use clap::Parser;
use planner::cli::{Command, PlannerCli, SimulateArgs};
use planner::report::{csv::write_trajectory_csv, svg::write_plots};
use planner::scenario::Scenario;
use planner::simulate::simulate;

fn main() -> ExitCode {
    let cli = PlannerCli::parse();
    match cli.command {
        Command::Simulate(a) => run_simulate(&a),
        Command::Bench(a) => match planner::bench::cli::main(&a) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("[bench] error: {e}");
                e.exit_code()
            }
        },
        Command::GenWorld(a) => match planner::world_gen::cli(&a) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("[gen-world] error: {e}");
                ExitCode::FAILURE
            }
        },
        Command::Launch(a) => match planner::pipeline::launch::run(a) {
            Ok(_) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("[launch] error: {e}");
                e.exit_code()
            }
        },
        Command::Node(a) => match planner::pipeline::planner_node::run(&a) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("[planner] error: {e}");
                ExitCode::FAILURE
            }
        },
    }
}

fn run_simulate(a: &SimulateArgs) -> ExitCode {
    let opt = match a.plan.options() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let (path, out, summary_json, progress) = (&a.scenario, &a.out, &a.summary_json, !a.quiet);
    let scn = match Scenario::load(path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let result = simulate(&scn, &opt, progress);
    let s = &result.summary;
    eprintln!(
        "[done] {}: {} after {} assessment + {} search steps, {}/{} cuboids, coverage {:.4}, min clearance {:.2} m, tick p50 {:.1} ms p99 {:.1} ms, binaries max {}",
        s.scenario,
        s.status.as_str(),
        s.assessment_steps, s.search_steps, s.cuboids_visited, s.cuboids_total, s.coverage,
        s.min_clearance_m, s.tick_ms.p50, s.tick_ms.p99, s.binaries.max
    );
    if let Some(dir) = out {
        if let Err(e) = std::fs::create_dir_all(dir) {
            eprintln!("error: {}: cannot create: {e}", dir.display());
            return ExitCode::FAILURE;
        }
        if let Err(e) = write_trajectory_csv(&dir.join("trajectory.csv"), &result.ticks) {
            eprintln!("error: {}: cannot write trajectory.csv: {e}", dir.display());
            return ExitCode::FAILURE;
        }
        match write_plots(dir, &result.log)
            .and_then(|f| planner::report::face_coverage::with_face_coverage(f, dir, &s.scenario, &s.face_grids))
        {
            Ok(files) => {
                eprintln!("[out] {}", dir.join("trajectory.csv").display());
                for f in files {
                    eprintln!("[out] {}", f.display());
                }
            }
            Err(e) => {
                eprintln!("error: {}: cannot write plots: {e}", dir.display());
                return ExitCode::FAILURE;
            }
        }
    }
    let json = serde_json::to_string_pretty(s).expect("summary serialises");
    match summary_json {
        Some(f) => {
            if let Err(e) = runtime::write_atomic(f, (json + "\n").as_bytes()) {
                eprintln!("error: {}: cannot write summary: {e}", f.display());
                return ExitCode::FAILURE;
            }
            eprintln!("[out] {}", f.display());
        }
        None => println!("{json}"),
    }
    ExitCode::SUCCESS
}
