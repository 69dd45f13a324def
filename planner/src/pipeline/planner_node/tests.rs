use super::*;
use crossbeam::channel::Receiver;
use interfaces::{PlannerStatus, LAYOUT_VERSION};

use crate::mission::StepJob;
use crate::model::cuboids::SearchCuboid;
use crate::scenario::Face;

const MS: u64 = 1_000_000;
const T0: u64 = 1_000 * MS;

fn cuboid(bounds: Aabb) -> SearchCuboid {
    SearchCuboid { object: 0, face: Face::PlusZ, cell: bounds, bounds, depth_range: [0.0, 1.0] }
}

fn map_ready(cuboids: Vec<Aabb>) -> Outcome {
    let n = cuboids.len();
    Outcome::MapReady {
        version: 1,
        cuboids: cuboids.into_iter().map(cuboid).collect(),
        preset_visited: vec![false; n],
        unreachable: Vec::new(),
        build_ms: 0.0,
    }
}

fn node_without_map() -> (PlannerNode, Receiver<Job>) {
    let text = "name = \"t\"\n[agent]\ndt = 1.0\nmass = 3.35\ndrag = 0.2\nu_max = 20.0\nv_max = 15.0\nstart = [50.0, 50.0, 10.0]\n[camera]\nfov_deg = 60.0\n[search]\nhorizon = 5\nweights = [0.3, 0.001, 0.001]\nmax_steps = 10\n";
    let scn = Scenario::parse(text, std::path::Path::new("t.toml")).expect("scenario");
    let (tx, rx) = unbounded();
    let settings = NodeSettings::new(Timing { tick_ms: 100.0, deadline_fraction: 0.8 }, &scn);
    (PlannerNode::new(settings, scn, PlannerOptions::default(), tx), rx)
}

fn node() -> (PlannerNode, Receiver<Job>) {
    let (mut node, rx) = node_without_map();
    node.on_outcome(map_ready(vec![Aabb::new([500.0; 3], [501.0; 3])]), 0);
    (node, rx)
}

fn state(sequence: u64, t: u64) -> StateSample {
    StateSample {
        layout_version: LAYOUT_VERSION,
        valid: 1,
        sequence,
        monotonic_ns: t,
        sim_time_s: 0.0,
        position: [50.0, 50.0, 10.0],
        velocity: [1.0, 0.0, 0.0],
        position_sigma_m: 0.0,
    }
}

#[test]
fn a_late_solve_is_answered_by_the_flagged_fallback_before_the_deadline() {
    let (mut node, jobs) = node();
    node.on_state(&state(0, T0), T0 + MS);
    let Ok(Job::Step(StepJob { sequence: 0, time_limit_s, .. })) = jobs.try_recv() else { panic!("a solve was started") };
    // The time limit leaves the margin and the build estimate before the 80 ms deadline.
    assert!(time_limit_s > 0.03 && time_limit_s < 0.08 - node.settings.publish_margin_ns as f64 * 1e-9, "{time_limit_s}");
    assert!(node.poll(T0 + 20 * MS).is_none(), "nothing to publish while the solve may still come back");
    let publish_at = T0 + 80 * MS - node.settings.publish_margin_ns;
    assert_eq!(node.next_wake(T0 + 20 * MS), Duration::from_nanos(publish_at - T0 - 20 * MS));
    let (cmd, _) = node.poll(publish_at).expect("the fallback at deadline - margin");
    assert_eq!(cmd.state_sequence, 0);
    assert_eq!(cmd.deadline_ns, T0 + 80 * MS);
    assert_eq!(cmd.status, PlannerStatus::FallbackBraking as u32, "no earlier plan to shift: brake");
    assert_eq!(cmd.fallback_cause, FallbackCause::SolveLate as u32);
    assert!(node.poll(publish_at + MS).is_none(), "answered once");
}

#[test]
fn a_solve_that_never_returns_is_reported_as_a_hang_naming_its_state() {
    let (mut node, jobs) = node();
    node.on_state(&state(0, T0), T0 + MS);
    let Ok(Job::Step(StepJob { time_limit_s, .. })) = jobs.try_recv() else { panic!("a solve was started") };
    let limit_ns = (time_limit_s * 1e9) as u64;
    assert!(node.solver_hang(T0 + MS + 5 * limit_ns).is_none(), "slow is not hung");
    let why = node.solver_hang(T0 + MS + 10 * limit_ns + 2_100 * MS).expect("hung");
    assert!(why.contains("has not returned") && why.contains("[50.0, 50.0, 10.0]"), "{why}");
    node.on_outcome(Outcome::Failed { sequence: 0 }, T0 + 3_000 * MS);
    assert!(node.solver_hang(T0 + 60_000 * MS).is_none(), "came back: no hang");
}

#[test]
fn a_state_arriving_while_the_solver_is_busy_gets_a_fallback_and_no_solve() {
    let (mut node, jobs) = node();
    node.on_state(&state(0, T0), T0);
    assert!(matches!(jobs.try_recv(), Ok(Job::Step(_))));
    let _ = node.poll(T0 + 79 * MS);
    // The solve for state 0 is still running when state 1 arrives.
    node.on_state(&state(1, T0 + 100 * MS), T0 + 100 * MS);
    assert!(jobs.try_recv().is_err(), "one solve at a time");
    let (cmd, _) = node.poll(T0 + 180 * MS).expect("fallback for state 1");
    assert_eq!(cmd.state_sequence, 1);
    assert_eq!(cmd.fallback_cause, FallbackCause::SolverBusy as u32);
}

#[test]
fn stale_states_are_held_failed_solves_fall_back_and_progress_is_checkpointed() {
    let (mut node, jobs) = node();
    node.on_state(&state(0, T0), T0 + 150 * MS);
    let (cmd, _) = node.poll(T0 + 150 * MS).expect("an answer at once");
    assert_eq!((cmd.status, cmd.fallback_cause), (PlannerStatus::Hold as u32, FallbackCause::StaleState as u32));
    assert!(jobs.try_recv().is_err(), "no solve on a stale state");
    node.on_state(&state(1, T0 + 200 * MS), T0 + 201 * MS);
    assert!(matches!(jobs.try_recv(), Ok(Job::Step(StepJob { sequence: 1, .. }))));
    node.on_outcome(Outcome::Failed { sequence: 1 }, T0 + 210 * MS);
    let (cmd, _) = node.poll(T0 + 210 * MS).expect("the fallback at once");
    assert_eq!((cmd.status, cmd.fallback_cause), (PlannerStatus::FallbackBraking as u32, FallbackCause::NoSolution as u32));
    assert_eq!(node.report.solves_failed, 1);

    let cp = node.checkpoint().expect("a first checkpoint");
    assert!(cp.assessment_done && cp.cuboids.len() == 1 && !cp.cuboids[0].visited);
    assert!(node.checkpoint().is_none(), "nothing changed");
    // A restarted node takes the checkpoint over: the visited cuboid stays visited on its map.
    let (mut fresh, _) = node_without_map();
    let mut cp = cp;
    cp.cuboids[0].visited = true;
    fresh.resume(&cp);
    assert!(fresh.assessment_done());
    fresh.on_outcome(map_ready(vec![Aabb::new([500.0; 3], [501.0; 3])]), 0);
    assert_eq!(fresh.mission().visits().flags(), &[true]);
    // A checkpoint of another map marks nothing.
    let (mut other, _) = node_without_map();
    other.resume(&cp);
    other.on_outcome(map_ready(vec![Aabb::new([0.0; 3], [1.0; 3])]), 0);
    assert_eq!(other.mission().visits().flags(), &[false]);
}

/// A map whose object needs millions of search cuboids (a distance typed in the wrong unit) is
/// refused and counted, and the next good map is taken: the planner never tries to make them.
#[test]
fn a_map_needing_too_many_search_cuboids_is_refused_counted_and_reported_once() {
    use crate::mission::map_sample;
    use crate::scenario::ObjectOfInterest;
    let (mut node, jobs) = node_without_map();
    let faces = vec![Face::PlusX, Face::MinusX];
    let object =
        |distance| ObjectOfInterest { bounds: Aabb::new([100.0, 100.0, 0.0], [120.0, 120.0, 30.0]), distance, faces: faces.clone() };
    let bad = map_sample(&[&object(0.01)], &[], 1);
    node.on_map(&bad, T0);
    node.on_map(&bad, T0 + MS);
    assert_eq!(node.report.maps_received, 0);
    assert_eq!(node.mission.map_version(), 0, "the refused map is not in force");
    assert_eq!(node.report.rejected["map"]["too_many_search_cuboids"], 2);
    let why = node.report.map_refused_reason.clone().expect("a reason");
    assert!(why.starts_with("map version 1 refused: object[0].distance: 0.01 m gives a 0.012 m camera footprint"), "{why}");
    assert!(jobs.try_recv().is_err(), "no model is built for a refused map");
    let good = map_sample(&[&object(27.0)], &[], 2);
    node.on_map(&good, T0 + 2 * MS);
    assert_eq!(node.report.maps_received, 1);
    assert_eq!(node.mission.map_version(), 2);
    assert_eq!(node.report.rejected["map"]["too_many_search_cuboids"], 2);
}
