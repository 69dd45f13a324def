//! End-to-end runs of the bundled paper scenarios with real HiGHS solves (default settings).

use std::path::Path;

use planner::mission::summary::MissionStatus;
use planner::mission::PlannerOptions;
use planner::simulate::simulate;
use world::scenario::Scenario;

fn load(name: &str) -> Scenario {
    Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios").join(name)).unwrap()
}

#[test]
fn p1_on_paper_fig4_reaches_all_seven_waypoints() {
    let scn = load("paper-fig4.toml");
    let r = simulate(&scn, &PlannerOptions::default(), false);
    let a = r.assessment.expect("fig4 has an assessment phase");
    assert!(a.status.has_solution(), "{:?}", a.status);
    assert_eq!(a.visit_l1.len(), 7);
    for (j, d) in a.visit_l1.iter().enumerate() {
        assert!(*d <= 1.0, "waypoint {j}: L1 distance {d} m at its visit time {}", a.visit_times[j]);
    }
    // The executed trajectory is the re-rolled model trajectory: check it reaches them too.
    let wps = scn.assessment_waypoints();
    for (j, w) in wps.iter().enumerate() {
        let p = a.states[a.visit_times[j] - 1].position;
        let l1: f64 = (0..3).map(|k| (p[k] - w[k]).abs()).sum();
        assert!(l1 <= 1.0, "waypoint {j}: {l1}");
    }
    assert_eq!(r.summary.status, MissionStatus::Complete);
}

fn search_completes(name: &str) {
    let scn = load(name);
    let r = simulate(&scn, &PlannerOptions::default(), false);
    let s = &r.summary;
    assert_eq!(s.cuboids_visited, s.cuboids_total, "{name}: {s:?}");
    assert_eq!(s.status, MissionStatus::Complete);
    assert!(s.min_clearance_m >= 0.0, "{name}: min clearance {}", s.min_clearance_m);
    assert!(s.coverage >= 0.99, "{name}: coverage {}", s.coverage);
    assert_eq!(r.ticks.len(), s.search_steps + s.assessment_steps);
    assert!(r.ticks.iter().all(|t| t.position.iter().all(|v| v.is_finite())));
}

#[test]
fn p2_on_paper_fig5_visits_every_cuboid() {
    search_completes("paper-fig5.toml");
}

#[test]
fn p2_on_paper_fig6_visits_every_cuboid() {
    search_completes("paper-fig6.toml");
}
