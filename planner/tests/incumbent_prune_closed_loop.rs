//! The incumbent boxes (`PlannerOptions::incumbent_prune`, off with `--no-incumbent-prune`) over a
//! whole closed-loop run of fig6: the search MPC flies the mission in-process with its default
//! settings (incumbent boxes on, real-time solver), and every state it met is replayed through
//! both settings, each solved to optimality (no time limit, gap 0), with the tick's own target,
//! visited flags and incumbent (the MPC's rolling-horizon start: the previous plan shifted one
//! step with a braking terminal control; braking when there is none or it is infeasible). The
//! optimum with the boxes must equal the optimum without them at every tick. Two runs are
//! replayed: one flown with the boxes (the default) and one flown with `--no-incumbent-prune`
//! (`PlannerOptions::incumbent_prune = false`), so the states of both configurations are checked.

use std::path::Path;

use planner::milp::{solve, SolveStatus, SolverSettings};
use planner::mission::{guidance_area, PlannerOptions};
use planner::search::{Mpc, P2Model, P2Problem};
use world::model::cuboids::search_cuboids;
use world::model::dynamics::{AgentModel, AgentState};
use world::model::geometry::{Aabb, Vec3};
use world::scenario::Scenario;

/// To optimality: no time limit, gap 0 (HiGHS' defaults otherwise: one thread, fixed seed).
fn exact() -> SolverSettings {
    SolverSettings { time_limit_s: f64::INFINITY, mip_rel_gap: 0.0, mip_abs_gap: 0.0, ..Default::default() }
}

/// Same tolerance as `formulation_optima.rs` (its doc gives the reasoning): 1e-5 absolute plus
/// 1e-8 relative, 100 times below fig6's smallest reward `c = 0.001`, which a box that cut off
/// the optimum's cuboid visit would lose.
fn agree(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-5 + 1e-8 * a.abs().max(b.abs())
}

/// One tick of the run: what the MPC solved at it.
struct Tick {
    x: AgentState,
    visited: Vec<bool>,
    target: Vec3,
    /// The previous tick's plan (its controls), if it had one.
    previous: Option<Vec<Vec3>>,
}

/// The previous plan shifted one step, with a braking terminal control (as `Mpc` shifts it; the
/// run applies the first control of every plan exactly, so no clipping is needed).
fn shifted(agent: &AgentModel, x: &AgentState, previous: &[Vec3], horizon: usize) -> Vec<Vec3> {
    let mut controls: Vec<Vec3> = previous.iter().skip(1).take(horizon).copied().collect();
    let mut s = *x;
    for u in &controls {
        s = agent.step(&s, u);
    }
    while controls.len() < horizon {
        let u = agent.braking_control(&s);
        s = agent.step(&s, &u);
        controls.push(u);
    }
    controls
}

fn braking(agent: &AgentModel, x: &AgentState, horizon: usize) -> Vec<Vec3> {
    let mut s = *x;
    (0..horizon)
        .map(|_| {
            let u = agent.braking_control(&s);
            s = agent.step(&s, &u);
            u
        })
        .collect()
}

/// Flies fig6 in-process with the default settings except `incumbent_prune`, and returns every
/// tick's state with what the MPC solved at it.
fn fly(scn: &Scenario, incumbent_prune: bool) -> Vec<Tick> {
    let agent = scn.agent_model();
    let cuboids = search_cuboids(&scn.objects, scn.camera.fov_deg, scn.search.cuboid_mode, scn.search.cuboid_depth);
    let boxes: Vec<Aabb> = cuboids.iter().map(|c| c.bounds).collect();
    let keep_out: Vec<Aabb> = scn.keep_out_boxes().iter().map(|b| b.inflated(scn.agent.safety_margin)).collect();
    let options = PlannerOptions { incumbent_prune, ..PlannerOptions::default() };
    let settings = options.mpc_settings(scn);
    assert_eq!(settings.p2.incumbent_prune, incumbent_prune, "--no-incumbent-prune reaches the MPC");
    let mut mpc = Mpc::new(agent, settings, boxes.clone(), keep_out, scn.bounds, guidance_area(scn, &cuboids));
    let mut x = AgentState { position: scn.agent.start, velocity: [0.0; 3] };
    let mut visited = vec![false; boxes.len()];
    let mut previous: Option<Vec<Vec3>> = None;
    let mut ticks = Vec::new();
    for _ in 0..scn.search.max_steps {
        for (v, c) in visited.iter_mut().zip(&boxes) {
            *v |= c.contains(&x.position, 1e-9);
        }
        if mpc.is_done(&visited) {
            break;
        }
        let plan = mpc.step(&x, &visited);
        ticks.push(Tick { x, visited: visited.clone(), target: plan.target, previous: previous.take() });
        let u = if plan.source.has_plan() {
            previous = Some(plan.controls.clone());
            plan.controls[0]
        } else {
            agent.braking_control(&x)
        };
        x = agent.step(&x, &u);
    }
    assert!(visited.iter().all(|v| *v), "incumbent_prune {incumbent_prune}: the run visits every cuboid of fig6 ({} ticks)", ticks.len());
    ticks
}

/// Replays every tick of a run through both settings (`incumbent_prune` on and off), each solved
/// to optimality with the tick's own incumbent, and asserts the optima agree at every tick.
fn replay(scn: &Scenario, ticks: &[Tick], run: &str) {
    let agent = scn.agent_model();
    let cuboids = search_cuboids(&scn.objects, scn.camera.fov_deg, scn.search.cuboid_mode, scn.search.cuboid_depth);
    let boxes: Vec<Aabb> = cuboids.iter().map(|c| c.bounds).collect();
    let keep_out: Vec<Aabb> = scn.keep_out_boxes().iter().map(|b| b.inflated(scn.agent.safety_margin)).collect();
    let settings = PlannerOptions::default().mpc_settings(scn);
    let horizon = settings.horizon;
    let mut p2_on = settings.p2.clone();
    p2_on.incumbent_prune = true;
    let mut p2_off = p2_on.clone();
    p2_off.incumbent_prune = false;

    let (mut cut_smaller, mut compared) = (0, 0);
    let mut worst: f64 = 0.0;
    for (k, t) in ticks.iter().enumerate() {
        let mut pb = P2Problem {
            model: &agent,
            x0: t.x,
            horizon,
            cuboids: &boxes,
            visited: &t.visited,
            keep_out: &keep_out,
            bounds: scn.bounds,
            target: t.target,
            weights: scn.search.weights,
            incumbent: None,
        };
        let off = P2Model::build(&pb, &p2_off);
        if off.trivially_infeasible {
            continue;
        }
        let candidates = t.previous.iter().map(|p| shifted(&agent, &t.x, p, horizon)).chain([braking(&agent, &t.x, horizon)]);
        let Some(j0) = candidates
            .map(|c| off.start_vector(&pb, &p2_off, &c))
            .find(|s| off.milp.max_violation(s) <= 1e-7)
            .map(|s| off.milp.objective(&s))
        else {
            continue;
        };
        // `--no-incumbent-prune`: the incumbent changes nothing in the model.
        pb.incumbent = Some(j0);
        let off = P2Model::build(&pb, &p2_off);
        let on = P2Model::build(&pb, &p2_on);
        let s_off = solve(&off.milp, None, &exact());
        let s_on = solve(&on.milp, None, &exact());
        assert_eq!((s_off.status, s_on.status), (SolveStatus::Optimal, SolveStatus::Optimal), "{run}, tick {k} at {:?}", t.x.position);
        let (j_off, j_on) = (off.milp.objective(&s_off.x), on.milp.objective(&s_on.x));
        assert!(j_off <= j0 + 1e-6, "{run}, tick {k}: optimum {j_off} worse than the incumbent {j0}");
        assert!(
            agree(j_off, j_on),
            "{run}, tick {k} at {:?}, target {:?}: optimum {j_off} without the incumbent boxes, {j_on} with them (incumbent {j0})",
            t.x.position,
            t.target
        );
        worst = worst.max((j_off - j_on).abs());
        compared += 1;
        cut_smaller += (on.num_binaries() < off.num_binaries() || on.milp.num_rows() < off.milp.num_rows()) as usize;
    }
    eprintln!(
        "{run}: {} ticks, {compared} compared, the incumbent boxes shrank {cut_smaller} models, largest difference {worst:.1e}",
        ticks.len()
    );
    // Every tick has an incumbent (braking at the worst); one refused would be a bug of its own.
    assert_eq!(compared, ticks.len(), "{run}: ticks without a feasible incumbent or with an infeasible model");
    // The comparison shows something only if the boxes did cut most models.
    assert!(2 * cut_smaller > compared, "{run}: the incumbent boxes shrank only {cut_smaller} of {compared} models");
}

fn fig6() -> Scenario {
    Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper-fig6.toml")).expect("the bundled scenario")
}

/// The run flown with the incumbent boxes (the default).
#[test]
fn incumbent_boxes_keep_the_optimum_at_every_state_of_a_fig6_run() {
    let scn = fig6();
    assert!(PlannerOptions::default().incumbent_prune, "the default flies with the incumbent boxes");
    replay(&scn, &fly(&scn, true), "run with the incumbent boxes");
}

/// The run flown with `--no-incumbent-prune`: its states (where a planner without the boxes
/// goes) are replayed the same way.
#[test]
fn incumbent_boxes_keep_the_optimum_at_every_state_of_a_fig6_run_flown_without_them() {
    let scn = fig6();
    replay(&scn, &fly(&scn, false), "run with --no-incumbent-prune");
}
