//! Stale and malformed samples: rejected with a counted reason, or held.

use std::time::Duration;

use interfaces::{monotonic_ns, services, CommandSample, FallbackCause, MapSample, PlannerStatus, StateSample, LAYOUT_VERSION};

use crate::support::*;

fn good_state(sequence: u64) -> StateSample {
    tests::valid_state(sequence, [60.0, 230.0, 10.0])
}

fn good_map() -> MapSample {
    let mut m = MapSample { version: 1, object_count: 1, obstacle_count: 1, monotonic_ns: monotonic_ns(), ..Default::default() };
    m.objects[0].bounds.min = [225.0, 180.0, 0.0];
    m.objects[0].bounds.max = [285.0, 240.0, 60.0];
    m.objects[0].search_distance = 27.0;
    m.objects[0].face_mask = 0b1111;
    m.obstacles[0].min = [400.0, 0.0, 0.0];
    m.obstacles[0].max = [410.0, 10.0, 10.0];
    m
}

/// Malformed samples of every kind reach real receivers (the planner: states and maps; the
/// controller: commands): each is rejected with a counted reason and nothing is done with it; a
/// state older than a tick is not planned on but answered with a flagged hold.
#[test]
fn bad_and_stale_samples_are_rejected_or_held_with_a_counted_reason() {
    // A 1 s tick: the fresh state must reach this SCHED_OTHER planner within one tick or it is
    // (rightly) answered as stale; under load 200 ms was not always enough (as in pipeline.rs).
    let mut run = Run::new("bad", 1000, Duration::from_secs(60));
    run.start("planner", "planner.json", &[]);
    run.start("controller", "controller.json", &[]);
    let node = services::create_node("test", &run.prefix).expect("node");
    let state_topic = services::state(&node).expect("state service");
    let map_tx = services::map(&node).expect("map service").sender().expect("map publisher");
    let command_topic = services::command(&node).expect("command service");
    let command_rx = command_topic.receiver().expect("command receiver");
    let command_tx = command_topic.sender().expect("command publisher");
    let state_tx = state_topic.sender().expect("state publisher");
    wait_for("planner and controller to subscribe", Duration::from_secs(20), || state_topic.subscriber_count() >= 2);

    let mut bad_maps = Vec::new();
    let mut m = good_map();
    m.object_count = 33;
    bad_maps.push(("capacity", m));
    let mut m = good_map();
    m.obstacle_count = 65;
    bad_maps.push(("capacity", m));
    let mut m = good_map();
    m.obstacles[0].min[0] = 420.0;
    bad_maps.push(("empty_box", m));
    let mut m = good_map();
    m.objects[0].bounds.max[2] = f64::NAN;
    bad_maps.push(("non_finite", m));
    let mut m = good_map();
    m.objects[0].search_distance = -1.0;
    bad_maps.push(("non_positive_distance", m));
    let mut m = good_map();
    m.layout_version = LAYOUT_VERSION + 1;
    bad_maps.push(("layout_version", m));
    let mut m = good_map();
    m.obstacles[0].max[0] = 5e6;
    bad_maps.push(("out_of_range", m));
    let mut m = good_map();
    m.objects[0].face_mask = 0;
    bad_maps.push(("face_mask", m));
    for (_, m) in &bad_maps {
        map_tx.send(m).expect("send map");
    }
    let mut bad_states = Vec::new();
    let mut s = good_state(0);
    s.velocity[1] = f64::INFINITY;
    bad_states.push(("non_finite", s));
    let mut s = good_state(1);
    s.position[0] = 1e7;
    bad_states.push(("out_of_range", s));
    bad_states.push(("layout_version", StateSample { layout_version: 1, ..good_state(2) }));
    bad_states.push(("unknown_enum", StateSample { valid: 7, ..good_state(3) }));
    bad_states.push(("timestamp", StateSample { monotonic_ns: 0, ..good_state(4) }));
    for (_, s) in &bad_states {
        state_tx.send(s).expect("send state");
    }
    // A state three ticks old, then a fresh one.
    state_tx.send(&StateSample { monotonic_ns: monotonic_ns() - 3 * run.tick_ms * 1_000_000, ..good_state(10) }).expect("send");
    let mut answers: Vec<CommandSample> = Vec::new();
    wait_for("the stale state's answer", Duration::from_secs(20), || {
        let _ = command_rx.drain(|c| answers.push(c));
        !answers.is_empty()
    });
    state_tx.send(&good_state(11)).expect("send");
    wait_for("the fresh state's answer", Duration::from_secs(20), || {
        let _ = command_rx.drain(|c| answers.push(c));
        answers.len() >= 2
    });
    let (stale, fresh) = (answers[0], answers[1]);
    assert_eq!((stale.state_sequence, fresh.state_sequence), (10, 11), "only the good states were answered");
    assert_eq!(stale.status, PlannerStatus::Hold as u32);
    assert_eq!(stale.fallback_cause, FallbackCause::StaleState as u32);
    assert_eq!(fresh.fallback_cause, FallbackCause::Preparing as u32, "no map accepted: still preparing");
    assert_eq!(fresh.map_version, 0, "no bad map was planned on");

    // Bad commands to the controller (the planner is the other publisher).
    let mut bad_commands = Vec::new();
    let cmd = |seq: u64| CommandSample {
        sequence: 1_000_000 + seq,
        state_sequence: 11,
        monotonic_ns: monotonic_ns(),
        state_monotonic_ns: monotonic_ns(),
        horizon: 1,
        ..Default::default()
    };
    bad_commands.push(("capacity", CommandSample { horizon: 33, ..cmd(0) }));
    bad_commands.push(("non_finite", CommandSample { force: [f64::NAN, 0.0, 0.0], ..cmd(1) }));
    bad_commands.push(("unknown_enum", CommandSample { status: 99, ..cmd(2) }));
    bad_commands.push(("layout_version", CommandSample { layout_version: 0, ..cmd(3) }));
    bad_commands.push(("out_of_range", CommandSample { force: [1e9, 0.0, 0.0], ..cmd(4) }));
    for (_, c) in &bad_commands {
        command_tx.send(c).expect("send command");
    }
    // Each bad command is logged as it is rejected (the first of each reason): wait for those
    // lines rather than a fixed time, so a loaded machine cannot end the run before they are read.
    wait_for("the controller to reject every bad command", Duration::from_secs(20), || {
        let log = run.log();
        bad_commands.iter().all(|(reason, _)| {
            log.lines().any(|l| l.starts_with("[controller] rejected command sample:") && l.contains(&format!("({reason}; 1 so far)")))
        })
    });
    assert!(run.alive("planner") && run.alive("controller"), "{}", run.log());
    drop((state_tx, map_tx, command_tx, command_rx, command_topic, state_topic, node));
    run.finish();

    let planner = run.report("planner.json");
    assert_eq!(u(&planner, &["maps_received"]), 0, "{planner:#}");
    assert_eq!(u(&planner, &["states_received"]), 2, "{planner:#}");
    assert_eq!(u(&planner, &["stale_holds"]), 1, "{planner:#}");
    for (topic, cases) in [("map", bad_maps.iter().map(|c| c.0).collect::<Vec<_>>()), ("state", bad_states.iter().map(|c| c.0).collect())] {
        for reason in &cases {
            let want = cases.iter().filter(|r| *r == reason).count() as u64;
            assert_eq!(planner["rejected"][topic][reason].as_u64(), Some(want), "{topic} {reason}: {:#}", planner["rejected"]);
        }
    }
    let controller = run.report("controller.json");
    for (reason, _) in &bad_commands {
        assert_eq!(controller["rejected"]["command"][reason].as_u64(), Some(1), "command {reason}: {:#}", controller["rejected"]);
    }
    assert!(run.log().contains("rejected map sample: count exceeds capacity"), "rejections are logged");
}
