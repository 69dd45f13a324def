//! Every benchmark runs on a tiny setting, so that none can rot. These assert that the outputs
//! are well-formed (fields, counts, finite numbers), never their speed.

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
        .args(["bench", "p2", "--scenario", &scenario("paper-fig5.toml"), "--max-steps", "3", "--json"])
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
    let plot = std::fs::read_to_string(&svg).unwrap();
    assert!(plot.starts_with("<svg") && plot.trim_end().ends_with("</svg>") && plot.contains("<polyline"));
    assert!(!plot.contains("NaN"));
    let _ = std::fs::remove_dir_all(dir);
}
