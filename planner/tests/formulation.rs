//! (P2) model structure: the paper's binary count and the soundness of reachability pruning.

use planner::search::formulation::paper_binary_count;
use planner::search::{Formulation, P2Model, P2Options, P2Problem};
use proptest::prelude::*;
use world::model::cuboids::search_cuboids;
use world::model::dynamics::{AgentModel, AgentState};
use world::model::geometry::{Aabb, Vec3};
use world::scenario::Scenario;

fn fig5() -> Scenario {
    Scenario::load(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/paper-fig5.toml"))).unwrap()
}

fn paper_model(scn: &Scenario, keep_out: &[Aabb], cuboids: &[Aabb], visited: &[bool]) -> usize {
    let agent = scn.agent_model();
    let pb = P2Problem {
        model: &agent,
        x0: AgentState { position: scn.agent.start, velocity: [0.0; 3] },
        horizon: scn.search.horizon,
        cuboids,
        visited,
        keep_out,
        bounds: scn.bounds,
        target: cuboids[0].centre(),
        weights: scn.search.weights,
        incumbent: None,
    };
    let opt = P2Options { formulation: Formulation::Paper, prune: false, ..Default::default() };
    P2Model::build(&pb, &opt).num_binaries()
}

#[test]
fn paper_formulation_has_the_papers_binary_count() {
    let scn = fig5();
    let cubs: Vec<Aabb> =
        search_cuboids(&scn.objects, 60.0, scn.search.cuboid_mode, scn.search.cuboid_depth).iter().map(|c| c.bounds).collect();
    assert_eq!(cubs.len(), 16);
    let visited = vec![false; 16];
    // Sec. VII-B: N = 16, T = 10, |Psi| = 0 -> 1152.
    assert_eq!(paper_binary_count(16, 1, 10, 0), 1152);
    assert_eq!(paper_model(&scn, &[], &cubs, &visited), 1152);
    // With the object of interest as the one obstacle: + T |Psi| L = 60.
    let obstacle = [scn.objects[0].bounds.inflated(1.0)];
    assert_eq!(paper_model(&scn, &obstacle, &cubs, &visited), paper_binary_count(16, 1, 10, 1));
    assert_eq!(paper_binary_count(16, 1, 10, 1), 1212);
}

fn agent() -> AgentModel {
    AgentModel::new(1.0, 3.35, 0.2, 15.0, 20.0)
}

/// A feasible control sequence: random forces, clipped to the force and speed limits on the way.
fn feasible_rollout(m: &AgentModel, x0: &AgentState, raw: &[Vec3]) -> (Vec<Vec3>, Vec<AgentState>) {
    let mut x = *x0;
    let mut us = Vec::new();
    let mut xs = Vec::new();
    for u in raw {
        let u = m.clip_control(&x, u);
        x = m.step(&x, &u);
        us.push(u);
        xs.push(x);
    }
    (us, xs)
}

fn common_separating_face(o: &Aabb, a: &Vec3, b: &Vec3, margin: f64) -> bool {
    o.halfspaces().iter().any(|h| h.lhs(a) >= h.offset + margin && h.lhs(b) >= h.offset + margin)
}

/// Boxes given as (centre offset from `origin`, half extents).
fn boxes_around(origin: &Vec3, offsets: &[(Vec3, Vec3)]) -> Vec<Aabb> {
    offsets
        .iter()
        .map(|(c, half)| Aabb::new([0, 1, 2].map(|k| origin[k] + c[k] - half[k]), [0, 1, 2].map(|k| origin[k] + c[k] + half[k])))
        .collect()
}

/// Whether the path `x0 -> states` avoids `o` the way the model requires: each segment entirely
/// beyond one face (a segment may also pass a corner diagonally; the segment encoding excludes
/// that conservatively, so such obstacles are not a fair test).
fn path_keeps_a_face(o: &Aabb, x0: &AgentState, states: &[AgentState]) -> bool {
    let mut path = vec![x0.position];
    path.extend(states.iter().map(|s| s.position));
    path.windows(2).all(|w| common_separating_face(o, &w[0], &w[1], 2e-3))
}

fn vec3(lo: f64, hi: f64) -> impl Strategy<Value = Vec3> {
    [lo..hi, lo..hi, lo..hi]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, .. ProptestConfig::default() })]

    /// No cuboid entry or obstacle separation reachable by a feasible control sequence is pruned:
    /// every reachable position lies in its step's box, every (step, cuboid) entry of the rollout
    /// has its binary, and the rollout with binaries derived from it satisfies every row of the
    /// pruned, tightened model.
    #[test]
    fn pruning_never_removes_a_reachable_entry(
        v0 in vec3(-15.0, 15.0),
        raw in proptest::collection::vec(vec3(-40.0, 40.0), 8),
        cub_offsets in proptest::collection::vec((vec3(-60.0, 60.0), vec3(1.0, 30.0)), 1..12),
        obs_offsets in proptest::collection::vec((vec3(-80.0, 80.0), vec3(2.0, 40.0)), 0..4),
        aim_at_rollout in proptest::bool::ANY,
    ) {
        let m = agent();
        let x0 = AgentState { position: [0.0, 0.0, 500.0], velocity: v0 };
        let horizon = raw.len();
        let (controls, states) = feasible_rollout(&m, &x0, &raw);
        let reach = m.reachable_boxes(&x0, horizon);
        for (s, r) in states.iter().zip(&reach) {
            prop_assert!(r.contains(&s.position, 1e-9), "{:?} outside {:?}", s.position, r);
        }
        // Cuboids: random ones, and (half the time) some placed around the rollout's samples.
        let mut cuboids = boxes_around(&x0.position, &cub_offsets);
        if aim_at_rollout {
            for (i, s) in states.iter().enumerate().step_by(3) {
                let h = 0.5 + i as f64 * 0.1;
                cuboids.push(Aabb::new(s.position.map(|v| v - h), s.position.map(|v| v + h)));
            }
        }
        // Obstacles: random ones the rollout happens to avoid the way the model requires.
        let keep_out: Vec<Aabb> =
            boxes_around(&x0.position, &obs_offsets).into_iter().filter(|o| path_keeps_a_face(o, &x0, &states)).collect();
        let visited = vec![false; cuboids.len()];
        let pb = P2Problem {
            model: &m,
            x0,
            horizon,
            cuboids: &cuboids,
            visited: &visited,
            keep_out: &keep_out,
            bounds: Aabb::new([f64::NEG_INFINITY, f64::NEG_INFINITY, 0.0], [f64::INFINITY; 3]),
            target: [10.0, 10.0, 490.0],
            weights: [0.3, 0.001, 1.5],
            incumbent: None,
        };
        let opt = P2Options::default();
        prop_assert!(opt.prune);
        let model = P2Model::build(&pb, &opt);
        prop_assert!(!model.trivially_infeasible);
        for (tau, s) in states.iter().enumerate() {
            for (n, c) in cuboids.iter().enumerate() {
                if c.contains(&s.position, 0.0) {
                    prop_assert!(model.visit.iter().any(|&(t, k, _)| t == tau && k == n), "entry (step {tau}, cuboid {n}) pruned");
                }
            }
        }
        let start = model.start_vector(&pb, &opt, &controls);
        let violation = model.milp.max_violation(&start);
        prop_assert!(violation <= 1e-6, "feasible rollout violates the pruned model by {violation}: worst row {:?}", model.milp.worst_row(&start));
    }
}

/// Cases of `incumbent_boxes_keep_every_plan_at_least_as_good`.
const INCUMBENT_CASES: u32 = 200;

/// The incumbent boxes cut off no plan at least as good as the incumbent: of two feasible
/// rollouts, with the worse one's objective as the incumbent, both stay points of the smaller
/// model, with the objectives they had in the full one, with one pass and with four (whose boxes
/// lie inside the one-pass boxes). The target sits near the first plan, so the incumbent is tight
/// enough to shrink a box in about 40 % of the builds (measured: 154 of 404, 66 with fewer
/// binaries). The test counts the builds that shrank a box and those that lost binaries and
/// fails unless both happen often (at least a quarter, resp. a fiftieth, of the builds; over
/// 38 runs of 404 builds: 128 to 196 shrank, 30 to 80 lost binaries): a cut that never shrinks
/// anything would otherwise pass.
#[test]
fn incumbent_boxes_keep_every_plan_at_least_as_good() {
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
    let builds = AtomicUsize::new(0);
    let shrank = AtomicUsize::new(0);
    let fewer_binaries = AtomicUsize::new(0);
    proptest!(ProptestConfig { cases: INCUMBENT_CASES, ..ProptestConfig::default() }, |(
        v0 in vec3(-15.0, 15.0),
        raw_a in proptest::collection::vec(vec3(-40.0, 40.0), 8),
        raw_b in proptest::collection::vec(vec3(-40.0, 40.0), 8),
        cub_offsets in proptest::collection::vec((vec3(-60.0, 60.0), vec3(1.0, 30.0)), 1..12),
        obs_offsets in proptest::collection::vec((vec3(-80.0, 80.0), vec3(2.0, 40.0)), 0..4),
        target in vec3(-10.0, 10.0),
    )| {
        let m = agent();
        let x0 = AgentState { position: [0.0, 0.0, 500.0], velocity: v0 };
        let horizon = raw_a.len();
        let plans = [feasible_rollout(&m, &x0, &raw_a), feasible_rollout(&m, &x0, &raw_b)];
        let mut cuboids = boxes_around(&x0.position, &cub_offsets);
        // Some cuboids on the rollouts, so the rewards take part.
        for (_, states) in &plans {
            for s in states.iter().step_by(4) {
                cuboids.push(Aabb::new(s.position.map(|v| v - 1.0), s.position.map(|v| v + 1.0)));
            }
        }
        let keep_out: Vec<Aabb> = boxes_around(&x0.position, &obs_offsets)
            .into_iter()
            .filter(|o| plans.iter().all(|(_, states)| path_keeps_a_face(o, &x0, states)))
            .collect();
        let visited = vec![false; cuboids.len()];
        let mut pb = P2Problem {
            model: &m,
            x0,
            horizon,
            cuboids: &cuboids,
            visited: &visited,
            keep_out: &keep_out,
            bounds: Aabb::new([f64::NEG_INFINITY, f64::NEG_INFINITY, 0.0], [f64::INFINITY; 3]),
            // Near the first plan's middle sample, so its objective is a tight incumbent.
            target: [0, 1, 2].map(|k| plans[0].1[horizon / 2].position[k] + target[k]),
            weights: [0.3, 0.001, 1.5],
            incumbent: None,
        };
        let opt = P2Options::default();
        prop_assert!(opt.incumbent_prune);
        let full = P2Model::build(&pb, &opt);
        let objectives: Vec<f64> = plans
            .iter()
            .map(|(controls, _)| {
                let x = full.start_vector(&pb, &opt, controls);
                assert!(full.milp.max_violation(&x) <= 1e-6);
                full.milp.objective(&x)
            })
            .collect();
        pb.incumbent = Some(objectives[0].max(objectives[1]));
        let mut one_pass: Option<Vec<Aabb>> = None;
        for passes in [1, 4] {
            let opt = P2Options { incumbent_passes: passes, ..opt.clone() };
            let cut = P2Model::build(&pb, &opt);
            prop_assert!(!cut.trivially_infeasible);
            // The boxes shrink (or stay) and never lose a sample of either plan.
            for (tau, (c, r)) in cut.reach.iter().zip(&full.reach).enumerate() {
                prop_assert!((0..3).all(|k| c.min[k] >= r.min[k] && c.max[k] <= r.max[k]), "step {tau}: {c:?} outside {r:?}");
            }
            // More passes only tighten.
            if let Some(first) = &one_pass {
                for (tau, (c, r)) in cut.reach.iter().zip(first).enumerate() {
                    let inside = (0..3).all(|k| c.min[k] >= r.min[k] - 1e-9 && c.max[k] <= r.max[k] + 1e-9);
                    prop_assert!(inside, "step {tau}: 4 passes {c:?} outside 1 pass {r:?}");
                }
            } else {
                one_pass = Some(cut.reach.clone());
            }
            for ((controls, _), j) in plans.iter().zip(&objectives) {
                let x = cut.start_vector(&pb, &opt, controls);
                let violation = cut.milp.max_violation(&x);
                prop_assert!(violation <= 1e-6, "{passes} passes: a plan with objective {j} <= incumbent violates the cut model by {violation}: {:?}", cut.milp.worst_row(&x));
                let j_cut = cut.milp.objective(&x);
                prop_assert!((j_cut - j).abs() <= 1e-6 * (1.0 + j.abs()), "{passes} passes: objective {j} became {j_cut}");
            }
            builds.fetch_add(1, Relaxed);
            let smaller =
                cut.reach.iter().zip(&full.reach).any(|(c, r)| (0..3).any(|k| c.min[k] > r.min[k] + 1e-6 || c.max[k] < r.max[k] - 1e-6));
            if smaller {
                shrank.fetch_add(1, Relaxed);
            }
            if cut.num_binaries() < full.num_binaries() {
                fewer_binaries.fetch_add(1, Relaxed);
            }
        }
    });
    let (builds, shrank, fewer) = (builds.into_inner(), shrank.into_inner(), fewer_binaries.into_inner());
    eprintln!("incumbent boxes: {shrank} of {builds} builds shrank a box, {fewer} lost binaries");
    // At least: cases persisted in formulation.proptest-regressions run first, in addition.
    assert!(builds >= 2 * INCUMBENT_CASES as usize, "{builds} builds");
    assert!(4 * shrank >= builds, "only {shrank} of {builds} builds shrank any box");
    assert!(50 * fewer >= builds, "only {fewer} of {builds} builds lost a binary");
}

/// The cut is not empty talk: 25 m before one of fig5's cuboids, at rest, with the optimal plan
/// as the incumbent (what a good warm start gets close to), the model has fewer rows and
/// binaries, and HiGHS finds the same optimum in it.
#[test]
fn incumbent_boxes_shrink_fig5_and_keep_its_optimum() {
    let scn = fig5();
    let agent = scn.agent_model();
    let cubs: Vec<Aabb> =
        search_cuboids(&scn.objects, 60.0, scn.search.cuboid_mode, scn.search.cuboid_depth).iter().map(|c| c.bounds).collect();
    let visited = vec![false; cubs.len()];
    let keep_out = [scn.objects[0].bounds.inflated(scn.agent.safety_margin)];
    let target = cubs[0].centre();
    let away = [0, 1, 2].map(|k| target[k] - scn.objects[0].bounds.centre()[k]);
    let norm = away.iter().map(|d| d * d).sum::<f64>().sqrt();
    let x0 = AgentState { position: [0, 1, 2].map(|k| target[k] + 25.0 * away[k] / norm), velocity: [0.0; 3] };
    let mut pb = P2Problem {
        model: &agent,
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
    let opt = P2Options::default();
    let settings = planner::milp::SolverSettings { mip_rel_gap: 1e-9, mip_abs_gap: 1e-9, ..Default::default() };
    let full = P2Model::build(&pb, &opt);
    let a = planner::milp::solve(&full.milp, None, &settings);
    assert_eq!(a.status, planner::milp::SolveStatus::Optimal);
    let ja = full.milp.objective(&a.x);
    // The optimal plan as a start vector of the full model: the incumbent a warm start offers.
    let controls = full.controls(&a.x);
    let start = full.start_vector(&pb, &opt, &controls);
    assert!(full.milp.max_violation(&start) <= 1e-6);
    pb.incumbent = Some(full.milp.objective(&start));
    let cut = P2Model::build(&pb, &opt);
    let cut_start = cut.start_vector(&pb, &opt, &controls);
    assert!(cut.milp.max_violation(&cut_start) <= 1e-6);
    eprintln!("rows {} -> {}, binaries {} -> {}", full.milp.num_rows(), cut.milp.num_rows(), full.num_binaries(), cut.num_binaries());
    assert!(cut.milp.num_rows() < full.milp.num_rows(), "rows {} vs {}", cut.milp.num_rows(), full.milp.num_rows());
    assert!(cut.num_binaries() < full.num_binaries(), "binaries {} vs {}", cut.num_binaries(), full.num_binaries());
    let b = planner::milp::solve(&cut.milp, None, &settings);
    assert_eq!(b.status, planner::milp::SolveStatus::Optimal);
    let jb = cut.milp.objective(&b.x);
    assert!((ja - jb).abs() <= 1e-6 * (1.0 + ja.abs()), "optimum {ja} (full) vs {jb} (cut)");
}
