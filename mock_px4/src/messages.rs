//! The MAVLink messages the mock sends, and the encoding of a frame.

use mavlink::dialects::common::{self as mav, MavMessage};
use mavlink::MavHeader;

use crate::plant::Body;
use crate::px4::Mode;

pub fn encode(header: MavHeader, message: &MavMessage) -> Vec<u8> {
    let mut raw = mavlink::MAVLinkV2MessageRaw::new();
    raw.serialize_message(header, message);
    raw.raw_bytes().to_vec()
}

pub fn heartbeat(mode: Mode, armed: bool) -> MavMessage {
    let mut base = mav::MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
    if armed {
        base |= mav::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
    }
    MavMessage::HEARTBEAT(mav::HEARTBEAT_DATA {
        custom_mode: mode.custom_mode(),
        mavtype: mav::MavType::MAV_TYPE_QUADROTOR,
        autopilot: mav::MavAutopilot::MAV_AUTOPILOT_PX4,
        base_mode: base,
        system_status: if armed { mav::MavState::MAV_STATE_ACTIVE } else { mav::MavState::MAV_STATE_STANDBY },
        mavlink_version: 3,
    })
}

/// As PX4 sends it: pose in local NED, velocity in body FRD, covariances unknown (NaN).
pub fn odometry(time_usec: u64, b: &Body, yaw: f64) -> MavMessage {
    let (s, c) = yaw.sin_cos();
    // Level attitude: body FRD = NED rotated by yaw about down.
    let v_body = [c * b.v[0] + s * b.v[1], -s * b.v[0] + c * b.v[1], b.v[2]];
    let mut pose_covariance = [f32::NAN; 21];
    pose_covariance[0] = f32::NAN;
    MavMessage::ODOMETRY(mav::ODOMETRY_DATA {
        time_usec,
        x: b.p[0] as f32,
        y: b.p[1] as f32,
        z: b.p[2] as f32,
        q: [(yaw / 2.0).cos() as f32, 0.0, 0.0, (yaw / 2.0).sin() as f32],
        vx: v_body[0] as f32,
        vy: v_body[1] as f32,
        vz: v_body[2] as f32,
        rollspeed: 0.0,
        pitchspeed: 0.0,
        yawspeed: 0.0,
        pose_covariance,
        velocity_covariance: [f32::NAN; 21],
        frame_id: mav::MavFrame::MAV_FRAME_LOCAL_NED,
        child_frame_id: mav::MavFrame::MAV_FRAME_BODY_FRD,
        reset_counter: 0,
        estimator_type: mav::MavEstimatorType::MAV_ESTIMATOR_TYPE_GPS_INS,
        quality: 100,
    })
}

pub fn local_position(time_boot_ms: u32, b: &Body) -> MavMessage {
    MavMessage::LOCAL_POSITION_NED(mav::LOCAL_POSITION_NED_DATA {
        time_boot_ms,
        x: b.p[0] as f32,
        y: b.p[1] as f32,
        z: b.p[2] as f32,
        vx: b.v[0] as f32,
        vy: b.v[1] as f32,
        vz: b.v[2] as f32,
    })
}

pub fn extended_sys_state(in_air: bool) -> MavMessage {
    MavMessage::EXTENDED_SYS_STATE(mav::EXTENDED_SYS_STATE_DATA {
        vtol_state: mav::MavVtolState::MAV_VTOL_STATE_UNDEFINED,
        landed_state: if in_air { mav::MavLandedState::MAV_LANDED_STATE_IN_AIR } else { mav::MavLandedState::MAV_LANDED_STATE_ON_GROUND },
    })
}

pub fn command_ack(command: mav::MavCmd, result: u8, target_system: u8, target_component: u8) -> MavMessage {
    use num_like::result_from;
    MavMessage::COMMAND_ACK(mav::COMMAND_ACK_DATA {
        command,
        result: result_from(result),
        progress: 0,
        result_param2: 0,
        target_system,
        target_component,
    })
}

mod num_like {
    use mavlink::dialects::common::MavResult;

    pub fn result_from(r: u8) -> MavResult {
        match r {
            0 => MavResult::MAV_RESULT_ACCEPTED,
            1 => MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
            2 => MavResult::MAV_RESULT_DENIED,
            3 => MavResult::MAV_RESULT_UNSUPPORTED,
            _ => MavResult::MAV_RESULT_FAILED,
        }
    }
}
