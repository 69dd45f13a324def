//! `planner launch --vehicle mock-px4`: the planner flies the mock autopilot through the PX4
//! bridge, over real UDP sockets, real MAVLink framing and real iceoryx2, in real time (a tick is
//! the scenario's dT); and the map stand-in (`estimator_stub --map-only`) maps from the states that
//! another process publishes. Bounds are the (stream >= 20 Hz, no gap over 100 ms, OFFBOARD
//! within 2 s), measured by the bridge and by the mock.

use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use app::cli::{LaunchArgs, Vehicle};
use interfaces::{monotonic_ns, services, StateSample, LAYOUT_VERSION};
use serde_json::Value;
use tests::{bin_dir, repo_root, under_watchdog};

/// The setpoint stream's bounds in these tests, the same as the bridge's own tests
/// (`px4_bridge/tests/common/mod.rs`, which says why they are generous): a regression guard,
/// not the 100 ms target, which every run reports.
const STREAM_MIN_RATE_HZ: f64 = 19.0;
const STREAM_LARGEST_GAP_MS: f64 = 250.0;
const STREAM_GAPS_OVER_100MS: f64 = 2.0;

fn launch_args(scenario: &str, prefix: &str, out: &Path) -> LaunchArgs {
    let mut a = match app::cli::parse(&["launch".into(), scenario.into()]).expect("defaults parse").command {
        app::cli::Command::Launch(a) => a,
        _ => unreachable!(),
    };
    a.scenario = repo_root().join(scenario);
    a.vehicle = Vehicle::MockPx4;
    a.prefix = prefix.into();
    a.out = Some(out.to_path_buf());
    a.summary_json = Some(out.join("summary.json"));
    a.quiet = true;
    a
}

/// Runs the launch to its end under a watchdog; the summary JSON.
fn run_launch(name: &str, a: &LaunchArgs, limit: Duration) -> Value {
    for bin in ["px4_bridge", "mock_px4"] {
        assert!(bin_dir().join(bin).exists(), "{bin} missing: cargo build --release --workspace --bins");
    }
    let log = std::fs::File::create(std::env::temp_dir().join(format!("sar-px4-launch-{name}.log"))).unwrap();
    let mut child = Command::new(bin_dir().join("planner"))
        .args(a.to_argv())
        .current_dir(repo_root())
        .stdout(Stdio::null())
        .stderr(log)
        .process_group(0)
        .spawn()
        .expect("planner launch");
    let pgid = child.id() as i32;
    let status = under_watchdog(pgid, limit, name, || child.wait().expect("wait"));
    let path = a.summary_json.clone().unwrap();
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e} (launch exited {status})", path.display()));
    serde_json::from_str(&text).expect("summary JSON")
}

fn f(v: &Value, path: &[&str]) -> f64 {
    path.iter().fold(v, |x, p| &x[*p]).as_f64().unwrap_or_else(|| panic!("{path:?} not a number in {v}"))
}

#[test]
fn fig5_through_the_bridge_and_the_mock_completes_with_a_steady_setpoint_stream() {
    let out = std::env::temp_dir().join(format!("sar-px4-fig5-{}", std::process::id()));
    let a = launch_args("scenarios/paper-fig5.toml", &format!("sarpx4fig5_{}_", std::process::id()), &out);
    let s = run_launch("fig5", &a, Duration::from_secs(400));
    let v = &s["vehicle"];
    eprintln!("status {} clearance {} vehicle {}", s["status"], s["min_clearance_m"], v);
    assert_eq!(s["status"], "complete", "{}", s["reason"]);
    assert!(f(&s, &["min_clearance_m"]) >= 0.0);
    assert_eq!(s["pipeline"]["path_source"], "recorded states (state service)");
    assert!(f(&s, &["pipeline", "states_recorded"]) >= f(&s, &["search_steps"]));
    assert!(f(v, &["setpoint_rate_hz"]) >= STREAM_MIN_RATE_HZ, "rate {}", v["setpoint_rate_hz"]);
    assert!(f(v, &["setpoint_largest_gap_ms"]) <= STREAM_LARGEST_GAP_MS, "gap {}", v["setpoint_largest_gap_ms"]);
    assert!(f(v, &["setpoint_gaps_over_100ms"]) <= STREAM_GAPS_OVER_100MS, "gaps {}", v["setpoint_gaps_over_100ms"]);
    assert!(f(v, &["time_to_offboard_s"]) < 2.0, "OFFBOARD after {} s", v["time_to_offboard_s"]);
    assert!(v["failsafes"].as_array().unwrap().is_empty(), "{}", v["failsafes"]);
    assert!(v["mock"]["failsafes"].as_array().unwrap().is_empty(), "{}", v["mock"]["failsafes"]);
    assert!(f(v, &["mock", "offboard_setpoint_rate_hz"]) >= STREAM_MIN_RATE_HZ);
    assert!(f(v, &["commands_flown"]) > 0.0);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn late_solves_do_not_thin_the_setpoint_stream() {
    let out = std::env::temp_dir().join(format!("sar-px4-late-{}", std::process::id()));
    let mut a = launch_args("scenarios/paper-fig5.toml", &format!("sarpx4late_{}_", std::process::id()), &out);
    // Every P2 solve takes 1.5 ticks longer than its deadline allows; 25 s of it.
    a.solve_delay_ms = Some(1500);
    a.timeout_s = Some(25.0);
    let s = run_launch("late", &a, Duration::from_secs(120));
    let v = &s["vehicle"];
    eprintln!("status {} vehicle {}", s["status"], v);
    assert_eq!(s["status"], "aborted", "the timeout ends it: {}", s["reason"]);
    assert!(f(&s, &["pipeline", "solves_late"]) > 0.0, "the solves were late");
    assert!(f(v, &["setpoint_rate_hz"]) >= STREAM_MIN_RATE_HZ, "rate {}", v["setpoint_rate_hz"]);
    assert!(f(v, &["setpoint_largest_gap_ms"]) <= STREAM_LARGEST_GAP_MS, "gap {}", v["setpoint_largest_gap_ms"]);
    assert!(v["mock"]["failsafes"].as_array().unwrap().is_empty(), "{}", v["mock"]["failsafes"]);
    assert!(f(&s, &["min_clearance_m"]) >= 0.0);
    let _ = std::fs::remove_dir_all(&out);
}

/// The map stand-in alone, fed by a test publisher of states: nothing within range at the start,
/// the first object once a state comes within `--sensing-range` of it.
#[test]
fn the_map_stand_in_maps_from_any_publishers_states() {
    let prefix = format!("sarmapper_{}_", std::process::id());
    let scenario = repo_root().join("scenarios/integrated-fig6.toml");
    let scn_text = std::fs::read_to_string(&scenario).unwrap();
    assert!(scn_text.contains("[assessment]"), "the scenario maps as it flies");
    let node = services::create_node("test_vehicle", &prefix).unwrap();
    let state_tx = services::state(&node).unwrap().sender().unwrap();
    let map_rx = services::map(&node).unwrap().receiver().unwrap();
    let mut mapper = Command::new(bin_dir().join("estimator_stub"))
        .args(["--map-only", "--scenario", &scenario.display().to_string(), "--prefix", &prefix, "--tick-ms", "100"])
        .args(["--sensing-range", "30", "--rt-priority", "0"])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let wait_map = |want: &dyn Fn(&interfaces::MapSample) -> bool| {
        let t0 = Instant::now();
        let mut seen = None;
        while t0.elapsed() < Duration::from_secs(20) {
            let _ = map_rx.drain(|m| seen = Some(m));
            if seen.as_ref().is_some_and(want) {
                return seen.unwrap();
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        panic!("no such map within 20 s; last {seen:?}");
    };
    let first = wait_map(&|_| true);
    let objects_at_start = first.object_count;
    // A state next to the first object: it must be revealed.
    let scn = world::scenario::Scenario::load(&scenario).unwrap();
    let in_map = |m: &interfaces::MapSample, b: &world::model::geometry::Aabb| {
        m.objects[..m.object_count as usize].iter().any(|o| o.bounds.min == b.min && o.bounds.max == b.max)
    };
    let target = scn.objects.iter().map(|o| o.bounds).find(|b| !in_map(&first, b)).expect("an object not seen from the start");
    let near = [target.min[0] - 5.0, (target.min[1] + target.max[1]) / 2.0, (target.min[2] + target.max[2]) / 2.0];
    let t0 = Instant::now();
    let mut seq = 0;
    let revealed = loop {
        let s = StateSample {
            layout_version: LAYOUT_VERSION,
            valid: 1,
            sequence: seq,
            monotonic_ns: monotonic_ns(),
            sim_time_s: seq as f64,
            position: near,
            velocity: [0.0; 3],
            position_sigma_m: 0.0,
        };
        state_tx.send(&s).unwrap();
        seq += 1;
        let mut got = None;
        let _ = map_rx.drain(|m| got = Some(m));
        if let Some(m) = got.filter(|m| m.object_count > objects_at_start) {
            break m;
        }
        assert!(t0.elapsed() < Duration::from_secs(20), "object never revealed");
        std::thread::sleep(Duration::from_millis(100));
    };
    assert!(revealed.version > first.version);
    assert!(in_map(&revealed, &target), "the revealed object is the one the vehicle came near");
    // SAFETY: kill(2) on the child we started.
    unsafe { libc::kill(mapper.id() as i32, libc::SIGTERM) };
    let _ = mapper.wait();
}
