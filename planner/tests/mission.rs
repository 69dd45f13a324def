//! The mission core's safety in a world revealed over time: P1 keeps clear of what the map holds,
//! is re-planned when the map gains a box, the vehicle brakes when a new box cuts the plan in hand,
//! and plans that cannot be made safe are refused with a reason instead of flown.

use std::path::Path;

use interfaces::{FallbackCause, Phase, PlannerStatus};
use planner::assessment::plan_assessment_avoiding;
use planner::mission::summary::MissionStatus;
use planner::mission::{Job, MissionCore, MissionPhase, PlannerOptions, Worker, WorkerHooks};
use planner::search::{Mpc, PlanSource};
use planner::simulate::simulate;
use world::map::map_sample;
use world::model::dynamics::AgentState;
use world::model::geometry::Aabb;
use world::scenario::Scenario;

/// The bundled integrated mission started at the paper's 10 m, with both waypoints at 30 m on
/// either side of the 63 m wall: a straight P1 flies through the wall.
fn low_integrated() -> Scenario {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/integrated-fig6.toml")).expect("the bundled scenario");
    let text = text.replace("mip_rel_gap = 0.01", "mip_rel_gap = 0.01\nwaypoints = [[370.0, 60.0, 30.0], [120.0, 60.0, 30.0]]");
    let scn = Scenario::parse(&text, Path::new("low-integrated.toml")).expect("parses");
    assert_eq!(scn.agent.start[2], 10.0, "the bundled mission starts at the paper's 10 m");
    scn
}

#[test]
fn a_wall_revealed_late_is_avoided_by_replanning_p1_and_the_summary_agrees_with_the_path() {
    let scn = low_integrated();
    let opt = PlannerOptions { sensing_range: Some(100.0), ..Default::default() };
    let r = simulate(&scn, &opt, false);
    let s = &r.summary;
    let a = s.assessment.as_ref().expect("an assessment");
    // The wall is 135 m from the start, outside the 100 m range: the first plan cannot know it.
    assert!(a.replans >= 1, "P1 re-planned when the wall was revealed: {a:?}");
    assert!(a.rejected.is_none(), "{a:?}");
    assert_eq!(s.status, MissionStatus::Complete, "{:?}", s.reason);
    assert!(s.first_contact.is_none());
    let tolerance = 0.05;
    assert!(s.min_clearance_m >= scn.agent.safety_margin - tolerance, "clearance {} m", s.min_clearance_m);
}

#[test]
fn the_paper_p1_that_crosses_the_wall_is_refused_not_flown() {
    let scn = low_integrated();
    // The paper's P1 knows no obstacles; the map is whole here, so its plan is checked at once.
    let opt = PlannerOptions { formulation: planner::search::Formulation::Paper, max_steps: Some(5), ..Default::default() };
    let r = simulate(&scn, &opt, false);
    let s = &r.summary;
    let a = s.assessment.as_ref().expect("an assessment");
    let why = a.rejected.as_ref().expect("the crossing plan is refused");
    assert!(why.contains("crosses a keep-out box"), "{why}");
    assert!(s.min_clearance_m >= 0.0 && s.first_contact.is_none(), "clearance {} m", s.min_clearance_m);
    assert_ne!(s.status, MissionStatus::Collision);
}

/// A mission core flying a P1 plan towards a box that only the next map holds.
#[test]
fn a_box_revealed_across_the_plan_brakes_at_once_and_asks_for_a_replan() {
    let scn = low_integrated();
    let opt = PlannerOptions { sensing_range: Some(100.0), ..Default::default() };
    let mut core = MissionCore::new(scn.clone(), opt.clone());
    let mut worker = Worker::new(scn.clone(), opt, WorkerHooks::default());
    // A map with the first object only (as revealed at the start).
    let first = map_sample(&[&scn.objects[0]], &[], 1);
    core.on_map(&first);
    let agent = scn.agent_model();
    let mut x = AgentState { position: scn.agent.start, velocity: [0.0; 3] };
    let mut run = |core: &mut MissionCore| {
        let mut answer = None;
        while let Some(job) = core.next_job(Some(0.5)) {
            let out = worker.run(job).expect("an outcome");
            answer = core.on_outcome(out).or(answer);
        }
        answer
    };
    run(&mut core);
    let now = core.on_state(0, x);
    let cmd = now.or_else(|| run(&mut core)).expect("P1 answers the first state");
    assert_eq!(core.phase(), MissionPhase::FlyingAssessment);
    assert_eq!(cmd.phase, Phase::Assessment);
    // Fly the plan until it heads west at speed, then reveal a wall right ahead of the vehicle.
    let mut sequence = 0;
    let mut cmd = cmd;
    while !(cmd.trajectory.states[0].velocity[0] < -8.0) {
        x = agent.step(&x, &cmd.trajectory.controls[0]);
        sequence += 1;
        cmd = core.on_state(sequence, x).expect("flying the plan");
        assert!(sequence < 60, "the plan never heads west fast");
    }
    let ahead = x.position[0] - 12.0;
    let wall = Aabb::new([ahead - 30.0, 0.0, 0.0], [ahead, 400.0, 100.0]);
    let second = map_sample(&[&scn.objects[0]], &[&wall], 2);
    assert!(core.on_map(&second));
    x = agent.step(&x, &cmd.trajectory.controls[0]);
    let braked = core.on_state(sequence + 1, x).expect("an answer at once");
    assert_eq!((braked.status, braked.cause), (PlannerStatus::FallbackBraking, FallbackCause::PlanUnsafe), "{braked:?}");
    assert!(core.record.unsafe_brakes >= 1);
    match core.next_job(None) {
        Some(Job::Assess(job)) => {
            assert!(job.warm_start.is_some(), "the re-plan starts from the rest of the plan");
            assert!(job.keep_out.iter().any(|b| b.inflated(-scn.agent.safety_margin) == wall), "the re-plan knows the new wall");
        }
        _ => panic!("a P1 re-plan is asked for"),
    }
    assert_eq!(core.record.p1_replans, 1);
}

#[test]
fn p1_with_a_separation_that_cannot_hold_says_why_instead_of_returning_a_colliding_plan() {
    let scn = low_integrated();
    let agent = scn.agent_model();
    // At 15 m/s, 18 m short of a wall that fills the world across: x_1 = 115 is fixed, and even full
    // braking takes x_2 to 121, inside it.
    let x0 = AgentState { position: [100.0, 200.0, 30.0], velocity: [15.0, 0.0, 0.0] };
    let wall = Aabb::new([118.0, -1e3, -1e3], [200.0, 1e3, 1e3]);
    let solver = planner::assessment::solver_settings(scn.assessment.as_ref().unwrap());
    let plan = plan_assessment_avoiding(&agent, &x0, &[[300.0, 200.0, 30.0]], 20, &scn.bounds, &[wall], &solver, None);
    assert!(!plan.is_usable(), "{plan:?}");
    let why = plan.failure.as_ref().expect("a reason");
    assert!(why.contains("cannot be kept out of keep-out box 0"), "{why}");
}

#[test]
fn a_p2_model_that_cannot_keep_out_of_a_box_is_not_solved_and_says_so() {
    let scn = low_integrated();
    let cuboids = world::model::cuboids::search_cuboids(&scn.objects, 60.0, scn.search.cuboid_mode, scn.search.cuboid_depth);
    let x0 = AgentState { position: [300.0, 200.0, 30.0], velocity: [15.0, 0.0, 0.0] };
    let wall = Aabb::new([321.0, -1e3, -1e3], [400.0, 1e3, 1e3]);
    let mut mpc = Mpc::new(
        scn.agent_model(),
        PlannerOptions::default().mpc_settings(&scn),
        cuboids.iter().map(|c| c.bounds).collect(),
        vec![wall],
        scn.bounds,
        planner::mission::guidance_area(&scn, &cuboids),
    );
    let plan = mpc.step(&x0, &vec![false; cuboids.len()]);
    assert_eq!(plan.source, PlanSource::NoSolution);
    assert_eq!(plan.solve_status, Some(planner::milp::SolveStatus::Infeasible));
    assert_eq!(plan.solve_ms, 0.0, "HiGHS is not asked");
    assert!(plan.no_solution.as_ref().is_some_and(|w| w.contains("infeasible as built")), "{:?}", plan.no_solution);
}

#[test]
fn the_outcome_of_a_failed_solve_is_the_one_fallback() {
    let scn = Scenario::load(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/paper-fig5.toml"))).unwrap();
    let opt = PlannerOptions::default();
    let mut core = MissionCore::new(scn.clone(), opt);
    let map = map_sample(&scn.objects.iter().collect::<Vec<_>>(), &scn.obstacles.iter().collect::<Vec<_>>(), 1);
    core.on_map(&map);
    let Some(Job::SetMap(m, margins)) = core.next_job(None) else { panic!("the model first") };
    let mut worker = Worker::new(scn.clone(), PlannerOptions::default(), WorkerHooks { inject_failure: true, ..Default::default() });
    let out = worker.run(Job::SetMap(m, margins)).unwrap();
    assert!(core.on_outcome(out).is_none());
    let x = AgentState { position: scn.agent.start, velocity: [0.0; 3] };
    assert!(core.on_state(0, x).is_none(), "a search state waits for its solve");
    let Some(job) = core.next_job(Some(0.05)) else { panic!("a step job") };
    assert!(matches!(job, Job::Step(_)));
    let c = core.on_outcome(worker.run(job).unwrap()).expect("the failed solve's fallback answers the state");
    assert_eq!((c.status, c.cause), (PlannerStatus::FallbackBraking, FallbackCause::NoSolution));
}
