//! The trajectory part shared by (P1) and (P2): controls, states, the dynamics as equalities.

use super::model::{Milp, Var};
use crate::model::dynamics::{AgentModel, AgentState};
use crate::model::geometry::Aabb;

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
pub(crate) fn add_trajectory(milp: &mut Milp, agent: &AgentModel, x0: &AgentState, horizon: usize, bounds: &Aabb) -> TrajectoryVars {
    let mut t = TrajectoryVars { u: Vec::with_capacity(horizon), p: Vec::with_capacity(horizon), v: Vec::with_capacity(horizon) };
    for _ in 0..horizon {
        t.u.push([0; 3].map(|_| milp.add_col(0.0, -agent.u_max, agent.u_max)));
        t.v.push([0; 3].map(|_| milp.add_col(0.0, -agent.v_max, agent.v_max)));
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
    t
}

/// Per-step reachable boxes clipped to `bounds` (a feasible trajectory satisfies both).
pub(crate) fn clipped_reach(agent: &AgentModel, x0: &AgentState, horizon: usize, bounds: &Aabb) -> Vec<Aabb> {
    agent.reachable_boxes(x0, horizon).into_iter().map(|r| r.intersection(bounds).unwrap_or(r)).collect()
}
