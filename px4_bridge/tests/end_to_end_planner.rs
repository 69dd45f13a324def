//! The real planner flying the mock through the bridge, in real time (a tick is dT = 1 s):
//! `paper-fig5` to completion, and a run whose P2 solves are all late (`--solve-delay-ms`), which
//! must not thin the setpoint stream. The map stand-in is a MapSample publisher in the test (the
//! scenario's object). Ignored by default: it needs the planner's binary
//! (`cargo build --release -p app --bin planner`) and takes minutes:
//! `cargo test --release -p px4_bridge --test end_to_end_planner -- --ignored --nocapture`.

mod common;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use iceoryx2::prelude::*;
use interfaces::{monotonic_ns, services, CommandSample, MapSample, Phase, WireBox, WireObject, LAYOUT_VERSION};

use common::*;

const S: Duration = Duration::from_secs(1);
/// `scenarios/paper-fig5.toml`: the cube, and the start (PX4's home is 10 m below it).
const CUBE: WireBox = WireBox { min: [225.0, 180.0, 0.0], max: [285.0, 240.0, 60.0] };
const ORIGIN: &str = "60,230,0";
/// `scenarios/paper-fig5.toml`'s `[bounds]`.
const BOUNDS: &str = "0,0,0,600,400,120";

fn planner_bin() -> std::path::PathBuf {
    let p = bridge_bin().with_file_name("planner");
    assert!(p.exists(), "{} is missing: cargo build --release -p app --bin planner", p.display());
    p
}

fn scenario() -> String {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper-fig5.toml").display().to_string()
}

/// Publishes the scenario's map and watches the commands.
struct Mapper {
    last_command: Arc<Mutex<Option<CommandSample>>>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Mapper {
    fn start(prefix: &str) -> Self {
        let (last_command, stop) = (Arc::new(Mutex::new(None)), Arc::new(AtomicBool::new(false)));
        let (lc, st, prefix) = (last_command.clone(), stop.clone(), prefix.to_string());
        let thread = std::thread::spawn(move || {
            let node = services::create_node("test_mapper", &prefix).unwrap();
            let map_tx = services::map(&node).unwrap().sender().unwrap();
            let command_rx = services::command(&node).unwrap().receiver().unwrap();
            let waitset = services::waitset().unwrap();
            let _g = waitset.attach_notification(command_rx.listener()).unwrap();
            let mut map = MapSample { layout_version: LAYOUT_VERSION, version: 1, object_count: 1, ..Default::default() };
            map.objects[0] = WireObject { bounds: CUBE, search_distance: 27.0, face_mask: 0b1111, searched_mask: 0 };
            map.monotonic_ns = monotonic_ns();
            map_tx.send(&map).unwrap();
            while !st.load(Ordering::Relaxed) {
                let _ = waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, Duration::from_millis(200));
                command_rx.drain(|c| *lc.lock().unwrap() = Some(c)).unwrap();
                // A late subscriber (the planner) gets the map from the history.
                map_tx.update_connections();
            }
        });
        Mapper { last_command, stop, thread: Some(thread) }
    }
}

impl Drop for Mapper {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Distance from an ENU point to the cube (0 inside).
fn clearance(p: [f64; 3]) -> f64 {
    let d: Vec<f64> = (0..3).map(|i| (CUBE.min[i] - p[i]).max(p[i] - CUBE.max[i]).max(0.0)).collect();
    let outside = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    if outside > 0.0 {
        outside
    } else {
        -(0..3).map(|i| (p[i] - CUBE.min[i]).min(CUBE.max[i] - p[i])).fold(f64::INFINITY, f64::min)
    }
}

fn run(name: &str, planner_extra: &[&str], until_done: bool, window: Duration) {
    let _clean = PrefixCleanup(prefix(name));
    let dir = scratch(name);
    let port = free_port();
    let prefix = prefix(name);
    let (br, mr, pr) = (dir.join("bridge.json"), dir.join("mock.json"), dir.join("planner.json"));
    let mapper = Mapper::start(&prefix);
    // Real time: a tick is the scenario's dT = 1 s.
    let mut bridge = spawn(
        &bridge_bin(),
        &bridge_args(port, &prefix, &br, &["--origin", ORIGIN, "--start", "60,230,10", "--bounds", BOUNDS, "--tick-ms", "1000"]),
        &dir,
        "bridge",
    );
    let mut planner_args: Vec<String> =
        ["node", "--scenario", &scenario(), "--prefix", &prefix, "--tick-ms", "1000", "--report", &pr.display().to_string()]
            .iter()
            .map(|s| s.to_string())
            .collect();
    planner_args.extend(planner_extra.iter().map(|s| s.to_string()));
    let mut planner = spawn(&planner_bin(), &planner_args, &dir, "planner");
    let mut mock = spawn(&mock_bin(), &mock_args(port, &mr, &[]), &dir, "mock");
    wait_log(&dir, "bridge", "offboard: OFFBOARD", 20 * S);
    if until_done {
        wait_for("the mission done", 600 * S, || mapper.last_command.lock().unwrap().is_some_and(|c| c.phase == Phase::Done as u32));
    } else {
        std::thread::sleep(window);
    }
    let last = mapper.last_command.lock().unwrap().unwrap();
    stop(&mut planner, 20 * S);
    stop(&mut bridge, 5 * S);
    stop(&mut mock, 5 * S);
    drop(mapper);
    let b = read_json(&br);
    let m = read_json(&mr);
    let origin = [60.0, 230.0, 0.0];
    let min_clearance =
        samples(&mr).iter().map(|s| clearance([s[2] + origin[0], s[1] + origin[1], -s[3] + origin[2]])).fold(f64::INFINITY, f64::min);
    eprintln!("{name}: last command phase {} cuboids {}/{}", last.phase, last.cuboids_visited, last.cuboids_total);
    eprintln!("{name}: bridge stream {}", b["setpoint_stream"]);
    eprintln!(
        "{name}: time to OFFBOARD ack {} s, HEARTBEAT {} s",
        b["first_heartbeat_to_offboard_ack_s"], b["first_heartbeat_to_offboard_heartbeat_s"]
    );
    eprintln!("{name}: command receive latency {}", b["command_receive_latency"]);
    eprintln!(
        "{name}: latency {} deadline holds {} commands flown {}",
        b["command_to_setpoint_latency"], b["deadline_holds"], b["commands_flown"]
    );
    eprintln!("{name}: mock failsafes {} max speed {} min clearance {min_clearance:.2} m", m["failsafes"], m["max_speed"]);
    eprintln!("{name}: bridge failsafes {}", b["failsafes"]);
    assert!(b["setpoint_stream"]["rate_hz"].as_f64().unwrap() >= STREAM_MIN_RATE_HZ);
    assert!(b["setpoint_stream"]["largest_gap_ms"].as_f64().unwrap() <= STREAM_LARGEST_GAP_MS);
    assert!(m["failsafes"].as_array().unwrap().is_empty());
    assert!(min_clearance >= 0.0, "inside the cube: {min_clearance}");
    if until_done {
        assert_eq!(last.cuboids_visited, last.cuboids_total, "complete");
    }
}

#[test]
#[ignore = "minutes of real time; needs target/release/planner"]
fn paper_fig5_through_the_bridge_and_the_mock() {
    run("e2e_fig5", &[], true, Duration::ZERO);
}

#[test]
#[ignore = "a minute of real time; needs target/release/planner"]
fn late_solves_do_not_thin_the_stream() {
    run("e2e_late", &["--solve-delay-ms", "900"], false, 60 * S);
}

#[test]
#[ignore = "a minute of real time; needs target/release/planner"]
fn kill_9_of_the_planner_mid_search_holds_then_loiters() {
    let name = "e2e_kill_planner";
    let _clean = PrefixCleanup(prefix(name));
    let dir = scratch(name);
    let port = free_port();
    let prefix = prefix(name);
    let (br, mr) = (dir.join("bridge.json"), dir.join("mock.json"));
    let mapper = Mapper::start(&prefix);
    let listener = TestPlanner::listen(&prefix);
    let mut bridge = spawn(
        &bridge_bin(),
        &bridge_args(port, &prefix, &br, &["--origin", ORIGIN, "--start", "60,230,10", "--bounds", BOUNDS, "--tick-ms", "1000"]),
        &dir,
        "bridge",
    );
    let planner_args: Vec<String> =
        ["node", "--scenario", &scenario(), "--prefix", &prefix, "--tick-ms", "1000"].iter().map(|s| s.to_string()).collect();
    let mut planner = spawn(&planner_bin(), &planner_args, &dir, "planner");
    let mut mock = spawn(&mock_bin(), &mock_args(port, &mr, &[]), &dir, "mock");
    wait_log(&dir, "bridge", "offboard: OFFBOARD", 20 * S);
    wait_for("mid-search", 300 * S, || {
        mapper.last_command.lock().unwrap().is_some_and(|c| c.cuboids_visited >= 2 && c.phase == Phase::Search as u32)
    });
    wait_for("moving", 30 * S, || listener.speed().is_some_and(|v| v > 1.0));
    let speed_at_kill = listener.speed().unwrap();
    planner.kill().unwrap(); // SIGKILL
    let killed = std::time::Instant::now();
    planner.wait().unwrap();
    wait_log(&dir, "mock", "OFFBOARD -> AUTO.LOITER", 10 * S);
    let to_loiter = killed.elapsed().as_secs_f64();
    let at_loiter = listener.position().unwrap();
    let rest = wait_for("at rest", 30 * S, || listener.speed().is_some_and(|v| v < 0.1));
    let rest_at = listener.position().unwrap();
    drop(listener);
    stop(&mut bridge, 5 * S);
    stop(&mut mock, 5 * S);
    drop(mapper);
    let b = read_json(&br);
    let m = read_json(&mr);
    eprintln!(
        "{name}: speed {speed_at_kill:.2} m/s at the kill; LOITER in the mock {to_loiter:.3} s after the kill; at rest {:.2} s later, {:.2} m on",
        rest.as_secs_f64(),
        (0..3).map(|i| (rest_at[i] - at_loiter[i]).powi(2)).sum::<f64>().sqrt()
    );
    eprintln!("{name}: bridge failsafes {} deadline holds {} stream {}", b["failsafes"], b["deadline_holds"], b["setpoint_stream"]);
    eprintln!("{name}: mock failsafes {} timeline {}", m["failsafes"], m["mode_timeline"]);
    assert!(to_loiter <= 3.5, "{to_loiter} s");
    assert_eq!(b["failsafes"][0]["kind"], "planner_loss");
    assert!(m["failsafes"].as_array().unwrap().is_empty());
    assert!(b["setpoint_stream"]["largest_gap_ms"].as_f64().unwrap() <= STREAM_LARGEST_GAP_MS);
}
