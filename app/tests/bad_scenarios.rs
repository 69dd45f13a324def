//! Bad scenario files: each is `scenarios/paper-fig5.toml` with one thing broken, run through the
//! real `planner simulate` binary. Every one must exit with status 2 and print exactly one line
//! on stderr that names the file, the key and the problem.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Copy of `scenarios/paper-fig5.toml`.
const PAPER_FIG5: &str = r#"# The paper's Fig. 5: one 60 m cube searched on its four lateral faces from d = 27 m
# (r(27) = 31.2 m, so 2 x 2 cells of 30 m per face, 16 cuboids), start [60, 230, 10],
# T = 10, weights (a, b, c) = (0.3, 0.001, 1.5), Sec. VII-A agent.
# The paper gives sizes, not positions: the cube is placed so that the start lies
# west of it at the height of its lower cells, as drawn in Fig. 5a.
name = "paper-fig5"

[agent]
dt = 1.0
mass = 3.35
drag = 0.2
u_max = 20.0
v_max = 15.0
start = [60.0, 230.0, 10.0]
safety_margin = 1.0

[camera]
fov_deg = 60.0

[search]
horizon = 10
weights = [0.3, 0.001, 1.5]
max_steps = 300

[bounds]
min = [0.0, 0.0, 0.0]
max = [600.0, 400.0, 120.0]

[[object]]
min = [225.0, 180.0, 0.0]
max = [285.0, 240.0, 60.0]
distance = 27.0
faces = ["-x", "+y", "+x", "-y"]
"#;

/// A fresh directory for one case.
fn case_dir(case: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("planner-bad-scenarios-{}-{case}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create temp dir");
    dir
}

/// The paper-fig5 text with `from` replaced (exactly once) by `to`.
fn variant(from: &str, to: &str) -> String {
    assert_eq!(PAPER_FIG5.matches(from).count(), 1, "{from:?} must occur exactly once in paper-fig5");
    PAPER_FIG5.replacen(from, to, 1)
}

fn run(path: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_planner"))
        .arg("simulate")
        .arg(path)
        .args(["--max-steps", "1", "--quiet"])
        .output()
        .expect("run planner")
}

/// Runs one case; returns a description of everything wrong with its outcome (empty when fine).
fn check(case: &str, text: Option<&str>, want: &[&str]) -> Vec<String> {
    let dir = case_dir(case);
    let path = dir.join(format!("{case}.toml"));
    if let Some(t) = text {
        std::fs::write(&path, t).expect("write scenario");
    }
    let out = run(&path);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let mut bad = Vec::new();
    if out.status.code() != Some(2) {
        bad.push(format!("exit status {:?}, expected Some(2)", out.status.code()));
    }
    let file = path.display().to_string();
    if !stderr.contains(&file) {
        bad.push(format!("stderr does not name the file {file}"));
    }
    for w in want {
        if !stderr.contains(w) {
            bad.push(format!("stderr lacks {w:?}"));
        }
    }
    let lines = stderr.lines().filter(|l| !l.trim().is_empty()).count();
    if lines != 1 {
        bad.push(format!("stderr has {lines} non-empty lines, expected 1"));
    }
    if !bad.is_empty() {
        bad.insert(0, format!("stderr was: {stderr:?}"));
    } else {
        let _ = std::fs::remove_dir_all(&dir);
    }
    bad.into_iter().map(|b| format!("{case}: {b}")).collect()
}

#[test]
fn bad_scenarios_exit_2_with_one_readable_line() {
    let obstacle = format!("{PAPER_FIG5}\n[[obstacle]]\nmin = [50.0, 220.0, 0.0]\nmax = [70.0, 240.0, 20.0]\n");
    // Capacities of the map sample: 32 objects, 64 obstacles (one more of each here).
    let extra_object = "\n[[object]]\nmin = [400.0, 20.0, 0.0]\nmax = [410.0, 30.0, 10.0]\ndistance = 5.0\nfaces = [\"+z\"]\n";
    let too_many_objects = format!("{PAPER_FIG5}{}", extra_object.repeat(32));
    let too_many_obstacles = format!(
        "{PAPER_FIG5}{}",
        (0..65).map(|i| format!("\n[[obstacle]]\nmin = [{}.0, 350.0, 0.0]\nmax = [{}.5, 351.0, 1.0]\n", 5 * i, 5 * i)).collect::<String>()
    );
    let cases: Vec<(&str, Option<String>, Vec<&str>)> = vec![
        ("missing-key", Some(variant("mass = 3.35\n", "")), vec!["agent", "missing field `mass`"]),
        ("unknown-key", Some(variant("[agent]\n", "[agent]\ncolour = \"red\"\n")), vec!["agent", "unknown field", "colour"]),
        ("wrong-type", Some(variant("horizon = 10\n", "horizon = \"ten\"\n")), vec!["search.horizon", "invalid type"]),
        ("nan", Some(variant("drag = 0.2\n", "drag = nan\n")), vec!["agent.drag", "finite"]),
        (
            "min-gt-max",
            Some(variant("min = [225.0, 180.0, 0.0]", "min = [300.0, 180.0, 0.0]")),
            vec!["object[0].min[0]", "min must be < max"],
        ),
        ("start-in-obstacle", Some(obstacle), vec!["agent.start", "inside obstacle[0]"]),
        (
            "unknown-face",
            Some(variant(r#"faces = ["-x", "+y", "+x", "-y"]"#, r#"faces = ["-x", "up"]"#)),
            vec!["object[0].faces", "unknown variant"],
        ),
        ("zero-distance", Some(variant("distance = 27.0", "distance = 0.0")), vec!["object[0].distance", "> 0"]),
        ("negative-distance", Some(variant("distance = 27.0", "distance = -5.0")), vec!["object[0].distance", "> 0"]),
        // 0.1 m instead of 27 m: a 0.115 m footprint, about a million cuboids per face.
        (
            "tiny-distance",
            Some(variant("distance = 27.0", "distance = 0.1")),
            vec!["object[0].distance", "0.115 m camera footprint", "search cuboids", "at most 2000"],
        ),
        ("zero-horizon", Some(variant("horizon = 10\n", "horizon = 0\n")), vec!["search.horizon", "got 0"]),
        ("syntax-error", Some(variant("start = [60.0, 230.0, 10.0]", "start = [60.0, 230.0, 10.0")), vec!["(syntax)"]),
        ("nonexistent-file", None, vec!["cannot read"]),
        ("too-many-objects", Some(too_many_objects), vec!["object", "at most 32 objects", "got 33"]),
        ("too-many-obstacles", Some(too_many_obstacles), vec!["obstacle", "at most 64 obstacles", "got 65"]),
    ];
    let mut failures = Vec::new();
    for (case, text, want) in &cases {
        failures.extend(check(case, text.as_deref(), want));
    }
    assert!(failures.is_empty(), "{} problem(s):\n{}", failures.len(), failures.join("\n"));
}

/// The multicopter keys of `[agent]` (docs/formulation.md, "Multicopter limits"): each refused
/// when not positive and finite (the tilt also at 90 deg or more), and a start velocity over one
/// of them refused, each naming the key and the value.
#[test]
fn bad_limit_keys_exit_2_with_one_readable_line() {
    let with = |keys: &str| variant("safety_margin = 1.0\n", &format!("safety_margin = 1.0\n{keys}"));
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        ("horizontal-speed-negative", with("horizontal_speed_max = -9.0\n"), vec!["agent.horizontal_speed_max", "> 0", "-9"]),
        ("horizontal-speed-nan", with("horizontal_speed_max = nan\n"), vec!["agent.horizontal_speed_max", "finite"]),
        ("climb-zero", with("climb_speed_max = 0.0\n"), vec!["agent.climb_speed_max", "> 0", "got 0"]),
        ("climb-inf", with("climb_speed_max = inf\n"), vec!["agent.climb_speed_max", "finite", "inf"]),
        ("sink-negative", with("sink_speed_max = -1.2\n"), vec!["agent.sink_speed_max", "> 0", "-1.2"]),
        ("accel-zero", with("horizontal_accel_max = 0.0\n"), vec!["agent.horizontal_accel_max", "> 0"]),
        ("tilt-90", with("tilt_max_deg = 90.0\n"), vec!["agent.tilt_max_deg", "(0, 90)", "got 90"]),
        ("tilt-negative", with("tilt_max_deg = -35.0\n"), vec!["agent.tilt_max_deg", "(0, 90)", "-35"]),
        ("tilt-nan", with("tilt_max_deg = nan\n"), vec!["agent.tilt_max_deg", "finite"]),
        ("tilt-wrong-type", with("tilt_max_deg = \"steep\"\n"), vec!["agent.tilt_max_deg", "invalid type"]),
        (
            "start-faster-than-horizontal",
            with("horizontal_speed_max = 9.0\nstart_velocity = [7.0, 7.0, 0.0]\n"),
            vec!["agent.start_velocity", "horizontal speed 9.899", "horizontal_speed_max 9"],
        ),
        (
            "start-climbing-too-fast",
            with("climb_speed_max = 2.5\nstart_velocity = [0.0, 0.0, 3.0]\n"),
            vec!["agent.start_velocity[2]", "climbs at 3", "climb_speed_max 2.5"],
        ),
        (
            "start-sinking-too-fast",
            with("sink_speed_max = 1.2\nstart_velocity = [0.0, 0.0, -2.0]\n"),
            vec!["agent.start_velocity[2]", "sinks at 2", "sink_speed_max 1.2"],
        ),
    ];
    let mut failures = Vec::new();
    for (case, text, want) in &cases {
        failures.extend(check(case, Some(text), want));
    }
    assert!(failures.is_empty(), "{} problem(s):\n{}", failures.len(), failures.join("\n"));
}

#[test]
fn paper_fig5_unmodified_runs() {
    let dir = case_dir("control");
    let path = dir.join("paper-fig5.toml");
    std::fs::write(&path, PAPER_FIG5).expect("write scenario");
    let out = run(&path);
    assert_eq!(out.status.code(), Some(0), "unmodified paper-fig5 failed; stderr: {}", String::from_utf8_lossy(&out.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The cases above break an embedded copy of the shipped scenario; the copy must be the shipped
/// file, byte for byte. A missing or unreadable file fails the test (it used to pass silently).
#[test]
fn embedded_copy_matches_the_shipped_scenario() {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/paper-fig5.toml");
    let text = std::fs::read_to_string(&shipped).unwrap_or_else(|e| panic!("cannot read {}: {e}", shipped.display()));
    assert_eq!(text, PAPER_FIG5, "scenarios/paper-fig5.toml changed; update PAPER_FIG5");
}
