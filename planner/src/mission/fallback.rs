//! The one fallback: what is flown when no fresh, safe plan is in hand (the solve failed, was late,
//! or its plan was not safe; docs/formulation.md, "Outcomes and fallback").
//!
//! From the latest plan held, which may be several ticks old: the plan's controls from this state's
//! step on, completed with braking, rolled out from the *measured* state with every control
//! clipped to the limits, and checked by [`crate::safety::is_safe`]. If that is not safe, brake.

use interfaces::{PlannerStatus, MAX_HORIZON};

use world::model::dynamics::{AgentModel, AgentState};
use world::model::geometry::{Aabb, Vec3};

/// A plan kept for shifting: its controls and the state sequence its first control was meant for.
#[derive(Clone, Copy, Debug)]
pub struct HeldPlan {
    pub first_sequence: u64,
    pub len: usize,
    pub controls: [Vec3; MAX_HORIZON],
}

/// Controls and predicted states over the horizon (fixed size: no allocation per tick).
#[derive(Clone, Copy, Debug)]
pub struct Trajectory {
    /// The state the rollout starts from (`states[0]` is one step after it).
    pub start: AgentState,
    pub len: usize,
    pub controls: [Vec3; MAX_HORIZON],
    pub states: [AgentState; MAX_HORIZON],
}

impl Default for Trajectory {
    fn default() -> Self {
        Self { start: AgentState::default(), len: 0, controls: [[0.0; 3]; MAX_HORIZON], states: [AgentState::default(); MAX_HORIZON] }
    }
}

pub struct Fallback {
    pub agent: AgentModel,
    pub horizon: usize,
    pub keep_out: Vec<Aabb>,
    pub bounds: Aabb,
    pub segment_avoidance: bool,
}

impl Fallback {
    /// Braking from `x`, held over the horizon.
    pub fn braking(&self, x: &AgentState) -> Trajectory {
        let mut t = Trajectory { start: *x, len: self.horizon.min(MAX_HORIZON), ..Default::default() };
        let mut s = *x;
        for k in 0..t.len {
            let u = self.agent.braking_control(&s);
            s = self.agent.step(&s, &u);
            t.controls[k] = u;
            t.states[k] = s;
        }
        t
    }

    /// The held plan shifted to `sequence`, or braking when it is exhausted or unsafe.
    pub fn fallback(&self, x: &AgentState, sequence: u64, held: Option<&HeldPlan>) -> (Trajectory, PlannerStatus) {
        if let Some(plan) = held {
            let shift = sequence.saturating_sub(plan.first_sequence) as usize;
            if sequence >= plan.first_sequence && shift < plan.len {
                let t = self.shifted(x, plan, shift);
                if self.is_safe(x, &t) {
                    return (t, PlannerStatus::FallbackShifted);
                }
            }
        }
        (self.braking(x), PlannerStatus::FallbackBraking)
    }

    fn shifted(&self, x: &AgentState, plan: &HeldPlan, shift: usize) -> Trajectory {
        let mut t = Trajectory { start: *x, len: self.horizon.min(MAX_HORIZON), ..Default::default() };
        let mut s = *x;
        for k in 0..t.len {
            // Past the end of the held plan: brake (the MPC's terminal control).
            let want = if shift + k < plan.len { plan.controls[shift + k] } else { self.agent.braking_control(&s) };
            let u = self.agent.clip_control(&s, &want);
            s = self.agent.step(&s, &u);
            t.controls[k] = u;
            t.states[k] = s;
        }
        t
    }

    /// [`crate::safety::is_safe`] on this fallback's boxes.
    pub(crate) fn is_safe(&self, x: &AgentState, t: &Trajectory) -> bool {
        crate::safety::is_safe(&x.position, &t.states[..t.len], &self.keep_out, &self.bounds, self.segment_avoidance)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn planner(keep_out: Vec<Aabb>) -> Fallback {
        Fallback {
            agent: AgentModel::new(1.0, 3.35, 0.2, 15.0, 20.0),
            horizon: 5,
            keep_out,
            bounds: Aabb::new([0.0; 3], [1000.0; 3]),
            segment_avoidance: true,
        }
    }

    fn held(first_sequence: u64, u: Vec3, len: usize) -> HeldPlan {
        HeldPlan { first_sequence, len, controls: [u; MAX_HORIZON] }
    }

    #[test]
    fn shifts_a_safe_plan_and_brakes_past_its_end() {
        let f = planner(Vec::new());
        let x = AgentState { position: [100.0; 3], velocity: [1.0, 0.0, 0.0] };
        let plan = held(10, [5.0, 0.0, 0.0], 3);
        let (t, status) = f.fallback(&x, 11, Some(&plan));
        assert_eq!(status, PlannerStatus::FallbackShifted);
        assert_eq!(t.controls[0], [5.0, 0.0, 0.0]);
        assert_eq!(t.controls[1], [5.0, 0.0, 0.0]);
        // Beyond the held plan's 3 controls (shift 1: two left) comes braking.
        assert_eq!(t.controls[2], f.agent.braking_control(&t.states[1]));
        // Exhausted plan: brake.
        assert_eq!(f.fallback(&x, 13, Some(&plan)).1, PlannerStatus::FallbackBraking);
    }

    #[test]
    fn an_unsafe_shifted_plan_is_replaced_by_braking() {
        let wall = Aabb::new([104.0, 0.0, 0.0], [110.0, 1000.0, 1000.0]);
        let f = planner(vec![wall]);
        let x = AgentState { position: [100.0; 3], velocity: [3.0, 0.0, 0.0] };
        let plan = held(0, [20.0, 0.0, 0.0], 10);
        let (t, status) = f.fallback(&x, 0, Some(&plan));
        assert_eq!(status, PlannerStatus::FallbackBraking);
        assert!(t.controls[0][0] < 0.0);
    }
}
