//! Closed loop in one process: assessment (P1) if the scenario has one, then search (P2) until
//! every cuboid is visited or `max_steps`. The plant is the paper's model itself.

use std::time::Instant;

use serde::Serialize;

use crate::assessment::{plan_assessment, plan_assessment_avoiding, AssessmentPlan};
use crate::milp::SolverSettings;
use crate::model::cuboids::{coverage, search_cuboids, SearchCuboid};
use crate::model::dynamics::AgentState;
use crate::model::geometry::{Aabb, Vec3};
use crate::report::{FlightLog, TickRecord};
use crate::scenario::Scenario;
use crate::search::{Formulation, Mpc, MpcSettings, P2Options, PlanSource};

/// Run options (the `simulate` command-line flags).
#[derive(Clone, Debug)]
pub struct SimOptions {
    pub formulation: Formulation,
    pub prune: bool,
    pub warm_start: bool,
    /// Offer a straight pursuit of the target as a second warm-start candidate.
    pub pursuit_start: bool,
    /// Bound positions to where a plan can beat the warm start, before building (see
    /// `P2Options::incumbent_prune`).
    pub incumbent_prune: bool,
    /// Passes of the incumbent boxes (`P2Options::incumbent_passes`).
    pub incumbent_passes: usize,
    /// Keep segments between samples out of obstacles (default) or only samples (paper).
    pub segment_avoidance: bool,
    /// Print progress to stderr.
    pub progress: bool,
    /// Override of the scenario's `max_steps`.
    pub max_steps: Option<usize>,
    /// HiGHS settings of the P2 solves (time limit from the scenario unless overridden).
    pub solver: Option<SolverSettings>,
    /// Extra HiGHS options for the P2 solves, applied after the profile's.
    pub highs_options: Vec<(String, crate::milp::OptionValue)>,
    /// Base HiGHS settings of the P2 solves.
    pub solver_profile: crate::milp::SolverProfile,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            formulation: Formulation::Compact,
            prune: true,
            warm_start: true,
            pursuit_start: true,
            incumbent_prune: true,
            incumbent_passes: 1,
            segment_avoidance: true,
            progress: false,
            max_steps: None,
            solver: None,
            highs_options: Vec::new(),
            solver_profile: crate::milp::SolverProfile::RealTime,
        }
    }
}

#[derive(Clone, Copy, Debug, Serialize, Default)]
pub struct Percentiles {
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
}

impl Percentiles {
    pub fn of(values: &[f64]) -> Self {
        if values.is_empty() {
            return Self::default();
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        Self { p50: percentile(&v, 0.5), p99: percentile(&v, 0.99), max: *v.last().unwrap_or(&0.0) }
    }
}

/// Nearest-rank percentile of sorted values.
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1]
}

#[derive(Clone, Copy, Debug, Serialize, Default)]
pub struct BinaryStats {
    pub max: usize,
    pub mean: f64,
}

/// The summary JSON (the pipeline writes the same fields).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub scenario: String,
    /// "complete", "incomplete" or "aborted".
    pub status: String,
    pub reason: Option<String>,
    pub formulation: Formulation,
    pub prune: bool,
    pub warm_start: bool,
    pub assessment_steps: usize,
    pub search_steps: usize,
    pub cuboids_total: usize,
    pub cuboids_visited: usize,
    /// Fraction of the searched face area imaged from samples inside cuboids.
    pub coverage: f64,
    /// Minimum distance of the flown polyline to any obstacle or object box [m].
    pub min_clearance_m: f64,
    /// Search ticks: guidance + model build + solve wall time [ms].
    pub tick_ms: Percentiles,
    pub binaries: BinaryStats,
    pub fallbacks: usize,
    pub warm_start_accepted: usize,
    /// Largest bound on the objective error of the linearised squares over all ticks.
    pub objective_error_bound: f64,
    pub assessment: Option<AssessmentSummary>,
    /// Cuboids that could not be searched, each with the reason.
    pub unreachable: Vec<UnreachableCuboid>,
}

#[derive(Clone, Debug, Serialize)]
pub struct UnreachableCuboid {
    pub cuboid: usize,
    pub object: usize,
    pub face: &'static str,
    pub reason: String,
}

/// Names of the boxes of [`grown_keep_out`], in its order, for messages.
pub fn keep_out_labels(scn: &Scenario) -> Vec<String> {
    (0..scn.obstacles.len()).map(|i| format!("obstacle[{i}]")).chain((0..scn.objects.len()).map(|i| format!("object[{i}]"))).collect()
}

/// The unreachable list of `mpc` with object and face names.
pub fn unreachable_report(mpc: &Mpc, cuboids: &[SearchCuboid]) -> Vec<UnreachableCuboid> {
    mpc.unreachable()
        .into_iter()
        .map(|(n, reason)| UnreachableCuboid { cuboid: n, object: cuboids[n].object, face: cuboids[n].face.name(), reason })
        .collect()
}

#[derive(Clone, Debug, Serialize)]
pub struct AssessmentSummary {
    pub status: String,
    pub visit_times: Vec<usize>,
    pub visit_l1_m: Vec<f64>,
    pub objective: f64,
    pub mip_gap: f64,
    pub solve_ms: f64,
    pub nodes: i64,
    pub binaries: usize,
}

/// Everything a run produced.
pub struct SimResult {
    pub summary: Summary,
    pub ticks: Vec<TickRecord>,
    pub cuboids: Vec<SearchCuboid>,
    pub visited: Vec<bool>,
    pub assessment: Option<AssessmentPlan>,
    pub log: FlightLog,
    /// Per search tick: where the time went (for benchmarks).
    pub tick_stats: Vec<TickStats>,
}

/// Timing and size of one search tick.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct TickStats {
    pub guidance_ms: f64,
    pub build_ms: f64,
    pub solve_ms: f64,
    pub nodes: i64,
    pub binaries: usize,
    pub warm_start_accepted: bool,
}

/// Boxes the agent must keep out of, grown by the safety margin.
pub fn grown_keep_out(scn: &Scenario) -> Vec<Aabb> {
    scn.keep_out_boxes().iter().map(|b| b.inflated(scn.agent.safety_margin)).collect()
}

/// A finite box around everything in the scenario, for the guidance grid.
pub fn guidance_area(scn: &Scenario, cuboids: &[SearchCuboid]) -> Aabb {
    let mut lo = scn.agent.start;
    let mut hi = scn.agent.start;
    let boxes = scn.keep_out_boxes();
    for b in boxes.iter().chain(cuboids.iter().map(|c| &c.bounds)) {
        for k in 0..3 {
            lo[k] = lo[k].min(b.min[k]);
            hi[k] = hi[k].max(b.max[k]);
        }
    }
    let mut area = Aabb::new(lo.map(|v| v - 60.0), hi.map(|v| v + 60.0));
    for k in 0..3 {
        area.min[k] = area.min[k].max(scn.bounds.min[k]);
        area.max[k] = area.max[k].min(scn.bounds.max[k]);
    }
    area
}

/// Absolute MIP gap of a P2 tick: stop once the incumbent is within this of the bound.
///
/// With visit rewards that matter (`c >= 0.01`), half the reward `c` of one cuboid, at most 1.0:
/// no visit is given up for the gap's sake, and 1.0 objective units is far below the linearisation
/// error of the squares far from the target (`objective_error_bound`). With negligible rewards
/// (the paper's fig6 weights, `c = 0.001`) only the distance term steers, and the gap is
/// `a * 1 m^2`: a plan within 1 m^2 of the optimum's averaged squared distance to the target. (It
/// was 1.0 there too; measured on paper-fig6, 1.0 took 136 steps against the paper model's 128,
/// `a * 1 m^2 = 0.3` takes 127; see docs/performance.md, rung 6.)
pub fn real_time_abs_gap(weights: [f64; 3]) -> f64 {
    let [a, _, c] = weights;
    if c >= 0.01 {
        (0.5 * c).min(1.0)
    } else {
        (a * 1.0).clamp(1e-6, 1.0)
    }
}

pub fn mpc_settings(scn: &Scenario, opt: &SimOptions) -> MpcSettings {
    let mut solver = opt.solver.clone().unwrap_or_else(|| opt.solver_profile.settings());
    if opt.solver.is_none() {
        solver.time_limit_s = scn.search.time_limit_s;
        if opt.solver_profile == crate::milp::SolverProfile::RealTime {
            solver.mip_abs_gap = real_time_abs_gap(scn.search.weights);
        }
    }
    solver.extra.extend(opt.highs_options.iter().cloned());
    MpcSettings {
        horizon: scn.search.horizon,
        weights: scn.search.weights,
        p2: P2Options {
            formulation: opt.formulation,
            prune: opt.prune,
            segment_avoidance: opt.segment_avoidance,
            incumbent_prune: opt.incumbent_prune,
            incumbent_passes: opt.incumbent_passes,
            ..Default::default()
        },
        warm_start: opt.warm_start,
        pursuit_start: opt.pursuit_start,
        solver,
        guidance_cell: 5.0,
        stall_ticks: 60,
    }
}

/// Minimum signed distance from the polyline `start, positions...` to the boxes [m].
pub fn min_clearance(start: &Vec3, positions: &[Vec3], boxes: &[Aabb]) -> f64 {
    let mut best = f64::INFINITY;
    let mut prev = *start;
    for b in boxes {
        best = best.min(b.signed_distance(start));
    }
    for p in positions {
        for b in boxes {
            best = best.min(b.segment_signed_distance(&prev, p));
        }
        prev = *p;
    }
    best
}

pub fn simulate(scn: &Scenario, opt: &SimOptions) -> SimResult {
    let agent = scn.agent_model();
    let mut x = AgentState { position: scn.agent.start, velocity: scn.agent.start_velocity };
    let mut ticks = Vec::new();
    let mut positions = Vec::new();
    let mut phases = Vec::new();
    let mut step = 0;

    // Assessment phase (P1), open loop: the plan is executed up to its last waypoint visit.
    let mut assessment = None;
    if let Some(asm) = &scn.assessment {
        let waypoints = scn.assessment_waypoints();
        let solver = crate::assessment::solver_settings(asm);
        if opt.progress {
            eprintln!("[assessment] solving P1: {} waypoints, T = {} ...", waypoints.len(), asm.horizon);
        }
        // The paper's P1 ignores obstacles; by default P1 keeps clear of them (lazily added rows).
        let plan = match opt.formulation {
            Formulation::Paper => plan_assessment(&agent, &x, &waypoints, asm.horizon, &scn.bounds, &solver),
            Formulation::Compact => {
                plan_assessment_avoiding(&agent, &x, &waypoints, asm.horizon, &scn.bounds, &grown_keep_out(scn), &solver)
            }
        };
        if opt.progress {
            eprintln!(
                "[assessment] {} in {:.0} ms ({} solve(s), {} avoidance pairs, collision-free: {}), objective {:.3}, gap {:.4}, visit L1 {:?}",
                plan.status.as_str(),
                plan.solve_ms,
                plan.solves,
                plan.avoided_pairs,
                plan.collision_free.map_or("not checked (paper P1)", |c| if c { "yes" } else { "NO" }),
                plan.objective,
                plan.mip_gap,
                plan.visit_l1.iter().map(|v| (v * 100.0).round() / 100.0).collect::<Vec<_>>()
            );
        }
        let last = plan.visit_times.iter().copied().max().unwrap_or(0);
        for (t, u) in plan.controls.iter().take(last).enumerate() {
            x = agent.step(&x, u);
            positions.push(x.position);
            phases.push("assessment");
            ticks.push(TickRecord {
                step,
                phase: "assessment",
                position: x.position,
                velocity: x.velocity,
                control: *u,
                visited: 0,
                tick_ms: if t == 0 { plan.build_ms + plan.solve_ms } else { 0.0 },
                binaries: plan.binaries,
                status: plan.status.as_str().to_string(),
                warm_start_accepted: false,
                nodes: plan.nodes,
            });
            step += 1;
        }
        assessment = Some(plan);
    }
    let assessment_steps = step;

    // Search phase (P2), closed loop.
    let cuboids = search_cuboids(&scn.objects, scn.camera.fov_deg, scn.search.cuboid_mode, scn.search.cuboid_depth);
    let settings = mpc_settings(scn, opt);
    let mut mpc = Mpc::new(
        agent,
        settings,
        cuboids.iter().map(|c| c.bounds).collect(),
        grown_keep_out(scn),
        scn.bounds,
        guidance_area(scn, &cuboids),
    );
    mpc.set_keep_out_labels(keep_out_labels(scn));
    let max_steps = opt.max_steps.unwrap_or(scn.search.max_steps);
    let mut tick_ms = Vec::new();
    let mut tick_stats = Vec::new();
    let mut binaries = Vec::new();
    let (mut fallbacks, mut accepted, mut err_bound) = (0, 0, 0.0_f64);
    let mut last_plan = Vec::new();
    let wall = Instant::now();
    mpc.observe(&x);
    let mut search_steps = 0;
    while !mpc.is_done() && search_steps < max_steps {
        let plan = mpc.step(&x);
        if plan.source == PlanSource::Done {
            break;
        }
        let u = plan.controls[0];
        x = agent.step(&x, &u);
        mpc.observe(&x);
        tick_ms.push(plan.tick_ms());
        tick_stats.push(TickStats {
            guidance_ms: plan.guidance_ms,
            build_ms: plan.build_ms,
            solve_ms: plan.solve_ms,
            nodes: plan.nodes,
            binaries: plan.binaries,
            warm_start_accepted: plan.warm_start_accepted,
        });
        binaries.push(plan.binaries as f64);
        fallbacks += plan.source.is_fallback() as usize;
        accepted += plan.warm_start_accepted as usize;
        err_bound = err_bound.max(plan.objective_error_bound);
        last_plan = plan.states.iter().map(|s| s.position).collect();
        positions.push(x.position);
        phases.push("search");
        ticks.push(TickRecord {
            step,
            phase: "search",
            position: x.position,
            velocity: x.velocity,
            control: u,
            visited: mpc.visited_count(),
            tick_ms: plan.tick_ms(),
            binaries: plan.binaries,
            status: plan.source.as_str().to_string(),
            warm_start_accepted: plan.warm_start_accepted,
            nodes: plan.nodes,
        });
        step += 1;
        search_steps += 1;
        if opt.progress && (search_steps % 10 == 0 || mpc.is_done()) {
            eprintln!(
                "[search] step {search_steps:>4}/{max_steps}  visited {:>3}/{}  tick {:>7.1} ms  binaries {:>4}  {}  ({:.1} s)",
                mpc.visited_count(),
                cuboids.len(),
                plan.tick_ms(),
                plan.binaries,
                plan.source.as_str(),
                wall.elapsed().as_secs_f64()
            );
        }
    }
    let visited = mpc.visited().to_vec();
    let search_positions: Vec<Vec3> = positions.iter().zip(&phases).filter(|(_, ph)| **ph == "search").map(|(p, _)| *p).collect();
    let mut imaged = vec![scn.agent.start];
    imaged.extend(search_positions.iter().copied());
    let cov = coverage(&scn.objects, &cuboids, scn.camera.fov_deg, &imaged);
    let clearance = min_clearance(&scn.agent.start, &positions, &scn.keep_out_boxes());
    let unreachable = unreachable_report(&mpc, &cuboids);
    let done = visited.iter().all(|v| *v);
    let bin_max = binaries.iter().fold(0.0_f64, |a, b| a.max(*b)) as usize;
    let bin_mean = if binaries.is_empty() { 0.0 } else { binaries.iter().sum::<f64>() / binaries.len() as f64 };
    let summary = Summary {
        scenario: scn.name.clone(),
        status: if done { "complete" } else { "incomplete" }.into(),
        reason: (!done).then(|| {
            let seen = visited.iter().filter(|v| **v).count();
            if unreachable.is_empty() {
                format!("max_steps {max_steps} reached with {seen} of {} cuboids visited", visited.len())
            } else {
                let list: Vec<String> =
                    unreachable.iter().map(|u| format!("cuboid {} (object[{}] {}): {}", u.cuboid, u.object, u.face, u.reason)).collect();
                format!("{seen} of {} cuboids visited; {} unreachable: {}", visited.len(), unreachable.len(), list.join("; "))
            }
        }),
        formulation: opt.formulation,
        prune: opt.prune,
        warm_start: opt.warm_start,
        assessment_steps,
        search_steps,
        cuboids_total: cuboids.len(),
        cuboids_visited: visited.iter().filter(|v| **v).count(),
        coverage: cov.fraction,
        min_clearance_m: clearance,
        tick_ms: Percentiles::of(&tick_ms),
        binaries: BinaryStats { max: bin_max, mean: bin_mean },
        fallbacks,
        warm_start_accepted: accepted,
        objective_error_bound: err_bound,
        assessment: assessment.as_ref().map(|a: &AssessmentPlan| AssessmentSummary {
            status: a.status.as_str().into(),
            visit_times: a.visit_times.clone(),
            visit_l1_m: a.visit_l1.clone(),
            objective: a.objective,
            mip_gap: a.mip_gap,
            solve_ms: a.solve_ms,
            nodes: a.nodes,
            binaries: a.binaries,
        }),
        unreachable,
    };
    let log = FlightLog {
        scenario: scn.name.clone(),
        bounds: Some(scn.bounds),
        objects: scn.objects.iter().map(|o| o.bounds).collect(),
        obstacles: scn.obstacles.clone(),
        cuboids: cuboids.iter().zip(&visited).map(|(c, v)| (c.bounds, *v)).collect(),
        start: scn.agent.start,
        positions,
        phases,
        waypoints: if scn.assessment.is_some() { scn.assessment_waypoints() } else { Vec::new() },
        last_plan,
    };
    SimResult { summary, ticks, cuboids, visited, assessment, log, tick_stats }
}
