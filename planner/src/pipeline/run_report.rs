//! What each process writes at exit (`--report FILE`, JSON) for the launcher to merge.

use std::collections::BTreeMap;
use std::path::Path;

use interfaces::validate::RejectCounters;
use serde::{Deserialize, Serialize};

use crate::model::geometry::Vec3;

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
    pub phase: String,
    pub status: String,
    pub cause: String,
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
}

/// One completed P2 solve (published or not).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct SolveRecord {
    pub state_sequence: u64,
    /// Guidance + build + solve wall time [ms].
    pub tick_ms: f64,
    pub binaries: usize,
    pub warm_start_accepted: bool,
    pub objective_error_bound: f64,
    /// "optimal", "time_limited", "fallback_shifted", "fallback_braking".
    pub source: String,
    /// HiGHS time limit it was given [ms].
    pub time_limit_ms: f64,
    /// Back before the deadline and published.
    pub on_time: bool,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct P1Report {
    pub status: String,
    pub visit_times: Vec<usize>,
    pub visit_l1_m: Vec<f64>,
    pub objective: f64,
    pub mip_gap: f64,
    pub solve_ms: f64,
    pub nodes: i64,
    pub binaries: usize,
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
    pub ticks: Vec<PlannerTick>,
    pub solves: Vec<SolveRecord>,
    /// Estimator -> planner, state samples: receive - publication [us].
    pub state_latency_us: Vec<f64>,
    /// Estimator -> planner, map samples [us].
    pub map_latency_us: Vec<f64>,
    pub p1: Option<P1Report>,
    /// Search cuboids of the planner's map ([min, max]) and whether each was visited.
    pub cuboids: Vec<([f64; 3], [f64; 3], bool)>,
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

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ControllerTick {
    pub state_sequence: u64,
    /// "command" or "hold".
    pub source: String,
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
    /// Estimator -> controller, state samples [us].
    pub state_latency_us: Vec<f64>,
    /// Planner -> controller, command samples [us].
    pub command_latency_us: Vec<f64>,
    /// State publication -> command received by the controller [us].
    pub state_to_command_us: Vec<f64>,
    pub ticks: Vec<ControllerTick>,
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
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct EstimatorTick {
    pub sequence: u64,
    pub sim_time_s: f64,
    /// True (plant) state at this sequence.
    pub position: Vec3,
    pub velocity: Vec3,
    /// Force applied from the previous state to this one [N] ("none" source for sequence 0).
    pub applied_force: Vec3,
    /// "command", "hold" (controller held) or "missing" (no actuation: the plant braked).
    pub applied_source: String,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct EstimatorReport {
    pub states_published: u64,
    pub maps_published: u64,
    pub map_version: u32,
    /// Ticks without an actuation answering the previous state (the plant braked).
    pub missing_actuations: u64,
    /// Wall-clock lateness of ticks against their schedule [us].
    pub tick_jitter_us: Vec<f64>,
    pub rejected: Rejections,
    /// Controller -> estimator, actuation samples [us].
    pub actuation_latency_us: Vec<f64>,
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
}

/// Writes `value` as JSON (via a temporary file, so a reader never sees half a file).
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> std::io::Result<()> {
    let text = serde_json::to_string(value).map_err(std::io::Error::other)?;
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text)?;
    std::fs::rename(&tmp, path)
}

pub fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}
