//! The MAVLink messages the mock sends, and the encoding of a frame.

use mavlink::dialects::common::{self as mav, MavMessage};
use mavlink::MavHeader;
use runtime::run_report::mock_px4::{AutopilotKind, CommandResult, LandedState, OdometryFrame};

use crate::control::V3;
use crate::params::{self, Param};
use crate::px4::Mode;

pub fn encode(header: MavHeader, message: &MavMessage) -> Vec<u8> {
    let mut raw = mavlink::MAVLinkV2MessageRaw::new();
    raw.serialize_message(header, message);
    raw.raw_bytes().to_vec()
}

pub fn heartbeat(mode: Mode, armed: bool, autopilot: AutopilotKind, in_air: bool) -> MavMessage {
    let mut base = mav::MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
    if armed {
        base |= mav::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    MavMessage::HEARTBEAT(mav::HEARTBEAT_DATA {
        custom_mode: mode.custom_mode(),
        mavtype: mav::MavType::MAV_TYPE_QUADROTOR,
        autopilot: match autopilot {
            AutopilotKind::Px4 => mav::MavAutopilot::MAV_AUTOPILOT_PX4,
            AutopilotKind::Ardupilot => mav::MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        },
        base_mode: base,
        system_status: match (armed, in_air) {
            (true, _) => mav::MavState::MAV_STATE_ACTIVE,
            (false, true) => mav::MavState::MAV_STATE_CRITICAL,
            (false, false) => mav::MavState::MAV_STATE_STANDBY,
        },
        mavlink_version: 3,
    })
}

/// The estimate as PX4 sends it: pose in the local frame, velocity in body FRD, the EKF's
/// variances on the diagonals of the row-major upper triangles (x-x 0, y-y 6, z-z 11; roll, pitch,
/// yaw 15, 18, 20).
#[allow(clippy::too_many_arguments)]
pub fn odometry(
    time_usec: u64,
    p: V3,
    v_local: V3,
    yaw: f64,
    frame: OdometryFrame,
    reset_counter: u8,
    var_p: V3,
    var_v: f64,
) -> MavMessage {
    let (s, c) = yaw.sin_cos();
    // Level attitude: body FRD = local frame rotated by yaw about down.
    let v_body = [c * v_local[0] + s * v_local[1], -s * v_local[0] + c * v_local[1], v_local[2]];
    let mut pose_covariance = [0.0f32; 21];
    let mut velocity_covariance = [0.0f32; 21];
    for (i, idx) in [0usize, 6, 11].into_iter().enumerate() {
        pose_covariance[idx] = var_p[i] as f32;
        velocity_covariance[idx] = var_v as f32;
    }
    // Roll, pitch, yaw variances (rad^2): a good attitude estimate.
    for idx in [15usize, 18, 20] {
        pose_covariance[idx] = 1e-4;
        velocity_covariance[idx] = 1e-4;
    }
    MavMessage::ODOMETRY(mav::ODOMETRY_DATA {
        time_usec,
        x: p[0] as f32,
        y: p[1] as f32,
        z: p[2] as f32,
        q: [(yaw / 2.0).cos() as f32, 0.0, 0.0, (yaw / 2.0).sin() as f32],
        vx: v_body[0] as f32,
        vy: v_body[1] as f32,
        vz: v_body[2] as f32,
        rollspeed: 0.0,
        pitchspeed: 0.0,
        yawspeed: 0.0,
        pose_covariance,
        velocity_covariance,
        frame_id: match frame {
            OdometryFrame::LocalNed => mav::MavFrame::MAV_FRAME_LOCAL_NED,
            OdometryFrame::LocalFrd => mav::MavFrame::MAV_FRAME_LOCAL_FRD,
        },
        child_frame_id: mav::MavFrame::MAV_FRAME_BODY_FRD,
        reset_counter,
        estimator_type: mav::MavEstimatorType::MAV_ESTIMATOR_TYPE_GPS_INS,
        quality: 100,
    })
}

pub fn local_position(time_boot_ms: u32, p: V3, v: V3) -> MavMessage {
    MavMessage::LOCAL_POSITION_NED(mav::LOCAL_POSITION_NED_DATA {
        time_boot_ms,
        x: p[0] as f32,
        y: p[1] as f32,
        z: p[2] as f32,
        vx: v[0] as f32,
        vy: v[1] as f32,
        vz: v[2] as f32,
    })
}

pub fn extended_sys_state(landed: LandedState) -> MavMessage {
    MavMessage::EXTENDED_SYS_STATE(mav::EXTENDED_SYS_STATE_DATA {
        vtol_state: mav::MavVtolState::MAV_VTOL_STATE_MC,
        landed_state: match landed {
            LandedState::OnGround => mav::MavLandedState::MAV_LANDED_STATE_ON_GROUND,
            LandedState::Takeoff => mav::MavLandedState::MAV_LANDED_STATE_TAKEOFF,
            LandedState::InAir => mav::MavLandedState::MAV_LANDED_STATE_IN_AIR,
            LandedState::Landing => mav::MavLandedState::MAV_LANDED_STATE_LANDING,
        },
    })
}

pub fn command_ack(command: mav::MavCmd, result: CommandResult, target_system: u8, target_component: u8) -> MavMessage {
    MavMessage::COMMAND_ACK(mav::COMMAND_ACK_DATA {
        command,
        result: match result {
            CommandResult::Accepted => mav::MavResult::MAV_RESULT_ACCEPTED,
            CommandResult::TemporarilyRejected => mav::MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
            CommandResult::Denied => mav::MavResult::MAV_RESULT_DENIED,
            CommandResult::Unsupported => mav::MavResult::MAV_RESULT_UNSUPPORTED,
            CommandResult::Failed => mav::MavResult::MAV_RESULT_FAILED,
        },
        progress: 0,
        result_param2: 0,
        target_system,
        target_component,
    })
}

pub fn param_value(p: &Param, index: usize, count: usize) -> MavMessage {
    MavMessage::PARAM_VALUE(mav::PARAM_VALUE_DATA {
        param_value: params::encode(p),
        param_count: count as u16,
        param_index: index as u16,
        param_id: p.name.into(),
        param_type: match p.kind {
            params::Kind::Real32 => mav::MavParamType::MAV_PARAM_TYPE_REAL32,
            params::Kind::Int32 => mav::MavParamType::MAV_PARAM_TYPE_INT32,
        },
    })
}
