//! The bridge's safety rules at the process level: the real binary, a PX4-like autopilot scripted
//! in the test over real UDP (`common::ScriptedPx4`, frames of the `mavlink` crate), real
//! iceoryx2. No origin, no flight; the limits read from the vehicle and published before the
//! OFFBOARD request; unreadable limits refuse the takeover; SIGTERM hands the vehicle back and
//! keeps streaming until the HEARTBEAT shows it out of OFFBOARD.

mod common;

use std::process::Command;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use common::*;
use interfaces::{limit_bits, monotonic_ns, services, LimitsSource, VehicleLimitsSample};

static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

const S: Duration = Duration::from_secs(1);

#[test]
fn without_an_origin_the_bridge_exits_2_and_says_what_the_origin_is() {
    let _g = serial();
    let dir = scratch("no_origin");
    let port = free_port();
    let args = bridge_args_without(port, &prefix("no_origin"), &dir.join("bridge.json"), &[], &["--origin"]);
    assert!(!args.contains(&"--origin".to_string()));
    let out = Command::new(bridge_bin()).args(&args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    eprintln!("{err}");
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--origin X,Y,Z is required") && err.contains("EKF origin") && err.contains("local NED"), "{err}");
    assert!(!dir.join("bridge.json").exists(), "nothing flown, nothing reported");
    // A pilot's mode as a start mode is refused by the parser, also with status 2.
    let out = Command::new(bridge_bin())
        .args(bridge_args(port, &prefix("no_origin"), &dir.join("b.json"), &["--takeover-from", "POSCTL"]))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn a_deadline_at_the_next_state_is_refused_as_by_every_process() {
    let _g = serial();
    let dir = scratch("deadline");
    let port = free_port();
    // The planner and the controller refuse these (runtime::Timing::checked); so does the bridge,
    // before it opens the link: a deadline of 1 tick is the next state's time, no deadline at all.
    for fraction in ["1", "0", "1.2"] {
        let args = bridge_args(port, &prefix("deadline"), &dir.join("bridge.json"), &["--deadline-fraction", fraction]);
        let out = Command::new(bridge_bin()).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "--deadline-fraction {fraction}: {err}");
        assert!(err.contains("--deadline-fraction within (0, 1)"), "{err}");
        assert!(!dir.join("bridge.json").exists(), "nothing flown, nothing reported");
    }
}

/// Receives `sar/vehicle_limits` (as the planner would) until a sample comes or the deadline.
fn limits_sample(prefix: &str, timeout: Duration) -> Option<VehicleLimitsSample> {
    let node = services::create_node("test_limits", prefix).unwrap();
    let rx = services::vehicle_limits(&node).unwrap().receiver().unwrap();
    let t0 = Instant::now();
    let mut got = None;
    while got.is_none() && t0.elapsed() < timeout {
        rx.drain(|s| got = Some(s)).unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    got
}

#[test]
fn the_limits_are_read_from_the_vehicle_and_published_before_the_offboard_request() {
    let _g = serial();
    let prefix = prefix("limits");
    let _clean = PrefixCleanup(prefix.clone());
    let dir = scratch("limits");
    let port = free_port();
    let br = dir.join("bridge.json");
    // No --assume-limits: only the vehicle's answer lets the bridge take over.
    let mut bridge =
        spawn(&bridge_bin(), &bridge_args_without(port, &prefix, &br, &["--planner-loss-s", "60"], &["--assume-limits"]), &dir, "bridge");
    wait_log(&dir, "bridge", "ready", 10 * S);
    let peer = ScriptedPx4::start(port, PeerConfig::default());
    wait_log(&dir, "bridge", "offboard: OFFBOARD", 15 * S);
    // Subscribed only now, after the takeover: history 1 hands a late planner the sample.
    let sample = limits_sample(&prefix, 5 * S).expect("a VehicleLimitsSample on sar/vehicle_limits");
    stop(&mut bridge, 10 * S);
    let log = peer.log.lock().unwrap();
    eprintln!("limits {sample:?}; parameter requests {:?}", log.param_requests);
    assert_eq!(sample.source, LimitsSource::Vehicle as u32);
    assert_eq!(sample.known_mask, limit_bits::ALL);
    assert_eq!(
        [
            sample.horizontal_speed_max_mps,
            sample.climb_speed_max_mps,
            sample.sink_speed_max_mps,
            sample.tilt_max_deg,
            sample.horizontal_accel_max_mps2
        ],
        PX4_PARAMS.map(|(_, v)| v as f64)
    );
    let requested = log.offboard_requested_ns().expect("OFFBOARD asked for");
    assert!(
        sample.monotonic_ns < requested,
        "published {} ms before the OFFBOARD request",
        (requested - sample.monotonic_ns) as f64 * 1e-6
    );
    assert!(sample.monotonic_ns <= monotonic_ns());
    for (name, _) in PX4_PARAMS {
        assert!(log.param_requests.iter().any(|r| r == name), "{name} not asked for: {:?}", log.param_requests);
    }
    let b = read_json(&br);
    assert_eq!(b["limits"]["source"], "vehicle", "{}", b["limits"]);
    assert_eq!(b["limits"]["published"], true);
    assert_eq!(b["limits"]["braking_decel_mps2"], 5.0, "min(g tan 45 deg, MPC_ACC_HOR_MAX)");
    assert!(b["takeover_refusal"].is_null(), "{}", b["takeover_refusal"]);
}

#[test]
fn unreadable_limits_refuse_the_takeover_and_say_why() {
    let _g = serial();
    let prefix = prefix("no_limits");
    let _clean = PrefixCleanup(prefix.clone());
    let dir = scratch("no_limits");
    let port = free_port();
    let br = dir.join("bridge.json");
    let mut bridge =
        spawn(&bridge_bin(), &bridge_args_without(port, &prefix, &br, &["--param-timeout-s", "2"], &["--assume-limits"]), &dir, "bridge");
    wait_log(&dir, "bridge", "ready", 10 * S);
    let peer = ScriptedPx4::start(port, PeerConfig { answer_params: false, ..Default::default() });
    wait_log(&dir, "bridge", "takeover_refused", 10 * S);
    let refused_ns = monotonic_ns();
    // The window in which a bridge that flies without limits would ask for OFFBOARD.
    std::thread::sleep(3 * S);
    // A refusal is final: the bridge has exited by itself, with a failure.
    let status = bridge.try_wait().unwrap().expect("the bridge exits after refusing the takeover");
    assert!(!status.success(), "{status}");
    let log = peer.log.lock().unwrap();
    assert!(log.mode_requests.is_empty(), "{:?}", log.mode_requests);
    // The priming hold (ignored by PX4 outside OFFBOARD) stops with the refusal.
    let after = log.setpoints_ns.iter().filter(|t| **t > refused_ns + 200_000_000).count();
    assert_eq!(after, 0, "{after} setpoints after the refusal");
    assert!(log.param_requests.len() >= 10, "asked again: {:?}", log.param_requests);
    let text = common::log(&dir, "bridge");
    assert!(text.contains("limits could not be read") && text.contains("--assume-limits"), "{text}");
    let b = read_json(&br);
    assert_eq!(b["takeover_refusal"]["kind"], "limits_unreadable", "{}", b["takeover_refusal"]);
    assert_eq!(b["final_phase"], "refused");
    assert!(b["limits"].is_null());
    assert!(b["handback"].is_null(), "nothing to hand back: {}", b["handback"]);
}

#[test]
fn sigterm_hands_the_vehicle_back_and_streams_until_the_heartbeat_shows_loiter() {
    let _g = serial();
    let prefix = prefix("handback");
    let _clean = PrefixCleanup(prefix.clone());
    let dir = scratch("handback");
    let port = free_port();
    let br = dir.join("bridge.json");
    let mut bridge = spawn(&bridge_bin(), &bridge_args(port, &prefix, &br, &["--planner-loss-s", "60"]), &dir, "bridge");
    wait_log(&dir, "bridge", "ready", 10 * S);
    // PX4 takes a while to show the new mode: here 1.5 s.
    let peer = ScriptedPx4::start(port, PeerConfig { loiter_delay: Duration::from_millis(1500), ..Default::default() });
    wait_log(&dir, "bridge", "offboard: OFFBOARD", 15 * S);
    std::thread::sleep(2 * S);
    let term_ns = monotonic_ns();
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(bridge.id() as i32, libc::SIGTERM) };
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = bridge.try_wait().unwrap() {
            break s;
        }
        assert!(t0.elapsed() < 10 * S, "the bridge did not exit");
        std::thread::sleep(Duration::from_millis(10));
    };
    let exited_ns = monotonic_ns();
    assert!(status.success(), "{status:?}");
    let log = peer.log.lock().unwrap();
    let loiter_req = log.loiter_requested_ns().expect("AUTO.LOITER asked for");
    let shown = log.loiter_shown_ns.expect("the peer switched to LOITER");
    let after_term: Vec<u64> = log.setpoints_ns.iter().copied().filter(|t| *t >= term_ns).collect();
    let last = *after_term.last().expect("setpoints after SIGTERM");
    let ms = |a: u64, b: u64| (a as f64 - b as f64) * 1e-6;
    eprintln!(
        "SIGTERM -> LOITER request {:.0} ms, -> LOITER shown {:.0} ms, last setpoint {:.0} ms, exit {:.0} ms; {} setpoints after SIGTERM",
        ms(loiter_req, term_ns),
        ms(shown, term_ns),
        ms(last, term_ns),
        ms(exited_ns, term_ns),
        after_term.len()
    );
    assert!(loiter_req >= term_ns && ms(loiter_req, term_ns) < 500.0, "asked for LOITER at once");
    assert!(last + 150_000_000 >= shown, "streamed until the vehicle was out of OFFBOARD: last {:.0} ms before", ms(shown, last));
    let largest_gap = after_term.windows(2).map(|w| ms(w[1], w[0])).fold(0.0, f64::max);
    assert!(largest_gap <= STREAM_LARGEST_GAP_MS, "a {largest_gap:.0} ms gap in the hand-back's stream");
    assert!(ms(shown, term_ns) >= 1400.0, "the peer held OFFBOARD for 1.5 s");
    assert!(exited_ns >= shown, "exited only after the vehicle was out of OFFBOARD");
    let b = read_json(&br);
    let h = &b["handback"];
    assert_eq!(h["cause"], "stop", "{h}");
    assert_eq!(h["outcome"], "out_of_offboard", "{h}");
    assert_eq!(h["final_vehicle_mode"], "AUTO.LOITER");
    assert_eq!(b["final_phase"], "handed_back");
    assert_eq!(b["final_vehicle_mode"], "AUTO.LOITER");
    assert!(h["loiter_requests"].as_u64().unwrap() >= 1);
}

#[test]
fn a_vehicle_in_posctl_is_not_taken_over_and_the_bridge_says_why_and_exits() {
    let _g = serial();
    let prefix = prefix("posctl");
    let _clean = PrefixCleanup(prefix.clone());
    let dir = scratch("posctl");
    let port = free_port();
    let br = dir.join("bridge.json");
    let mut bridge = spawn(&bridge_bin(), &bridge_args(port, &prefix, &br, &[]), &dir, "bridge");
    wait_log(&dir, "bridge", "ready", 10 * S);
    // A pilot flies it in POSCTL (0x00030000).
    let peer = ScriptedPx4::start(port, PeerConfig { custom_mode: 0x0003_0000, ..Default::default() });
    wait_log(&dir, "bridge", "takeover_refused", 10 * S);
    // A refusal is final: the bridge exits by itself, with a failure and the sentence.
    let t0 = std::time::Instant::now();
    let status = loop {
        if let Some(s) = bridge.try_wait().unwrap() {
            break s;
        }
        assert!(t0.elapsed() < 10 * S, "the bridge did not exit after refusing the takeover");
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    assert!(!status.success(), "{status}");
    assert!(common::log(&dir, "bridge").contains("error: takeover refused: the vehicle is in POSCTL"));
    let log = peer.log.lock().unwrap();
    assert!(log.mode_requests.is_empty(), "{:?}", log.mode_requests);
    let b = read_json(&br);
    assert_eq!(b["takeover_refusal"]["kind"], "start_mode", "{}", b["takeover_refusal"]);
    assert!(b["takeover_refusal"]["reason"].as_str().unwrap().contains("POSCTL"));
}

/// HEARTBEATs with the autopilot's ids in POSCTL from another UDP address (an impostor, or a
/// second link) are counted and ignored: the vehicle in AUTO.LOITER is taken over and never
/// released for the impostor's "pilot" mode.
#[test]
fn an_impostor_heartbeat_from_another_address_is_ignored() {
    let _g = serial();
    let prefix = prefix("impostor");
    let _clean = PrefixCleanup(prefix.clone());
    let dir = scratch("impostor");
    let port = free_port();
    let br = dir.join("bridge.json");
    let mut bridge = spawn(&bridge_bin(), &bridge_args(port, &prefix, &br, &["--planner-loss-s", "60"]), &dir, "bridge");
    wait_log(&dir, "bridge", "ready", 10 * S);
    let _peer = ScriptedPx4::start(port, PeerConfig { impostor: true, ..Default::default() });
    wait_log(&dir, "bridge", "offboard: DO_SET_MODE OFFBOARD", 15 * S);
    std::thread::sleep(3 * S);
    stop(&mut bridge, 10 * S);
    let b = read_json(&br);
    assert!(b["heartbeats_other_address"].as_u64().unwrap() >= 4, "{}", b["heartbeats_other_address"]);
    assert!(b["release_reason"].is_null(), "released for the impostor's mode: {}", b["release_reason"]);
    assert!(b["takeover_refusal"].is_null(), "{}", b["takeover_refusal"]);
    assert!(common::log(&dir, "bridge").contains("ignored, counted"));
}

#[test]
fn local_frd_odometry_is_refused_not_read_as_ned() {
    let _g = serial();
    let prefix = prefix("frd");
    let _clean = PrefixCleanup(prefix.clone());
    let dir = scratch("frd");
    let port = free_port();
    let br = dir.join("bridge.json");
    let listener = TestPlanner::listen(&prefix);
    let mut bridge = spawn(&bridge_bin(), &bridge_args(port, &prefix, &br, &["--planner-loss-s", "60"]), &dir, "bridge");
    wait_log(&dir, "bridge", "ready", 10 * S);
    let peer = ScriptedPx4::start(
        port,
        PeerConfig { odometry_frame: mavlink::dialects::common::MavFrame::MAV_FRAME_LOCAL_FRD, ..Default::default() },
    );
    wait_log(&dir, "bridge", "LOCAL_FRD", 10 * S);
    // The window in which a bridge reading FRD as NED would publish states and take over.
    std::thread::sleep(4 * S);
    let states = listener.view.lock().unwrap().states;
    drop(listener);
    stop(&mut bridge, 10 * S);
    let log = peer.log.lock().unwrap();
    assert!(log.mode_requests.is_empty(), "{:?}", log.mode_requests);
    assert_eq!(states, 0, "no state from FRD odometry");
    let b = read_json(&br);
    assert!(b["odometry_local_frd_refused"].as_u64().unwrap() >= 60, "{}", b["odometry_local_frd_refused"]);
    assert_eq!(common::log(&dir, "bridge").matches("LOCAL_FRD").count(), 1, "said once");
}
