//! What each process writes at exit (`--report FILE`, JSON) for the launcher to merge.
//!
//! A process's memory must not grow with the mission's length, so the per-sample records (one per
//! tick, solve or received sample) are not kept: they are streamed to a JSON-lines flight log next
//! to the report ([`FlightLog`], `X_report.json` -> `X_report.log.jsonl`, one record a line) and
//! the report holds the counters, bounded latency summaries ([`Histogram`]) and the log's path.
//! [`read_report`] reads a report with its log's records back into the report's vectors, so that
//! readers (launcher, benchmarks) see every record as before.

use std::collections::BTreeMap;
use std::io::BufRead;
use std::path::{Path, PathBuf};

use interfaces::validate::RejectCounters;
use interfaces::{FallbackCause, Phase, PlannerStatus};
use serde::{Deserialize, Serialize};

use crate::Vec3;

pub mod bridge;
mod flight_log;
mod histogram;
pub mod mock_px4;

pub use flight_log::{close_flight_log, record, FlightLog};
pub use histogram::{Histogram, LatencySummary};

/// Rejected samples per topic and reason.
pub type Rejections = BTreeMap<String, BTreeMap<String, u64>>;

pub fn add_rejections(out: &mut Rejections, topic: &str, counters: &RejectCounters) {
    for (reason, n) in counters.nonzero() {
        *out.entry(topic.to_string()).or_default().entry(reason.as_str().to_string()).or_default() += n;
    }
}

/// One answered state, as the planner saw it.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PlannerTick {
    pub state_sequence: u64,
    pub phase: Phase,
    pub status: PlannerStatus,
    pub cause: FallbackCause,
    /// Guidance + build + solve of the plan published [ms] (0 for holds and shifted plans).
    pub tick_ms: f64,
    pub binaries: u32,
    pub nodes: u64,
    pub warm_start_accepted: bool,
    pub cuboids_visited: u32,
    pub cuboids_total: u32,
    /// `deadline - publication` [us]; negative when published late.
    pub slack_us: f64,
    pub map_version: u32,
    pub objective_error_bound: f64,
    /// Where the published plan puts the vehicle at the next state (its first planned position),
    /// so that a run's log shows how far the vehicle flew from its plan, step by step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planned_next: Option<[f64; 3]>,
}

/// `Display` as the enum's serde name (its name in the reports), for the report enums below.
macro_rules! display_as_serde_name {
    ($($t:ty),*) => {$(
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                match serde_json::to_value(self) {
                    Ok(serde_json::Value::String(name)) => f.write_str(&name),
                    _ => write!(f, "{self:?}"),
                }
            }
        }
    )*};
}
display_as_serde_name!(SolveSource, P1Status, AppliedSource, MissKind);

/// Where a solve's plan came from: the planner's `PlanSource`, mirrored here because that enum
/// lives above this crate (the planner converts with `From`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolveSource {
    Optimal,
    TimeLimited,
    NoSolution,
    Done,
}

/// One completed P2 solve (published or not).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SolveRecord {
    pub state_sequence: u64,
    /// Guidance + build + solve wall time [ms].
    pub tick_ms: f64,
    pub binaries: usize,
    pub warm_start_accepted: bool,
    pub objective_error_bound: f64,
    /// Where the plan came from.
    pub source: SolveSource,
    /// HiGHS time limit it was given [ms].
    pub time_limit_ms: f64,
    /// Back before the deadline and published.
    pub on_time: bool,
}

/// How the P1 solve ended: the planner's `SolveStatus`, mirrored here because that enum lives
/// above this crate (the planner converts with `From`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum P1Status {
    Optimal,
    TimeLimited,
    TimeLimitNoSolution,
    Infeasible,
    SolverError,
}

/// The first P1 plan and the P1 solves after it: what the planner reports and the mission summary
/// shows (`assessment`), one type so that the two cannot drift apart.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct P1Summary {
    pub status: P1Status,
    pub visit_times: Vec<usize>,
    pub visit_l1_m: Vec<f64>,
    #[serde(deserialize_with = "f64_or_nan")]
    pub objective: f64,
    /// NaN when HiGHS has no gap (an optimum of 0); JSON writes it as `null`.
    #[serde(deserialize_with = "f64_or_nan")]
    pub mip_gap: f64,
    pub solve_ms: f64,
    pub nodes: i64,
    pub binaries: usize,
    /// P1 solves: the first plan and the re-plans after the map gained a box.
    #[serde(default)]
    pub solves: usize,
    /// Re-plans after the map gained a box.
    #[serde(default)]
    pub replans: usize,
    /// Why a P1 plan was not flown (the latest), if one was not.
    #[serde(default)]
    pub rejected: Option<String>,
}

/// The planner report's P1 section: the summary's fields at its top level, as before.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct P1Report {
    #[serde(flatten)]
    pub summary: P1Summary,
    /// State sequence whose command carried the plan's first control.
    pub first_sequence: u64,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PlannerReport {
    pub states_received: u64,
    pub commands_published: u64,
    /// Commands published after their deadline.
    pub late_publications: u64,
    /// States not answered because their deadline had passed on arrival.
    pub stale_states: u64,
    pub solves_started: u64,
    pub solves_late: u64,
    pub maps_received: u64,
    pub map_version: u32,
    pub rejected: Rejections,
    /// Read back from the flight log by [`read_report`] (not written in the report).
    #[serde(default, skip_serializing)]
    pub ticks: Vec<PlannerTick>,
    #[serde(default, skip_serializing)]
    pub solves: Vec<SolveRecord>,
    /// Estimator -> planner, state samples: receive - publication [us] (from the flight log).
    #[serde(default, skip_serializing)]
    pub state_latency_us: Vec<f64>,
    /// Estimator -> planner, map samples [us] (from the flight log).
    #[serde(default, skip_serializing)]
    pub map_latency_us: Vec<f64>,
    pub p1: Option<P1Report>,
    /// Search cuboids of the planner's map ([min, max]) and whether each was visited.
    pub cuboids: Vec<([f64; 3], [f64; 3], bool)>,
    /// Cuboids the search gave up on: (index into `cuboids`, why), as of the last solve.
    #[serde(default)]
    pub unreachable: Vec<(usize, String)>,
    pub last_plan: Vec<Vec3>,
    /// Why the mission ended ("complete", "max_steps", "interrupted").
    pub end: String,
    /// States answered with a hold because they were older than one tick on arrival.
    #[serde(default)]
    pub stale_holds: u64,
    /// Solves that failed (the solver returned no plan: `--inject-solver-failure`), each answered
    /// by the flagged fallback.
    #[serde(default)]
    pub solves_failed: u64,
    /// The solver-failure test hook was on.
    #[serde(default)]
    pub solver_failure_injected: bool,
    /// Commands that braked because the plan in hand was unsafe on the newest map (cause `plan_unsafe`).
    #[serde(default)]
    pub unsafe_brakes: usize,
    /// With re-planning from the reference: solves started from the previous plan's state, and
    /// states too far from it that restarted from the measured state.
    #[serde(default)]
    pub reference_starts: usize,
    #[serde(default)]
    pub reference_resyncs: usize,
    /// Why the latest search solve gave no usable plan.
    #[serde(default)]
    pub no_solution_reason: Option<String>,
    /// Why the latest refused map was refused (its objects needed more search cuboids than can
    /// be searched); the refusals are counted in `rejected["map"]["too_many_search_cuboids"]`.
    #[serde(default)]
    pub map_refused_reason: Option<String>,
    /// Times the state stream stopped for more than two ticks (the estimator died or stalled).
    #[serde(default)]
    pub state_outages: u64,
    #[serde(default)]
    pub longest_state_outage_ms: f64,
    /// Restarts of the state publisher seen (its sequence began again).
    #[serde(default)]
    pub publisher_restarts: u64,
    /// The checkpoint this run resumed from, if any.
    #[serde(default)]
    pub resumed: Option<ResumeReport>,
    /// The per-sample records ([`PlannerRecord`], JSON lines); none without `--report`.
    #[serde(default)]
    pub flight_log: Option<PathBuf>,
    #[serde(default)]
    pub state_latency: LatencySummary,
    #[serde(default)]
    pub map_latency: LatencySummary,
    /// The motion limits the planner flew, each with its source: a `world::limits::LimitsInForce`
    /// as JSON (this crate does not depend on `world`; `serde_json::from_value` reads it back).
    #[serde(default)]
    pub limits_in_force: Option<serde_json::Value>,
}

/// An `f64` that JSON may carry as `null` (serde_json writes NaN and infinities so).
fn f64_or_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// A line of the planner's flight log.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "record", rename_all = "snake_case")]
pub enum PlannerRecord {
    /// A published command.
    Tick(PlannerTick),
    Solve(SolveRecord),
    StateLatency {
        us: f64,
    },
    MapLatency {
        us: f64,
    },
}

/// What a restarted planner took over from its checkpoint.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ResumeReport {
    pub assessment_done: bool,
    pub search_steps: usize,
    pub cuboids_visited: usize,
    pub cuboids_total: usize,
    pub map_version: u32,
}

/// Where the force applied to the plant came from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AppliedSource {
    /// Nothing applied yet (the estimator's first state).
    #[default]
    None,
    /// The command answering the state.
    Command,
    /// The controller held (no fresh command by the deadline).
    Hold,
    /// No actuation reached the plant: it braked on its own.
    Missing,
}

impl From<interfaces::ActuationSource> for AppliedSource {
    fn from(s: interfaces::ActuationSource) -> Self {
        match s {
            interfaces::ActuationSource::Command => AppliedSource::Command,
            interfaces::ActuationSource::Hold => AppliedSource::Hold,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ControllerTick {
    pub state_sequence: u64,
    /// `command` or `hold` (an actuation sample's source).
    pub source: AppliedSource,
    pub force: Vec3,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ControllerReport {
    pub states_received: u64,
    pub commands_received: u64,
    pub commands_applied: u64,
    /// Commands that arrived after their deadline (ignored; the hold was already sent).
    pub late_commands: u64,
    /// Commands for a state other than the latest (ignored).
    pub stale_commands: u64,
    /// States for which no fresh command arrived by the deadline: the controller held.
    pub deadline_misses: u64,
    pub rejected: Rejections,
    /// Estimator -> controller, state samples [us] (from the flight log).
    #[serde(default, skip_serializing)]
    pub state_latency_us: Vec<f64>,
    /// Planner -> controller, command samples [us] (from the flight log).
    #[serde(default, skip_serializing)]
    pub command_latency_us: Vec<f64>,
    /// State publication -> command received by the controller [us] (from the flight log).
    #[serde(default, skip_serializing)]
    pub state_to_command_us: Vec<f64>,
    #[serde(default, skip_serializing)]
    pub ticks: Vec<ControllerTick>,
    /// Every deadline miss and late command (from the flight log).
    #[serde(default, skip_serializing)]
    pub misses: Vec<MissRecord>,
    /// Times the state stream stopped for more than two ticks.
    #[serde(default)]
    pub state_outages: u64,
    /// Times the commands stopped for more than two ticks while states kept coming (the
    /// controller held).
    #[serde(default)]
    pub command_outages: u64,
    #[serde(default)]
    pub longest_command_outage_ms: f64,
    /// Restarts of the state or command publisher seen.
    #[serde(default)]
    pub publisher_restarts: u64,
    /// The per-sample records ([`ControllerRecord`], JSON lines); none without `--report`.
    #[serde(default)]
    pub flight_log: Option<PathBuf>,
    #[serde(default)]
    pub state_latency: LatencySummary,
    #[serde(default)]
    pub command_latency: LatencySummary,
    #[serde(default)]
    pub state_to_command: LatencySummary,
}

/// A line of the controller's flight log.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "record", rename_all = "snake_case")]
pub enum ControllerRecord {
    /// An actuation sent.
    Tick(ControllerTick),
    StateLatency {
        us: f64,
    },
    /// A command received: its latency and state publication -> reception.
    Command {
        latency_us: f64,
        state_to_command_us: f64,
    },
    Miss(MissRecord),
}

/// How the controller saw a state go unanswered.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissKind {
    /// No command by the deadline: held.
    Deadline,
    /// The next state came first, no command.
    NextState,
    /// A command for it after the deadline; the miss was counted.
    LateCommand,
}

/// A state the controller had no command for by its deadline, or a command that came after it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MissRecord {
    pub state_sequence: u64,
    pub kind: MissKind,
    /// When the controller saw it, after the deadline [us]: its own wake-up lateness for
    /// "deadline", the command's lateness for "late_command".
    pub after_deadline_us: f64,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct EstimatorTick {
    pub sequence: u64,
    pub sim_time_s: f64,
    /// True (plant) state at this sequence.
    pub position: Vec3,
    pub velocity: Vec3,
    /// Force applied from the previous state to this one [N] (source `none` for sequence 0).
    pub applied_force: Vec3,
    pub applied_source: AppliedSource,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct EstimatorReport {
    pub states_published: u64,
    pub maps_published: u64,
    pub map_version: u32,
    /// Ticks without an actuation answering the previous state (the plant braked).
    pub missing_actuations: u64,
    /// Wall-clock lateness of ticks against their schedule [us] (from the flight log).
    #[serde(default, skip_serializing)]
    pub tick_jitter_us: Vec<f64>,
    pub rejected: Rejections,
    /// Controller -> estimator, actuation samples [us] (from the flight log).
    #[serde(default, skip_serializing)]
    pub actuation_latency_us: Vec<f64>,
    #[serde(default, skip_serializing)]
    pub ticks: Vec<EstimatorTick>,
    pub objects_revealed: usize,
    pub obstacles_revealed: usize,
    pub load_fraction: f64,
    /// Times the actuations stopped for more than two ticks (the controller died or stalled).
    #[serde(default)]
    pub actuation_outages: u64,
    /// Restarts of the actuation publisher seen.
    #[serde(default)]
    pub publisher_restarts: u64,
    /// The per-sample records ([`EstimatorRecord`], JSON lines); none without `--report`.
    #[serde(default)]
    pub flight_log: Option<PathBuf>,
    #[serde(default)]
    pub tick_jitter: LatencySummary,
    #[serde(default)]
    pub actuation_latency: LatencySummary,
}

/// A line of the estimator's flight log.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "record", rename_all = "snake_case")]
pub enum EstimatorRecord {
    /// A state published.
    Tick(EstimatorTick),
    TickJitter {
        us: f64,
    },
    ActuationLatency {
        us: f64,
    },
}

/// Writes `value` as JSON (via a temporary file, so a reader never sees half a file).
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> std::io::Result<()> {
    let text = serde_json::to_vec(value).map_err(std::io::Error::other)?;
    crate::write_atomic(path, &text)
}

/// Why a report or its flight log could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{path}: {source}")]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {source}")]
    Parse {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
}

fn read_error(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    |source| ReportError::Read { path: path.to_path_buf(), source }
}

pub fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, ReportError> {
    let text = std::fs::read_to_string(path).map_err(read_error(path))?;
    serde_json::from_str(&text).map_err(|source| ReportError::Parse { path: path.to_path_buf(), source })
}

/// A report whose per-sample records live in a flight log.
pub trait WithFlightLog: for<'de> Deserialize<'de> {
    type Record: for<'de> Deserialize<'de>;
    fn flight_log(&self) -> Option<&Path>;
    /// Puts one record of the log back where the report's readers look for it.
    fn add(&mut self, record: Self::Record);
}

impl WithFlightLog for PlannerReport {
    type Record = PlannerRecord;
    fn flight_log(&self) -> Option<&Path> {
        self.flight_log.as_deref()
    }
    fn add(&mut self, record: PlannerRecord) {
        match record {
            PlannerRecord::Tick(t) => self.ticks.push(t),
            PlannerRecord::Solve(s) => self.solves.push(s),
            PlannerRecord::StateLatency { us } => self.state_latency_us.push(us),
            PlannerRecord::MapLatency { us } => self.map_latency_us.push(us),
        }
    }
}

impl WithFlightLog for ControllerReport {
    type Record = ControllerRecord;
    fn flight_log(&self) -> Option<&Path> {
        self.flight_log.as_deref()
    }
    fn add(&mut self, record: ControllerRecord) {
        match record {
            ControllerRecord::Tick(t) => self.ticks.push(t),
            ControllerRecord::StateLatency { us } => self.state_latency_us.push(us),
            ControllerRecord::Command { latency_us, state_to_command_us } => {
                self.command_latency_us.push(latency_us);
                self.state_to_command_us.push(state_to_command_us);
            }
            ControllerRecord::Miss(m) => self.misses.push(m),
        }
    }
}

impl WithFlightLog for EstimatorReport {
    type Record = EstimatorRecord;
    fn flight_log(&self) -> Option<&Path> {
        self.flight_log.as_deref()
    }
    fn add(&mut self, record: EstimatorRecord) {
        match record {
            EstimatorRecord::Tick(t) => self.ticks.push(t),
            EstimatorRecord::TickJitter { us } => self.tick_jitter_us.push(us),
            EstimatorRecord::ActuationLatency { us } => self.actuation_latency_us.push(us),
        }
    }
}

/// Reads a report and the records of its flight log (in the order they were written). The log is
/// looked for where the process wrote it, else next to the report (a moved run directory).
pub fn read_report<T: WithFlightLog>(path: &Path) -> Result<T, ReportError> {
    let mut report: T = read_json(path)?;
    let Some(log) = report.flight_log().map(Path::to_path_buf) else { return Ok(report) };
    let log = match (log.exists(), log.file_name(), path.parent()) {
        (false, Some(name), Some(dir)) => dir.join(name),
        _ => log,
    };
    add_log_records(&mut report, &log)?;
    Ok(report)
}

/// The report at `path`, or, when the process wrote none (it was killed), what its flight log
/// beside it holds (records up to its last second), with a note saying so.
pub fn read_report_or_log<T: WithFlightLog + Default>(path: &Path) -> (T, Option<String>) {
    match read_report(path) {
        Ok(r) => (r, None),
        Err(e) => {
            let mut report = T::default();
            let log = flight_log_path(path);
            let note = match add_log_records(&mut report, &log) {
                Ok(()) => format!("{e}; taken from its flight log {}", log.display()),
                Err(le) => format!("{e}; and no flight log ({le})"),
            };
            (report, Some(note))
        }
    }
}

/// The last state an estimator recorded in its flight log (to resume its plant after a restart).
pub fn last_estimator_tick(log: &Path) -> Option<EstimatorTick> {
    let text = std::fs::read_to_string(log).ok()?;
    text.lines().rev().find_map(|l| match serde_json::from_str::<EstimatorRecord>(l) {
        Ok(EstimatorRecord::Tick(t)) => Some(t),
        _ => None,
    })
}

fn add_log_records<T: WithFlightLog>(report: &mut T, log: &Path) -> Result<(), ReportError> {
    let file = std::fs::File::open(log).map_err(read_error(log))?;
    for (n, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.map_err(read_error(log))?;
        if line.is_empty() {
            continue;
        }
        // A killed writer can leave half a line (then ended by its restarted successor).
        let Ok(record) = serde_json::from_str(&line) else {
            eprintln!("[report] {}:{}: a cut record, skipped", log.display(), n + 1);
            continue;
        };
        report.add(record);
    }
    Ok(())
}

/// The flight log of the report at `report`: `X_report.json` -> `X_report.log.jsonl`.
pub fn flight_log_path(report: &Path) -> PathBuf {
    report.with_extension("log.jsonl")
}

#[cfg(test)]
mod tests;
