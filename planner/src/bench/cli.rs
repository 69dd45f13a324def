//! Command line of `planner bench ...`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::scenario::Scenario;

pub const USAGE: &str = "usage:
  planner bench p2 --scenario S.toml [--configs paper,compact,compact+prune,compact+prune+warm]
                   (also: paper+tuned-highs, compact+prune+warm+highs-defaults)
                   [--max-steps N] [--json FILE]
  planner bench p1 [--trials N] [--waypoints 2..10] [--horizon T] [--time-limit S] [--seed N]
                   [--json FILE] [--svg FILE] [--fig4 scenarios/paper-fig4.toml]
  planner bench ipc [--samples N (10000)] [--warmup N (200)] [--tick-ms N (3)] [--wakes event,spin-then-block]
                    [--loads 0,0.5] [--spin-us N (200)] [--pinning ipc-core|split|planner-alone|float] [--rt-priority N (20)]
                    [--scenario S.toml] [--json FILE] [--work-dir DIR]
  planner bench soak [--ticks N (3000)] [--tick-ms N (100)] [--load F (0.5)] [--layout ipc-core|float]
                     [--scenario scenarios/integrated-fig6.toml] [--rss-from-tick N (100)] [--rt-priority N]
                     [--json FILE] [--work-dir DIR] [--keep-work-dir (also without a deadline miss)]";

pub(super) fn usage(msg: &str) -> ExitCode {
    eprintln!("error: {msg}\n{USAGE}");
    ExitCode::from(2)
}

/// The flags of `planner bench NAME` (no positional arguments), or the usage error.
pub(super) fn parse_flags(
    name: &str,
    args: &[String],
    values: &[&str],
    switches: &[&str],
) -> Result<crate::pipeline::args::Args, ExitCode> {
    match crate::pipeline::args::parse(args, values, switches) {
        Ok(a) if a.positional.is_empty() => Ok(a),
        Ok(a) => Err(usage(&format!("bench {name}: unexpected {:?}", a.positional))),
        Err(e) => Err(usage(&format!("bench {name}: {e}"))),
    }
}

/// The usage error when a pipeline benchmark's scenario file is not there.
pub(super) fn require_scenario(path: &Path) -> Result<(), ExitCode> {
    if path.exists() {
        Ok(())
    } else {
        Err(usage(&format!("{}: no such scenario (run from the repository root or pass --scenario)", path.display())))
    }
}

fn write_or_fail(path: &Path, text: &str) -> Result<(), ExitCode> {
    super::write_file(path, text).map_err(|e| {
        eprintln!("error: {}: cannot write: {e}", path.display());
        ExitCode::FAILURE
    })
}

pub fn main(args: &[String]) -> ExitCode {
    match args.first().map(String::as_str) {
        Some("p2") => p2(&args[1..]),
        Some("p1") => p1(&args[1..]),
        Some("ipc") => super::ipc::cli(&args[1..]),
        Some("soak") => super::soak::cli(&args[1..]),
        _ => usage("bench: expected p2, p1, ipc or soak"),
    }
}

fn p2(args: &[String]) -> ExitCode {
    let (mut scenario, mut json, mut max_steps) = (None::<PathBuf>, None::<PathBuf>, None);
    let mut configs: Vec<String> = super::p2::CONFIGURATIONS.iter().map(|s| s.to_string()).collect();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match (a.as_str(), it.next()) {
            ("--scenario", Some(v)) => scenario = Some(v.into()),
            ("--json", Some(v)) => json = Some(v.into()),
            ("--max-steps", Some(v)) => match v.parse() {
                Ok(n) => max_steps = Some(n),
                Err(_) => return usage("--max-steps: expected a number"),
            },
            ("--configs", Some(v)) => {
                configs = v.split(',').map(str::to_string).collect();
                let known = |c: &str| super::p2::CONFIGURATIONS.contains(&c) || super::p2::EXTRA_CONFIGURATIONS.contains(&c);
                if let Some(bad) = configs.iter().find(|c| !known(c.as_str())) {
                    return usage(&format!("--configs: unknown configuration {bad}"));
                }
            }
            (flag, _) => return usage(&format!("bench p2: unknown or incomplete flag {flag}")),
        }
    }
    let Some(path) = scenario else { return usage("bench p2: --scenario is required") };
    let scn = match Scenario::load(&path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let names: Vec<&str> = configs.iter().map(String::as_str).collect();
    let result = super::p2::run(&scn, &names, max_steps, true);
    println!("{}", super::p2::markdown(&result));
    if let Some(f) = json {
        if let Err(code) = super::write_json_or_fail(&f, &result) {
            return code;
        }
    }
    ExitCode::SUCCESS
}

fn p1(args: &[String]) -> ExitCode {
    let mut cfg = super::p1::P1BenchConfig::default();
    let (mut json, mut svg, mut fig4) = (None::<PathBuf>, None::<PathBuf>, None::<PathBuf>);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let v = it.next();
        let num = |v: Option<&String>| v.and_then(|s| s.parse::<f64>().ok());
        match (a.as_str(), v) {
            ("--trials", Some(_)) => match num(v) {
                Some(n) if n >= 1.0 => cfg.trials = n as usize,
                _ => return usage("--trials: expected a number >= 1"),
            },
            ("--horizon", Some(_)) => match num(v) {
                Some(n) if n >= 1.0 => cfg.horizon = n as usize,
                _ => return usage("--horizon: expected a number >= 1"),
            },
            ("--time-limit", Some(_)) => match num(v) {
                Some(n) if n > 0.0 => cfg.time_limit_s = n,
                _ => return usage("--time-limit: expected seconds > 0"),
            },
            ("--seed", Some(_)) => match num(v) {
                Some(n) => cfg.seed = n as u64,
                _ => return usage("--seed: expected a number"),
            },
            ("--waypoints", Some(r)) => {
                match r.split_once("..").and_then(|(a, b)| Some((a.parse::<usize>().ok()?, b.parse::<usize>().ok()?))) {
                    Some((a, b)) if a >= 1 && a <= b => cfg.waypoint_counts = (a..=b).collect(),
                    _ => return usage("--waypoints: expected A..B, e.g. 2..10"),
                }
            }
            ("--json", Some(f)) => json = Some(f.into()),
            ("--svg", Some(f)) => svg = Some(f.into()),
            ("--fig4", Some(f)) => fig4 = Some(f.into()),
            (flag, _) => return usage(&format!("bench p1: unknown or incomplete flag {flag}")),
        }
    }
    let result = super::p1::run(&cfg, true);
    println!("{}", super::p1::markdown(&result));
    let mut fig4_report = None;
    if let Some(path) = fig4 {
        let scn = match Scenario::load(&path) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        };
        let r = super::p1::fig4(&scn, cfg.time_limit_s.max(120.0));
        println!("{}", r.1);
        fig4_report = Some(r.0);
    }
    if let Some(f) = json {
        let value = serde_json::json!({ "study": result, "fig4": fig4_report });
        if let Err(code) = super::write_json_or_fail(&f, &value) {
            return code;
        }
    }
    if let Some(f) = svg {
        if let Err(code) = write_or_fail(&f, &super::p1::svg(&result)) {
            return code;
        }
        eprintln!("[out] {}", f.display());
    }
    ExitCode::SUCCESS
}
