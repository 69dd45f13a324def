//! The assessment phase of the mission core: flying the P1 plan open loop, passing its
//! waypoints, re-planning it when the map gains a box, and the P1 jobs.

use interfaces::{FallbackCause, Phase, PlannerStatus};

use super::super::fallback::Trajectory;
use super::super::jobs::{AssessJob, Job};
use super::{Command, Flight, MissionCore, MissionPhase, SolveInfo, MAX_P1_REPLANS, WAYPOINT_REACHED_M};
use crate::assessment::AssessmentPlan;
use crate::milp::SolveStatus;
use crate::safety::{commits_within, is_safe, stopping_path};
use world::model::dynamics::AgentState;
use world::model::geometry::Vec3;

impl MissionCore {
    /// Marks the waypoints the flight has passed; ends the assessment after the last.
    /// Marks the waypoints the vehicle has passed (its measured position came within
    /// [`WAYPOINT_REACHED_M`] of the plan's own visit distance: a plan flown late or braked on
    /// does not pass them by the clock); ends the assessment after the last. A plan run out with
    /// waypoints left asks for a re-plan (at most [`MAX_P1_REPLANS`] in all).
    pub(super) fn advance_flight(&mut self, sequence: u64, position: &Vec3) {
        let a = &mut self.assessment;
        if a.next.as_ref().is_some_and(|n| sequence >= n.first_sequence) {
            a.flight = a.next.take();
        }
        let Some(f) = &a.flight else { return };
        for (k, &j) in f.waypoints.iter().enumerate() {
            // A plan that cannot get near a waypoint does not make it passed from afar.
            let planned = f.plan.visit_l1.get(k).copied().unwrap_or(0.0).min(20.0);
            let l1: f64 = (0..3).map(|i| (position[i] - a.waypoints[j][i]).abs()).sum();
            if l1 <= planned + WAYPOINT_REACHED_M {
                a.done[j] = true;
            }
        }
        let exhausted = sequence >= f.first_sequence + f.steps as u64;
        if a.done.iter().all(|d| *d) {
            eprintln!("[mission] assessment done: every waypoint passed");
            self.end_assessment();
        } else if exhausted && a.next.is_none() && !self.job_out {
            if self.record.p1_replans >= MAX_P1_REPLANS {
                eprintln!("[mission] assessment ended with waypoints left after {MAX_P1_REPLANS} re-plans");
                self.record.p1_rejected.get_or_insert_with(|| format!("waypoints left after {MAX_P1_REPLANS} P1 re-plans"));
                self.end_assessment();
            } else {
                self.assessment.wanted = true;
            }
        }
    }

    pub(super) fn end_assessment(&mut self) {
        self.phase = MissionPhase::Searching;
        self.assessment.flight = None;
        self.assessment.next = None;
        self.assessment.wanted = false;
    }

    /// The flight's plan from `sequence` on, rolled out from the measured `state`: fly its step if
    /// that commits only to safe, seen space, else brake. A plan whose rest is no longer clear on
    /// the newest map asks for a re-plan.
    pub(super) fn assessment_command(&mut self, sequence: u64, state: &AgentState) -> Command {
        let Some((trajectory, rest_safe, info)) = self.flight_step(sequence, state) else {
            // Between plans (the first re-plan of a restarted run): hold.
            return self.hold(sequence, state, FallbackCause::Preparing);
        };
        if !rest_safe && !self.job_out && self.assessment.next.is_none() {
            self.assessment.wanted = true;
        }
        if self.commits_safely(state, &trajectory.states[0]) {
            let status = if self.assessment.flight.as_ref().is_some_and(|f| f.plan.status == SolveStatus::Optimal) {
                PlannerStatus::Optimal
            } else {
                PlannerStatus::TimeLimited
            };
            Command { sequence, phase: Phase::Assessment, status, cause: FallbackCause::None, trajectory, solve: info }
        } else {
            self.record.unsafe_brakes += 1;
            let t = self.fallback.braking(state);
            Command {
                sequence,
                phase: Phase::Assessment,
                status: PlannerStatus::FallbackBraking,
                cause: FallbackCause::PlanUnsafe,
                trajectory: t,
                solve: None,
            }
        }
    }

    /// The flight's controls from `sequence` rolled out from `state`, whether the rest of the plan
    /// (to its last visit) is clear of the newest map, and the P1 solve on its first step.
    pub(super) fn flight_step(&self, sequence: u64, state: &AgentState) -> Option<(Trajectory, bool, Option<SolveInfo>)> {
        let f = self.assessment.flight.as_ref()?;
        let i = sequence.saturating_sub(f.first_sequence) as usize;
        let rest = &f.plan.controls[i.min(f.plan.controls.len())..f.steps.max(i).min(f.plan.controls.len())];
        if rest.is_empty() {
            return None;
        }
        let mut s = *state;
        let states: Vec<AgentState> = rest
            .iter()
            .map(|u| {
                s = self.agent.step(&s, &self.agent.clip_control(&s, u));
                s
            })
            .collect();
        let rest_safe = is_safe(&state.position, &states, &self.fallback.keep_out, &self.scenario.bounds, true);
        let mut t = Trajectory { start: *state, len: rest.len().min(self.fallback.horizon).max(1), ..Default::default() };
        let mut s = *state;
        for k in 0..t.len {
            let want = rest.get(k).copied().unwrap_or_else(|| self.agent.braking_control(&s));
            let u = self.agent.clip_control(&s, &want);
            s = self.agent.step(&s, &u);
            t.controls[k] = u;
            t.states[k] = s;
        }
        let info = (i == 0).then(|| SolveInfo {
            tick_ms: f.plan.solve_ms + f.plan.build_ms,
            binaries: f.plan.binaries,
            nodes: f.plan.nodes,
            ..Default::default()
        });
        Some((t, rest_safe, info))
    }

    /// The step into `first` is clear of the newest map with its braking path, and with a sensing
    /// range that path stays in the space the map has seen.
    pub(super) fn commits_safely(&self, state: &AgentState, first: &AgentState) -> bool {
        let keep_out = &self.fallback.keep_out;
        match self.options.sensing_range {
            Some(range) => {
                // The boxes were grown by the safety margin and the estimate's margin.
                let margin = self.scenario.agent.safety_margin + self.margins.keep_out_extra_m;
                commits_within(&self.agent, state, first, range, margin, keep_out, &self.scenario.bounds)
            }
            None => is_safe(&state.position, &stopping_path(&self.agent, first, 20), keep_out, &self.scenario.bounds, true),
        }
    }

    pub(super) fn assess_job(&mut self) -> Option<Job> {
        if !self.assessment.wanted || !matches!(self.phase, MissionPhase::Assessing | MissionPhase::FlyingAssessment) {
            return None;
        }
        let (sequence, state) = self.latest_state?;
        self.assessment.wanted = false;
        let remaining: Vec<usize> = (0..self.assessment.waypoints.len()).filter(|j| !self.assessment.done[*j]).collect();
        if remaining.is_empty() {
            self.end_assessment();
            return None;
        }
        let asm_limit = self.scenario.assessment.as_ref().map_or(1.0, |a| a.time_limit_s);
        let (start_sequence, start, warm_start, time_limit_s) = if self.phase == MissionPhase::Assessing {
            // The first plan: from the state it answers (the vehicle holds until it comes).
            (sequence, state, None, asm_limit)
        } else {
            self.record.p1_replans += 1;
            let k = self.assessment.lookahead;
            let (start, warm) = self.predict_flight(sequence, &state, k);
            (sequence + k, start, Some(warm), self.assessment.replan_time_limit_s)
        };
        self.record.p1_solves += 1;
        eprintln!(
            "[mission] P1 {}: {} waypoints from {:?}, map v{}",
            if warm_start.is_some() { "re-plan" } else { "plan" },
            remaining.len(),
            start.position.map(|v| (v * 10.0).round() / 10.0),
            self.map_version()
        );
        let waypoints = remaining.iter().map(|j| self.assessment.waypoints[*j]).collect();
        self.pending_waypoints = remaining;
        self.assessment.job_map_version = self.map_version();
        Some(Job::Assess(AssessJob {
            start_sequence,
            state: start,
            waypoints,
            keep_out: self.fallback.keep_out.clone(),
            warm_start,
            time_limit_s,
        }))
    }

    /// Where the vehicle will be `k` states after `sequence` (it flies the plan's steps while
    /// they commit safely, else brakes, as [`Self::assessment_command`] does), and the rest of
    /// the plan from there (the re-plan's warm start).
    pub(super) fn predict_flight(&self, sequence: u64, state: &AgentState, k: u64) -> (AgentState, Vec<Vec3>) {
        let mut s = *state;
        let mut seq = sequence;
        for _ in 0..k {
            let u = match self.flight_step(seq, &s) {
                Some((t, _, _)) if self.commits_safely(&s, &t.states[0]) => t.controls[0],
                _ => self.agent.braking_control(&s),
            };
            s = self.agent.step(&s, &u);
            seq += 1;
        }
        let rest = self
            .assessment
            .flight
            .as_ref()
            .map(|f| {
                let i = seq.saturating_sub(f.first_sequence) as usize;
                f.plan.controls.get(i..).map(|c| c.to_vec()).unwrap_or_default()
            })
            .unwrap_or_default();
        (s, rest)
    }

    pub(super) fn on_assessed(&mut self, start_sequence: u64, plan: Box<AssessmentPlan>) -> Option<Command> {
        if self.record.p1_first.is_none() {
            self.record.p1_first = Some((*plan).clone());
        }
        let waypoints = std::mem::take(&mut self.pending_waypoints);
        let steps = plan.visit_times.iter().copied().max().unwrap_or(0).min(plan.controls.len());
        // The first plan answers the waiting state, or starts at the next one.
        let first_sequence = if self.phase == MissionPhase::Assessing {
            match (self.awaiting, self.latest_state) {
                (Some((s, _)), _) => s,
                (None, Some((s, _))) => s + 1,
                (None, None) => start_sequence,
            }
        } else {
            start_sequence
        };
        let stale_map = self.assessment.job_map_version != self.map_version();
        if stale_map && plan.is_usable() && !self.plan_clear(&plan, steps) {
            // The map grew while it was solved, and the plan crosses what it added: plan again.
            eprintln!("[mission] the P1 re-plan crosses a box revealed while it was solved: re-planning");
            self.assessment.wanted = true;
            self.pending_waypoints = waypoints;
            return self.answer_awaiting();
        }
        let verdict = if !plan.is_usable() {
            Err(plan.failure.clone().unwrap_or_else(|| format!("P1 {}: no plan", plan.status.as_str())))
        } else if steps == 0 {
            Err("P1 plan visits no waypoint".to_string())
        } else if !self.plan_clear(&plan, steps) {
            Err(format!("the P1 plan ({:?} formulation) crosses a keep-out box of the map", self.options.formulation))
        } else {
            Ok(())
        };
        if let Err(why) = verdict {
            if self.phase == MissionPhase::FlyingAssessment && self.record.p1_replans < MAX_P1_REPLANS {
                // A failed re-plan (its short time limit, most often): fly on while the current
                // plan is safe (each step is checked) and plan again.
                eprintln!("[mission] {why}: not flown; re-planning");
                self.record.p1_rejected = Some(why);
                self.assessment.wanted = true;
                return self.answer_awaiting();
            }
            eprintln!("[mission] {why}: not flown; searching on the map as it is");
            self.record.p1_rejected = Some(why);
            self.end_assessment();
            return self.answer_awaiting();
        }
        eprintln!("[mission] P1 {} in {:.0} ms: {} steps to the last waypoint", plan.status.as_str(), plan.solve_ms, steps);
        let flight = Flight { plan, first_sequence, steps, waypoints };
        if self.phase == MissionPhase::Assessing {
            self.assessment.flight = Some(flight);
            self.phase = MissionPhase::FlyingAssessment;
        } else {
            self.assessment.next = Some(flight);
        }
        self.answer_awaiting()
    }

    /// The P1 plan's path to its last visit is clear of the newest map (the paper's P1 knows no
    /// obstacles; the obstacle-aware one may have been solved on an older map).
    pub(super) fn plan_clear(&self, plan: &AssessmentPlan, steps: usize) -> bool {
        is_safe(&plan.start, &plan.states[..steps], &self.fallback.keep_out, &self.scenario.bounds, true)
    }
}
