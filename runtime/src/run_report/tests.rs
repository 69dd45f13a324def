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
    log.record(&PlannerRecord::Solve(SolveRecord { state_sequence: 7, tick_ms: 3.0, ..Default::default() }));
    let report = PlannerReport { flight_log: Some(log.path().to_path_buf()), ..Default::default() };
    assert!(log.finish());
    write_json(&report_path, &report).unwrap();
    let back: PlannerReport = read_report(&report_path).unwrap();
    assert_eq!((back.ticks.len(), back.ticks[0].state_sequence, back.ticks[0].phase), (1, 7, Phase::Search));
    assert_eq!((back.solves.len(), back.state_latency_us.clone()), (1, vec![12.5]));
    let _ = std::fs::remove_dir_all(&dir);
}
