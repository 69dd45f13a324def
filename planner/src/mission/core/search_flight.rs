//! The search phase of the mission core: V(n) from each state, the end of the search, the P2
//! step jobs and their plans (Sec. VI-B).

use super::*;

impl MissionCore {
    /// The state a P2 solve for `sequence` starts from: the measured `state`, or with re-planning
    /// from the reference the state the previous solved plan put here, while the measured position
    /// is within the tolerance of it on every axis.
    pub(super) fn planning_state(&mut self, sequence: u64, state: &AgentState) -> AgentState {
        let next = self.reference_next.take();
        let ReplanFrom::Reference { tolerance_m } = self.options.replan_from else { return *state };
        match next {
            Some((s, r)) if s == sequence && self.phase == MissionPhase::Searching => {
                let off = (0..3).map(|k| (r.position[k] - state.position[k]).abs()).fold(0.0, f64::max);
                if off <= tolerance_m {
                    self.record.reference_starts += 1;
                    r
                } else {
                    self.record.reference_resyncs += 1;
                    *state
                }
            }
            _ => *state,
        }
    }

    /// `state` is the measured (filtered) state, which credits and ends the search; `planning` the
    /// state the solve starts from ([`Self::planning_state`]).
    pub(super) fn search_state(&mut self, sequence: u64, state: AgentState, planning: AgentState) -> Option<Command> {
        let model_ready = self.model_version > 0;
        // Only a model of the newest map can say the search is over (a newer map may add objects).
        let model_current = model_ready && !self.map_dirty && self.model_version == self.map_version();
        if model_ready {
            match &mut self.camera {
                Some(c) => self.visits.observe_camera(c),
                None => self.visits.observe(&state.position, self.options.estimate.credit_sigmas * self.estimate_sigma_m),
            };
        }
        let open = (0..self.visits.len()).any(|n| !self.visits.flags()[n] && !self.unreachable.iter().any(|(u, _)| *u == n));
        if model_current {
            if self.visits.all_visited() {
                if self.loop_mission {
                    return Some(self.restart_search(sequence, &state));
                }
                return Some(self.finish(MissionEnd::Complete, sequence, &state));
            }
            if !open {
                return Some(self.finish(MissionEnd::Unreachable, sequence, &state));
            }
        }
        if self.search_steps >= self.max_steps {
            return Some(self.finish(MissionEnd::MaxSteps, sequence, &state));
        }
        self.search_steps += 1;
        if !model_ready || !open {
            // No model yet, or nothing left to search on the old one while the newest is built.
            return Some(self.preparing(sequence, &state));
        }
        self.awaiting = Some((sequence, planning));
        None
    }

    pub(super) fn finish(&mut self, end: MissionEnd, sequence: u64, state: &AgentState) -> Command {
        eprintln!("[mission] search over: {}", end.as_str());
        self.end = Some(end);
        self.phase = MissionPhase::Done;
        self.hold(sequence, state, FallbackCause::MissionDone)
    }

    /// `--loop-mission`: forget the visits and build a fresh model on the latest map.
    pub(super) fn restart_search(&mut self, sequence: u64, state: &AgentState) -> Command {
        eprintln!("[mission] every cuboid visited: searching again (--loop-mission)");
        self.visits.clear();
        if let (Some(c), Some(map)) = (&mut self.camera, &self.latest_map) {
            *c = CameraCredit::new(&world::map::scenario_on_map(&self.scenario, map));
        }
        self.model_version = 0;
        self.unreachable.clear();
        self.map_dirty = self.latest_map.is_some();
        self.search_steps += 1;
        self.preparing(sequence, state)
    }

    pub(super) fn step_job(&mut self, time_limit_s: Option<f64>) -> Option<Job> {
        if self.phase != MissionPhase::Searching || self.model_version == 0 {
            return None;
        }
        let (sequence, state) = self.awaiting?;
        let time_limit_s = time_limit_s?;
        Some(Job::Step(StepJob { sequence, state, time_limit_s, visited: self.visits.flags().to_vec() }))
    }

    pub(super) fn on_stepped(&mut self, sequence: u64, plan: &Plan) -> Option<Command> {
        let awaiting = self.awaiting.filter(|(s, _)| *s == sequence);
        if plan.source == PlanSource::Done {
            // Every cuboid left is visited or unreachable.
            let (s, state) = awaiting?;
            self.awaiting = None;
            return Some(self.finish(MissionEnd::Unreachable, s, &state));
        }
        let info = SolveInfo {
            tick_ms: plan.tick_ms(),
            binaries: plan.binaries,
            nodes: plan.nodes,
            warm_start_accepted: plan.warm_start_accepted,
            objective_error_bound: plan.objective_error_bound,
        };
        if plan.source.has_plan() {
            let mut held =
                HeldPlan { first_sequence: sequence, len: plan.controls.len().min(MAX_HORIZON), controls: [[0.0; 3]; MAX_HORIZON] };
            held.controls[..held.len].copy_from_slice(&plan.controls[..held.len]);
            if self.held.is_none_or(|h| h.first_sequence <= sequence) {
                self.held = Some(held);
            }
        } else {
            self.record.p2_no_solution += 1;
            self.record.p2_no_solution_reason = plan.no_solution.clone();
        }
        let (s, state) = awaiting?;
        self.awaiting = None;
        if !plan.source.has_plan() {
            let mut c = self.fallback(s, &state, FallbackCause::NoSolution);
            c.solve = Some(info);
            return Some(c);
        }
        let mut t = Trajectory { start: state, len: plan.controls.len().min(MAX_HORIZON), ..Default::default() };
        t.controls[..t.len].copy_from_slice(&plan.controls[..t.len]);
        t.states[..t.len].copy_from_slice(&plan.states[..t.len]);
        // The model may be a map older than the newest: check on the newest before flying.
        // Planned from the reference, the first segment is flown from the measured position.
        let measured = self.latest_state.filter(|(q, _)| *q == s).map_or(state, |(_, x)| x);
        let clear = |from: &AgentState| {
            is_safe(&from.position, &t.states[..t.len], &self.fallback.keep_out, &self.scenario.bounds, self.options.segment_avoidance)
        };
        let safe = clear(&state) && (measured == state || clear(&measured)) && self.commits_safely(&state, &t.states[0]);
        if !safe {
            self.record.unsafe_brakes += 1;
            let mut c = self.fallback(s, &state, FallbackCause::PlanUnsafe);
            c.solve = Some(info);
            return Some(c);
        }
        let status = if plan.source == PlanSource::Optimal { PlannerStatus::Optimal } else { PlannerStatus::TimeLimited };
        if t.len > 0 {
            self.reference_next = Some((s + 1, t.states[0]));
        }
        Some(Command { sequence: s, phase: Phase::Search, status, cause: FallbackCause::None, trajectory: t, solve: Some(info) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::{Worker, WorkerHooks};
    use interfaces::{WireBox, WireObject};

    /// Runs the core's jobs in-process until it answers; returns the answer and the last step
    /// job's starting state.
    fn answer(core: &mut MissionCore, worker: &mut Worker, limit: Option<f64>) -> (Option<Command>, Option<AgentState>) {
        let (mut c, mut started) = (None, None);
        while let Some(job) = core.next_job(limit) {
            if let Job::Step(s) = &job {
                started = Some(s.state);
            }
            let Some(outcome) = worker.run(job) else { break };
            if let Some(a) = core.on_outcome(outcome) {
                c = Some(a);
            }
        }
        (c, started)
    }

    /// From the reference: a vehicle within the tolerance of where the last plan put it is planned
    /// from that state; one beyond it, from its measured state again.
    #[test]
    fn a_solve_starts_from_the_plans_own_state_while_the_vehicle_keeps_near_it() {
        let scn = Scenario::load(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/paper-fig5.toml"))).unwrap();
        let options =
            PlannerOptions { replan_from: ReplanFrom::Reference { tolerance_m: 2.0 }, tick_budget_ms: None, ..Default::default() };
        let mut core = MissionCore::new(scn.clone(), options.clone());
        let mut worker = Worker::new(scn.clone(), options.clone(), WorkerHooks::default());
        let mut map = MapSample { version: 1, object_count: 1, monotonic_ns: 1, ..Default::default() };
        let o = &scn.objects[0];
        map.objects[0] = WireObject {
            bounds: WireBox { min: o.bounds.min, max: o.bounds.max },
            search_distance: o.distance,
            face_mask: 0b1111,
            searched_mask: 0,
        };
        core.on_map(&map);
        let _ = answer(&mut core, &mut worker, None);
        let limit = Some(scn.search.time_limit_s);
        let x0 = AgentState { position: scn.agent.start, velocity: [0.0; 3] };
        let now = core.on_state(0, x0);
        let (solved, started) = answer(&mut core, &mut worker, limit);
        let c = now.or(solved).expect("an answer to state 0");
        assert_eq!(started, Some(x0), "the first solve starts from the measured state");
        let predicted = c.trajectory.states[0];
        // 1.5 m off on one axis: within 2 m, planned from the prediction.
        let mut near = predicted;
        near.position[1] += 1.5;
        let now = core.on_state(1, near);
        let (solved, started) = answer(&mut core, &mut worker, limit);
        let c = now.or(solved).expect("an answer to state 1");
        assert_eq!(started, Some(predicted));
        assert_eq!((core.record.reference_starts, core.record.reference_resyncs), (1, 0));
        // 2.5 m off: planned from the measured state.
        let mut far = c.trajectory.states[0];
        far.position[2] -= 2.5;
        let _ = core.on_state(2, far);
        let (_, started) = answer(&mut core, &mut worker, limit);
        assert_eq!(started, Some(far));
        assert_eq!((core.record.reference_starts, core.record.reference_resyncs), (1, 1));
        // The paper's start ignores the prediction.
        let mut core = MissionCore::new(scn.clone(), PlannerOptions { tick_budget_ms: None, ..Default::default() });
        let mut worker = Worker::new(scn.clone(), PlannerOptions::default(), WorkerHooks::default());
        core.on_map(&map);
        let _ = answer(&mut core, &mut worker, None);
        let _ = core.on_state(0, x0);
        let _ = answer(&mut core, &mut worker, limit);
        let _ = core.on_state(1, near);
        let (_, started) = answer(&mut core, &mut worker, limit);
        assert_eq!(started, Some(near));
    }
}
