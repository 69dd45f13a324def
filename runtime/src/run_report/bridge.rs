//! The PX4 bridge's report (`px4_bridge --report FILE`): written by the bridge at exit, read back
//! by the launcher through this same struct ([`read`]). Times are seconds since the bridge
//! started unless a field says otherwise; fixed sets of values are enums (serde snake_case).

use std::path::Path;

use interfaces::LimitsSource;
use serde::{Deserialize, Serialize};

use super::{read_json, LatencySummary, ReportError};

/// What the bridge's own MAVLink parser dropped.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ParseCounters {
    /// Frames whose CRC did not match.
    pub crc_failures: u64,
    /// Frames of a message id the common dialect does not know.
    pub unknown_messages: u64,
    /// Frames with a good CRC whose payload did not decode (e.g. an out-of-range enum).
    pub decode_errors: u64,
    /// Bytes before a start marker (line noise, partial frames).
    pub garbage_bytes: u64,
    /// Frames cut off at the end of a datagram.
    pub truncated_frames: u64,
    /// Frames with incompatibility flags the parser does not support.
    pub unsupported_flags: u64,
}

/// Inputs dropped by the bridge (counts).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DropCounters {
    #[serde(flatten)]
    pub parse: ParseCounters,
    /// Frames from a system or component other than the autopilot.
    pub other_systems: u64,
    /// Frames before the autopilot's first HEARTBEAT (its identity unknown yet).
    pub before_autopilot: u64,
    /// Frames from another UDP address than the one the autopilot's first HEARTBEAT came from.
    #[serde(default)]
    pub other_addresses: u64,
    /// ODOMETRY / LOCAL_POSITION_NED with a NaN (or infinite) position, velocity or needed attitude.
    pub non_finite_states: u64,
    /// ODOMETRY in a frame the bridge does not convert.
    pub unsupported_frames: u64,
    /// States older than the latest one received (by the autopilot's timestamp).
    pub out_of_order_states: u64,
    /// Known messages the bridge has no use for (not an error; counted for the record).
    pub unused_messages: u64,
}

/// One gap of the setpoint stream and when it ended.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Gap {
    /// [ms]
    pub gap_ms: f64,
    /// `CLOCK_MONOTONIC` at the send that ended it [s].
    pub ended_monotonic_s: f64,
    /// Since the first setpoint [s].
    pub ended_after_first_s: f64,
}

/// The SET_POSITION_TARGET_LOCAL_NED stream as the bridge sent it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StreamSummary {
    /// Setpoints sent.
    pub sent: u64,
    /// From the first setpoint to the last [s].
    pub duration_s: f64,
    /// [Hz]
    pub rate_hz: f64,
    /// [ms]
    pub largest_gap_ms: f64,
    pub gaps_over_100ms: u64,
    /// Sends outside the schedule, right after a new command arrived.
    pub immediate_sends: u64,
    pub send_errors: u64,
    /// The longest gaps (at most 8), longest first.
    pub longest_gaps: Vec<Gap>,
}

/// What a timeline entry is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// The autopilot was learnt, lost or heard again, or refused (not PX4).
    Autopilot,
    /// The vehicle's mode changed (in the HEARTBEAT).
    Mode,
    /// Armed, disarmed, arm requests.
    Arming,
    /// The landed state changed (EXTENDED_SYS_STATE).
    LandedState,
    /// Parameter reads and the limits they gave.
    Limits,
    /// MIS_TAKEOFF_ALT and MAV_CMD_NAV_TAKEOFF.
    Takeoff,
    /// Hold setpoints streamed before the OFFBOARD request.
    Priming,
    /// DO_SET_MODE OFFBOARD requests and their outcome.
    Offboard,
    /// The takeover was refused (the reason in the detail).
    TakeoverRefused,
    /// The vehicle was released for good (pilot, autopilot, disarm).
    Released,
    /// The bridge stopped following the plan and brakes to a hold.
    Hold,
    /// DO_SET_MODE AUTO.LOITER requests (holds and the hand-back).
    Loiter,
    /// The hand-back at the end.
    Handback,
    /// ODOMETRY's reset_counter changed.
    EkfReset,
    /// ODOMETRY in MAV_FRAME_LOCAL_FRD refused.
    Frame,
    /// A failsafe (also in `failsafes`).
    Failsafe,
}

impl EventKind {
    /// The name in the log lines (as in the report).
    pub fn as_str(self) -> &'static str {
        use EventKind::*;
        match self {
            Autopilot => "autopilot",
            Mode => "mode",
            Arming => "arming",
            LandedState => "landed_state",
            Limits => "limits",
            Takeoff => "takeoff",
            Priming => "priming",
            Offboard => "offboard",
            TakeoverRefused => "takeover_refused",
            Released => "released",
            Hold => "hold",
            Loiter => "loiter",
            Handback => "handback",
            EkfReset => "ekf_reset",
            Frame => "frame",
            Failsafe => "failsafe",
        }
    }
}

/// A line of the report's timeline.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Since the bridge started [s].
    pub t_s: f64,
    pub kind: EventKind,
    pub detail: String,
}

/// The failsafes the bridge itself raised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailsafeKind {
    /// No planner command for `--planner-loss-s` in OFFBOARD: hold, AUTO.LOITER.
    PlannerLoss,
    /// Nothing from the autopilot for `--heartbeat-loss-s`.
    AutopilotHeartbeatLost,
    /// The vehicle was farther from the plan than `--max-tracking-error-m` for too long.
    TrackingError,
    /// An EKF reset (ODOMETRY's reset_counter changed) while following the plan.
    EkfReset,
    /// Requests refused or unanswered `--max-attempts` times.
    GaveUp,
}

impl FailsafeKind {
    pub fn as_str(self) -> &'static str {
        match self {
            FailsafeKind::PlannerLoss => "planner_loss",
            FailsafeKind::AutopilotHeartbeatLost => "autopilot_heartbeat_lost",
            FailsafeKind::TrackingError => "tracking_error",
            FailsafeKind::EkfReset => "ekf_reset",
            FailsafeKind::GaveUp => "gave_up",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Failsafe {
    /// Since the bridge started [s].
    pub t_s: f64,
    pub kind: FailsafeKind,
    pub detail: String,
}

/// The bridge's phase at exit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FinalPhase {
    /// No autopilot HEARTBEAT came.
    #[default]
    WaitAutopilot,
    /// Reading the limits, waiting for a position and the landed state.
    Preparing,
    SettingTakeoffAltitude,
    Arming,
    TakingOff,
    Priming,
    /// Asking for OFFBOARD.
    Requesting,
    Offboard,
    /// Braking to a hold and asking for AUTO.LOITER (planner loss, tracking error, EKF reset).
    Holding,
    HandingBack,
    /// The hand-back ended (see `handback`).
    HandedBack,
    /// The vehicle was released for good (see `release_reason`).
    Released,
    /// The takeover was refused (see `takeover_refusal`).
    Refused,
    GaveUp,
}

/// Why the takeover was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RefusalKind {
    /// The autopilot is not PX4 (its custom modes mean other things).
    NotPx4,
    /// The limits could not be read and `--assume-limits` was not given.
    LimitsUnreadable,
    /// No EXTENDED_SYS_STATE: the landed state is unknown.
    LandedStateUnknown,
    /// On the ground (or disarmed) without `--arm`.
    OnTheGround,
    /// The vehicle's mode is not an allowed start mode.
    StartMode,
    /// Outside `--bounds`.
    OutOfBounds,
    /// Inside a keep-out box of the map (grown by `--safety-margin`).
    InKeepOut,
    /// Below `--z-floor`.
    BelowFloor,
    /// Farther than `--start-tolerance-m` from `--start`.
    OffStart,
    /// A mode change the bridge did not ask for, or a disarm, before OFFBOARD.
    Unrequested,
    /// The planner was done before the takeover.
    PlannerDone,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TakeoverRefusal {
    /// Since the bridge started [s].
    pub t_s: f64,
    pub kind: RefusalKind,
    /// The sentence the bridge logged.
    pub reason: String,
}

/// What set the hand-back off.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HandbackCause {
    /// The planner's command with `Phase::Done`.
    PlannerDone,
    /// SIGINT / SIGTERM (the launcher's Ctrl-C, `--timeout-s`, an abort).
    Stop,
}

/// How the hand-back ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HandbackOutcome {
    /// A HEARTBEAT showed the vehicle out of OFFBOARD (normally AUTO.LOITER).
    OutOfOffboard,
    /// `--handback-timeout-s` passed with the vehicle possibly still in OFFBOARD: PX4's own
    /// offboard-loss failsafe (COM_OBL_RC_ACT) takes it from there.
    Timeout,
    /// The vehicle was not (and could not be) in OFFBOARD: nothing to hand back.
    NotInOffboard,
    /// The vehicle disarmed during the hand-back.
    Disarmed,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Handback {
    pub cause: HandbackCause,
    /// Since the bridge started [s].
    pub requested_at_s: f64,
    /// Since the bridge started [s].
    pub ended_at_s: f64,
    pub outcome: HandbackOutcome,
    /// DO_SET_MODE AUTO.LOITER requests sent.
    pub loiter_requests: u32,
    /// The vehicle's mode in the last HEARTBEAT at the end (PX4 name).
    pub final_vehicle_mode: Option<String>,
}

/// The limits the bridge flew with (published on `sar/vehicle_limits`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LimitsReport {
    pub source: LimitsSource,
    /// `MPC_XY_VEL_MAX` [m/s].
    pub horizontal_speed_max_mps: f64,
    /// `MPC_Z_VEL_MAX_UP` [m/s].
    pub climb_speed_max_mps: f64,
    /// `MPC_Z_VEL_MAX_DN` [m/s].
    pub sink_speed_max_mps: f64,
    /// `MPC_TILTMAX_AIR` [deg].
    pub tilt_max_deg: f64,
    /// `MPC_ACC_HOR_MAX` [m/s^2], when known (not with `--assume-limits`).
    pub horizontal_accel_max_mps2: Option<f64>,
    /// The braking deceleration of the bridge's holds [m/s^2].
    pub braking_decel_mps2: f64,
    /// The sample was published on `sar/vehicle_limits`.
    pub published: bool,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct BridgeReport {
    /// The `--mavlink` address.
    pub mavlink: String,
    /// `mlockall` held (see `--no-lock-memory`).
    pub memory_locked: bool,
    pub autopilot_sysid: Option<u32>,
    pub autopilot_compid: Option<u8>,
    /// The autopilot's `MAV_AUTOPILOT` (from its HEARTBEAT).
    pub autopilot_kind: Option<String>,
    /// The UDP address latched at the autopilot's first HEARTBEAT.
    pub autopilot_address: Option<String>,
    pub setpoint_stream: StreamSummary,
    /// First HEARTBEAT -> the accepted DO_SET_MODE OFFBOARD / the first HEARTBEAT in OFFBOARD [s].
    pub first_heartbeat_to_offboard_ack_s: Option<f64>,
    pub first_heartbeat_to_offboard_heartbeat_s: Option<f64>,
    pub offboard_requests: u32,
    pub final_phase: FinalPhase,
    /// The vehicle's mode in the last HEARTBEAT (PX4 name), and whether it was armed.
    pub final_vehicle_mode: Option<String>,
    pub final_armed: bool,
    /// The limits read from the vehicle (or assumed); `None`: none (see `takeover_refusal`).
    pub limits: Option<LimitsReport>,
    /// Why the bridge did not take the vehicle over, if it did not.
    pub takeover_refusal: Option<TakeoverRefusal>,
    /// Why the vehicle was released for good, if it was (pilot, autopilot failsafe, disarm).
    pub release_reason: Option<String>,
    /// The hand-back at the end, if one began.
    pub handback: Option<Handback>,
    /// ODOMETRY reset_counter changes (EKF resets) seen.
    pub ekf_resets: u64,
    /// ODOMETRY in MAV_FRAME_LOCAL_FRD refused (not read as NED).
    pub odometry_local_frd_refused: u64,
    /// COMMAND_ACKs addressed to another system or component (ignored).
    pub acks_for_others: u64,
    /// HEARTBEATs of the autopilot's ids from another UDP address than the latched one (ignored).
    pub heartbeats_other_address: u64,
    /// Holds because the vehicle was too far from the plan for too long.
    pub tracking_error_holds: u64,
    /// The largest distance between the vehicle and the setpoint while following the plan [m].
    pub largest_tracking_error_m: f64,
    /// Setpoints whose position was moved into the bounds or above the floor.
    pub setpoints_clamped: u64,
    /// Setpoints whose velocity or acceleration feed-forward was cut to the limits.
    pub feed_forward_clamped: u64,
    /// Commands whose plan started farther than the bridge allows from the state they answer,
    /// flown from that state instead.
    #[serde(default)]
    pub plan_starts_replaced: u64,
    pub mode_changes: Vec<Event>,
    pub failsafes: Vec<Failsafe>,
    pub events: Vec<Event>,
    pub drops: DropCounters,
    pub states_received: u64,
    pub states_published: u64,
    /// Ticks whose latest vehicle state was older than a tick (refused, not published).
    pub states_refused_stale: u64,
    /// Ticks without a current autopilot HEARTBEAT (nothing published).
    pub states_suppressed_heartbeat_lost: u64,
    pub commands_received: u64,
    /// Commands that failed validation, per reason.
    pub commands_rejected: Vec<(String, u64)>,
    /// Commands that answer no state this run published (or an older one than the latest).
    pub commands_stale: u64,
    /// Commands flown (their first setpoint sent).
    pub commands_flown: u64,
    /// States without a command by their deadline (a hold was streamed).
    pub deadline_holds: u64,
    pub maps_received: u64,
    /// Command publication (`CommandSample::monotonic_ns`) to the first setpoint that carries it [us].
    pub command_to_setpoint_latency: LatencySummary,
    /// Command publication to its receipt by the bridge's IPC thread (part of the above) [us].
    pub command_receive_latency: LatencySummary,
    pub message_interval_acks: u64,
}

/// Reads a bridge report.
pub fn read(path: &Path) -> Result<BridgeReport, ReportError> {
    read_json(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_report_survives_json_with_its_enums_spelled_in_snake_case() {
        let r = BridgeReport {
            final_phase: FinalPhase::HandedBack,
            handback: Some(Handback {
                cause: HandbackCause::Stop,
                requested_at_s: 10.0,
                ended_at_s: 11.2,
                outcome: HandbackOutcome::OutOfOffboard,
                loiter_requests: 1,
                final_vehicle_mode: Some("AUTO.LOITER".into()),
            }),
            failsafes: vec![Failsafe { t_s: 3.0, kind: FailsafeKind::PlannerLoss, detail: "x".into() }],
            limits: Some(LimitsReport {
                source: LimitsSource::Vehicle,
                horizontal_speed_max_mps: 12.0,
                climb_speed_max_mps: 3.0,
                sink_speed_max_mps: 1.5,
                tilt_max_deg: 45.0,
                horizontal_accel_max_mps2: Some(5.0),
                braking_decel_mps2: 5.0,
                published: true,
            }),
            ..Default::default()
        };
        let text = serde_json::to_string(&r).unwrap();
        assert!(text.contains("\"final_phase\":\"handed_back\"") && text.contains("\"kind\":\"planner_loss\""), "{text}");
        assert!(text.contains("\"outcome\":\"out_of_offboard\"") && text.contains("\"source\":\"vehicle\""), "{text}");
        let back: BridgeReport = serde_json::from_str(&text).unwrap();
        assert_eq!(serde_json::to_string(&back).unwrap(), text);
        assert_eq!(back.handback, r.handback);
    }
}
