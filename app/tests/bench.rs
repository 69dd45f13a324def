//! Every benchmark runs on a tiny setting, so that none can rot. These assert that the outputs
//! are well-formed (fields, counts, finite numbers) and pin values that a regression of what is
//! computed would change (what was flown, what was solved, where the plot draws it), never speed.

use std::path::PathBuf;
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("planner-bench-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn scenario(name: &str) -> String {
    format!("{}/../scenarios/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn bench_p2_tiny_writes_the_documented_json() {
    let dir = tmp("p2");
    let json = dir.join("p2.json");
    let out = Command::new(env!("CARGO_BIN_EXE_planner"))
        // No tick budget: it is wall-clock, and on a loaded machine the compact configurations'
        // first solves (no warm start) then ended without a plan and the agent never moved.
        .args(["bench", "p2", "--scenario", &scenario("paper-fig5.toml"), "--max-steps", "3", "--tick-budget-ms", "0", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("| configuration |") && table.contains("compact+prune+warm"), "{table}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["scenario"], "paper-fig5");
    let configs = v["configurations"].as_array().unwrap();
    let names: Vec<&str> = configs.iter().map(|c| c["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["paper", "compact", "compact+prune", "compact+prune+warm"]);
    for c in configs {
        for q in ["p50", "p95", "p99", "max"] {
            let t = c["tick_ms"][q].as_f64().unwrap();
            assert!(t.is_finite() && t > 0.0, "{}: tick_ms.{q} = {t}", c["name"]);
        }
        assert!(c["build_share"].as_f64().unwrap() >= 0.0 && c["build_share"].as_f64().unwrap() <= 1.0);
        assert!(c["nodes"]["p50"].as_f64().is_some() && c["nodes"]["max"].as_f64().is_some());
        assert!(c["binaries"]["max"].as_u64().unwrap() > 0);
        assert!(c["binaries"]["mean"].as_f64().unwrap() > 0.0);
        assert_eq!(c["steps"].as_u64().unwrap(), 3);
        assert!(c["warm_start_accepted"].as_u64().is_some());
        assert!((0.0..=1.0).contains(&c["coverage"].as_f64().unwrap()));
        assert!(c["min_clearance_m"].as_f64().unwrap() >= 0.0);
    }
    // The paper's model has the paper's binary count (16 cuboids, T = 10, the object as obstacle).
    assert_eq!(configs[0]["binaries"]["max"].as_u64().unwrap(), 1212);
    // The compact model without pruning: T N = 160 visit binaries, and 6 face binaries for the
    // cube at each step but the first (from the start, west of the cube at the height of its
    // lower cells, only its -x face can separate the first segment: imposed without a binary).
    assert_eq!(configs[1]["binaries"]["max"].as_u64().unwrap(), 160 + 9 * 6);
    // What was flown. From rest, 165 m west of the cube, every configuration's optimum is full
    // throttle east: v = 20 / 3.35 = 5.97 m/s after one step and 0.8 * 5.97 + 5.97 = 10.75 after
    // two, so after three steps x = 60 + 5.97 + 10.75 = 76.72 and the clearance to the cube's
    // -x face (x = 225; y and z stay within the cube's) is 148.28 m.
    let full_throttle = 225.0 - 60.0 - (1.0 + 1.8) * 20.0 / 3.35;
    for c in configs {
        let clearance = c["min_clearance_m"].as_f64().unwrap();
        assert!((clearance - full_throttle).abs() < 1e-6, "{}: min clearance {clearance}, full throttle gives {full_throttle}", c["name"]);
        assert_eq!(c["coverage"].as_f64().unwrap(), 0.0, "{}: no cuboid is within three steps", c["name"]);
        assert_eq!(c["fallbacks"].as_u64().unwrap(), 0, "{}", c["name"]);
    }
    assert!(configs[3]["warm_start_accepted"].as_u64().unwrap() >= 1);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn bench_p1_tiny_writes_table_json_and_plot() {
    let dir = tmp("p1");
    let (json, svg) = (dir.join("p1.json"), dir.join("p1.svg"));
    let out = Command::new(env!("CARGO_BIN_EXE_planner"))
        .args(["bench", "p1", "--trials", "2", "--waypoints", "2..3", "--horizon", "20", "--time-limit", "20", "--json"])
        .arg(&json)
        .arg("--svg")
        .arg(&svg)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = v["study"]["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for (r, k) in rows.iter().zip([2, 3]) {
        assert_eq!(r["waypoints"].as_u64().unwrap(), k);
        assert_eq!(r["trials"].as_u64().unwrap(), 2);
        assert!(r["runtime_s_mean"].as_f64().unwrap() > 0.0);
        assert!(r["runtime_s_max"].as_f64().unwrap() >= r["runtime_s_mean"].as_f64().unwrap());
        assert!(r["objective_mean"].as_f64().unwrap() >= 0.0);
        // T x |J| visit binaries.
        assert_eq!(r["binaries"].as_u64().unwrap(), 20 * k);
    }
    // What was solved (seeded trials, one thread, fixed HiGHS seed; gaps 1 % or 0.5 m absolute):
    // with 2 waypoints both trials visit every waypoint (objective 0 m, so at most the 0.5 m
    // absolute gap); with 3 one trial cannot, its optimum J* is in [3.35, 3.85] m (measured
    // 3.848 m within the gap), so any accepted solution lies in [3.35, 4.35] m.
    let objective_max = |r: &serde_json::Value| r["objective_max"].as_f64().unwrap();
    assert!(objective_max(&rows[0]) <= 0.5, "2 waypoints: {}", rows[0]);
    assert!((3.34..=4.35).contains(&objective_max(&rows[1])), "3 waypoints: {}", rows[1]);
    for r in rows {
        assert_eq!(r["time_limited"].as_u64().unwrap(), 0, "{r}");
    }
    let plot = std::fs::read_to_string(&svg).unwrap();
    assert!(plot.starts_with("<svg") && plot.trim_end().ends_with("</svg>") && plot.contains("<polyline"));
    assert!(!plot.contains("NaN"));
    // The plot shows these rows: panel (b), 360 x 280 px from (510, 40), x from 2 to 3 waypoints,
    // y up to 1.1 times the largest mean objective; the 2-waypoint mean (0 m) sits on the bottom
    // left corner and the largest at 40 + 280 - 280 / 1.1 = 65.5 px.
    let means: Vec<f64> = rows.iter().map(|r| r["objective_mean"].as_f64().unwrap()).collect();
    let top = means.iter().copied().fold(0.0, f64::max) * 1.1;
    let points: Vec<String> =
        means.iter().enumerate().map(|(i, m)| format!("{:.1},{:.1}", 510.0 + 360.0 * i as f64, 40.0 + 280.0 - m / top * 280.0)).collect();
    assert_eq!(points[0], "510.0,320.0");
    assert_eq!(points[1], "870.0,65.5");
    let objective_line = format!(r##"<polyline points="{}" fill="none" stroke="#2ca02c""##, points.join(" "));
    assert!(plot.contains(&objective_line), "{objective_line} not in {plot}");
    let _ = std::fs::remove_dir_all(dir);
}
