//! The mock autopilot's report (`mock_px4 --report FILE`), written by the mock at exit and read
//! back by the launcher through this same struct.
//!
//! The flown path (true positions at 10 Hz) is not kept in memory: the mock streams it to the
//! JSON-lines flight log beside the report ([`super::flight_log_path`]) and [`read_flown_path`]
//! (or [`super::read_report`]) reads it back into [`MockPx4Report::path`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{read_report, ReportError, WithFlightLog};
use crate::Vec3;

/// Which autopilot the mock's HEARTBEAT says it is (`--autopilot`; the flag's value and the
/// report's are the same words).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum AutopilotKind {
    /// MAV_AUTOPILOT_PX4.
    #[default]
    Px4,
    /// MAV_AUTOPILOT_ARDUPILOTMEGA (with PX4's custom modes: a test of the bridge's check).
    Ardupilot,
}

/// The frame ODOMETRY's pose is sent in (`--odometry-frame local-ned|local-frd`, the report's words too).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum OdometryFrame {
    /// MAV_FRAME_LOCAL_NED: the estimator has a heading reference.
    #[default]
    LocalNed,
    /// MAV_FRAME_LOCAL_FRD: no heading reference; the local frame's x axis is the heading at the
    /// estimator's start, not north.
    LocalFrd,
}

/// MAVLink's MAV_LANDED_STATE, as the mock's land detector sets it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LandedState {
    #[default]
    OnGround,
    Takeoff,
    InAir,
    Landing,
}

/// What triggered a failsafe.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailsafeKind {
    /// In OFFBOARD, no setpoint for `COM_OF_LOSS_T`: the mode `COM_OBL_RC_ACT` says.
    OffboardLoss,
    /// No ground station HEARTBEAT for `COM_DL_LOSS_T` with `NAV_DLL_ACT` set.
    DatalinkLoss,
}

/// Why the vehicle was armed or disarmed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmingReason {
    /// MAV_CMD_COMPONENT_ARM_DISARM.
    Command,
    /// Armed on the ground and not taken off within `COM_DISARM_PRFLT`.
    PreflightTimeout,
    /// Landed (the land detector) for `COM_DISARM_LAND`.
    Landed,
    /// A failsafe action (`COM_OBL_RC_ACT` 6 terminate / 7 disarm).
    Failsafe,
}

/// MAV_RESULT of an answered command, by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandResult {
    Accepted,
    TemporarilyRejected,
    Denied,
    Unsupported,
    Failed,
}

/// One failsafe, during the mission or after it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Failsafe {
    /// Since the mock's start [s].
    pub t_s: f64,
    pub kind: FailsafeKind,
    /// What was seen and what was done (e.g. "no setpoint for 1003 ms (COM_OF_LOSS_T 1.0 s):
    /// COM_OBL_RC_ACT 5 -> AUTO.LOITER").
    pub detail: String,
}

/// One change of the flight mode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModeChange {
    /// Since the mock's start [s].
    pub t_s: f64,
    /// PX4's name of the new mode (e.g. "OFFBOARD", "AUTO.LOITER").
    pub mode: String,
    /// Who or what changed it (a DO_SET_MODE and its sender, the pilot hook, a failsafe, ...).
    pub reason: String,
}

/// One MAV_CMD_DO_SET_MODE received (for this system).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModeRequest {
    /// Since the mock's start [s].
    pub t_s: f64,
    /// The mode asked for, by PX4's name.
    pub mode: String,
    /// The sender, "system/component".
    pub from: String,
    pub result: CommandResult,
}

/// One arming or disarming.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmingChange {
    /// Since the mock's start [s].
    pub t_s: f64,
    pub armed: bool,
    pub reason: ArmingReason,
}

/// One PARAM_SET applied.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamSet {
    /// Since the mock's start [s].
    pub t_s: f64,
    pub name: String,
    /// The value now in force (an INT32 parameter's integer value, as a number).
    pub value: f64,
    /// The sender, "system/component".
    pub from: String,
}

/// The parameter protocol as the mock served it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ParamStats {
    /// PARAM_VALUE messages sent (answers to reads, lists and sets).
    pub values_sent: u64,
    /// PARAM_REQUEST_READ answered, and those naming no parameter the mock has (unanswered, as PX4).
    pub reads: u64,
    pub unknown_reads: u64,
    pub list_requests: u64,
    /// PARAM_SET applied (in order), and those refused (unknown name; unanswered).
    pub sets: Vec<ParamSet>,
    pub unknown_sets: u64,
    /// Requests left unanswered because of `--no-param-answers`.
    pub unanswered: u64,
}

/// Setpoints received (SET_POSITION_TARGET_LOCAL_NED).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SetpointStats {
    /// Valid setpoints (LOCAL_NED, for this system).
    pub received: u64,
    /// Setpoints in another frame (ignored, as PX4 does).
    pub ignored_frame: u64,
    /// Setpoints for another system.
    pub ignored_target: u64,
    /// Setpoints with a NaN in a field the type mask says is used.
    pub ignored_non_finite: u64,
    /// Valid setpoints received while in OFFBOARD.
    pub in_offboard: u64,
    /// Their rate over the span from the first to the last [Hz].
    pub offboard_rate_hz: f64,
    /// The largest gap between two of them [ms].
    pub offboard_largest_gap_ms: f64,
}

/// The worst distance between the vehicle and the position setpoint in OFFBOARD.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrackingError {
    /// max |estimated position - position setpoint| over OFFBOARD with a position setpoint [m]
    /// (the estimate, because that is what PX4 controls; the estimate's bias is on top).
    pub max_m: f64,
    /// When it was largest, since the mock's start [s] (`None`: never in OFFBOARD with a
    /// position setpoint).
    pub at_t_s: Option<f64>,
    /// The position setpoint then, local NED [m].
    pub setpoint_ned: Option<Vec3>,
}

/// The datagrams of the mock's link.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LinkCounters {
    pub datagrams_in: u64,
    pub datagrams_out: u64,
    /// Dropped by the injected loss (`--loss`), inbound and outbound.
    pub lost_in: u64,
    pub lost_out: u64,
    pub send_errors: u64,
}

/// The wind the vehicle flew in.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WindReport {
    /// The constant part, NED [m/s] (`--wind`).
    pub mean_ned: Vec3,
    /// The gusts' standard deviation per axis [m/s] (`--gusts`; 0: none).
    pub gust_sigma_m_s: f64,
    /// The largest wind speed met [m/s].
    pub max_speed_m_s: f64,
}

/// The estimate the mock sent (ODOMETRY, LOCAL_POSITION_NED).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EstimateReport {
    pub odometry_frame: OdometryFrame,
    /// ODOMETRY's `reset_counter` at the end.
    pub reset_counter: u8,
    /// Every EKF reset (`--ekf-reset-at-s`).
    pub resets: Vec<EkfReset>,
    /// The largest |estimate - truth| sent [m].
    pub max_error_m: f64,
    /// The position standard deviation sent in `pose_covariance`, horizontal and vertical [m].
    pub sigma_xy_m: f64,
    pub sigma_z_m: f64,
}

/// One EKF reset: the local frame moved, the vehicle did not.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EkfReset {
    /// Since the mock's start [s].
    pub t_s: f64,
    /// How far the estimate jumped, local frame [m].
    pub jump_m: Vec3,
}

/// One sample of the flown path (a line of the flight log, every 100 ms).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PathSample {
    /// Since the mock's start [s].
    pub t_s: f64,
    /// True position, local NED [m].
    pub position_ned: Vec3,
    /// True velocity, local NED [m/s].
    pub velocity_ned: Vec3,
    /// The estimate sent for it, local NED (or the FRD frame of `--odometry-frame local-frd`) [m].
    pub estimate_ned: Vec3,
    /// The flight mode, PX4's name.
    pub mode: String,
    pub armed: bool,
    pub landed_state: LandedState,
}

/// A line of the mock's flight log.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "record", rename_all = "snake_case")]
pub enum MockPx4Record {
    Path(PathSample),
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MockPx4Report {
    /// How long the mock ran [s].
    pub duration_s: f64,
    /// What the HEARTBEAT claimed.
    pub autopilot: AutopilotKind,
    /// Our MAVLink system id.
    pub sysid: u8,
    /// Every mode change, the start mode first.
    pub mode_timeline: Vec<ModeChange>,
    /// Every failsafe, also those after the mission ended (the mock runs until stopped).
    pub failsafes: Vec<Failsafe>,
    /// Every DO_SET_MODE for this system and its answer.
    pub mode_requests: Vec<ModeRequest>,
    /// COMPONENT_ARM_DISARM commands received (for this system).
    pub arm_requests: u64,
    /// Every arming and disarming.
    pub arming: Vec<ArmingChange>,
    /// The mode at the end, PX4's name.
    pub final_mode: String,
    /// Armed at the end.
    pub armed: bool,
    /// The land detector's state at the end.
    pub landed_state: LandedState,
    /// The largest true speed flown [m/s] (3D).
    pub max_speed: f64,
    /// The largest true horizontal speed, climb rate and sink rate flown [m/s].
    pub max_horizontal_speed_m_s: f64,
    pub max_climb_rate_m_s: f64,
    pub max_sink_rate_m_s: f64,
    /// True speed at the end [m/s].
    pub final_speed: f64,
    /// True position at the end, local NED [m].
    pub final_position_ned: Vec3,
    /// The setpoint stream.
    pub setpoints: SetpointStats,
    /// Tracking of the position setpoint in OFFBOARD.
    pub tracking: TrackingError,
    pub link: LinkCounters,
    /// SET_MESSAGE_INTERVAL commands received.
    pub message_interval_requests: u64,
    /// COMMAND_LONG and PARAM_* messages for another system (ignored, as PX4 does).
    pub commands_ignored_other_system: u64,
    /// Those for our system but another component (ignored, as PX4 does).
    pub commands_ignored_other_component: u64,
    /// COMMAND_ACKs addressed to another system sent by `--stray-ack-every-s`.
    pub stray_acks_sent: u64,
    pub params: ParamStats,
    /// Every parameter's value at the end (an INT32 parameter's integer value, as a number).
    pub params_in_force: BTreeMap<String, f64>,
    pub wind: WindReport,
    pub estimate: EstimateReport,
    /// The flown path's flight log ([`MockPx4Record`] lines); none without `--report`.
    #[serde(default)]
    pub flight_log: Option<PathBuf>,
    /// The flown path, read back from the flight log (not written in the report).
    #[serde(default, skip_serializing)]
    pub path: Vec<PathSample>,
}

impl WithFlightLog for MockPx4Report {
    type Record = MockPx4Record;
    fn flight_log(&self) -> Option<&Path> {
        self.flight_log.as_deref()
    }
    fn add(&mut self, record: MockPx4Record) {
        match record {
            MockPx4Record::Path(p) => self.path.push(p),
        }
    }
}

/// The mock's report at `report` with its flown path read back from the flight log.
pub fn read_mock_report(report: &Path) -> Result<MockPx4Report, ReportError> {
    read_report(report)
}

/// The flown path of the mock's report at `report`.
pub fn read_flown_path(report: &Path) -> Result<Vec<PathSample>, ReportError> {
    Ok(read_mock_report(report)?.path)
}

#[cfg(test)]
mod tests {
    use super::super::{flight_log_path, write_json, FlightLog};
    use super::*;

    #[test]
    fn the_flown_path_comes_back_with_the_report() {
        let dir = std::env::temp_dir().join(format!("sar-mock-report-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("mock_px4_report.json");
        let mut log = FlightLog::create(&flight_log_path(&path)).unwrap();
        for k in 0..3 {
            let s = PathSample { t_s: k as f64 * 0.1, position_ned: [k as f64, 0.0, -10.0], mode: "OFFBOARD".into(), ..Default::default() };
            log.record(&MockPx4Record::Path(s));
        }
        let report = MockPx4Report {
            failsafes: vec![Failsafe { t_s: 3.0, kind: FailsafeKind::OffboardLoss, detail: "x".into() }],
            flight_log: Some(log.path().to_path_buf()),
            ..Default::default()
        };
        assert!(log.finish());
        write_json(&path, &report).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("\"kind\":\"offboard_loss\"") && !text.contains("\"path\""), "{text}");
        let back = read_flown_path(&path).unwrap();
        assert_eq!(back.len(), 3);
        assert_eq!(back[2].position_ned, [2.0, 0.0, -10.0]);
        let full = read_mock_report(&path).unwrap();
        assert_eq!(full.failsafes, report.failsafes);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
