//! The processes' reports and the recorded states merged into the trajectory CSV, the plots and
//! the summary (through the one `summarize` that `simulate` uses too).

use std::collections::BTreeMap;

use interfaces::{FallbackCause, Phase, PlannerStatus};
use serde::Serialize;

use super::recorder::StateRecorder;
use super::{LaunchSummary, Options, PipelineStats};
use crate::report::csv::write_trajectory_csv;
use crate::report::svg::write_plots;
use planner::mission::summary::{summarize, visited_per_step, FlownPath, Percentiles, PlannerFacts, Summary, UnreachableCuboid};
use planner::report::{FlightLog, TickRecord};
use runtime::run_report::{AppliedSource, ControllerReport, EstimatorReport, PlannerReport};
use world::model::cuboids::{scenario_cuboids, SearchCuboid};
use world::model::geometry::Aabb;
use world::scenario::Scenario;

/// The summary's verdict on the judged path beside the planner's own, cuboid by cuboid.
///
/// Both come from the same credit rule (`credit`: the camera's footprint along the path, or a
/// position inside the cuboid) on the states of one run, but not on the same positions: the
/// summary judges the recorded path (the plant's truth with the stubs, the states the vehicle
/// published otherwise), the planner credits as it flies, on its filtered estimate of those states
/// with margins against the estimate's error. Where they differ the summary says so and why.
#[derive(Clone, Debug, Serialize)]
pub struct Verdicts {
    /// What the summary's status was judged on (`pipeline.path_source`).
    pub judged_on: &'static str,
    /// Cuboids credited on the judged path, of all the scenario's.
    pub path_visited: usize,
    /// Cuboids the planner credited on its own estimate (on its map), of its map's.
    pub planner_visited: usize,
    pub planner_total: usize,
    /// The planner's own end ("complete", "max_steps", ...).
    pub planner_end: String,
    /// Cuboids (the summary's numbering) credited by one and not the other.
    pub disagreements: Vec<Disagreement>,
}

#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Disagreement {
    pub cuboid: usize,
    pub object: usize,
    pub face: String,
    pub planner: bool,
    pub path: bool,
}

impl Verdicts {
    fn compare(cuboids: &[SearchCuboid], path: &[bool], planner: &PlannerReport, judged_on: &'static str) -> Self {
        let disagreements = cuboids
            .iter()
            .enumerate()
            .filter_map(|(n, c)| {
                let (_, _, credited) = planner.cuboids.iter().find(|(min, max, _)| c.bounds.min == *min && c.bounds.max == *max)?;
                (*credited != path[n]).then(|| Disagreement {
                    cuboid: n,
                    object: c.object,
                    face: c.face.name().to_string(),
                    planner: *credited,
                    path: path[n],
                })
            })
            .collect();
        Verdicts {
            judged_on,
            path_visited: path.iter().filter(|v| **v).count(),
            planner_visited: planner.cuboids.iter().filter(|c| c.2).count(),
            planner_total: planner.cuboids.len(),
            planner_end: planner.end.clone(),
            disagreements,
        }
    }

    /// Says in the summary's reason where the two verdicts part: never an `incomplete` beside a
    /// planner's `complete` without the numbers and the cuboids.
    fn explain(&self, summary: &mut Summary) {
        if self.disagreements.is_empty() {
            return;
        }
        let list = |planner: bool| -> Vec<String> {
            self.disagreements
                .iter()
                .filter(|d| d.planner == planner)
                .map(|d| format!("{} (object[{}] {})", d.cuboid, d.object, d.face))
                .collect()
        };
        let (only_planner, only_path) = (list(true), list(false));
        let mut why = format!(
            "judged on the {}: {} of {} cuboids; the planner credited {} of its {} on its own estimate of the path",
            self.judged_on, self.path_visited, summary.cuboids_total, self.planner_visited, self.planner_total
        );
        if !only_planner.is_empty() {
            why += &format!(" (credited by the planner only: {})", only_planner.join(", "));
        }
        if !only_path.is_empty() {
            why += &format!(" (credited on the judged path only: {})", only_path.join(", "));
        }
        summary.reason = Some(match summary.reason.take() {
            Some(r) => format!("{r}; {why}"),
            None => why,
        });
    }
}

pub(super) struct Merged {
    pub summary: LaunchSummary,
    ticks: Vec<TickRecord>,
    log: FlightLog,
}

/// What went wrong with the solver, for the summary's reason.
fn solver_trouble(planner: &PlannerReport) -> Option<String> {
    let hook = if planner.solver_failure_injected { " (injected: --inject-solver-failure)" } else { "" };
    let usable = planner.solves.iter().filter(|s| s.on_time).count();
    if planner.solves_failed > 0 {
        let every = if usable == 0 { "; no solve gave a plan: every search step flew the flagged fallback" } else { "" };
        Some(format!("the solver failed on {} of {} solves{hook}{every}", planner.solves_failed, planner.solves_started))
    } else if planner.solves_started > 0 && usable == 0 {
        Some(format!("none of {} solves came back in time: every search step flew the flagged fallback", planner.solves_started))
    } else {
        planner.no_solution_reason.as_ref().map(|r| format!("latest unusable search solve: {r}"))
    }
}

#[allow(clippy::too_many_arguments)]
pub(super) fn merge(
    scn: &Scenario,
    opt: &Options,
    planner: &PlannerReport,
    controller: &ControllerReport,
    est: &EstimatorReport,
    recorder: &StateRecorder,
    abort: Option<String>,
    wall_s: f64,
    leftovers: usize,
) -> Merged {
    let by_state: BTreeMap<u64, &runtime::run_report::PlannerTick> = planner.ticks.iter().map(|t| (t.state_sequence, t)).collect();
    // The flown path is the recorded states; where the simulation knows the truth (the estimator
    // stub's plant, also under measurement noise) each position is the truth of that state.
    let truth: BTreeMap<u64, &runtime::run_report::EstimatorTick> = est.ticks.iter().map(|t| (t.sequence, t)).collect();
    struct Flown {
        sequence: u64,
        position: [f64; 3],
        velocity: [f64; 3],
        applied_force: [f64; 3],
        applied_source: AppliedSource,
    }
    let recorded = recorder.states();
    let flown: Vec<Flown> = recorded
        .iter()
        .map(|r| match truth.get(&r.sequence) {
            Some(t) => Flown {
                sequence: r.sequence,
                position: t.position,
                velocity: t.velocity,
                applied_force: t.applied_force,
                applied_source: t.applied_source,
            },
            None => Flown {
                sequence: r.sequence,
                position: r.position,
                velocity: r.velocity,
                applied_force: [0.0; 3],
                applied_source: AppliedSource::Command,
            },
        })
        .collect();
    let path_source = if !recorded.is_empty() && recorded.iter().all(|r| truth.contains_key(&r.sequence)) {
        "plant truth (estimator stub) at the recorded states"
    } else if recorded.iter().any(|r| truth.contains_key(&r.sequence)) {
        "recorded states, plant truth where known"
    } else {
        "recorded states (state service)"
    };
    let cuboids = scenario_cuboids(scn, opt.planner.cuboid_mode(scn));
    let mut ticks = Vec::new();
    let start = flown.first().map_or(scn.agent.start, |t| t.position);
    let mut path = FlownPath { dt: scn.agent.dt, start, ..Default::default() };
    let mut facts = PlannerFacts::default();
    let (mut holds, mut causes) = (0, BTreeMap::<String, u64>::new());
    let has_assessment = scn.assessment.is_some();
    for w in flown.windows(2) {
        let (from, to) = (&w[0], &w[1]);
        let pt = by_state.get(&from.sequence);
        let phase = pt.map_or(Phase::Hold, |t| t.phase);
        let search = phase == Phase::Search;
        match phase {
            Phase::Search => facts.search_steps += 1,
            Phase::Assessment => facts.assessment_steps += 1,
            _ if has_assessment && facts.search_steps == 0 => facts.assessment_steps += 1,
            _ => {}
        }
        if let Some(t) = pt {
            if search && t.status.is_fallback() {
                facts.fallbacks += 1;
            }
            if t.status == PlannerStatus::Hold {
                holds += 1;
            }
            if t.cause != FallbackCause::None {
                *causes.entry(t.cause.as_str().to_string()).or_default() += 1;
            }
        }
        path.positions.push(to.position);
        path.search.push(search);
        ticks.push(TickRecord {
            step: ticks.len(),
            phase,
            position: to.position,
            velocity: to.velocity,
            control: to.applied_force,
            visited: 0,
            tick_ms: pt.map_or(0.0, |t| t.tick_ms),
            binaries: pt.map_or(0, |t| t.binaries as usize),
            status: match to.applied_source {
                AppliedSource::Command => pt.map_or("unknown".to_string(), |t| t.status.as_str().to_string()),
                other => format!("controller_{other}"),
            },
            warm_start_accepted: pt.is_some_and(|t| t.warm_start_accepted),
            nodes: pt.map_or(0, |t| t.nodes as i64),
        });
    }
    // The CSV's running count of visited cuboids, on the judged path, by the summary's own rule.
    for (t, n) in ticks.iter_mut().zip(visited_per_step(opt.planner.credit, scn, &cuboids, &path)) {
        t.visited = n;
    }
    facts.tick_ms = planner.solves.iter().map(|s| s.tick_ms).collect();
    facts.binaries = planner.solves.iter().map(|s| s.binaries).collect();
    facts.warm_start_accepted = planner.solves.iter().filter(|s| s.warm_start_accepted).count();
    facts.objective_error_bound = planner.solves.iter().map(|s| s.objective_error_bound).fold(0.0, f64::max);
    facts.assessment = planner.p1.as_ref().map(|p| p.summary.clone());
    // The planner numbers the cuboids of its map; the summary numbers the scenario's.
    let model: Vec<SearchCuboid> = planner
        .cuboids
        .iter()
        .filter_map(|(min, max, _)| cuboids.iter().find(|c| c.bounds.min == *min && c.bounds.max == *max).cloned())
        .collect();
    facts.unreachable = if model.len() == planner.cuboids.len() {
        planner::simulate::unreachable_on(&cuboids, &model, &planner.unreachable)
    } else {
        Vec::<UnreachableCuboid>::new()
    };
    facts.end = planner.end.clone();
    // The limits the planner flew (the tighter of the scenario's and the vehicle's, with sources).
    facts.limits = planner.limits_in_force.clone().and_then(|v| serde_json::from_value(v).ok());
    facts.map_cuboids = Some(planner.cuboids.len());
    if let Some(t) = solver_trouble(planner) {
        facts.notes.push(t);
    }
    if !recorder.rewinds.is_empty() {
        let list: Vec<String> = recorder.rewinds.iter().map(|r| format!("{} -> {}", r.from, r.to)).collect();
        facts.notes.push(format!(
            "the state history rewound {} time(s) (a restarted publisher went back: {}); the path keeps the later states of each sequence, while the planner kept the credit of the earlier ones",
            recorder.rewinds.len(),
            list.join(", ")
        ));
    }
    if let Some(why) = &planner.map_refused_reason {
        let n = planner.rejected.get("map").and_then(|r| r.get("too_many_search_cuboids")).copied().unwrap_or(0);
        facts.notes.push(planner::mission::summary::refused_maps_note(n, why));
    }
    // A process that stopped on an error wrote why into its report.
    let abort = abort.map(|r| match planner.end.strip_prefix("error: ") {
        Some(why) => format!("{r}: planner: {why}"),
        None => r,
    });
    let mut base: Summary = summarize(scn, &opt.planner, &cuboids, &path, &facts, abort.as_deref());
    let verdicts = Verdicts::compare(&cuboids, &base.cuboid_visited, planner, path_source);
    verdicts.explain(&mut base);
    let visited = base.cuboid_visited.clone();
    let mut ipc = BTreeMap::new();
    ipc.insert("state_estimator_to_planner".to_string(), Percentiles::of(&planner.state_latency_us));
    ipc.insert("state_estimator_to_controller".to_string(), Percentiles::of(&controller.state_latency_us));
    ipc.insert("map_estimator_to_planner".to_string(), Percentiles::of(&planner.map_latency_us));
    ipc.insert("command_planner_to_controller".to_string(), Percentiles::of(&controller.command_latency_us));
    ipc.insert("actuation_controller_to_estimator".to_string(), Percentiles::of(&est.actuation_latency_us));
    let mut rejected = planner.rejected.clone();
    for (topic, reasons) in controller.rejected.iter().chain(&est.rejected) {
        for (r, n) in reasons {
            *rejected.entry(topic.clone()).or_default().entry(r.clone()).or_default() += n;
        }
    }
    runtime::run_report::add_rejections(&mut rejected, "state (launcher)", &recorder.rejects);
    let pipeline = PipelineStats {
        prefix: opt.prefix.clone(),
        tick_ms_setting: opt.tick_ms,
        deadline_fraction: opt.deadline_fraction,
        load: opt.load,
        wall_s,
        states_published: if est.states_published > 0 { est.states_published } else { recorder.len() as u64 },
        states_answered: planner.ticks.len() as u64,
        commands_published: planner.commands_published,
        commands_applied: controller.commands_applied,
        late_publications: planner.late_publications,
        late_commands: controller.late_commands,
        missing_actuations: est.missing_actuations,
        holds,
        fallback_causes: causes,
        unsafe_brakes: planner.unsafe_brakes,
        reference_starts: planner.reference_starts,
        reference_resyncs: planner.reference_resyncs,
        solves_started: planner.solves_started,
        solves_late: planner.solves_late,
        solves_failed: planner.solves_failed,
        solver_failure_injected: planner.solver_failure_injected,
        stale_holds: planner.stale_holds,
        rejected_samples: rejected,
        estimator_tick_jitter_us: Percentiles::of(&est.tick_jitter_us),
        planner_cuboids_visited: planner.cuboids.iter().filter(|c| c.2).count(),
        planner_cuboids_total: planner.cuboids.len(),
        map_version: planner.map_version,
        objects_revealed: est.objects_revealed,
        obstacles_revealed: est.obstacles_revealed,
        leftover_iceoryx2_files: leftovers,
        restarts: BTreeMap::new(),
        vehicle: opt.vehicle,
        states_recorded: recorder.len(),
        state_rewinds: recorder.rewinds.clone(),
        path_source,
    };
    let summary = LaunchSummary {
        base,
        deadline_misses: controller.deadline_misses,
        ipc_latency_us: ipc,
        state_to_command_us: Percentiles::of(&controller.state_to_command_us),
        pipeline,
        verdicts,
        vehicle: None,
    };
    let log = FlightLog {
        scenario: scn.name.clone(),
        bounds: Some(scn.bounds),
        objects: scn.objects.iter().map(|o| o.bounds).collect(),
        obstacles: scn.obstacles.clone(),
        cuboids: cuboids.iter().zip(&visited).map(|(c, v)| (c.bounds, *v)).collect::<Vec<(Aabb, bool)>>(),
        start,
        phases: path.search.iter().map(|s| if *s { Phase::Search } else { Phase::Assessment }).collect(),
        positions: path.positions,
        waypoints: if has_assessment { scn.assessment_waypoints() } else { Vec::new() },
        last_plan: planner.last_plan.clone(),
    };
    Merged { summary, ticks, log }
}

pub(super) fn write_outputs(opt: &Options, m: &Merged) -> Result<(), String> {
    if let Some(dir) = &opt.out {
        write_trajectory_csv(&dir.join("trajectory.csv"), &m.ticks).map_err(|e| format!("{}: {e}", dir.display()))?;
        eprintln!("[out] {}", dir.join("trajectory.csv").display());
        for f in write_plots(dir, &m.log)
            .and_then(|f| crate::report::face_coverage::with_face_coverage(f, dir, &m.summary.base.scenario, &m.summary.base.face_grids))
            .map_err(|e| format!("{}: cannot write plots: {e}", dir.display()))?
        {
            eprintln!("[out] {}", f.display());
        }
    }
    let json = serde_json::to_string_pretty(&m.summary).map_err(|e| e.to_string())?;
    match &opt.summary_json {
        Some(f) => {
            runtime::write_atomic(f, (json + "\n").as_bytes()).map_err(|e| format!("{}: {e}", f.display()))?;
            eprintln!("[out] {}", f.display());
        }
        None => println!("{json}"),
    }
    Ok(())
}
