//! Optima of (P2) on fixed states of the paper's Fig. 5 and Fig. 6 worlds, solved to optimality
//! (no time limit, relative and absolute gap 0): the encodings that docs/formulation.md argues
//! are equivalent must have the same optimum.
//!
//! - `paper_and_compact_formulations_have_the_same_optimum_on_fig5` / `..._on_fig6`: the paper's
//!   encoding as written (unpruned, one blind big-M) against the compact one, pruned (the
//!   default) and unpruned.
//! - `incumbent_boxes_keep_the_optimum_on_fig6`: the compact, pruned model with and without the
//!   incumbent boxes, for a tight incumbent (the optimal plan itself) and a loose one (braking).
//!
//! The states are chosen so that rewards, keep-out boxes or both take part: next to a cuboid,
//! past an object's corner, before and beside fig6's wall, with some cuboids already visited.
//! Each solve takes well under a second at the scenarios' own horizons (T = 10 and 12).

use planner::milp::{solve, MilpSolution, SolveStatus, SolverSettings};
use planner::search::{Formulation, P2Model, P2Options, P2Problem};
use world::model::cuboids::search_cuboids;
use world::model::dynamics::AgentState;
use world::model::geometry::{Aabb, Vec3};
use world::scenario::Scenario;

fn load(name: &str) -> Scenario {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios").join(name);
    Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// To optimality: no time limit, gap 0 (HiGHS' defaults otherwise: one thread, fixed seed).
fn exact() -> SolverSettings {
    SolverSettings { time_limit_s: f64::INFINITY, mip_rel_gap: 0.0, mip_abs_gap: 0.0, ..Default::default() }
}

/// Agreement of two optima, in objective units: 1e-5 absolute plus 1e-8 relative.
///
/// Both models have the same objective *function* of the plan (see `formulations_agree`), so
/// only the solver's tolerances separate their optima. HiGHS accepts a binary within 1e-6 of an
/// integer; through the paper's one big-M (about 620 m for these worlds) that could in the worst
/// case let a "visited" sample lie ~6e-4 m outside its cuboid, moving a distance term
/// `(a/T) e` by up to ~0.03 * 2 * 1 m * 6e-4 m = 4e-5. In practice the optima are LP vertices
/// with integral binaries: measured differences are at most 3e-11 (deterministic: one thread,
/// fixed seed). 1e-5 is far above that and 100 times below the smallest reward that a broken
/// encoding could lose or add (fig6's `c = 0.001`).
fn agree(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-5 + 1e-8 * a.abs().max(b.abs())
}

/// One fixed state of a scenario: the measured state, the cuboid whose centroid is the distance
/// target `x*`, and the cuboids already visited.
struct Case {
    what: &'static str,
    position: Vec3,
    velocity: Vec3,
    target: usize,
    visited: &'static [usize],
}

/// The scenario's search cuboids, its keep-out boxes grown by the safety margin (objects and
/// obstacles), as the planner plans on them.
fn world(scn: &Scenario) -> (Vec<Aabb>, Vec<Aabb>) {
    let cubs = search_cuboids(&scn.objects, scn.camera.fov_deg, scn.search.cuboid_mode, scn.search.cuboid_depth);
    let keep_out = scn.keep_out_boxes().iter().map(|b| b.inflated(scn.agent.safety_margin)).collect();
    (cubs.iter().map(|c| c.bounds).collect(), keep_out)
}

fn solve_optimal(m: &P2Model, what: &str) -> (MilpSolution, f64) {
    assert!(!m.trivially_infeasible, "{what}: trivially infeasible");
    let s = solve(&m.milp, None, &exact());
    assert_eq!(s.status, SolveStatus::Optimal, "{what}: not solved to optimality");
    let j = m.milp.objective(&s.x);
    (s, j)
}

/// The paper's encoding and the compact one (pruned and unpruned) on each case: same cuboids
/// (the scenario's, `guaranteed` mode), same keep-out boxes, same horizon, weights and target.
///
/// What is compared is `Milp::objective` of each optimum, i.e. the reported (mission_objective):
/// both encodings build the same dynamics and limits, and the same tangent-plane epigraphs of the
/// squares at the same points (the points depend on the clipped reachable boxes, which are built
/// the same way with and without pruning), so the distance and control terms are the same
/// function of the plan; the reward is `-c` per unvisited cuboid the plan enters in both. The
/// paper's (P2_4) as printed also credits `c` for every visited cuboid; that constant is in the
/// paper model's `objective_offset` (removed), so the objectives are directly comparable. The
/// optimal *plans* may differ (ties: entering a cuboid at any step of a plan that then stays in it
/// earns the same), so only the values are compared.
fn formulations_agree(scn: &Scenario, cases: &[Case]) {
    let agent = scn.agent_model();
    let (cubs, keep_out) = world(scn);
    let mut report = Vec::new();
    for c in cases {
        let mut visited = vec![false; cubs.len()];
        for &n in c.visited {
            visited[n] = true;
        }
        let pb = P2Problem {
            model: &agent,
            x0: AgentState { position: c.position, velocity: c.velocity },
            horizon: scn.search.horizon,
            cuboids: &cubs,
            visited: &visited,
            keep_out: &keep_out,
            bounds: scn.bounds,
            target: cubs[c.target].centre(),
            weights: scn.search.weights,
            incumbent: None,
        };
        let paper = P2Model::build(&pb, &P2Options { formulation: Formulation::Paper, prune: false, ..Default::default() });
        let (_, j_paper) = solve_optimal(&paper, &format!("{} / {}: paper", scn.name, c.what));
        for prune in [true, false] {
            let opt = P2Options { formulation: Formulation::Compact, prune, ..Default::default() };
            let compact = P2Model::build(&pb, &opt);
            assert!(compact.num_binaries() < paper.num_binaries());
            let (_, j) = solve_optimal(&compact, &format!("{} / {}: compact, prune {prune}", scn.name, c.what));
            report.push(format!("{}: paper {j_paper:.9}, compact (prune {prune}) {j:.9}, diff {:.1e}", c.what, (j - j_paper).abs()));
            assert!(agree(j_paper, j), "{} / {}: paper optimum {j_paper} vs compact (prune {prune}) {j}", scn.name, c.what);
        }
    }
    eprintln!("{}:\n  {}", scn.name, report.join("\n  "));
}

#[test]
fn paper_and_compact_formulations_have_the_same_optimum_on_fig5() {
    // fig5 cuboids: 0-3 on -x (x 196..198), 4-7 on +y, 8-11 on +x, 12-15 on -y; the object's
    // keep-out box is [224, 179, 0] .. [286, 241, 61].
    let cases = [
        Case { what: "23 m before cuboid 0, closing", position: [170.0, 195.0, 15.0], velocity: [5.0, 0.0, 0.0], target: 0, visited: &[] },
        Case {
            what: "past the -x/+y corner, -x visited",
            position: [205.0, 255.0, 20.0],
            velocity: [0.0, 10.0, 0.0],
            target: 4,
            visited: &[0, 1, 2, 3],
        },
        Case {
            what: "past the +y/+x corner, 8 visited",
            position: [300.0, 262.0, 44.0],
            velocity: [8.0, -6.0, 0.0],
            target: 9,
            visited: &[0, 1, 2, 3, 4, 5, 6, 7],
        },
        Case {
            what: "in cuboid 12, heading for 14",
            position: [240.0, 152.0, 15.0],
            velocity: [6.0, 0.0, 0.0],
            target: 14,
            visited: &[12],
        },
    ];
    formulations_agree(&load("paper-fig5.toml"), &cases);
}

#[test]
fn paper_and_compact_formulations_have_the_same_optimum_on_fig6() {
    // fig6 cuboids: 0-3 around the first cube (d = 53 m), 4-19 around the second (12-15 on its
    // +x face, x 177..179); the wall's keep-out box is [224, 9, 0] .. [256, 391, 64].
    let cases = [
        Case { what: "at the start, at rest", position: [460.0, 140.0, 10.0], velocity: [0.0; 3], target: 2, visited: &[] },
        Case { what: "rounding the first cube", position: [430.0, 200.0, 30.0], velocity: [-5.0, 10.0, 0.0], target: 1, visited: &[2] },
        Case { what: "before the wall", position: [280.0, 140.0, 30.0], velocity: [-10.0, 0.0, 0.0], target: 14, visited: &[0, 1, 2, 3] },
        Case { what: "past the wall", position: [200.0, 150.0, 20.0], velocity: [-10.0, 0.0, 0.0], target: 14, visited: &[0, 1, 2, 3] },
    ];
    formulations_agree(&load("paper-fig6.toml"), &cases);
}

/// The incumbent boxes (`P2Problem::incumbent`, compact and pruned) remove no optimum on fig6:
/// for each state the model without them and the model cut with (a) the optimal plan's own
/// objective (the tightest valid incumbent, what a good warm start approaches) and (b) the
/// objective of braking at full force every step (a loose one), both solved to optimality, have
/// the same optimum (same tolerance as above; measured: equal to 1e-9). The cut must also shrink
/// the model on most of these solves, or the test would show nothing (measured: 7 of 9).
///
/// Before the wall the optimal plan grazes the wall's grown face at exactly the margin, and
/// `start_vector` cannot re-derive it (see `an_optimal_plan_on_a_keep_out_margin_is_a_feasible_start`);
/// there only braking is used as the incumbent.
#[test]
fn incumbent_boxes_keep_the_optimum_on_fig6() {
    let scn = load("paper-fig6.toml");
    let agent = scn.agent_model();
    let (cubs, keep_out) = world(&scn);
    let states: [(&str, Vec3, Vec3, usize, &[usize]); 5] = [
        ("at the start, at rest", [460.0, 140.0, 10.0], [0.0; 3], 2, &[]),
        ("25 m before cuboid 2", [479.0, 140.0, 30.0], [-3.0, 0.0, 0.0], 2, &[]),
        ("rounding the first cube", [430.0, 200.0, 30.0], [-5.0, 10.0, 0.0], 1, &[2]),
        ("before the wall", [280.0, 140.0, 30.0], [-10.0, 0.0, 0.0], 14, &[0, 1, 2, 3]),
        ("past the wall", [200.0, 150.0, 20.0], [-10.0, 0.0, 0.0], 14, &[0, 1, 2, 3]),
    ];
    let opt = P2Options::default();
    assert!(opt.incumbent_prune && opt.prune && opt.formulation == Formulation::Compact);
    let mut shrank = 0;
    let mut report = Vec::new();
    for (what, position, velocity, target, done) in states {
        let mut visited = vec![false; cubs.len()];
        for &n in done {
            visited[n] = true;
        }
        let x0 = AgentState { position, velocity };
        let mut pb = P2Problem {
            model: &agent,
            x0,
            horizon: scn.search.horizon,
            cuboids: &cubs,
            visited: &visited,
            keep_out: &keep_out,
            bounds: scn.bounds,
            target: cubs[target].centre(),
            weights: scn.search.weights,
            incumbent: None,
        };
        let full = P2Model::build(&pb, &opt);
        let (sol, j_full) = solve_optimal(&full, what);
        // The incumbents, as a warm start offers them: a plan rolled out, checked against every
        // row of the full model, its objective there.
        let optimal_plan = full.controls(&sol.x);
        let mut braking = Vec::new();
        let mut x = x0;
        for _ in 0..scn.search.horizon {
            let u = agent.braking_control(&x);
            x = agent.step(&x, &u);
            braking.push(u);
        }
        let mut used = 0;
        for (kind, controls) in [("optimal plan", &optimal_plan), ("braking", &braking)] {
            let start = full.start_vector(&pb, &opt, controls);
            if full.milp.max_violation(&start) > 1e-7 {
                report.push(format!("{what}: {kind} is no feasible start, not used"));
                continue;
            }
            used += 1;
            let j0 = full.milp.objective(&start);
            assert!(j0 >= j_full - 1e-6, "{what}: {kind} ({j0}) better than the optimum ({j_full})");
            pb.incumbent = Some(j0);
            let cut = P2Model::build(&pb, &opt);
            pb.incumbent = None;
            let (_, j_cut) = solve_optimal(&cut, &format!("{what}: cut by {kind}"));
            let smaller = cut.num_binaries() < full.num_binaries() || cut.milp.num_rows() < full.milp.num_rows();
            shrank += smaller as usize;
            report.push(format!(
                "{what}: incumbent {kind} {j0:.6}: rows {} -> {}, binaries {} -> {}, optimum {j_full:.9} -> {j_cut:.9}",
                full.milp.num_rows(),
                cut.milp.num_rows(),
                full.num_binaries(),
                cut.num_binaries()
            ));
            assert!(agree(j_full, j_cut), "{what}: optimum {j_full} without the incumbent boxes, {j_cut} with those of {kind} ({j0})");
        }
        // The optimal plan is always a feasible start (it is a point of the model, re-derived).
        assert!(used >= 1, "{what}: no incumbent could be used");
    }
    eprintln!("incumbent boxes on fig6:\n  {}", report.join("\n  "));
    assert!(shrank >= 5, "the incumbent boxes shrank the model in only {shrank} solves");
}

/// Known bug (ignored until fixed in `search/formulation.rs`, which this branch does not edit):
/// an optimal plan whose sample lies exactly on a keep-out face plus the strict margin (an LP
/// vertex, what HiGHS returns whenever an obstacle is active) is not re-derived as a start of
/// the same model. `start_vector` only picks a separating face when the sample is beyond it by
/// `strict_margin + 1e-7`, while the rows ask for `strict_margin` and `max_violation` tolerates
/// 1e-7; so no face is picked, `sum_l s_l >= 1` is violated by 1 and the start is refused. In the
/// MPC that refuses the shifted previous plan (and with it the incumbent boxes) on ticks where
/// the plan hugs an obstacle. fig6, before the wall: the optimum passes x = 256.001 (the wall's
/// grown +x face, 256, plus 1e-3) at steps 2 and 4 (rollout 256.00099999999986) and z = 64.001
/// at step 7.
#[test]
fn an_optimal_plan_on_a_keep_out_margin_is_a_feasible_start() {
    let scn = load("paper-fig6.toml");
    let agent = scn.agent_model();
    let (cubs, keep_out) = world(&scn);
    let visited: Vec<bool> = (0..cubs.len()).map(|n| n < 4).collect();
    let pb = P2Problem {
        model: &agent,
        x0: AgentState { position: [280.0, 140.0, 30.0], velocity: [-10.0, 0.0, 0.0] },
        horizon: scn.search.horizon,
        cuboids: &cubs,
        visited: &visited,
        keep_out: &keep_out,
        bounds: scn.bounds,
        target: cubs[14].centre(),
        weights: scn.search.weights,
        incumbent: None,
    };
    let opt = P2Options::default();
    let full = P2Model::build(&pb, &opt);
    let (sol, j) = solve_optimal(&full, "before the wall");
    let start = full.start_vector(&pb, &opt, &full.controls(&sol.x));
    let violation = full.milp.max_violation(&start);
    assert!(violation <= 1e-7, "the optimum ({j}) re-derived violates its own model by {violation}: {:?}", full.milp.worst_row(&start));
}
