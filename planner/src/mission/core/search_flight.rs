//! The search phase of the mission core: V(n) from each state, the end of the search, the P2
//! step jobs and their plans (Sec. VI-B).

use super::*;

impl MissionCore {
    pub(super) fn search_state(&mut self, sequence: u64, state: AgentState) -> Option<Command> {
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
        self.awaiting = Some((sequence, state));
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
        let mut t = Trajectory { len: plan.controls.len().min(MAX_HORIZON), ..Default::default() };
        t.controls[..t.len].copy_from_slice(&plan.controls[..t.len]);
        t.states[..t.len].copy_from_slice(&plan.states[..t.len]);
        // The model may be a map older than the newest: check on the newest before flying.
        let safe =
            is_safe(&state.position, &t.states[..t.len], &self.fallback.keep_out, &self.scenario.bounds, self.options.segment_avoidance)
                && self.commits_safely(&state, &t.states[0]);
        if !safe {
            self.record.unsafe_brakes += 1;
            let mut c = self.fallback(s, &state, FallbackCause::PlanUnsafe);
            c.solve = Some(info);
            return Some(c);
        }
        let status = if plan.source == PlanSource::Optimal { PlannerStatus::Optimal } else { PlannerStatus::TimeLimited };
        Some(Command { sequence: s, phase: Phase::Search, status, cause: FallbackCause::None, trajectory: t, solve: Some(info) })
    }
}
