//! Random worlds (`planner gen-world`), 30 seeds: the flown path keeps the safety margin from every
//! box (less a stated tolerance), and each seed either completes, or ends with every cuboid it did
//! not visit declared unreachable for a reason the geometry confirms: the cuboid lies inside the
//! keep-out box the reason names, grown by the safety margin, and no point of it is free.

use std::path::Path;

use app::world_gen::generate;
use planner::mission::summary::MissionStatus;
use planner::mission::{box_label, PlannerOptions};
use planner::simulate::simulate;
use world::model::geometry::{Aabb, Vec3};
use world::scenario::Scenario;

/// Clearance tolerance [m]. The keep-out rows hold every sample and every segment between samples
/// (`segment_avoidance`) at the grown box plus `strict_margin` (1e-3 m), and `simulate` flies the
/// plan's own dynamics, so the flown polyline should keep the whole margin; 0.05 m leaves room for
/// the solver's feasibility tolerance scaled through the big-M rows and for a braked fallback
/// step. It is 5 % of the generated worlds' 1 m margin (the tolerance `mission.rs` uses too);
/// measured over the 30 seeds: the smallest clearance is 1.25 m, all 30 complete.
const CLEARANCE_TOLERANCE_M: f64 = 0.05;

/// Is some point of the 7 x 7 x 7 grid over `c` (corners, faces and centre included) inside the
/// surveillance bounds and outside every grown box? A cuboid with such a point has a place to be
/// searched from, so it cannot honestly be called "inside" a box.
fn has_free_point(c: &Aabb, grown: &[Aabb], bounds: &Aabb) -> Option<Vec3> {
    let steps = 6;
    for i in 0..=steps {
        for j in 0..=steps {
            for k in 0..=steps {
                let p = [0, 1, 2].map(|a| c.min[a] + [i, j, k][a] as f64 / steps as f64 * (c.max[a] - c.min[a]));
                // The planner counts a point on a grown face (within 1e-6) as inside the box.
                if bounds.contains(&p, 0.0) && !grown.iter().any(|o| o.contains(&p, 1e-6)) {
                    return Some(p);
                }
            }
        }
    }
    None
}

/// One seed's line for the log; panics naming the seed on any failure.
fn check_seed(seed: u64) -> String {
    let objects = 1 + (seed % 2) as usize;
    let obstacles = (seed % 4) as usize + 1;
    let text = generate(seed, objects, obstacles);
    let name = format!("gen-world --seed {seed} --objects {objects} --obstacles {obstacles}");
    let scn = Scenario::parse(&text, Path::new(&name)).unwrap_or_else(|e| panic!("{name}: generated an invalid file: {e}"));
    // No tick budget: it is wall-clock, and under two CPU burners (and a build) a seed then gave
    // up a reachable cuboid as "no progress towards it for 60 ticks". This test checks what the
    // geometry allows, so it flies the model, not the machine's load.
    let options = PlannerOptions { tick_budget_ms: None, ..PlannerOptions::default() };
    let r = simulate(&scn, &options, false);
    let s = &r.summary;
    let margin = scn.agent.safety_margin;
    assert!(margin > CLEARANCE_TOLERANCE_M, "{name}: a margin of {margin} m would make the clearance check empty");
    assert!(
        s.min_clearance_m >= margin - CLEARANCE_TOLERANCE_M,
        "{name}: min clearance {} m, margin {margin} m (tolerance {CLEARANCE_TOLERANCE_M} m)",
        s.min_clearance_m
    );
    assert_eq!(r.visited.len(), s.cuboids_total, "{name}: one flag per ground-truth cuboid");
    assert_eq!(r.visited.iter().filter(|v| **v).count(), s.cuboids_visited, "{name}");

    // The keep-out boxes the planner planned on, by the labels its reasons use.
    let boxes: Vec<(String, Aabb)> = scn
        .obstacles
        .iter()
        .map(|b| (box_label("the obstacle", b), *b))
        .chain(scn.objects.iter().map(|o| (box_label("the object", &o.bounds), o.bounds)))
        .collect();
    let grown: Vec<Aabb> = boxes.iter().map(|(_, b)| b.inflated(margin)).collect();
    let mut unreachable = 0;
    for (n, seen) in r.visited.iter().enumerate() {
        if *seen {
            continue;
        }
        unreachable += 1;
        let c = &r.cuboids[n].bounds;
        let why = s.unreachable.iter().find(|u| u.cuboid == n).unwrap_or_else(|| panic!("{name}: cuboid {n} neither visited nor reported"));
        let named = boxes.iter().position(|(label, _)| why.reason.contains(&format!("inside {label} (grown by the safety margin)")));
        let Some(i) = named else { panic!("{name}: cuboid {n} {c:?}: the reason names no keep-out box: {:?}", why.reason) };
        assert!(
            grown[i].contains(&c.centre(), 1e-6),
            "{name}: cuboid {n}'s centre {:?} is not inside {} grown by {margin} m",
            c.centre(),
            boxes[i].0
        );
        if let Some(p) = has_free_point(c, &grown, &scn.bounds) {
            panic!("{name}: cuboid {n} declared unreachable ({}), but {p:?} in it is free", why.reason);
        }
    }
    match s.status {
        MissionStatus::Complete => assert_eq!(unreachable, 0, "{name}: complete with cuboids left"),
        MissionStatus::Incomplete => {
            assert!(unreachable > 0, "{name}: incomplete with every cuboid visited");
            assert_eq!(s.unreachable.len(), unreachable, "{name}: only the cuboids not visited are reported");
            assert!(s.reason.as_ref().is_some_and(|r| r.contains("unreachable")), "{name}: {:?}", s.reason);
        }
        other => panic!("{name}: ended {}: {:?}", other.as_str(), s.reason),
    }
    format!(
        "seed {seed}: {} {}/{} visited, {} unreachable, min clearance {:.2} m, {} steps",
        s.status.as_str(),
        s.cuboids_visited,
        s.cuboids_total,
        s.unreachable.len(),
        s.min_clearance_m,
        s.search_steps
    )
}

fn run_seeds(seeds: std::ops::Range<u64>) {
    let lines: Vec<String> = seeds.map(check_seed).collect();
    eprintln!("{}", lines.join("\n"));
}

#[test]
fn random_worlds_seeds_0_to_9() {
    run_seeds(0..10);
}

#[test]
fn random_worlds_seeds_10_to_19() {
    run_seeds(10..20);
}

#[test]
fn random_worlds_seeds_20_to_29() {
    run_seeds(20..30);
}
