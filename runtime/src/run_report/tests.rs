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
    let name = |v: serde_json::Value| v.as_str().unwrap().to_string();
    for s in [SolveSource::Optimal, SolveSource::TimeLimited, SolveSource::NoSolution, SolveSource::Done] {
        assert_eq!(name(serde_json::to_value(s).unwrap()), s.as_str());
        assert_eq!(serde_json::from_value::<SolveSource>(s.as_str().into()).unwrap(), s);
    }
    for s in [AppliedSource::None, AppliedSource::Command, AppliedSource::Hold, AppliedSource::Missing] {
        assert_eq!(name(serde_json::to_value(s).unwrap()), s.as_str());
        assert_eq!(serde_json::from_value::<AppliedSource>(s.as_str().into()).unwrap(), s);
    }
    for k in [MissKind::Deadline, MissKind::NextState, MissKind::LateCommand] {
        assert_eq!(name(serde_json::to_value(k).unwrap()), k.as_str());
        assert_eq!(serde_json::from_value::<MissKind>(k.as_str().into()).unwrap(), k);
    }
    let names: Vec<&str> =
        [SolveSource::Optimal, SolveSource::TimeLimited, SolveSource::NoSolution, SolveSource::Done].map(SolveSource::as_str).into();
    assert_eq!(names, ["optimal", "time_limited", "no_solution", "done"]);
    let names: Vec<&str> =
        [AppliedSource::None, AppliedSource::Command, AppliedSource::Hold, AppliedSource::Missing].map(AppliedSource::as_str).into();
    assert_eq!(names, ["none", "command", "hold", "missing"]);
    let names: Vec<&str> = [MissKind::Deadline, MissKind::NextState, MissKind::LateCommand].map(MissKind::as_str).into();
    assert_eq!(names, ["deadline", "next_state", "late_command"]);
}
