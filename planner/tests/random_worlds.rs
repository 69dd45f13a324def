//! Random worlds (`planner gen-world`): over 30 seeds, the flown path never comes closer than 0 m
//! to any box, and every cuboid is either visited or reported unreachable with a reason.

use std::path::Path;

use planner::mission::summary::MissionStatus;
use planner::mission::PlannerOptions;
use planner::scenario::Scenario;
use planner::simulate::simulate;
use planner::world_gen::generate;

fn run_seeds(seeds: std::ops::Range<u64>) -> Vec<String> {
    let mut lines = Vec::new();
    for seed in seeds {
        let objects = 1 + (seed % 2) as usize;
        let obstacles = (seed % 4) as usize + 1;
        let text = generate(seed, objects, obstacles);
        let name = format!("gen-world --seed {seed} --objects {objects} --obstacles {obstacles}");
        let scn = Scenario::parse(&text, Path::new(&name)).unwrap_or_else(|e| panic!("{name}: generated an invalid file: {e}"));
        let r = simulate(&scn, &PlannerOptions::default(), false);
        let s = &r.summary;
        assert!(s.min_clearance_m >= 0.0, "{name}: min clearance {} m", s.min_clearance_m);
        for (n, seen) in r.visited.iter().enumerate() {
            let why = s.unreachable.iter().find(|u| u.cuboid == n);
            assert!(*seen || why.is_some_and(|u| !u.reason.is_empty()), "{name}: cuboid {n} neither visited nor reported");
        }
        if s.status != MissionStatus::Complete {
            assert!(s.reason.as_ref().is_some_and(|r| !r.is_empty()), "{name}: incomplete without a reason");
        }
        lines.push(format!(
            "seed {seed}: {} {}/{} visited, {} unreachable, min clearance {:.2} m, {} steps",
            s.status.as_str(),
            s.cuboids_visited,
            s.cuboids_total,
            s.unreachable.len(),
            s.min_clearance_m,
            s.search_steps
        ));
    }
    for l in &lines {
        eprintln!("{l}");
    }
    lines
}

#[test]
fn random_worlds_seeds_0_to_9() {
    assert_eq!(run_seeds(0..10).len(), 10);
}

#[test]
fn random_worlds_seeds_10_to_19() {
    assert_eq!(run_seeds(10..20).len(), 10);
}

#[test]
fn random_worlds_seeds_20_to_29() {
    assert_eq!(run_seeds(20..30).len(), 10);
}
