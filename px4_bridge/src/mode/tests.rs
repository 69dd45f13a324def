//! The mode machine's transitions, each driven by heartbeats, acks and the clock.

use super::*;
use crate::px4_modes::Px4Mode;

const S: u64 = 1_000_000_000;
const MS: u64 = 1_000_000;

fn machine(arm: bool) -> ModeMachine {
    ModeMachine::new(ModeConfig { arm, ..Default::default() }, 0)
}

#[test]
fn primes_one_second_then_asks_and_follows_on_ack() {
    let mut m = machine(false);
    assert_eq!(m.step(10 * MS, true, None), None, "no heartbeat yet");
    assert!(!m.streaming());
    m.on_heartbeat(100 * MS, Px4Mode::LOITER.custom_mode(), true);
    assert_eq!(m.step(100 * MS, false, None), None, "no position yet");
    assert_eq!(m.step(150 * MS, true, None), None);
    assert!(m.streaming() && !m.following_plan());
    assert_eq!(m.step(1_100 * MS, true, None), None, "less than 1 s of priming");
    assert_eq!(m.step(1_150 * MS, true, None), Some(Action::SetMode { mode: Px4Mode::OFFBOARD, attempt: 1 }));
    m.on_ack(1_160 * MS, CMD_DO_SET_MODE, MAV_RESULT_ACCEPTED);
    assert!(m.following_plan());
    assert_eq!(m.offboard_ack_ns, Some(1_160 * MS));
    // A heartbeat sent before the switch still shows LOITER: within the grace, not a release.
    m.on_heartbeat(1_200 * MS, Px4Mode::LOITER.custom_mode(), true);
    assert!(m.following_plan());
    m.on_heartbeat(2_100 * MS, Px4Mode::OFFBOARD.custom_mode(), true);
    assert_eq!(m.phase, Phase::Offboard { since_ns: 1_160 * MS, confirmed: true });
    assert_eq!(m.offboard_heartbeat_ns, Some(2_100 * MS));
}

#[test]
fn refusals_are_retried_up_to_the_limit() {
    let mut m = machine(false);
    m.on_heartbeat(0, Px4Mode::LOITER.custom_mode(), true);
    m.step(0, true, None);
    let mut t = S;
    let mut asks = 0;
    for _ in 0..20 {
        if let Some(Action::SetMode { .. }) = m.step(t, true, None) {
            asks += 1;
            m.on_ack(t + MS, CMD_DO_SET_MODE, 1);
        }
        m.on_heartbeat(t, Px4Mode::LOITER.custom_mode(), true);
        t += 400 * MS;
    }
    assert_eq!(asks, 5);
    assert!(matches!(m.phase, Phase::GaveUp { .. }));
    assert!(!m.streaming());
    assert_eq!(m.failsafes.len(), 1);
}

#[test]
fn unanswered_requests_are_resent_after_the_ack_timeout() {
    let mut m = machine(false);
    m.on_heartbeat(0, Px4Mode::LOITER.custom_mode(), true);
    m.step(0, true, None);
    assert!(matches!(m.step(S, true, None), Some(Action::SetMode { attempt: 1, .. })));
    assert_eq!(m.step(S + 500 * MS, true, None), None);
    assert!(matches!(m.step(2 * S, true, None), Some(Action::SetMode { attempt: 2, .. })));
}

#[test]
fn the_pilot_takes_over_and_the_bridge_never_asks_again() {
    let mut m = machine(false);
    m.on_heartbeat(0, Px4Mode::LOITER.custom_mode(), true);
    m.step(0, true, None);
    m.step(S, true, None);
    m.on_heartbeat(S + 10 * MS, Px4Mode::OFFBOARD.custom_mode(), true);
    assert!(m.following_plan());
    m.on_heartbeat(5 * S, Px4Mode::POSCTL.custom_mode(), true);
    assert!(matches!(m.phase, Phase::Released { .. }));
    assert!(!m.streaming());
    // Even if the vehicle shows OFFBOARD again later (someone else), nothing is asked.
    for k in 0..50 {
        assert_eq!(m.step(5 * S + k * 100 * MS, true, Some(5 * S)), None);
    }
    assert_eq!(m.offboard_requests, 1);
    assert_eq!(m.mode_changes.len(), 3);
}

#[test]
fn planner_silence_asks_for_loiter_then_releases() {
    let mut m = machine(false);
    m.on_heartbeat(0, Px4Mode::LOITER.custom_mode(), true);
    m.step(0, true, None);
    m.step(S, true, None);
    m.on_ack(S, CMD_DO_SET_MODE, MAV_RESULT_ACCEPTED);
    // Commands until 4 s, then silence.
    for k in 0..40 {
        m.on_heartbeat(S + k * 100 * MS, Px4Mode::OFFBOARD.custom_mode(), true);
        assert_eq!(m.step(S + k * 100 * MS, true, Some(S + k * 100 * MS)), None);
    }
    let last = S + 39 * 100 * MS;
    m.on_heartbeat(last + 2_000 * MS, Px4Mode::OFFBOARD.custom_mode(), true);
    assert_eq!(m.step(last + 2_900 * MS, true, Some(last)), None);
    assert_eq!(m.step(last + 3_000 * MS, true, Some(last)), Some(Action::SetMode { mode: Px4Mode::LOITER, attempt: 1 }));
    assert!(m.streaming() && !m.following_plan());
    assert_eq!(m.failsafes[0].kind, "planner_loss");
    m.on_heartbeat(last + 3_500 * MS, Px4Mode::LOITER.custom_mode(), true);
    assert!(matches!(m.phase, Phase::Released { .. }));
}

#[test]
fn never_a_planner_counts_from_the_offboard_entry() {
    let mut m = machine(false);
    m.on_heartbeat(0, Px4Mode::LOITER.custom_mode(), true);
    m.step(0, true, None);
    m.step(S, true, None);
    m.on_ack(S, CMD_DO_SET_MODE, MAV_RESULT_ACCEPTED);
    m.on_heartbeat(S, Px4Mode::OFFBOARD.custom_mode(), true);
    assert_eq!(m.step(3 * S, true, None), None);
    assert!(matches!(m.step(4 * S, true, None), Some(Action::SetMode { mode: Px4Mode::LOITER, .. })));
}

#[test]
fn disarmed_waits_for_the_operator_unless_asked_to_arm() {
    let mut m = machine(false);
    m.on_heartbeat(0, Px4Mode::LOITER.custom_mode(), false);
    m.step(0, true, None);
    for k in 1..30 {
        m.on_heartbeat(k * 100 * MS, Px4Mode::LOITER.custom_mode(), false);
        assert_eq!(m.step(k * 100 * MS, true, None), None);
    }
    m.on_heartbeat(3 * S, Px4Mode::LOITER.custom_mode(), true);
    assert!(matches!(m.step(3 * S, true, None), Some(Action::SetMode { .. })));

    let mut m = machine(true);
    m.on_heartbeat(0, Px4Mode::LOITER.custom_mode(), false);
    m.step(0, true, None);
    assert_eq!(m.step(S, true, None), Some(Action::Arm { attempt: 1 }));
    m.on_ack(S + MS, CMD_COMPONENT_ARM_DISARM, MAV_RESULT_ACCEPTED);
    assert!(matches!(m.step(S + 2 * MS, true, None), Some(Action::SetMode { .. })));
}

#[test]
fn heartbeat_loss_is_a_failsafe_once() {
    let mut m = machine(false);
    m.on_heartbeat(0, Px4Mode::LOITER.custom_mode(), true);
    assert!(m.autopilot_alive(2 * S));
    m.step(3 * S, true, None);
    m.step(4 * S, true, None);
    assert!(!m.autopilot_alive(4 * S));
    assert_eq!(m.failsafes.len(), 1);
    assert_eq!(m.failsafes[0].kind, "autopilot_heartbeat_lost");
    m.on_heartbeat(5 * S, Px4Mode::LOITER.custom_mode(), true);
    assert!(m.autopilot_alive(5 * S));
}

#[test]
fn other_messages_of_the_autopilot_keep_it_alive_without_heartbeats() {
    let mut m = machine(false);
    m.on_heartbeat(0, Px4Mode::LOITER.custom_mode(), true);
    // HEARTBEATs lost on the link, ODOMETRY still arriving: no failsafe.
    for k in 1..=50 {
        m.on_message(k * S / 10);
        m.step(k * S / 10, true, None);
    }
    assert!(m.autopilot_alive(5 * S));
    assert!(m.failsafes.is_empty(), "{:?}", m.failsafes);
    // Then nothing at all for the loss time: the failsafe, once.
    m.step(8 * S + 1, true, None);
    m.step(9 * S, true, None);
    assert!(!m.autopilot_alive(9 * S));
    assert_eq!(m.failsafes.len(), 1);
    assert!(m.failsafes[0].detail.contains("nothing from the autopilot"), "{}", m.failsafes[0].detail);
}
