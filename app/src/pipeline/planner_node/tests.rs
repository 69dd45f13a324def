use super::*;
use crossbeam::channel::Receiver;
use interfaces::{PlannerStatus, LAYOUT_VERSION};

use planner::mission::StepJob;
use world::model::cuboids::SearchCuboid;
use world::scenario::Face;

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
    use world::map::map_sample;
    use world::scenario::ObjectOfInterest;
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

/// fig5 as shipped (no multicopter limits in the file), its node holding for the vehicle's limits,
/// and an in-process worker that runs the node's jobs with real HiGHS solves.
fn awaiting_fig5(options: PlannerOptions) -> (PlannerNode, Receiver<Job>, planner::mission::Worker, Scenario) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper-fig5.toml");
    let scn = Scenario::load(&path).expect("fig5");
    let (tx, rx) = unbounded();
    let mut settings = NodeSettings::new(Timing { tick_ms: 100.0, deadline_fraction: 0.8 }, &scn);
    settings.await_vehicle_limits = true;
    let worker = planner::mission::Worker::new(scn.clone(), options.clone(), planner::mission::WorkerHooks::default());
    (PlannerNode::new(settings, scn.clone(), options, tx), rx, worker, scn)
}

fn fig5_state(sequence: u64, t: u64, scn: &Scenario) -> StateSample {
    StateSample { position: scn.agent.start, velocity: [1.0, 0.0, 0.0], ..state(sequence, t) }
}

/// The PX4 bridge's sample: 8 m/s horizontal, 2 m/s climb, 1 m/s sink, 30 deg tilt.
fn vehicle_limits(t: u64) -> VehicleLimitsSample {
    use interfaces::{limit_bits, LimitsSource};
    VehicleLimitsSample {
        layout_version: LAYOUT_VERSION,
        source: LimitsSource::Vehicle as u32,
        monotonic_ns: t,
        known_mask: limit_bits::HORIZONTAL_SPEED | limit_bits::CLIMB_SPEED | limit_bits::SINK_SPEED | limit_bits::TILT,
        horizontal_speed_max_mps: 8.0,
        climb_speed_max_mps: 2.0,
        sink_speed_max_mps: 1.0,
        tilt_max_deg: 30.0,
        ..Default::default()
    }
}

/// Runs every job the node asks for on the worker (a P2 solve with a generous time limit, so the
/// plan is HiGHS' and not a fallback) and hands the outcomes back at `now`.
fn run_jobs(node: &mut PlannerNode, jobs: &Receiver<Job>, worker: &mut planner::mission::Worker, now: u64) -> Vec<&'static str> {
    let mut ran = Vec::new();
    while let Ok(job) = jobs.try_recv() {
        ran.push(match &job {
            Job::SetLimits(_) => "limits",
            Job::SetMap(..) => "map",
            Job::Step(_) => "step",
            Job::Assess(_) => "assess",
            Job::Stop => "stop",
        });
        let job = match job {
            Job::Step(mut j) => {
                j.time_limit_s = 10.0;
                Job::Step(j)
            }
            other => other,
        };
        if let Some(outcome) = worker.run(job) {
            node.on_outcome(outcome, now);
        }
    }
    ran
}

#[test]
fn the_node_holds_until_the_vehicle_limits_arrive_then_plans_within_the_tighter_limits() {
    use world::limits::LimitSource;
    use world::map::map_sample;
    let (mut node, jobs, mut worker, scn) = awaiting_fig5(PlannerOptions::default());
    let objects: Vec<&world::scenario::ObjectOfInterest> = scn.objects.iter().collect();
    node.on_map(&map_sample(&objects, &[], 1), T0);
    assert!(jobs.try_recv().is_err(), "no model is built before the limits are known");
    // Every state is held, as while P1 is prepared, and nothing is solved.
    for k in 0..3 {
        let t = T0 + k * 100 * MS;
        node.on_state(&fig5_state(k, t, &scn), t + MS);
        let (cmd, _) = node.poll(t + MS).expect("an answer at once");
        assert_eq!((cmd.status, cmd.fallback_cause), (PlannerStatus::Hold as u32, FallbackCause::Preparing as u32), "state {k}");
        assert!(jobs.try_recv().is_err(), "no solve while awaiting the limits");
    }
    // A malformed sample (a negative speed) is rejected, counted, and changes nothing.
    let mut bad = vehicle_limits(T0);
    bad.horizontal_speed_max_mps = -8.0;
    node.on_vehicle_limits(&bad, T0 + 300 * MS);
    assert!(node.awaiting_vehicle_limits());
    node.finish();
    assert_eq!(node.report.rejected["vehicle_limits"]["out_of_range"], 1);
    node.on_state(&fig5_state(3, T0 + 300 * MS, &scn), T0 + 301 * MS);
    let (cmd, _) = node.poll(T0 + 301 * MS).expect("still held");
    assert_eq!(cmd.fallback_cause, FallbackCause::Preparing as u32);

    // The valid sample: per limit the tighter of the scenario's (none: the per-axis box) and the
    // vehicle's at 85 %: 6.8 m/s horizontal, 1.7 climb, 0.85 sink, 0.85 g tan 30 = 4.81 m/s^2.
    node.on_vehicle_limits(&vehicle_limits(T0), T0 + 350 * MS);
    assert!(!node.awaiting_vehicle_limits());
    let l = node.mission().limits().clone();
    assert_eq!((l.horizontal_speed_mps.value, l.horizontal_speed_mps.source), (8.0 * 0.85, LimitSource::Vehicle));
    assert_eq!((l.climb_speed_mps.value, l.sink_speed_mps.value), (2.0 * 0.85, 1.0 * 0.85));
    let report: world::limits::LimitsInForce = serde_json::from_value(node.report.limits_in_force.clone().expect("reported")).unwrap();
    assert_eq!(report, l);
    assert_eq!(
        run_jobs(&mut node, &jobs, &mut worker, T0 + 360 * MS),
        vec!["limits", "map"],
        "the worker takes the limits, then the model is built"
    );

    // The next state is planned by a real P2 solve within the limits.
    let t = T0 + 400 * MS;
    node.on_state(&fig5_state(4, t, &scn), t + MS);
    assert_eq!(run_jobs(&mut node, &jobs, &mut worker, t + 2 * MS), vec!["step"]);
    let (cmd, _) = node.poll(t + 2 * MS).expect("the plan");
    assert!(matches!(PlannerStatus::from_wire(cmd.status), Some(PlannerStatus::Optimal | PlannerStatus::TimeLimited)), "{}", cmd.status);
    let v = &cmd.planned_velocities[..cmd.horizon as usize];
    let fastest = v.iter().map(|w| w[0].hypot(w[1])).fold(0.0, f64::max);
    assert!(fastest <= 6.8 + 1e-6, "horizontal {fastest} m/s");
    assert!(fastest > 6.0, "the plan flies near its limit, well under the scenario's 15 m/s per axis: {fastest}");
    assert!(v.iter().all(|w| w[2] <= 1.7 + 1e-6 && w[2] >= -0.85 - 1e-6), "{v:?}");
    let force = cmd.force[0].hypot(cmd.force[1]);
    assert!(force <= scn.agent.mass * 0.85 * world::model::dynamics::GRAVITY * 30f64.to_radians().tan() + 1e-6, "{force}");

    // A different sample once the mission has started is refused and counted; the limits stay.
    let mut later = vehicle_limits(T0 + 400 * MS);
    later.horizontal_speed_max_mps = 5.0;
    node.on_vehicle_limits(&later, t + 3 * MS);
    assert_eq!(node.report.rejected["vehicle_limits"]["after_start"], 1);
    assert_eq!(node.mission().limits(), &l);
    // The same sample again (history) is no refusal.
    node.on_vehicle_limits(&vehicle_limits(T0), t + 4 * MS);
    assert_eq!(node.report.rejected["vehicle_limits"]["after_start"], 1);
}

#[test]
fn the_papers_mode_flies_the_scenarios_limits_only() {
    let (mut node, jobs, _, scn) = awaiting_fig5(PlannerOptions::paper());
    node.on_state(&fig5_state(0, T0, &scn), T0 + MS);
    assert!(node.poll(T0 + MS).is_some_and(|(c, _)| c.fallback_cause == FallbackCause::Preparing as u32));
    node.on_vehicle_limits(&vehicle_limits(T0), T0 + 50 * MS);
    assert!(!node.awaiting_vehicle_limits(), "the sample ends the wait");
    assert_eq!(node.mission().limits(), &world::limits::LimitsInForce::of_scenario(&scn.agent), "but is not flown");
    assert!(node.mission().limits().motion_limits().is_none());
    assert!(jobs.try_recv().is_err(), "no limits job");
}
