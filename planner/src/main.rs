//! `planner`: the search planner's command line.
//!
//! Commands: `simulate` (closed loop in one process), `launch` (the three-process pipeline),
//! `node` (the planner process), `bench` (benchmarks), `gen-world` (random scenarios).

use std::path::PathBuf;
use std::process::ExitCode;

use planner::mission::PlannerOptions;
use planner::report::{csv::write_trajectory_csv, svg::write_plots};
use planner::scenario::{CuboidMode, Scenario};
use planner::search::Formulation;
use planner::simulate::simulate;

const USAGE: &str = "usage:
  planner simulate SCENARIO.toml [--formulation paper|compact] [--cuboids paper|guaranteed] [--paper] [--sensing-range M] [--no-prune] [--no-warm-start]
                   [--sample-avoidance] [--max-steps N] [--highs-profile defaults|real-time]
                   [--no-pursuit-start] [--no-incumbent-prune] [--incumbent-passes N] [--highs NAME=VALUE]... [--out DIR] [--summary-json FILE] [--quiet]
  planner bench p2|p1 ...        (benchmarks; `planner bench` lists their flags)
  planner gen-world --seed N --objects K --obstacles M [--out FILE]
  planner launch SCENARIO.toml [--tick-ms N] [--out DIR] [--summary-json FILE] [--load F] ...
                   (the three-process pipeline over iceoryx2; `planner launch --help` lists every flag)
  planner node --scenario FILE --prefix P --tick-ms N ... (the planner process; started by launch)";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("simulate") => run_simulate(&args[1..]),
        Some("bench") => planner::bench::cli::main(&args[1..]),
        Some("gen-world") => planner::world_gen::cli(&args[1..]),
        Some("launch") => planner::pipeline::launcher::run(&args[1..]),
        Some("node") => planner::pipeline::planner_node::run(&args[1..]),
        Some("-h") | Some("--help") => {
            println!("{USAGE}");
            ExitCode::SUCCESS
        }
        _ => usage_error("expected a command"),
    }
}

fn usage_error(msg: &str) -> ExitCode {
    eprintln!("error: {msg}\n{USAGE}");
    ExitCode::from(2)
}

fn run_simulate(args: &[String]) -> ExitCode {
    let mut opt = PlannerOptions::default();
    let mut progress = true;
    let mut scenario: Option<PathBuf> = None;
    let mut out: Option<PathBuf> = None;
    let mut summary_json: Option<PathBuf> = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--formulation" => match Formulation::parse(it.next().map_or("", String::as_str)) {
                Ok(f) => opt.formulation = f,
                Err(e) => return usage_error(&e),
            },
            "--cuboids" => match CuboidMode::parse(it.next().map_or("", String::as_str)) {
                Ok(c) => opt.cuboids = Some(c),
                Err(e) => return usage_error(&e),
            },
            // Every setting as the paper has it (PlannerOptions::paper); later flags still apply.
            "--paper" => opt = PlannerOptions { max_steps: opt.max_steps, sensing_range: opt.sensing_range, ..PlannerOptions::paper() },
            "--sensing-range" => match it.next().and_then(|v| v.parse().ok()) {
                Some(r) => opt.sensing_range = Some(r),
                None => return usage_error("--sensing-range: expected a range in metres"),
            },
            "--no-prune" => opt.prune = false,
            "--no-warm-start" => opt.warm_start = false,
            "--no-pursuit-start" => opt.pursuit_start = false,
            "--no-incumbent-prune" => opt.incumbent_prune = false,
            "--incumbent-passes" => match it.next().and_then(|v| v.parse::<usize>().ok()) {
                Some(n) => opt.incumbent_passes = n,
                None => return usage_error("--incumbent-passes: expected an integer >= 1"),
            },
            "--highs-profile" => match it.next().map(String::as_str) {
                Some("defaults") => opt.solver_profile = planner::milp::SolverProfile::HighsDefaults,
                Some("real-time") => opt.solver_profile = planner::milp::SolverProfile::RealTime,
                other => return usage_error(&format!("--highs-profile: expected defaults or real-time, got {other:?}")),
            },
            "--sample-avoidance" => opt.segment_avoidance = false,
            "--quiet" => progress = false,
            "--highs" => match it.next().and_then(|kv| kv.split_once('=')) {
                Some((k, v)) => opt.highs_options.push((k.to_string(), planner::milp::OptionValue::parse(v))),
                None => return usage_error("--highs: expected NAME=VALUE (a HiGHS option)"),
            },
            "--max-steps" => match it.next().and_then(|v| v.parse().ok()) {
                Some(n) => opt.max_steps = Some(n),
                None => return usage_error("--max-steps: expected a number"),
            },
            "--out" => match it.next() {
                Some(d) => out = Some(d.into()),
                None => return usage_error("--out: expected a directory"),
            },
            "--summary-json" => match it.next() {
                Some(f) => summary_json = Some(f.into()),
                None => return usage_error("--summary-json: expected a file"),
            },
            s if s.starts_with('-') => return usage_error(&format!("unknown flag {s}")),
            s => {
                if scenario.replace(s.into()).is_some() {
                    return usage_error("more than one scenario file given");
                }
            }
        }
    }
    let Some(path) = scenario else { return usage_error("simulate: missing SCENARIO.toml") };
    let scn = match Scenario::load(&path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if let Err(e) = opt.validate() {
        return usage_error(&e.to_string());
    }
    let result = simulate(&scn, &opt, progress);
    let s = &result.summary;
    eprintln!(
        "[done] {}: {} after {} assessment + {} search steps, {}/{} cuboids, coverage {:.4}, min clearance {:.2} m, tick p50 {:.1} ms p99 {:.1} ms, binaries max {}",
        s.scenario,
        s.status.as_str(),
        s.assessment_steps, s.search_steps, s.cuboids_visited, s.cuboids_total, s.coverage,
        s.min_clearance_m, s.tick_ms.p50, s.tick_ms.p99, s.binaries.max
    );
    if let Some(dir) = &out {
        if let Err(e) = std::fs::create_dir_all(dir) {
            eprintln!("error: {}: cannot create: {e}", dir.display());
            return ExitCode::FAILURE;
        }
        if let Err(e) = write_trajectory_csv(&dir.join("trajectory.csv"), &result.ticks) {
            eprintln!("error: {}: cannot write trajectory.csv: {e}", dir.display());
            return ExitCode::FAILURE;
        }
        match write_plots(dir, &result.log) {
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
    match &summary_json {
        Some(f) => {
            if let Some(parent) = f.parent().filter(|p| !p.as_os_str().is_empty()) {
                let _ = std::fs::create_dir_all(parent);
            }
            let tmp = f.with_extension("json.tmp");
            if let Err(e) = std::fs::write(&tmp, json + "\n").and_then(|_| std::fs::rename(&tmp, f)) {
                eprintln!("error: {}: cannot write summary: {e}", f.display());
                return ExitCode::FAILURE;
            }
            eprintln!("[out] {}", f.display());
        }
        None => println!("{json}"),
    }
    ExitCode::SUCCESS
}
