//! `planner bench ipc` and `planner bench soak` on tiny settings, so that neither can rot: they
//! run the three real processes over shared memory, and these tests assert that the tables and
//! the JSON are well-formed (fields, counts, finite numbers), pin what a regression of the loop
//! would change (time stamps in order, every fig5 tick a search tick, no mission restart), and
//! that nothing of the benchmark's iceoryx2 prefixes is left behind; never speed. A watchdog
//! kills a hung benchmark.

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use serde_json::Value;
use tests::{bin_dir, repo_root, under_watchdog};

/// A per-test output directory, removed on drop.
struct Dir(PathBuf);

impl Dir {
    fn new(name: &str) -> Self {
        let d = std::env::temp_dir().join(format!("sar-bench-test-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("output directory");
        Self(d)
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs `planner bench ARGS` (own process group) under a watchdog; returns stdout.
fn bench(args: &[&str], dir: &Dir, limit: Duration) -> String {
    let mut cmd = Command::new(bin_dir().join("planner"));
    cmd.current_dir(repo_root())
        .arg("bench")
        .args(args)
        .arg("--work-dir")
        .arg(dir.0.join("work"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0);
    let child = cmd.spawn().expect("start planner bench");
    let out = under_watchdog(child.id() as i32, limit, &format!("planner bench {args:?}"), || {
        child.wait_with_output().expect("wait for planner bench")
    });
    assert!(out.status.success(), "planner bench {args:?}: {}\n{}", out.status, String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// No iceoryx2 file of any prefix the benchmarks use (`sarbench_<kind>_<pid>_`) is left.
fn assert_no_bench_leftovers() {
    let left: Vec<PathBuf> = interfaces::services::leftover_files("sarbench_").into_iter().filter(|p| !is_live(p)).collect();
    assert!(left.is_empty(), "iceoryx2 files of a finished benchmark left behind: {left:?}");
}

/// A file of a benchmark still running in another process (its pid in the prefix) is not ours.
fn is_live(p: &Path) -> bool {
    let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let pid = name.split('_').nth(2).and_then(|s| s.parse::<u32>().ok());
    pid.is_some_and(|pid| Path::new(&format!("/proc/{pid}")).exists())
}

fn num(v: &Value, path: &[&str]) -> f64 {
    let mut x = v;
    for k in path {
        x = &x[*k];
    }
    x.as_f64().unwrap_or_else(|| panic!("{path:?} not a number in {v:#}"))
}

#[test]
fn bench_ipc_tiny_writes_the_documented_table_and_json() {
    let dir = Dir::new("ipc");
    let json = dir.0.join("ipc.json");
    let json_arg = json.to_string_lossy().to_string();
    let args = ["ipc", "--samples", "300", "--warmup", "50", "--tick-ms", "3", "--loads", "0,0.5", "--json", &json_arg];
    let table = bench(&args, &dir, Duration::from_secs(40));
    assert!(
        table.contains("| configuration |") && table.contains("| event/idle |") && table.contains("| spin-then-block/load 0.5 |"),
        "{table}"
    );
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&json).expect("JSON written")).expect("JSON parses");
    assert_eq!(num(&v, &["samples"]), 300.0);
    assert_eq!(num(&v, &["target_hop_p99_us"]), 100.0);
    let configs = v["configurations"].as_array().expect("configurations");
    let names: Vec<&str> = configs.iter().map(|c| c["name"].as_str().expect("name")).collect();
    assert_eq!(names, ["event/idle", "event/load 0.5", "spin-then-block/idle", "spin-then-block/load 0.5"]);
    for c in configs {
        assert_eq!(num(c, &["samples"]), 300.0, "{c:#}");
        let mut latencies: Vec<&Value> =
            ["estimator_to_planner", "planner_to_controller", "controller_to_estimator", "estimator_to_controller"]
                .iter()
                .map(|h| &c["hops"][*h])
                .collect();
        latencies.push(&c["state_to_command"]);
        for l in latencies {
            let q: Vec<f64> = ["p50", "p99", "p99_9", "max"].iter().map(|k| num(l, &[k])).collect();
            assert!(q.iter().all(|x| x.is_finite() && *x > 0.0), "{l}");
            assert!(q.windows(2).all(|w| w[0] <= w[1]), "quantiles out of order: {l}");
        }
        for p in ["estimator", "planner", "controller"] {
            for k in ["ipc_thread_us_per_sample", "ipc_thread_percent"] {
                let x = num(c, &["cpu", p, k]);
                assert!(x.is_finite() && x > 0.0, "{p}.{k} = {x}");
            }
            // utime + stime count in clock ticks (10 ms): a short window may see none.
            assert!(num(c, &["cpu", p, "process_percent"]) >= 0.0);
        }
        assert!(num(c, &["cpu", "ipc_threads_percent"]) > 0.0);
        assert!(c["deadline_misses"].as_u64().is_some() && c["hop_p99_within_target"].as_bool().is_some());
        // The controller records both of its numbers per command: state-to-command runs from the
        // state's publication, which precedes the command's, so it is at least the
        // planner-to-controller hop at every quantile (a command carrying the wrong state
        // timestamp breaks this).
        for q in ["p50", "p99", "p99_9", "max"] {
            let (s2c, p2c) = (num(c, &["state_to_command", q]), num(c, &["hops", "planner_to_controller", q]));
            assert!(s2c >= p2c, "{}: state_to_command.{q} {s2c} < planner_to_controller.{q} {p2c}", c["name"]);
        }
    }
    assert_no_bench_leftovers();
}

#[test]
fn bench_soak_tiny_writes_the_documented_table_and_json() {
    let dir = Dir::new("soak");
    let json = dir.0.join("soak.json");
    let json_arg = json.to_string_lossy().to_string();
    // fig5 has no assessment phase: the 30 ticks are search ticks with real solves. 300 ms ticks:
    // at 100 ms, under two CPU burners and a build, the model was still being prepared after the
    // 3 s of the run, and no solve happened.
    let args = ["soak", "--scenario", "scenarios/paper-fig5.toml", "--ticks", "30", "--tick-ms", "300", "--json", &json_arg];
    let table = bench(&args, &dir, Duration::from_secs(90));
    assert!(table.contains("| deadline misses (controller) |") && table.contains("| planner RSS growth |"), "{table}");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&json).expect("JSON written")).expect("JSON parses");
    assert_eq!(num(&v, &["ticks"]), 30.0, "{v:#}");
    assert_eq!(num(&v, &["commands_published"]), 30.0, "every state answered: {v:#}");
    assert!(num(&v, &["search_ticks"]) > 0.0 && num(&v, &["solves"]) > 0.0, "{v:#}");
    // fig5 has no assessment phase: every tick is a search tick, and the mission never restarts
    // (no cuboid list cleared). (Missing actuations are not pinned: at these tick lengths they
    // depend on the machine's load.)
    assert_eq!(num(&v, &["search_ticks"]), 30.0, "{v:#}");
    assert_eq!(v["mission_loops"].as_u64(), Some(0), "{v:#}");
    assert!(num(&v, &["solves"]) <= 30.0, "at most one solve per tick: {v:#}");
    for k in ["deadline_misses", "late_commands", "late_publications", "missing_actuations", "fallbacks", "mission_loops"] {
        assert!(v[k].as_u64().is_some(), "{k}: {v:#}");
    }
    for q in ["p50", "p95", "p99", "max"] {
        let t = num(&v, &["tick_time_ms", q]);
        assert!(t.is_finite() && t > 0.0, "tick_time_ms.{q} = {t}");
        assert!(num(&v, &["state_to_command_us", q]) > 0.0);
    }
    // The first RSS sample at tick 15 (half of 30), the last at the end.
    assert!(num(&v, &["rss_start", "tick"]) >= 15.0 && num(&v, &["rss_end", "tick"]) >= 29.0, "{v:#}");
    assert!(num(&v, &["rss_start", "vm_rss_kib"]) > 1000.0 && num(&v, &["rss_end", "vm_rss_kib"]) > 1000.0);
    assert_eq!(num(&v, &["rss_growth_kib"]), num(&v, &["rss_end", "vm_rss_kib"]) - num(&v, &["rss_start", "vm_rss_kib"]));
    assert!(!v["rss_series"].as_array().expect("series").is_empty());
    assert!(v["zero_deadline_misses"].as_bool().is_some() && v["rss_growth_within_target"].as_bool().is_some());
    assert_no_bench_leftovers();
}
