//! Assessment planning (P1, Sec. V): fly past one waypoint per object of interest.

use serde::Serialize;

use crate::milp::trajectory::{add_trajectory, clipped_reach, TrajectoryVars};
use crate::milp::{solve, Milp, SolveStatus, SolverSettings, Var};
use crate::search::separation::{add_separation, AvoidancePair, Separation};
use world::model::dynamics::{AgentModel, AgentState};
use world::model::geometry::{Aabb, Vec3};

/// The solved assessment plan.
#[derive(Clone, Debug, Serialize)]
pub struct AssessmentPlan {
    pub status: SolveStatus,
    /// The position the plan starts from (`x_0`).
    pub start: Vec3,
    /// `u_{0:T-1}`.
    pub controls: Vec<Vec3>,
    /// `x_{1:T}`.
    #[serde(skip)]
    pub states: Vec<AgentState>,
    /// Per waypoint: the step `t` (1-based, `x_t`) with `b_{t,j} = 1`.
    pub visit_times: Vec<usize>,
    /// Per waypoint: `|H x_t - w_j|_1` at its visit time [m].
    pub visit_l1: Vec<f64>,
    pub objective: f64,
    pub mip_gap: f64,
    pub nodes: i64,
    pub binaries: usize,
    pub solve_ms: f64,
    pub build_ms: f64,
    /// Solves of the obstacle-aware P1 (1 without obstacles, more when rows were added lazily).
    pub solves: usize,
    /// (step, keep-out box) pairs that got avoidance rows.
    pub avoided_pairs: usize,
    /// Whether the final trajectory is clear of every keep-out box; `None` when not checked
    /// (the paper's P1, which knows no obstacles).
    pub collision_free: Option<bool>,
    /// Why there is no plan to fly (a separation that cannot hold, collisions left after the last
    /// round), else `None`.
    pub failure: Option<String>,
    /// A start was offered to HiGHS (feasible for the first round's model).
    pub warm_start_offered: bool,
}

impl AssessmentPlan {
    /// A plan that can be flown: solved, and clear of the boxes it was given (or not checked).
    pub fn is_usable(&self) -> bool {
        self.status.has_solution() && self.failure.is_none() && self.collision_free != Some(false) && !self.controls.is_empty()
    }
}

/// HiGHS settings of the one-off P1 solve of a scenario's `[assessment]`.
pub fn solver_settings(asm: &world::scenario::AssessmentConfig) -> SolverSettings {
    SolverSettings {
        time_limit_s: asm.time_limit_s,
        mip_rel_gap: asm.mip_rel_gap,
        // A relative gap alone cannot be proven when the optimum is 0 m (every waypoint hit).
        mip_abs_gap: 0.5,
        threads: 1,
        mip_heuristic_effort: 0.2,
        ..Default::default()
    }
}

/// Builds and solves (P1) from `x0` over `horizon` steps, as in the paper (no obstacles).
pub fn plan_assessment(
    agent: &AgentModel,
    x0: &AgentState,
    waypoints: &[Vec3],
    horizon: usize,
    bounds: &Aabb,
    solver: &SolverSettings,
) -> AssessmentPlan {
    solve_with_pairs(agent, x0, waypoints, horizon, bounds, &[], &[], solver, None)
}

/// (P1) that also keeps clear of `keep_out` (boxes grown by the safety margin).
///
/// The paper's P1 ignores obstacles, and a straight dash between waypoints can cross an object of
/// interest. Avoidance rows for every step and box would multiply P1's binaries, so they are added
/// lazily: solve, find the boxes that a segment `p_{t-1} -> p_t` enters, add the compact separation
/// rows of P2 (`search::formulation::add_separation`) for those boxes at every step, and solve
/// again, until the trajectory is clear (at most `MAX_ROUNDS`; a plan
/// still colliding then has `collision_free = Some(false)` and a `failure`, and is not flown).
///
/// `warm_start`: controls from `x0` (the rest of the plan being re-planned), offered to HiGHS in
/// each round whose model they satisfy.
#[allow(clippy::too_many_arguments)]
pub fn plan_assessment_avoiding(
    agent: &AgentModel,
    x0: &AgentState,
    waypoints: &[Vec3],
    horizon: usize,
    bounds: &Aabb,
    keep_out: &[Aabb],
    solver: &SolverSettings,
    warm_start: Option<&[Vec3]>,
) -> AssessmentPlan {
    const MAX_ROUNDS: usize = 8;
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    let (mut solves, mut solve_ms, mut build_ms) = (0, 0.0, 0.0);
    loop {
        let mut plan = solve_with_pairs(agent, x0, waypoints, horizon, bounds, keep_out, &pairs, solver, warm_start);
        solves += 1;
        solve_ms += plan.solve_ms;
        build_ms += plan.build_ms;
        plan.solves = solves;
        plan.solve_ms = solve_ms;
        plan.build_ms = build_ms;
        if !plan.status.has_solution() || plan.failure.is_some() {
            return plan;
        }
        let hits = collisions(x0, &plan.states, keep_out);
        plan.collision_free = Some(hits.is_empty());
        if hits.is_empty() {
            return plan;
        }
        if solves >= MAX_ROUNDS {
            let (t, psi) = hits[0];
            plan.failure = Some(format!(
                "still colliding after {MAX_ROUNDS} rounds of avoidance rows ({} pairs), first at step {} with keep-out box {psi}",
                pairs.len(),
                t + 1
            ));
            return plan;
        }
        // A box that was hit gets rows at every step (those whose reachable box cannot meet it
        // are skipped when built): rows at the hit steps alone let the next solve slide the
        // crossing to a neighbouring step, round after round.
        for psi in hits.iter().map(|(_, psi)| *psi) {
            for tt in 0..horizon {
                if !pairs.contains(&(tt, psi)) {
                    pairs.push((tt, psi));
                }
            }
        }
    }
}

/// (step, box) pairs whose segment into `x_{t+1}` enters a box.
fn collisions(x0: &AgentState, states: &[AgentState], keep_out: &[Aabb]) -> Vec<(usize, usize)> {
    let mut prev = x0.position;
    let mut hits = Vec::new();
    for (t, s) in states.iter().enumerate() {
        for (psi, o) in keep_out.iter().enumerate() {
            if o.inflated(-1e-4).segment_intersects(&prev, &s.position) {
                hits.push((t, psi));
            }
        }
        prev = s.position;
    }
    hits
}

#[allow(clippy::too_many_arguments)]
fn solve_with_pairs(
    agent: &AgentModel,
    x0: &AgentState,
    waypoints: &[Vec3],
    horizon: usize,
    bounds: &Aabb,
    keep_out: &[Aabb],
    pairs: &[(usize, usize)],
    solver: &SolverSettings,
    warm_start: Option<&[Vec3]>,
) -> AssessmentPlan {
    let t0 = std::time::Instant::now();
    let (mut milp, mut vars) = build(agent, x0, waypoints, horizon, bounds);
    let reach = clipped_reach(agent, x0, horizon, bounds);
    let mut plan = AssessmentPlan {
        status: SolveStatus::Infeasible,
        start: x0.position,
        controls: Vec::new(),
        states: Vec::new(),
        visit_times: Vec::new(),
        visit_l1: Vec::new(),
        objective: f64::NAN,
        mip_gap: f64::NAN,
        nodes: 0,
        binaries: 0,
        solve_ms: 0.0,
        build_ms: 0.0,
        solves: 1,
        avoided_pairs: pairs.len(),
        collision_free: None,
        failure: None,
        warm_start_offered: false,
    };
    for &(t, psi) in pairs {
        let prev = if t == 0 { Aabb::new(x0.position, x0.position) } else { reach[t - 1] };
        let pair = AvoidancePair { tau: t, obstacle: &keep_out[psi], here: reach[t], prev, x0: x0.position };
        match add_separation(&mut milp, &vars.p, &pair, 1e-3, true, true) {
            // No face of the box can separate step t within its reachable box: no plan exists,
            // and the rows that would say so were not added, so HiGHS must not be asked.
            Separation::Impossible => {
                plan.binaries = milp.num_binaries();
                plan.build_ms = t0.elapsed().as_secs_f64() * 1e3;
                plan.failure = Some(format!("step {} cannot be kept out of keep-out box {psi} from this state", t + 1));
                return plan;
            }
            Separation::Binaries(faces) => vars.separations.push((t, psi, faces)),
            Separation::Skipped | Separation::Forced => {}
        }
    }
    let start = warm_start.map(|controls| start_vector(agent, x0, &milp, &vars, waypoints, keep_out, controls));
    let start = start.filter(|x| milp.max_violation(x) <= 1e-6);
    plan.warm_start_offered = start.is_some();
    plan.build_ms = t0.elapsed().as_secs_f64() * 1e3;
    let sol = solve(&milp, start.as_deref(), solver);
    plan.status = sol.status;
    plan.objective = sol.objective;
    plan.mip_gap = sol.mip_gap;
    plan.nodes = sol.nodes;
    plan.binaries = milp.num_binaries();
    plan.solve_ms = sol.solve_s * 1e3;
    if !sol.status.has_solution() {
        return plan;
    }
    let controls: Vec<Vec3> = vars.u.iter().map(|u| u.map(|v| sol.x[v.0])).collect();
    // Re-roll with the exact model: the executed trajectory is the model's, not the LP's rounding.
    let controls: Vec<Vec3> = {
        let mut s = *x0;
        controls
            .iter()
            .map(|u| {
                let u = agent.clip_control(&s, u);
                s = agent.step(&s, &u);
                u
            })
            .collect()
    };
    plan.states = agent.rollout(x0, &controls);
    plan.controls = controls;
    for (j, w) in waypoints.iter().enumerate() {
        let t = (0..horizon).max_by(|a, b| sol.x[vars.b[*a][j].0].total_cmp(&sol.x[vars.b[*b][j].0])).unwrap_or(0);
        let p = plan.states[t].position;
        plan.visit_times.push(t + 1);
        plan.visit_l1.push((0..3).map(|k| (p[k] - w[k]).abs()).sum());
    }
    plan
}

/// A full column vector for `controls` from `x0` (padded with braking to the horizon): each
/// waypoint visited at its nearest step of the rollout (P1_2), `zeta` its L1 distance there
/// (P1_3)-(P1_5), and per avoidance pair the first face that separates the segment.
#[allow(clippy::too_many_arguments)]
fn start_vector(
    agent: &AgentModel,
    x0: &AgentState,
    milp: &Milp,
    vars: &P1Vars,
    waypoints: &[Vec3],
    keep_out: &[Aabb],
    controls: &[Vec3],
) -> Vec<f64> {
    let horizon = vars.u.len();
    let mut u: Vec<Vec3> = Vec::with_capacity(horizon);
    let mut s = *x0;
    for t in 0..horizon {
        let want = controls.get(t).copied().unwrap_or_else(|| agent.braking_control(&s));
        let c = agent.clip_control(&s, &want);
        s = agent.step(&s, &c);
        u.push(c);
    }
    let states = agent.rollout(x0, &u);
    let mut x = vec![0.0; milp.num_cols()];
    for t in 0..horizon {
        for k in 0..3 {
            x[vars.u[t][k].0] = u[t][k];
            x[vars.p[t][k].0] = states[t].position[k];
            x[vars.v[t][k].0] = states[t].velocity[k];
        }
    }
    let l1 = |t: usize, w: &Vec3| (0..3).map(|k| (states[t].position[k] - w[k]).abs()).sum::<f64>();
    for (j, w) in waypoints.iter().enumerate() {
        let visit = (0..horizon).min_by(|a, b| l1(*a, w).total_cmp(&l1(*b, w))).unwrap_or(0);
        for t in 0..horizon {
            let cell = &vars.cells[t][j];
            for k in 0..3 {
                let d = states[t].position[k] - w[k];
                x[cell.plus[k].0] = d.max(0.0);
                x[cell.minus[k].0] = (-d).max(0.0);
            }
            x[cell.zeta.0] = if t == visit { l1(t, w) } else { 0.0 };
            x[vars.b[t][j].0] = if t == visit { 1.0 } else { 0.0 };
        }
    }
    for (t, psi, faces) in &vars.separations {
        let before = if *t == 0 { x0.position } else { states[t - 1].position };
        let here = states[*t].position;
        let hs = keep_out[*psi].halfspaces();
        let eps = 1e-3 + 1e-7;
        let pick = faces.iter().find(|(l, _)| {
            let h = hs[*l];
            h.sign * here[h.axis] >= h.offset + eps && h.sign * before[h.axis] >= h.offset + eps
        });
        for (l, var) in faces {
            x[var.0] = if pick.is_some_and(|(pl, _)| pl == l) { 1.0 } else { 0.0 };
        }
    }
    x
}

struct P1Vars {
    u: Vec<[Var; 3]>,
    p: Vec<[Var; 3]>,
    v: Vec<[Var; 3]>,
    /// `b[t][j]` for `x_{t+1}`.
    b: Vec<Vec<Var>>,
    /// `xw+`, `xw-`, `zeta` of (t, j).
    cells: Vec<Vec<WaypointVars>>,
    /// Avoidance pairs with binaries.
    separations: Vec<SeparationVars>,
}

/// (step, keep-out box, (face, binary) per face that can separate).
type SeparationVars = (usize, usize, Vec<(usize, Var)>);

struct WaypointVars {
    plus: [Var; 3],
    minus: [Var; 3],
    zeta: Var,
}

fn build(agent: &AgentModel, x0: &AgentState, waypoints: &[Vec3], horizon: usize, bounds: &Aabb) -> (Milp, P1Vars) {
    let mut milp = Milp::new();
    let reach = clipped_reach(agent, x0, horizon, bounds);
    // (P1_0), recursively.
    let TrajectoryVars { u, p, v } = add_trajectory(&mut milp, agent, x0, horizon, bounds);
    let p_vars = p.clone();
    let mut b = vec![Vec::with_capacity(waypoints.len()); horizon];
    let mut cells: Vec<Vec<WaypointVars>> = (0..horizon).map(|_| Vec::with_capacity(waypoints.len())).collect();
    for t in 0..horizon {
        let r = reach[t];
        for w in waypoints {
            // Tightest valid big-M: the largest L1 distance from w_j to any reachable x_t.
            let big_m: f64 = (0..3).map(|k| (r.max[k] - w[k]).abs().max((r.min[k] - w[k]).abs())).sum::<f64>() + 1e-6;
            let mut xw = Vec::with_capacity(6);
            let (mut plus_vars, mut minus_vars) = ([Var(0); 3], [Var(0); 3]);
            for k in 0..3 {
                let plus = milp.add_col(0.0, 0.0, (r.max[k] - w[k]).max(0.0) + 1e-6);
                let minus = milp.add_col(0.0, 0.0, (w[k] - r.min[k]).max(0.0) + 1e-6);
                // (P1_1): xw+ - xw- = H x_t - w_j
                milp.add_eq(&[(plus, 1.0), (minus, -1.0), (p[t][k], -1.0)], -w[k]);
                xw.push((plus, 1.0));
                xw.push((minus, 1.0));
                plus_vars[k] = plus;
                minus_vars[k] = minus;
            }
            let zeta = milp.add_col(1.0, 0.0, big_m); // (P1_6), objective (P1)
            let bin = milp.add_binary(0.0);
            // (P1_3): zeta <= M b
            milp.add_le(&[(zeta, 1.0), (bin, -big_m)], 0.0);
            // (P1_4): zeta <= xw+ + xw-
            let mut row = vec![(zeta, 1.0)];
            row.extend(xw.iter().map(|(c, _)| (*c, -1.0)));
            milp.add_le(&row, 0.0);
            // (P1_5): zeta >= xw+ + xw- - M (1 - b)
            let mut row = vec![(zeta, 1.0), (bin, -big_m)];
            row.extend(xw.iter().map(|(c, _)| (*c, -1.0)));
            milp.add_ge(&row, -big_m);
            b[t].push(bin);
            cells[t].push(WaypointVars { plus: plus_vars, minus: minus_vars, zeta });
        }
    }
    // (P1_2): each waypoint visited exactly once.
    for j in 0..waypoints.len() {
        let row: Vec<(Var, f64)> = (0..horizon).map(|t| (b[t][j], 1.0)).collect();
        milp.add_eq(&row, 1.0);
    }
    (milp, P1Vars { u, p: p_vars, v, b, cells, separations: Vec::new() })
}
