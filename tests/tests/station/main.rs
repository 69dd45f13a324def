//! The off-board link and the ground station end to end: real `planner launch --link zenoh` runs
//! (real iceoryx2, real Zenoh sessions on loopback), a real `sar_station`, and peers that misbehave
//! on real Zenoh sessions. Each test has its own ports, iceoryx2 prefix and directory. Timing is not
//! asserted (docs/station.md has the measurements); behaviour is.

mod browser;
mod support;

use std::time::{Duration, Instant};

use interfaces::{StateSample, LAYOUT_VERSION};
use link::keys::Topic;
use link::wire::{as_bytes, realtime_ns, Envelope};
use serde_json::Value;
use support::*;
use tests::under_watchdog;
use zenoh::Wait;

const FIG5: &str = "scenarios/paper-fig5.toml";

/// A mission with the link, watched by a station, both with the shipped security configuration
/// (authentication, access control on both ends): everything the vehicle publishes arrives, is
/// accepted and is shown; the station and the link hold sockets on loopback only, and the station
/// drops nothing.
#[test]
fn a_mission_with_the_link_reaches_the_station_over_loopback_only() {
    let dir = Dir::new("mission");
    let record = dir.0.join("mission.rrd");
    let station =
        Station::start(&dir.0, "a", None, &["--zenoh-config", "config/zenoh/station.json5", "--record", record.to_str().unwrap()]);
    let prefix = format!("sartest_link_{}_", std::process::id());
    let mut launch = start_launch(
        &dir.0,
        "a",
        &prefix,
        FIG5,
        &["--tick-ms", "100", "--max-steps", "60", "--link", "zenoh:config/zenoh/vehicle.json5", "--link-connect", &station.endpoint],
    );
    let pgid = launch.id() as i32;
    let mut seen = Vec::new();
    let mut link_seen = false;
    let status = under_watchdog(pgid, Duration::from_secs(170), "the launch with the link", || loop {
        seen.extend(sockets_of(station.pid()));
        if let Some(pid) = link_pid(&prefix) {
            link_seen = true;
            seen.extend(sockets_of(pid));
        }
        if let Ok(Some(status)) = launch.try_wait() {
            break status;
        }
        std::thread::sleep(Duration::from_millis(300));
    });
    assert!(status.success(), "launch: {status}\n{}", std::fs::read_to_string(dir.0.join("launch-a.log")).unwrap_or_default());
    assert!(link_seen, "the link process ran");
    seen.sort();
    seen.dedup();
    assert!(seen.iter().any(|s| s.proto.starts_with("tcp")), "the station's and the link's sockets were seen: {seen:?}");
    let off: Vec<&Socket> = seen.iter().filter(|s| !on_loopback(s)).collect();
    assert!(off.is_empty(), "sockets off the loopback: {off:?}");

    let s = summary(&dir.0, "a");
    // `incomplete` is the step limit's end (the test flies a part of the mission).
    assert!(s["status"] == "complete" || s["status"] == "incomplete", "{}", s["status"]);
    let published = u(&s, &["pipeline", "states_published"]);
    eprintln!("mission: {} sockets seen, all on loopback: {seen:?}", seen.len());
    let r = station.wait_report(Duration::from_secs(10), |r| u(r, &["vehicles", "uav1", "topics", "state", "accepted"]) + 2 >= published);
    let v = &r["vehicles"]["uav1"];
    let accepted = u(v, &["topics", "state", "accepted"]);
    // The link may connect a moment after the first states: a few may be missed, none lost later.
    assert!(accepted + 5 >= published && accepted > 0, "{accepted} of {published} states reached the station: {r}");
    assert!(u(v, &["topics", "plan", "accepted"]) > 0 && u(v, &["topics", "coverage", "accepted"]) > 0, "{r}");
    assert!(u(v, &["topics", "map", "accepted"]) >= 1, "{r}");
    assert_eq!(u(v, &["map_objects"]), 1, "paper-fig5 has one object: {r}");
    assert!(u(v, &["faces"]) >= 4 && u(v, &["cuboids_total"]) > 0, "{r}");
    for t in ["state", "plan", "map", "coverage"] {
        assert_eq!(v["topics"][t]["drops"], serde_json::json!({}), "{t}: {r}");
    }
    assert_eq!(u(&r, &["foreign_keys"]), 0);
    assert!(record.metadata().map(|m| m.len()).unwrap_or(0) > 1000, "the recording was written");
    let link: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.0.join("run-a/link_report.json")).expect("link report")).expect("JSON");
    assert!(u(&link, &["topics", "state", "published"]) >= accepted, "{link}");
}

fn rogue_session(endpoint: &str, user: Option<(&str, &str)>) -> zenoh::Session {
    let mut c = zenoh::Config::default();
    for (k, v) in [
        ("mode", "\"peer\"".to_string()),
        ("listen/endpoints", "[]".to_string()),
        ("connect/endpoints", format!("[\"{endpoint}\"]")),
        ("scouting/multicast/enabled", "false".to_string()),
        ("scouting/gossip/enabled", "false".to_string()),
    ] {
        c.insert_json5(k, &v).expect("config key");
    }
    if let Some((user, password)) = user {
        c.insert_json5("transport/auth/usrpwd/user", &format!("\"{user}\"")).expect("user");
        c.insert_json5("transport/auth/usrpwd/password", &format!("\"{password}\"")).expect("password");
    }
    zenoh::open(c).wait().expect("open a session")
}

fn good_state(seq: u64) -> StateSample {
    StateSample {
        layout_version: LAYOUT_VERSION,
        valid: 1,
        sequence: seq,
        monotonic_ns: interfaces::monotonic_ns(),
        position: [10.0, 20.0, 30.0],
        ..Default::default()
    }
}

fn put(s: &zenoh::Session, key: &str, payload: &[u8], env: Option<Envelope>) {
    let mut p = s.put(key, payload.to_vec());
    if let Some(e) = env {
        p = p.attachment(e.encode().to_vec());
    }
    p.wait().expect("put");
}

fn envelope(seq: u64, age_ns: u64) -> Envelope {
    Envelope { topic: Topic::State.id(), link_sequence: seq, monotonic_ns: interfaces::monotonic_ns(), realtime_ns: realtime_ns() - age_ns }
}

/// The shipped access control and authentication, against peers that misbehave: a peer without
/// credentials and a vehicle publishing under another vehicle's prefix are refused by Zenoh; a
/// peer with the vehicle's credentials that sends malformed, oversized, stale or repeated samples
/// is counted and dropped by the station, and its good samples still pass.
#[test]
fn peers_that_misbehave_under_a_vehicles_prefix_are_refused_or_counted_and_dropped() {
    let dir = Dir::new("rogue");
    let station = Station::start(&dir.0, "a", None, &["--zenoh-config", "config/zenoh/station.json5"]);
    let e = station.endpoint.clone();
    let anonymous = rogue_session(&e, None);
    let other_vehicle = rogue_session(&e, Some(("uav2", "uav2-dev-password")));
    let wrong_password = rogue_session(&e, Some(("uav1", "not-the-password")));
    let vehicle = rogue_session(&e, Some(("uav1", "uav1-dev-password")));
    // Let the subscriptions reach the peers that got in.
    std::thread::sleep(Duration::from_secs(2));
    let good = good_state(1);
    for (i, s) in [&anonymous, &other_vehicle, &wrong_password].into_iter().enumerate() {
        put(s, "sar/uav1/state", as_bytes(&good), Some(envelope(100 + i as u64, 0)));
    }
    put(&other_vehicle, "sar/uav1/plan", &[0u8; 16], Some(envelope(1, 0)));
    let mut seq = 0;
    let mut next = || {
        seq += 1;
        seq
    };
    put(&vehicle, "sar/uav1/state", as_bytes(&good), Some(envelope(next(), 0)));
    let nan = StateSample { position: [f64::NAN, 0.0, 0.0], ..good_state(2) };
    put(&vehicle, "sar/uav1/state", as_bytes(&nan), Some(envelope(next(), 0)));
    put(&vehicle, "sar/uav1/state", &vec![7u8; 1 << 16], Some(envelope(next(), 0)));
    put(&vehicle, "sar/uav1/state", as_bytes(&good_state(3)), Some(envelope(next(), 10_000_000_000)));
    put(&vehicle, "sar/uav1/state", as_bytes(&good_state(4)), None);
    let repeated = next();
    put(&vehicle, "sar/uav1/state", as_bytes(&good_state(5)), Some(envelope(repeated, 0)));
    put(&vehicle, "sar/uav1/state", as_bytes(&good_state(6)), Some(envelope(repeated, 0)));
    let r = station.wait_report(Duration::from_secs(15), |r| {
        let d = &r["vehicles"]["uav1"]["topics"]["state"]["drops"];
        u(d, &["invalid_non_finite"]) + u(d, &["size"]) + u(d, &["stale"]) + u(d, &["envelope"]) + u(d, &["out_of_order"]) == 5
    });
    let t = &r["vehicles"]["uav1"]["topics"]["state"];
    eprintln!(
        "misbehaving peers: the station's counts for sar/uav1/state: {t}; topics of uav1: {:?}",
        r["vehicles"]["uav1"]["topics"].as_object().map(|o| o.keys().collect::<Vec<_>>())
    );
    assert_eq!(u(t, &["accepted"]), 2, "the vehicle's two good samples, nothing of the others: {r}");
    for reason in ["invalid_non_finite", "size", "stale", "envelope", "out_of_order"] {
        assert_eq!(u(t, &["drops", reason]), 1, "{reason}: {r}");
    }
    assert!(r["vehicles"]["uav1"]["topics"]["plan"].is_null(), "uav2 cannot publish under sar/uav1: {r}");
    assert!(r["vehicles"]["uav2"].is_null(), "{r}");
    // The station's last position is the good sample's, not the NaN one's.
    assert_eq!(r["vehicles"]["uav1"]["last_position"], serde_json::json!([10.0, 20.0, 30.0]));
}

/// The station killed mid-mission and started again, then the link killed: the mission ends as it
/// would (complete, no restart on board but the link's), the new station catches up (the map, the
/// coverage and the states after its start), and sees the restarted link.
#[test]
fn the_station_and_the_link_die_mid_mission_and_the_vehicle_flies_on() {
    let dir = Dir::new("faults");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mut first = Station::start(&dir.0, "first", Some(endpoint.clone()), &[]);
    let prefix = format!("sartest_linkfault_{}_", std::process::id());
    let mut launch = start_launch(
        &dir.0,
        "a",
        &prefix,
        "scenarios/integrated-fig6.toml",
        &["--tick-ms", "250", "--link", "zenoh", "--link-connect", &endpoint],
    );
    let pgid = launch.id() as i32;
    let status = under_watchdog(pgid, Duration::from_secs(200), "the launch under faults", || {
        first.wait_report(Duration::from_secs(60), |r| u(r, &["vehicles", "uav1", "topics", "state", "accepted"]) > 20);
        first.kill();
        std::thread::sleep(Duration::from_secs(1));
        let second = Station::start(&dir.0, "second", Some(endpoint.clone()), &[]);
        second.wait_report(Duration::from_secs(30), |r| u(r, &["vehicles", "uav1", "topics", "state", "accepted"]) > 10);
        let pid = link_pid(&prefix).expect("the link runs");
        // SAFETY: kill(2) on the link process of this test's run.
        unsafe { libc::kill(pid, libc::SIGKILL) };
        let t0 = Instant::now();
        let restarted = loop {
            match link_pid(&prefix) {
                Some(p) if p != pid => break true,
                _ if t0.elapsed() > Duration::from_secs(20) => break false,
                _ => std::thread::sleep(Duration::from_millis(100)),
            }
        };
        assert!(restarted, "the supervisor restarted the link");
        let status = launch.wait().expect("wait");
        (status, second)
    });
    let (status, mut second) = status;
    assert!(status.success(), "launch: {status}\n{}", std::fs::read_to_string(dir.0.join("launch-a.log")).unwrap_or_default());
    let s = summary(&dir.0, "a");
    // `incomplete` is the step limit's end (the test flies a part of the mission).
    assert!(s["status"] == "complete" || s["status"] == "incomplete", "{}", s["status"]);
    let restarts = &s["pipeline"]["restarts"];
    assert_eq!(u(restarts, &["link"]), 1, "{restarts}");
    for p in ["planner", "controller", "estimator"] {
        assert_eq!(u(restarts, &[p]), 0, "{p}: {restarts}");
    }
    second.stop();
    let r = second.report();
    let v = &r["vehicles"]["uav1"];
    eprintln!(
        "faults: mission {} in {} steps, deadline misses {}, restarts {restarts}; the second station accepted {} states, {} maps, {} coverage samples, saw {} link restart(s), dropped {}",
        s["status"],
        u(&s, &["assessment_steps"]) + u(&s, &["search_steps"]),
        u(&s, &["deadline_misses"]),
        u(v, &["topics", "state", "accepted"]),
        u(v, &["topics", "map", "accepted"]),
        u(v, &["topics", "coverage", "accepted"]),
        u(v, &["topics", "state", "link_restarts"]),
        v["topics"]["state"]["drops"]
    );
    assert!(u(v, &["map_objects"]) >= 1 && u(v, &["faces"]) >= 4, "the second station caught up with the map and the coverage: {r}");
    assert!(u(v, &["topics", "state", "link_restarts"]) >= 1, "it saw the restarted link: {r}");
    assert!(u(v, &["topics", "state", "accepted"]) > 10, "{r}");
}
