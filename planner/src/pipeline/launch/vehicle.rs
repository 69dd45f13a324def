//! What a PX4 vehicle's run adds to the summary: the setpoint stream, the time to OFFBOARD, the
//! mode changes and the failsafes, from the bridge's report (and the mock autopilot's own view).
//! The reports are read as JSON: the planner does not link the bridge.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// One mode change or failsafe, as the bridge or the mock logged it.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct VehicleEvent {
    pub t_s: f64,
    pub kind: String,
    pub detail: String,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct VehicleStats {
    /// The bridge's report was there (a killed bridge writes none).
    pub bridge_report: bool,
    pub mavlink: String,
    /// The bridge locked its memory in RAM (`mlockall`).
    pub bridge_memory_locked: bool,
    /// SET_POSITION_TARGET_LOCAL_NED sent per second over the run, and the largest gap [ms].
    pub setpoint_rate_hz: f64,
    pub setpoint_largest_gap_ms: f64,
    pub setpoint_gaps_over_100ms: u64,
    /// The stream's longest gaps (at most 8, longest first) and when each ended.
    pub setpoint_longest_gaps: Vec<SetpointGap>,
    /// From the autopilot's first HEARTBEAT to the COMMAND_ACK accepting OFFBOARD [s] (`None` when
    /// the ACK was lost on the link; the HEARTBEAT showing OFFBOARD is below).
    pub time_to_offboard_s: Option<f64>,
    /// From the first HEARTBEAT to the first HEARTBEAT in OFFBOARD [s] (PX4's HEARTBEAT is 1 Hz).
    pub time_to_offboard_heartbeat_s: Option<f64>,
    pub offboard_requests: u64,
    /// The bridge's phase at the end (offboard, pilot_has_control, loiter_requested, ...).
    pub final_phase: String,
    pub mode_changes: Vec<VehicleEvent>,
    pub failsafes: Vec<VehicleEvent>,
    /// States for which no command arrived by the deadline: the bridge held.
    pub deadline_holds: u64,
    pub commands_flown: u64,
    pub states_refused_stale: u64,
    /// Command sample received -> first setpoint carrying it [us].
    pub command_to_setpoint_p50_us: f64,
    pub command_to_setpoint_p99_us: f64,
    /// The mock autopilot's own view (`--vehicle mock-px4`), when its report is there.
    pub mock: Option<MockView>,
}

/// One gap of the setpoint stream, as the bridge measured it (its report's `longest_gaps`).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct SetpointGap {
    pub gap_ms: f64,
    /// Since the first setpoint [s].
    pub ended_after_first_s: f64,
    /// `CLOCK_MONOTONIC` [s], to match against other logs of the machine.
    pub ended_monotonic_s: f64,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct MockView {
    pub offboard_setpoint_rate_hz: f64,
    pub offboard_largest_gap_ms: f64,
    pub failsafes: Vec<VehicleEvent>,
    pub final_mode: String,
    pub max_speed: f64,
    pub final_speed: f64,
}

fn read(path: &Path) -> Option<Value> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

fn num(v: &Value, path: &[&str]) -> f64 {
    path.iter().fold(v, |x, p| &x[*p]).as_f64().unwrap_or(0.0)
}

fn events(v: &Value) -> Vec<VehicleEvent> {
    v.as_array()
        .map(|a| {
            a.iter()
                .map(|e| VehicleEvent {
                    t_s: e["t_s"].as_f64().unwrap_or(0.0),
                    kind: e["kind"].as_str().or(e["mode"].as_str()).unwrap_or("").to_string(),
                    detail: e["detail"].as_str().or(e["reason"].as_str()).unwrap_or("").to_string(),
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The vehicle's statistics from the bridge's report and, if given, the mock's.
pub(crate) fn vehicle_stats(bridge: &Path, mock: Option<&Path>) -> VehicleStats {
    let mock = mock.and_then(read).map(|m| MockView {
        offboard_setpoint_rate_hz: num(&m, &["setpoints", "offboard_rate_hz"]),
        offboard_largest_gap_ms: num(&m, &["setpoints", "offboard_largest_gap_ms"]),
        failsafes: events(&m["failsafes"]),
        final_mode: m["final_mode"].as_str().unwrap_or("").into(),
        max_speed: num(&m, &["max_speed"]),
        final_speed: num(&m, &["final_speed"]),
    });
    let Some(b) = read(bridge) else { return VehicleStats { mock, ..Default::default() } };
    VehicleStats {
        bridge_report: true,
        mavlink: b["mavlink"].as_str().unwrap_or("").into(),
        bridge_memory_locked: b["memory_locked"].as_bool().unwrap_or(false),
        setpoint_rate_hz: num(&b, &["setpoint_stream", "rate_hz"]),
        setpoint_largest_gap_ms: num(&b, &["setpoint_stream", "largest_gap_ms"]),
        setpoint_gaps_over_100ms: num(&b, &["setpoint_stream", "gaps_over_100ms"]) as u64,
        setpoint_longest_gaps: serde_json::from_value(b["setpoint_stream"]["longest_gaps"].clone()).unwrap_or_default(),
        time_to_offboard_s: b["first_heartbeat_to_offboard_ack_s"].as_f64(),
        time_to_offboard_heartbeat_s: b["first_heartbeat_to_offboard_heartbeat_s"].as_f64(),
        offboard_requests: num(&b, &["offboard_requests"]) as u64,
        final_phase: b["final_phase"].as_str().unwrap_or("").into(),
        mode_changes: events(&b["mode_changes"]),
        failsafes: events(&b["failsafes"]),
        deadline_holds: num(&b, &["deadline_holds"]) as u64,
        commands_flown: num(&b, &["commands_flown"]) as u64,
        states_refused_stale: num(&b, &["states_refused_stale"]) as u64,
        command_to_setpoint_p50_us: num(&b, &["command_to_setpoint_latency", "p50_us"]),
        command_to_setpoint_p99_us: num(&b, &["command_to_setpoint_latency", "p99_us"]),
        mock,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The gaps as the bridge's report writes them (`setpoint_stream.longest_gaps`, px4_bridge's
    /// `report::Gap`), and a report without them (an older bridge): no gaps, the rest read.
    #[test]
    fn the_longest_gaps_are_read_from_the_bridge_report() {
        let dir = std::env::temp_dir().join(format!("sar-vehicle-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bridge.json");
        let gap = |ms: f64, end: f64| serde_json::json!({"gap_ms": ms, "ended_monotonic_s": 1000.0 + end, "ended_after_first_s": end});
        let report = serde_json::json!({
            "mavlink": "udpin:127.0.0.1:14540",
            "memory_locked": true,
            "setpoint_stream": {"rate_hz": 20.0, "largest_gap_ms": 84.3, "gaps_over_100ms": 0,
                                "longest_gaps": [gap(84.3, 118.2), gap(51.0, 3.5)]},
        });
        std::fs::write(&path, report.to_string()).unwrap();
        let v = vehicle_stats(&path, None);
        assert!(v.bridge_report && v.bridge_memory_locked);
        assert_eq!(
            v.setpoint_longest_gaps,
            [
                SetpointGap { gap_ms: 84.3, ended_after_first_s: 118.2, ended_monotonic_s: 1118.2 },
                SetpointGap { gap_ms: 51.0, ended_after_first_s: 3.5, ended_monotonic_s: 1003.5 },
            ]
        );
        let mut old = report;
        old["setpoint_stream"].as_object_mut().unwrap().remove("longest_gaps");
        std::fs::write(&path, old.to_string()).unwrap();
        let v = vehicle_stats(&path, None);
        assert!(v.setpoint_longest_gaps.is_empty());
        assert_eq!(v.setpoint_largest_gap_ms, 84.3);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
