//! Real HiGHS solves of (P1) and (P2) with a multicopter's limits (docs/formulation.md,
//! "Multicopter limits"): every planned velocity and force is within the horizontal norms and the
//! climb and sink limits, where the paper's box model, from the same state, plans beyond them.

use planner::assessment::plan_assessment;
use planner::milp::{solve, SolveStatus, SolverSettings};
use planner::mission::PlannerOptions;
use planner::search::{P2Model, P2Options, P2Problem};
use world::model::cuboids::search_cuboids;
use world::model::dynamics::{AgentModel, AgentState};
use world::model::geometry::{Aabb, Vec3};
use world::scenario::Scenario;

fn load(name: &str) -> Scenario {
    Scenario::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios").join(name)).expect("scenario")
}

/// |u_xy| <= m g tan 35 = 23.003 N (PX4 test limits).
const FORCE_XY: f64 = 3.35 * 9.80665 * 0.7002075382097097;

fn hnorm(v: &Vec3) -> f64 {
    v[0].hypot(v[1])
}

/// Largest (horizontal speed, climb, sink, horizontal force) of a plan.
fn extremes(states: &[AgentState], controls: &[Vec3]) -> (f64, f64, f64, f64) {
    let h = states.iter().map(|s| hnorm(&s.velocity)).fold(0.0, f64::max);
    let up = states.iter().map(|s| s.velocity[2]).fold(0.0, f64::max);
    let down = states.iter().map(|s| -s.velocity[2]).fold(0.0, f64::max);
    let f = controls.iter().map(hnorm).fold(0.0, f64::max);
    (h, up, down, f)
}

fn p2_plan(agent: &AgentModel, scn: &Scenario, x0: AgentState, target: Vec3) -> (Vec<Vec3>, Vec<AgentState>) {
    let cubs: Vec<Aabb> = search_cuboids(&scn.objects, scn.camera.fov_deg, scn.search.cuboid_mode, scn.search.cuboid_depth)
        .iter()
        .map(|c| c.bounds)
        .collect();
    let visited = vec![false; cubs.len()];
    let keep_out = [scn.objects[0].bounds.inflated(scn.agent.safety_margin)];
    let pb = P2Problem {
        model: agent,
        x0,
        horizon: scn.search.horizon,
        cuboids: &cubs,
        visited: &visited,
        keep_out: &keep_out,
        bounds: scn.bounds,
        target,
        weights: scn.search.weights,
        incumbent: None,
    };
    let model = P2Model::build(&pb, &P2Options::default());
    let settings = SolverSettings { time_limit_s: 30.0, ..Default::default() };
    let sol = solve(&model.milp, None, &settings);
    assert!(matches!(sol.status, SolveStatus::Optimal | SolveStatus::TimeLimited), "{:?}", sol.status);
    assert!(model.milp.max_violation(&sol.x) <= 1e-6);
    let controls = model.controls(&sol.x);
    let states = agent.rollout(&x0, &controls);
    (controls, states)
}

#[test]
fn a_p2_solve_plans_within_the_horizontal_norms_and_the_climb_and_sink_limits() {
    let limited = load("paper-fig5-px4-limits.toml");
    let paper = load("paper-fig5.toml");
    let (agent, box_agent) = (limited.agent_model(), paper.agent_model());
    // From the start, moving 8 m/s diagonally (within the 9 m/s norm), aimed at a far high corner:
    // the box model speeds up beyond 9 m/s horizontally (it allows 15 per axis) and climbs faster
    // than 2.5 m/s; the limited one must not.
    let x0 = AgentState { position: limited.agent.start, velocity: [5.6, -5.6, 0.0] };
    let target = [200.0, 120.0, 60.0];
    let (u, x) = p2_plan(&agent, &limited, x0, target);
    let (h, up, down, f) = extremes(&x, &u);
    assert!(h <= 9.0 + 1e-6 && up <= 2.5 + 1e-6 && down <= 1.2 + 1e-6 && f <= FORCE_XY + 1e-6, "limited: {h} {up} {down} {f}");
    // It does fly: close to the limits (the loss of the cuts is at most 1.92 %).
    assert!(h > 8.0 && up > 2.0, "limited plan barely moves: {h} m/s, climb {up} m/s");
    let (bu, bx) = p2_plan(&box_agent, &paper, x0, target);
    let (bh, bup, _, _) = extremes(&bx, &bu);
    assert!(bh > 10.0 && bup > 3.0, "the box model plans beyond the limits (so the test can fail): {bh} {bup}");
    // Sinking: from high up towards the ground, the sink limit holds.
    let x0 = AgentState { position: [60.0, 230.0, 60.0], velocity: [0.0, 0.0, -1.0] };
    let (u, x) = p2_plan(&agent, &limited, x0, [60.0, 230.0, 5.0]);
    let (_, _, down, _) = extremes(&x, &u);
    assert!(down <= 1.2 + 1e-6 && down > 1.0, "sink {down}");
    let (bu, bx) = p2_plan(&box_agent, &paper, x0, [60.0, 230.0, 5.0]);
    assert!(extremes(&bx, &bu).2 > 3.0);
}

#[test]
fn a_p1_solve_plans_within_the_horizontal_norms_and_the_climb_and_sink_limits() {
    let limited = load("paper-fig5-px4-limits.toml");
    let paper = load("paper-fig5.toml");
    let x0 = AgentState { position: [20.0, 20.0, 10.0], velocity: [0.0; 3] };
    // Two waypoints diagonally away, one high, then one low: the box model plans faster.
    let waypoints = [[120.0, 120.0, 40.0], [200.0, 40.0, 10.0]];
    let settings = SolverSettings { time_limit_s: 60.0, mip_rel_gap: 0.01, ..Default::default() };
    let plan = plan_assessment(&limited.agent_model(), &x0, &waypoints, 30, &limited.bounds, &settings);
    assert!(matches!(plan.status, SolveStatus::Optimal | SolveStatus::TimeLimited), "{:?}", plan.status);
    let (h, up, down, f) = extremes(&plan.states, &plan.controls);
    assert!(h <= 9.0 + 1e-6 && up <= 2.5 + 1e-6 && down <= 1.2 + 1e-6 && f <= FORCE_XY + 1e-6, "limited P1: {h} {up} {down} {f}");
    assert!(h > 8.0 && up > 2.0 && down > 1.0, "the limited plan uses its limits: {h} {up} {down}");
    // The plan's states are its controls rolled out (the dynamics rows hold).
    let again = limited.agent_model().rollout(&x0, &plan.controls);
    assert!(again.iter().zip(&plan.states).all(|(a, b)| (0..3).all(|k| (a.velocity[k] - b.velocity[k]).abs() < 1e-5)));
    let boxed = plan_assessment(&paper.agent_model(), &x0, &waypoints, 30, &paper.bounds, &settings);
    let (bh, bup, _, _) = extremes(&boxed.states, &boxed.controls);
    assert!(bh > 10.0 && bup > 3.0, "the box model's P1 is faster (so the test can fail): {bh} {bup}");
}

/// The closed loop on the PX4-limited fig5 (warm starts, pursuit starts, fallbacks and all): every
/// flown step within the limits, and warm starts accepted (feasible under the cuts).
#[test]
fn the_limited_closed_loop_flies_within_the_limits_with_feasible_warm_starts() {
    let scn = load("paper-fig5-px4-limits.toml");
    let opt = PlannerOptions { max_steps: Some(25), tick_budget_ms: None, ..Default::default() };
    let run = planner::simulate::simulate(&scn, &opt, false);
    assert!(run.ticks.len() >= 25);
    let states: Vec<AgentState> = run.ticks.iter().map(|t| AgentState { position: t.position, velocity: t.velocity }).collect();
    let controls: Vec<Vec3> = run.ticks.iter().map(|t| t.control).collect();
    let (h, up, down, f) = extremes(&states, &controls);
    assert!(h <= 9.0 + 1e-6 && up <= 2.5 + 1e-6 && down <= 1.2 + 1e-6 && f <= FORCE_XY + 1e-6, "flown: {h} {up} {down} {f}");
    assert!(h > 8.0, "it flew at speed: {h}");
    let accepted = run.tick_stats.iter().filter(|t| t.warm_start_accepted).count();
    assert!(2 * accepted >= run.tick_stats.len(), "warm starts accepted in {accepted} of {} solves", run.tick_stats.len());
    assert_eq!(run.summary.limits.horizontal_speed_mps.value, 9.0);
}
