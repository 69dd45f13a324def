//! Helpers of the bridge's system tests: real binaries, real UDP sockets, real iceoryx2 (a unique
//! prefix per test), waits on conditions with deadlines.
#![allow(dead_code, clippy::needless_range_loop)]

use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use interfaces::{monotonic_ns, services, CommandSample, Phase, PlannerStatus, StateSample, LAYOUT_VERSION, MAX_HORIZON};
use mavlink::dialects::common::{self as mav, MavMessage};
use mavlink::MavHeader;

/// What the tests hold the bridge's 20 Hz setpoint stream to. They guard against a regression
/// (a thinned or stalled stream), generously, so that a host that takes a vCPU away for a while
/// does not fail them: in this VM a SCHED_FIFO thread was measured to lose up to 99 ms under two
/// CPU burners, and the bridge's stream showed one 133 ms gap in a loaded `./sar test`
/// (docs/testing.md, "Flakes"). PX4 leaves OFFBOARD after `COM_OF_LOSS_T` (1 s by default)
/// without a setpoint, four times the gap allowed here. The 100 ms target itself is reported in
/// every run (`setpoint_stream.gaps_over_100ms`, `longest_gaps`) and measured in docs/px4.md.
pub const STREAM_MIN_RATE_HZ: f64 = 19.0;
/// See [`STREAM_MIN_RATE_HZ`].
pub const STREAM_LARGEST_GAP_MS: f64 = 250.0;
/// Gaps over 100 ms allowed in one run: a stall or two, not a stream that skips ticks.
pub const STREAM_GAPS_OVER_100MS: f64 = 2.0;

pub fn bridge_bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_px4_bridge"))
}

/// The mock's binary, beside the bridge's (`cargo test --workspace` builds both; for
/// `cargo test -p px4_bridge` build it first with `cargo build --release -p mock_px4`).
pub fn mock_bin() -> PathBuf {
    let p = bridge_bin().with_file_name("mock_px4");
    assert!(p.exists(), "{} is missing: run `cargo build --release -p mock_px4` (or test the whole workspace) first", p.display());
    p
}

/// A scratch directory of this test.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("px4_bridge_test_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A UDP port free right now on 127.0.0.1.
pub fn free_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// A child process that is killed if the test ends (or fails) while it still runs.
pub struct Proc(pub Child);

impl std::ops::Deref for Proc {
    type Target = Child;
    fn deref(&self) -> &Child {
        &self.0
    }
}

impl std::ops::DerefMut for Proc {
    fn deref_mut(&mut self) -> &mut Child {
        &mut self.0
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if self.0.try_wait().ok().flatten().is_none() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

/// Spawns `bin` with its stderr in `dir/<name>.log`.
pub fn spawn(bin: &Path, args: &[String], dir: &Path, name: &str) -> Proc {
    let log = std::fs::File::create(dir.join(format!("{name}.log"))).unwrap();
    Proc(Command::new(bin).args(args).stdout(Stdio::null()).stderr(log).spawn().unwrap_or_else(|e| panic!("{}: {e}", bin.display())))
}

/// Removes what the test's processes left under its iceoryx2 prefix (a killed process leaves its
/// node; every run leaves the global management segment) when dropped: create it first in a
/// test, so that it drops after the processes.
pub struct PrefixCleanup(pub String);

impl Drop for PrefixCleanup {
    fn drop(&mut self) {
        // A node of the prefix removes the dead nodes' resources.
        drop(services::create_node("cleanup", &self.0));
        // SAFETY: the test's processes of this prefix have exited (their `Proc`s dropped first).
        let _ = unsafe { services::remove_domain_segment(&self.0) };
        for f in services::leftover_files(&self.0) {
            let _ = std::fs::remove_file(f);
        }
    }
}

pub fn log(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(format!("{name}.log"))).unwrap_or_default()
}

/// Polls `cond` every 10 ms until it holds (returns the time it took) or the deadline passes.
pub fn wait_for(what: &str, timeout: Duration, mut cond: impl FnMut() -> bool) -> Duration {
    let t0 = Instant::now();
    while !cond() {
        assert!(t0.elapsed() < timeout, "timed out after {timeout:?} waiting for {what}");
        std::thread::sleep(Duration::from_millis(10));
    }
    t0.elapsed()
}

/// Waits until `dir/<name>.log` contains `needle`.
pub fn wait_log(dir: &Path, name: &str, needle: &str, timeout: Duration) -> Duration {
    wait_for(&format!("{needle:?} in {name}.log"), timeout, || log(dir, name).contains(needle))
}

/// SIGTERM, then waits (with a deadline) for the exit.
pub fn stop(child: &mut Child, timeout: Duration) {
    // SAFETY: plain kill(2) on our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let t0 = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return;
        }
        if t0.elapsed() > timeout {
            let _ = child.kill();
            panic!("process {} did not stop within {timeout:?}", child.id());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

pub fn read_json(path: &Path) -> serde_json::Value {
    let s = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&s).unwrap()
}

/// The bridge's flags for a test: the given ones, plus defaults for those not given: a 100 ms
/// tick, the frame of the mock (origin 0,0,0, start at the mock's loiter point 10 m up, a 1 km
/// box), and limits assumed for an autopilot that does not answer PARAM_REQUEST_READ (today's
/// mock), after a 1 s wait for the answer.
pub fn bridge_args(port: u16, prefix: &str, report: &Path, extra: &[&str]) -> Vec<String> {
    bridge_args_without(port, prefix, report, extra, &[])
}

/// [`bridge_args`] without the defaults of the flags in `omit`.
pub fn bridge_args_without(port: u16, prefix: &str, report: &Path, extra: &[&str], omit: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = ["--mavlink", &format!("udpin:127.0.0.1:{port}"), "--prefix", prefix].iter().map(|s| s.to_string()).collect();
    for (flag, value) in [
        ("--tick-ms", "100"),
        ("--origin", "0,0,0"),
        ("--start", "0,0,10"),
        ("--bounds", "-500,-500,0,500,500,100"),
        ("--assume-limits", "15,5,5,45"),
        ("--param-timeout-s", "1"),
    ] {
        if !extra.contains(&flag) && !omit.contains(&flag) {
            v.extend([flag.to_string(), value.to_string()]);
        }
    }
    v.push("--report".into());
    v.push(report.display().to_string());
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

pub fn mock_args(port: u16, report: &Path, extra: &[&str]) -> Vec<String> {
    let mut v: Vec<String> =
        ["--remote", &format!("127.0.0.1:{port}"), "--bind", "127.0.0.1:0", "--start", "0,0,-10"].iter().map(|s| s.to_string()).collect();
    v.push("--report".into());
    v.push(report.display().to_string());
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

/// What the test planner saw.
#[derive(Default)]
pub struct PlannerView {
    pub states: u64,
    pub commands: u64,
    pub latest: Option<StateSample>,
    /// `CLOCK_MONOTONIC` of the last command published.
    pub last_command_ns: u64,
}

/// A tiny planner in the test: answers every state with a straight-line plan towards `goal`
/// (ENU) at `speed`, while `answering`; keeps recording the states after that.
pub struct TestPlanner {
    pub view: Arc<Mutex<PlannerView>>,
    pub answering: Arc<AtomicBool>,
    /// Answer with `Phase::Done` (the mission is over).
    pub done: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl TestPlanner {
    /// Records the states, answers none.
    pub fn listen(prefix: &str) -> Self {
        Self::with(prefix, [0.0; 3], 0.0, 1.0, false)
    }

    pub fn start(prefix: &str, goal: [f64; 3], speed: f64, dt: f64) -> Self {
        Self::with(prefix, goal, speed, dt, true)
    }

    fn with(prefix: &str, goal: [f64; 3], speed: f64, dt: f64, answer: bool) -> Self {
        let view = Arc::new(Mutex::new(PlannerView::default()));
        let answering = Arc::new(AtomicBool::new(answer));
        let done = Arc::new(AtomicBool::new(false));
        let stop = Arc::new(AtomicBool::new(false));
        let (v, a, d, s, prefix) = (view.clone(), answering.clone(), done.clone(), stop.clone(), prefix.to_string());
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let thread = std::thread::spawn(move || {
            let node = services::create_node("test_planner", &prefix).unwrap();
            let state_topic = services::state(&node).unwrap();
            let command_topic = services::command(&node).unwrap();
            let command_tx = command_topic.sender().unwrap();
            let state_rx = state_topic.receiver().unwrap();
            let waitset = services::waitset().unwrap();
            let _g = waitset.attach_notification(state_rx.listener()).unwrap();
            ready_tx.send(()).unwrap();
            let mut seq = 0u64;
            while !s.load(Ordering::Relaxed) {
                let _ = waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, Duration::from_millis(50));
                let mut states = Vec::new();
                state_rx.drain(|x| states.push(x)).unwrap();
                for st in states {
                    {
                        let mut view = v.lock().unwrap();
                        view.states += 1;
                        view.latest = Some(st);
                    }
                    if !a.load(Ordering::Relaxed) {
                        continue;
                    }
                    seq += 1;
                    let mut c = plan(&st, goal, speed, dt, seq);
                    if d.load(Ordering::Relaxed) {
                        c.phase = Phase::Done as u32;
                    }
                    command_tx.send(&c).unwrap();
                    let mut view = v.lock().unwrap();
                    view.commands += 1;
                    view.last_command_ns = c.monotonic_ns;
                }
            }
        });
        ready_rx.recv_timeout(Duration::from_secs(10)).expect("test planner ready");
        TestPlanner { view, answering, done, stop, thread: Some(thread) }
    }

    pub fn speed(&self) -> Option<f64> {
        self.view.lock().unwrap().latest.map(|s| s.velocity.iter().map(|c| c * c).sum::<f64>().sqrt())
    }

    pub fn position(&self) -> Option<[f64; 3]> {
        self.view.lock().unwrap().latest.map(|s| s.position)
    }
}

impl Drop for TestPlanner {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Deceleration of the test planner's approach [m/s^2]: well inside a PX4 multicopter's (a plan
/// that stops from 5 m/s within one 0.1 s step asks for 50 m/s^2, which PX4 cannot fly: it
/// overshoots and the goal is circled).
const APPROACH_DECEL: f64 = 2.0;

/// A plan from `s` straight towards `goal` at `speed`, braking at [`APPROACH_DECEL`] to stop there
/// (the horizon is full).
pub fn plan(s: &StateSample, goal: [f64; 3], speed: f64, dt: f64, seq: u64) -> CommandSample {
    let d: Vec<f64> = (0..3).map(|i| goal[i] - s.position[i]).collect();
    let dist = d.iter().map(|c| c * c).sum::<f64>().sqrt();
    let dir: Vec<f64> = d.iter().map(|c| if dist > 1e-9 { c / dist } else { 0.0 }).collect();
    let mut c = CommandSample {
        layout_version: LAYOUT_VERSION,
        phase: Phase::Search as u32,
        status: PlannerStatus::Optimal as u32,
        horizon: 10,
        sequence: seq,
        state_sequence: s.sequence,
        state_monotonic_ns: s.monotonic_ns,
        deadline_ns: s.monotonic_ns + (0.8 * dt * 1e9) as u64,
        start_position: s.position,
        start_velocity: s.velocity,
        ..Default::default()
    };
    let mut travelled = 0.0;
    for k in 0..10.min(MAX_HORIZON) {
        // As fast as `speed` allows while the rest can still be braked at APPROACH_DECEL.
        let v = speed.min((2.0 * APPROACH_DECEL * (dist - travelled).max(0.0)).sqrt());
        travelled = (travelled + v * dt).min(dist);
        let v_next = speed.min((2.0 * APPROACH_DECEL * (dist - travelled).max(0.0)).sqrt());
        for i in 0..3 {
            c.planned_positions[k][i] = s.position[i] + dir[i] * travelled;
            c.planned_velocities[k][i] = dir[i] * v_next;
        }
    }
    c.monotonic_ns = monotonic_ns();
    c
}

/// The mock's flown path (its flight log beside the report at `mock_report`), as
/// `[t_s, x, y, z, speed, offboard]` (true NED position [m], speed [m/s], 1.0 in OFFBOARD).
pub fn samples(mock_report: &Path) -> Vec<[f64; 6]> {
    runtime::run_report::mock_px4::read_flown_path(mock_report)
        .unwrap_or_else(|e| panic!("the mock's flown path: {e}"))
        .iter()
        .map(|s| {
            let v = s.velocity_ned;
            let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            [s.t_s, s.position_ned[0], s.position_ned[1], s.position_ned[2], speed, if s.mode == "OFFBOARD" { 1.0 } else { 0.0 }]
        })
        .collect()
}

pub fn prefix(name: &str) -> String {
    format!("px4t_{name}_{}_", std::process::id())
}

/// How the scripted autopilot behaves.
#[derive(Clone, Debug)]
pub struct PeerConfig {
    /// HEARTBEAT `custom_mode` at the start (PX4's encoding).
    pub custom_mode: u32,
    pub armed: bool,
    pub landed_state: mav::MavLandedState,
    /// Answer PARAM_REQUEST_READ with PARAM_VALUE (PX4's defaults of the limits).
    pub answer_params: bool,
    /// ODOMETRY position, local NED [m].
    pub position_ned: [f32; 3],
    /// How long after a DO_SET_MODE AUTO.LOITER the HEARTBEAT still shows the old mode.
    pub loiter_delay: Duration,
    /// ODOMETRY's `frame_id` (PX4 without a heading reference sends LOCAL_FRD).
    pub odometry_frame: mav::MavFrame,
    /// A second socket sends the autopilot's HEARTBEAT (same ids, POSCTL) from another port.
    pub impostor: bool,
}

impl Default for PeerConfig {
    fn default() -> Self {
        PeerConfig {
            custom_mode: LOITER,
            armed: true,
            landed_state: mav::MavLandedState::MAV_LANDED_STATE_IN_AIR,
            answer_params: true,
            position_ned: [0.0, 0.0, -10.0],
            loiter_delay: Duration::ZERO,
            odometry_frame: mav::MavFrame::MAV_FRAME_LOCAL_NED,
            impostor: false,
        }
    }
}

/// PX4's AUTO.LOITER and OFFBOARD in HEARTBEAT `custom_mode`.
pub const LOITER: u32 = 0x0304_0000;
pub const OFFBOARD: u32 = 0x0006_0000;

/// PX4's defaults of the limits the bridge reads.
pub const PX4_PARAMS: [(&str, f32); 5] =
    [("MPC_XY_VEL_MAX", 12.0), ("MPC_Z_VEL_MAX_UP", 3.0), ("MPC_Z_VEL_MAX_DN", 1.5), ("MPC_TILTMAX_AIR", 45.0), ("MPC_ACC_HOR_MAX", 5.0)];

/// What the scripted autopilot saw and did.
#[derive(Default, Debug)]
pub struct PeerLog {
    /// Receipt of each SET_POSITION_TARGET_LOCAL_NED [CLOCK_MONOTONIC ns].
    pub setpoints_ns: Vec<u64>,
    pub param_requests: Vec<String>,
    /// DO_SET_MODE (main, sub) and its receipt [ns].
    pub mode_requests: Vec<(u8, u8, u64)>,
    /// When the HEARTBEAT first showed AUTO.LOITER after a LOITER request [ns].
    pub loiter_shown_ns: Option<u64>,
    pub custom_mode: u32,
}

impl PeerLog {
    pub fn offboard_requested_ns(&self) -> Option<u64> {
        self.mode_requests.iter().find(|r| (r.0, r.1) == (6, 0)).map(|r| r.2)
    }
    pub fn loiter_requested_ns(&self) -> Option<u64> {
        self.mode_requests.iter().find(|r| (r.0, r.1) == (4, 3)).map(|r| r.2)
    }
}

/// A PX4-like autopilot scripted in the test (system 1, component 1) over real UDP with frames
/// of the `mavlink` crate: HEARTBEAT 1 Hz, EXTENDED_SYS_STATE 2 Hz, ODOMETRY 30 Hz (LOCAL_NED, at
/// rest), PARAM_VALUE answers, COMMAND_ACKs addressed to the sender, OFFBOARD at once on request.
pub struct ScriptedPx4 {
    pub log: Arc<Mutex<PeerLog>>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl ScriptedPx4 {
    pub fn start(bridge_port: u16, cfg: PeerConfig) -> Self {
        let log = Arc::new(Mutex::new(PeerLog { custom_mode: cfg.custom_mode, ..Default::default() }));
        let stop = Arc::new(AtomicBool::new(false));
        let (l, st) = (log.clone(), stop.clone());
        let thread = std::thread::spawn(move || {
            let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
            sock.set_nonblocking(true).unwrap();
            let dest = format!("127.0.0.1:{bridge_port}");
            let mut seq = 0u8;
            let mut send = |m: &MavMessage| {
                seq = seq.wrapping_add(1);
                let f = px4_bridge::framing::encode(MavHeader { system_id: 1, component_id: 1, sequence: seq }, m);
                let _ = sock.send_to(&f, &dest);
            };
            let t0 = Instant::now();
            let (mut next_hb, mut next_ess, mut next_odo) = (t0, t0, t0);
            // Starts after the real autopilot's first HEARTBEAT.
            let mut next_impostor = t0 + Duration::from_millis(300);
            let impostor = UdpSocket::bind("127.0.0.1:0").unwrap();
            let mut loiter_at: Option<Instant> = None;
            let mut parser = px4_bridge::framing::Parser::new();
            let mut buf = [0u8; 4096];
            while !st.load(Ordering::Relaxed) {
                let now = Instant::now();
                if loiter_at.is_some_and(|t| now >= t) {
                    loiter_at = None;
                    let mut g = l.lock().unwrap();
                    g.custom_mode = LOITER;
                    g.loiter_shown_ns = Some(monotonic_ns());
                    next_hb = now;
                }
                let custom_mode = l.lock().unwrap().custom_mode;
                if now >= next_hb {
                    next_hb = now + Duration::from_secs(1);
                    let mut base = mav::MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
                    if cfg.armed {
                        base |= mav::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
                    }
                    send(&MavMessage::HEARTBEAT(mav::HEARTBEAT_DATA {
                        custom_mode,
                        mavtype: mav::MavType::MAV_TYPE_QUADROTOR,
                        autopilot: mav::MavAutopilot::MAV_AUTOPILOT_PX4,
                        base_mode: base,
                        system_status: mav::MavState::MAV_STATE_ACTIVE,
                        mavlink_version: 3,
                    }));
                }
                if now >= next_ess {
                    next_ess = now + Duration::from_millis(500);
                    send(&MavMessage::EXTENDED_SYS_STATE(mav::EXTENDED_SYS_STATE_DATA {
                        vtol_state: mav::MavVtolState::MAV_VTOL_STATE_UNDEFINED,
                        landed_state: cfg.landed_state,
                    }));
                }
                if now >= next_odo {
                    next_odo = now + Duration::from_millis(33);
                    let p = cfg.position_ned;
                    send(&MavMessage::ODOMETRY(mav::ODOMETRY_DATA {
                        time_usec: t0.elapsed().as_micros() as u64 + 1,
                        x: p[0],
                        y: p[1],
                        z: p[2],
                        q: [1.0, 0.0, 0.0, 0.0],
                        pose_covariance: [f32::NAN; 21],
                        velocity_covariance: [f32::NAN; 21],
                        frame_id: cfg.odometry_frame,
                        child_frame_id: mav::MavFrame::MAV_FRAME_LOCAL_NED,
                        ..Default::default()
                    }));
                }
                if cfg.impostor && now >= next_impostor {
                    next_impostor = now + Duration::from_millis(500);
                    let hb = MavMessage::HEARTBEAT(mav::HEARTBEAT_DATA {
                        custom_mode: 0x0003_0000,
                        mavtype: mav::MavType::MAV_TYPE_QUADROTOR,
                        autopilot: mav::MavAutopilot::MAV_AUTOPILOT_PX4,
                        base_mode: mav::MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                        system_status: mav::MavState::MAV_STATE_ACTIVE,
                        mavlink_version: 3,
                    });
                    let f = px4_bridge::framing::encode(MavHeader { system_id: 1, component_id: 1, sequence: 0 }, &hb);
                    let _ = impostor.send_to(&f, &dest);
                }
                while let Ok((n, _)) = sock.recv_from(&mut buf) {
                    parser.push(&buf[..n]);
                    while let Some(f) = parser.next_frame() {
                        let (sys, comp) = (f.header.system_id as u8, f.header.component_id);
                        match f.message {
                            MavMessage::SET_POSITION_TARGET_LOCAL_NED(_) => l.lock().unwrap().setpoints_ns.push(monotonic_ns()),
                            MavMessage::PARAM_REQUEST_READ(r) => {
                                let name = px4_bridge::params::param_name(&r.param_id.into());
                                l.lock().unwrap().param_requests.push(name.clone());
                                if let Some((i, (_, v))) =
                                    PX4_PARAMS.iter().enumerate().find(|(_, (n, _))| *n == name).filter(|_| cfg.answer_params)
                                {
                                    send(&MavMessage::PARAM_VALUE(mav::PARAM_VALUE_DATA {
                                        param_value: *v,
                                        param_count: 900,
                                        param_index: i as u16,
                                        param_id: r.param_id,
                                        param_type: mav::MavParamType::MAV_PARAM_TYPE_REAL32,
                                    }));
                                }
                            }
                            MavMessage::COMMAND_LONG(c) => {
                                if c.command == mav::MavCmd::MAV_CMD_DO_SET_MODE {
                                    let (main, sub) = (c.param2 as u8, c.param3 as u8);
                                    let mut g = l.lock().unwrap();
                                    g.mode_requests.push((main, sub, monotonic_ns()));
                                    if (main, sub) == (6, 0) && g.custom_mode != OFFBOARD {
                                        g.custom_mode = OFFBOARD;
                                        next_hb = Instant::now();
                                    } else if (main, sub) == (4, 3) && loiter_at.is_none() && g.custom_mode != LOITER {
                                        loiter_at = Some(Instant::now() + cfg.loiter_delay);
                                    }
                                }
                                send(&MavMessage::COMMAND_ACK(mav::COMMAND_ACK_DATA {
                                    command: c.command,
                                    result: mav::MavResult::MAV_RESULT_ACCEPTED,
                                    target_system: sys,
                                    target_component: comp,
                                    ..Default::default()
                                }));
                            }
                            _ => {}
                        }
                    }
                    parser.end_of_datagram();
                }
                std::thread::sleep(Duration::from_millis(2));
            }
        });
        ScriptedPx4 { log, stop, thread: Some(thread) }
    }
}

impl Drop for ScriptedPx4 {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
