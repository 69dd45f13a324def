//! The mock over a real UDP socket, driven by a raw MAVLink peer: what it sends, and PX4's
//! offboard, addressing and failsafe rules it enforces, with the test hooks. The tests here run
//! one at a time (their timing is to the millisecond).

mod common;

use std::sync::Mutex;
use std::time::{Duration, Instant};

use common::*;
use mavlink::dialects::common::{self as mav, MavMessage};
use runtime::run_report::mock_px4::{AutopilotKind, CommandResult, FailsafeKind, LandedState};

static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

#[test]
fn speaks_px4_and_enforces_the_offboard_rules() {
    let _g = serial();
    let mut m = Mock::start("rules", &["--param", "COM_OBL_RC_ACT=5"]);
    let c = &mut m.peer;

    // Telemetry: 3.5 s of it, from just after the first HEARTBEAT (Mock::start waited for it).
    let (mut hb, mut odo, mut lp, mut ext, mut mode) = (0, 0, 0, 0, 0u32);
    c.recv_for(Duration::from_millis(3500), |h, msg| {
        assert_eq!((h.system_id, h.component_id), (1, 1));
        match msg {
            MavMessage::HEARTBEAT(x) => {
                hb += 1;
                mode = x.custom_mode;
                assert_eq!(x.autopilot, mav::MavAutopilot::MAV_AUTOPILOT_PX4);
                assert!(x.base_mode.contains(mav::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED));
            }
            MavMessage::ODOMETRY(o) => {
                odo += 1;
                assert_eq!(o.frame_id, mav::MavFrame::MAV_FRAME_LOCAL_NED);
                assert_eq!(o.child_frame_id, mav::MavFrame::MAV_FRAME_BODY_FRD);
                // The estimate: the truth (z = -10) plus a bias of at most 0.5 m.
                assert!((o.z + 10.0).abs() <= 0.5 + 1e-4, "{}", o.z);
                // Real variances, as large as the bias they describe (0.15 m, 0.25 m).
                assert!((o.pose_covariance[0] - 0.0225).abs() < 1e-6 && (o.pose_covariance[6] - 0.0225).abs() < 1e-6);
                assert!((o.pose_covariance[11] - 0.0625).abs() < 1e-6);
                assert!(o.velocity_covariance[0] > 0.0 && o.velocity_covariance[0].is_finite());
                assert_eq!(o.reset_counter, 0);
            }
            MavMessage::LOCAL_POSITION_NED(_) => lp += 1,
            MavMessage::EXTENDED_SYS_STATE(e) => {
                ext += 1;
                assert_eq!(e.landed_state, mav::MavLandedState::MAV_LANDED_STATE_IN_AIR);
            }
            _ => {}
        }
    });
    assert!((3..=4).contains(&hb), "1 Hz: {hb} HEARTBEATs in 3.5 s");
    assert!((98..=112).contains(&odo) && (98..=112).contains(&lp), "30 Hz: {odo} ODOMETRY, {lp} LOCAL_POSITION_NED in 3.5 s");
    assert!(ext >= 5, "EXTENDED_SYS_STATE at >= 1 Hz: {ext} in 3.5 s");
    assert_eq!(mode, LOITER, "AUTO.LOITER");

    // OFFBOARD without setpoints, and with setpoints in the wrong frame: refused.
    assert_eq!(c.set_mode(6, 0), mav::MavResult::MAV_RESULT_TEMPORARILY_REJECTED);
    let t0 = Instant::now();
    let mut wrong_frame = 0u64;
    while t0.elapsed() < Duration::from_millis(1200) {
        wrong_frame += 1;
        c.send(&MavMessage::SET_POSITION_TARGET_LOCAL_NED(mav::SET_POSITION_TARGET_LOCAL_NED_DATA {
            z: -10.0,
            type_mask: mav::PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE,
            target_system: 1,
            target_component: 1,
            coordinate_frame: mav::MavFrame::MAV_FRAME_LOCAL_ENU,
            ..Default::default()
        }));
        c.recv_for(Duration::from_millis(50), |_, _| {});
    }
    assert_eq!(c.set_mode(6, 0), mav::MavResult::MAV_RESULT_TEMPORARILY_REJECTED);
    // With LOCAL_NED setpoints at 20 Hz: accepted.
    let here = c.odometry(S);
    c.stream([here.x, here.y, here.z], Duration::from_millis(1100), |_, _| {});
    assert_eq!(c.set_mode(6, 0), mav::MavResult::MAV_RESULT_ACCEPTED);
    // Setpoints stop: the failsafe to what COM_OBL_RC_ACT 5 says (Hold), within COM_OF_LOSS_T + 1 s.
    let stopped = Instant::now();
    let seen = c.wait_mode(LOITER, 3 * S).map(|_| stopped.elapsed()).expect("AUTO.LOITER after the setpoints stopped");
    assert!(seen >= Duration::from_millis(900) && seen <= Duration::from_millis(2100), "{seen:?}");
    let r = m.stop();
    // Every wrong-frame setpoint was counted, and only those.
    assert!(wrong_frame >= 5, "{wrong_frame}");
    assert_eq!(r.setpoints.ignored_frame, wrong_frame);
    assert_eq!(r.failsafes[0].kind, FailsafeKind::OffboardLoss);
    let lost_after_ms: f64 = r.failsafes[0].detail["no setpoint for ".len()..].split(' ').next().unwrap().parse().unwrap();
    assert!((1000.0..1010.0).contains(&lost_after_ms), "{lost_after_ms}");
    assert!(r.failsafes[0].detail.ends_with("-> AUTO.LOITER"), "{}", r.failsafes[0].detail);
    assert_eq!(r.final_mode, "AUTO.LOITER");
    assert!(r.tracking.at_t_s.is_some() && r.tracking.max_m < 0.3, "held where it was: {:?}", r.tracking);
}

/// PX4's default COM_OBL_RC_ACT (0, Position mode) needs manual control; a vehicle without a
/// pilot carries out NAV_RCL_ACT (2, Return). The failsafe is counted also after the peer stopped
/// streaming and went quiet (the mission's end), up to the mock's own end.
#[test]
fn the_default_offboard_loss_returns_home_and_is_counted_after_the_stream_ends() {
    let _g = serial();
    let mut m = Mock::start("default_loss", &["--param", "RTL_RETURN_ALT=12", "--param", "RTL_DESCEND_ALT=10"]);
    let c = &mut m.peer;
    let here = c.odometry(S);
    c.stream([here.x, here.y, here.z], Duration::from_millis(1200), |_, _| {});
    assert_eq!(c.set_mode(6, 0), mav::MavResult::MAV_RESULT_ACCEPTED);
    c.stream([here.x, here.y, here.z], S, |_, _| {});
    let stopped = Instant::now();
    // The peer is done: nothing sent from now on.
    let seen = c.wait_mode(RTL, 3 * S).map(|_| stopped.elapsed()).expect("AUTO.RTL after the stream ended");
    assert!(seen <= Duration::from_millis(2100), "{seen:?}");
    std::thread::sleep(S);
    let r = m.stop();
    assert_eq!(r.failsafes.len(), 1, "{:?}", r.failsafes);
    let f = &r.failsafes[0];
    assert_eq!(f.kind, FailsafeKind::OffboardLoss);
    assert!(f.detail.contains("COM_OBL_RC_ACT 0") && f.detail.contains("NAV_RCL_ACT 2") && f.detail.ends_with("AUTO.RTL"), "{}", f.detail);
    let off = r.mode_timeline.iter().rev().find(|c| c.mode == "OFFBOARD").unwrap().t_s;
    assert!(f.t_s > off + 1.9, "the failsafe at {} s, OFFBOARD at {off} s", f.t_s);
    assert_eq!(r.final_mode, "AUTO.RTL");
}

#[test]
fn acks_go_to_the_sender_and_commands_for_others_are_ignored() {
    let _g = serial();
    let mut m = Mock::start("addressing", &[]);
    let c = &mut m.peer;
    // A ground station's command: its ACK is addressed to it.
    c.sysid = 255;
    c.compid = 190;
    c.command(mav::MavCmd::MAV_CMD_DO_SET_MODE, (1, 1), [1.0, 4.0, 3.0, 0.0, 0.0, 0.0, 0.0]);
    let (result, to) = c.ack(mav::MavCmd::MAV_CMD_DO_SET_MODE, 3 * S).expect("an ACK");
    assert_eq!((result, to), (mav::MavResult::MAV_RESULT_ACCEPTED, (255, 190)));
    c.sysid = 1;
    c.compid = 191;
    // Without MAV_MODE_FLAG_CUSTOM_MODE_ENABLED in param1, param2/3 are no custom mode.
    c.command(mav::MavCmd::MAV_CMD_DO_SET_MODE, (1, 1), [0.0, 6.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(c.ack(mav::MavCmd::MAV_CMD_DO_SET_MODE, 3 * S).map(|a| a.0), Some(mav::MavResult::MAV_RESULT_UNSUPPORTED));
    // For system 9, for our system's component 50, and broadcast DO_SET_MODE (PX4's
    // evaluate_target_ok): no ACK, no effect.
    for target in [(9u8, 1u8), (1, 50), (0, 0)] {
        c.command(mav::MavCmd::MAV_CMD_DO_SET_MODE, target, [1.0, 6.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!(c.ack(mav::MavCmd::MAV_CMD_DO_SET_MODE, Duration::from_millis(700)).is_none(), "{target:?} answered");
    }
    // Broadcast is for REQUEST_AUTOPILOT_CAPABILITIES (answered, unsupported here), deprecated in
    // MAVLink and still what PX4 takes as broadcast.
    #[allow(deprecated)]
    let capabilities = mav::MavCmd::MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES;
    c.command(capabilities, (0, 0), [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert!(c.ack(capabilities, 2 * S).is_some());
    // A PARAM_REQUEST_READ for another system: no PARAM_VALUE.
    c.send(&MavMessage::PARAM_REQUEST_READ(mav::PARAM_REQUEST_READ_DATA {
        param_index: 0,
        target_system: 9,
        target_component: 1,
        param_id: "".into(),
    }));
    assert!(!c.recv_until(Duration::from_millis(700), |_, m| matches!(m, MavMessage::PARAM_VALUE(_))));
    let r = m.stop();
    assert_eq!(r.commands_ignored_other_system, 3, "system 9, broadcast, the parameter read");
    assert_eq!(r.commands_ignored_other_component, 1);
    assert_eq!(r.mode_requests.len(), 2);
    assert_eq!(r.mode_requests[0].result, CommandResult::Accepted);
    assert_eq!(r.mode_requests[0].from, "255/190");
    assert_eq!(r.mode_requests[1].result, CommandResult::Unsupported);
    assert_eq!(r.final_mode, "AUTO.LOITER");
}

#[test]
fn drop_offboard_ack_accepts_without_an_ack_and_stray_acks_go_to_another_system() {
    let _g = serial();
    let mut m = Mock::start("acks", &["--drop-offboard-ack", "--stray-ack-every-s", "0.5"]);
    let c = &mut m.peer;
    let here = c.odometry(S);
    let mut stray = 0;
    c.stream([here.x, here.y, here.z], Duration::from_millis(2100), |_, msg| {
        if let MavMessage::COMMAND_ACK(a) = msg {
            assert_eq!((a.target_system, a.target_component), (42, 1), "only the stray ACKs so far");
            assert_eq!(a.command, mav::MavCmd::MAV_CMD_DO_SET_MODE);
            assert_eq!(a.result, mav::MavResult::MAV_RESULT_ACCEPTED);
            stray += 1;
        }
    });
    assert!((3..=5).contains(&stray), "{stray} stray ACKs in 2.1 s at 2 Hz");
    c.command(mav::MavCmd::MAV_CMD_DO_SET_MODE, (1, 1), [1.0, 6.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let mut ours = false;
    let mut offboard = false;
    let t0 = Instant::now();
    while t0.elapsed() < 2 * S {
        c.setpoint(Some([here.x, here.y, here.z]), None);
        c.recv_for(Duration::from_millis(50), |_, msg| match msg {
            MavMessage::COMMAND_ACK(a) if a.target_system != 42 => ours = true,
            MavMessage::HEARTBEAT(h) if h.custom_mode == OFFBOARD => offboard = true,
            _ => {}
        });
    }
    assert!(!ours, "the OFFBOARD ACK was sent");
    assert!(offboard, "the HEARTBEAT shows OFFBOARD");
    let r = m.stop();
    assert!(r.stray_acks_sent >= 6, "{}", r.stray_acks_sent);
    assert_eq!(r.mode_requests[0].result, CommandResult::Accepted);
}

#[test]
fn the_autopilot_hook_the_frd_frame_and_the_ekf_reset() {
    let _g = serial();
    let mut m = Mock::start(
        "estimate_hooks",
        &["--autopilot", "ardupilot", "--odometry-frame", "local-frd", "--start-yaw-deg", "90", "--ekf-reset-at-s", "1.5"],
    );
    let c = &mut m.peer;
    let mut before = None;
    let mut jump = None;
    let mut autopilot = None;
    c.recv_for(3 * S, |_, msg| match msg {
        MavMessage::HEARTBEAT(h) => autopilot = Some((h.autopilot, h.custom_mode)),
        MavMessage::ODOMETRY(o) => {
            assert_eq!(o.frame_id, mav::MavFrame::MAV_FRAME_LOCAL_FRD);
            match (o.reset_counter, before) {
                (0, _) => before = Some([o.x, o.y, o.z]),
                (1, Some(b)) if jump.is_none() => {
                    let d = ((o.x - b[0]).powi(2) + (o.y - b[1]).powi(2) + (o.z - b[2]).powi(2)).sqrt();
                    jump = Some(d);
                }
                (1, _) => {}
                (n, _) => panic!("reset_counter {n}"),
            }
        }
        _ => {}
    });
    assert_eq!(autopilot, Some((mav::MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA, LOITER)), "PX4's custom modes, another autopilot");
    let jump = jump.expect("reset_counter 1 within 3 s");
    assert!((0.7..1.4).contains(&jump), "the estimate jumped {jump} m");
    let r = m.stop();
    assert_eq!(r.autopilot, AutopilotKind::Ardupilot);
    assert_eq!((r.estimate.reset_counter, r.estimate.resets.len()), (1, 1));
    assert!((r.estimate.resets[0].t_s - 1.5).abs() < 0.1, "{:?}", r.estimate.resets);
    // The vehicle did not move with its estimate (it holds its estimated point, which jumped,
    // so it flies by the jump: the path shows the truth, continuous).
    let path = &r.path;
    assert!(path.len() >= 20);
    for w in path.windows(2) {
        let d: f64 = (0..3).map(|i| (w[1].position_ned[i] - w[0].position_ned[i]).powi(2)).sum::<f64>().sqrt();
        assert!(d < 0.5, "the truth jumped {d} m at {} s", w[1].t_s);
    }
    // The estimate is in the frame of the start heading (east is its x): the start 0,0,-10 is at
    // x = 0 either way, but the flown path's estimate and truth differ by the rotation only.
    let s = &path[0];
    assert!((s.estimate_ned[2] - s.position_ned[2]).abs() <= 0.5 + 1e-9);
}

#[test]
fn the_pilots_switch_at_a_time_and_no_param_answers() {
    let _g = serial();
    let mut m = Mock::start("pilot_params", &["--pilot-mode-at-s", "1.5:posctl", "--no-param-answers"]);
    let c = &mut m.peer;
    c.send(&MavMessage::PARAM_REQUEST_LIST(mav::PARAM_REQUEST_LIST_DATA { target_system: 1, target_component: 1 }));
    c.send(&MavMessage::PARAM_REQUEST_READ(mav::PARAM_REQUEST_READ_DATA {
        param_index: -1,
        target_system: 1,
        target_component: 1,
        param_id: "MPC_XY_VEL_MAX".into(),
    }));
    assert!(!c.recv_until(Duration::from_millis(1000), |_, m| matches!(m, MavMessage::PARAM_VALUE(_))), "a PARAM_VALUE");
    let t = c.wait_mode(POSCTL, 3 * S).expect("POSCTL from the pilot");
    assert!(t < 2 * S);
    let r = m.stop();
    assert_eq!(r.params.unanswered, 2);
    let change = r.mode_timeline.iter().find(|c| c.mode == "POSCTL").expect("in the timeline");
    assert!((change.t_s - 1.5).abs() < 0.05 && change.reason.contains("--pilot-mode-at-s"), "{change:?}");
    assert_eq!(r.landed_state, LandedState::InAir);
}

/// NAV_DLL_ACT: once a ground station was heard, its silence for COM_DL_LOSS_T is a failsafe (here
/// Return); the bridge's HEARTBEATs (a companion computer) are not a ground station's.
#[test]
fn ground_station_silence_is_the_datalink_failsafe_when_nav_dll_act_is_set() {
    let _g = serial();
    let mut m = Mock::start("datalink", &["--param", "NAV_DLL_ACT=2", "--param", "COM_DL_LOSS_T=5"]);
    let c = &mut m.peer;
    let heartbeat = |t: mav::MavType| {
        MavMessage::HEARTBEAT(mav::HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: t,
            autopilot: mav::MavAutopilot::MAV_AUTOPILOT_INVALID,
            base_mode: mav::MavModeFlag::empty(),
            system_status: mav::MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    };
    c.send(&heartbeat(mav::MavType::MAV_TYPE_ONBOARD_CONTROLLER));
    // No ground station yet: nothing happens however long.
    assert!(c.wait_mode(RTL, Duration::from_millis(1500)).is_none());
    c.sysid = 255;
    c.send(&heartbeat(mav::MavType::MAV_TYPE_GCS));
    let heard = Instant::now();
    let t = c.wait_mode(RTL, 9 * S).map(|_| heard.elapsed()).expect("AUTO.RTL after the ground station went quiet");
    assert!(t >= Duration::from_millis(4900) && t <= Duration::from_millis(6500), "{t:?}");
    let r = m.stop();
    assert_eq!(r.failsafes.len(), 1);
    assert_eq!(r.failsafes[0].kind, FailsafeKind::DatalinkLoss);
    assert!(r.failsafes[0].detail.ends_with("AUTO.RTL"), "{}", r.failsafes[0].detail);
}
