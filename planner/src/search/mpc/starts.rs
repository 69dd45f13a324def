//! The warm-start candidates offered to HiGHS (docs/formulation.md, "Warm start"): the previous
//! plan shifted one step, the pursuit of the target, and rollouts clipped to the limits.

use super::*;

impl Mpc {
    /// The previous plan shifted one step with a braking terminal control.
    pub(super) fn shifted_controls(&self, x: &AgentState) -> Option<Vec<Vec3>> {
        let prev = self.previous.as_ref()?;
        let mut controls: Vec<Vec3> = prev.iter().skip(1).copied().collect();
        controls.truncate(self.settings.horizon);
        while controls.len() < self.settings.horizon {
            // Terminal control: brake from the end of the shifted plan.
            let (_, states) = self.rollout_clipped(x, &controls);
            let last = states.last().copied().unwrap_or(*x);
            controls.push(self.agent.braking_control(&last));
        }
        Some(self.rollout_clipped(x, &controls).0)
    }

    /// A straight pursuit of `target` (per axis: the speed that closes the gap in two steps,
    /// within the limits), used as a warm-start candidate. With `keep_out`, each step aims at
    /// `corner_aim` instead of the target.
    pub(super) fn pursuit_controls(&self, x: &AgentState, target: &Vec3, keep_out: &[Aabb]) -> Vec<Vec3> {
        let a = &self.agent;
        let mut state = *x;
        let mut out = Vec::with_capacity(self.settings.horizon);
        for _ in 0..self.settings.horizon {
            let mut u = [0.0; 3];
            let target = corner_aim(&state.position, target, keep_out);
            for k in 0..3 {
                // Position after the next step is p + dT v; aim the velocity after it at the target.
                let gap = target[k] - (state.position[k] + a.dt * state.velocity[k]);
                let (v_lo, v_hi) = a.velocity_bounds(k);
                let v_want = (gap / (2.0 * a.dt)).clamp(v_lo, v_hi);
                u[k] = (v_want - a.phi * state.velocity[k]) / a.gamma;
            }
            // Clipped to every limit of the model (the cuts too), so the start is feasible.
            let u = a.clip_control(&state, &u);
            state = a.step(&state, &u);
            out.push(u);
        }
        out
    }

    /// Rolls `controls` out from `x`, clipping each to the force and speed limits on the way.
    pub(super) fn rollout_clipped(&self, x: &AgentState, controls: &[Vec3]) -> (Vec<Vec3>, Vec<AgentState>) {
        let mut state = *x;
        let mut out_u = Vec::with_capacity(controls.len());
        let mut out_x = Vec::with_capacity(controls.len());
        for u in controls {
            let u = self.agent.clip_control(&state, u);
            state = self.agent.step(&state, &u);
            out_u.push(u);
            out_x.push(state);
        }
        (out_u, out_x)
    }
}
