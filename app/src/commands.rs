//! The `planner` binary's subcommands at the command line's edge: each runs through the library
//! and returns a typed error; [`main`] prints it and picks the exit status (2 for bad input, as
//! clap does for bad flags; 1 for a run that failed).

use std::path::PathBuf;
use std::process::ExitCode;

use crate::cli::{Command, PlannerCli, SimulateArgs};
use crate::report::{csv::write_trajectory_csv, face_coverage::with_face_coverage, svg::write_plots};
use planner::simulate::simulate;
use world::scenario::{Scenario, ScenarioError};

/// Runs the parsed command line.
pub fn main(cli: PlannerCli) -> ExitCode {
    match cli.command {
        Command::Simulate(a) => exit("simulate", run_simulate(&a), SimulateError::exit_code),
        Command::Bench(a) => exit("bench", crate::bench::cli::main(&a), crate::bench::BenchError::exit_code),
        Command::GenWorld(a) => exit("gen-world", crate::world_gen::cli(&a), |e| match e {
            crate::world_gen::GenWorldError::Area(_) => ExitCode::from(2),
            crate::world_gen::GenWorldError::Write { .. } => ExitCode::FAILURE,
        }),
        Command::Launch(a) => exit("launch", crate::pipeline::launch::run(a).map(|_| ()), crate::pipeline::launch::LaunchError::exit_code),
        Command::Node(a) => exit("planner", crate::pipeline::planner_node::run(&a), |_| ExitCode::FAILURE),
        Command::Station(a) => exit("station", exec_station(&a.args), |_| ExitCode::FAILURE),
    }
}

/// Replaces this process with `sar_station` from the planner's own directory (the planner links
/// neither Zenoh nor the viewer).
fn exec_station(args: &[String]) -> Result<(), String> {
    use std::os::unix::process::CommandExt as _;
    let exe = std::env::current_exe().map_err(|e| format!("current_exe: {e}"))?;
    let station = exe.with_file_name("sar_station");
    let e = std::process::Command::new(&station).args(args).exec();
    Err(format!("cannot start {}: {e} (cargo build --release -p station)", station.display()))
}

fn exit<E: std::fmt::Display>(what: &str, result: Result<(), E>, code: impl Fn(&E) -> ExitCode) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("[{what}] error: {e}");
            code(&e)
        }
    }
}

/// Why `planner simulate` did not write its outputs.
#[derive(Debug, thiserror::Error)]
pub(crate) enum SimulateError {
    /// Exit status 2.
    #[error(transparent)]
    Options(#[from] planner::mission::OptionsError),
    /// Exit status 2.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error("{path}: cannot write {what}: {source}")]
    Write {
        path: PathBuf,
        what: &'static str,
        #[source]
        source: std::io::Error,
    },
}

impl SimulateError {
    fn exit_code(&self) -> ExitCode {
        match self {
            SimulateError::Options(_) | SimulateError::Scenario(_) => ExitCode::from(2),
            SimulateError::Write { .. } => ExitCode::FAILURE,
        }
    }
}

fn write_error(path: &std::path::Path, what: &'static str) -> impl FnOnce(std::io::Error) -> SimulateError {
    let path = path.to_path_buf();
    move |source| SimulateError::Write { path, what, source }
}

/// `planner simulate`: the mission in one process, its summary, and with `--out` the trajectory
/// and the pictures.
fn run_simulate(a: &SimulateArgs) -> Result<(), SimulateError> {
    let opt = a.plan.options()?;
    let scn = Scenario::load(&a.scenario)?;
    let result = simulate(&scn, &opt, !a.quiet);
    let s = &result.summary;
    eprintln!("[done] {}, tick p50 {:.1} ms p99 {:.1} ms, binaries max {}", s.headline(), s.tick_ms.p50, s.tick_ms.p99, s.binaries.max);
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).map_err(write_error(dir, "the output directory"))?;
        let csv = dir.join("trajectory.csv");
        write_trajectory_csv(&csv, &result.ticks).map_err(write_error(&csv, "trajectory.csv"))?;
        let files = write_plots(dir, &result.log)
            .and_then(|f| with_face_coverage(f, dir, &s.scenario, &s.face_grids))
            .map_err(write_error(dir, "the plots"))?;
        eprintln!("[out] {}", csv.display());
        for f in files {
            eprintln!("[out] {}", f.display());
        }
    }
    let json = serde_json::to_string_pretty(s).expect("summary serialises");
    match &a.summary_json {
        Some(f) => {
            runtime::write_atomic(f, (json + "\n").as_bytes()).map_err(write_error(f, "the summary"))?;
            eprintln!("[out] {}", f.display());
        }
        None => println!("{json}"),
    }
    Ok(())
}
