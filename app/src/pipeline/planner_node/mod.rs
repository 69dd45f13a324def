//! The planner process: a thin IPC loop ([`run`]) around [`PlannerNode`], which adds the
//! real-time side (deadlines, the solver thread's time limits, publication) to the mission core
//! ([`planner::mission::MissionCore`]) that decides everything else, as it does in `planner simulate`.
//! The clock is passed in, so the node is tested without sleeping or shared memory.
//!
//! Per state sample: the command answering it is published before `deadline = state time +
//! deadline_fraction * tick`. A solve gets the HiGHS time limit that is left before the deadline;
//! when it is not back by `deadline - margin`, the mission's fallback is published, flagged.

mod process;

pub use process::run;

use std::collections::VecDeque;
use std::time::Duration;

use crossbeam::channel::{unbounded, Sender, TryRecvError};
use iceoryx2::waitset::WaitSetRunResult;
use interfaces::validate::{validate_limits, validate_map, validate_state, RejectCounters, SequenceCheck};
use interfaces::{monotonic_ns, services, CommandSample, FallbackCause, MapSample, Phase, StateSample, VehicleLimitsSample};
use world::limits::LimitsInForce;

use super::checkpoint::{self, Checkpoint, CheckpointCuboid, CheckpointWriter, CHECKPOINT_FORMAT};
use crate::cli::NodeArgs;
use planner::mission::{Command, Job, MissionCore, Outcome, PlannerOptions, Worker, WorkerHooks};
use runtime::liveness::InputWatch;
use runtime::run_report::{
    add_rejections, close_flight_log, record, write_json, FlightLog, Histogram, P1Report, PlannerRecord, PlannerReport, PlannerTick,
    ResumeReport, SolveRecord,
};
use runtime::wake::wake_pair;
use runtime::Timing;
use world::model::dynamics::AgentState;
use world::model::geometry::Aabb;
use world::scenario::Scenario;

/// Settings of the planner node.
#[derive(Clone, Debug)]
pub struct NodeSettings {
    pub timing: Timing,
    /// A fallback is published this long before the deadline, so that it arrives in time [ns].
    pub publish_margin_ns: u64,
    /// Below this HiGHS time limit a solve is not started [s].
    pub min_time_limit_s: f64,
    /// Upper bound of the HiGHS time limit (the scenario's `search.time_limit_s`) [s].
    pub max_time_limit_s: f64,
    /// A P1 re-plan may take this long [s]; the vehicle flies on meanwhile.
    pub replan_time_limit_s: f64,
    /// Hold every state (no solve) until a valid vehicle limits sample has arrived.
    pub await_vehicle_limits: bool,
    /// Share of the vehicle's limits planned with ([`DEFAULT_VEHICLE_LIMIT_FRACTION`]).
    pub vehicle_limit_fraction: f64,
}

/// Share of the vehicle's limits the planner flies by default: PX4's position loop adds
/// `P x error` on top of the planned (feed-forward) velocity and acceleration and caps the sum at
/// the vehicle's limit, so a plan at 100 % leaves it no authority to correct a tracking error;
/// 15 % is left for it (a departure, docs/formulation.md, "Multicopter limits").
pub const DEFAULT_VEHICLE_LIMIT_FRACTION: f64 = 0.85;

impl NodeSettings {
    pub fn new(timing: Timing, scenario: &Scenario) -> Self {
        // 30 % of the budget, within [2 ms, 25 ms]: covers the wake-up of the controller and stalls
        // of the whole machine (docs/performance.md, "publish margin").
        let margin = (0.3 * timing.deadline_offset_ns() as f64).clamp(2e6, 25e6).min(0.5 * timing.deadline_offset_ns() as f64) as u64;
        let asm_limit = scenario.assessment.as_ref().map_or(1.0, |a| a.time_limit_s);
        Self {
            timing,
            publish_margin_ns: margin,
            min_time_limit_s: 1e-3,
            max_time_limit_s: scenario.search.time_limit_s,
            // Five ticks (at least 0.5 s): the vehicle flies on meanwhile, and the re-plan starts
            // from where it will be then, so a longer solve plans from further along the old plan.
            replan_time_limit_s: asm_limit.min((5.0 * timing.tick_ms * 1e-3).max(0.5)),
            await_vehicle_limits: false,
            vehicle_limit_fraction: DEFAULT_VEHICLE_LIMIT_FRACTION,
        }
    }

    /// States flown while a P1 re-plan solves: the plan takes over this many states ahead.
    pub(crate) fn replan_lookahead(&self) -> u64 {
        (self.replan_time_limit_s * 1e3 / self.timing.tick_ms).ceil() as u64 + 1
    }
}

#[derive(Clone, Copy, Debug)]
struct Pending {
    sequence: u64,
    state: AgentState,
    state_ns: u64,
    deadline_ns: u64,
    answered: bool,
    solve_sent: bool,
}

/// The planner's real-time side, free of IPC: feed it states, maps and solver outcomes with the
/// time they were seen; take the commands to publish from [`PlannerNode::poll`].
pub struct PlannerNode {
    settings: NodeSettings,
    scenario_name: String,
    mission: MissionCore,
    jobs: Sender<Job>,
    /// The search solve in flight: (sent at [ns], HiGHS time limit [s], state), for the hang check.
    step_in_flight: Option<(u64, f64, AgentState)>,
    pending: Option<Pending>,
    outbox: VecDeque<(CommandSample, PlannerTick)>,
    /// Running estimate of guidance + model build time, taken off the HiGHS time limit [ms].
    build_estimate_ms: f64,
    last_time_limit_ms: f64,
    /// (assessment done, cuboids visited, map version) of the last checkpoint taken.
    checkpointed: Option<(bool, usize, u32)>,
    pub report: PlannerReport,
    /// Where ticks and solves go (the report keeps only counters and summaries).
    pub log: Option<FlightLog>,
    /// The scenario's limits: a vehicle sample tightens these (not the limits of an earlier sample).
    scenario_limits: LimitsInForce,
    /// No valid vehicle limits sample yet while [`NodeSettings::await_vehicle_limits`]: every
    /// state is held and no job is started.
    awaiting_limits: bool,
    /// Vehicle limits samples refused by `validate_limits`.
    limits_rejects: RejectCounters,
    /// Vehicle limits samples that would have changed the limits after the mission started.
    limits_refused_after_start: u64,
    apply_vehicle_limits: bool,
}

/// A search solve is declared hung after `factor * time limit + grace`.
const SOLVER_HANG_FACTOR: f64 = 10.0;
const SOLVER_HANG_GRACE_S: f64 = 2.0;

impl PlannerNode {
    pub fn new(settings: NodeSettings, scenario: Scenario, options: PlannerOptions, jobs: Sender<Job>) -> Self {
        let apply_vehicle_limits = options.vehicle_limits;
        let mut mission = MissionCore::new(scenario.clone(), options);
        mission.set_replan_timing(settings.replan_lookahead(), settings.replan_time_limit_s);
        let scenario_limits = mission.limits().clone();
        let report = PlannerReport { limits_in_force: serde_json::to_value(&scenario_limits).ok(), ..Default::default() };
        Self {
            awaiting_limits: settings.await_vehicle_limits,
            scenario_limits,
            limits_rejects: RejectCounters::default(),
            limits_refused_after_start: 0,
            apply_vehicle_limits,
            settings,
            scenario_name: scenario.name.clone(),
            mission,
            jobs,
            step_in_flight: None,
            pending: None,
            outbox: VecDeque::with_capacity(4),
            build_estimate_ms: 10.0,
            last_time_limit_ms: 0.0,
            checkpointed: None,
            report,
            log: None,
        }
    }

    /// Whether the node still holds for the vehicle's limits (`--await-vehicle-limits`).
    pub fn awaiting_vehicle_limits(&self) -> bool {
        self.awaiting_limits
    }

    /// A vehicle limits sample (validated here, rejections counted under `vehicle_limits`). Before
    /// the mission has planned on a state, the limits in force become, per limit, the tighter of
    /// the scenario's and the vehicle's scaled by [`NodeSettings::vehicle_limit_fraction`], and the
    /// mission core is reconfigured with them ([`MissionCore::set_limits`], the path `simulate`'s
    /// scenario limits take). Afterwards a sample that would change them is refused and counted
    /// (`rejected["vehicle_limits"]["after_start"]`): see [`MissionCore::set_limits`] for why.
    pub fn on_vehicle_limits(&mut self, s: &VehicleLimitsSample, now_ns: u64) {
        if let Err(r) = validate_limits(s, now_ns) {
            self.limits_rejects.record("planner", "vehicle_limits", r);
            return;
        }
        if !self.apply_vehicle_limits {
            if self.awaiting_limits {
                eprintln!("[planner] vehicle limits received; the paper's mode flies the scenario's limits only");
            }
            self.awaiting_limits = false;
            return;
        }
        let limits = self.scenario_limits.tightened_by(s, self.settings.vehicle_limit_fraction);
        if limits == *self.mission.limits() {
            // The same sample again (history, a republishing driver): nothing changes.
            self.awaiting_limits = false;
            return;
        }
        match self.mission.set_limits(limits) {
            Ok(()) => {
                eprintln!("[planner] limits in force: {}", self.mission.limits().describe());
                self.report.limits_in_force = serde_json::to_value(self.mission.limits()).ok();
                self.awaiting_limits = false;
                self.dispatch(now_ns);
            }
            Err(e) => {
                self.limits_refused_after_start += 1;
                if self.limits_refused_after_start <= 10 {
                    eprintln!("[planner] vehicle limits sample refused: {e}");
                }
                self.report
                    .rejected
                    .entry("vehicle_limits".into())
                    .or_default()
                    .insert("after_start".into(), self.limits_refused_after_start);
            }
        }
    }

    pub fn mission(&self) -> &MissionCore {
        &self.mission
    }

    pub fn set_loop_mission(&mut self, on: bool) {
        self.mission.loop_mission = on;
    }

    pub fn phase(&self) -> Phase {
        self.mission.wire_phase()
    }

    pub fn is_done(&self) -> bool {
        self.mission.is_done()
    }

    pub fn assessment_done(&self) -> bool {
        self.mission.assessment_done()
    }

    /// Takes over the progress of a crashed earlier run (see [`MissionCore::resume`]).
    pub fn resume(&mut self, cp: &Checkpoint) {
        let cuboids = cp.cuboids.iter().map(|c| (Aabb::new(c.min, c.max), c.visited)).collect();
        self.mission.resume(cp.assessment_done, cp.search_steps, cuboids);
        self.checkpointed = Some((cp.assessment_done, cp.visited_count(), cp.map_version));
        self.report.resumed = Some(ResumeReport {
            assessment_done: cp.assessment_done,
            search_steps: cp.search_steps,
            cuboids_visited: cp.visited_count(),
            cuboids_total: cp.cuboids.len(),
            map_version: cp.map_version,
        });
    }

    pub fn state_publisher_restarted(&mut self) {
        self.mission.state_publisher_restarted();
    }

    /// The progress to persist, when it changed since the last call (a cuboid visited, P1 over,
    /// a new map); `None` otherwise.
    pub fn checkpoint(&mut self) -> Option<Checkpoint> {
        let visits = self.mission.visits();
        let key = (self.mission.assessment_done(), visits.count(), self.mission.model_version());
        if self.checkpointed == Some(key) || (self.mission.model_version() == 0 && !key.0) {
            return None;
        }
        self.checkpointed = Some(key);
        Some(Checkpoint {
            format: CHECKPOINT_FORMAT,
            scenario: self.scenario_name.clone(),
            assessment_done: key.0,
            map_version: key.2,
            search_steps: self.mission.search_steps(),
            cuboids: visits
                .cuboids()
                .iter()
                .zip(visits.flags())
                .map(|(c, v)| CheckpointCuboid { min: c.bounds.min, max: c.bounds.max, visited: *v })
                .collect(),
        })
    }

    /// A validated map sample.
    pub fn on_map(&mut self, map: &MapSample, now_ns: u64) {
        let refused_before = self.mission.record.maps_refused;
        if self.mission.on_map(map) {
            self.report.maps_received += 1;
            self.dispatch(now_ns);
        } else if self.mission.record.maps_refused > refused_before {
            let record = &self.mission.record;
            let why = record.map_refused_reason.clone().unwrap_or_default();
            // The mission's count, not a second one kept here.
            self.report.rejected.entry("map".into()).or_default().insert("too_many_search_cuboids".into(), record.maps_refused as u64);
            // The same map arrives again and again: say it once per new reason.
            if self.report.map_refused_reason.as_deref() != Some(&why) {
                eprintln!("[planner] {why}");
            }
            self.report.map_refused_reason = Some(why);
        }
    }

    /// A validated state sample.
    pub fn on_state(&mut self, s: &StateSample, now_ns: u64) {
        self.report.states_received += 1;
        // A state still unanswered when the next arrives is answered at once (it is late).
        if self.pending.is_some_and(|p| !p.answered) {
            self.answer_with_fallback(FallbackCause::SolverBusy);
        }
        let deadline_ns = s.monotonic_ns + self.settings.timing.deadline_offset_ns();
        if now_ns >= deadline_ns {
            self.report.stale_states += 1;
        }
        let state = AgentState { position: s.position, velocity: s.velocity };
        self.pending =
            Some(Pending { sequence: s.sequence, state, state_ns: s.monotonic_ns, deadline_ns, answered: false, solve_sent: false });
        if s.valid == 0 {
            let c = self.mission.hold(s.sequence, &state, FallbackCause::InvalidState);
            return self.answer(c);
        }
        if now_ns.saturating_sub(s.monotonic_ns) > self.settings.timing.tick_ns() {
            // Older than a tick: the vehicle is elsewhere by now; do not plan on it.
            self.report.stale_holds += 1;
            let c = self.mission.hold(s.sequence, &state, FallbackCause::StaleState);
            return self.answer(c);
        }
        if self.awaiting_limits {
            // As while P1 is prepared: hold, plan nothing (the mission has not started).
            let c = self.mission.hold(s.sequence, &state, FallbackCause::Preparing);
            return self.answer(c);
        }
        if let Some(c) = self.mission.on_measured_state(s.sequence, state, s.position_sigma_m) {
            self.answer(c);
        }
        self.dispatch(now_ns);
    }

    /// Benchmark hook (`--answer-immediately`): answers a valid state at once with a braking hold
    /// (status `hold`, cause `none`), no solve and no model, so `planner bench ipc` measures the
    /// pipeline's IPC without the solve.
    pub(crate) fn answer_immediately(&mut self, s: &StateSample) {
        self.report.states_received += 1;
        let state = AgentState { position: s.position, velocity: s.velocity };
        let deadline_ns = s.monotonic_ns + self.settings.timing.deadline_offset_ns();
        self.pending =
            Some(Pending { sequence: s.sequence, state, state_ns: s.monotonic_ns, deadline_ns, answered: false, solve_sent: false });
        let c = self.mission.hold(s.sequence, &state, FallbackCause::None);
        self.answer(c);
    }

    /// Starts the mission's next job if the solver is idle, with the HiGHS time limit left
    /// before the pending state's deadline.
    fn dispatch(&mut self, now_ns: u64) {
        if self.awaiting_limits {
            // No model is built and no solve started before the limits are known.
            return;
        }
        let limit = self.pending.filter(|p| !p.answered && !p.solve_sent).and_then(|p| {
            let publish_at = p.deadline_ns.saturating_sub(self.settings.publish_margin_ns);
            let left_s = publish_at.saturating_sub(now_ns) as f64 * 1e-9 - self.build_estimate_ms * 1e-3;
            let limit = left_s.min(self.settings.max_time_limit_s);
            (limit >= self.settings.min_time_limit_s).then_some(limit)
        });
        let Some(job) = self.mission.next_job(limit) else { return };
        if let Job::Step(step) = &job {
            self.report.solves_started += 1;
            self.last_time_limit_ms = step.time_limit_s * 1e3;
            self.step_in_flight = Some((now_ns, step.time_limit_s, step.state));
            if let Some(p) = self.pending.as_mut() {
                p.solve_sent = true;
            }
        }
        // A closed channel means the solver thread is gone: the run loop notices and stops.
        let _ = self.jobs.send(job);
    }

    pub fn on_outcome(&mut self, outcome: Outcome, now_ns: u64) {
        self.step_in_flight = None;
        let step = match &outcome {
            Outcome::Stepped { sequence, plan, .. } => {
                let guidance_build = plan.guidance_ms + plan.build_ms;
                // Slowly forgetting maximum: a spike is remembered for a few ticks.
                self.build_estimate_ms = guidance_build.max(0.9 * self.build_estimate_ms + 0.1 * guidance_build).max(2.0);
                self.report.last_plan = plan.states.iter().map(|s| s.position).collect();
                Some((*sequence, plan.tick_ms(), plan.binaries, plan.warm_start_accepted, plan.objective_error_bound, plan.source))
            }
            Outcome::Failed { .. } => {
                self.report.solves_failed += 1;
                None
            }
            Outcome::MapReady { version, .. } => {
                self.report.map_version = *version;
                None
            }
            _ => None,
        };
        let on_time =
            |p: &Option<Pending>, sequence: u64| p.is_some_and(|p| p.sequence == sequence && !p.answered && now_ns < p.deadline_ns);
        if let Some((sequence, _, _, _, _, _)) = step {
            if !on_time(&self.pending, sequence) {
                // Too late to publish (poll() publishes or published the fallback): the mission
                // keeps the plan for shifting but no longer answers that state with it.
                self.report.solves_late += 1;
                if self.pending.is_some_and(|p| p.sequence == sequence && !p.answered) {
                    self.answer_with_fallback(FallbackCause::SolveLate);
                }
            }
        }
        if let Some((sequence, tick_ms, binaries, warm, bound, source)) = step {
            let solve = PlannerRecord::Solve(SolveRecord {
                state_sequence: sequence,
                tick_ms,
                binaries,
                warm_start_accepted: warm,
                objective_error_bound: bound,
                source: source.into(),
                time_limit_ms: self.last_time_limit_ms,
                on_time: on_time(&self.pending, sequence),
            });
            record(&mut self.log, &solve);
        }
        let command = self.mission.on_outcome(outcome);
        self.report.unreachable = self.mission.unreachable().iter().map(|(n, why)| (*n, why.to_string())).collect();
        if let Some(c) = command {
            if on_time(&self.pending, c.sequence) {
                self.answer(c);
            }
        }
        self.dispatch(now_ns);
    }

    fn answer_with_fallback(&mut self, cause: FallbackCause) {
        let Some(p) = self.pending else { return };
        if p.answered {
            return;
        }
        let c = self.mission.fallback(p.sequence, &p.state, cause);
        self.answer(c);
    }

    /// Queues the command answering the pending state.
    fn answer(&mut self, c: Command) {
        let Some(p) = self.pending.as_mut() else { return };
        if p.answered || p.sequence != c.sequence {
            return;
        }
        p.answered = true;
        let p = *p;
        let t = &c.trajectory;
        let visits = self.mission.visits();
        let mut cmd = CommandSample {
            phase: c.phase as u32,
            status: c.status as u32,
            horizon: t.len as u32,
            state_sequence: p.sequence,
            state_monotonic_ns: p.state_ns,
            deadline_ns: p.deadline_ns,
            force: if t.len > 0 { t.controls[0] } else { [0.0; 3] },
            start_position: t.start.position,
            start_velocity: t.start.velocity,
            cuboids_visited: visits.count() as u32,
            cuboids_total: visits.len() as u32,
            fallback_cause: c.cause as u32,
            map_version: self.mission.model_version(),
            ..Default::default()
        };
        for k in 0..t.len {
            cmd.planned_positions[k] = t.states[k].position;
            cmd.planned_velocities[k] = t.states[k].velocity;
        }
        let mut tick = PlannerTick {
            state_sequence: p.sequence,
            phase: c.phase,
            status: c.status,
            cause: c.cause,
            cuboids_visited: cmd.cuboids_visited,
            cuboids_total: cmd.cuboids_total,
            map_version: cmd.map_version,
            planned_next: (t.len > 0).then(|| t.states[0].position),
            ..Default::default()
        };
        if let Some(info) = c.solve {
            cmd.solve_us = (info.tick_ms * 1e3) as u64;
            cmd.nodes = info.nodes.max(0) as u64;
            cmd.binaries = info.binaries as u32;
            cmd.warm_start_accepted = info.warm_start_accepted as u32;
            tick.tick_ms = info.tick_ms;
            tick.binaries = cmd.binaries;
            tick.nodes = cmd.nodes;
            tick.warm_start_accepted = info.warm_start_accepted;
            tick.objective_error_bound = info.objective_error_bound;
        }
        self.outbox.push_back((cmd, tick));
    }

    /// The next command to publish now, if any: queued answers first, then the fallback for a
    /// pending state whose `deadline - margin` has come.
    pub fn poll(&mut self, now_ns: u64) -> Option<(CommandSample, PlannerTick)> {
        if let Some(x) = self.outbox.pop_front() {
            return Some(x);
        }
        let p = self.pending?;
        if p.answered || now_ns + self.settings.publish_margin_ns < p.deadline_ns {
            return None;
        }
        let cause = if p.solve_sent { FallbackCause::SolveLate } else { FallbackCause::SolverBusy };
        let cause = if self.mission.assessment_done() { cause } else { FallbackCause::Preparing };
        self.answer_with_fallback(cause);
        self.outbox.pop_front()
    }

    /// A search solve that has not come back long after its time limit: HiGHS honours the limit
    /// to within milliseconds, so this is a hang, and every later state would get a fallback with
    /// no solver behind it. Returns what to report (the run stops, so a supervisor can restart
    /// the planner from its checkpoint), naming the state the solve was started from.
    pub(crate) fn solver_hang(&self, now_ns: u64) -> Option<String> {
        let (sent_ns, limit_s, state) = self.step_in_flight?;
        let waited_s = now_ns.saturating_sub(sent_ns) as f64 * 1e-9;
        (waited_s > SOLVER_HANG_FACTOR * limit_s + SOLVER_HANG_GRACE_S).then(|| {
            format!(
                "the solver has not returned from a search solve for {waited_s:.1} s (HiGHS time limit {:.0} ms); it was started from p = {:?}, v = {:?}",
                limit_s * 1e3,
                state.position,
                state.velocity
            )
        })
    }

    /// How long the IPC thread may sleep before it must call [`PlannerNode::poll`] again.
    pub(crate) fn next_wake(&self, now_ns: u64) -> Duration {
        if !self.outbox.is_empty() {
            return Duration::ZERO;
        }
        match self.pending {
            Some(p) if !p.answered => {
                Duration::from_nanos(p.deadline_ns.saturating_sub(self.settings.publish_margin_ns).saturating_sub(now_ns))
            }
            _ => Duration::from_secs(1),
        }
    }

    /// Records a publication (the command carries its publication time).
    pub fn published(&mut self, cmd: &CommandSample, mut tick: PlannerTick) {
        self.report.commands_published += 1;
        tick.slack_us = (cmd.deadline_ns as f64 - cmd.monotonic_ns as f64) * 1e-3;
        if cmd.monotonic_ns > cmd.deadline_ns {
            self.report.late_publications += 1;
        }
        record(&mut self.log, &PlannerRecord::Tick(tick));
    }

    /// Final bookkeeping for the report.
    pub fn finish(&mut self) {
        let visits = self.mission.visits();
        self.report.cuboids = visits.cuboids().iter().zip(visits.flags()).map(|(c, v)| (c.bounds.min, c.bounds.max, *v)).collect();
        self.report.unreachable = self.mission.unreachable().iter().map(|(n, why)| (*n, why.to_string())).collect();
        if let Some(summary) = planner::mission::summary::p1_summary(&self.mission) {
            self.report.p1 = Some(P1Report { summary, first_sequence: 0 });
        }
        let r = &self.mission.record;
        self.report.unsafe_brakes = r.unsafe_brakes;
        self.report.reference_starts = r.reference_starts;
        self.report.reference_resyncs = r.reference_resyncs;
        self.report.limits_in_force = serde_json::to_value(self.mission.limits()).ok();
        for (reason, n) in self.limits_rejects.nonzero() {
            // Set, not added: finish may run more than once.
            self.report.rejected.entry("vehicle_limits".into()).or_default().insert(reason.as_str().into(), n);
        }
        self.report.no_solution_reason = r.p2_no_solution_reason.clone();
        if self.report.end.is_empty() {
            self.report.end = self.mission.end().map_or("interrupted", |e| e.as_str()).into();
        }
    }
}

#[cfg(test)]
mod tests;
