//! Reports and flight logs written and read back.

use super::*;

#[test]
fn records_come_back_from_the_flight_log() {
    let dir = std::env::temp_dir().join(format!("sar-flight-log-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let report_path = dir.join("planner_report.json");
    let mut log = FlightLog::create(&flight_log_path(&report_path)).unwrap();
    log.record(&PlannerRecord::Tick(PlannerTick { state_sequence: 7, phase: Phase::Search, ..Default::default() }));
    log.record(&PlannerRecord::StateLatency { us: 12.5 });
    log.record(&PlannerRecord::Solve(SolveRecord {
        state_sequence: 7,
        tick_ms: 3.0,
        binaries: 0,
        warm_start_accepted: false,
        objective_error_bound: 0.0,
        source: SolveSource::TimeLimited,
        time_limit_ms: 0.0,
        on_time: true,
    }));
    let report = PlannerReport { flight_log: Some(log.path().to_path_buf()), ..Default::default() };
    assert!(log.finish());
    write_json(&report_path, &report).unwrap();
    let back: PlannerReport = read_report(&report_path).unwrap();
    assert_eq!((back.ticks.len(), back.ticks[0].state_sequence, back.ticks[0].phase), (1, 7, Phase::Search));
    assert_eq!((back.solves.len(), back.state_latency_us.clone()), (1, vec![12.5]));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The typed fields write the names the files and docs have always carried.
#[test]
fn typed_fields_write_their_names() {
    // Each value's JSON name is the one the reports always had, it reads back, and the messages
    // print the same name.
    fn check<T: Serialize + serde::de::DeserializeOwned + std::fmt::Display + PartialEq + std::fmt::Debug + Copy>(cases: &[(T, &str)]) {
        for &(v, expected) in cases {
            assert_eq!(serde_json::to_value(v).unwrap(), serde_json::Value::from(expected));
            assert_eq!(serde_json::from_value::<T>(expected.into()).unwrap(), v);
            assert_eq!(v.to_string(), expected);
        }
    }
    check(&[
        (SolveSource::Optimal, "optimal"),
        (SolveSource::TimeLimited, "time_limited"),
        (SolveSource::NoSolution, "no_solution"),
        (SolveSource::Done, "done"),
    ]);
    check(&[
        (AppliedSource::None, "none"),
        (AppliedSource::Command, "command"),
        (AppliedSource::Hold, "hold"),
        (AppliedSource::Missing, "missing"),
    ]);
    check(&[(MissKind::Deadline, "deadline"), (MissKind::NextState, "next_state"), (MissKind::LateCommand, "late_command")]);
}

/// The P1 section keeps its fields at the top level, and a missing gap comes back as NaN.
#[test]
fn p1_report_round_trips_with_its_flat_fields() {
    let p1 = P1Report {
        summary: P1Summary {
            status: P1Status::TimeLimited,
            visit_times: vec![3, 9],
            visit_l1_m: vec![0.5, 0.25],
            objective: 12.0,
            mip_gap: f64::NAN,
            solve_ms: 40.0,
            nodes: 7,
            binaries: 20,
            solves: 2,
            replans: 1,
            rejected: Some("unsafe".into()),
        },
        first_sequence: 0,
    };
    let json = serde_json::to_value(&p1).unwrap();
    let mut keys: Vec<&str> = json.as_object().unwrap().keys().map(String::as_str).collect();
    keys.sort_unstable();
    let mut want = [
        "status",
        "visit_times",
        "visit_l1_m",
        "objective",
        "mip_gap",
        "solve_ms",
        "nodes",
        "binaries",
        "first_sequence",
        "solves",
        "replans",
        "rejected",
    ];
    want.sort_unstable();
    assert_eq!(keys, want);
    assert_eq!((json["status"].as_str(), json["mip_gap"].is_null()), (Some("time_limited"), true));
    let back: P1Report = serde_json::from_value(json).unwrap();
    assert_eq!((back.summary.status, back.summary.visit_times, back.summary.replans), (P1Status::TimeLimited, vec![3, 9], 1));
    assert!(back.summary.mip_gap.is_nan());
    // Reports written before the re-plan counters still read.
    let old = r#"{"status":"optimal","visit_times":[],"visit_l1_m":[],"objective":1.0,"mip_gap":0.0,"solve_ms":2.0,"nodes":0,"binaries":4,"first_sequence":0}"#;
    let back: P1Report = serde_json::from_str(old).unwrap();
    assert_eq!((back.summary.status, back.summary.solves, back.summary.rejected), (P1Status::Optimal, 0, None));
}
