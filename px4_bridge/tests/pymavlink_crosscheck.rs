//! The bridge's MAVLink checked against an independent implementation, pymavlink: a Python peer
//! (`tests/pymavlink_peer.py`) plays the autopilot with pymavlink-encoded frames and decodes and
//! checks every frame the bridge sends. `./sar test` installs pymavlink (pinned,
//! `tests/python/requirements.txt`) into its own virtual environment and names its interpreter in
//! `SAR_PYTHON`; without `SAR_PYTHON` the test uses `python3`. Without pymavlink this test FAILS,
//! it never passes silently.

mod common;

use std::process::Command;
use std::time::Duration;

use common::*;

const S: Duration = Duration::from_secs(1);

#[test]
fn pymavlink_decodes_the_bridge_and_the_bridge_decodes_pymavlink() {
    let python = std::env::var("SAR_PYTHON").unwrap_or_else(|_| "python3".into());
    let probe = Command::new(&python).args(["-c", "import pymavlink"]).output();
    match probe {
        Ok(o) if o.status.success() => {}
        Ok(o) => panic!(
            "pymavlink is not installed (`{python} -c 'import pymavlink'`: {}): run the tests with `./sar test`, which installs it, or `{python} -m pip install -r tests/python/requirements.txt`",
            String::from_utf8_lossy(&o.stderr).trim()
        ),
        Err(e) => panic!("{python} not found ({e}): run the tests with `./sar test`, which sets SAR_PYTHON to its own Python"),
    }
    let dir = scratch("pymavlink");
    let _clean = PrefixCleanup(prefix("pymavlink"));
    let port = free_port();
    let prefix = prefix("pymavlink");
    let br = dir.join("bridge.json");
    let listener = TestPlanner::listen(&prefix);
    let mut bridge = spawn(
        &bridge_bin(),
        &bridge_args(port, &prefix, &br, &["--origin", "100,200,0", "--start", "97,205,12", "--planner-loss-s", "60"]),
        &dir,
        "bridge",
    );
    wait_log(&dir, "bridge", "ready", 10 * S);
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/pymavlink_peer.py");
    let out = Command::new(&python).arg(&script).arg(port.to_string()).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    eprintln!("pymavlink peer: {stdout}{}", String::from_utf8_lossy(&out.stderr));
    let state = listener.view.lock().unwrap().latest;
    let states = listener.view.lock().unwrap().states;
    drop(listener);
    // The peer is gone with the vehicle "in OFFBOARD": the hand-back streams the hold for its
    // 5 s timeout before the bridge exits.
    stop(&mut bridge, 10 * S);
    assert!(out.status.success(), "pymavlink found problems: {stdout}");
    let b = read_json(&br);
    eprintln!("bridge drops: {}", b["drops"]);
    // pymavlink's ODOMETRY (NED 5,-3,-12, heading east, 1 m/s forward) as the scenario's ENU state.
    let s = state.expect("a state from pymavlink's ODOMETRY");
    eprintln!("{states} states; the last: position {:?}, velocity {:?}", s.position, s.velocity);
    let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|i| (a[i] - b[i]).abs() < 1e-4);
    assert!(close(s.position, [97.0, 205.0, 12.0]), "{:?}", s.position);
    assert!(close(s.velocity, [1.0, 0.0, 0.0]), "{:?}", s.velocity);
    assert!(states >= 10);
    let d = &b["drops"];
    for k in ["crc_failures", "unknown_messages", "non_finite_states", "other_systems"] {
        assert!(d[k].as_u64().unwrap() >= 1, "{k} not counted: {d}");
    }
    assert_eq!(d["decode_errors"], 0);
    // pymavlink's PARAM_VALUEs are the limits flown.
    assert_eq!(b["limits"]["source"], "vehicle", "{}", b["limits"]);
    assert_eq!(b["limits"]["horizontal_speed_max_mps"], 12.0);
    assert_eq!(b["limits"]["horizontal_accel_max_mps2"], 5.0);
    assert_eq!(b["handback"]["outcome"], "timeout", "{}", b["handback"]);
}
