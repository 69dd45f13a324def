//! Faults with real processes: `kill -9` of each process and its restart, stale and malformed
//! samples, a solver failing on every tick. Each test uses its own iceoryx2 prefix, checks that
//! nothing of that prefix is left under `/dev/shm` afterwards, and runs its processes in one
//! process group that a watchdog kills if the test hangs. Bounds are generous (a loaded 2-core
//! CI machine): the tests assert behaviour, not speed. `docs/reliability.md` maps each fault to
//! its test.

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use interfaces::{
    monotonic_ns, services, ActuationSource, CommandSample, FallbackCause, MapSample, Phase, PlannerStatus, StateSample, LAYOUT_VERSION,
};
use planner::cli::{Command as Command_, LaunchArgs, NodeArgs, Restart};
use runtime::cli::{ControllerArgs, EstimatorArgs, ProcessArgs};
use serde_json::Value;
use tests::{bin_dir, repo_root};

const SCENARIO: &str = "scenarios/paper-fig5.toml";

/// The processes of one test: one iceoryx2 prefix, one output directory, one process group.
/// A watchdog kills the group after `limit`; dropping the run kills what is still running.
struct Run {
    name: String,
    prefix: String,
    out: PathBuf,
    tick_ms: u64,
    pgid: Arc<AtomicI32>,
    children: Vec<(String, Child)>,
    done: Arc<AtomicBool>,
    fired: Arc<AtomicBool>,
}

impl Run {
    fn new(name: &str, tick_ms: u64, limit: Duration) -> Self {
        let prefix = format!("sarfault_{name}_{}_", std::process::id());
        let out = std::env::temp_dir().join(format!("sar-fault-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        std::fs::create_dir_all(&out).expect("output directory");
        let (pgid, done, fired) = (Arc::new(AtomicI32::new(0)), Arc::new(AtomicBool::new(false)), Arc::new(AtomicBool::new(false)));
        let (g, d, f) = (pgid.clone(), done.clone(), fired.clone());
        std::thread::spawn(move || {
            let t0 = Instant::now();
            while !d.load(Ordering::Relaxed) {
                if t0.elapsed() > limit {
                    let pg = g.load(Ordering::Relaxed);
                    if pg > 0 {
                        // SAFETY: kill(2) on the process group of the processes this test started.
                        unsafe { libc::kill(-pg, libc::SIGKILL) };
                    }
                    f.store(true, Ordering::Relaxed);
                    return;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
        });
        Self { name: name.into(), prefix, out, tick_ms, pgid, children: Vec::new(), done, fired }
    }

    fn path(&self, file: &str) -> PathBuf {
        self.out.join(file)
    }

    /// Starts `what` ("planner", "controller", "estimator") with the run's settings; `report` is
    /// its report file name, `extra` more flags.
    fn start(&mut self, what: &str, report: &str, extra: &[&str]) {
        // The command line from the process's typed arguments, as the launcher writes it.
        let (scenario, tick, report) = (PathBuf::from(SCENARIO), self.tick_ms as f64, Some(self.path(report)));
        let (program, argv) = match what {
            "planner" => {
                (bin_dir().join("planner"), NodeArgs { rt_priority: 0, report, ..NodeArgs::new(scenario, &self.prefix, tick) }.to_argv())
            }
            "controller" => (
                bin_dir().join("controller_stub"),
                ControllerArgs { rt_priority: 0, report, ..ControllerArgs::new(scenario, &self.prefix, tick) }.to_argv(),
            ),
            "estimator" => (
                bin_dir().join("estimator_stub"),
                EstimatorArgs { rt_priority: 0, report, ..EstimatorArgs::new(scenario, &self.prefix, tick) }.to_argv(),
            ),
            other => panic!("unknown process {other}"),
        };
        let log = std::fs::OpenOptions::new().create(true).append(true).open(self.path("processes.log")).expect("log file");
        let mut cmd = Command::new(program);
        cmd.current_dir(repo_root())
            .args(argv)
            .args(extra)
            .stdout(Stdio::null())
            .stderr(log)
            .process_group(self.pgid.load(Ordering::Relaxed));
        let child = cmd.spawn().unwrap_or_else(|e| panic!("start {what}: {e}"));
        if self.pgid.load(Ordering::Relaxed) == 0 {
            self.pgid.store(child.id() as i32, Ordering::Relaxed);
        }
        self.children.push((what.into(), child));
    }

    fn child(&mut self, what: &str) -> &mut Child {
        let (_, c) = self.children.iter_mut().rev().find(|(n, _)| n == what).unwrap_or_else(|| panic!("no {what}"));
        c
    }

    fn alive(&mut self, what: &str) -> bool {
        matches!(self.child(what).try_wait(), Ok(None))
    }

    /// `kill -9`: no chance to clean up or write a report.
    fn kill9(&mut self, what: &str) {
        let c = self.child(what);
        let _ = c.kill();
        let _ = c.wait();
    }

    /// SIGTERM to every running process, waiting for each to exit: the estimator first (no new
    /// states), then the controller, then the planner (so neither counts the others' stop as an
    /// outage of what it consumes), whatever order they were started or restarted in.
    fn stop_all(&mut self) -> Vec<(String, ExitStatus)> {
        let rank = |name: &str| ["estimator", "controller", "planner"].iter().position(|n| *n == name).unwrap_or(3);
        let mut order: Vec<usize> = (0..self.children.len()).collect();
        order.sort_by_key(|&i| rank(&self.children[i].0));
        let mut out = Vec::new();
        for i in order {
            let (name, c) = &mut self.children[i];
            if let Ok(None) = c.try_wait() {
                // SAFETY: kill(2) on a child this test started and has not reaped.
                unsafe { libc::kill(c.id() as i32, libc::SIGTERM) };
                let status = c.wait().expect("wait");
                out.push((name.clone(), status));
            }
        }
        out
    }

    fn log(&self) -> String {
        std::fs::read_to_string(self.path("processes.log")).unwrap_or_default()
    }

    fn report(&self, file: &str) -> Value {
        let text = std::fs::read_to_string(self.path(file)).unwrap_or_else(|e| panic!("{file}: {e}\n{}", self.log()));
        serde_json::from_str(&text).expect("report parses")
    }

    /// Stops everything, removes the prefix's last segment and checks that nothing is left.
    fn finish(&mut self) {
        for (name, status) in self.stop_all() {
            assert!(status.success(), "{} {name} exit: {status}\n{}", self.name, self.log());
        }
        assert!(!self.fired.load(Ordering::Relaxed), "watchdog fired: the test hung\n{}", self.log());
        // SAFETY: no process of this prefix runs any more.
        unsafe { services::remove_domain_segment(&self.prefix) }.expect("remove the domain segment");
        let left = services::leftover_files(&self.prefix);
        assert!(left.is_empty(), "iceoryx2 files of {} left behind: {left:?}", self.prefix);
    }
}

impl Drop for Run {
    fn drop(&mut self) {
        for (_, c) in self.children.iter_mut() {
            if let Ok(None) = c.try_wait() {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
        self.done.store(true, Ordering::Relaxed);
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.out);
        }
    }
}

fn u(v: &Value, path: &[&str]) -> u64 {
    let mut x = v;
    for k in path {
        x = &x[*k];
    }
    x.as_u64().unwrap_or_else(|| panic!("{path:?} not an integer in {v:#}"))
}

/// Waits until `cond` holds, polling every 20 ms; fails the test after `limit`.
fn wait_for(what: &str, limit: Duration, mut cond: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !cond() {
        assert!(t0.elapsed() < limit, "timed out after {limit:?} waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn empty(v: &Value) -> bool {
    v.as_object().is_none_or(|m| m.is_empty())
}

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

fn good_state(sequence: u64) -> StateSample {
    StateSample {
        layout_version: LAYOUT_VERSION,
        valid: 1,
        sequence,
        monotonic_ns: monotonic_ns(),
        sim_time_s: sequence as f64,
        position: [60.0, 230.0, 10.0],
        velocity: [0.0; 3],
        position_sigma_m: 0.0,
    }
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

/// `planner launch` of the scenario at a 150 ms tick for `max_steps` with one solver test hook;
/// returns its exit status and summary (the watchdog must not have fired).
/// Starts `planner launch` of fig5 for `run` at 150 ms ticks with `extra` flags, its summary going
/// to the run's `summary.json`; the watchdog covers its process group.
fn spawn_launch(run: &Run, edit: impl FnOnce(&mut LaunchArgs)) -> Child {
    let Command_::Launch(mut a) = planner::cli::parse(&["launch".into(), SCENARIO.into()]).expect("defaults").command else {
        unreachable!("a launch command line")
    };
    (a.prefix, a.quiet, a.tick_ms, a.rt_priority) = (run.prefix.clone(), true, Some(150.0), 0);
    (a.out, a.summary_json) = (Some(run.out.clone()), Some(run.path("summary.json")));
    edit(&mut a);
    let mut cmd = Command::new(bin_dir().join("planner"));
    cmd.current_dir(repo_root()).args(a.to_argv()).stdout(Stdio::null()).stderr(Stdio::null()).process_group(0);
    let child = cmd.spawn().expect("start planner launch");
    run.pgid.store(child.id() as i32, Ordering::Relaxed);
    child
}

/// The run's summary JSON.
fn summary_of(run: &Run) -> Value {
    serde_json::from_str(&std::fs::read_to_string(run.path("summary.json")).expect("the summary is written")).expect("summary parses")
}

fn launch_with_hook(run: &Run, max_steps: usize, hook: &str) -> (ExitStatus, Value) {
    // The planner's own reaction to its solver is under test, not the supervisor's restarts.
    let mut child = spawn_launch(run, |a| {
        a.plan.max_steps = Some(max_steps);
        a.inject_solver_failure = hook == "--inject-solver-failure";
        a.inject_solver_panic = hook == "--inject-solver-panic";
        (a.timeout_s, a.restart) = (Some(60.0), Restart::Never);
    });
    let status = child.wait().expect("wait");
    assert!(!run.fired.load(Ordering::Relaxed), "watchdog fired");
    (status, summary_of(run))
}

/// The solver fails on every tick (the `--inject-solver-failure` test hook): every search step
/// still gets a command on time, the flagged fallback, and the summary says why the mission is
/// incomplete.
#[test]
fn solver_failing_on_every_tick_gets_flagged_fallbacks_on_time() {
    let run = Run::new("solverfail", 150, Duration::from_secs(80));
    // 25 steps: the first few are holds while the search model is built (longer on a loaded machine).
    let (status, s) = launch_with_hook(&run, 25, "--inject-solver-failure");
    assert!(status.success(), "planner launch: {status}");
    assert_eq!(s["status"], "incomplete", "{s:#}");
    let reason = s["reason"].as_str().unwrap_or_default();
    assert!(reason.contains("the solver failed") && reason.contains("--inject-solver-failure"), "{reason}");
    assert_eq!(s["pipeline"]["solver_failure_injected"], true);
    assert!(u(&s, &["pipeline", "solves_failed"]) >= 10, "{s:#}");
    let causes = &s["pipeline"]["fallback_causes"];
    let preparing = causes["preparing"].as_u64().unwrap_or(0);
    assert!(causes["no_solution"].as_u64().unwrap_or(0) >= 10, "{s:#}");
    assert_eq!(u(&s, &["fallbacks"]) + preparing, 25, "every search step a flagged fallback (or a hold while preparing): {s:#}");
    assert_eq!(u(&s, &["pipeline", "late_publications"]), 0, "{s:#}");
    assert!(u(&s, &["deadline_misses"]) <= 1, "{s:#}");
    let left = services::leftover_files(&run.prefix);
    assert!(left.is_empty(), "{left:?}");
}

/// The solver thread panics on its first search solve (the `--inject-solver-panic` test hook):
/// the planner does not go on answering fallbacks for ever with no solver behind them; it stops
/// at once with an error, its report says why, the launcher aborts the run naming it, and no
/// shared-memory file is left behind.
#[test]
fn solver_thread_panic_stops_the_planner_with_the_reason() {
    let run = Run::new("solverpanic", 150, Duration::from_secs(80));
    let (status, s) = launch_with_hook(&run, 40, "--inject-solver-panic");
    assert_eq!(status.code(), Some(1), "an aborted launch exits 1: {status}");
    assert_eq!(s["status"], "aborted", "{s:#}");
    let reason = s["reason"].as_str().unwrap_or_default();
    assert!(reason.contains("planner exited early") && reason.contains("solver thread stopped unexpectedly"), "{reason}");
    // Stopped within a few ticks of the first search solve (the holds before it, while the model
    // is built, depend on the machine's load), long before the 40 steps.
    assert!(u(&s, &["pipeline", "solves_started"]) <= 1, "{s:#}");
    assert!(u(&s, &["fallbacks"]) <= 3, "{s:#}");
    assert!(u(&s, &["search_steps"]) < 40, "{s:#}");
    let left = services::leftover_files(&run.prefix);
    assert!(left.is_empty(), "{left:?}");
}

/// The children of `pid` (from `/proc`), with their command lines.
fn children_of(pid: u32) -> Vec<(u32, String)> {
    let list = std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/children")).unwrap_or_default();
    list.split_whitespace()
        .filter_map(|c| c.parse::<u32>().ok())
        .map(|c| (c, std::fs::read_to_string(format!("/proc/{c}/cmdline")).unwrap_or_default().replace('\0', " ")))
        .collect()
}

/// `kill -9` of the planner during `planner launch`: the planner writes no report, and the launch
/// still writes its summary, `aborted`, naming the dead process and what is known so far (the
/// flight as the estimator recorded it, the planner's ticks from its flight log).
#[test]
fn a_killed_planner_still_leaves_an_aborted_summary_with_the_reason() {
    let run = Run::new("killsummary", 150, Duration::from_secs(80));
    let mut child = spawn_launch(&run, |a| (a.timeout_s, a.restart) = (Some(60.0), Restart::Never));
    let log = run.path("planner_report.log.jsonl");
    // Mid-search: the planner has logged a few solves.
    wait_for("the planner's first solves", Duration::from_secs(40), || {
        std::fs::read_to_string(&log).is_ok_and(|t| t.matches("\"record\":\"solve\"").count() >= 3)
    });
    let planner = children_of(child.id()).into_iter().find(|(_, c)| c.contains(" node ")).expect("the planner process");
    // SAFETY: kill(2) on a child of the launch this test started.
    unsafe { libc::kill(planner.0 as i32, libc::SIGKILL) };
    let status = child.wait().expect("wait");
    assert_eq!(status.code(), Some(1), "an aborted launch exits 1: {status}");
    let s = summary_of(&run);
    assert_eq!(s["status"], "aborted", "{s:#}");
    let reason = s["reason"].as_str().unwrap_or_default();
    assert!(reason.contains("planner exited early") && reason.contains("signal: 9"), "{reason}");
    assert!(reason.contains("planner report missing"), "{reason}");
    assert!(u(&s, &["search_steps"]) >= 3, "the flight so far is kept: {s:#}");
    assert!(s["min_clearance_m"].as_f64().is_some_and(|c| c >= 0.0), "{s:#}");
    assert!(!run.fired.load(Ordering::Relaxed), "watchdog fired");
}

/// One `planner launch` in which each child is killed once (`kill -9`): the supervisor restarts
/// each (the planner from its checkpoint, the estimator's plant from its last recorded state), and
/// the mission still completes, the summary counting one restart per process.
#[test]
fn every_child_killed_once_is_restarted_and_the_mission_completes() {
    let run = Run::new("killeach", 150, Duration::from_secs(170));
    let mut child = spawn_launch(&run, |a| a.timeout_s = Some(150.0));
    let log = run.path("planner_report.log.jsonl");
    let solves = || std::fs::read_to_string(&log).map_or(0, |t| t.matches("\"record\":\"solve\"").count());
    let launch = child.id();
    let pid_of = |what: &str| children_of(launch).into_iter().find(|(_, c)| c.contains(what)).map(|(p, _)| p);
    for (what, marker) in [("planner", " node "), ("controller", "controller_stub"), ("estimator", "estimator_stub")] {
        // Each kill once the search is flying again (a few more solves logged since the last one).
        let before = solves();
        wait_for(&format!("solves before killing the {what}"), Duration::from_secs(60), || solves() >= before + 5);
        let pid = pid_of(marker).unwrap_or_else(|| panic!("the {what} process"));
        // SAFETY: kill(2) on a child of the launch this test started.
        unsafe { libc::kill(pid as i32, libc::SIGKILL) };
        wait_for(&format!("the {what} restarted"), Duration::from_secs(20), || pid_of(marker).is_some_and(|p| p != pid));
    }
    let status = child.wait().expect("wait");
    let s = summary_of(&run);
    assert!(status.success(), "planner launch: {status}: {s:#}");
    assert_eq!(s["status"], "complete", "{s:#}");
    for what in ["planner", "controller", "estimator"] {
        assert_eq!(u(&s, &["pipeline", "restarts", what]), 1, "{what}: {s:#}");
    }
    assert!(s["min_clearance_m"].as_f64().is_some_and(|c| c >= 0.0), "{s:#}");
    assert!(!run.fired.load(Ordering::Relaxed), "watchdog fired");
    let left = services::leftover_files(&run.prefix);
    assert!(left.is_empty(), "{left:?}");
}
