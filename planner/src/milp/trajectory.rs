//! The trajectory part shared by (P1) and (P2): controls, states, the dynamics as equalities.

use super::model::{Milp, Var};
use world::model::dynamics::{AgentModel, AgentState};
use world::model::geometry::Aabb;

/// Columns of `u_{tau}`, `p_{tau+1}`, `v_{tau+1}` for `tau < T`.
#[derive(Clone, Debug)]
pub(crate) struct TrajectoryVars {
    pub u: Vec<[Var; 3]>,
    pub p: Vec<[Var; 3]>,
    pub v: Vec<[Var; 3]>,
}

/// Adds the controls and states of `horizon` steps from the measured `x0`, with
/// `|u| <= u_max` (P2_10), `|v| <= v_max` (P2_9), positions inside `bounds`, and
/// `x_{tau+1} = Phi x_tau + Gamma u_tau` (agent_dynamics; (P2_1) with (P2_8), and (P1_0) written
/// recursively: the same feasible set as the paper's closed form, but sparse).
///
/// With a multicopter's limits (not in the paper; docs/formulation.md, "Multicopter limits"), on
/// top: the column bounds of `v_z` in `[-sink, climb]` and of `v_x, v_y` (`u_x, u_y`) within the
/// horizontal limit's projection, and per step the cuts of the inscribed polygons
/// `a v_x + b v_y <= r_v cos(pi/N)` (H_v) and `a u_x + b u_y <= m a_xy cos(pi/N)` (H_u). Without
/// them the columns, bounds and rows are exactly the paper's.
pub(crate) fn add_trajectory(milp: &mut Milp, agent: &AgentModel, x0: &AgentState, horizon: usize, bounds: &Aabb) -> TrajectoryVars {
    let mut t = TrajectoryVars { u: Vec::with_capacity(horizon), p: Vec::with_capacity(horizon), v: Vec::with_capacity(horizon) };
    let u_bounds = [0, 1, 2].map(|k| agent.control_bounds(k));
    let v_bounds = [0, 1, 2].map(|k| agent.velocity_bounds(k));
    for _ in 0..horizon {
        // (P2_10) and (P2_9), tightened per axis by the multicopter's limits when it has them.
        t.u.push([0, 1, 2].map(|k| milp.add_col(0.0, u_bounds[k].0, u_bounds[k].1)));
        t.v.push([0, 1, 2].map(|k| milp.add_col(0.0, v_bounds[k].0, v_bounds[k].1)));
        t.p.push([0, 1, 2].map(|k| milp.add_col(0.0, bounds.min[k], bounds.max[k])));
    }
    let (p, v, u) = (&t.p, &t.v, &t.u);
    for tau in 0..horizon {
        for k in 0..3 {
            if tau == 0 {
                // p_1 = p_0 + dT v_0 ; v_1 = phi v_0 + gamma u_0
                milp.add_eq(&[(p[0][k], 1.0)], x0.position[k] + agent.dt * x0.velocity[k]);
                milp.add_eq(&[(v[0][k], 1.0), (u[0][k], -agent.gamma)], agent.phi * x0.velocity[k]);
            } else {
                milp.add_eq(&[(p[tau][k], 1.0), (p[tau - 1][k], -1.0), (v[tau - 1][k], -agent.dt)], 0.0);
                milp.add_eq(&[(v[tau][k], 1.0), (v[tau - 1][k], -agent.phi), (u[tau][k], -agent.gamma)], 0.0);
            }
        }
    }
    // (H_v), (H_u): the horizontal norms by cuts (none without the limits).
    let (v_cuts, u_cuts) = (agent.speed_cuts(), agent.force_cuts());
    for tau in 0..horizon {
        for &(a, b, r) in &v_cuts {
            milp.add_le(&[(v[tau][0], a), (v[tau][1], b)], r);
        }
        for &(a, b, r) in &u_cuts {
            milp.add_le(&[(u[tau][0], a), (u[tau][1], b)], r);
        }
    }
    t
}

/// Per-step reachable boxes clipped to `bounds` (a feasible trajectory satisfies both).
pub(crate) fn clipped_reach(agent: &AgentModel, x0: &AgentState, horizon: usize, bounds: &Aabb) -> Vec<Aabb> {
    agent.reachable_boxes(x0, horizon).into_iter().map(|r| r.intersection(bounds).unwrap_or(r)).collect()
}
