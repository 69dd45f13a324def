//! How the mock flies, over a real UDP socket: PX4's limits in OFFBOARD, holding in wind, arming,
//! takeoff, auto-disarm, RTL and landing. Bounds are generous where time is involved (a shared
//! machine), tight where PX4's parameters set the number.

mod common;

use std::time::{Duration, Instant};

use common::*;
use mavlink::dialects::common::{self as mav, MavMessage};
use runtime::run_report::mock_px4::{ArmingReason, LandedState};

fn landed_states(c: &mut Peer, d: Duration, until_disarmed: bool) -> (Vec<mav::MavLandedState>, Option<Duration>) {
    let mut seen: Vec<mav::MavLandedState> = Vec::new();
    let t0 = Instant::now();
    let mut disarmed = None;
    c.recv_until(d, |_, m| {
        match m {
            MavMessage::EXTENDED_SYS_STATE(e) if seen.last() != Some(&e.landed_state) => seen.push(e.landed_state),
            MavMessage::HEARTBEAT(h) if until_disarmed && !h.base_mode.contains(mav::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED) => {
                disarmed = Some(t0.elapsed());
                return true;
            }
            _ => {}
        }
        false
    });
    (seen, disarmed)
}

#[test]
fn a_far_setpoint_is_chased_at_the_configured_velocity_limits() {
    let mut m =
        Mock::start("vel_limits", &["--param", "MPC_XY_VEL_MAX=9", "--param", "MPC_Z_VEL_MAX_UP=2.5", "--param", "MPC_Z_VEL_MAX_DN=1.2"]);
    let c = &mut m.peer;
    let here = c.odometry(S);
    c.stream([here.x, here.y, here.z], Duration::from_millis(1200), |_, _| {});
    assert_eq!(c.set_mode(6, 0), mav::MavResult::MAV_RESULT_ACCEPTED);
    // Far away and far up, then far down.
    c.stream([here.x + 300.0, here.y + 100.0, here.z - 100.0], 9 * S, |_, _| {});
    c.stream([here.x + 300.0, here.y + 100.0, -1.0], 7 * S, |_, _| {});
    let r = m.stop();
    eprintln!(
        "flown: horizontal {:.2}, climb {:.2}, sink {:.2} m/s",
        r.max_horizontal_speed_m_s, r.max_climb_rate_m_s, r.max_sink_rate_m_s
    );
    assert!(r.max_horizontal_speed_m_s > 8.5 && r.max_horizontal_speed_m_s <= 9.0 * 1.05, "{}", r.max_horizontal_speed_m_s);
    assert!(r.max_climb_rate_m_s > 2.3 && r.max_climb_rate_m_s <= 2.5 * 1.08, "{}", r.max_climb_rate_m_s);
    assert!(r.max_sink_rate_m_s > 1.1 && r.max_sink_rate_m_s <= 1.2 * 1.08, "{}", r.max_sink_rate_m_s);
    assert_eq!(r.params_in_force["MPC_XY_VEL_MAX"], 9.0);
    // The tracking error is reported (the setpoint was far: it is large) with its time.
    assert!(r.tracking.max_m > 100.0 && r.tracking.at_t_s.is_some());
    assert!(r.failsafes.is_empty(), "{:?}", r.failsafes);
    // The flown path is in the flight log, at 10 Hz.
    let n = r.path.len() as f64;
    assert!((n / r.duration_s - 10.0).abs() < 1.5, "{n} samples in {} s", r.duration_s);
    assert!(r.path.iter().any(|p| p.mode == "OFFBOARD"));
}

/// A moving setpoint with its velocity and acceleration as feed-forward (what the bridge sends from
/// a plan) is tracked to within a few decimetres; from the position alone it would lag by metres
/// (the controller's unit test measures both).
#[test]
fn a_moving_setpoint_with_feed_forward_is_tracked() {
    use mav::PositionTargetTypemask as M;
    let mut m = Mock::start("moving", &[]);
    let c = &mut m.peer;
    let here = c.odometry(S);
    let p0 = [here.x, here.y, here.z];
    c.stream(p0, Duration::from_millis(1200), |_, _| {});
    assert_eq!(c.set_mode(6, 0), mav::MavResult::MAV_RESULT_ACCEPTED);
    // East: 1 m/s^2 up to 4 m/s, then 4 m/s.
    let t0 = Instant::now();
    while t0.elapsed() < 9 * S {
        let t = t0.elapsed().as_secs_f32();
        let (x, v, a) = if t < 4.0 { (0.5 * t * t, t, 1.0) } else { (8.0 + 4.0 * (t - 4.0), 4.0, 0.0) };
        c.send(&MavMessage::SET_POSITION_TARGET_LOCAL_NED(mav::SET_POSITION_TARGET_LOCAL_NED_DATA {
            x: p0[0],
            y: p0[1] + x,
            z: p0[2],
            vy: v,
            afy: a,
            type_mask: M::POSITION_TARGET_TYPEMASK_YAW_IGNORE | M::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE,
            target_system: 1,
            target_component: 1,
            coordinate_frame: mav::MavFrame::MAV_FRAME_LOCAL_NED,
            ..Default::default()
        }));
        c.recv_for(Duration::from_millis(50), |_, _| {});
    }
    let r = m.stop();
    eprintln!("moving setpoint: worst tracking {:.3} m at {:?} s", r.tracking.max_m, r.tracking.at_t_s);
    // A setpoint is up to 50 ms old when the next comes (more on a loaded machine): 0.2 m and more
    // at 4 m/s of it is the stream's, not the controller's. Without the feed-forward: about 4 m.
    assert!(r.tracking.max_m < 0.8, "{:?}", r.tracking);
    assert!(r.max_horizontal_speed_m_s > 3.8, "it flew: {}", r.max_horizontal_speed_m_s);
}

#[test]
fn the_integrator_holds_the_point_in_3_m_s_wind() {
    let mut m = Mock::start("wind", &["--wind", "3,0,0", "--duration-s", "25"]);
    let c = &mut m.peer;
    // Nothing to send: AUTO.LOITER holds; wait for the mock's end.
    c.recv_for(Duration::from_millis(24_000), |_, _| {});
    std::thread::sleep(2 * S);
    let r = m.stop();
    let p0 = r.path[0].estimate_ned;
    let late: Vec<_> = r.path.iter().filter(|s| s.t_s > 12.0).collect();
    assert!(late.len() > 50);
    // Downwind offset: the mean over the late window (the estimate's drift adds a few cm of wander
    // the loop cannot follow). P alone would leave about 0.35 m (the drag of 3 m/s over the P gains).
    let mean_dx = late.iter().map(|s| s.estimate_ned[0] - p0[0]).sum::<f64>() / late.len() as f64;
    let worst = late.iter().map(|s| (0..3).map(|i| (s.estimate_ned[i] - p0[i]).powi(2)).sum::<f64>().sqrt()).fold(0.0, f64::max);
    eprintln!("in 3 m/s wind: mean downwind offset {mean_dx:.3} m, worst {worst:.3} m after 12 s");
    assert!(mean_dx.abs() < 0.08, "{mean_dx} m downwind of the hold point");
    assert!(worst < 0.25, "{worst} m from the hold point");
    assert!((r.wind.max_speed_m_s - 3.0).abs() < 1e-9);
    assert_eq!(r.final_mode, "AUTO.LOITER");
}

#[test]
fn arm_and_takeoff_to_mis_takeoff_alt_then_loiter() {
    let mut m = Mock::start("takeoff", &["--disarmed", "--start", "5,5,-10"]);
    let c = &mut m.peer;
    let o = c.odometry(S);
    assert!(o.z.abs() <= 0.5, "on the ground: {}", o.z);
    // Disarmed: no takeoff.
    let nan = f32::NAN;
    assert_eq!(
        c.ask(mav::MavCmd::MAV_CMD_NAV_TAKEOFF, [0.0, 0.0, 0.0, nan, nan, nan, nan]),
        mav::MavResult::MAV_RESULT_TEMPORARILY_REJECTED
    );
    // As MAVSDK does: MIS_TAKEOFF_ALT by PARAM_SET, arm, NAV_TAKEOFF with param7 NaN.
    c.send(&MavMessage::PARAM_SET(mav::PARAM_SET_DATA {
        param_value: 6.0,
        target_system: 1,
        target_component: 1,
        param_id: "MIS_TAKEOFF_ALT".into(),
        param_type: mav::MavParamType::MAV_PARAM_TYPE_REAL32,
    }));
    assert!(c.recv_until(
        2 * S,
        |_, m| matches!(m, MavMessage::PARAM_VALUE(p) if p.param_id.to_str().unwrap() == "MIS_TAKEOFF_ALT" && p.param_value == 6.0)
    ));
    assert_eq!(c.arm(true), mav::MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(c.ask(mav::MavCmd::MAV_CMD_NAV_TAKEOFF, [0.0, 0.0, 0.0, nan, nan, nan, nan]), mav::MavResult::MAV_RESULT_ACCEPTED);
    let mut states = Vec::new();
    let mut modes = Vec::new();
    c.recv_until(15 * S, |_, msg| {
        match msg {
            MavMessage::EXTENDED_SYS_STATE(e) if states.last() != Some(&e.landed_state) => states.push(e.landed_state),
            MavMessage::HEARTBEAT(h) if modes.last() != Some(&h.custom_mode) => modes.push(h.custom_mode),
            _ => {}
        }
        modes.last() == Some(&LOITER) && states.last() == Some(&mav::MavLandedState::MAV_LANDED_STATE_IN_AIR)
    });
    assert!(modes.contains(&TAKEOFF) && modes.last() == Some(&LOITER), "{modes:x?}");
    assert!(states.contains(&mav::MavLandedState::MAV_LANDED_STATE_TAKEOFF), "{states:?}");
    assert_eq!(states.last(), Some(&mav::MavLandedState::MAV_LANDED_STATE_IN_AIR), "{states:?}");
    c.recv_for(2 * S, |_, _| {});
    let o = c.odometry(S);
    assert!((o.z + 6.0).abs() < 0.3, "the estimate at MIS_TAKEOFF_ALT: {}", o.z);
    let r = m.stop();
    assert!(r.armed && r.landed_state == LandedState::InAir);
    assert!(r.max_climb_rate_m_s > 2.5 && r.max_climb_rate_m_s < 3.0 * 1.08, "at the climb limit: {}", r.max_climb_rate_m_s);
    let last = r.path.last().unwrap();
    assert!((last.position_ned[0] - 5.0).abs() < 1.0 && (last.position_ned[1] - 5.0).abs() < 1.0, "over the takeoff point: {last:?}");
}

#[test]
fn armed_on_the_ground_without_a_takeoff_disarms_after_com_disarm_prflt() {
    let mut m = Mock::start("auto_disarm", &["--disarmed", "--param", "COM_DISARM_PRFLT=2"]);
    let c = &mut m.peer;
    assert_eq!(c.arm(true), mav::MavResult::MAV_RESULT_ACCEPTED);
    let t0 = Instant::now();
    let (_, disarmed) = landed_states(c, 6 * S, true);
    let after = disarmed.map(|_| t0.elapsed()).expect("disarmed");
    assert!(after >= Duration::from_millis(1500) && after <= Duration::from_millis(3600), "{after:?}");
    let r = m.stop();
    assert!(!r.armed);
    assert_eq!(
        r.arming.iter().map(|a| (a.armed, a.reason)).collect::<Vec<_>>(),
        [(true, ArmingReason::Command), (false, ArmingReason::PreflightTimeout)]
    );
}

#[test]
fn offboard_on_the_ground_is_accepted_as_px4_does_and_a_setpoint_above_takes_off() {
    let mut m = Mock::start("offboard_ground", &["--disarmed"]);
    let c = &mut m.peer;
    let o = c.odometry(S);
    let ground = [o.x, o.y, o.z];
    c.stream(ground, Duration::from_millis(1200), |_, _| {});
    assert_eq!(c.arm(true), mav::MavResult::MAV_RESULT_ACCEPTED);
    assert_eq!(c.set_mode(6, 0), mav::MavResult::MAV_RESULT_ACCEPTED, "PX4 accepts OFFBOARD on the ground");
    let mut on_ground = true;
    c.stream(ground, 2 * S, |_, msg| {
        if let MavMessage::EXTENDED_SYS_STATE(e) = msg {
            on_ground &= e.landed_state == mav::MavLandedState::MAV_LANDED_STATE_ON_GROUND;
        }
    });
    assert!(on_ground, "a setpoint at the ground does not take off");
    let up = [ground[0], ground[1], ground[2] - 3.0];
    let mut in_air = false;
    c.stream(up, 5 * S, |_, msg| {
        if let MavMessage::EXTENDED_SYS_STATE(e) = msg {
            in_air |= e.landed_state == mav::MavLandedState::MAV_LANDED_STATE_IN_AIR;
        }
    });
    let o = c.odometry(S);
    assert!(in_air && (o.z - up[2]).abs() < 0.4, "{} vs {}", o.z, up[2]);
    let r = m.stop();
    assert!(r.armed, "took off in time: {:?}", r.arming);
}

#[test]
fn rtl_flies_home_lands_and_disarms() {
    let mut m = Mock::start(
        "rtl",
        &[
            "--start",
            "15,0,-6",
            "--param",
            "RTL_RETURN_ALT=8",
            "--param",
            "RTL_DESCEND_ALT=6",
            "--param",
            "MPC_LAND_ALT1=4",
            "--param",
            "MPC_LAND_ALT2=2",
        ],
    );
    let c = &mut m.peer;
    assert_eq!(c.set_mode(4, 5), mav::MavResult::MAV_RESULT_ACCEPTED);
    let (states, disarmed) = landed_states(c, 45 * S, true);
    assert!(disarmed.is_some(), "not disarmed; landed states {states:?}");
    assert!(states.contains(&mav::MavLandedState::MAV_LANDED_STATE_LANDING), "{states:?}");
    assert!(c.odometry(S).z.abs() < 0.5, "on the ground");
    let r = m.stop();
    assert_eq!((r.armed, r.landed_state, r.final_mode.as_str()), (false, LandedState::OnGround, "AUTO.RTL"));
    assert_eq!(r.arming.last().map(|a| a.reason), Some(ArmingReason::Landed));
    let p = r.final_position_ned;
    assert!(p[0].hypot(p[1]) < 1.0 && p[2] == 0.0, "landed at home (the local origin): {p:?}");
    let top = r.path.iter().map(|s| -s.position_ned[2]).fold(0.0, f64::max);
    assert!((7.3..8.7).contains(&top), "returned at RTL_RETURN_ALT: {top} m");
    assert!(r.max_horizontal_speed_m_s < 5.0 * 1.1, "at MPC_XY_CRUISE: {}", r.max_horizontal_speed_m_s);
}

#[test]
fn land_descends_lands_and_disarms() {
    // Started in AUTO.LAND (--start-mode land); RTL's test asks for its mode with DO_SET_MODE.
    let mut m = Mock::start("land", &["--start", "3,2,-4", "--start-mode", "land"]);
    let c = &mut m.peer;
    let (states, disarmed) = landed_states(c, 25 * S, true);
    assert!(disarmed.is_some(), "not disarmed; landed states {states:?}");
    assert_eq!(states.first(), Some(&mav::MavLandedState::MAV_LANDED_STATE_LANDING), "{states:?}");
    assert_eq!(states.last(), Some(&mav::MavLandedState::MAV_LANDED_STATE_ON_GROUND), "{states:?}");
    let r = m.stop();
    assert_eq!((r.armed, r.landed_state), (false, LandedState::OnGround));
    let p = r.final_position_ned;
    assert!((p[0] - 3.0).abs() < 0.6 && (p[1] - 2.0).abs() < 0.6, "straight down: {p:?}");
    // Below MPC_LAND_ALT2 (5 m) the whole way: MPC_LAND_SPEED.
    assert!(r.max_sink_rate_m_s > 0.6 && r.max_sink_rate_m_s < 0.7 * 1.1, "{}", r.max_sink_rate_m_s);
    // Disarmed by the land detector after COM_DISARM_LAND (2 s).
    let landed = r.path.iter().find(|s| s.landed_state == LandedState::OnGround).unwrap().t_s;
    let off = r.arming.last().unwrap().t_s;
    assert!((off - landed - 2.0).abs() < 0.3, "landed {landed} s, disarmed {off} s");
}
