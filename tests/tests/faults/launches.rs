//! Whole `planner launch` runs: solver faults, a killed planner's summary, the supervisor's restarts.

use std::os::unix::process::CommandExt;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::Ordering;
use std::time::Duration;

use app::cli::{Command as Command_, LaunchArgs, Restart};
use interfaces::services;
use serde_json::Value;
use tests::{bin_dir, repo_root};

use crate::support::*;

/// Starts `planner launch` of fig5 for `run` at 150 ms ticks with `extra` flags, its summary going
/// to the run's `summary.json`; the watchdog covers its process group.
fn spawn_launch(run: &Run, edit: impl FnOnce(&mut LaunchArgs)) -> Child {
    let Command_::Launch(mut a) = app::cli::parse(&["launch".into(), SCENARIO.into()]).expect("defaults").command else {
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

/// `planner launch` of the scenario at a 150 ms tick for `max_steps` with one solver test hook;
/// returns its exit status and summary (the watchdog must not have fired).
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
    // 40 steps: the first are holds while the search model is built, 16 of them under two CPU
    // burners (a 25-step run then had 9 solves, fewer than the 10 this test used to ask for).
    let steps = 40;
    let (status, s) = launch_with_hook(&run, steps, "--inject-solver-failure");
    assert!(status.success(), "planner launch: {status}");
    assert_eq!(s["status"], "incomplete", "{s:#}");
    let reason = s["reason"].as_str().unwrap_or_default();
    assert!(reason.contains("the solver failed") && reason.contains("--inject-solver-failure"), "{reason}");
    assert_eq!(s["pipeline"]["solver_failure_injected"], true);
    // Every solve that came back failed (the last may still be running at shutdown), and there
    // were enough of them to be more than a start-up accident.
    let (started, failed) = (u(&s, &["pipeline", "solves_started"]), u(&s, &["pipeline", "solves_failed"]));
    assert!(failed >= 5 && failed + 1 >= started, "{s:#}");
    let causes = &s["pipeline"]["fallback_causes"];
    let preparing = causes["preparing"].as_u64().unwrap_or(0);
    assert!(causes["no_solution"].as_u64().unwrap_or(0) >= 5, "{s:#}");
    assert_eq!(u(&s, &["fallbacks"]) + preparing, steps as u64, "every search step a flagged fallback (or a hold while preparing): {s:#}");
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
    // Generous: under two CPU burners and a build the model took 4 holding ticks to prepare.
    assert!(u(&s, &["fallbacks"]) <= 10, "{s:#}");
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
/// each (the planner from its checkpoint, the estimator's plant from its last published state), and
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
    // The restarted plant resumed from its last published state: the history never went back, and
    // the summary's count on the recorded path is the planner's own.
    assert_eq!(s["pipeline"]["state_rewinds"], serde_json::json!([]), "{s:#}");
    assert_eq!(u(&s, &["cuboids_visited"]), u(&s, &["pipeline", "planner_cuboids_visited"]), "{s:#}");
    assert!(s["min_clearance_m"].as_f64().is_some_and(|c| c >= 0.0), "{s:#}");
    assert!(!run.fired.load(Ordering::Relaxed), "watchdog fired");
    let left = services::leftover_files(&run.prefix);
    assert!(left.is_empty(), "{left:?}");
}
