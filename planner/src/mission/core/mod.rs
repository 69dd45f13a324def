//! [`MissionCore`]: the mission's decisions, free of IO and of the clock.
//!
//! Feed it maps ([`MissionCore::on_map`]) and states ([`MissionCore::on_state`]); it answers a
//! state at once, or asks for a solve: take the [`Job`]s from [`MissionCore::next_job`], run them
//! (in-process, or on a solver thread), and hand back their [`Outcome`]s
//! ([`MissionCore::on_outcome`]), which may answer the waiting state. A caller with a deadline
//! answers a state whose solve did not come back in time with [`MissionCore::fallback`].
//!
//! Phases: hold (P1 solving) -> assessment (flying P1, re-planned whenever the map gains a box) ->
//! search (P2 each state) -> done. Every command handed out has passed [`super::safety`] on the
//! newest map, and, with a sensing range, commits the vehicle only to space the map has seen.

use interfaces::{FallbackCause, MapSample, Phase, PlannerStatus, MAX_HORIZON};

use super::credit::{CameraCredit, Credit};
use super::estimate::{EstimateMargins, PositionFilter, SIGMA_STEP_M};
use super::fallback::{Fallback, HeldPlan, Trajectory};
use super::jobs::{Job, Outcome, StepJob};
use super::options::{PlannerOptions, ReplanFrom};
use super::visits::Visits;
use crate::assessment::AssessmentPlan;
use crate::safety::is_safe;
use crate::search::{Plan, PlanSource, Unreachable};
use world::limits::LimitsInForce;
use world::model::dynamics::{AgentModel, AgentState};
use world::model::geometry::{Aabb, Vec3};
use world::scenario::{check_search_cuboids, Scenario};

mod assessment_flight;
mod estimate_input;
mod search_flight;

/// A waypoint counts as passed within this L1 distance [m] beyond the plan's own visit distance.
pub(crate) const WAYPOINT_REACHED_M: f64 = 5.0;
/// P1 re-plans of one mission at most; the assessment then ends and the search flies the map as it is.
pub(crate) const MAX_P1_REPLANS: usize = 20;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MissionPhase {
    /// Nothing decided yet (no state seen).
    Start,
    /// P1 is being solved; the vehicle holds.
    Assessing,
    /// Flying the P1 plan.
    FlyingAssessment,
    Searching,
    Done,
}

/// Why the mission ended.
#[derive(Clone, Debug, PartialEq)]
pub enum MissionEnd {
    /// Every cuboid of the map visited.
    Complete,
    /// `max_steps` search steps taken.
    MaxSteps,
    /// Every cuboid left is unreachable (the reasons are in [`MissionCore::unreachable`]).
    Unreachable,
}

impl MissionEnd {
    pub fn as_str(&self) -> &'static str {
        match self {
            MissionEnd::Complete => "complete",
            MissionEnd::MaxSteps => "max_steps",
            MissionEnd::Unreachable => "unreachable",
        }
    }
}

/// What the solve behind a command cost.
#[derive(Clone, Copy, Debug, Default)]
pub struct SolveInfo {
    /// Guidance + build + solve [ms].
    pub tick_ms: f64,
    pub binaries: usize,
    pub nodes: i64,
    pub warm_start_accepted: bool,
    pub objective_error_bound: f64,
}

/// The mission's answer to one state.
#[derive(Clone, Debug)]
pub struct Command {
    pub sequence: u64,
    pub phase: Phase,
    pub status: PlannerStatus,
    pub cause: FallbackCause,
    /// Controls from the state on, and the states they lead to (rolled out from `trajectory.start`:
    /// the estimated state, or the reference when re-planning from it).
    pub trajectory: Trajectory,
    /// The solve behind it (a P2 tick, or the first step of a P1 plan).
    pub solve: Option<SolveInfo>,
}

/// Counts for the reports.
#[derive(Clone, Debug, Default)]
pub struct MissionRecord {
    /// P1 solves (the first and the re-plans).
    pub p1_solves: usize,
    /// P1 re-plans started because the map gained a box.
    pub p1_replans: usize,
    /// The first P1 plan (the one the report shows).
    pub p1_first: Option<AssessmentPlan>,
    /// The P1 plan that was not flown, with why (the latest).
    pub p1_rejected: Option<String>,
    /// Commands that braked because the plan in hand was not safe on the newest map or left the
    /// sensed space (cause `plan_unsafe`).
    pub unsafe_brakes: usize,
    /// P2 solves whose plan was not usable, with the latest reason.
    pub p2_no_solution: usize,
    pub p2_no_solution_reason: Option<String>,
    /// Maps refused because their objects need more search cuboids than can be searched, with
    /// the latest reason (the map before them stays in force).
    pub maps_refused: usize,
    pub map_refused_reason: Option<String>,
    /// With re-planning from the reference: P2 solves started from the previous plan's state, and
    /// states too far from it that started one from the measured state again.
    pub reference_starts: usize,
    pub reference_resyncs: usize,
}

struct Flight {
    plan: Box<AssessmentPlan>,
    /// State sequence of the plan's first control.
    first_sequence: u64,
    /// Steps to the last waypoint visit.
    steps: usize,
    /// Waypoint indices of the plan's `visit_times`.
    waypoints: Vec<usize>,
}

struct Assessment {
    waypoints: Vec<Vec3>,
    done: Vec<bool>,
    flight: Option<Flight>,
    /// A re-plan that takes over at its first sequence.
    next: Option<Flight>,
    /// A (re-)plan is wanted: none yet, or the map gained a box since the flight's plan.
    wanted: bool,
    /// Re-plans: the job starts this many states ahead, from the state predicted there.
    lookahead: u64,
    replan_time_limit_s: f64,
    /// Map version the P1 job out was made on.
    job_map_version: u32,
}

pub struct MissionCore {
    scenario: Scenario,
    options: PlannerOptions,
    agent: AgentModel,
    phase: MissionPhase,
    latest_map: Option<Box<MapSample>>,
    /// Box counts (objects, obstacles) of the latest map.
    map_boxes: (u32, u32),
    map_dirty: bool,
    /// Map version the search model was built on (0: none yet).
    model_version: u32,
    visits: Visits,
    /// The camera's record along the measured path ([`Credit::Footprint`]; built with the first map).
    camera: Option<CameraCredit>,
    /// Flags to take over once the model is built (a checkpoint's).
    restore: Vec<(Aabb, bool)>,
    fallback: Fallback,
    held: Option<HeldPlan>,
    assessment: Assessment,
    latest_state: Option<(u64, AgentState)>,
    /// The state waiting for a solve (P1 or P2) to answer it.
    awaiting: Option<(u64, AgentState)>,
    job_out: bool,
    /// Waypoint indices of the P1 job out.
    pending_waypoints: Vec<usize>,
    search_steps: usize,
    max_steps: usize,
    unreachable: Vec<(usize, Unreachable)>,
    end: Option<MissionEnd>,
    /// Soak hook (`--loop-mission`): once every cuboid is visited, search the map again.
    pub loop_mission: bool,
    pub record: MissionRecord,
    /// The measured position low-passed with the dynamics, and its sigma now [m].
    filter: PositionFilter,
    estimate_sigma_m: f64,
    /// Margins of the wire's sigma; the model and the keep-out boxes are built with them.
    margins: EstimateMargins,
    /// The motion limits flown, with their sources (the scenario's until [`Self::set_limits`]).
    limits: LimitsInForce,
    /// The worker has not been told of [`Self::limits`] yet.
    limits_dirty: bool,
    /// The state the last solved plan predicted for the next sequence (re-planning from the
    /// reference; consumed by that sequence's state).
    reference_next: Option<(u64, AgentState)>,
}

/// Why [`MissionCore::set_limits`] refused new limits.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("the mission has already planned on a state with the limits in force ({0}); new limits apply only before it starts")]
pub struct LimitsAfterStart(pub String);

impl MissionCore {
    pub fn new(scenario: Scenario, options: PlannerOptions) -> Self {
        let agent = scenario.agent_model();
        let fallback = Fallback {
            agent,
            horizon: scenario.search.horizon.min(MAX_HORIZON),
            keep_out: Vec::new(),
            bounds: scenario.bounds,
            segment_avoidance: options.segment_avoidance,
        };
        let waypoints = if scenario.assessment.is_some() { scenario.assessment_waypoints() } else { Vec::new() };
        let replan_time_limit_s = scenario.assessment.as_ref().map_or(0.0, |a| a.time_limit_s);
        Self {
            max_steps: options.max_steps(&scenario),
            agent,
            phase: MissionPhase::Start,
            latest_map: None,
            map_boxes: (0, 0),
            map_dirty: false,
            model_version: 0,
            visits: Visits::default(),
            camera: None,
            restore: Vec::new(),
            fallback,
            held: None,
            assessment: Assessment {
                done: vec![false; waypoints.len()],
                waypoints,
                flight: None,
                next: None,
                wanted: false,
                lookahead: 1,
                replan_time_limit_s,
                job_map_version: 0,
            },
            latest_state: None,
            awaiting: None,
            job_out: false,
            pending_waypoints: Vec::new(),
            search_steps: 0,
            unreachable: Vec::new(),
            end: None,
            loop_mission: false,
            record: MissionRecord::default(),
            filter: PositionFilter::default(),
            estimate_sigma_m: 0.0,
            margins: EstimateMargins {
                keep_out_extra_m: options.replan_from.tracking_allowance_m(),
                target_shrink_m: options.replan_from.tracking_allowance_m(),
                ..EstimateMargins::default()
            },
            limits: LimitsInForce::of_scenario(&scenario.agent),
            limits_dirty: false,
            reference_next: None,
            scenario,
            options,
        }
    }

    /// The motion limits in force and where each came from.
    pub fn limits(&self) -> &LimitsInForce {
        &self.limits
    }

    /// Flies `limits` from now on (the planner node, once the vehicle's limits arrived): the
    /// scenario, the agent model (fallback, safety check, braking) and, through
    /// [`Job::SetLimits`] and a new map job, the worker's P1 and P2 take them, exactly as if the
    /// scenario had stated them. Refused once the mission has planned on a state: the plan in
    /// flight, the held plan and the model's pruning were made with the old limits, and swapping
    /// them mid-flight would cost ticks of fallbacks while the model is rebuilt
    /// (docs/formulation.md, "Multicopter limits").
    pub fn set_limits(&mut self, limits: LimitsInForce) -> Result<(), LimitsAfterStart> {
        if self.latest_state.is_some() {
            return Err(LimitsAfterStart(self.limits.describe()));
        }
        self.scenario = self.scenario.with_limits(&limits);
        self.agent = self.scenario.agent_model();
        self.fallback.agent = self.agent;
        self.limits = limits;
        self.limits_dirty = true;
        // A model built on the old limits (or on its way) is rebuilt on the new ones.
        self.map_dirty |= self.latest_map.is_some();
        Ok(())
    }

    /// P1 re-plans in real time: the solve gets `time_limit_s` and the plan takes over
    /// `lookahead` states after the one it was started at (the vehicle flies on meanwhile).
    pub fn set_replan_timing(&mut self, lookahead: u64, time_limit_s: f64) {
        self.assessment.lookahead = lookahead.max(1);
        self.assessment.replan_time_limit_s = time_limit_s;
    }

    pub fn options(&self) -> &PlannerOptions {
        &self.options
    }

    pub fn phase(&self) -> MissionPhase {
        self.phase
    }

    /// The wire phase of the commands now.
    pub fn wire_phase(&self) -> Phase {
        match self.phase {
            MissionPhase::Start | MissionPhase::Assessing => Phase::Hold,
            MissionPhase::FlyingAssessment => Phase::Assessment,
            MissionPhase::Searching => Phase::Search,
            MissionPhase::Done => Phase::Done,
        }
    }

    pub fn is_done(&self) -> bool {
        self.phase == MissionPhase::Done
    }

    /// The assessment is over (or there is none).
    pub fn assessment_done(&self) -> bool {
        matches!(self.phase, MissionPhase::Searching | MissionPhase::Done)
    }

    pub fn end(&self) -> Option<&MissionEnd> {
        self.end.as_ref()
    }

    pub fn visits(&self) -> &Visits {
        &self.visits
    }

    pub fn search_steps(&self) -> usize {
        self.search_steps
    }

    pub fn model_version(&self) -> u32 {
        self.model_version
    }

    pub fn map_version(&self) -> u32 {
        self.latest_map.as_ref().map_or(0, |m| m.version)
    }

    /// Cuboids (of the model's map) the search gave up on, with the reason.
    pub fn unreachable(&self) -> &[(usize, Unreachable)] {
        &self.unreachable
    }

    pub fn has_job_out(&self) -> bool {
        self.job_out
    }

    /// Takes over a crashed run's progress: P1 is skipped once it was done, the search steps
    /// keep counting, and `cuboids` keep their flags when the map's cuboids are built (matched
    /// box by box, so those of another map mark nothing).
    pub fn resume(&mut self, assessment_done: bool, search_steps: usize, cuboids: Vec<(Aabb, bool)>) {
        if assessment_done {
            self.phase = MissionPhase::Searching;
        }
        self.search_steps = search_steps;
        self.restore = cuboids;
    }

    /// The state publisher restarted (its sequences start again): plans keyed by the old
    /// sequences no longer apply.
    pub fn state_publisher_restarted(&mut self) {
        self.filter.reset();
        self.held = None;
        self.awaiting = None;
        if self.phase == MissionPhase::FlyingAssessment {
            self.assessment.flight = None;
            self.assessment.next = None;
            self.assessment.wanted = true;
        }
    }

    /// A validated map sample (older versions are ignored). A map that adds a box during the
    /// assessment asks for a P1 re-plan; any new map rebuilds the search model. A map whose
    /// objects need more than `MAX_SEARCH_CUBOIDS` search cuboids is refused (counted in
    /// [`MissionRecord::maps_refused`]) and the map before it stays in force: making that many
    /// would stall the planner, and a scenario file with them is refused alike.
    pub fn on_map(&mut self, map: &MapSample) -> bool {
        if map.version <= self.map_version() {
            return false;
        }
        let scn = world::map::scenario_on_map(&self.scenario, map);
        if let Err(e) = check_search_cuboids(&scn.objects, scn.camera.fov_deg) {
            self.record.maps_refused += 1;
            self.record.map_refused_reason = Some(format!("map version {} refused: object[{}].distance: {e}", map.version, e.object));
            return false;
        }
        let boxes = (map.object_count, map.obstacle_count);
        if boxes != self.map_boxes
            && matches!(self.phase, MissionPhase::FlyingAssessment | MissionPhase::Assessing)
            && self.map_version() > 0
        {
            self.assessment.wanted = true;
        }
        self.map_boxes = boxes;
        if self.options.credit == Credit::Footprint {
            match &mut self.camera {
                Some(c) => c.on_new_map(&scn),
                None => self.camera = Some(CameraCredit::new(&scn)),
            }
        }
        // The safety check and the fallback use the newest map at once, before any model is built.
        self.fallback.keep_out = super::grown_keep_out_with(&scn, self.margins.keep_out_extra_m);
        self.latest_map = Some(Box::new(*map));
        self.map_dirty = true;
        true
    }

    /// An exact state (`planner simulate`): [`Self::on_measured_state`] with sigma 0.
    pub fn on_state(&mut self, sequence: u64, state: AgentState) -> Option<Command> {
        self.on_measured_state(sequence, state, 0.0)
    }

    /// A validated state with its position error `position_sigma_m` (1-sigma per axis): the
    /// answer now, or `None` when a solve is to answer it (take the job from [`Self::next_job`]).
    /// Everything after this plans on the filtered estimate (`mission::estimate`).
    pub fn on_measured_state(&mut self, sequence: u64, measured: AgentState, position_sigma_m: f64) -> Option<Command> {
        let state = self.estimate(sequence, &measured, position_sigma_m);
        self.latest_state = Some((sequence, state));
        let planning = self.planning_state(sequence, &state);
        if let Some(c) = &mut self.camera {
            // The footprint credit keeps the same margin against the estimate's error as the
            // cuboid credit: k filtered sigmas (`mission::estimate`).
            c.observe(&state.position, self.options.estimate.credit_sigmas * self.estimate_sigma_m);
        }
        // An older state still waiting gets nothing more: the caller answered it by now.
        self.awaiting = None;
        if self.phase == MissionPhase::Start {
            if self.assessment.waypoints.is_empty() {
                self.phase = MissionPhase::Searching;
            } else {
                self.phase = MissionPhase::Assessing;
                self.assessment.wanted = true;
            }
        }
        if self.phase == MissionPhase::FlyingAssessment {
            self.advance_flight(sequence, &state.position);
        }
        match self.phase {
            MissionPhase::Start | MissionPhase::Assessing => {
                if self.job_out {
                    Some(self.hold(sequence, &state, FallbackCause::Preparing))
                } else {
                    // The first P1 answers this state (in-process at once; in the pipeline it
                    // comes later and the deadline's fallback holds).
                    self.awaiting = Some((sequence, state));
                    None
                }
            }
            MissionPhase::FlyingAssessment => Some(self.assessment_command(sequence, &state)),
            MissionPhase::Searching => self.search_state(sequence, state, planning),
            MissionPhase::Done => Some(self.hold(sequence, &state, FallbackCause::MissionDone)),
        }
    }

    /// While a model is prepared: the held plan shifted if safe, else a braking hold.
    fn preparing(&mut self, sequence: u64, state: &AgentState) -> Command {
        let mut c = self.fallback(sequence, state, FallbackCause::Preparing);
        if c.status == PlannerStatus::FallbackBraking {
            c.status = PlannerStatus::Hold;
        }
        c
    }

    /// Braking from `state`, status `hold` (not planning: preparing, mission over, a state that
    /// cannot be planned on).
    pub fn hold(&self, sequence: u64, state: &AgentState, cause: FallbackCause) -> Command {
        Command {
            sequence,
            phase: self.wire_phase(),
            status: PlannerStatus::Hold,
            cause,
            trajectory: self.fallback.braking(state),
            solve: None,
        }
    }

    /// The one fallback for `sequence` (its solve failed, was late, or was never started): the
    /// held plan shifted to it if safe and committing only to seen space, else braking. A state
    /// that was waiting is answered by this.
    pub fn fallback(&mut self, sequence: u64, state: &AgentState, cause: FallbackCause) -> Command {
        if self.awaiting.is_some_and(|(s, _)| s == sequence) {
            self.awaiting = None;
        }
        // The caller holds the measured state; the estimate of that sequence is planned on.
        let estimated = self.latest_state.filter(|(s, _)| *s == sequence).map(|(_, x)| x);
        let state = estimated.as_ref().unwrap_or(state);
        match self.phase {
            MissionPhase::Start | MissionPhase::Assessing => return self.hold(sequence, state, cause),
            MissionPhase::FlyingAssessment => return self.assessment_command(sequence, state),
            MissionPhase::Done => return self.hold(sequence, state, FallbackCause::MissionDone),
            MissionPhase::Searching => {}
        }
        let (t, mut status) = self.fallback.fallback(state, sequence, self.held.as_ref());
        let t = if status == PlannerStatus::FallbackShifted && !self.commits_safely(state, &t.states[0]) {
            status = PlannerStatus::FallbackBraking;
            self.fallback.braking(state)
        } else {
            t
        };
        Command { sequence, phase: self.wire_phase(), status, cause, trajectory: t, solve: None }
    }

    /// The next job to run, if the worker is idle: a P1 (re-)plan, a new map's model, else the
    /// P2 step of the waiting state (only with `step_time_limit_s`, the time it may take).
    pub fn next_job(&mut self, step_time_limit_s: Option<f64>) -> Option<Job> {
        if self.job_out {
            return None;
        }
        let job =
            self.limits_job().or_else(|| self.assess_job()).or_else(|| self.map_job()).or_else(|| self.step_job(step_time_limit_s))?;
        self.job_out = true;
        Some(job)
    }

    fn limits_job(&mut self) -> Option<Job> {
        if !self.limits_dirty {
            return None;
        }
        self.limits_dirty = false;
        Some(Job::SetLimits(Box::new(self.limits.clone())))
    }

    fn map_job(&mut self) -> Option<Job> {
        if !self.map_dirty {
            return None;
        }
        let map = self.latest_map.clone()?;
        self.map_dirty = false;
        Some(Job::SetMap(map, self.margins))
    }

    /// A job's outcome; the answer to the waiting state when it is the one it was for.
    pub fn on_outcome(&mut self, outcome: Outcome) -> Option<Command> {
        self.job_out = false;
        match outcome {
            Outcome::Assessed { start_sequence, plan } => self.on_assessed(start_sequence, plan),
            Outcome::MapReady { version, cuboids, preset_visited, unreachable, .. } => {
                self.visits.replace(cuboids, &preset_visited);
                if !self.restore.is_empty() {
                    self.visits.restore(&self.restore);
                }
                // The old list numbered the old map's cuboids.
                self.unreachable = unreachable;
                self.model_version = version;
                None
            }
            Outcome::Stepped { sequence, map_version, plan, unreachable, .. } => {
                if map_version == self.model_version {
                    if let Some(list) = unreachable {
                        self.unreachable = list;
                    }
                }
                self.on_stepped(sequence, &plan)
            }
            Outcome::Skipped { .. } | Outcome::LimitsSet => None,
            Outcome::Failed { sequence } => {
                self.record.p2_no_solution += 1;
                self.record.p2_no_solution_reason = Some("the solver failed without a plan".into());
                let (s, state) = self.awaiting.filter(|(s, _)| *s == sequence)?;
                Some(self.fallback(s, &state, FallbackCause::NoSolution))
            }
        }
    }

    /// The waiting state's answer after the phase changed under it.
    fn answer_awaiting(&mut self) -> Option<Command> {
        let (sequence, state) = self.awaiting.take()?;
        match self.phase {
            MissionPhase::FlyingAssessment => Some(self.assessment_command(sequence, &state)),
            MissionPhase::Searching => self.search_state(sequence, state, state),
            _ => Some(self.hold(sequence, &state, FallbackCause::Preparing)),
        }
    }
}
