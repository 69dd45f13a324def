//! The bridge against the mock autopilot, over real UDP sockets and real iceoryx2: takeover,
//! time to OFFBOARD, the setpoint stream, the failsafes and the pilot's authority, link faults.
//! Needs the mock's binary (`cargo build --release -p mock_px4`, or test the whole workspace).
//! The tests run one at a time (timing on a shared machine).

mod common;

use std::sync::atomic::Ordering;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use common::*;

static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

const S: Duration = Duration::from_secs(1);

fn f(v: &serde_json::Value, path: &[&str]) -> f64 {
    let mut x = v;
    for p in path {
        x = &x[*p];
    }
    x.as_f64().unwrap_or_else(|| panic!("{path:?} not a number in {v}"))
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

#[test]
fn takes_over_from_loiter_without_a_jump_and_streams_steadily_without_any_command() {
    let _g = serial();
    let _clean = PrefixCleanup(prefix("takeover"));
    let dir = scratch("takeover");
    let port = free_port();
    let (br, mr) = (dir.join("bridge.json"), dir.join("mock.json"));
    let mut bridge = spawn(&bridge_bin(), &bridge_args(port, &prefix("takeover"), &br, &["--planner-loss-s", "60"]), &dir, "bridge");
    wait_log(&dir, "bridge", "ready", 10 * S);
    let mut mock = spawn(&mock_bin(), &mock_args(port, &mr, &[]), &dir, "mock");
    wait_log(&dir, "bridge", "offboard: OFFBOARD", 10 * S);
    // The measurement window: 6 s in OFFBOARD with no planner at all.
    std::thread::sleep(6 * S);
    // The hand-back: AUTO.LOITER asked for, streamed until the mock's HEARTBEAT (1 Hz) shows it.
    stop(&mut bridge, 10 * S);
    stop(&mut mock, 5 * S);
    let b = read_json(&br);
    let m = read_json(&mr);
    eprintln!("bridge: {}", serde_json::to_string(&b["setpoint_stream"]).unwrap());
    eprintln!("mock setpoints: {}", serde_json::to_string(&m["setpoints"]).unwrap());
    let to_offboard = f(&b, &["first_heartbeat_to_offboard_ack_s"]);
    eprintln!(
        "first HEARTBEAT -> OFFBOARD: {to_offboard:.3} s (ack), {:.3} s (HEARTBEAT)",
        b["first_heartbeat_to_offboard_heartbeat_s"].as_f64().unwrap_or(f64::NAN)
    );
    assert!(to_offboard < 2.0, "time to OFFBOARD {to_offboard} s");
    assert!(f(&b, &["setpoint_stream", "rate_hz"]) >= STREAM_MIN_RATE_HZ);
    assert!(f(&b, &["setpoint_stream", "largest_gap_ms"]) <= STREAM_LARGEST_GAP_MS);
    assert!(f(&b, &["setpoint_stream", "gaps_over_100ms"]) <= STREAM_GAPS_OVER_100MS);
    assert!(f(&m, &["setpoints", "offboard_rate_hz"]) >= STREAM_MIN_RATE_HZ, "the mock's view of the rate");
    assert!(f(&m, &["setpoints", "offboard_largest_gap_ms"]) <= STREAM_LARGEST_GAP_MS, "the mock's view of the largest gap");
    assert!(m["failsafes"].as_array().unwrap().is_empty(), "handed back, not left to PX4's failsafe: {}", m["failsafes"]);
    assert_eq!(b["final_phase"], "handed_back");
    assert_eq!(b["handback"]["outcome"], "out_of_offboard", "{}", b["handback"]);
    assert_eq!(m["final_mode"], "AUTO.LOITER");
    assert_eq!(f(&b, &["commands_received"]), 0.0);
    // No jump: the vehicle's estimate (what PX4 holds and the bridge latched its hold at) stays
    // where it loitered; the truth wanders with the estimate's drifting bias.
    let s = samples(&mr);
    let path = runtime::run_report::mock_px4::read_flown_path(&mr).unwrap();
    let at_start = path.first().map(|p| p.estimate_ned).unwrap();
    let worst = path.iter().filter(|p| p.mode == "OFFBOARD").map(|p| dist(p.estimate_ned, at_start)).fold(0.0, f64::max);
    let offboard_samples = s.iter().filter(|x| x[5] > 0.5).count();
    eprintln!("largest excursion from the loiter point: {worst:.4} m over {offboard_samples} samples in OFFBOARD");
    assert!(offboard_samples >= 50);
    // PX4's position loop hovers within a decimetre or so on a drifting estimate; a takeover that
    // jumped (a hold latched elsewhere, a wrong frame) moves it metres.
    assert!(worst < 0.3, "jump of {worst} m at the takeover");
    assert!(f(&m, &["max_speed"]) < 0.1);
}

#[test]
fn planner_loss_holds_then_asks_for_loiter_and_the_vehicle_stops() {
    let _g = serial();
    let _clean = PrefixCleanup(prefix("planner_loss"));
    let dir = scratch("planner_loss");
    let port = free_port();
    let prefix = prefix("planner_loss");
    let (br, mr) = (dir.join("bridge.json"), dir.join("mock.json"));
    let planner = TestPlanner::start(&prefix, [100.0, 0.0, 10.0], 6.0, 0.1);
    let mut bridge = spawn(&bridge_bin(), &bridge_args(port, &prefix, &br, &[]), &dir, "bridge");
    let mut mock = spawn(&mock_bin(), &mock_args(port, &mr, &[]), &dir, "mock");
    wait_log(&dir, "bridge", "offboard: OFFBOARD", 10 * S);
    wait_for("cruise speed", 20 * S, || planner.speed().is_some_and(|v| v > 5.0));
    // Cruise a while (the commands flown give the latency histogram).
    std::thread::sleep(3 * S);
    assert!(planner.speed().unwrap() > 5.0);
    // The planner dies (stops answering; its states keep coming for the measurement).
    planner.answering.store(false, Ordering::Relaxed);
    let killed = Instant::now();
    let last_command_ns = planner.view.lock().unwrap().last_command_ns;
    let killed_ns = interfaces::monotonic_ns();
    let to_loiter = wait_log(&dir, "mock", "OFFBOARD -> AUTO.LOITER", 10 * S);
    let since_last_command = to_loiter.as_secs_f64() + (killed_ns - last_command_ns) as f64 * 1e-9;
    eprintln!("planner silent -> AUTO.LOITER in the mock: {since_last_command:.3} s after the last command");
    assert!(since_last_command <= 3.5, "{since_last_command} s");
    let loiter_at = planner.position().unwrap();
    let stopped = wait_for("the vehicle at rest", 20 * S, || planner.speed().is_some_and(|v| v < 0.1));
    let rest = planner.position().unwrap();
    eprintln!(
        "at rest {:.2} s after the LOITER, {:.2} m from where LOITER began; {:.1} s after the planner died",
        stopped.as_secs_f64(),
        dist(loiter_at, rest),
        killed.elapsed().as_secs_f64()
    );
    std::thread::sleep(S);
    let still = planner.position().unwrap();
    drop(planner);
    stop(&mut bridge, 5 * S);
    stop(&mut mock, 5 * S);
    let b = read_json(&br);
    let m = read_json(&mr);
    assert!(dist(rest, still) < 0.2, "no drift once at rest");
    assert!(dist(loiter_at, rest) < 25.0, "no fly-away: {} m", dist(loiter_at, rest));
    assert_eq!(b["failsafes"][0]["kind"], "planner_loss", "{}", b["failsafes"]);
    assert_eq!(b["final_phase"], "released");
    assert!(m["failsafes"].as_array().unwrap().is_empty(), "the bridge kept streaming until LOITER: {}", m["failsafes"]);
    assert!(f(&b, &["setpoint_stream", "largest_gap_ms"]) <= STREAM_LARGEST_GAP_MS);
    let lat = &b["command_to_setpoint_latency"];
    eprintln!("command -> first setpoint latency: {}", serde_json::to_string(lat).unwrap());
    assert!(f(lat, &["count"]) > 20.0);
}

#[test]
fn the_planners_done_hands_the_vehicle_back_and_the_bridge_exits_by_itself() {
    let _g = serial();
    let _clean = PrefixCleanup(prefix("done"));
    let dir = scratch("done");
    let port = free_port();
    let prefix = prefix("done");
    let (br, mr) = (dir.join("bridge.json"), dir.join("mock.json"));
    let planner = TestPlanner::start(&prefix, [20.0, 0.0, 10.0], 4.0, 0.1);
    let mut bridge = spawn(&bridge_bin(), &bridge_args(port, &prefix, &br, &[]), &dir, "bridge");
    let mut mock = spawn(&mock_bin(), &mock_args(port, &mr, &[]), &dir, "mock");
    wait_log(&dir, "bridge", "offboard: OFFBOARD", 15 * S);
    wait_for("cruise", 20 * S, || planner.speed().is_some_and(|v| v > 3.0));
    planner.done.store(true, Ordering::Relaxed);
    let t = wait_for("the bridge's own exit", 15 * S, || bridge.try_wait().unwrap().is_some());
    let status = bridge.wait().unwrap();
    drop(planner);
    stop(&mut mock, 5 * S);
    eprintln!("Done -> bridge exit {:.2} s", t.as_secs_f64());
    assert!(status.success(), "{status:?}");
    let b = read_json(&br);
    let m = read_json(&mr);
    assert_eq!(b["handback"]["cause"], "planner_done", "{}", b["handback"]);
    assert_eq!(b["handback"]["outcome"], "out_of_offboard");
    assert_eq!(b["final_vehicle_mode"], "AUTO.LOITER");
    assert_eq!(m["final_mode"], "AUTO.LOITER");
    assert!(m["failsafes"].as_array().unwrap().is_empty(), "handed back, not left to PX4's failsafe: {}", m["failsafes"]);
}

#[test]
fn kill_9_of_the_bridge_makes_the_mock_failsafe_within_1_1_s() {
    let _g = serial();
    let _clean = PrefixCleanup(prefix("kill_bridge"));
    let dir = scratch("kill_bridge");
    let port = free_port();
    let (br, mr) = (dir.join("bridge.json"), dir.join("mock.json"));
    let mut bridge = spawn(&bridge_bin(), &bridge_args(port, &prefix("kill_bridge"), &br, &["--planner-loss-s", "60"]), &dir, "bridge");
    // The operator's offboard-loss action is Hold (COM_OBL_RC_ACT 5; PX4's default without an RC
    // is Return, which the mock would fly as well).
    let mut mock = spawn(&mock_bin(), &mock_args(port, &mr, &["--param", "COM_OBL_RC_ACT=5"]), &dir, "mock");
    wait_log(&dir, "mock", "-> OFFBOARD", 10 * S);
    std::thread::sleep(2 * S);
    bridge.kill().unwrap(); // SIGKILL
    let killed = Instant::now();
    bridge.wait().unwrap();
    wait_log(&dir, "mock", "failsafe offboard_loss", 5 * S);
    let seen = killed.elapsed().as_secs_f64();
    stop(&mut mock, 5 * S);
    let m = read_json(&mr);
    let fs = &m["failsafes"][0];
    let detail = fs["detail"].as_str().unwrap();
    let ms: f64 = detail.trim_start_matches("no setpoint for ").split(' ').next().unwrap().parse().unwrap();
    eprintln!("kill -9 -> mock failsafe seen in its log after {seen:.3} s; the mock had no setpoint for {ms:.0} ms");
    assert_eq!(fs["kind"], "offboard_loss");
    assert!(ms <= 1100.0);
    assert!(seen <= 1.1 + 0.1, "seen after {seen} s (log polling adds up to 10 ms)");
    assert_eq!(m["final_mode"], "AUTO.LOITER");
}

#[test]
fn the_pilots_posctl_is_final() {
    let _g = serial();
    let _clean = PrefixCleanup(prefix("pilot"));
    let dir = scratch("pilot");
    let port = free_port();
    let prefix = prefix("pilot");
    let (br, mr) = (dir.join("bridge.json"), dir.join("mock.json"));
    let planner = TestPlanner::start(&prefix, [0.0, 50.0, 10.0], 4.0, 0.1);
    let mut bridge = spawn(&bridge_bin(), &bridge_args(port, &prefix, &br, &[]), &dir, "bridge");
    let mut mock = spawn(&mock_bin(), &mock_args(port, &mr, &["--pilot-posctl-after-offboard-s", "3"]), &dir, "mock");
    wait_log(&dir, "mock", "-> POSCTL", 15 * S);
    wait_log(&dir, "bridge", "released", 5 * S);
    // The window in which a bridge that takes OFFBOARD back would do it.
    std::thread::sleep(5 * S);
    drop(planner);
    stop(&mut bridge, 5 * S);
    stop(&mut mock, 5 * S);
    let b = read_json(&br);
    let m = read_json(&mr);
    let offboard_requests: Vec<_> = m["mode_requests"].as_array().unwrap().iter().filter(|r| r["mode"] == "OFFBOARD").collect();
    eprintln!("mode requests seen by the mock: {}", m["mode_requests"]);
    assert_eq!(offboard_requests.len(), 1, "OFFBOARD asked for again");
    assert_eq!(m["final_mode"], "POSCTL");
    assert_eq!(b["final_phase"], "released");
    assert_eq!(f(&b, &["offboard_requests"]), 1.0);
    let posctl_t = m["mode_timeline"].as_array().unwrap().iter().find(|c| c["mode"] == "POSCTL").unwrap()["t_s"].as_f64().unwrap();
    let received_after: Vec<f64> = samples(&mr).iter().filter(|s| s[0] > posctl_t + 2.0).map(|s| s[5]).collect();
    assert!(received_after.iter().all(|o| *o == 0.0));
    // The bridge said so.
    assert!(log(&dir, "bridge").contains("commanding stopped for good"));
}

#[test]
fn ten_percent_loss_and_50_ms_jitter_complete_without_a_failsafe() {
    let _g = serial();
    let _clean = PrefixCleanup(prefix("faults"));
    let dir = scratch("faults");
    let port = free_port();
    let prefix = prefix("faults");
    let (br, mr) = (dir.join("bridge.json"), dir.join("mock.json"));
    // ENU goal 40 m east, 20 m north of the loiter point (the mock starts at NED 0,0,-10).
    let goal = [40.0, 20.0, 10.0];
    let planner = TestPlanner::start(&prefix, goal, 5.0, 0.1);
    let mut bridge = spawn(&bridge_bin(), &bridge_args(port, &prefix, &br, &[]), &dir, "bridge");
    let mut mock = spawn(&mock_bin(), &mock_args(port, &mr, &["--loss", "0.1", "--jitter-ms", "50", "--seed", "13"]), &dir, "mock");
    wait_log(&dir, "bridge", "offboard: OFFBOARD", 15 * S);
    let t = wait_for("the goal reached", 40 * S, || {
        planner.position().is_some_and(|p| dist(p, goal) < 1.0) && planner.speed().is_some_and(|v| v < 0.3)
    });
    eprintln!("goal reached {:.1} s after OFFBOARD", t.as_secs_f64());
    drop(planner);
    // The hand-back over the lossy link: the LOITER request is resent each second.
    stop(&mut bridge, 10 * S);
    stop(&mut mock, 5 * S);
    let b = read_json(&br);
    let m = read_json(&mr);
    eprintln!("mock link: {} setpoints: {}", m["link"], m["setpoints"]);
    eprintln!("bridge stream: {} drops: {} refused stale: {}", b["setpoint_stream"], b["drops"], b["states_refused_stale"]);
    assert!(m["failsafes"].as_array().unwrap().is_empty(), "{}", m["failsafes"]);
    assert!(b["failsafes"].as_array().unwrap().is_empty(), "{}", b["failsafes"]);
    assert!(f(&m, &["link", "lost_in"]) > 0.0 && f(&m, &["link", "lost_out"]) > 0.0, "faults were injected");
    assert_eq!(m["final_mode"], "AUTO.LOITER", "handed back at the stop");
}

#[test]
fn on_the_ground_without_arm_the_bridge_refuses_the_takeover() {
    let _g = serial();
    let _clean = PrefixCleanup(prefix("no_arm"));
    let dir = scratch("no_arm");
    let port = free_port();
    let (br, mr) = (dir.join("bridge.json"), dir.join("mock.json"));
    let mut bridge = spawn(&bridge_bin(), &bridge_args(port, &prefix("no_arm"), &br, &[]), &dir, "bridge");
    let mut mock = spawn(&mock_bin(), &mock_args(port, &mr, &["--disarmed"]), &dir, "mock");
    wait_log(&dir, "bridge", "--arm was not given", 10 * S);
    // The window in which a bridge that arms on its own would do it.
    std::thread::sleep(3 * S);
    stop(&mut bridge, 5 * S);
    stop(&mut mock, 5 * S);
    let m = read_json(&mr);
    assert_eq!(m["arm_requests"], 0);
    assert!(m["mode_requests"].as_array().unwrap().is_empty());
    assert_eq!(m["armed"], false);
    let b = read_json(&br);
    assert_eq!(b["takeover_refusal"]["kind"], "on_the_ground", "{}", b["takeover_refusal"]);
}

/// `--arm` from the ground: MIS_TAKEOFF_ALT set (PARAM_SET, echoed by PARAM_VALUE), armed,
/// MAV_CMD_NAV_TAKEOFF flown to AUTO.LOITER in the air, then the normal takeover.
#[test]
fn arm_takes_off_to_the_start_then_takes_over() {
    let _g = serial();
    let _clean_arm = PrefixCleanup(prefix("arm"));
    let dir = scratch("arm");
    let port = free_port();
    let (br, mr) = (dir.join("bridge.json"), dir.join("mock.json"));
    let mut bridge = spawn(&bridge_bin(), &bridge_args(port, &prefix("arm"), &br, &["--arm", "--planner-loss-s", "60"]), &dir, "bridge");
    let mut mock = spawn(&mock_bin(), &mock_args(port, &mr, &["--disarmed"]), &dir, "mock");
    wait_log(&dir, "mock", "-> OFFBOARD", 60 * S);
    stop(&mut bridge, 10 * S);
    stop(&mut mock, 5 * S);
    let m = read_json(&mr);
    assert_eq!(m["arm_requests"], 1);
    let b = read_json(&br);
    let kinds: Vec<&str> = b["events"].as_array().unwrap().iter().filter_map(|e| e["kind"].as_str()).collect();
    assert!(kinds.contains(&"takeoff"), "{kinds:?}");
    eprintln!("with --arm: first HEARTBEAT -> OFFBOARD ack {} s", b["first_heartbeat_to_offboard_ack_s"]);
}

#[test]
fn states_delayed_by_more_than_a_tick_are_refused_and_counted() {
    let _g = serial();
    let _clean = PrefixCleanup(prefix("stale"));
    let dir = scratch("stale");
    let port = free_port();
    let (br, mr) = (dir.join("bridge.json"), dir.join("mock.json"));
    let listener = TestPlanner::listen(&prefix("stale"));
    let mut bridge = spawn(&bridge_bin(), &bridge_args(port, &prefix("stale"), &br, &["--planner-loss-s", "60"]), &dir, "bridge");
    // Up to 300 ms of extra delay per datagram: the link delay beyond the least seen exceeds the
    // 100 ms tick for about two thirds of the states.
    let mut mock = spawn(&mock_bin(), &mock_args(port, &mr, &["--jitter-ms", "300", "--seed", "5"]), &dir, "mock");
    // States that arrive after newer ones are dropped as reordered, so the refusals are fewer than
    // the jitter alone would give: wait for a few of each.
    wait_for("3 refusals", 30 * S, || log(&dir, "bridge").matches("state refused").count() >= 3);
    wait_for("states published too", 30 * S, || listener.view.lock().unwrap().states >= 5);
    let published = listener.view.lock().unwrap().states;
    drop(listener);
    stop(&mut bridge, 5 * S);
    stop(&mut mock, 5 * S);
    let b = read_json(&br);
    let (refused, sent) = (b["states_refused_stale"].as_u64().unwrap(), b["states_published"].as_u64().unwrap());
    eprintln!("300 ms jitter: {sent} states published ({published} received by the test), {refused} refused as older than a tick");
    assert!(refused >= 3 && sent >= 5);
}
