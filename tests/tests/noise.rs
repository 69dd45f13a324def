//! The pipeline under the estimate's error, end to end: real processes, real
//! iceoryx2 shared memory, the estimator stub adding measurement and process noise. The planner
//! must not credit a cuboid the vehicle did not enter (its count never above the ground truth's)
//! and must keep the safety margin on the true path.

use std::os::unix::process::CommandExt;
use std::process::{Command, Stdio};
use std::time::Duration;

use app::cli::{parse, Command as Cli};
use serde_json::Value;
use tests::{bin_dir, repo_root, under_watchdog};

/// `planner launch` of `scenario` with the stub's noise, built from the typed `LaunchArgs`
/// (`app::cli::LaunchArgs::to_argv`); returns the summary.
fn launch_with_noise(name: &str, scenario: &str, measurement: f64, process: f64, seed: u64, limit: Duration) -> Value {
    let out = std::env::temp_dir().join(format!("sar-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    std::fs::create_dir_all(&out).expect("output directory");
    let Cli::Launch(mut a) = parse(&["launch".into(), scenario.into()]).expect("launch defaults").command else { panic!("not a launch") };
    a.prefix = format!("sartest_{name}_{}_", std::process::id());
    a.quiet = true;
    a.seed = Some(seed);
    a.measurement_noise = Some(measurement);
    a.process_noise = Some(process);
    a.timeout_s = Some(limit.as_secs_f64() - 15.0);
    a.out = Some(out.clone());
    a.summary_json = Some(out.join("summary.json"));
    let log_path = out.join("launch.log");
    let mut cmd = Command::new(bin_dir().join("planner"));
    cmd.current_dir(repo_root())
        .args(a.to_argv())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log_path).expect("log file"))
        .process_group(0);
    let mut child = cmd.spawn().expect("start planner launch");
    let status = under_watchdog(child.id() as i32, limit, "the run", || child.wait().expect("wait for child"));
    let log = std::fs::read_to_string(&log_path).unwrap_or_default();
    assert!(status.success(), "planner launch failed: {status}\n{log}");
    let text = std::fs::read_to_string(out.join("summary.json")).expect("summary JSON written");
    let _ = std::fs::remove_dir_all(&out);
    assert!(log.contains("[mission] position sigma"), "the planner saw the state's sigma:\n{log}");
    serde_json::from_str(&text).expect("summary JSON parses")
}

/// Measurement noise 0.5 m, process noise 0.2 m/s: without margins the planner credited cuboids
/// the true path never entered (14 of 16 on the truth, 16 of 16 on its count). With them every
/// credit is a true visit, the mission completes, and the true clearance keeps the 1 m margin.
#[test]
fn under_measurement_noise_every_credited_cuboid_was_truly_visited() {
    let s = launch_with_noise("noise05", "scenarios/paper-fig5.toml", 0.5, 0.2, 3, Duration::from_secs(150));
    let truth = s["cuboids_visited"].as_u64().expect("truth count");
    let planner = s["pipeline"]["planner_cuboids_visited"].as_u64().expect("planner's count");
    let total = s["cuboids_total"].as_u64().expect("total");
    assert!(planner <= truth, "the planner credited {planner}, the true path visited {truth}: {s:#}");
    assert_eq!(s["status"], "complete", "{s:#}");
    assert_eq!((truth, planner), (total, total));
    assert!(s["min_clearance_m"].as_f64().expect("clearance") >= 1.0, "true clearance below the margin: {s:#}");
    assert!(s["coverage"].as_f64().expect("coverage") >= 0.99, "{s:#}");
}
