//! `planner launch SCENARIO.toml ...`: starts the planner (`planner node`) and the vehicle's
//! processes ([`processes`]: the stubs, or the PX4 bridge with the mock or a real autopilot, and
//! the map stand-in) with one iceoryx2 prefix under one supervisor, shows mission progress from
//! the command stream, records the flown path from the state service ([`recorder`]), stops them
//! when the mission is over (or on Ctrl-C, the timeout, a child that cannot be restarted), and
//! merges their reports into the trajectory CSV, the plots and the summary JSON ([`merge`]: the
//! `simulate` fields, the pipeline's timing and, with a PX4 vehicle, [`vehicle`]).

pub mod merge;
mod processes;
pub mod recorder;
pub mod vehicle;

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use interfaces::validate::{validate_command, RejectCounters};
use interfaces::{monotonic_ns, services, Phase, PlannerStatus};
use serde::Serialize;

use crate::cli::{LaunchArgs, PlanFlags, Restart, Vehicle};
use planner::mission::summary::{MissionStatus, Percentiles, Summary};
use planner::mission::PlannerOptions;
use processes::RunFiles;
use recorder::StateRecorder;
use runtime::process::{ProcessEvent, ProcessSet, RestartPolicy};
use runtime::run_report::{read_report_or_log, ControllerReport, EstimatorReport, PlannerReport, Rejections};
use vehicle::VehicleStats;
use world::scenario::Scenario;

/// The re-planning tolerance with a PX4 vehicle [m]: above the position lag its controller keeps
/// behind the plan at the limits flown (2.6-2.8 m measured against the mock at 7.65 m/s).
const PX4_REPLAN_TOLERANCE_M: f64 = 3.0;
/// The sweep's lead-in with a PX4 vehicle, in steps of full-speed travel (the planner's default is 1).
const PX4_LEAD_IN_STEPS: f64 = 2.0;

/// The bridge's `--handback-timeout-s` (its default, which the launcher passes).
const BRIDGE_HANDBACK_TIMEOUT_S: f64 = 5.0;
/// PX4's `COM_OF_LOSS_T` as the mock has it (its default) [s].
const MOCK_OFFBOARD_LOSS_S: f64 = 1.0;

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
    /// With re-planning from the reference: solves started from the previous plan's state, and
    /// states too far from it that restarted from the measured state.
    pub reference_starts: usize,
    pub reference_resyncs: usize,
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
    /// The vehicle the run flew (`--vehicle`).
    pub vehicle: Vehicle,
    /// States the launcher's recorder took from the state service (the flown path).
    pub states_recorded: usize,
    /// Where a restarted state publisher went back in its history (none when every restart resumed
    /// from the last published state).
    pub state_rewinds: Vec<recorder::Rewind>,
    /// Where the summary's path and clearance come from: the plant's truth (the estimator stub
    /// knows it, also under measurement noise) or the recorded states (any other vehicle).
    pub path_source: &'static str,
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
    /// The summary's verdict on the judged path beside the planner's own.
    pub verdicts: merge::Verdicts,
    /// With a PX4 vehicle: the setpoint stream, time to OFFBOARD, mode changes, failsafes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vehicle: Option<VehicleStats>,
}

/// The launch's settings, checked.
pub(crate) struct Options {
    pub scenario_path: PathBuf,
    pub vehicle: Vehicle,
    pub tick_ms: f64,
    pub deadline_fraction: f64,
    pub out: Option<PathBuf>,
    pub summary_json: Option<PathBuf>,
    pub load: f64,
    pub prefix: String,
    pub layout: runtime::realtime::Layout,
    pub timeout: Option<Duration>,
    pub quiet: bool,
    pub seed: Option<u64>,
    pub process_noise: Option<f64>,
    pub measurement_noise: Option<f64>,
    pub solve_delay_ms: u64,
    pub inject_solver_failure: bool,
    pub inject_solver_panic: bool,
    pub rt_priority: i32,
    pub mavlink: String,
    pub origin: Option<[f64; 3]>,
    pub arm: bool,
    pub start_tolerance_m: f64,
    pub takeover_from: Vec<String>,
    pub assume_limits: Option<[f64; 4]>,
    pub mock_params: Vec<String>,
    pub mock_wind: [f64; 3],
    pub mock_start_mode: String,
    pub mock_disarmed: bool,
    pub mock_start_offset: [f64; 3],
    pub mock_loss: f64,
    pub mock_delay_ms: f64,
    pub mock_jitter_ms: f64,
    pub pilot_posctl_after_s: Option<f64>,
    pub planner_loss_s: f64,
    /// The planner's flags as given (passed on to the node) and what they make.
    pub plan_flags: PlanFlags,
    pub planner: PlannerOptions,
    pub restart: RestartPolicy,
    /// `--link`: the off-board link's Zenoh configuration (`None` inside: the built-in one).
    pub link: Option<Option<PathBuf>>,
    pub link_vehicle: String,
    pub link_connect: Option<String>,
}

/// `--link zenoh` or `--link zenoh:CONFIG` (an existing file).
fn parse_link(flag: Option<&str>) -> Result<Option<Option<PathBuf>>, LaunchError> {
    match flag {
        None => Ok(None),
        Some("zenoh") => Ok(Some(None)),
        Some(s) => match s.strip_prefix("zenoh:") {
            Some(p) if std::path::Path::new(p).is_file() => Ok(Some(Some(PathBuf::from(p)))),
            Some(p) => Err(LaunchError::Input(format!("--link {s}: {p:?} is not a file (a Zenoh JSON5 configuration)"))),
            None => Err(LaunchError::Input(format!("--link {s}: expected zenoh or zenoh:CONFIG"))),
        },
    }
}

impl Options {
    fn new(a: LaunchArgs, scn: &Scenario) -> Result<Self, LaunchError> {
        let real_time_ms = scn.agent.dt * 1e3;
        let tick_ms = match (a.vehicle, a.tick_ms) {
            (Vehicle::Stub, t) => t.unwrap_or(100.0),
            (_, None) => real_time_ms,
            (_, Some(t)) if (t - real_time_ms).abs() < 1e-6 => t,
            (_, Some(t)) => {
                return Err(LaunchError::Input(format!(
                    "--tick-ms {t}: a PX4 vehicle flies in real time, a tick is the scenario's dT ({real_time_ms} ms)"
                )))
            }
        };
        // The processes' rule (each of them checks it again), and the launcher's own floor of 1 ms.
        let deadline_fraction =
            runtime::Timing::checked(tick_ms, a.deadline_fraction).map_err(|e| LaunchError::Input(e.to_string()))?.deadline_fraction;
        let load = a.load;
        if !(tick_ms >= 1.0 && (0.0..=1.0).contains(&load)) {
            return Err(LaunchError::Input("--tick-ms must be >= 1, --load within [0, 1]".into()));
        }
        if !(0.0..=1.0).contains(&a.mock_loss) || !(a.mock_delay_ms >= 0.0) || !(a.mock_jitter_ms >= 0.0) || !(a.planner_loss_s > 0.0) {
            return Err(LaunchError::Input(
                "--mock-loss within [0, 1], --mock-delay-ms and --mock-jitter-ms >= 0, --planner-loss-s > 0".into(),
            ));
        }
        if a.vehicle == Vehicle::Mavlink && a.origin.is_none() {
            return Err(LaunchError::Input(
                "--vehicle mavlink needs --origin X,Y,Z: the scenario (ENU) coordinates of PX4's local origin, the EKF origin \
                 (where the autopilot's local NED frame has its zero, usually the home position); a wrong origin flies the \
                 whole plan displaced"
                    .into(),
            ));
        }
        if !(a.start_tolerance_m > 0.0) {
            return Err(LaunchError::Input(format!("--start-tolerance-m must be > 0, got {}", a.start_tolerance_m)));
        }
        let layout = match &a.layout {
            None => runtime::realtime::Layout::for_this_machine(),
            Some(name) => runtime::realtime::Layout::parse(name)?,
        };
        let mut plan_flags = a.plan.clone();
        // The stand-in maps gradually only for a mission with an assessment; the planner then must
        // not commit beyond the same range. A map whole from the start has nothing to keep within.
        plan_flags.sensing_range = if scn.assessment.is_some() { Some(a.plan.sensing_range.unwrap_or(100.0)) } else { None };
        // A PX4 vehicle tracks the plan with its own controller, behind it, unless a flag says otherwise:
        // - the planner keeps its plan as the reference (docs/formulation.md, "Re-planning from the
        //   reference");
        // - its velocity changes within a step, which the paper's `p + dT v` does not predict
        //   (docs/formulation.md, "Margins against the state estimate's error");
        // - it cuts a turn onto a row inside it: the longer lead-in lets it settle on the row's plane
        //   (the camera's distance band) before the first cell.
        if a.vehicle != Vehicle::Stub {
            plan_flags.replan_from_reference.get_or_insert(PX4_REPLAN_TOLERANCE_M);
            plan_flags.filter_prediction.get_or_insert(planner::mission::estimate::Prediction::MeanVelocity);
            plan_flags.lead_in_steps.get_or_insert(PX4_LEAD_IN_STEPS);
        }
        let planner = plan_flags.options()?;
        let link = parse_link(a.link.as_deref())?;
        if !runtime::cli::valid_vehicle_id(&a.link_vehicle) {
            return Err(LaunchError::Input(format!(
                "--link-vehicle {:?}: expected 1 to 32 ASCII letters, digits, '_' or '-'",
                a.link_vehicle
            )));
        }
        Ok(Options {
            scenario_path: a.scenario,
            vehicle: a.vehicle,
            tick_ms,
            deadline_fraction,
            out: a.out,
            summary_json: a.summary_json,
            load,
            prefix: a.prefix,
            layout,
            timeout: a.timeout_s.map(Duration::from_secs_f64),
            quiet: a.quiet,
            seed: a.seed,
            process_noise: a.process_noise,
            measurement_noise: a.measurement_noise,
            solve_delay_ms: a.solve_delay_ms.unwrap_or(0),
            inject_solver_failure: a.inject_solver_failure,
            inject_solver_panic: a.inject_solver_panic,
            rt_priority: a.rt_priority,
            mavlink: a.mavlink,
            origin: a.origin,
            arm: a.arm,
            start_tolerance_m: a.start_tolerance_m,
            takeover_from: a.takeover_from,
            assume_limits: a.assume_limits,
            mock_params: a.mock_param,
            mock_wind: a.mock_wind,
            mock_start_mode: a.mock_start_mode,
            mock_disarmed: a.mock_disarmed,
            mock_start_offset: a.mock_start_offset,
            mock_loss: a.mock_loss,
            mock_delay_ms: a.mock_delay_ms,
            mock_jitter_ms: a.mock_jitter_ms,
            pilot_posctl_after_s: a.pilot_posctl_after_s,
            planner_loss_s: a.planner_loss_s,
            plan_flags,
            planner,
            restart: match a.restart {
                Restart::OnFailure => RestartPolicy::on_failure(),
                Restart::Never => RestartPolicy::Never,
            },
            link,
            link_vehicle: a.link_vehicle,
            link_connect: a.link_connect,
        })
    }
}

/// Why `planner launch` did not end with a mission summary that is not `aborted`.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// The scenario (exit status 2).
    #[error(transparent)]
    Scenario(#[from] world::scenario::ScenarioError),
    /// The planner's settings (exit status 2).
    #[error(transparent)]
    Options(#[from] planner::mission::OptionsError),
    /// `--layout` (exit status 2).
    #[error(transparent)]
    Layout(#[from] runtime::realtime::RealtimeError),
    /// Another flag (exit status 2).
    #[error("{0}")]
    Input(String),
    /// The run could not be set up or its outputs not written.
    #[error("{0}")]
    Run(String),
    /// The summary was written and says `aborted`.
    #[error("the mission was aborted: {0}")]
    Aborted(String),
}

impl LaunchError {
    pub(crate) fn exit_code(&self) -> ExitCode {
        match self {
            LaunchError::Scenario(_) | LaunchError::Options(_) | LaunchError::Layout(_) | LaunchError::Input(_) => ExitCode::from(2),
            _ => ExitCode::FAILURE,
        }
    }
}

/// `planner launch`: runs the mission; the summary is written in every case but an input error.
pub fn run(a: LaunchArgs) -> Result<LaunchSummary, LaunchError> {
    let scn = Scenario::load(&a.scenario)?;
    let opt = Options::new(a, &scn)?;
    let summary = launch(&opt, &scn).map_err(LaunchError::Run)?;
    if summary.base.status == MissionStatus::Aborted {
        return Err(LaunchError::Aborted(summary.base.reason.clone().unwrap_or_default()));
    }
    Ok(summary)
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
    runtime::realtime::pin_current_thread(&opt.layout.process_cpus()).map_err(|e| format!("--layout {}: {e}", opt.layout.as_str()))?;
    let solver_cpus = runtime::realtime::cpu_list_arg(&opt.layout.solver_cpus());
    let run_dir = match &opt.out {
        Some(d) => d.clone(),
        None => std::env::temp_dir().join(format!("sar-launch-{}", opt.prefix.trim_end_matches('_'))),
    };
    std::fs::create_dir_all(&run_dir).map_err(|e| format!("{}: {e}", run_dir.display()))?;
    let files = RunFiles::in_dir(&run_dir);
    // A launch is a new mission: no progress of an earlier one is taken over.
    for r in files.all() {
        let _ = std::fs::remove_file(r);
        let _ = std::fs::remove_file(runtime::run_report::flight_log_path(r));
        let _ = std::fs::remove_file(runtime::resume_point::resume_point_path(r));
    }

    // The monitor's node first: it also removes what dead processes of this prefix left behind.
    let node = services::create_node("launcher", &opt.prefix).map_err(|e| e.to_string())?;
    let command_topic = services::command(&node).map_err(|e| e.to_string())?;
    let command_rx = command_topic.receiver().map_err(|e| e.to_string())?;
    let state_topic = services::state(&node).map_err(|e| e.to_string())?;
    if state_topic.publisher_count() > 0 || command_topic.publisher_count() > 0 {
        return Err(format!("iceoryx2 prefix {} is in use by a live run; pass another --prefix", opt.prefix));
    }
    // The recorder subscribes before any child starts: the estimator's first state is recorded.
    let state_rx = state_topic.receiver().map_err(|e| e.to_string())?;
    let mut recorder = StateRecorder::default();
    let waitset = services::waitset().map_err(|e| e.to_string())?;
    let _g1 = waitset.attach_notification(command_rx.listener()).map_err(|e| format!("{e:?}"))?;
    let _g2 = waitset.attach_interval(Duration::from_millis(250)).map_err(|e| format!("{e:?}"))?;
    let _g3 = waitset.attach_notification(state_rx.listener()).map_err(|e| format!("{e:?}"))?;

    let specs = processes::specs(opt, scn, &files, solver_cpus)?;
    let started = ProcessSet::start(specs, opt.restart);
    // The children have inherited the IPC core; the launcher's own monitoring (a SCHED_OTHER wake-up
    // per command, progress lines) moves off it, beside the solver.
    if started.is_ok() {
        let _ = runtime::realtime::pin_current_thread(&opt.layout.solver_cpus());
    }
    let (mut children, mut abort_reason) = match started {
        Ok(set) => (Some(set), None),
        Err(e) => (None, Some(e.to_string())),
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
        recorder.drain(&state_rx);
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
                // The vehicle flies without its off-board link: losing it for good is reported, not
                // an end of the mission.
                ProcessEvent::Exited { name, status } if name == "link" => {
                    eprintln!("[launch] the off-board link exited ({status}) and is not restarted: flying on without it")
                }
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
        match opt.vehicle {
            Vehicle::Stub => {
                // The source of states first, then give the last state its tick to be answered.
                set.stop("estimator", Duration::from_secs(5));
                std::thread::sleep(Duration::from_secs_f64(opt.tick_ms * 1e-3));
                recorder.drain(&state_rx);
            }
            Vehicle::MockPx4 | Vehicle::Mavlink => {
                // The bridge hands the vehicle back (AUTO.LOITER, the hold streamed until the
                // vehicle is out of OFFBOARD) and exits by itself after the planner's Done; asked to
                // stop (an abort) it does the same. Never cut its stream while the vehicle may still
                // be in OFFBOARD: that is PX4's offboard-loss failsafe.
                let handback = Duration::from_secs_f64(BRIDGE_HANDBACK_TIMEOUT_S + 3.0);
                let done = abort_reason.is_none();
                if !(done && set.wait_exit("bridge", handback)) {
                    set.stop("bridge", handback);
                }
                recorder.drain(&state_rx);
                if opt.vehicle == Vehicle::MockPx4 {
                    // The vehicle flies on after the bridge: watched for two offboard-loss times
                    // more, a failsafe after the end is in the mock's report.
                    std::thread::sleep(Duration::from_secs_f64(2.0 * MOCK_OFFBOARD_LOSS_S + 0.5));
                    set.stop("mock_px4", Duration::from_secs(5));
                }
            }
        }
        set.stop_all(Duration::from_secs(5));
    }
    recorder.drain(&state_rx);
    drop(_g1);
    drop(_g2);
    drop(_g3);
    drop(waitset);
    drop(command_rx);
    drop(state_rx);
    drop(command_topic);
    drop(state_topic);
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
    let (planner, p_note): (PlannerReport, _) = read_report_or_log(&files.planner);
    let mut notes: Vec<String> = p_note.map(|n| format!("planner report missing ({n})")).into_iter().collect();
    let (controller, estimator): (ControllerReport, EstimatorReport) = match opt.vehicle {
        Vehicle::Stub => {
            let (c, c_note) = read_report_or_log(&files.controller);
            let (e, e_note) = read_report_or_log(&files.estimator);
            notes.extend(
                [("controller", c_note), ("estimator", e_note)]
                    .into_iter()
                    .filter_map(|(w, n)| n.map(|n| format!("{w} report missing ({n})"))),
            );
            (c, e)
        }
        _ => {
            let (m, m_note): (EstimatorReport, _) = read_report_or_log(&files.mapper);
            notes.extend(m_note.map(|n| format!("map stand-in report missing ({n})")));
            (ControllerReport::default(), m)
        }
    };
    let origin = processes::px4_origin(opt, scn).unwrap_or_default();
    let vehicle = match opt.vehicle {
        Vehicle::Stub => None,
        Vehicle::MockPx4 => Some(vehicle::vehicle_stats(&files.bridge, Some(&files.mock), scn, origin)),
        Vehicle::Mavlink => Some(vehicle::vehicle_stats(&files.bridge, None, scn, origin)),
    };
    if vehicle.as_ref().is_some_and(|v| !v.bridge_report) {
        notes.push("bridge report missing".into());
    }
    if let Some(r) = vehicle.as_ref().and_then(|v| v.takeover_refusal.as_ref()) {
        // The bridge never took the vehicle over: the run ends there, and the summary says why.
        let why = format!("takeover refused: {}", r.reason);
        abort_reason = Some(match abort_reason.take() {
            Some(a) => format!("{why} ({a})"),
            None => why,
        });
    }
    if !notes.is_empty() {
        eprintln!("[launch] {}", notes.join("; "));
        let why = notes.join("; ");
        abort_reason = Some(match abort_reason.take() {
            Some(r) => format!("{r}; {why}"),
            None => format!("incomplete records: {why}"),
        });
    }
    let mut merged = merge::merge(scn, opt, &planner, &controller, &estimator, &recorder, abort_reason, wall_s, leftovers.len());
    merged.summary.pipeline.restarts = restarts;
    if let Some(c) = vehicle.as_ref().and_then(|v| v.mock.as_ref()).and_then(|m| m.flown_first_contact.as_ref()) {
        planner::mission::summary::contact_on_vehicle_path(&mut merged.summary.base, c, "the mock's own position, 10 Hz");
    }
    merged.summary.vehicle = vehicle;
    merge::write_outputs(opt, &merged)?;
    let s = &merged.summary;
    eprintln!(
        "[done] {}, deadline misses {}, fallbacks {}, state->command p99 {:.0} us",
        s.base.headline(),
        s.deadline_misses,
        s.base.fallbacks,
        s.state_to_command_us.p99
    );
    Ok(merged.summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use planner::mission::estimate::Prediction;
    use planner::mission::options::ReplanFrom;

    fn options(argv: &[&str]) -> PlannerOptions {
        let scenario = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/paper-fig5.toml");
        let argv: Vec<String> = ["launch", scenario].iter().chain(argv).map(|s| s.to_string()).collect();
        let crate::cli::Command::Launch(a) = crate::cli::parse(&argv).expect("parses").command else { panic!("not launch") };
        let scn = Scenario::load(&a.scenario).expect("fig5");
        Options::new(a, &scn).expect("valid").planner
    }

    /// A PX4 vehicle gets the settings for a vehicle that tracks behind the plan; the stubs keep
    /// the paper's; a flag given on the command line wins over either.
    #[test]
    fn a_px4_vehicle_gets_the_reference_start_the_mean_velocity_and_the_longer_lead_in() {
        let px4 = options(&["--vehicle", "mock-px4"]);
        assert_eq!(px4.replan_from, ReplanFrom::Reference { tolerance_m: PX4_REPLAN_TOLERANCE_M });
        assert_eq!(px4.estimate.prediction, Prediction::MeanVelocity);
        assert_eq!(px4.lead_in_steps, PX4_LEAD_IN_STEPS);
        let stub = options(&[]);
        let paper = PlannerOptions::default();
        assert_eq!(
            (stub.replan_from, stub.estimate.prediction, stub.lead_in_steps),
            (paper.replan_from, paper.estimate.prediction, paper.lead_in_steps)
        );
        let given = options(&[
            "--vehicle",
            "mock-px4",
            "--replan-from-reference",
            "0",
            "--filter-prediction",
            "step-velocity",
            "--lead-in-steps",
            "1",
        ]);
        assert_eq!(
            (given.replan_from, given.estimate.prediction, given.lead_in_steps),
            (ReplanFrom::Measured, Prediction::StepVelocity, 1.0)
        );
    }
}
