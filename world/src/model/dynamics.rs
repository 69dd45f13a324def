//! The agent's discrete-time model (Sec. IV-A) and its per-step reachable boxes.

use super::geometry::{Aabb, Vec3};

/// `x_t = Phi x_{t-1} + Gamma u_{t-1}` with `x = [p, v]` (agent_dynamics eq.).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AgentModel {
    /// Sampling interval `dT` [s].
    pub dt: f64,
    /// `phi = 1 - eta`, velocity retained per step (air resistance `eta`).
    pub phi: f64,
    /// `gamma = dT / m` [s/kg].
    pub gamma: f64,
    /// Per-axis speed limit `v_max` [m/s] (P2_9).
    pub v_max: f64,
    /// Per-axis force limit `u_max` [N] (P2_10).
    pub u_max: f64,
}

/// Position and velocity (`x = [p, v]` of the paper).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct AgentState {
    pub position: Vec3,
    pub velocity: Vec3,
}

impl AgentModel {
    pub fn new(dt: f64, mass: f64, drag: f64, v_max: f64, u_max: f64) -> Self {
        // phi = 1 - eta, gamma = m^-1 dT (Sec. IV-A).
        Self { dt, phi: 1.0 - drag, gamma: dt / mass, v_max, u_max }
    }

    /// One step of (agent_dynamics): `p' = p + dT v`, `v' = phi v + gamma u`.
    pub fn step(&self, x: &AgentState, u: &Vec3) -> AgentState {
        let mut next = *x;
        for k in 0..3 {
            next.position[k] = x.position[k] + self.dt * x.velocity[k];
            next.velocity[k] = self.phi * x.velocity[k] + self.gamma * u[k];
        }
        next
    }

    /// Clip a control to `|u| <= u_max` (P2_10) and to the `u` range that keeps `|v'| <= v_max` (P2_9).
    /// When the speed limit cannot be met this step, the control that comes closest is returned.
    pub fn clip_control(&self, x: &AgentState, u: &Vec3) -> Vec3 {
        let mut out = *u;
        for k in 0..3 {
            let (lo, hi) = self.control_range(x.velocity[k]);
            // The range is empty only over the speed limit, and then one end sits at a force
            // limit: moving fast in +k, lo = -u_max; in -k, hi = u_max < lo. Either way
            // `lo.min(u_max)` is full force against the motion, the closest control.
            out[k] = if lo <= hi { u[k].clamp(lo, hi) } else { lo.min(self.u_max) };
            out[k] = out[k].clamp(-self.u_max, self.u_max);
        }
        out
    }

    /// Controls on one axis that satisfy (P2_10) and give `|phi v + gamma u| <= v_max` (P2_9).
    fn control_range(&self, v: f64) -> (f64, f64) {
        let lo = ((-self.v_max - self.phi * v) / self.gamma).max(-self.u_max);
        let hi = ((self.v_max - self.phi * v) / self.gamma).min(self.u_max);
        (lo, hi)
    }

    /// The control that brings the velocity closest to zero in one step (the braking fallback).
    pub fn braking_control(&self, x: &AgentState) -> Vec3 {
        let want = x.velocity.map(|v| -self.phi * v / self.gamma);
        self.clip_control(x, &want)
    }

    /// Per-step boxes that contain every position reachable from `x0` under (P2_1), (P2_9), (P2_10).
    ///
    /// The model is decoupled per axis, so each axis is an interval problem. On one axis the
    /// reachable velocity set after k steps is an interval whose ends evolve monotonically
    /// (`v+ <- min(v_max, phi v+ + gamma u_max)`), and `p_k = p_0 + dT (v_0 + ... + v_{k-1})`,
    /// so the largest (smallest) position at every step is reached by the largest (smallest)
    /// velocity at every earlier step. The boxes are therefore exact per axis and a sound
    /// outer bound of the coupled set. Entry `k` bounds `p_{k+1}` (positions after `k+1` steps).
    pub fn reachable_boxes(&self, x0: &AgentState, steps: usize) -> Vec<Aabb> {
        let mut boxes = Vec::with_capacity(steps);
        let mut v_hi = x0.velocity;
        let mut v_lo = x0.velocity;
        let mut p_hi = x0.position;
        let mut p_lo = x0.position;
        for _ in 0..steps {
            for k in 0..3 {
                p_hi[k] += self.dt * v_hi[k];
                p_lo[k] += self.dt * v_lo[k];
                let hi = (self.phi * v_hi[k] + self.gamma * self.u_max).min(self.v_max);
                let lo = (self.phi * v_lo[k] - self.gamma * self.u_max).max(-self.v_max);
                // When the measured speed exceeds the limit, the constrained interval can be empty;
                // the unconstrained ends still bound every motion, so keep those.
                v_hi[k] = hi.max(self.phi * v_hi[k] - self.gamma * self.u_max);
                v_lo[k] = lo.min(self.phi * v_lo[k] + self.gamma * self.u_max);
            }
            boxes.push(Aabb::new(p_lo, p_hi));
        }
        boxes
    }

    /// Roll a control sequence out from `x0`: entry `k` is the state after `k+1` steps.
    pub fn rollout(&self, x0: &AgentState, controls: &[Vec3]) -> Vec<AgentState> {
        let mut x = *x0;
        controls
            .iter()
            .map(|u| {
                x = self.step(&x, u);
                x
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_model() -> AgentModel {
        // Sec. VII-A: dT = 1 s, m = 3.35 kg, eta = 0.2, u_max = 20 N, v_max = 15 m/s.
        AgentModel::new(1.0, 3.35, 0.2, 15.0, 20.0)
    }

    #[test]
    fn one_step_by_hand() {
        let m = paper_model();
        let x = AgentState { position: [60.0, 230.0, 10.0], velocity: [2.0, -1.0, 0.5] };
        let next = m.step(&x, &[3.35, 0.0, -6.7]);
        // p' = p + 1 * v
        assert_eq!(next.position, [62.0, 229.0, 10.5]);
        // v' = 0.8 v + (1/3.35) u
        let want = [0.8 * 2.0 + 1.0, -0.8, 0.8 * 0.5 - 2.0];
        for k in 0..3 {
            assert!((next.velocity[k] - want[k]).abs() < 1e-12);
        }
        assert!((m.gamma - 1.0 / 3.35).abs() < 1e-15);
        assert!((m.phi - 0.8).abs() < 1e-15);
    }

    #[test]
    fn reachable_box_from_rest_matches_full_throttle() {
        let m = paper_model();
        let x = AgentState::default();
        let boxes = m.reachable_boxes(&x, 3);
        // Full throttle: v1 = 5.97, v2 = min(15, 0.8*5.97+5.97) = 10.746; p1 = 0, p2 = 5.97, p3 = 16.72.
        let a = 20.0 / 3.35;
        assert!((boxes[1].max[0] - a).abs() < 1e-9);
        assert!((boxes[2].max[0] - (a + 1.8 * a)).abs() < 1e-9);
        assert!((boxes[2].min[1] + (a + 1.8 * a)).abs() < 1e-9);
    }
}
