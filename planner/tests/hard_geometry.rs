//! Hard geometry: cuboids inside obstacles, objects with no free path, a measured state inside a
//! grown obstacle. The planner reports what it cannot search and why, searches the rest, and
//! neither panics nor collides.

use std::path::Path;

use planner::mission::summary::MissionStatus;
use planner::mission::PlannerOptions;
use planner::search::{Mpc, PlanSource};
use planner::simulate::simulate;
use world::model::dynamics::AgentState;
use world::scenario::Scenario;

const BASE: &str = r#"
name = "hard"
[agent]
dt = 1.0
mass = 3.35
drag = 0.2
u_max = 20.0
v_max = 15.0
start = [20.0, 20.0, 10.0]
[camera]
fov_deg = 60.0
[search]
horizon = 10
weights = [0.3, 0.001, 1.5]
max_steps = 250
[bounds]
min = [0.0, 0.0, 0.0]
max = [300.0, 300.0, 120.0]
[[object]]
min = [140.0, 140.0, 0.0]
max = [170.0, 170.0, 30.0]
distance = 20.0
faces = ["-x", "+x"]
"#;

#[test]
fn a_face_no_position_can_image_gets_no_cuboids_and_is_listed_with_its_hider() {
    // A slab in front of the +x face would swallow its cuboids (x 190..192) entirely, and it hides
    // the whole face: 10 m from it, between the face and the slab, no position is in the
    // resolution band around d = 20 m.
    let text = format!("{BASE}\n[[obstacle]]\nmin = [180.0, 100.0, 0.0]\nmax = [200.0, 210.0, 80.0]\n");
    let scn = Scenario::parse(&text, Path::new("hard.toml")).unwrap();
    let slab = "[180.0, 100.0, 0.0]-[200.0, 210.0, 80.0]";
    // The default (camera-footprint credit): the mission is complete over the imageable area, and
    // the summary says what it could not image and why. The +x face is half of the searched area.
    let r = simulate(&scn, &PlannerOptions::default(), false);
    let s = &r.summary;
    assert_eq!(s.status, MissionStatus::Complete, "{:?}", s.reason);
    assert!((s.occluded_fraction - 0.5).abs() < 1e-9 && (s.coverage - 0.5).abs() < 1e-9, "{} {}", s.occluded_fraction, s.coverage);
    assert_eq!(s.imageable_coverage, 1.0);
    assert_eq!(s.unimageable.len(), 1, "{:?}", s.unimageable);
    assert!(
        s.unimageable[0].starts_with("object[0] +x: 900.0 m^2 hidden by obstacle[0]") && s.unimageable[0].contains(slab),
        "{:?}",
        s.unimageable
    );
    // The printed line says it too: a `complete` over half the area never reads as the whole.
    let line = s.headline();
    assert!(
        line.contains(": complete after")
            && line.contains(
                "coverage 0.5000 (50.0 % of the face area hidden from every position, 1 face(s) in unimageable; imaged 1.0000 of the rest)"
            ),
        "{line}"
    );
    // No cuboid is sent where nothing can be imaged: the four +x cells (2 x 2 of 15 m) have none
    // and are listed as `occluded`, whole, named by the slab; so nothing is left unreachable.
    assert!(r.cuboids.iter().all(|c| c.face.name() == "-x"), "{:?}", r.cuboids);
    assert!(!r.cuboids.is_empty());
    assert_eq!(s.cuboid_adjustments.len(), 4, "{:?}", s.cuboid_adjustments);
    for a in &s.cuboid_adjustments {
        assert_eq!((a.face, a.action, a.occluded_fraction), ("+x", "occluded", 1.0), "{a:?}");
        assert_eq!(a.hidden_by, format!("obstacle[0] {slab}"), "{a:?}");
    }
    assert!(s.unreachable.is_empty(), "{:?}", s.unreachable);
    assert!(s.min_clearance_m >= 0.0, "{}", s.min_clearance_m);
}

#[test]
fn cuboids_an_obstacle_fills_move_to_the_free_near_end_of_the_band_and_the_face_is_searched() {
    // A thinner slab, x in [190.5, 193] (grown by the 1 m margin: [189.5, 194]), fills the +x
    // cuboids (depths 20..22 m, x 190..192) but leaves the near end of the resolution band,
    // depths 18..20 m (x 188..190), free with a clear view of the face. Each 15 m cell still fits
    // the footprint there (r(18) = 20.8 m >= 15 m + 2 x 0.25 m), so each cuboid moves 2 m
    // nearer, whole, to x 188..190, and is listed as `nearer`, naming the slab.
    let text = format!("{BASE}\n[[obstacle]]\nmin = [190.5, 100.0, 0.0]\nmax = [193.0, 210.0, 80.0]\n");
    let scn = Scenario::parse(&text, Path::new("hard.toml")).unwrap();
    let slab = "[190.5, 100.0, 0.0]-[193.0, 210.0, 80.0]";
    let options = PlannerOptions { credit: planner::mission::credit::Credit::Cuboid, sweep: false, ..PlannerOptions::default() };
    let r = simulate(&scn, &options, false);
    let s = &r.summary;
    let plus_x: Vec<_> = r.cuboids.iter().filter(|c| c.face.name() == "+x").collect();
    assert_eq!(plus_x.len(), 4, "{:?}", r.cuboids);
    for c in &plus_x {
        assert_eq!((c.bounds.min[0], c.bounds.max[0]), (188.0, 190.0), "{c:?}");
        assert_eq!(c.depth_range, [18.0, 20.0]);
    }
    assert_eq!(s.cuboid_adjustments.len(), 4, "{:?}", s.cuboid_adjustments);
    for a in &s.cuboid_adjustments {
        assert_eq!((a.face, a.action, a.shift), ("+x", "nearer", [-2.0, 0.0, 0.0]), "{a:?}");
        assert!(a.hidden_by.contains(slab), "{}", a.hidden_by);
    }
    // The paper's credit (a position inside the cuboid) now reaches every cuboid, out of the slab.
    assert_eq!(s.status, MissionStatus::Complete, "{:?}", s.reason);
    assert!(r.visited.iter().all(|v| *v), "{:?}", r.visited);
    assert!(s.unreachable.is_empty(), "{:?}", s.unreachable);
    assert!(s.min_clearance_m >= scn.agent.safety_margin - 0.05, "{}", s.min_clearance_m);
}

#[test]
fn cuboids_inside_an_obstacle_with_no_room_nearer_are_reported_unreachable_and_the_rest_searched() {
    // The slab x in [189.5, 193] (grown: [188.5, 194]) fills the +x cuboids (x 190..192) and the
    // centre of the nearer place (x 189), leaving only a 0.5 m sliver of the band, x in
    // [188, 188.5), from which the cells are imageable: their cuboids are kept, and the mission
    // must say it cannot reach them.
    let text = format!("{BASE}\n[[obstacle]]\nmin = [189.5, 100.0, 0.0]\nmax = [193.0, 210.0, 80.0]\n");
    let scn = Scenario::parse(&text, Path::new("hard.toml")).unwrap();
    let slab = "[189.5, 100.0, 0.0]-[193.0, 210.0, 80.0]";
    // The paper's credit (a position inside the cuboid) and guidance (the nearest centroid): the +x
    // cuboids stay unvisited, so the mission is incomplete, the reason naming them; everything
    // else is searched.
    let options = PlannerOptions { credit: planner::mission::credit::Credit::Cuboid, sweep: false, ..PlannerOptions::default() };
    let r = simulate(&scn, &options, false);
    let s = &r.summary;
    let plus_x: Vec<usize> = r.cuboids.iter().enumerate().filter(|(_, c)| c.face.name() == "+x").map(|(i, _)| i).collect();
    assert_eq!(plus_x.len(), 4, "{:?}", r.cuboids);
    assert!(s.cuboid_adjustments.is_empty(), "{:?}", s.cuboid_adjustments);
    assert_eq!(s.status, MissionStatus::Incomplete);
    for (n, seen) in r.visited.iter().enumerate() {
        assert!(*seen != plus_x.contains(&n), "cuboid {n}: visited {seen}");
    }
    for n in &plus_x {
        let u = s.unreachable.iter().find(|u| u.cuboid == *n).expect("+x cuboid reported");
        assert!(u.reason.contains(&format!("obstacle {slab}")), "{}", u.reason);
    }
    assert_eq!(s.unreachable.len(), plus_x.len(), "only the +x cuboids are unreachable: {:?}", s.unreachable);
    assert!(s.reason.as_ref().unwrap().contains("4 unreachable"), "{:?}", s.reason);
    assert!(s.min_clearance_m >= 0.0, "{}", s.min_clearance_m);
}

#[test]
fn an_enclosed_object_has_no_free_path() {
    // Four walls and a roof close the object in: no cuboid can be reached.
    let walls = [
        ([100.0, 100.0, 0.0], [105.0, 210.0, 110.0]),
        ([205.0, 100.0, 0.0], [210.0, 210.0, 110.0]),
        ([100.0, 100.0, 0.0], [210.0, 105.0, 110.0]),
        ([100.0, 205.0, 0.0], [210.0, 210.0, 110.0]),
        ([100.0, 100.0, 105.0], [210.0, 210.0, 110.0]),
    ];
    let mut text = BASE.to_string();
    for (min, max) in walls {
        text += &format!("\n[[obstacle]]\nmin = {min:?}\nmax = {max:?}\n");
    }
    let scn = Scenario::parse(&text, Path::new("enclosed.toml")).unwrap();
    let r = simulate(&scn, &PlannerOptions::default(), false);
    assert_eq!(r.summary.status, MissionStatus::Incomplete);
    assert_eq!(r.summary.unreachable.len(), r.cuboids.len());
    assert!(r.summary.unreachable.iter().all(|u| u.reason.contains("no collision-free path")), "{:?}", r.summary.unreachable);
    assert!(r.summary.min_clearance_m >= 0.0);
    // It gives up at once instead of flying around for max_steps.
    assert!(r.summary.search_steps <= 1, "{}", r.summary.search_steps);
}

#[test]
fn a_state_inside_a_grown_obstacle_plans_its_way_out() {
    let scn = Scenario::parse(BASE, Path::new("hard.toml")).unwrap();
    let cuboids = world::model::cuboids::search_cuboids(&scn.objects, 60.0, scn.search.cuboid_mode, scn.search.cuboid_depth);
    let keep_out = planner::mission::grown_keep_out(&scn);
    let mut mpc = Mpc::new(
        scn.agent_model(),
        PlannerOptions::default().mpc_settings(&scn),
        cuboids.iter().map(|c| c.bounds).collect(),
        keep_out.clone(),
        scn.bounds,
        planner::mission::guidance_area(&scn, &cuboids),
    );
    // 0.4 m from the object's -x face: inside the 1 m safety margin, still drifting towards it
    // (the next sample, p + dT v = 139.9, is already fixed by the dynamics).
    let mut x = AgentState { position: [139.6, 150.0, 10.0], velocity: [0.3, 0.0, 0.0] };
    let object = scn.objects[0].bounds;
    let mut prev = x.position;
    for _ in 0..5 {
        let plan = mpc.step(&x, &vec![false; cuboids.len()]);
        assert!(matches!(plan.source, PlanSource::Optimal | PlanSource::TimeLimited), "{:?}", plan.source);
        x = mpc.agent.step(&x, &plan.controls[0]);
        assert!(object.segment_signed_distance(&prev, &x.position) > 0.0, "collided: {:?}", x.position);
        prev = x.position;
    }
    assert!(keep_out[0].signed_distance(&x.position) > -1e-6, "still inside the margin: {:?}", x.position);
}

/// gen-world seed 8, 8 objects: object[4]'s +y face with obstacle[1] standing in its band. The
/// face's upper left cells are split into quarters that the obstacle half fills; two quarters'
/// centres lie in the grown obstacle, and from their nearest free points (x ~415) part of the cell
/// is hidden behind the obstacle's corner; it is seen from farther along the face (x ~406).
const HIDDEN_QUARTER: &str = "name = \"hidden-quarter\"
[agent]
dt = 1.0
mass = 3.35
drag = 0.2
u_max = 20.0
v_max = 15.0
start = [330.0, 300.0, 20.0]
safety_margin = 1.0
[camera]
fov_deg = 60.0
[search]
horizon = 10
weights = [0.3, 0.001, 1.5]
max_steps = 200
[bounds]
min = [0.0, 0.0, 0.0]
max = [600.0, 500.0, 150.0]
[[object]]
min = [389.62, 218.16, 0.0]
max = [437.77, 244.95, 42.75]
distance = 35.23
faces = [\"+y\"]
[[obstacle]]
min = [419.34, 251.88, 0.0]
max = [459.67, 289.73, 71.72]
";

#[test]
fn a_cuboid_whose_centre_is_in_an_obstacle_is_searched_from_a_point_that_sees_its_whole_cell() {
    let scn = Scenario::parse(HIDDEN_QUARTER, Path::new("hidden-quarter.toml")).unwrap();
    let grown = planner::mission::grown_keep_out(&scn);
    let cuboids = world::model::cuboids::scenario_cuboids(&scn, scn.search.cuboid_mode);
    // The three quarters x 413.7..425.7: centres (x 419.7) in the grown obstacle, each with a
    // vantage in the cuboid and out of the grown boxes. From the nearest free grid points (x 414.9)
    // no quarter is seen whole; from the cuboids' far end (x 405.4) each is.
    let blocked: Vec<usize> = (0..cuboids.len()).filter(|&n| grown.iter().any(|b| b.contains(&cuboids[n].bounds.centre(), 0.0))).collect();
    assert_eq!(blocked.len(), 3, "{cuboids:?}");
    let mut farther = 0;
    for &n in &blocked {
        let v = world::model::cuboids::vantage(&scn, &cuboids[n]).expect("a point that sees the whole cell");
        assert!(cuboids[n].bounds.contains(&v, 0.0) && !grown.iter().any(|b| b.contains(&v, 0.0)), "{v:?}");
        farther += usize::from(v[0] < 414.0);
    }
    assert_eq!(farther, 3);
    for c in cuboids.iter().filter(|c| !grown.iter().any(|b| b.contains(&c.bounds.centre(), 0.0))) {
        assert_eq!(world::model::cuboids::vantage(&scn, c), None, "a free centre is its own aim");
    }
    // The mission aims there, images every imageable point of the face and ends complete. Before,
    // it held still at the nearest free points, 136 steps, 3 of 5 (imageable 0.9865).
    let r = simulate(&scn, &PlannerOptions { tick_budget_ms: None, ..PlannerOptions::default() }, false);
    let s = &r.summary;
    assert_eq!(s.status, MissionStatus::Complete, "{:?}", s.reason);
    assert!(r.visited.iter().all(|v| *v), "{:?}", r.visited);
    assert!(s.imageable_coverage > 0.999, "{}", s.imageable_coverage);
    assert!(s.unreachable.is_empty(), "{:?}", s.unreachable);
    assert!(s.min_clearance_m >= scn.agent.safety_margin - 0.05, "{}", s.min_clearance_m);
    assert!(s.search_steps < 40, "{} steps", s.search_steps);
}

#[test]
fn a_cuboid_not_imaged_from_its_search_point_is_given_up_after_ten_ticks_at_rest_there() {
    // The same quarters, with no vantage given (`Mpc::new`): the MPC aims at the nearest free
    // point. Held at rest there, with the cell never imaged, the cuboid is given up on the 11th tick
    // (the stall rule alone held the UAV still for 60).
    let scn = Scenario::parse(HIDDEN_QUARTER, Path::new("hidden-quarter.toml")).unwrap();
    let grown = planner::mission::grown_keep_out(&scn);
    let cuboids = world::model::cuboids::scenario_cuboids(&scn, scn.search.cuboid_mode);
    let mut mpc = Mpc::new(
        scn.agent_model(),
        PlannerOptions::default().mpc_settings(&scn),
        cuboids.iter().map(|c| c.bounds).collect(),
        grown.clone(),
        scn.bounds,
        planner::mission::guidance_area(&scn, &cuboids),
    );
    // Only one of the quarters is left to search.
    let n = (0..cuboids.len()).find(|&n| grown.iter().any(|b| b.contains(&cuboids[n].bounds.centre(), 0.0))).unwrap();
    let visited: Vec<bool> = (0..cuboids.len()).map(|m| m != n).collect();
    let first = mpc.step(&AgentState { position: [380.0, 290.0, 30.0], velocity: [0.0; 3] }, &visited);
    assert_eq!(first.target_cuboid, Some(n));
    let aim = first.target;
    assert!(cuboids[n].bounds.contains(&aim, 0.0) && aim != cuboids[n].bounds.centre(), "{aim:?}");
    let at_rest = AgentState { position: aim, velocity: [0.0; 3] };
    for tick in 1..=10 {
        let plan = mpc.step(&at_rest, &visited);
        assert_eq!(plan.target_cuboid, Some(n), "tick {tick}");
        assert!(mpc.unreachable().is_empty(), "given up after {tick} ticks");
    }
    let plan = mpc.step(&at_rest, &visited);
    assert_eq!(plan.target_cuboid, None);
    let why = mpc.unreachable();
    assert_eq!(why.len(), 1);
    assert_eq!(why[0].0, n);
    assert!(why[0].1.to_string().contains("10 ticks at rest at its nearest free point did not image the cell"), "{}", why[0].1);
}
