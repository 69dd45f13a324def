//! The three-process pipeline end to end: real processes (`planner launch`, `planner node`, the
//! stubs), real iceoryx2 shared memory. Each test uses its own iceoryx2 prefix, so tests can run
//! in parallel, and checks that nothing of that prefix is left under `/dev/shm` or the iceoryx2
//! root afterwards. A watchdog kills a hung run (its whole process group) and fails the test.
//!
//! Timing bounds are deliberately generous (a loaded CI machine with 2 cores): the tests assert
//! behaviour (every state answered, fallbacks flagged and on time), not performance.

use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use app::cli::NodeArgs;
use interfaces::{services, StateSample};
use serde_json::Value;
use tests::{bin_dir, repo_root, under_watchdog, valid_state};

/// A unique iceoryx2 prefix and output directory per test.
struct Fixture {
    prefix: String,
    out: PathBuf,
}

impl Fixture {
    fn new(name: &str) -> Self {
        let prefix = format!("sartest_{name}_{}_", std::process::id());
        let out = std::env::temp_dir().join(format!("sar-test-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        std::fs::create_dir_all(&out).expect("output directory");
        Self { prefix, out }
    }

    fn assert_no_leftovers(&self) {
        let left = services::leftover_files(&self.prefix);
        assert!(left.is_empty(), "iceoryx2 files of {} left behind: {left:?}", self.prefix);
    }
}

impl Drop for Fixture {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.out);
    }
}

/// Runs `child` (started in its own process group) to completion, killing the group after
/// `limit`.
fn wait_with_watchdog(mut child: Child, limit: Duration) -> ExitStatus {
    under_watchdog(child.id() as i32, limit, "the run", || child.wait().expect("wait for child"))
}

fn launch(fx: &Fixture, scenario: &str, extra: &[&str], limit: Duration) -> Value {
    let summary = fx.out.join("summary.json");
    let log_path = fx.out.join("launch.log");
    let log = std::fs::File::create(&log_path).expect("log file");
    let mut cmd = Command::new(bin_dir().join("planner"));
    cmd.current_dir(repo_root())
        .arg("launch")
        .arg(scenario)
        .args(["--prefix", &fx.prefix, "--quiet", "--timeout-s", &format!("{}", limit.as_secs().saturating_sub(15))])
        .arg("--out")
        .arg(&fx.out)
        .arg("--summary-json")
        .arg(&summary)
        .args(extra)
        .stdout(Stdio::null())
        // The launcher's and its children's progress go to a log, shown when the run fails.
        .stderr(log)
        .process_group(0);
    let status = wait_with_watchdog(cmd.spawn().expect("start planner launch"), limit);
    let log_text = std::fs::read_to_string(&log_path).unwrap_or_default();
    assert!(status.success(), "planner launch failed: {status}\n{log_text}");
    let text = std::fs::read_to_string(&summary).expect("summary JSON written");
    serde_json::from_str(&text).expect("summary JSON parses")
}

fn u(v: &Value, path: &[&str]) -> u64 {
    let mut x = v;
    for k in path {
        x = &x[*k];
    }
    x.as_u64().unwrap_or_else(|| panic!("{path:?} not an integer in {v}"))
}

fn f(v: &Value, path: &[&str]) -> f64 {
    let mut x = v;
    for k in path {
        x = &x[*k];
    }
    x.as_f64().unwrap_or_else(|| panic!("{path:?} not a number in {v}"))
}

/// The bundled integrated mission (assessment, then search) with the estimator's load on, pinned to
/// two cores: the mission completes and every state gets a command.
#[test]
fn integrated_mission_over_shared_memory_answers_every_state() {
    let fx = Fixture::new("full");
    let s = launch(&fx, "scenarios/integrated-fig6.toml", &["--tick-ms", "100", "--load", "0.5"], Duration::from_secs(170));
    assert_eq!(s["status"], "complete", "{s:#}");
    assert!(u(&s, &["assessment_steps"]) > 0 && u(&s, &["search_steps"]) > 0);
    assert!(f(&s, &["coverage"]) > 0.999);
    assert!(f(&s, &["min_clearance_m"]) > 0.0, "collision: {s:#}");
    let published = u(&s, &["pipeline", "states_published"]);
    // Every state answered, by a solve or a flagged fallback / hold.
    assert_eq!(u(&s, &["pipeline", "states_answered"]), published);
    assert_eq!(u(&s, &["pipeline", "commands_published"]), published);
    // The controller applied a command or held for each state; generous bound on misses.
    assert!(u(&s, &["pipeline", "commands_applied"]) + u(&s, &["deadline_misses"]) >= published - 1);
    assert!(u(&s, &["deadline_misses"]) * 20 <= published, "more than 5 % deadline misses: {s:#}");
    assert!(u(&s, &["pipeline", "late_publications"]) * 20 <= published);
    assert_eq!(u(&s, &["pipeline", "missing_actuations"]), 0, "the plant went without an actuation: {s:#}");
    assert!(s["pipeline"]["rejected_samples"].as_object().is_some_and(|m| m.is_empty()), "{s:#}");
    // Latencies within generous bounds: hops well under a tick, a command within the tick.
    for (hop, p) in s["ipc_latency_us"].as_object().expect("per-hop latencies") {
        assert!(p["p50"].as_f64().unwrap_or(f64::MAX) < 5_000.0, "{hop}: p50 {p}");
        assert!(p["max"].as_f64().unwrap_or(f64::MAX) < 100_000.0, "{hop}: max {p}");
    }
    assert!(f(&s, &["state_to_command_us", "p99"]) < 100_000.0);
    // Outputs of the run.
    for file in ["trajectory.csv", "view_3d.svg", "top.svg", "side.svg", "assessment_distance.svg"] {
        assert!(fx.out.join(file).exists(), "{file} missing");
    }
    assert_eq!(u(&s, &["pipeline", "leftover_iceoryx2_files"]), 0);
    fx.assert_no_leftovers();
}

/// Every solve takes longer than the deadline (an injected 300 ms delay against a 100 ms budget):
/// every search state is still answered before its deadline, by the flagged fallback.
#[test]
fn slow_solver_gets_the_fallback_published_before_the_deadline() {
    let fx = Fixture::new("slow");
    let extra = ["--tick-ms", "200", "--deadline-fraction", "0.5", "--solve-delay-ms", "300", "--max-steps", "20"];
    let s = launch(&fx, "scenarios/paper-fig5.toml", &extra, Duration::from_secs(90));
    let published = u(&s, &["pipeline", "states_published"]);
    assert_eq!(s["status"], "incomplete", "20 steps of fallbacks cannot finish fig5: {s:#}");
    assert_eq!(u(&s, &["search_steps"]), 20);
    assert_eq!(u(&s, &["pipeline", "states_answered"]), published);
    // No solve came back in time: each search step flew a fallback (or held while the model was
    // being built), flagged with its cause.
    let causes = &s["pipeline"]["fallback_causes"];
    let late = causes["solve_late"].as_u64().unwrap_or(0) + causes["solver_busy"].as_u64().unwrap_or(0);
    let preparing = causes["preparing"].as_u64().unwrap_or(0);
    assert!(late > 0, "{s:#}");
    assert_eq!(u(&s, &["fallbacks"]) + preparing, 20, "every search step a fallback or a hold: {s:#}");
    // Every solve that came back came back late (the last may still be running at shutdown).
    assert!(u(&s, &["pipeline", "solves_late"]) + 1 >= u(&s, &["pipeline", "solves_started"]), "{s:#}");
    // ... and published before the deadline, so the controller never had to hold.
    assert_eq!(u(&s, &["pipeline", "late_publications"]), 0, "{s:#}");
    assert!(u(&s, &["deadline_misses"]) <= 1, "{s:#}");
    fx.assert_no_leftovers();
}

/// An obstacle covers the four search cuboids in front of fig5's -x face: the run cannot finish,
/// and the summary names those cuboids (object, face) and why, as `planner simulate` does.
#[test]
fn cuboids_behind_an_obstacle_are_reported_unreachable() {
    let fx = Fixture::new("unreachable");
    let fig5 = std::fs::read_to_string(repo_root().join("scenarios/paper-fig5.toml")).expect("paper-fig5.toml");
    // The -x face's cuboids lie 27-29 m west of x = 225; this box (grown by the 1 m margin) holds them.
    let scenario = fx.out.join("covered.toml");
    std::fs::write(&scenario, format!("{fig5}\n[[obstacle]]\nmin = [190.0, 170.0, 0.0]\nmax = [205.0, 250.0, 70.0]\n"))
        .expect("write scenario");
    // 30 steps of 200 ms: the search model (which names the unreachable cuboids) must be built
    // within the run; 8 steps of 100 ms were once all spent preparing on a loaded machine. The run
    // cannot complete however long it is (four cuboids are covered).
    let s = launch(&fx, scenario.to_str().expect("utf-8 path"), &["--tick-ms", "200", "--max-steps", "30"], Duration::from_secs(90));
    assert_eq!(s["status"], "incomplete", "{s:#}");
    let unreachable = s["unreachable"].as_array().expect("unreachable list");
    assert_eq!(unreachable.len(), 4, "{s:#}");
    for u in unreachable {
        assert_eq!(u["object"], 0, "{u}");
        assert_eq!(u["face"], "-x", "{u}");
        // Named by the obstacle's corners (the planner's map does not carry scenario indices).
        assert!(u["reason"].as_str().is_some_and(|r| r.contains("the obstacle [190.0, 170.0, 0.0]-[205.0, 250.0, 70.0]")), "{u}");
    }
    assert!(s["reason"].as_str().is_some_and(|r| r.contains("4 unreachable")), "{s:#}");
    fx.assert_no_leftovers();
}

/// A planner process rejects malformed samples with a counted reason and answers the good ones;
/// resources of a killed process are removed when the next process of the prefix starts.
#[test]
fn planner_rejects_bad_samples_and_stale_resources_are_cleaned() {
    let fx = Fixture::new("reject");
    let report = fx.out.join("planner_report.json");
    let start_planner = || {
        // A 5 s tick: the good state must reach this SCHED_OTHER planner within one tick or it is
        // (rightly) answered as stale. Beside three other pipeline tests on 2 cores, 200 ms was
        // once not enough; under two CPU burners beside a second test suite, 1 s was not.
        let node = NodeArgs {
            rt_priority: 0,
            report: Some(report.clone()),
            ..NodeArgs::new("scenarios/paper-fig6.toml".into(), &fx.prefix, 5000.0)
        };
        Command::new(bin_dir().join("planner"))
            .current_dir(repo_root())
            .args(node.to_argv())
            .process_group(0)
            .spawn()
            .expect("start planner node")
    };
    // A planner killed without a chance to clean up leaves its shared memory behind.
    let mut killed = start_planner();
    // Killed once it has opened its services (it subscribes to states and maps and publishes
    // commands), not after a guessed delay: killed half-way through creating one, it would leave a
    // service that cannot be opened, which is not what this test is about. The watching node is
    // dropped first, so the files left behind are the planner's.
    {
        let node = services::create_node("watch", &fx.prefix).expect("node");
        let state_topic = services::state(&node).expect("state service");
        let t0 = Instant::now();
        while state_topic.subscriber_count() < 1 {
            assert!(t0.elapsed() < Duration::from_secs(20), "planner did not subscribe to states");
            std::thread::sleep(Duration::from_millis(20));
        }
        let map_topic = services::map(&node).expect("map service");
        let command_topic = services::command(&node).expect("command service");
        while map_topic.subscriber_count() < 1 || command_topic.publisher_count() < 1 {
            assert!(t0.elapsed() < Duration::from_secs(20), "planner did not open the map and command services");
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    let _ = killed.kill();
    let _ = killed.wait();
    assert!(!services::leftover_files(&fx.prefix).is_empty(), "a killed node leaves files behind");

    let planner = start_planner();
    let pid = planner.id() as i32;
    {
        let node = services::create_node("test", &fx.prefix).expect("node");
        let state_topic = services::state(&node).expect("state service");
        let command_rx = services::command(&node).expect("command service").receiver().expect("command receiver");
        let tx = state_topic.sender().expect("state publisher");
        let t0 = Instant::now();
        while state_topic.subscriber_count() < 1 {
            assert!(t0.elapsed() < Duration::from_secs(20), "planner did not subscribe");
            std::thread::sleep(Duration::from_millis(20));
        }
        tx.send(&valid_state(0, [f64::NAN, 140.0, 10.0])).expect("send");
        tx.send(&StateSample { layout_version: 1, ..valid_state(1, [460.0, 140.0, 10.0]) }).expect("send");
        tx.send(&valid_state(2, [460.0, 140.0, 10.0])).expect("send");
        // The good state is answered (a hold: no map yet).
        let mut answered = None;
        while answered.is_none() && t0.elapsed() < Duration::from_secs(20) {
            let _ = command_rx.drain(|c| answered = Some(c));
            std::thread::sleep(Duration::from_millis(10));
        }
        let c = answered.expect("a command for the good state");
        assert_eq!(c.state_sequence, 2);
        assert_eq!(c.status, interfaces::PlannerStatus::Hold as u32);
        assert_eq!(c.fallback_cause, interfaces::FallbackCause::Preparing as u32);
    }
    // SAFETY: SIGTERM to the planner we started.
    unsafe { libc::kill(pid, libc::SIGTERM) };
    let status = wait_with_watchdog(planner, Duration::from_secs(20));
    assert!(status.success(), "planner node exit: {status}");
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&report).expect("report written")).expect("report parses");
    assert_eq!(r["states_received"], 1, "{r:#}");
    assert_eq!(r["rejected"]["state"]["non_finite"], 1, "{r:#}");
    assert_eq!(r["rejected"]["state"]["layout_version"], 1, "{r:#}");
    // SAFETY: no process of this prefix runs any more.
    unsafe { services::remove_domain_segment(&fx.prefix) }.expect("remove segment");
    fx.assert_no_leftovers();
}
