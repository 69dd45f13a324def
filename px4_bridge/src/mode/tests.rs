//! The mode machine's rules, each driven by HEARTBEATs, EXTENDED_SYS_STATE, PARAM_VALUEs, ACKs and
//! an injected clock.

use super::*;
use crate::px4_modes::Px4Mode;

const MS: u64 = 1_000_000;
/// PX4's defaults for the five limits, in [`PARAMS`] order.
const PX4_LIMITS: [f64; 5] = [12.0, 3.0, 1.5, 45.0, 5.0];

fn hb(mode: Px4Mode, armed: bool) -> Heartbeat<'static> {
    Heartbeat { sysid: 1, px4: true, autopilot: "MAV_AUTOPILOT_PX4", custom_mode: mode.custom_mode(), armed }
}

/// The machine and the inputs the bridge's threads would give it.
struct Rig {
    m: ModeMachine,
    position: Option<[f64; 3]>,
    keep_out: Vec<WireBox>,
    last_command_ns: Option<u64>,
    plan_done: bool,
    stop: bool,
    tracking_error_m: Option<f64>,
}

impl Rig {
    fn new(cfg: ModeConfig) -> Self {
        Rig {
            m: ModeMachine::new(cfg, 0),
            position: Some([0.0, 0.0, 10.0]),
            keep_out: Vec::new(),
            last_command_ns: None,
            plan_done: false,
            stop: false,
            tracking_error_m: None,
        }
    }

    fn step(&mut self, now: u64) -> Vec<Action> {
        let inp = Inputs {
            position: self.position,
            keep_out: &self.keep_out,
            last_command_ns: self.last_command_ns,
            plan_done: self.plan_done,
            stop_requested: self.stop,
            tracking_error_m: self.tracking_error_m,
            // The IPC thread publishes the limits as soon as the machine has them.
            limits_published: self.m.limits.is_some(),
        };
        let mut out = Vec::new();
        self.m.step(now, &inp, &mut out);
        out
    }

    fn answer_params(&mut self, now: u64) {
        for (name, v) in PARAMS.iter().zip(PX4_LIMITS) {
            self.m.on_param_value(now, name, v);
        }
    }

    /// Hovering in `mode` (armed, in the air) with its limits answered: the machine primes.
    fn hovering(cfg: ModeConfig, mode: Px4Mode) -> Self {
        let mut r = Rig::new(cfg);
        r.m.on_heartbeat(0, hb(mode, true));
        let asked = r.step(0);
        assert_eq!(asked.iter().filter(|a| matches!(a, Action::ParamRead { .. })).count(), 5, "{asked:?}");
        r.answer_params(5 * MS);
        r.m.on_extended_sys_state(5 * MS, LANDED_IN_AIR);
        r.step(10 * MS);
        r.step(20 * MS);
        r
    }

    /// Up to the accepted OFFBOARD, commands arriving.
    fn in_offboard() -> Self {
        let mut r = Rig::hovering(ModeConfig::default(), Px4Mode::LOITER);
        assert_eq!(r.step(1_100 * MS), [Action::SetMode { mode: Px4Mode::OFFBOARD, attempt: 1 }]);
        r.m.on_ack(1_110 * MS, CMD_DO_SET_MODE, MAV_RESULT_ACCEPTED, 1, 191);
        r.m.on_heartbeat(1_500 * MS, hb(Px4Mode::OFFBOARD, true));
        assert!(r.m.following_plan());
        r.last_command_ns = Some(1_500 * MS);
        r
    }

    fn offboard_requests_in(&mut self, from: u64, to: u64) -> usize {
        (from..to)
            .step_by(50 * MS as usize)
            .map(|t| self.step(t).iter().filter(|a| matches!(a, Action::SetMode { mode: Px4Mode::OFFBOARD, .. })).count())
            .sum()
    }
}

#[test]
fn reads_the_limits_primes_one_second_then_asks_and_follows_on_ack() {
    let mut r = Rig::new(ModeConfig::default());
    assert!(r.step(10 * MS).is_empty(), "no heartbeat yet");
    assert!(!r.m.streaming(10 * MS));
    r.m.on_heartbeat(100 * MS, hb(Px4Mode::LOITER, true));
    let asked: Vec<_> =
        r.step(100 * MS).into_iter().filter_map(|a| if let Action::ParamRead { name } = a { Some(name) } else { None }).collect();
    assert_eq!(asked, PARAMS);
    assert!(!r.m.streaming(100 * MS), "nothing streamed before the limits and the landed state are known");
    r.answer_params(150 * MS);
    r.m.on_extended_sys_state(150 * MS, LANDED_IN_AIR);
    r.step(160 * MS);
    assert_eq!(r.m.limits.map(|l| (l.source, l.xy_speed, l.acc_hor)), Some((interfaces::LimitsSource::Vehicle, 12.0, Some(5.0))));
    assert_eq!(r.m.phase, Phase::Priming { since_ns: 160 * MS });
    assert!(r.m.streaming(170 * MS) && !r.m.following_plan());
    assert!(r.step(1_100 * MS).is_empty(), "less than 1 s of priming");
    assert_eq!(r.step(1_170 * MS), [Action::SetMode { mode: Px4Mode::OFFBOARD, attempt: 1 }]);
    r.m.on_ack(1_180 * MS, CMD_DO_SET_MODE, MAV_RESULT_ACCEPTED, 1, 191);
    assert!(r.m.following_plan());
    assert_eq!(r.m.offboard_ack_ns, Some(1_180 * MS));
    // A heartbeat sent before the switch still shows LOITER: within the grace, not a release.
    r.m.on_heartbeat(1_200 * MS, hb(Px4Mode::LOITER, true));
    assert!(r.m.following_plan());
    r.m.on_heartbeat(2_100 * MS, hb(Px4Mode::OFFBOARD, true));
    assert_eq!(r.m.phase, Phase::Offboard { since_ns: 1_180 * MS, confirmed: true });
    assert_eq!(r.m.offboard_heartbeat_ns, Some(2_100 * MS));
    // The machine printed nothing itself: its lines wait for the caller.
    let log = r.m.take_log();
    assert!(log.iter().any(|l| l.contains("offboard: OFFBOARD accepted")), "{log:?}");
    assert!(r.m.take_log().is_empty());
}

#[test]
fn missing_parameters_are_asked_again_and_then_refuse_the_takeover() {
    let mut r = Rig::new(ModeConfig::default());
    r.m.on_heartbeat(0, hb(Px4Mode::LOITER, true));
    r.m.on_extended_sys_state(0, LANDED_IN_AIR);
    assert_eq!(r.step(0).len(), 5);
    r.m.on_param_value(10 * MS, "MPC_XY_VEL_MAX", 12.0);
    assert!(r.step(500 * MS).is_empty(), "not resent before a second");
    assert_eq!(r.step(1_000 * MS).len(), 4, "only the four missing ones again");
    assert!(matches!(r.m.phase, Phase::Priming { .. }), "priming meanwhile (PX4 ignores setpoints outside OFFBOARD)");
    assert_eq!(r.offboard_requests_in(1_050 * MS, 4_900 * MS), 0, "but no OFFBOARD request without the limits");
    let mut t = 4_900 * MS;
    while t < 6 * S {
        t += 100 * MS;
        r.m.on_heartbeat(t, hb(Px4Mode::LOITER, true));
        r.step(t);
    }
    let Phase::Refused { kind, reason } = &r.m.phase else { panic!("{:?}", r.m.phase) };
    assert_eq!(*kind, RefusalKind::LimitsUnreadable);
    assert!(reason.contains("MPC_Z_VEL_MAX_UP") && reason.contains("--assume-limits"), "{reason}");
    assert!(r.m.limits.is_none());
    assert!(!r.m.streaming(t) && r.m.offboard_requests == 0);
    assert_eq!(r.m.refusal.as_ref().map(|x| x.kind), Some(RefusalKind::LimitsUnreadable));
}

#[test]
fn assumed_limits_are_flown_when_the_parameters_are_not_answered() {
    let assumed = crate::limits::VehicleLimits::assumed([8.0, 2.0, 1.0, 30.0]).unwrap();
    let mut r = Rig::new(ModeConfig { assumed_limits: Some(assumed), ..Default::default() });
    r.m.on_heartbeat(0, hb(Px4Mode::LOITER, true));
    r.m.on_extended_sys_state(0, LANDED_IN_AIR);
    let mut t = 0;
    let mut asked = 0;
    while r.m.offboard_requests == 0 && t < 20 * S {
        r.m.on_heartbeat(t, hb(Px4Mode::LOITER, true));
        asked += r.step(t).iter().filter(|a| matches!(a, Action::ParamRead { .. })).count();
        t += 50 * MS;
    }
    assert_eq!(asked, 25, "five rounds of five requests within the 5 s timeout");
    assert_eq!(r.m.limits, Some(assumed));
    assert!(t > 5 * S, "only after the timeout");
    assert!(matches!(r.m.phase, Phase::Requesting { .. }));
}

#[test]
fn the_vehicles_limits_win_over_assumed_ones() {
    let assumed = crate::limits::VehicleLimits::assumed([8.0, 2.0, 1.0, 30.0]).unwrap();
    let r = Rig::hovering(ModeConfig { assumed_limits: Some(assumed), ..Default::default() }, Px4Mode::LOITER);
    assert_eq!(r.m.limits.map(|l| l.source), Some(interfaces::LimitsSource::Vehicle));
}

#[test]
fn takeover_is_refused_from_pilot_return_and_landing_modes() {
    for mode in [Px4Mode::POSCTL, Px4Mode::RTL, Px4Mode::LAND, Px4Mode { main: crate::px4_modes::MAIN_MANUAL, sub: 0 }] {
        let mut r = Rig::hovering(ModeConfig::default(), mode);
        let Phase::Refused { kind, reason } = r.m.phase.clone() else { panic!("{}: {:?}", mode.name(), r.m.phase) };
        assert_eq!(kind, RefusalKind::StartMode, "{}", mode.name());
        assert!(reason.contains(&mode.name()), "{reason}");
        assert_eq!(r.offboard_requests_in(0, 10 * S), 0, "{}", mode.name());
        assert!(!r.m.streaming(10 * S));
    }
    // --takeover-from widens the list.
    let mut r =
        Rig::hovering(ModeConfig { takeover_from: vec![Px4Mode::LOITER, Px4Mode::MISSION], ..Default::default() }, Px4Mode::MISSION);
    assert_eq!(r.offboard_requests_in(1_000 * MS, 1_200 * MS), 1);
}

#[test]
fn takeover_is_refused_on_the_ground_without_arm() {
    for armed in [false, true] {
        let mut r = Rig::new(ModeConfig::default());
        r.m.on_heartbeat(0, hb(Px4Mode::LOITER, armed));
        r.step(0);
        r.answer_params(10 * MS);
        r.m.on_extended_sys_state(10 * MS, LANDED_ON_GROUND);
        r.step(20 * MS);
        r.step(30 * MS);
        assert!(matches!(r.m.phase, Phase::Refused { kind: RefusalKind::OnTheGround, .. }), "armed {armed}: {:?}", r.m.phase);
        assert_eq!(r.offboard_requests_in(0, 5 * S), 0);
        assert!(r.m.take_log().iter().any(|l| l.contains("--arm")));
    }
}

#[test]
fn no_extended_sys_state_means_no_takeover() {
    let mut r = Rig::new(ModeConfig::default());
    r.m.on_heartbeat(0, hb(Px4Mode::LOITER, true));
    r.step(0);
    r.answer_params(10 * MS);
    for k in 0..60 {
        r.m.on_heartbeat(k * 100 * MS, hb(Px4Mode::LOITER, true));
        r.step(k * 100 * MS);
    }
    assert!(matches!(r.m.phase, Phase::Refused { kind: RefusalKind::LandedStateUnknown, .. }), "{:?}", r.m.phase);
    assert_eq!(r.m.offboard_requests, 0);
}

#[test]
fn a_mode_change_during_priming_refuses_for_good() {
    let mut r = Rig::hovering(ModeConfig::default(), Px4Mode::LOITER);
    assert!(matches!(r.m.phase, Phase::Priming { .. }));
    // The pilot flicks to POSCTL and back to LOITER: neither was asked for.
    r.m.on_heartbeat(500 * MS, hb(Px4Mode::POSCTL, true));
    r.m.on_heartbeat(700 * MS, hb(Px4Mode::LOITER, true));
    assert!(matches!(r.m.phase, Phase::Refused { kind: RefusalKind::Unrequested, .. }), "{:?}", r.m.phase);
    assert_eq!(r.offboard_requests_in(800 * MS, 10 * S), 0);
    assert!(!r.m.streaming(800 * MS), "never requested: the vehicle cannot be in OFFBOARD");
}

#[test]
fn the_pilot_takes_over_and_the_bridge_never_asks_again() {
    let mut r = Rig::in_offboard();
    r.m.on_heartbeat(5 * S, hb(Px4Mode::POSCTL, true));
    assert!(matches!(r.m.phase, Phase::Released { .. }));
    assert!(!r.m.streaming(5 * S));
    // Even if the vehicle shows OFFBOARD again later (someone else), nothing is asked.
    r.m.on_heartbeat(6 * S, hb(Px4Mode::OFFBOARD, true));
    r.last_command_ns = Some(6 * S);
    assert_eq!(r.offboard_requests_in(6 * S, 12 * S), 0);
    assert_eq!(r.m.offboard_requests, 1);
    assert!(r.m.release_reason.as_deref().is_some_and(|s| s.contains("commanding stopped for good")));
}

#[test]
fn a_disarm_in_offboard_releases_and_the_stream_stops() {
    let mut r = Rig::in_offboard();
    // PX4 may keep showing OFFBOARD after a disarm (a kill switch, a land detector).
    r.m.on_heartbeat(3 * S, hb(Px4Mode::OFFBOARD, false));
    assert!(matches!(r.m.phase, Phase::Released { .. }), "{:?}", r.m.phase);
    assert!(!r.m.streaming(3 * S), "nothing to hold for a disarmed vehicle");
    r.m.on_heartbeat(4 * S, hb(Px4Mode::OFFBOARD, true));
    assert_eq!(r.offboard_requests_in(4 * S, 10 * S), 0, "re-armed: still the pilot's");
}

#[test]
fn an_ack_for_another_system_or_component_is_ignored() {
    let mut r = Rig::hovering(ModeConfig::default(), Px4Mode::LOITER);
    assert_eq!(r.step(1_100 * MS).len(), 1);
    // A GCS's ACK (system 255), another companion's (component 190).
    r.m.on_ack(1_110 * MS, CMD_DO_SET_MODE, MAV_RESULT_ACCEPTED, 255, 190);
    r.m.on_ack(1_120 * MS, CMD_DO_SET_MODE, MAV_RESULT_ACCEPTED, 1, 190);
    assert!(matches!(r.m.phase, Phase::Requesting { .. }), "{:?}", r.m.phase);
    assert_eq!(r.m.acks_for_others, 2);
    r.m.on_ack(1_130 * MS, CMD_DO_SET_MODE, MAV_RESULT_ACCEPTED, 1, 191);
    assert!(r.m.following_plan());
    // With --sysid 7 our own ACK says 7.
    let mut own = Rig::hovering(ModeConfig { own_sysid: Some(7), ..Default::default() }, Px4Mode::LOITER);
    own.step(1_100 * MS);
    own.m.on_ack(1_110 * MS, CMD_DO_SET_MODE, MAV_RESULT_ACCEPTED, 1, 191);
    assert_eq!(own.m.acks_for_others, 1);
    own.m.on_ack(1_120 * MS, CMD_DO_SET_MODE, MAV_RESULT_ACCEPTED, 7, 191);
    assert!(own.m.following_plan());
}

#[test]
fn a_non_px4_autopilot_is_never_taken_over() {
    let mut r = Rig::new(ModeConfig::default());
    // ArduCopter: custom mode 4 is GUIDED, 5 LOITER; nothing like PX4's encoding.
    r.m.on_heartbeat(0, Heartbeat { sysid: 1, px4: false, autopilot: "MAV_AUTOPILOT_ARDUPILOTMEGA", custom_mode: 5, armed: true });
    r.m.on_extended_sys_state(0, LANDED_IN_AIR);
    let mut actions = Vec::new();
    for k in 0..100 {
        actions.extend(r.step(k * 100 * MS));
        r.m.on_heartbeat(
            k * 100 * MS,
            Heartbeat { sysid: 1, px4: false, autopilot: "MAV_AUTOPILOT_ARDUPILOTMEGA", custom_mode: 5, armed: true },
        );
    }
    assert!(actions.is_empty(), "not even a parameter request: {actions:?}");
    let Phase::Refused { kind: RefusalKind::NotPx4, reason } = &r.m.phase else { panic!("{:?}", r.m.phase) };
    assert!(reason.contains("ARDUPILOTMEGA"), "{reason}");
    assert!(!r.m.streaming(10 * S));
}

#[test]
fn a_lost_offboard_ack_with_an_offboard_heartbeat_goes_on() {
    let mut r = Rig::hovering(ModeConfig::default(), Px4Mode::LOITER);
    r.step(1_100 * MS);
    r.m.on_heartbeat(1_900 * MS, hb(Px4Mode::OFFBOARD, true));
    assert_eq!(r.m.phase, Phase::Offboard { since_ns: 1_900 * MS, confirmed: true });
    assert_eq!(r.m.offboard_ack_ns, None);
    assert_eq!(r.m.offboard_heartbeat_ns, Some(1_900 * MS));
    r.last_command_ns = Some(2 * S);
    assert_eq!(r.offboard_requests_in(2 * S, 4 * S), 0, "no second request");
}

#[test]
fn refusals_are_retried_up_to_the_limit_then_the_stream_stops_once_the_vehicle_cannot_be_in_offboard() {
    let mut r = Rig::hovering(ModeConfig::default(), Px4Mode::LOITER);
    let mut t = S;
    let mut asks = 0;
    for _ in 0..20 {
        for a in r.step(t) {
            if let Action::SetMode { .. } = a {
                asks += 1;
                r.m.on_ack(t + MS, CMD_DO_SET_MODE, 1, 1, 191);
            }
        }
        r.m.on_heartbeat(t, hb(Px4Mode::LOITER, true));
        t += 400 * MS;
    }
    assert_eq!(asks, 5);
    assert!(matches!(r.m.phase, Phase::GaveUp { .. }));
    assert!(!r.m.streaming(t), "the last request is long past");
}

#[test]
fn unanswered_requests_are_resent_after_the_ack_timeout() {
    let mut r = Rig::hovering(ModeConfig::default(), Px4Mode::LOITER);
    assert!(matches!(r.step(1_100 * MS)[..], [Action::SetMode { attempt: 1, .. }]));
    assert!(r.step(1_600 * MS).is_empty());
    assert!(matches!(r.step(2_100 * MS)[..], [Action::SetMode { attempt: 2, .. }]));
}

#[test]
fn planner_silence_holds_then_releases_when_the_vehicle_is_in_loiter() {
    let mut r = Rig::in_offboard();
    for k in 0..40 {
        let t = 1_500 * MS + k * 100 * MS;
        r.last_command_ns = Some(t);
        r.m.on_heartbeat(t, hb(Px4Mode::OFFBOARD, true));
        assert!(r.step(t).is_empty());
    }
    let last = 1_500 * MS + 39 * 100 * MS;
    r.m.on_heartbeat(last + 2_000 * MS, hb(Px4Mode::OFFBOARD, true));
    let epoch = r.m.hold_epoch;
    assert!(r.step(last + 2_900 * MS).is_empty());
    assert_eq!(r.step(last + 3_000 * MS), [Action::SetMode { mode: Px4Mode::LOITER, attempt: 1 }]);
    assert!(r.m.streaming(last + 3 * S) && !r.m.following_plan());
    assert!(r.m.hold_epoch > epoch, "the hold is latched anew (a braking ramp from the current velocity)");
    assert_eq!(r.m.failsafes[0].kind, FailsafeKind::PlannerLoss);
    r.m.on_heartbeat(last + 3_500 * MS, hb(Px4Mode::LOITER, true));
    assert!(matches!(r.m.phase, Phase::Released { .. }));
    assert!(!r.m.streaming(last + 3_500 * MS));
}

#[test]
fn the_handback_on_done_streams_the_hold_until_a_heartbeat_shows_loiter() {
    let mut r = Rig::in_offboard();
    r.plan_done = true;
    let epoch = r.m.hold_epoch;
    assert_eq!(r.step(2 * S), [Action::SetMode { mode: Px4Mode::LOITER, attempt: 1 }]);
    assert!(matches!(r.m.phase, Phase::HandingBack { cause: HandbackCause::PlannerDone, .. }));
    assert!(r.m.hold_epoch > epoch);
    // Unanswered: asked again each second; streamed all along.
    for k in 1..25 {
        let t = 2 * S + k * 100 * MS;
        r.m.on_heartbeat(t, hb(Px4Mode::OFFBOARD, true));
        let a = r.step(t);
        assert_eq!(a.len(), (k % 10 == 0) as usize, "at {k}: {a:?}");
        assert!(r.m.streaming(t) && !r.m.finished);
    }
    r.m.on_heartbeat(4_600 * MS, hb(Px4Mode::LOITER, true));
    assert!(r.m.finished);
    assert_eq!(r.m.phase, Phase::HandedBack { outcome: HandbackOutcome::OutOfOffboard });
    let h = r.m.handback.clone().unwrap();
    assert_eq!((h.cause, h.outcome, h.loiter_requests), (HandbackCause::PlannerDone, HandbackOutcome::OutOfOffboard, 3));
    assert_eq!(h.final_vehicle_mode.as_deref(), Some("AUTO.LOITER"));
    assert!((h.ended_at_s - 4.6).abs() < 1e-9 && (h.requested_at_s - 2.0).abs() < 1e-9);
}

#[test]
fn the_handback_on_stop_keeps_streaming_until_the_timeout_while_the_vehicle_stays_in_offboard() {
    let mut r = Rig::in_offboard();
    r.stop = true;
    r.step(2 * S);
    let mut t = 2 * S;
    while !r.m.finished {
        assert!(r.m.streaming(t), "at {t}");
        t += 50 * MS;
        r.m.on_heartbeat(t, hb(Px4Mode::OFFBOARD, true));
        r.step(t);
        assert!(t < 10 * S);
    }
    assert!((t - 2 * S) as f64 * 1e-9 >= 5.0 - 1e-9, "the full 5 s: {t}");
    assert_eq!(r.m.handback.as_ref().map(|h| (h.cause, h.outcome)), Some((HandbackCause::Stop, HandbackOutcome::Timeout)));
    // A stop before any OFFBOARD request: nothing to hand back, done at once.
    let mut early = Rig::hovering(ModeConfig::default(), Px4Mode::LOITER);
    early.stop = true;
    assert!(early.step(500 * MS).is_empty());
    assert!(early.m.finished);
    assert_eq!(early.m.handback.as_ref().map(|h| h.outcome), Some(HandbackOutcome::NotInOffboard));
    // A stop right after an unanswered request: the vehicle may be switching; hand back.
    let mut mid = Rig::hovering(ModeConfig::default(), Px4Mode::LOITER);
    mid.step(1_100 * MS);
    mid.stop = true;
    assert_eq!(mid.step(1_200 * MS), [Action::SetMode { mode: Px4Mode::LOITER, attempt: 1 }]);
    assert!(!mid.m.finished && mid.m.streaming(1_200 * MS));
    mid.m.on_heartbeat(1_300 * MS, hb(Px4Mode::LOITER, true));
    mid.step(1_400 * MS);
    assert!(!mid.m.finished, "the OFFBOARD request may still take effect within the grace");
    mid.m.on_heartbeat(3_700 * MS, hb(Px4Mode::LOITER, true));
    mid.step(3_700 * MS);
    assert_eq!(mid.m.handback.as_ref().map(|h| h.outcome), Some(HandbackOutcome::OutOfOffboard));
}

#[test]
fn an_ekf_reset_in_offboard_holds_and_asks_for_loiter() {
    let mut r = Rig::in_offboard();
    let epoch = r.m.hold_epoch;
    r.m.on_ekf_reset(2 * S, 3, 4);
    assert!(matches!(r.m.phase, Phase::Holding { cause: FailsafeKind::EkfReset, .. }));
    assert!(r.m.hold_epoch > epoch);
    assert_eq!(r.step(2_010 * MS), [Action::SetMode { mode: Px4Mode::LOITER, attempt: 1 }]);
    assert_eq!(r.m.ekf_resets, 1);
    assert!(r.m.events.iter().any(|e| e.kind == EventKind::EkfReset));
    // Before the takeover a reset re-latches the hold and is reported, nothing more.
    let mut p = Rig::hovering(ModeConfig::default(), Px4Mode::LOITER);
    let e = p.m.hold_epoch;
    p.m.on_ekf_reset(500 * MS, 0, 1);
    assert!(matches!(p.m.phase, Phase::Priming { .. }) && p.m.hold_epoch > e);
}

fn geometry() -> crate::geometry::Geometry {
    crate::geometry::Geometry::new([0.0, 0.0, 0.0, 300.0, 400.0, 80.0], None, [60.0, 230.0, 10.0], 3.0, 1.0)
}

#[test]
fn off_start_in_a_box_or_below_the_floor_refuses_the_takeover() {
    let cube = WireBox { min: [225.0, 180.0, 0.0], max: [285.0, 240.0, 60.0] };
    let cases: [([f64; 3], crate::geometry::Geometry, RefusalKind); 4] = [
        ([70.0, 230.0, 10.0], geometry(), RefusalKind::OffStart),
        ([224.5, 200.0, 10.0], crate::geometry::Geometry { start: [224.5, 200.0, 10.0], ..geometry() }, RefusalKind::InKeepOut),
        ([60.0, 230.0, 0.5], crate::geometry::Geometry { start: [60.0, 230.0, 0.5], ..geometry() }, RefusalKind::BelowFloor),
        ([60.0, -5.0, 10.0], crate::geometry::Geometry { start: [60.0, -5.0, 10.0], ..geometry() }, RefusalKind::OutOfBounds),
    ];
    for (at, g, want) in cases {
        let mut r = Rig::new(ModeConfig { geometry: g, ..Default::default() });
        r.position = Some(at);
        r.keep_out = vec![cube];
        r.m.on_heartbeat(0, hb(Px4Mode::LOITER, true));
        r.step(0);
        r.answer_params(5 * MS);
        r.m.on_extended_sys_state(5 * MS, LANDED_IN_AIR);
        assert_eq!(r.offboard_requests_in(10 * MS, 5 * S), 0, "{want:?}");
        assert_eq!(r.m.refusal.as_ref().map(|x| x.kind), Some(want), "{:?}", r.m.phase);
    }
    // At the start, clear of the box: taken over.
    let mut ok = Rig::new(ModeConfig { geometry: geometry(), ..Default::default() });
    ok.position = Some([61.0, 231.0, 11.0]);
    ok.keep_out = vec![cube];
    ok.m.on_heartbeat(0, hb(Px4Mode::LOITER, true));
    ok.step(0);
    ok.answer_params(5 * MS);
    ok.m.on_extended_sys_state(5 * MS, LANDED_IN_AIR);
    assert_eq!(ok.offboard_requests_in(10 * MS, 2 * S), 1);
}

#[test]
fn a_tracking_error_for_longer_than_the_ticks_holds() {
    let mut r = Rig::in_offboard();
    // 3 s is the default (3 ticks of 1 s); 9 m off the plan.
    r.tracking_error_m = Some(9.0);
    for k in 0..30 {
        let t = 2 * S + k * 100 * MS;
        r.last_command_ns = Some(t);
        r.m.on_heartbeat(t, hb(Px4Mode::OFFBOARD, true));
        assert!(r.step(t).is_empty(), "at {k}");
        assert!(r.m.following_plan());
    }
    // Back on the plan for a moment: the count starts again.
    r.tracking_error_m = Some(1.0);
    r.step(5 * S);
    r.tracking_error_m = Some(9.0);
    for k in 1..=30 {
        let t = 5 * S + k * 100 * MS;
        r.last_command_ns = Some(t);
        r.m.on_heartbeat(t, hb(Px4Mode::OFFBOARD, true));
        r.step(t);
        assert!(r.m.following_plan(), "at {k}");
    }
    assert_eq!(r.step(8_200 * MS), [Action::SetMode { mode: Px4Mode::LOITER, attempt: 1 }]);
    assert!(matches!(r.m.phase, Phase::Holding { cause: FailsafeKind::TrackingError, .. }));
    assert_eq!(r.m.tracking_error_holds, 1);
    assert!(r.m.failsafes[0].detail.contains("9.0 m from the plan"), "{}", r.m.failsafes[0].detail);
}

#[test]
fn arm_from_the_ground_sets_the_takeoff_altitude_arms_takes_off_then_takes_over() {
    let mut r = Rig::new(ModeConfig { arm: true, takeoff_altitude_m: 10.0, ..Default::default() });
    r.position = Some([0.0, 0.0, 0.0]);
    r.m.on_heartbeat(0, hb(Px4Mode::LOITER, false));
    r.step(0);
    r.answer_params(5 * MS);
    r.m.on_extended_sys_state(5 * MS, LANDED_ON_GROUND);
    assert_eq!(r.step(10 * MS), [Action::ParamSet { name: TAKEOFF_ALT_PARAM, value: 10.0 }], "once the limits are known");
    assert!(!r.m.streaming(20 * MS), "nothing streamed on the ground");
    r.m.on_param_value(30 * MS, TAKEOFF_ALT_PARAM, 10.0);
    assert_eq!(r.step(40 * MS), [Action::Arm { attempt: 1 }]);
    r.m.on_ack(50 * MS, CMD_COMPONENT_ARM_DISARM, MAV_RESULT_ACCEPTED, 1, 191);
    r.m.on_heartbeat(60 * MS, hb(Px4Mode::LOITER, true));
    assert_eq!(r.step(70 * MS), [Action::Takeoff { attempt: 1 }], "right after the arming (COM_DISARM_PRFLT)");
    r.m.on_ack(80 * MS, CMD_NAV_TAKEOFF, MAV_RESULT_ACCEPTED, 1, 191);
    // PX4: AUTO.TAKEOFF, in the air, AUTO.LOITER at the altitude; both changes asked for.
    r.m.on_heartbeat(1_000 * MS, hb(Px4Mode::TAKEOFF, true));
    r.m.on_extended_sys_state(1_200 * MS, LANDED_IN_AIR);
    assert!(r.step(1_300 * MS).is_empty());
    r.position = Some([0.0, 0.0, 10.0]);
    r.m.on_heartbeat(6 * S, hb(Px4Mode::LOITER, true));
    r.step(6 * S);
    assert!(matches!(r.m.phase, Phase::Priming { .. }), "{:?}", r.m.phase);
    assert_eq!(r.offboard_requests_in(6_050 * MS, 7_100 * MS), 1);
    // A pilot's mode during the takeoff would have ended it.
    let mut p = Rig::new(ModeConfig { arm: true, ..Default::default() });
    p.m.on_heartbeat(0, hb(Px4Mode::LOITER, false));
    p.step(0);
    p.answer_params(5 * MS);
    p.m.on_extended_sys_state(5 * MS, LANDED_ON_GROUND);
    p.step(10 * MS);
    p.step(20 * MS);
    p.m.on_param_value(30 * MS, TAKEOFF_ALT_PARAM, 10.0);
    p.step(40 * MS);
    p.m.on_heartbeat(60 * MS, hb(Px4Mode::LOITER, true));
    p.step(70 * MS);
    p.m.on_heartbeat(900 * MS, hb(Px4Mode::POSCTL, true));
    assert!(matches!(p.m.phase, Phase::Refused { kind: RefusalKind::Unrequested, .. }), "{:?}", p.m.phase);
}

#[test]
fn heartbeat_loss_is_a_failsafe_once() {
    let mut r = Rig::new(ModeConfig::default());
    r.position = None;
    r.m.on_heartbeat(0, hb(Px4Mode::LOITER, true));
    assert!(r.m.autopilot_alive(2 * S));
    r.step(3 * S);
    r.step(4 * S);
    assert!(!r.m.autopilot_alive(4 * S));
    assert_eq!(r.m.failsafes.len(), 1);
    assert_eq!(r.m.failsafes[0].kind, FailsafeKind::AutopilotHeartbeatLost);
    r.m.on_heartbeat(5 * S, hb(Px4Mode::LOITER, true));
    assert!(r.m.autopilot_alive(5 * S));
}

#[test]
fn other_messages_of_the_autopilot_keep_it_alive_without_heartbeats() {
    let mut r = Rig::new(ModeConfig::default());
    r.position = None;
    r.m.on_heartbeat(0, hb(Px4Mode::LOITER, true));
    for k in 1..=50 {
        r.m.on_message(k * S / 10);
        r.step(k * S / 10);
    }
    assert!(r.m.autopilot_alive(5 * S));
    assert!(r.m.failsafes.is_empty(), "{:?}", r.m.failsafes);
    r.step(8 * S + 1);
    r.step(9 * S);
    assert!(!r.m.autopilot_alive(9 * S));
    assert_eq!(r.m.failsafes.len(), 1);
    assert!(r.m.failsafes[0].detail.contains("nothing from the autopilot"), "{}", r.m.failsafes[0].detail);
}

#[test]
fn arm_never_launches_without_the_limits() {
    let mut r = Rig::new(ModeConfig { arm: true, ..Default::default() });
    r.position = Some([0.0, 0.0, 0.0]);
    r.m.on_heartbeat(0, hb(Px4Mode::LOITER, false));
    r.m.on_extended_sys_state(0, LANDED_ON_GROUND);
    let mut sent = Vec::new();
    for k in 0..80 {
        r.m.on_heartbeat(k * 100 * MS, hb(Px4Mode::LOITER, false));
        sent.extend(r.step(k * 100 * MS).into_iter().filter(|a| !matches!(a, Action::ParamRead { .. })));
    }
    assert!(sent.is_empty(), "no PARAM_SET, no arming, no takeoff: {sent:?}");
    assert!(matches!(r.m.phase, Phase::Refused { kind: RefusalKind::LimitsUnreadable, .. }), "{:?}", r.m.phase);
}
