//! `planner simulate`: the mission's closed loop in one process. The plant is the paper's model;
//! the map comes from the mapping stand-in (whole at the start, or revealed within
//! `PlannerOptions::sensing_range` as in the pipeline); every decision and the summary are the
//! mission core's ([`crate::mission`]), the same code the pipeline's planner runs.

use std::time::Instant;

use serde::Serialize;

use crate::assessment::AssessmentPlan;
use crate::mission::summary::{p1_summary, summarize, FlownPath, PlannerFacts, Summary, UnreachableCuboid};
use crate::mission::{Job, MissionCore, Outcome, PlannerOptions, Worker, WorkerHooks};
use crate::report::{FlightLog, TickRecord};
use interfaces::{FallbackCause, Phase};
use world::model::cuboids::{scenario_cuboids, SearchCuboid};
use world::model::dynamics::AgentState;
use world::reveal::MapReveal;
use world::scenario::Scenario;

/// Everything a run produced.
pub struct SimResult {
    pub summary: Summary,
    pub ticks: Vec<TickRecord>,
    /// The ground truth's search cuboids.
    pub cuboids: Vec<SearchCuboid>,
    /// Per cuboid of `cuboids`: the flown path passed through it.
    pub visited: Vec<bool>,
    pub assessment: Option<AssessmentPlan>,
    pub log: FlightLog,
    /// Per search solve: where the time went (for benchmarks).
    pub tick_stats: Vec<TickStats>,
}

/// Timing and size of one search solve.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct TickStats {
    pub guidance_ms: f64,
    pub build_ms: f64,
    pub solve_ms: f64,
    pub nodes: i64,
    pub binaries: usize,
    pub warm_start_accepted: bool,
    /// The exact (mission_objective) of the MILP's solution and of the plan (QP polish) [NaN: none].
    pub exact_objective_milp: f64,
    pub exact_objective: f64,
    pub polish_ms: f64,
}

/// Runs the mission on `scn`; `progress` prints a line every 10 search steps.
pub fn simulate(scn: &Scenario, opt: &PlannerOptions, progress: bool) -> SimResult {
    let agent = scn.agent_model();
    let mut core = MissionCore::new(scn.clone(), opt.clone());
    let mut worker = Worker::new(scn.clone(), opt.clone(), WorkerHooks::default());
    let mut reveal = MapReveal::new(scn, opt.sensing_range);
    let time_limit_s = opt.mpc_settings(scn).solver.time_limit_s;
    let mut x = AgentState { position: scn.agent.start, velocity: scn.agent.start_velocity };
    let mut ticks = Vec::new();
    let mut tick_stats = Vec::new();
    let mut path = FlownPath { dt: agent.dt, start: x.position, ..Default::default() };
    let mut facts = PlannerFacts::default();
    let mut last_plan = Vec::new();
    let wall = Instant::now();
    // A mission that cannot end otherwise (P1 re-planned for ever) ends here.
    let step_cap = opt.max_steps(scn) + scn.assessment.as_ref().map_or(0, |a| 4 * a.horizon) + 100;
    let mut run = |core: &mut MissionCore, step_limit: Option<f64>, stats: &mut Vec<TickStats>| {
        let mut answer = None;
        while let Some(job) = core.next_job(step_limit) {
            let assess = matches!(job, Job::Assess(_));
            let Some(outcome) = worker.run(job) else { break };
            if let Outcome::Stepped { plan, .. } = &outcome {
                stats.push(TickStats {
                    guidance_ms: plan.guidance_ms,
                    build_ms: plan.build_ms,
                    solve_ms: plan.solve_ms,
                    nodes: plan.nodes,
                    binaries: plan.binaries,
                    warm_start_accepted: plan.warm_start_accepted,
                    exact_objective_milp: plan.exact_objective_milp,
                    exact_objective: plan.exact_objective,
                    polish_ms: plan.polish_ms,
                });
            }
            if let (true, Outcome::Assessed { plan, .. }) = (assess && progress, &outcome) {
                eprintln!(
                    "[assessment] P1 {} in {:.0} ms ({} solve(s), {} avoidance pairs), objective {:.3}, visit L1 {:?}",
                    plan.status.as_str(),
                    plan.solve_ms,
                    plan.solves,
                    plan.avoided_pairs,
                    plan.objective,
                    plan.visit_l1.iter().map(|v| (v * 100.0).round() / 100.0).collect::<Vec<_>>()
                );
            }
            if let Some(c) = core.on_outcome(outcome) {
                answer = Some(c);
            }
        }
        answer
    };
    for sequence in 0..step_cap as u64 {
        if let Some(map) = reveal.update(&x.position) {
            core.on_map(&map);
        }
        // A new map's model and P1 re-plans first: in one process they take no simulated time.
        run(&mut core, None, &mut tick_stats);
        let now = core.on_state(sequence, x);
        let solved = run(&mut core, Some(time_limit_s), &mut tick_stats);
        if core.is_done() {
            break;
        }
        let cmd = match now.or(solved) {
            Some(c) => c,
            None => core.fallback(sequence, &x, FallbackCause::SolverBusy),
        };
        let u = cmd.trajectory.controls[0];
        x = agent.step(&x, &u);
        let search = cmd.phase == Phase::Search;
        path.positions.push(x.position);
        path.search.push(search);
        if search {
            facts.search_steps += 1;
        } else {
            facts.assessment_steps += 1;
        }
        if cmd.status.is_fallback() && search {
            facts.fallbacks += 1;
        }
        if let (Some(info), true) = (cmd.solve, search) {
            facts.tick_ms.push(info.tick_ms);
            facts.binaries.push(info.binaries);
            facts.warm_start_accepted += info.warm_start_accepted as usize;
            facts.objective_error_bound = facts.objective_error_bound.max(info.objective_error_bound);
        }
        last_plan = cmd.trajectory.states[..cmd.trajectory.len].iter().map(|s| s.position).collect();
        ticks.push(TickRecord {
            step: ticks.len(),
            phase: if search { Phase::Search } else { Phase::Assessment },
            position: x.position,
            velocity: x.velocity,
            control: u,
            visited: core.visits().count(),
            tick_ms: cmd.solve.map_or(0.0, |s| s.tick_ms),
            binaries: cmd.solve.map_or(0, |s| s.binaries),
            status: cmd.status.as_str().to_string(),
            warm_start_accepted: cmd.solve.is_some_and(|s| s.warm_start_accepted),
            nodes: cmd.solve.map_or(0, |s| s.nodes),
        });
        if progress && search && (facts.search_steps % 10 == 0) {
            eprintln!(
                "[search] step {:>4}/{}  visited {:>3}/{}  tick {:>7.1} ms  {}  ({:.1} s)",
                facts.search_steps,
                opt.max_steps(scn),
                core.visits().count(),
                core.visits().len(),
                cmd.solve.map_or(0.0, |s| s.tick_ms),
                cmd.status.as_str(),
                wall.elapsed().as_secs_f64()
            );
        }
    }
    let cuboids = scenario_cuboids(scn, opt.cuboid_mode(scn));
    facts.end = core.end().map_or("stopped", |e| e.as_str()).to_string();
    facts.unreachable = unreachable_on(&cuboids, core.visits().cuboids(), core.unreachable());
    facts.assessment = p1_summary(&core);
    facts.map_cuboids = Some(core.visits().len());
    facts.limits = Some(core.limits().clone());
    if let Some(why) = &core.record.p2_no_solution_reason {
        facts.notes.push(format!("{} search solves gave no usable plan (latest: {why})", core.record.p2_no_solution));
    }
    if let Some(why) = &core.record.map_refused_reason {
        facts.notes.push(crate::mission::summary::refused_maps_note(core.record.maps_refused as u64, why));
    }
    let summary = summarize(scn, opt, &cuboids, &path, &facts, None);
    let visited = summary.cuboid_visited.clone();
    let log = FlightLog {
        scenario: scn.name.clone(),
        bounds: Some(scn.bounds),
        objects: scn.objects.iter().map(|o| o.bounds).collect(),
        obstacles: scn.obstacles.clone(),
        cuboids: cuboids.iter().zip(&visited).map(|(c, v)| (c.bounds, *v)).collect(),
        start: scn.agent.start,
        positions: path.positions.clone(),
        phases: path.search.iter().map(|s| if *s { Phase::Search } else { Phase::Assessment }).collect(),
        waypoints: if scn.assessment.is_some() { scn.assessment_waypoints() } else { Vec::new() },
        last_plan,
    };
    SimResult { summary, ticks, cuboids, visited, assessment: core.record.p1_first.clone(), log, tick_stats }
}

/// The unreachable cuboids of a model's map, numbered as the ground truth's (matched box by box:
/// both are built by `search_cuboids` from the same objects).
pub fn unreachable_on<R: std::fmt::Display>(truth: &[SearchCuboid], model: &[SearchCuboid], list: &[(usize, R)]) -> Vec<UnreachableCuboid> {
    list.iter()
        .filter_map(|(i, reason)| {
            let c = model.get(*i)?;
            let n = truth.iter().position(|t| t.bounds == c.bounds)?;
            Some(UnreachableCuboid { cuboid: n, object: truth[n].object, face: truth[n].face.name(), reason: reason.to_string() })
        })
        .collect()
}
