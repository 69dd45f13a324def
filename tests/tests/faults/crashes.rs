//! `kill -9` of each process, and the restart that picks the mission up again.

use std::path::Path;
use std::time::Duration;

use interfaces::{services, ActuationSource, CommandSample, Phase};
use serde_json::Value;

use crate::support::*;

/// `kill -9` of the planner mid-search: the controller holds; the restarted planner resumes from
/// its checkpoint (the visited cuboids stay visited, not flown to again) and completes the mission.
#[test]
fn killed_planner_resumes_the_mission_from_its_checkpoint() {
    let mut run = Run::new("planner", 150, Duration::from_secs(110));
    let checkpoint = run.path("checkpoint.json");
    let cp_flag = checkpoint.to_string_lossy().to_string();
    run.start("planner", "planner1.json", &["--checkpoint", &cp_flag]);
    run.start("controller", "controller.json", &[]);
    run.start("estimator", "estimator.json", &[]);
    let node = services::create_node("test", &run.prefix).expect("node");
    let commands = services::command(&node).expect("command service").receiver().expect("command receiver");
    let mut latest: Option<CommandSample> = None;
    let drain = |latest: &mut Option<CommandSample>| {
        let _ = commands.drain(|c| *latest = Some(c));
    };
    // Mid-search: a quarter of the cuboids visited, and the checkpoint on disk says so.
    let checkpointed = |p: &Path| -> u64 {
        std::fs::read_to_string(p)
            .ok()
            .and_then(|t| serde_json::from_str::<Value>(&t).ok())
            .map_or(0, |v| v["cuboids"].as_array().map_or(0, |c| c.iter().filter(|c| c["visited"] == true).count() as u64))
    };
    wait_for("4 cuboids visited and checkpointed", Duration::from_secs(45), || {
        drain(&mut latest);
        latest.is_some_and(|c| c.cuboids_visited >= 4) && checkpointed(&checkpoint) >= 4
    });
    let total = latest.map_or(0, |c| c.cuboids_total);
    run.kill9("planner");
    let _ = commands.drain(|_| {});
    let before = checkpointed(&checkpoint);
    assert!(before < total as u64, "killed mid-search: {before} of {total}");
    // The controller holds (brakes) while no commands come; the others keep running.
    std::thread::sleep(Duration::from_millis(8 * run.tick_ms));
    assert!(run.alive("controller") && run.alive("estimator"), "{}", run.log());

    run.start("planner", "planner2.json", &["--checkpoint", &cp_flag]);
    let mut first_search: Option<CommandSample> = None;
    let mut done = false;
    wait_for("the resumed mission to finish", Duration::from_secs(70), || {
        let _ = commands.drain(|c| {
            if c.map_version > 0 && first_search.is_none() {
                first_search = Some(c);
            }
            done |= c.phase == Phase::Done as u32;
        });
        done
    });
    drop(commands);
    drop(node);
    run.finish();

    let first = first_search.expect("a command of the restarted planner on its map");
    assert!(
        first.cuboids_visited as u64 >= before,
        "restarted planner starts with {} visited, checkpoint had {before}",
        first.cuboids_visited
    );
    let p2 = run.report("planner2.json");
    assert_eq!(p2["end"], "complete", "{p2:#}");
    assert_eq!(u(&p2, &["resumed", "cuboids_visited"]), before, "{:#}", p2["resumed"]);
    assert_eq!(p2["resumed"]["assessment_done"], true);
    assert!(p2["cuboids"].as_array().is_some_and(|c| c.iter().all(|c| c[2] == true)), "every cuboid visited in the end");
    let controller = run.report("controller.json");
    assert!(u(&controller, &["deadline_misses"]) >= 3, "the controller held while the planner was down: {controller:#}");
    assert!(u(&controller, &["command_outages"]) >= 1, "{controller:#}");
    assert!(u(&controller, &["publisher_restarts"]) >= 1, "the restarted planner's commands were taken: {controller:#}");
    assert!(empty(&controller["rejected"]), "nothing rejected (no out_of_order after the restart): {controller:#}");
}

/// `kill -9` of the estimator, then of the controller: the other two keep running and report the
/// stale input; each restarted process picks up (no shared-memory resource blocks it, its
/// restarted sequence numbers are accepted) and commands flow to the plant again.
#[test]
fn killed_estimator_and_controller_are_restarted_and_the_loop_resumes() {
    let mut run = Run::new("stubs", 150, Duration::from_secs(90));
    run.start("planner", "planner.json", &[]);
    run.start("controller", "controller1.json", &[]);
    run.start("estimator", "estimator1.json", &[]);
    let node = services::create_node("test", &run.prefix).expect("node");
    let commands = services::command(&node).expect("command service").receiver().expect("command receiver");
    let actuations = services::actuation(&node).expect("actuation service").receiver().expect("actuation receiver");
    // Counts the commands (planner) and command-sourced actuations (controller) since `reset`.
    let (mut cmds, mut acts) = (0usize, 0usize);
    let count = |cmds: &mut usize, acts: &mut usize| {
        let _ = commands.drain(|_| *cmds += 1);
        let _ = actuations.drain(|s| *acts += (s.source == ActuationSource::Command as u32) as usize);
    };
    let reset = |cmds: &mut usize, acts: &mut usize| {
        count(cmds, acts);
        (*cmds, *acts) = (0, 0);
    };
    // The loop runs: the planner answers states and the controller actuates from its commands.
    wait_for("the loop to run", Duration::from_secs(20), || {
        count(&mut cmds, &mut acts);
        cmds >= 3 && acts >= 3
    });
    assert!(run.alive("planner") && run.alive("controller") && run.alive("estimator"), "{}", run.log());

    run.kill9("estimator");
    // Eight ticks without states: the planner's state watch and the plant's braking need that long.
    std::thread::sleep(Duration::from_millis(8 * run.tick_ms));
    assert!(run.alive("planner") && run.alive("controller"), "{}", run.log());
    reset(&mut cmds, &mut acts);
    run.start("estimator", "estimator2.json", &[]);
    wait_for("commands for the restarted estimator's states", Duration::from_secs(20), || {
        count(&mut cmds, &mut acts);
        cmds >= 3 && acts >= 3
    });

    run.kill9("controller");
    std::thread::sleep(Duration::from_millis(8 * run.tick_ms));
    assert!(run.alive("planner") && run.alive("estimator"), "{}", run.log());
    reset(&mut cmds, &mut acts);
    run.start("controller", "controller2.json", &[]);
    // Ten command-sourced actuations of the new controller: the flight log's last eight ticks
    // (checked below) are then after its restart.
    wait_for("the restarted controller to actuate from commands", Duration::from_secs(20), || {
        count(&mut cmds, &mut acts);
        acts >= 10
    });
    drop((commands, actuations, node));
    run.finish();

    let planner = run.report("planner.json");
    assert!(u(&planner, &["state_outages"]) >= 1, "the planner reported the dead estimator: {planner:#}");
    assert!(u(&planner, &["publisher_restarts"]) >= 1, "{planner:#}");
    assert!(empty(&planner["rejected"]), "the restarted estimator's states were taken: {:#}", planner["rejected"]);
    let est = run.report("estimator2.json");
    assert!(u(&est, &["actuation_outages"]) >= 1, "the estimator reported the dead controller: {est:#}");
    assert!(u(&est, &["missing_actuations"]) >= 3, "the plant braked while the controller was down");
    assert!(u(&est, &["publisher_restarts"]) >= 1, "{est:#}");
    assert!(empty(&est["rejected"]), "{:#}", est["rejected"]);
    // After the controller's restart the plant is actuated by commands again (the per-tick
    // records are in the report's flight log, one JSON record a line).
    let log = std::fs::read_to_string(est["flight_log"].as_str().expect("flight log path")).expect("flight log");
    let ticks: Vec<Value> =
        log.lines().map(|l| serde_json::from_str::<Value>(l).expect("record parses")).filter(|r| r["record"] == "tick").collect();
    let tail = &ticks[ticks.len().saturating_sub(8)..];
    assert!(tail.iter().filter(|t| t["applied_source"] == "command").count() >= 5, "{tail:#?}\n{}", run.log());
    let c2 = run.report("controller2.json");
    assert!(u(&c2, &["commands_applied"]) >= 5, "{c2:#}");
    assert!(empty(&c2["rejected"]), "{:#}", c2["rejected"]);
}
