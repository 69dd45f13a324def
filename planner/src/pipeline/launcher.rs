//! `planner launch SCENARIO.toml ...`: spawns the planner (`planner node`), the controller stub and
//! the estimator stub with one iceoryx2 prefix, shows mission progress from the command stream,
//! stops them when the mission is over (or on Ctrl-C, a dead child, the timeout), and merges their
//! reports into the trajectory CSV, the plots and the summary JSON (the `simulate` fields plus the
//! pipeline's timing).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use interfaces::validate::{validate_command, RejectCounters};
use interfaces::{monotonic_ns, services, FallbackCause, Phase, PlannerStatus};
use serde::Serialize;

use super::args;
use super::run_report::{read_report_or_log, ControllerReport, EstimatorReport, PlannerReport, Rejections};
use crate::mission::summary::{
    summarize, visited_on, AssessmentSummary, FlownPath, MissionStatus, Percentiles, PlannerFacts, Summary, UnreachableCuboid,
};
use crate::mission::PlannerOptions;
use crate::model::cuboids::{search_cuboids, SearchCuboid};
use crate::model::geometry::Aabb;
use crate::report::csv::write_trajectory_csv;
use crate::report::svg::write_plots;
use crate::report::{FlightLog, TickRecord};
use crate::scenario::{CuboidMode, Scenario};
use crate::search::Formulation;
use runtime::process::{ProcessEvent, ProcessSet, ProcessSpec, RestartPolicy};

const USAGE: &str = "usage: planner launch SCENARIO.toml [--tick-ms N] [--deadline-fraction F] [--out DIR] [--summary-json FILE]
                       [--load F] [--prefix P] [--layout ipc-core|float] [--seed S] [--process-noise SIGMA_V]
                       [--measurement-noise SIGMA_P] [--sensing-range M] [--max-steps N] [--timeout-s S]
                       [--solve-delay-ms N] [--inject-solver-failure] [--inject-solver-panic] [--rt-priority N] [--quiet]
                       [--formulation paper|compact] [--cuboids paper|guaranteed]
                       [--restart on-failure|never (default on-failure: a crashed child is restarted, at most 3 times in 60 s)]";

/// The pipeline's timing and counts, beside the `simulate` fields.
#[derive(Clone, Debug, Serialize)]
pub struct PipelineStats {
    pub prefix: String,
    pub tick_ms_setting: f64,
    pub deadline_fraction: f64,
    pub load: f64,
    pub wall_s: f64,
    pub states_published: u64,
    pub states_answered: u64,
    pub commands_published: u64,
    pub commands_applied: u64,
    /// Commands the planner published after their deadline.
    pub late_publications: u64,
    /// Commands that reached the controller after their deadline.
    pub late_commands: u64,
    /// Steps the plant took without an actuation (its failsafe braked).
    pub missing_actuations: u64,
    pub holds: u64,
    /// Published commands per fallback cause (search phase and holds).
    pub fallback_causes: BTreeMap<String, u64>,
    /// Commands that braked because the plan in hand was unsafe on the newest map.
    pub unsafe_brakes: usize,
    pub solves_started: u64,
    /// Solves that came back after their deadline (their state got a fallback).
    pub solves_late: u64,
    /// Solves that failed without a plan (their state got the flagged fallback, cause `no_solution`).
    pub solves_failed: u64,
    /// The solver-failure test hook (`--inject-solver-failure`) was on.
    pub solver_failure_injected: bool,
    /// States older than a tick on arrival, answered with a hold (cause `stale_state`).
    pub stale_holds: u64,
    pub rejected_samples: Rejections,
    /// Estimator tick lateness against its schedule [us].
    pub estimator_tick_jitter_us: Percentiles,
    /// The planner's own view at the end (on the map it was given).
    pub planner_cuboids_visited: usize,
    pub planner_cuboids_total: usize,
    pub map_version: u32,
    pub objects_revealed: usize,
    pub obstacles_revealed: usize,
    /// iceoryx2 files of this prefix left after shutdown (0 on a clean stop).
    pub leftover_iceoryx2_files: usize,
    /// Restarts per process by the supervisor (`--restart on-failure`).
    pub restarts: BTreeMap<String, u32>,
}

#[derive(Clone, Debug, Serialize)]
pub struct LaunchSummary {
    #[serde(flatten)]
    pub base: Summary,
    /// States for which the controller had no fresh command by the deadline (it held).
    pub deadline_misses: u64,
    /// Per hop: receive time - publication time [us].
    pub ipc_latency_us: BTreeMap<String, Percentiles>,
    /// State publication -> command received by the controller [us].
    pub state_to_command_us: Percentiles,
    pub pipeline: PipelineStats,
}

struct Options {
    scenario_path: PathBuf,
    tick_ms: f64,
    deadline_fraction: f64,
    out: Option<PathBuf>,
    summary_json: Option<PathBuf>,
    load: f64,
    prefix: String,
    layout: super::realtime::Layout,
    timeout: Option<Duration>,
    quiet: bool,
    passthrough_estimator: Vec<String>,
    passthrough_planner: Vec<String>,
    rt_priority: i32,
    /// What the planner plans with (the summary says so).
    planner: PlannerOptions,
    restart: RestartPolicy,
}

fn parse(argv: &[String]) -> Result<Options, String> {
    let value_flags = [
        "--tick-ms",
        "--deadline-fraction",
        "--out",
        "--summary-json",
        "--load",
        "--prefix",
        "--layout",
        "--seed",
        "--process-noise",
        "--measurement-noise",
        "--sensing-range",
        "--max-steps",
        "--timeout-s",
        "--solve-delay-ms",
        "--rt-priority",
        "--formulation",
        "--cuboids",
        "--restart",
    ];
    let a = args::parse(argv, &value_flags, &["--quiet", "--inject-solver-failure", "--inject-solver-panic"])?;
    let scenario_path: PathBuf = match a.positional.as_slice() {
        [one] => one.into(),
        [] => return Err("launch: missing SCENARIO.toml".into()),
        _ => return Err("launch: more than one scenario file given".into()),
    };
    let tick_ms: f64 = a.get("--tick-ms", 100.0)?;
    let deadline_fraction: f64 = a.get("--deadline-fraction", 0.8)?;
    let load: f64 = a.get("--load", 0.0)?;
    if !(tick_ms >= 1.0 && deadline_fraction > 0.0 && deadline_fraction < 1.0 && (0.0..=1.0).contains(&load)) {
        return Err("--tick-ms must be >= 1, --deadline-fraction within (0, 1), --load within [0, 1]".into());
    }
    let layout = match a.opt::<String>("--layout")? {
        None => super::realtime::Layout::for_this_machine(),
        Some(name) => super::realtime::Layout::parse(&name)?,
    };
    let mut est = Vec::new();
    for flag in ["--seed", "--process-noise", "--measurement-noise", "--sensing-range"] {
        if let Some(v) = a.opt::<String>(flag)? {
            est.extend([flag.to_string(), v]);
        }
    }
    let mut pln = Vec::new();
    for flag in ["--max-steps", "--solve-delay-ms", "--formulation", "--cuboids"] {
        if let Some(v) = a.opt::<String>(flag)? {
            pln.extend([flag.to_string(), v]);
        }
    }
    let mut planner = PlannerOptions { max_steps: a.opt("--max-steps")?, ..Default::default() };
    if let Some(f) = a.opt::<String>("--formulation")? {
        planner.formulation = Formulation::parse(&f)?;
    }
    if let Some(c) = a.opt::<String>("--cuboids")? {
        planner.cuboids = Some(CuboidMode::parse(&c)?);
    }
    // The stand-in maps gradually only for a mission with an assessment; the planner then must
    // not commit beyond the same range.
    planner.sensing_range = Some(a.get("--sensing-range", 100.0)?);
    planner.validate().map_err(|e| e.to_string())?;
    if a.has("--inject-solver-panic") {
        pln.push("--inject-solver-panic".into());
    }
    if a.has("--inject-solver-failure") {
        pln.push("--inject-solver-failure".into());
    }
    Ok(Options {
        scenario_path,
        tick_ms,
        deadline_fraction,
        out: a.opt::<String>("--out")?.map(Into::into),
        summary_json: a.opt::<String>("--summary-json")?.map(Into::into),
        load,
        // One default prefix, so that a run cleans up what a crashed earlier run left behind.
        prefix: a.get("--prefix", "sar_".to_string())?,
        rt_priority: a.get("--rt-priority", super::realtime::IPC_PRIORITY)?,
        layout,
        timeout: a.opt::<f64>("--timeout-s")?.map(Duration::from_secs_f64),
        quiet: a.has("--quiet"),
        passthrough_estimator: est,
        passthrough_planner: pln,
        planner,
        restart: RestartPolicy::parse(&a.get("--restart", "on-failure".to_string())?)?,
    })
}

pub fn run(argv: &[String]) -> ExitCode {
    if argv.iter().any(|a| a == "-h" || a == "--help") {
        println!("{USAGE}");
        return ExitCode::SUCCESS;
    }
    let opt = match parse(argv) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    let scn = match Scenario::load(&opt.scenario_path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let mut opt = opt;
    if scn.assessment.is_none() {
        // The map is whole from the start: nothing to keep within.
        opt.planner.sensing_range = None;
    } else if let Some(r) = opt.planner.sensing_range {
        opt.passthrough_planner.extend(["--sensing-range".to_string(), r.to_string()]);
    }
    match launch(&opt, &scn) {
        Ok(summary) => {
            if summary.base.status == MissionStatus::Aborted {
                ExitCode::FAILURE
            } else {
                ExitCode::SUCCESS
            }
        }
        Err(e) => {
            eprintln!("[launch] error: {e}");
            ExitCode::FAILURE
        }
    }
}

struct Progress {
    phase: Phase,
    visited: u32,
    total: u32,
    last_tick_ms: f64,
    commands: u64,
    fallbacks: u64,
    last_print: Instant,
}

fn launch(opt: &Options, scn: &Scenario) -> Result<LaunchSummary, String> {
    // The launcher (and every child, by inheritance) on the IPC core; the planner moves its solver
    // thread to the others (`--solver-cpus`).
    super::realtime::pin_current_thread(&opt.layout.process_cpus()).map_err(|e| format!("--layout {}: {e}", opt.layout.as_str()))?;
    let solver_cpus = super::realtime::cpu_list_arg(&opt.layout.solver_cpus());
    let exe = std::env::current_exe().map_err(|e| format!("current_exe: {e}"))?;
    let bin_dir = exe.parent().ok_or("no binary directory")?.to_path_buf();
    let run_dir = match &opt.out {
        Some(d) => d.clone(),
        None => std::env::temp_dir().join(format!("sar-launch-{}", opt.prefix.trim_end_matches('_'))),
    };
    std::fs::create_dir_all(&run_dir).map_err(|e| format!("{}: {e}", run_dir.display()))?;
    let reports = (run_dir.join("planner_report.json"), run_dir.join("controller_report.json"), run_dir.join("estimator_report.json"));
    // A launch is a new mission: no progress of an earlier one is taken over.
    let checkpoint = run_dir.join("planner_checkpoint.json");
    for r in [&reports.0, &reports.1, &reports.2, &checkpoint] {
        let _ = std::fs::remove_file(r);
        let _ = std::fs::remove_file(super::run_report::flight_log_path(r));
    }
    let scenario = opt.scenario_path.to_string_lossy().to_string();
    let tick = format!("{}", opt.tick_ms);
    let df = format!("{}", opt.deadline_fraction);
    let rt = format!("{}", opt.rt_priority);
    let common = ["--scenario", &scenario, "--prefix", &opt.prefix, "--tick-ms", &tick, "--rt-priority", &rt];

    // The monitor's node first: it also removes what dead processes of this prefix left behind.
    let node = services::create_node("launcher", &opt.prefix).map_err(|e| e.to_string())?;
    let command_topic = services::command(&node).map_err(|e| e.to_string())?;
    let command_rx = command_topic.receiver().map_err(|e| e.to_string())?;
    {
        let state_topic = services::state(&node).map_err(|e| e.to_string())?;
        if state_topic.publisher_count() > 0 || command_topic.publisher_count() > 0 {
            return Err(format!("iceoryx2 prefix {} is in use by a live run; pass another --prefix", opt.prefix));
        }
    }
    let waitset = services::waitset().map_err(|e| e.to_string())?;
    let _g1 = waitset.attach_notification(command_rx.listener()).map_err(|e| format!("{e:?}"))?;
    let _g2 = waitset.attach_interval(Duration::from_millis(250)).map_err(|e| format!("{e:?}"))?;

    let planner_report = reports.0.to_string_lossy().to_string();
    let checkpoint = checkpoint.to_string_lossy().to_string();
    let controller_report = reports.1.to_string_lossy().to_string();
    let estimator_report = reports.2.to_string_lossy().to_string();
    let load = format!("{}", opt.load);
    let argv = |extra: &[&str], more: &[String]| -> Vec<String> {
        extra.iter().chain(common.iter()).map(|s| s.to_string()).chain(more.iter().cloned()).collect()
    };
    // A restarted planner resumes from its checkpoint; a restarted stub goes on after its
    // predecessor (`--resume`: the estimator's plant from its last recorded state).
    let specs = vec![
        ProcessSpec {
            name: "planner".into(),
            program: exe.clone(),
            argv: argv(
                &[
                    "node",
                    "--deadline-fraction",
                    &df,
                    "--report",
                    &planner_report,
                    "--checkpoint",
                    &checkpoint,
                    "--solver-cpus",
                    &solver_cpus,
                ],
                &opt.passthrough_planner,
            ),
        },
        ProcessSpec {
            name: "controller".into(),
            program: bin_dir.join("controller_stub"),
            argv: argv(&["--deadline-fraction", &df, "--report", &controller_report, "--resume"], &[]),
        },
        ProcessSpec {
            name: "estimator".into(),
            program: bin_dir.join("estimator_stub"),
            argv: argv(&["--load", &load, "--report", &estimator_report, "--resume"], &opt.passthrough_estimator),
        },
    ];
    let started = ProcessSet::start(specs, opt.restart);
    // The children have inherited the IPC core; the launcher's own monitoring (a SCHED_OTHER wake-up
    // per command, progress lines) moves off it, beside the solver.
    if started.is_ok() {
        let _ = super::realtime::pin_current_thread(&opt.layout.solver_cpus());
    }
    let (mut children, mut abort_reason) = match started {
        Ok(set) => (Some(set), None),
        Err(e) => (None, Some(e)),
    };
    let t0 = Instant::now();
    let mut progress =
        Progress { phase: Phase::Hold, visited: 0, total: 0, last_tick_ms: 0.0, commands: 0, fallbacks: 0, last_print: Instant::now() };
    let mut rejects = RejectCounters::default();
    if !opt.quiet && abort_reason.is_none() {
        eprintln!(
            "[launch] {} at {} ms per tick (deadline {:.0} %), load {}, prefix {}",
            scn.name,
            opt.tick_ms,
            opt.deadline_fraction * 100.0,
            opt.load,
            opt.prefix
        );
    }
    while abort_reason.is_none() {
        match waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, Duration::from_secs(1)) {
            Ok(WaitSetRunResult::TerminationRequest) | Ok(WaitSetRunResult::Interrupt) => {
                abort_reason = Some("interrupted (SIGINT/SIGTERM)".into());
                break;
            }
            Ok(_) => {}
            Err(e) => {
                abort_reason = Some(format!("waitset: {e:?}"));
                break;
            }
        }
        let mut done = false;
        let _ = command_rx.drain(|c| match validate_command(&c, monotonic_ns()) {
            Ok(()) => {
                progress.commands += 1;
                let phase = Phase::from_wire(c.phase).unwrap_or(Phase::Hold);
                if PlannerStatus::from_wire(c.status).is_some_and(|s| s.is_fallback()) {
                    progress.fallbacks += 1;
                }
                if phase != progress.phase && !opt.quiet {
                    eprintln!("[launch] {:>6.1} s  phase {} (state {})", t0.elapsed().as_secs_f64(), phase.as_str(), c.state_sequence);
                }
                progress.phase = phase;
                progress.visited = c.cuboids_visited;
                progress.total = c.cuboids_total;
                if c.solve_us > 0 {
                    progress.last_tick_ms = c.solve_us as f64 * 1e-3;
                }
                done |= phase == Phase::Done;
            }
            Err(r) => rejects.record("launcher", "command", r),
        });
        if !opt.quiet && progress.last_print.elapsed() >= Duration::from_secs(2) {
            progress.last_print = Instant::now();
            eprintln!(
                "[launch] {:>6.1} s  {:<10}  cuboids {:>3}/{:<3}  commands {:>5}  fallbacks {:>4}  last solve {:>6.1} ms",
                t0.elapsed().as_secs_f64(),
                progress.phase.as_str(),
                progress.visited,
                progress.total,
                progress.commands,
                progress.fallbacks,
                progress.last_tick_ms
            );
        }
        if done {
            break;
        }
        for event in children.as_mut().map(|c| c.poll()).unwrap_or_default() {
            match event {
                ProcessEvent::Restarting { name, status } => eprintln!("[launch] {name} failed ({status}): restarting it"),
                ProcessEvent::Restarted { name } => eprintln!("[launch] {name} restarted"),
                ProcessEvent::Exited { name, status } => abort_reason = Some(format!("{name} exited early ({status})")),
            }
        }
        if opt.timeout.is_some_and(|t| t0.elapsed() > t) {
            abort_reason = Some(format!("timeout after {:?}", opt.timeout.unwrap_or_default()));
        }
    }
    let wall_s = t0.elapsed().as_secs_f64();
    // Stop the clock first (no new states), give the last state its tick to be answered, then
    // stop the planner and the controller.
    let restarts = children.as_ref().map(|c| c.restarts()).unwrap_or_default();
    if let Some(set) = children.as_mut() {
        set.stop("estimator", Duration::from_secs(5));
        std::thread::sleep(Duration::from_secs_f64(opt.tick_ms * 1e-3));
        set.stop_all(Duration::from_secs(5));
    }
    drop(_g1);
    drop(_g2);
    drop(waitset);
    drop(command_rx);
    drop(command_topic);
    drop(node);
    if children.as_ref().is_none_or(|c| c.all_exited()) {
        // SAFETY: every process of this prefix that this launcher started has exited, and the
        // prefix was checked free at start-up.
        if let Err(e) = unsafe { services::remove_domain_segment(&opt.prefix) } {
            eprintln!("[launch] warning: {e}");
        }
    }
    let leftovers = services::leftover_files(&opt.prefix);
    if !leftovers.is_empty() {
        eprintln!("[launch] warning: {} iceoryx2 files of prefix {} left, e.g. {}", leftovers.len(), opt.prefix, leftovers[0].display());
    }
    if let Some(r) = &abort_reason {
        eprintln!("[launch] aborted: {r}");
    }
    // A process that wrote no report (killed) still leaves its flight log: the summary is always
    // written, with what is known, and says which report was missing.
    let (planner, p_note): (PlannerReport, _) = read_report_or_log(&reports.0);
    let (controller, c_note): (ControllerReport, _) = read_report_or_log(&reports.1);
    let (estimator, e_note): (EstimatorReport, _) = read_report_or_log(&reports.2);
    let notes: Vec<String> = [("planner", p_note), ("controller", c_note), ("estimator", e_note)]
        .into_iter()
        .filter_map(|(who, n)| n.map(|n| format!("{who} report missing ({n})")))
        .collect();
    if !notes.is_empty() {
        eprintln!("[launch] {}", notes.join("; "));
        let why = notes.join("; ");
        abort_reason = Some(match abort_reason.take() {
            Some(r) => format!("{r}; {why}"),
            None => format!("incomplete records: {why}"),
        });
    }
    let mut merged = merge(scn, opt, &planner, &controller, &estimator, abort_reason, wall_s, leftovers.len());
    merged.summary.pipeline.restarts = restarts;
    write_outputs(opt, &merged)?;
    let s = &merged.summary;
    eprintln!(
        "[done] {}: {} after {} assessment + {} search steps, {}/{} cuboids, coverage {:.4}, min clearance {:.2} m, deadline misses {}, fallbacks {}, state->command p99 {:.0} us",
        s.base.scenario,
        s.base.status.as_str(),
        s.base.assessment_steps, s.base.search_steps, s.base.cuboids_visited, s.base.cuboids_total, s.base.coverage,
        s.base.min_clearance_m, s.deadline_misses, s.base.fallbacks, s.state_to_command_us.p99
    );
    Ok(merged.summary)
}

struct Merged {
    summary: LaunchSummary,
    ticks: Vec<TickRecord>,
    log: FlightLog,
}

/// What went wrong with the solver, for the summary's reason.
fn solver_trouble(planner: &PlannerReport) -> Option<String> {
    let hook = if planner.solver_failure_injected { " (injected: --inject-solver-failure)" } else { "" };
    let usable = planner.solves.iter().filter(|s| s.on_time).count();
    if planner.solves_failed > 0 {
        let every = if usable == 0 { "; no solve gave a plan: every search step flew the flagged fallback" } else { "" };
        Some(format!("the solver failed on {} of {} solves{hook}{every}", planner.solves_failed, planner.solves_started))
    } else if planner.solves_started > 0 && usable == 0 {
        Some(format!("none of {} solves came back in time: every search step flew the flagged fallback", planner.solves_started))
    } else {
        planner.no_solution_reason.as_ref().map(|r| format!("latest unusable search solve: {r}"))
    }
}

#[allow(clippy::too_many_arguments)]
fn merge(
    scn: &Scenario,
    opt: &Options,
    planner: &PlannerReport,
    controller: &ControllerReport,
    est: &EstimatorReport,
    abort: Option<String>,
    wall_s: f64,
    leftovers: usize,
) -> Merged {
    let by_state: BTreeMap<u64, &super::run_report::PlannerTick> = planner.ticks.iter().map(|t| (t.state_sequence, t)).collect();
    let cuboids = search_cuboids(&scn.objects, scn.camera.fov_deg, opt.planner.cuboid_mode(scn), scn.search.cuboid_depth);
    let mut ticks = Vec::new();
    let start = est.ticks.first().map_or(scn.agent.start, |t| t.position);
    let mut path = FlownPath { dt: scn.agent.dt, start, ..Default::default() };
    let mut facts = PlannerFacts::default();
    let (mut holds, mut causes) = (0, BTreeMap::<String, u64>::new());
    let has_assessment = scn.assessment.is_some();
    for w in est.ticks.windows(2) {
        let (from, to) = (&w[0], &w[1]);
        let pt = by_state.get(&from.sequence);
        let phase = pt.map_or(Phase::Hold, |t| t.phase);
        let search = phase == Phase::Search;
        match phase {
            Phase::Search => facts.search_steps += 1,
            Phase::Assessment => facts.assessment_steps += 1,
            _ if has_assessment && facts.search_steps == 0 => facts.assessment_steps += 1,
            _ => {}
        }
        if let Some(t) = pt {
            if search && t.status.is_fallback() {
                facts.fallbacks += 1;
            }
            if t.status == PlannerStatus::Hold {
                holds += 1;
            }
            if t.cause != FallbackCause::None {
                *causes.entry(t.cause.as_str().to_string()).or_default() += 1;
            }
        }
        path.positions.push(to.position);
        path.search.push(search);
        ticks.push(TickRecord {
            step: ticks.len(),
            phase,
            position: to.position,
            velocity: to.velocity,
            control: to.applied_force,
            visited: 0,
            tick_ms: pt.map_or(0.0, |t| t.tick_ms),
            binaries: pt.map_or(0, |t| t.binaries as usize),
            status: match to.applied_source.as_str() {
                "command" => pt.map_or("unknown".to_string(), |t| t.status.as_str().to_string()),
                other => format!("controller_{other}"),
            },
            warm_start_accepted: pt.is_some_and(|t| t.warm_start_accepted),
            nodes: pt.map_or(0, |t| t.nodes as i64),
        });
    }
    // The CSV's running count of visited cuboids, on the ground truth.
    let mut seen = vec![false; cuboids.len()];
    for (t, search) in ticks.iter_mut().zip(&path.search) {
        if *search {
            for (c, v) in cuboids.iter().zip(seen.iter_mut()) {
                *v |= c.bounds.contains(&t.position, 1e-9);
            }
        }
        t.visited = seen.iter().filter(|v| **v).count();
    }
    facts.tick_ms = planner.solves.iter().map(|s| s.tick_ms).collect();
    facts.binaries = planner.solves.iter().map(|s| s.binaries).collect();
    facts.warm_start_accepted = planner.solves.iter().filter(|s| s.warm_start_accepted).count();
    facts.objective_error_bound = planner.solves.iter().map(|s| s.objective_error_bound).fold(0.0, f64::max);
    facts.assessment = planner.p1.as_ref().map(|p| AssessmentSummary {
        status: p.status.clone(),
        visit_times: p.visit_times.clone(),
        visit_l1_m: p.visit_l1_m.clone(),
        objective: p.objective,
        mip_gap: p.mip_gap,
        solve_ms: p.solve_ms,
        nodes: p.nodes,
        binaries: p.binaries,
        solves: p.solves,
        replans: p.replans,
        rejected: p.rejected.clone(),
    });
    // The planner numbers the cuboids of its map; the summary numbers the scenario's.
    let model: Vec<SearchCuboid> = planner
        .cuboids
        .iter()
        .filter_map(|(min, max, _)| cuboids.iter().find(|c| c.bounds.min == *min && c.bounds.max == *max).cloned())
        .collect();
    facts.unreachable = if model.len() == planner.cuboids.len() {
        crate::simulate::unreachable_on(&cuboids, &model, &planner.unreachable)
    } else {
        Vec::<UnreachableCuboid>::new()
    };
    facts.end = planner.end.clone();
    facts.map_cuboids = Some(planner.cuboids.len());
    if let Some(t) = solver_trouble(planner) {
        facts.notes.push(t);
    }
    // A process that stopped on an error wrote why into its report.
    let abort = abort.map(|r| match planner.end.strip_prefix("error: ") {
        Some(why) => format!("{r}: planner: {why}"),
        None => r,
    });
    let base: Summary = summarize(scn, &opt.planner, &cuboids, &path, &facts, abort.as_deref());
    let visited = visited_on(&cuboids, &path);
    let mut ipc = BTreeMap::new();
    ipc.insert("state_estimator_to_planner".to_string(), Percentiles::of(&planner.state_latency_us));
    ipc.insert("state_estimator_to_controller".to_string(), Percentiles::of(&controller.state_latency_us));
    ipc.insert("map_estimator_to_planner".to_string(), Percentiles::of(&planner.map_latency_us));
    ipc.insert("command_planner_to_controller".to_string(), Percentiles::of(&controller.command_latency_us));
    ipc.insert("actuation_controller_to_estimator".to_string(), Percentiles::of(&est.actuation_latency_us));
    let mut rejected = planner.rejected.clone();
    for (topic, reasons) in controller.rejected.iter().chain(&est.rejected) {
        for (r, n) in reasons {
            *rejected.entry(topic.clone()).or_default().entry(r.clone()).or_default() += n;
        }
    }
    let pipeline = PipelineStats {
        prefix: opt.prefix.clone(),
        tick_ms_setting: opt.tick_ms,
        deadline_fraction: opt.deadline_fraction,
        load: opt.load,
        wall_s,
        states_published: est.states_published,
        states_answered: planner.ticks.len() as u64,
        commands_published: planner.commands_published,
        commands_applied: controller.commands_applied,
        late_publications: planner.late_publications,
        late_commands: controller.late_commands,
        missing_actuations: est.missing_actuations,
        holds,
        fallback_causes: causes,
        unsafe_brakes: planner.unsafe_brakes,
        solves_started: planner.solves_started,
        solves_late: planner.solves_late,
        solves_failed: planner.solves_failed,
        solver_failure_injected: planner.solver_failure_injected,
        stale_holds: planner.stale_holds,
        rejected_samples: rejected,
        estimator_tick_jitter_us: Percentiles::of(&est.tick_jitter_us),
        planner_cuboids_visited: planner.cuboids.iter().filter(|c| c.2).count(),
        planner_cuboids_total: planner.cuboids.len(),
        map_version: planner.map_version,
        objects_revealed: est.objects_revealed,
        obstacles_revealed: est.obstacles_revealed,
        leftover_iceoryx2_files: leftovers,
        restarts: BTreeMap::new(),
    };
    let summary = LaunchSummary {
        base,
        deadline_misses: controller.deadline_misses,
        ipc_latency_us: ipc,
        state_to_command_us: Percentiles::of(&controller.state_to_command_us),
        pipeline,
    };
    let log = FlightLog {
        scenario: scn.name.clone(),
        bounds: Some(scn.bounds),
        objects: scn.objects.iter().map(|o| o.bounds).collect(),
        obstacles: scn.obstacles.clone(),
        cuboids: cuboids.iter().zip(&visited).map(|(c, v)| (c.bounds, *v)).collect::<Vec<(Aabb, bool)>>(),
        start,
        phases: path.search.iter().map(|s| if *s { Phase::Search } else { Phase::Assessment }).collect(),
        positions: path.positions,
        waypoints: if has_assessment { scn.assessment_waypoints() } else { Vec::new() },
        last_plan: planner.last_plan.clone(),
    };
    Merged { summary, ticks, log }
}

fn write_outputs(opt: &Options, m: &Merged) -> Result<(), String> {
    if let Some(dir) = &opt.out {
        write_trajectory_csv(&dir.join("trajectory.csv"), &m.ticks).map_err(|e| format!("{}: {e}", dir.display()))?;
        eprintln!("[out] {}", dir.join("trajectory.csv").display());
        for f in write_plots(dir, &m.log).map_err(|e| format!("{}: cannot write plots: {e}", dir.display()))? {
            eprintln!("[out] {}", f.display());
        }
    }
    let json = serde_json::to_string_pretty(&m.summary).map_err(|e| e.to_string())?;
    match &opt.summary_json {
        Some(f) => {
            if let Some(parent) = f.parent().filter(|p| !p.as_os_str().is_empty()) {
                let _ = std::fs::create_dir_all(parent);
            }
            let tmp = f.with_extension("json.tmp");
            std::fs::write(&tmp, json + "\n").and_then(|_| std::fs::rename(&tmp, f)).map_err(|e| format!("{}: {e}", f.display()))?;
            eprintln!("[out] {}", f.display());
        }
        None => println!("{json}"),
    }
    Ok(())
}
