//! What a PX4 vehicle's run adds to the summary: the setpoint stream, the takeover (or why there
//! was none), the limits flown, the hand-back and the vehicle's final mode, the mode changes and the
//! failsafes, from the bridge's report (and the mock autopilot's own view, with the camera coverage
//! of the path the mock really flew). Both reports are read through the structs their writers use
//! (`runtime::run_report::{bridge, mock_px4}`): the planner does not link the bridge.

use std::path::Path;

use runtime::run_report::bridge::{self, BridgeReport, FinalPhase, Handback, LimitsReport, TakeoverRefusal};
use runtime::run_report::mock_px4::{read_mock_report, FailsafeKind, MockPx4Report};
use serde::Serialize;

pub use runtime::run_report::bridge::Gap as SetpointGap;

use planner::mission::summary::{clearance_and_contact, flown_camera_coverage, labelled_boxes, Contact, FlownPath};
use world::scenario::Scenario;

/// What a [`VehicleEvent`] is: the kind its writer gave it, written as that kind's own name.
#[derive(Clone, Copy, Debug, Serialize, PartialEq, Eq)]
#[serde(untagged)]
pub enum VehicleEventKind {
    Bridge(bridge::EventKind),
    BridgeFailsafe(bridge::FailsafeKind),
    MockFailsafe(FailsafeKind),
}

/// One mode change or failsafe, as the bridge or the mock logged it.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct VehicleEvent {
    pub t_s: f64,
    pub kind: VehicleEventKind,
    pub detail: String,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct VehicleStats {
    /// The bridge's report was there and read (a killed bridge writes none).
    pub bridge_report: bool,
    /// Why it could not be read, if it could not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bridge_report_error: Option<String>,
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
    /// The bridge's phase at the end (handed_back, released, refused, ...).
    pub final_phase: FinalPhase,
    /// The vehicle's mode in the bridge's last HEARTBEAT (PX4's name), and whether it was armed.
    pub final_mode: Option<String>,
    pub final_armed: bool,
    /// The limits the bridge read from the vehicle (or assumed), as it published them.
    pub limits_read: Option<LimitsReport>,
    /// Why the bridge did not take the vehicle over, if it did not.
    pub takeover_refusal: Option<TakeoverRefusal>,
    /// Why the vehicle was released for good (the pilot's switch, an autopilot failsafe, a disarm).
    pub release_reason: Option<String>,
    /// The hand-back at the end: cause, outcome, the vehicle's mode after it.
    pub handback: Option<Handback>,
    /// The largest distance between the vehicle and the bridge's setpoint while the plan was flown [m].
    pub largest_tracking_error_m: f64,
    pub tracking_error_holds: u64,
    pub ekf_resets: u64,
    pub mode_changes: Vec<VehicleEvent>,
    /// The bridge's own failsafes (planner loss, autopilot lost, tracking error, EKF reset).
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

/// What the mock autopilot saw and flew.
#[derive(Clone, Debug, Default, Serialize)]
pub struct MockView {
    pub offboard_setpoint_rate_hz: f64,
    pub offboard_largest_gap_ms: f64,
    /// PX4's failsafes as the mock ran them, during the run and after it (the mock is watched
    /// for two offboard-loss times after the bridge has exited).
    pub failsafes: Vec<VehicleEvent>,
    /// Of those, the ones after the bridge had stopped streaming.
    pub failsafes_after_the_end: usize,
    pub final_mode: String,
    pub final_armed: bool,
    pub max_speed: f64,
    pub max_horizontal_speed_m_s: f64,
    pub max_climb_rate_m_s: f64,
    pub max_sink_rate_m_s: f64,
    pub final_speed: f64,
    /// The largest |position - position setpoint| in OFFBOARD [m] (the mock's estimate).
    pub largest_tracking_error_m: f64,
    /// The PX4 parameters the mock flew with that the run set (`--mock-param`), and its wind [m/s NED].
    pub params_in_force: std::collections::BTreeMap<String, f64>,
    pub wind_ned: [f64; 3],
    /// Camera coverage of the path the mock really flew (its truth, 10 Hz), every phase.
    pub flown_coverage: f64,
    pub flown_imageable_coverage: f64,
    /// Samples of that path.
    pub flown_samples: usize,
    /// Smallest signed distance of that path to the scenario's boxes [m] (negative: inside one).
    /// The recorded states are the vehicle's estimate once per tick; this is where it really flew,
    /// ten times a second, so a corner cut between two ticks shows here.
    pub flown_min_clearance_m: f64,
    /// Its first contact with a box, if any (the summary's status is then `collision`).
    pub flown_first_contact: Option<Contact>,
}

fn bridge_events(v: &[bridge::Event]) -> Vec<VehicleEvent> {
    v.iter().map(|e| VehicleEvent { t_s: e.t_s, kind: VehicleEventKind::Bridge(e.kind), detail: e.detail.clone() }).collect()
}

/// ENU scenario coordinates of a local NED position (the bridge's conversion).
fn ned_to_enu(p: [f64; 3], origin: [f64; 3]) -> [f64; 3] {
    [p[1] + origin[0], p[0] + origin[1], -p[2] + origin[2]]
}

fn mock_view(m: &MockPx4Report, scn: &Scenario, origin: [f64; 3]) -> MockView {
    let positions: Vec<[f64; 3]> = m.path.iter().map(|s| ned_to_enu(s.position_ned, origin)).collect();
    let dt = match m.path.as_slice() {
        [a, b, ..] => (b.t_s - a.t_s).max(1e-3),
        _ => 0.1,
    };
    let (coverage, imageable, clearance, contact) = match positions.split_first() {
        Some((start, rest)) => {
            let path = FlownPath { dt, start: *start, positions: rest.to_vec(), search: vec![true; rest.len()] };
            let c = flown_camera_coverage(scn, &path);
            let (clearance, contact) = clearance_and_contact(&path, &labelled_boxes(scn));
            (c.fraction, c.imageable_fraction, clearance, contact)
        }
        None => (0.0, 0.0, f64::INFINITY, None),
    };
    // The mock's clock starts before the bridge's; the last setpoint the mock received is where
    // the stream ended in its own time.
    let ended = m.path.iter().rev().find(|s| s.mode == "OFFBOARD").map(|s| s.t_s);
    MockView {
        offboard_setpoint_rate_hz: m.setpoints.offboard_rate_hz,
        offboard_largest_gap_ms: m.setpoints.offboard_largest_gap_ms,
        failsafes: m
            .failsafes
            .iter()
            .map(|f| VehicleEvent { t_s: f.t_s, kind: VehicleEventKind::MockFailsafe(f.kind), detail: f.detail.clone() })
            .collect(),
        failsafes_after_the_end: m
            .failsafes
            .iter()
            .filter(|f| f.kind == FailsafeKind::OffboardLoss && ended.is_some_and(|e| f.t_s >= e))
            .count(),
        final_mode: m.final_mode.clone(),
        final_armed: m.armed,
        max_speed: m.max_speed,
        max_horizontal_speed_m_s: m.max_horizontal_speed_m_s,
        max_climb_rate_m_s: m.max_climb_rate_m_s,
        max_sink_rate_m_s: m.max_sink_rate_m_s,
        final_speed: m.final_speed,
        largest_tracking_error_m: m.tracking.max_m,
        params_in_force: m.params_in_force.clone(),
        wind_ned: m.wind.mean_ned,
        flown_coverage: coverage,
        flown_imageable_coverage: imageable,
        flown_samples: m.path.len(),
        flown_min_clearance_m: clearance,
        flown_first_contact: contact,
    }
}

/// The vehicle's statistics from the bridge's report and, if given, the mock's; `origin` is PX4's
/// local origin in scenario coordinates (to put the mock's flown path on the scenario).
pub(crate) fn vehicle_stats(bridge_path: &Path, mock: Option<&Path>, scn: &Scenario, origin: [f64; 3]) -> VehicleStats {
    let mock = mock.and_then(|p| read_mock_report(p).map_err(|e| eprintln!("[launch] mock report: {e}")).ok());
    let b: BridgeReport = match bridge::read(bridge_path) {
        Ok(b) => b,
        Err(e) => {
            return VehicleStats {
                bridge_report_error: Some(e.to_string()),
                mock: mock.as_ref().map(|m| mock_view(m, scn, origin)),
                ..Default::default()
            }
        }
    };
    VehicleStats {
        bridge_report: true,
        bridge_report_error: None,
        mavlink: b.mavlink.clone(),
        bridge_memory_locked: b.memory_locked,
        setpoint_rate_hz: b.setpoint_stream.rate_hz,
        setpoint_largest_gap_ms: b.setpoint_stream.largest_gap_ms,
        setpoint_gaps_over_100ms: b.setpoint_stream.gaps_over_100ms,
        setpoint_longest_gaps: b.setpoint_stream.longest_gaps.clone(),
        time_to_offboard_s: b.first_heartbeat_to_offboard_ack_s,
        time_to_offboard_heartbeat_s: b.first_heartbeat_to_offboard_heartbeat_s,
        offboard_requests: b.offboard_requests as u64,
        final_phase: b.final_phase,
        final_mode: b.handback.as_ref().and_then(|h| h.final_vehicle_mode.clone()).or(b.final_vehicle_mode.clone()),
        final_armed: b.final_armed,
        limits_read: b.limits.clone(),
        takeover_refusal: b.takeover_refusal.clone(),
        release_reason: b.release_reason.clone(),
        handback: b.handback.clone(),
        largest_tracking_error_m: b.largest_tracking_error_m,
        tracking_error_holds: b.tracking_error_holds,
        ekf_resets: b.ekf_resets,
        mode_changes: bridge_events(&b.mode_changes),
        failsafes: b
            .failsafes
            .iter()
            .map(|f| VehicleEvent { t_s: f.t_s, kind: VehicleEventKind::BridgeFailsafe(f.kind), detail: f.detail.clone() })
            .collect(),
        deadline_holds: b.deadline_holds,
        commands_flown: b.commands_flown,
        states_refused_stale: b.states_refused_stale,
        command_to_setpoint_p50_us: b.command_to_setpoint_latency.p50,
        command_to_setpoint_p99_us: b.command_to_setpoint_latency.p99,
        mock: mock.as_ref().map(|m| mock_view(m, scn, origin)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An event's kind is written as its writer's enum names it.
    #[test]
    fn event_kinds_keep_their_names() {
        let name = |k: VehicleEventKind| serde_json::to_value(k).unwrap();
        assert_eq!(name(VehicleEventKind::Bridge(bridge::EventKind::LandedState)), "landed_state");
        assert_eq!(name(VehicleEventKind::BridgeFailsafe(bridge::FailsafeKind::PlannerLoss)), "planner_loss");
        assert_eq!(name(VehicleEventKind::MockFailsafe(FailsafeKind::OffboardLoss)), "offboard_loss");
    }

    /// The report the bridge writes is the one the launcher reads: a field renamed on one side
    /// fails here, not as a silent 0 in the summary.
    #[test]
    fn the_bridge_report_is_read_through_its_own_struct() {
        let dir = std::env::temp_dir().join(format!("sar-vehicle-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bridge.json");
        let mut report = BridgeReport { mavlink: "udpin:127.0.0.1:14540".into(), memory_locked: true, ..Default::default() };
        report.setpoint_stream.rate_hz = 20.0;
        report.setpoint_stream.largest_gap_ms = 84.3;
        report.final_phase = FinalPhase::HandedBack;
        report.final_vehicle_mode = Some("AUTO.LOITER".into());
        runtime::run_report::write_json(&path, &report).unwrap();
        let scn = Scenario::load(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/paper-fig5.toml"))).unwrap();
        let v = vehicle_stats(&path, None, &scn, [0.0; 3]);
        assert!(v.bridge_report && v.bridge_memory_locked);
        assert_eq!((v.setpoint_rate_hz, v.setpoint_largest_gap_ms), (20.0, 84.3));
        assert_eq!(v.final_phase, FinalPhase::HandedBack);
        assert_eq!(v.final_mode.as_deref(), Some("AUTO.LOITER"));
        std::fs::write(&path, "{\"mavlink\": 3}").unwrap();
        let v = vehicle_stats(&path, None, &scn, [0.0; 3]);
        assert!(!v.bridge_report && v.bridge_report_error.is_some(), "a malformed report is said, not read as zeros");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// The mock's own path is checked against the boxes: a path whose 1 Hz states stay clear but
    /// whose 10 Hz truth crosses the cube's corner is a contact here.
    #[test]
    fn a_corner_cut_on_the_flown_path_is_a_contact() {
        use runtime::run_report::mock_px4::PathSample;
        let scn = Scenario::load(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/paper-fig5.toml"))).unwrap();
        // Origin at the scenario's start on the ground; the cube is [225, 285] x [180, 240] x [0, 60].
        let origin = [60.0, 230.0, 0.0];
        let at = |x: f64, y: f64, z: f64| [y - origin[1], x - origin[0], -(z - origin[2])];
        let line = |a: [f64; 3], b: [f64; 3], n: usize| -> Vec<[f64; 3]> {
            (0..n).map(|i| std::array::from_fn(|k| a[k] + (b[k] - a[k]) * i as f64 / n as f64)).collect()
        };
        let mut flown = line([215.0, 170.0, 20.0], [230.0, 185.0, 20.0], 20);
        flown.extend(line([230.0, 185.0, 20.0], [215.0, 200.0, 20.0], 20));
        let path = |pts: &[[f64; 3]]| -> Vec<PathSample> {
            pts.iter()
                .enumerate()
                .map(|(i, p)| PathSample {
                    t_s: 0.1 * i as f64,
                    position_ned: at(p[0], p[1], p[2]),
                    mode: "OFFBOARD".into(),
                    ..Default::default()
                })
                .collect()
        };
        let m = MockPx4Report { path: path(&flown), ..Default::default() };
        let v = mock_view(&m, &scn, origin);
        let c = v.flown_first_contact.expect("the path enters the cube");
        assert!(c.keep_out.starts_with("object[0]") && v.flown_min_clearance_m < -4.0, "{c:?} {}", v.flown_min_clearance_m);
        let clear = line([200.0, 170.0, 20.0], [200.0, 250.0, 20.0], 40);
        let v = mock_view(&MockPx4Report { path: path(&clear), ..Default::default() }, &scn, origin);
        assert!(v.flown_first_contact.is_none() && (v.flown_min_clearance_m - 25.0).abs() < 1e-6, "{}", v.flown_min_clearance_m);
    }

    #[test]
    fn ned_to_enu_is_the_bridges_conversion() {
        assert_eq!(ned_to_enu([-30.0, 10.0, -30.0], [60.0, 230.0, 0.0]), [70.0, 200.0, 30.0]);
    }
}
