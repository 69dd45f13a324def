//! A restarted planner node on a checkpoint taken before a change (the checkpoint file's own
//! refusals, another `CHECKPOINT_FORMAT` and another scenario, are unit tests in
//! `pipeline/checkpoint.rs`):
//!
//! - `a_restart_on_a_map_that_matches_in_part_keeps_only_the_matching_cuboids_visited`: the map
//!   after the restart has one object where it was and one moved by 2 m; the cuboids of the first
//!   keep their flags, those of the moved one start unvisited, and the next checkpoint says so.
//! - `search_steps_of_the_crashed_run_count_against_max_steps`: a node resumed at `max_steps - 2`
//!   solves two more steps and then ends on `max_steps`; a fresh node does not.

use std::path::Path;

use app::pipeline::checkpoint::{Checkpoint, CHECKPOINT_FORMAT};
use app::pipeline::planner_node::{NodeSettings, PlannerNode};
use crossbeam::channel::{unbounded, Receiver};
use interfaces::{MapSample, StateSample, LAYOUT_VERSION};
use planner::mission::{Job, MissionEnd, PlannerOptions, Worker, WorkerHooks};
use runtime::Timing;
use world::map::map_sample;
use world::scenario::Scenario;

const MS: u64 = 1_000_000;

fn fig6() -> Scenario {
    Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper-fig6.toml")).expect("the bundled scenario")
}

/// A node with a 1 s tick (the clock is passed in: nothing here waits on it).
fn node(scn: &Scenario, opt: &PlannerOptions) -> (PlannerNode, Receiver<Job>, Worker) {
    let (tx, rx) = unbounded();
    let settings = NodeSettings::new(Timing { tick_ms: 1000.0, deadline_fraction: 0.8 }, scn);
    let worker = Worker::new(scn.clone(), opt.clone(), WorkerHooks::default());
    (PlannerNode::new(settings, scn.clone(), opt.clone(), tx), rx, worker)
}

/// Runs every job the node has sent, feeding the outcomes back; returns how many were `Step`s.
fn run_jobs(node: &mut PlannerNode, jobs: &Receiver<Job>, worker: &mut Worker, now_ns: u64) -> usize {
    let mut steps = 0;
    while let Ok(job) = jobs.try_recv() {
        steps += matches!(job, Job::Step(_)) as usize;
        let out = worker.run(job).expect("an outcome");
        node.on_outcome(out, now_ns);
    }
    steps
}

fn map_of(scn: &Scenario, version: u32) -> MapSample {
    map_sample(&scn.objects.iter().collect::<Vec<_>>(), &scn.obstacles.iter().collect::<Vec<_>>(), version)
}

#[test]
fn a_restart_on_a_map_that_matches_in_part_keeps_only_the_matching_cuboids_visited() {
    let scn = fig6();
    assert_eq!(scn.objects.len(), 2, "fig6 has two objects");
    let opt = PlannerOptions::default();

    // The crashed run: its map's cuboids, of which object 0's and the first two of object 1's
    // were visited.
    let (mut first, jobs, mut worker) = node(&scn, &opt);
    first.resume(&Checkpoint {
        format: CHECKPOINT_FORMAT,
        scenario: scn.name.clone(),
        assessment_done: true,
        map_version: 0,
        search_steps: 0,
        cuboids: Vec::new(),
    });
    first.on_map(&map_of(&scn, 1), 0);
    run_jobs(&mut first, &jobs, &mut worker, 0);
    let mut cp = first.checkpoint().expect("a checkpoint once the model of map 1 is built");
    let objects: Vec<usize> = first.mission().visits().cuboids().iter().map(|c| c.object).collect();
    assert_eq!(objects.len(), cp.cuboids.len());
    assert!(objects.contains(&0) && objects.contains(&1), "{objects:?}");
    let mut of_object_1 = 0;
    for (c, &o) in cp.cuboids.iter_mut().zip(&objects) {
        c.visited = o == 0 || (o == 1 && of_object_1 < 2);
        of_object_1 += (o == 1) as usize;
    }
    let visited_before = cp.visited_count();

    // After the restart the map has object 1 moved 2 m along +x (a re-estimate of it).
    let mut moved = scn.clone();
    moved.objects[1].bounds.min[0] += 2.0;
    moved.objects[1].bounds.max[0] += 2.0;
    let (mut second, jobs, mut worker) = node(&scn, &opt);
    second.resume(&cp);
    second.on_map(&map_of(&moved, 1), 0);
    run_jobs(&mut second, &jobs, &mut worker, 0);
    let visits = second.mission().visits();
    assert_eq!(visits.len(), cp.cuboids.len(), "the same object, faces and distances: as many cuboids");
    for (n, (c, flag)) in visits.cuboids().iter().zip(visits.flags()).enumerate() {
        let expected = c.object == 0;
        assert_eq!(*flag, expected, "cuboid {n} of object {}: visited {flag}, expected {expected}", c.object);
    }
    let kept = visits.flags().iter().filter(|v| **v).count();
    assert!(kept > 0 && kept < visited_before, "{kept} of the {visited_before} visited cuboids kept");
    // What the restarted node persists next: the flags of its own map.
    let next = second.checkpoint().expect("the first checkpoint of the restarted node");
    assert_eq!(next.visited_count(), kept);
    assert!(next.assessment_done);
}

fn state(sequence: u64, scn: &Scenario) -> StateSample {
    StateSample {
        layout_version: LAYOUT_VERSION,
        valid: 1,
        sequence,
        monotonic_ns: (sequence + 1) * 1000 * MS,
        sim_time_s: sequence as f64,
        position: scn.agent.start,
        velocity: [0.0; 3],
        position_sigma_m: 0.0,
    }
}

/// Feeds states 0, 1, ... (answering each with the node's solve) until the mission ends or
/// `states` were fed; returns (states fed, step solves run).
fn fly(node: &mut PlannerNode, jobs: &Receiver<Job>, worker: &mut Worker, scn: &Scenario, states: u64) -> (u64, usize) {
    let mut solves = 0;
    for seq in 0..states {
        let s = state(seq, scn);
        node.on_state(&s, s.monotonic_ns + MS);
        solves += run_jobs(node, jobs, worker, s.monotonic_ns + 2 * MS);
        let (cmd, _) = node.poll(s.monotonic_ns + 2 * MS).expect("every state is answered");
        assert_eq!(cmd.state_sequence, seq);
        if node.is_done() {
            return (seq + 1, solves);
        }
    }
    (states, solves)
}

#[test]
fn search_steps_of_the_crashed_run_count_against_max_steps() {
    let scn = fig6();
    let max_steps = 5;
    let opt = PlannerOptions { max_steps: Some(max_steps), ..Default::default() };
    let checkpoint = |search_steps| Checkpoint {
        format: CHECKPOINT_FORMAT,
        scenario: scn.name.clone(),
        assessment_done: true,
        map_version: 1,
        search_steps,
        cuboids: Vec::new(),
    };

    // Resumed at max_steps - 2: two more search steps, then the state after them ends the mission.
    let (mut resumed, jobs, mut worker) = node(&scn, &opt);
    resumed.resume(&checkpoint(max_steps - 2));
    resumed.on_map(&map_of(&scn, 1), 0);
    run_jobs(&mut resumed, &jobs, &mut worker, 0);
    let (fed, solves) = fly(&mut resumed, &jobs, &mut worker, &scn, 10);
    assert_eq!(resumed.mission().end(), Some(&MissionEnd::MaxSteps), "ended {:?}", resumed.mission().end());
    assert_eq!((fed, solves), (3, 2), "states fed and steps solved after the restart");
    assert_eq!(resumed.mission().search_steps(), max_steps);

    // A fresh node flies the same three states and goes on.
    let (mut fresh, jobs, mut worker) = node(&scn, &opt);
    fresh.on_map(&map_of(&scn, 1), 0);
    run_jobs(&mut fresh, &jobs, &mut worker, 0);
    let (fed, solves) = fly(&mut fresh, &jobs, &mut worker, &scn, 3);
    assert_eq!((fed, solves), (3, 3));
    assert!(!fresh.is_done() && fresh.mission().search_steps() == 3, "{:?}", fresh.mission().end());
}
