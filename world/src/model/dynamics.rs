//! The agent's discrete-time model (Sec. IV-A) and its per-step reachable boxes.
//!
//! On top of the paper's per-axis box limits (P2_9)-(P2_10) the model can carry a multicopter's
//! own limits ([`MotionLimits`], a departure from the paper, docs/formulation.md "Multicopter
//! limits"): a horizontal speed limit and a horizontal force (tilt) limit, each a norm over x and
//! y approximated by [`NORM_CUTS`] linear cuts of an inscribed polygon, and separate climb and sink
//! limits on `v_z`. Without them every method here behaves exactly as the paper's box model.

use super::geometry::{Aabb, Vec3};

/// Standard gravity [m/s^2]: the tilt limit's horizontal acceleration is `g tan(tilt)`.
pub const GRAVITY: f64 = 9.80665;

/// Sides of the polygon that stands for a horizontal norm limit `|w_xy| <= r`.
///
/// The polygon is inscribed (its vertices on the circle), so every point that satisfies the cuts
/// has norm `<= r` (conservative: a plan within the cuts is within the vehicle's limit); the cost is
/// that in the worst direction (a facet's normal) only `r cos(pi/N)` is allowed. With 16 sides the
/// loss is `1 - cos(11.25 deg) = 1.92 %` (8 sides: 7.6 %, 12: 3.4 %), at 16 two-term rows per step
/// and limit. 16 is divisible by 4, so vertices lie on both axes and both diagonals: flights along
/// an axis (the faces of the objects are axis-aligned, so most of the sweep) get the full limit,
/// and the polygon's projection on each axis is exactly `[-r, r]`, the per-axis bound the
/// reachable boxes use.
pub const NORM_CUTS: usize = 16;

/// Worst-case share of a norm limit the cuts give away: `1 - cos(pi / NORM_CUTS)`.
pub fn norm_cut_loss() -> f64 {
    1.0 - (std::f64::consts::PI / NORM_CUTS as f64).cos()
}

/// The cuts `a x + b y <= rhs` of the inscribed polygon of `|w_xy| <= radius` (`NORM_CUTS` of them):
/// facet normals at the odd multiples of `pi / N`, at distance `radius cos(pi / N)` from the centre.
pub fn norm_cuts(radius: f64) -> Vec<(f64, f64, f64)> {
    let n = NORM_CUTS as f64;
    let half = std::f64::consts::PI / n;
    (0..NORM_CUTS)
        .map(|i| {
            let theta = (2 * i + 1) as f64 * half;
            (theta.cos(), theta.sin(), radius * half.cos())
        })
        .collect()
}

/// A multicopter's limits on top of the paper's per-axis box; `None`: not limited (the box alone).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct MotionLimits {
    /// `|v_xy| <= horizontal_speed` [m/s] (PX4 `MPC_XY_VEL_MAX`).
    pub horizontal_speed: Option<f64>,
    /// `v_z <= climb_speed` [m/s] (`MPC_Z_VEL_MAX_UP`).
    pub climb_speed: Option<f64>,
    /// `v_z >= -sink_speed` [m/s] (`MPC_Z_VEL_MAX_DN`).
    pub sink_speed: Option<f64>,
    /// `|u_xy| / m <= horizontal_accel` [m/s^2]: from the tilt limit, `g tan(tilt_max)` (the thrust
    /// holds the weight, so its horizontal part is at most `m g tan(tilt)`), or a stated limit.
    /// The paper's `u` is the commanded force with the drag `eta v` apart, so this bounds `u`
    /// itself (the air's deceleration comes on top, as it does for the vehicle).
    pub horizontal_accel: Option<f64>,
}

impl MotionLimits {
    pub fn is_none(&self) -> bool {
        *self == MotionLimits::default()
    }
}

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
    /// The multicopter's limits on top of (P2_9)-(P2_10); all `None` for the paper's model.
    pub limits: MotionLimits,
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
        Self { dt, phi: 1.0 - drag, gamma: dt / mass, v_max, u_max, limits: MotionLimits::default() }
    }

    /// The same model with a multicopter's limits on top.
    pub fn with_limits(self, limits: MotionLimits) -> Self {
        Self { limits, ..self }
    }

    /// Mass `m = dT / gamma` [kg].
    pub fn mass(&self) -> f64 {
        self.dt / self.gamma
    }

    /// Bounds of `v_k` [m/s]: (P2_9), within the horizontal limit on x and y (the polygon's
    /// projection on an axis is exactly `[-r, r]`) and within the climb and sink limits on z.
    pub fn velocity_bounds(&self, k: usize) -> (f64, f64) {
        let l = &self.limits;
        if k < 2 {
            let r = l.horizontal_speed.map_or(self.v_max, |h| h.min(self.v_max));
            (-r, r)
        } else {
            (-l.sink_speed.map_or(self.v_max, |s| s.min(self.v_max)), l.climb_speed.map_or(self.v_max, |c| c.min(self.v_max)))
        }
    }

    /// Bounds of `u_k` [N]: (P2_10), within the horizontal force limit `m a_xy` on x and y.
    pub fn control_bounds(&self, k: usize) -> (f64, f64) {
        let r = match (k < 2, self.horizontal_force()) {
            (true, Some(f)) => f.min(self.u_max),
            _ => self.u_max,
        };
        (-r, r)
    }

    /// The horizontal force limit `m a_xy` [N], if any.
    pub fn horizontal_force(&self) -> Option<f64> {
        self.limits.horizontal_accel.map(|a| self.mass() * a)
    }

    /// Fastest horizontal travel along an axis [m/s]: `min(v_max, horizontal limit)`; the sweep's
    /// lead lengths are counted in steps of it.
    pub fn axis_speed(&self) -> f64 {
        self.velocity_bounds(0).1
    }

    /// The cuts `a v_x + b v_y <= rhs` of the horizontal speed limit (`H_v`), leaving out those the
    /// per-axis bounds already imply (none at all without the limit, or when it is at least
    /// `sqrt(2) v_max`).
    pub fn speed_cuts(&self) -> Vec<(f64, f64, f64)> {
        let (_, b) = self.velocity_bounds(0);
        self.limits.horizontal_speed.map_or_else(Vec::new, |r| needed_cuts(r, b))
    }

    /// The cuts `a u_x + b u_y <= rhs` of the horizontal force limit (`H_u`), as [`Self::speed_cuts`].
    pub fn force_cuts(&self) -> Vec<(f64, f64, f64)> {
        let (_, b) = self.control_bounds(0);
        self.horizontal_force().map_or_else(Vec::new, |r| needed_cuts(r, b))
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

    /// Clip a control to `|u| <= u_max` (P2_10) and to the `u` range that keeps `|v'| <= v_max` (P2_9),
    /// and, with a multicopter's limits, to every one of them (the bounds of [`Self::velocity_bounds`]
    /// and [`Self::control_bounds`], then the cuts): the same set the MILPs allow, so a clipped
    /// rollout is a feasible start. When the speed limit cannot be met this step, the control that
    /// comes closest is returned.
    pub fn clip_control(&self, x: &AgentState, u: &Vec3) -> Vec3 {
        let mut out = *u;
        for k in 0..3 {
            let (lo, hi) = self.control_range(k, x.velocity[k]);
            let (_, u_hi) = self.control_bounds(k);
            // The range is empty only over the speed limit, and then one end sits at a force
            // limit: moving fast in +k, lo = -u_hi; in -k, hi = u_hi < lo. Either way
            // `lo.min(u_hi)` is full force against the motion, the closest control.
            out[k] = if lo <= hi { u[k].clamp(lo, hi) } else { lo.min(u_hi) };
            out[k] = out[k].clamp(-u_hi, u_hi);
        }
        let (f_cuts, v_cuts) = (self.force_cuts(), self.speed_cuts());
        if f_cuts.is_empty() && v_cuts.is_empty() {
            return out;
        }
        let v = [self.phi * x.velocity[0], self.phi * x.velocity[1]];
        let (_, vb) = self.velocity_bounds(0);
        let coasting_ok = v.iter().all(|w| w.abs() <= vb) && v_cuts.iter().all(|&(a, b, r)| a * v[0] + b * v[1] <= r);
        let want = if coasting_ok {
            [out[0], out[1]]
        } else {
            // Over the horizontal speed limit whatever the control: brake as hard as the force
            // limits allow, along the motion (the closest this step can come).
            let (_, ub) = self.control_bounds(0);
            [(-v[0] / self.gamma).clamp(-ub, ub), (-v[1] / self.gamma).clamp(-ub, ub)]
        };
        // u = 0 meets every horizontal limit (when coasting is within the speed limit) and `want`
        // meets the per-axis ones, so the segment between them does too: scale `want` back to the
        // last point of it that meets the cuts (linear in the scale, one ratio per cut).
        let mut s: f64 = 1.0;
        for &(a, b, r) in &f_cuts {
            let d = a * want[0] + b * want[1];
            if d > r {
                s = s.min(r / d);
            }
        }
        if coasting_ok {
            for &(a, b, r) in &v_cuts {
                let d = self.gamma * (a * want[0] + b * want[1]);
                let slack = r - (a * v[0] + b * v[1]);
                if d > slack {
                    s = s.min((slack / d).max(0.0));
                }
            }
        }
        out[0] = s * want[0];
        out[1] = s * want[1];
        out
    }

    /// Controls on axis `k` within [`Self::control_bounds`] whose next velocity is within
    /// [`Self::velocity_bounds`] ((P2_9), (P2_10) and the multicopter's per-axis limits).
    fn control_range(&self, k: usize, v: f64) -> (f64, f64) {
        let (v_lo, v_hi) = self.velocity_bounds(k);
        let (u_lo, u_hi) = self.control_bounds(k);
        let lo = ((v_lo - self.phi * v) / self.gamma).max(u_lo);
        let hi = ((v_hi - self.phi * v) / self.gamma).min(u_hi);
        (lo, hi)
    }

    /// The control that brings the velocity closest to zero in one step (the braking fallback).
    pub fn braking_control(&self, x: &AgentState) -> Vec3 {
        let want = x.velocity.map(|v| -self.phi * v / self.gamma);
        self.clip_control(x, &want)
    }

    /// Per-step boxes that contain every position reachable from `x0` under (P2_1), (P2_9), (P2_10)
    /// and the multicopter's limits.
    ///
    /// Each axis is taken alone, within the per-axis bounds [`Self::velocity_bounds`] and
    /// [`Self::control_bounds`]; the horizontal cuts couple x and y, but they only remove motions,
    /// and their polygon's projection on an axis is those bounds, so the boxes stay an outer bound.
    /// On one axis the reachable velocity set after k steps is an interval whose ends evolve
    /// monotonically (`v+ <- min(v_hi, phi v+ + gamma u_hi)`), and `p_k = p_0 + dT (v_0 + ... + v_{k-1})`,
    /// so the largest (smallest) position at every step is reached by the largest (smallest)
    /// velocity at every earlier step. The boxes are therefore exact per axis and a sound
    /// outer bound of the coupled set. Entry `k` bounds `p_{k+1}` (positions after `k+1` steps).
    pub fn reachable_boxes(&self, x0: &AgentState, steps: usize) -> Vec<Aabb> {
        let mut boxes = Vec::with_capacity(steps);
        let mut v_hi = x0.velocity;
        let mut v_lo = x0.velocity;
        let mut p_hi = x0.position;
        let mut p_lo = x0.position;
        let bounds: [((f64, f64), (f64, f64)); 3] = [0, 1, 2].map(|k| (self.velocity_bounds(k), self.control_bounds(k)));
        for _ in 0..steps {
            for k in 0..3 {
                let ((vb_lo, vb_hi), (_, ub)) = bounds[k];
                p_hi[k] += self.dt * v_hi[k];
                p_lo[k] += self.dt * v_lo[k];
                let hi = (self.phi * v_hi[k] + self.gamma * ub).min(vb_hi);
                let lo = (self.phi * v_lo[k] - self.gamma * ub).max(vb_lo);
                // When the measured speed exceeds the limit, the constrained interval can be empty;
                // the unconstrained ends still bound every motion, so keep those.
                v_hi[k] = hi.max(self.phi * v_hi[k] - self.gamma * ub);
                v_lo[k] = lo.min(self.phi * v_lo[k] + self.gamma * ub);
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

/// The cuts of `|w_xy| <= radius` that the per-axis bound `|w_k| <= axis` does not imply
/// (`a w_x + b w_y <= axis (|a| + |b|)` on the whole box).
fn needed_cuts(radius: f64, axis: f64) -> Vec<(f64, f64, f64)> {
    norm_cuts(radius).into_iter().filter(|&(a, b, r)| axis * (a.abs() + b.abs()) > r).collect()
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
