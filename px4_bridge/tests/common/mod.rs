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

pub fn bridge_args(port: u16, prefix: &str, report: &Path, extra: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = ["--mavlink", &format!("udpin:127.0.0.1:{port}"), "--prefix", prefix].iter().map(|s| s.to_string()).collect();
    if !extra.contains(&"--tick-ms") {
        v.extend(["--tick-ms".to_string(), "100".to_string()]);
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
        let stop = Arc::new(AtomicBool::new(false));
        let (v, a, s, prefix) = (view.clone(), answering.clone(), stop.clone(), prefix.to_string());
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
                    let c = plan(&st, goal, speed, dt, seq);
                    command_tx.send(&c).unwrap();
                    let mut view = v.lock().unwrap();
                    view.commands += 1;
                    view.last_command_ns = c.monotonic_ns;
                }
            }
        });
        ready_rx.recv_timeout(Duration::from_secs(10)).expect("test planner ready");
        TestPlanner { view, answering, stop, thread: Some(thread) }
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

/// A plan from `s` straight towards `goal` at `speed`, stopping there (the horizon is full).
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
        ..Default::default()
    };
    for k in 0..10.min(MAX_HORIZON) {
        let travelled = (speed * dt * (k + 1) as f64).min(dist);
        let moving = speed * dt * ((k + 1) as f64) < dist;
        for i in 0..3 {
            c.planned_positions[k][i] = s.position[i] + dir[i] * travelled;
            c.planned_velocities[k][i] = if moving { dir[i] * speed } else { 0.0 };
        }
    }
    c.monotonic_ns = monotonic_ns();
    c
}

/// Mock samples: `[t_s, x, y, z, speed, offboard]`.
pub fn samples(mock_report: &serde_json::Value) -> Vec<[f64; 6]> {
    mock_report["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            let a = s.as_array().unwrap();
            [0, 1, 2, 3, 4, 5].map(|i| a[i].as_f64().unwrap())
        })
        .collect()
}

pub fn prefix(name: &str) -> String {
    format!("px4t_{name}_{}_", std::process::id())
}
