//! The setpoint thread: streams SET_POSITION_TARGET_LOCAL_NED at `--setpoint-hz` on an absolute
//! schedule of its own (a late or dead planner never starves it), plus one extra setpoint right
//! after a new command arrives; runs the mode machine and sends its requests, the 1 Hz HEARTBEAT
//! and the SET_MESSAGE_INTERVAL requests.

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use interfaces::{monotonic_ns, CommandSample, Phase, PlannerStatus, StateSample, WireBox};
use mavlink::dialects::common::{self as mav, MavMessage};
use mavlink::MavHeader;

use runtime::run_report::Histogram;

use crate::brake::Brake;
use crate::frames::{vec_enu_to_ned, yaw_enu_to_ned, Origin};
use crate::framing::encode;
use crate::geometry::Geometry;
use crate::interp::{along_plan, Kinematic};
use crate::limits::VERTICAL_BRAKE_MPS2;
use crate::link::LinkTx;
use crate::mode::{Action, Inputs};
use crate::px4_modes::Px4Mode;
use crate::report::StreamStats;
use crate::shared::{Shared, State};

/// Braking deceleration of a hold without known limits [m/s^2] (never streamed in practice:
/// the takeover waits for the limits).
const FALLBACK_BRAKE_MPS2: f64 = 2.0;

#[derive(Clone, Copy, Debug)]
pub struct StreamConfig {
    pub period_ns: u64,
    /// Seconds between two entries of a plan (the planner's dT = one tick in real time).
    pub plan_dt_s: f64,
    /// A state's deadline after its timestamp.
    pub deadline_offset_ns: u64,
    pub origin: Origin,
    /// Setpoints are clamped into it.
    pub geometry: Geometry,
    /// Our own (system, component); system `None`: the autopilot's.
    pub sysid: Option<u32>,
    pub compid: u8,
    /// ODOMETRY / LOCAL_POSITION_NED rate asked for [Hz].
    pub state_hz: f64,
}

/// What the thread measured.
#[derive(Default)]
pub struct StreamResult {
    pub stats: StreamStats,
    /// Command publication -> the first setpoint carrying it [us].
    pub latency: Histogram,
    pub commands_flown: u64,
    pub deadline_holds: u64,
    pub setpoints_clamped: u64,
    pub feed_forward_clamped: u64,
    pub plan_starts_replaced: u64,
    pub largest_tracking_error_m: f64,
}

/// The setpoint chosen for one send, in ENU.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chosen {
    pub kinematic: Kinematic,
    pub yaw: f64,
    /// The command it comes from (sequence, publication time), or `None` for a hold.
    pub command: Option<(u64, u64)>,
}

/// The plan to fly now, if any: the command answering the latest state, or (until that state's
/// deadline) the one answering the state before it.
pub fn plan_to_fly<'a>(
    now: u64,
    latest: Option<&StateSample>,
    command: Option<&'a CommandSample>,
    deadline_offset_ns: u64,
) -> Result<&'a CommandSample, bool> {
    // Err(true): a hold because the latest state had no answer by its deadline.
    let (Some(latest), Some(c)) = (latest, command) else {
        return Err(latest.is_some_and(|s| now >= s.monotonic_ns + deadline_offset_ns));
    };
    let late = now >= latest.monotonic_ns + deadline_offset_ns;
    let answers_latest = c.state_sequence == latest.sequence;
    let answers_previous = c.state_sequence + 1 == latest.sequence && !late;
    if !(answers_latest || answers_previous) {
        return Err(late);
    }
    let holding = c.phase == Phase::Hold as u32 || c.phase == Phase::Done as u32 || c.status == PlannerStatus::Hold as u32;
    if holding || c.horizon == 0 {
        return Err(false);
    }
    Ok(c)
}

/// ENU yaw looking at the nearest object (at the closest point of its box), else `held`.
pub fn yaw_towards_objects(position: [f64; 3], objects: &[WireBox], held: f64) -> f64 {
    let mut best: Option<(f64, [f64; 2])> = None;
    for b in objects {
        let cx = position[0].clamp(b.min[0], b.max[0]);
        let cy = position[1].clamp(b.min[1], b.max[1]);
        let d = ((cx - position[0]).powi(2) + (cy - position[1]).powi(2)).sqrt();
        if best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, [cx - position[0], cy - position[1]]));
        }
    }
    match best {
        Some((d, dir)) if d > 0.5 => dir[1].atan2(dir[0]),
        _ => held,
    }
}

pub struct Streamer {
    cfg: StreamConfig,
    tx: LinkTx,
    shared: Arc<Shared>,
    t0_ns: u64,
    /// The hold: a braking ramp latched from the vehicle's state when the hold began, for the
    /// machine's hold epoch it was latched in.
    hold: Option<(Brake, f64, u64)>,
    held_yaw: Option<f64>,
    last_flown: Option<u64>,
    /// When the plan began to be followed (commands published before wait for OFFBOARD, and their
    /// latency says nothing about the bridge).
    following_since_ns: Option<u64>,
    last_counted_hold: Option<u64>,
    /// The command whose plan start was last replaced (each counted once).
    last_replaced_start: Option<u64>,
    next_heartbeat_ns: u64,
    interval_requests_left: u32,
    next_interval_ns: u64,
    /// MAVLink packet sequence of our frames (every frame of the bridge is sent from here).
    seq: u8,
    stop_seen: bool,
    result: StreamResult,
}

impl Streamer {
    pub fn new(cfg: StreamConfig, tx: LinkTx, shared: Arc<Shared>) -> Self {
        let t0_ns = monotonic_ns();
        Self {
            cfg,
            tx,
            shared,
            t0_ns,
            hold: None,
            held_yaw: None,
            last_flown: None,
            following_since_ns: None,
            last_counted_hold: None,
            last_replaced_start: None,
            next_heartbeat_ns: 0,
            interval_requests_left: 3,
            next_interval_ns: 0,
            seq: 0,
            stop_seen: false,
            result: StreamResult::default(),
        }
    }

    /// Streams until the mode machine's hand-back is over (then sets `shared.stop` for the other
    /// threads) or `shared.stop`; returns what it measured.
    pub fn run(mut self) -> StreamResult {
        let period = self.cfg.period_ns;
        let mut next = monotonic_ns() + period;
        let mut actions: Vec<Action> = Vec::with_capacity(8);
        let mut frames: Vec<Vec<u8>> = Vec::with_capacity(12);
        let mut log: Vec<String> = Vec::with_capacity(16);
        loop {
            let shared = self.shared.clone();
            let mut st = shared.lock();
            // Sleep until the next slot, a new command, the stop request or the stop.
            loop {
                if shared.stop.load(Ordering::Relaxed) {
                    return self.result;
                }
                let now = monotonic_ns();
                // The stop request wakes the thread once (the hand-back begins at once).
                let stop_new = shared.stop_requested.load(Ordering::Relaxed) && !self.stop_seen;
                if now >= next || st.command_new || stop_new {
                    self.stop_seen |= stop_new;
                    break;
                }
                st = shared.wake.wait_timeout(st, Duration::from_nanos(next - now)).unwrap_or_else(|e| e.into_inner()).0;
            }
            let now = monotonic_ns();
            let scheduled = now >= next;
            let immediate = std::mem::take(&mut st.command_new);
            frames.clear();
            actions.clear();
            let mut carried: Option<(u64, u64)> = None;
            // The boxes are lent to the machine, which lives in the same state (no copy).
            let keep_out = std::mem::take(&mut st.keep_out);
            let inputs = Inputs {
                position: st.vehicle.map(|v| v.position),
                keep_out: &keep_out,
                last_command_ns: st.last_command_ns,
                plan_done: st.plan_done,
                stop_requested: shared.stop_requested.load(Ordering::Relaxed),
                tracking_error_m: st.tracking_error_m,
                limits_published: st.limits_published,
            };
            st.machine.step(now, &inputs, &mut actions);
            st.keep_out = keep_out;
            let mut streamed = false;
            if let Some((sys, comp)) = st.autopilot {
                let (system_id, component_id) = (self.cfg.sysid.unwrap_or(sys), self.cfg.compid);
                let header = move |seq: &mut u8| {
                    *seq = seq.wrapping_add(1);
                    MavHeader { system_id, component_id, sequence: *seq }
                };
                // The setpoint first (its latency is measured at the end of the sends).
                // An immediate send is only worth it for a command that is flown.
                let stream_now = st.machine.streaming(now) && (scheduled || (immediate && st.machine.following_plan()));
                if stream_now {
                    let chosen = self.choose(&mut st, now);
                    carried = chosen.command;
                    let boot_ms = ((now - self.t0_ns) / 1_000_000) as u32;
                    let m = self.setpoint_message(&chosen, sys as u8, comp, boot_ms);
                    frames.push(encode(header(&mut self.seq), &m));
                }
                for a in &actions {
                    frames.push(encode(header(&mut self.seq), &command_for(*a, sys as u8, comp)));
                }
                if now >= self.next_heartbeat_ns {
                    self.next_heartbeat_ns = now + 1_000_000_000;
                    frames.push(encode(header(&mut self.seq), &own_heartbeat()));
                }
                if self.interval_requests_left > 0 && now >= self.next_interval_ns {
                    self.interval_requests_left -= 1;
                    self.next_interval_ns = now + 1_000_000_000;
                    let us = (1e6 / self.cfg.state_hz) as f32;
                    // ODOMETRY, LOCAL_POSITION_NED, and EXTENDED_SYS_STATE (2 Hz) for the landed state.
                    for (id, interval_us) in [(331u32, us), (32, us), (245, 500_000.0)] {
                        frames.push(encode(header(&mut self.seq), &set_message_interval(sys as u8, comp, id, interval_us)));
                    }
                }
                if stream_now && !scheduled {
                    self.result.stats.immediate += 1;
                }
                streamed = stream_now;
            }
            let finished = st.machine.finished;
            log.extend(st.machine.take_log());
            drop(st);
            // Outside the lock: the sends and the log.
            let mut ok = true;
            for f in &frames {
                if let Err(e) = self.tx.send(f) {
                    ok = false;
                    if self.result.stats.send_errors < 10 {
                        eprintln!("[px4_bridge] send error: {e}");
                    }
                }
            }
            let sent_ns = monotonic_ns();
            for line in log.drain(..) {
                eprintln!("{line}");
            }
            if streamed {
                if ok {
                    self.result.stats.record(sent_ns);
                } else {
                    self.result.stats.send_errors += 1;
                }
                if let Some((seq, published_ns)) = carried {
                    if self.last_flown != Some(seq) {
                        self.last_flown = Some(seq);
                        self.result.commands_flown += 1;
                        if self.following_since_ns.is_some_and(|t| published_ns >= t) {
                            self.result.latency.record(sent_ns.saturating_sub(published_ns) as f64 * 1e-3);
                        }
                    }
                }
            }
            if finished {
                shared.stop.store(true, Ordering::Relaxed);
                shared.wake.notify_all();
                return self.result;
            }
            if scheduled {
                next += period;
                if next <= monotonic_ns() {
                    // Fell behind (a stalled core): restart the schedule from now.
                    next = monotonic_ns() + period;
                }
            }
        }
    }

    /// The setpoint for now: along the plan when there is one to fly (its feed-forward within
    /// the vehicle's limits), else the braking hold; clamped into the bounds and above the floor.
    fn choose(&mut self, st: &mut State, now: u64) -> Chosen {
        let vehicle = st.vehicle;
        let limits = st.machine.limits;
        let yaw_now = vehicle.and_then(|v| v.yaw);
        let held_yaw = *self.held_yaw.get_or_insert(yaw_now.unwrap_or(0.0));
        st.tracking_error_m = None;
        let mut chosen = None;
        if st.machine.following_plan() {
            self.following_since_ns.get_or_insert(now);
            let latest = st.published.back().copied();
            let command = st.command.as_ref().map(|(c, _)| c);
            match plan_to_fly(now, latest.as_ref(), command, self.cfg.deadline_offset_ns) {
                Ok(c) => {
                    if let Some(s) = st.published_state(c.state_sequence).copied() {
                        let n = c.horizon as usize;
                        let tau = now.saturating_sub(c.state_monotonic_ns) as f64 * 1e-9;
                        let (p0, v0) = plan_start(c, &s);
                        if p0 != c.start_position && self.last_replaced_start != Some(c.sequence) {
                            self.last_replaced_start = Some(c.sequence);
                            self.result.plan_starts_replaced += 1;
                        }
                        let mut k = along_plan(p0, v0, &c.planned_positions[..n], &c.planned_velocities[..n], self.cfg.plan_dt_s, tau);
                        if limits.is_some_and(|l| l.clamp_feed_forward(&mut k)) {
                            self.result.feed_forward_clamped += 1;
                        }
                        let yaw = yaw_towards_objects(k.position, &st.objects, held_yaw);
                        self.hold = None;
                        self.held_yaw = Some(yaw);
                        chosen = Some(Chosen { kinematic: k, yaw, command: Some((c.sequence, c.monotonic_ns)) });
                    }
                }
                Err(true) => {
                    let seq = latest.map(|s| s.sequence);
                    if self.last_counted_hold != seq {
                        self.last_counted_hold = seq;
                        self.result.deadline_holds += 1;
                    }
                }
                Err(false) => {}
            }
        }
        let mut c = chosen.unwrap_or_else(|| {
            // A hold: braking from the vehicle's state when it began (latched, so that the hold
            // does not drift with the vehicle), re-latched when the machine asks (an EKF reset).
            let epoch = st.machine.hold_epoch;
            if self.hold.is_none_or(|(_, _, e)| e != epoch) {
                let (p, v) = vehicle.map_or(([0.0; 3], [0.0; 3]), |v| (v.position, v.velocity));
                let a_h = limits.map_or(FALLBACK_BRAKE_MPS2, |l| l.brake_decel());
                let a_v = a_h.min(VERTICAL_BRAKE_MPS2);
                self.hold = Some((Brake::new(p, v, now, a_h, a_v), held_yaw, epoch));
            }
            let (brake, yaw, _) = self.hold.expect("latched above");
            Chosen { kinematic: brake.at(now), yaw, command: None }
        });
        if self.cfg.geometry.clamp(&mut c.kinematic.position) {
            self.result.setpoints_clamped += 1;
        }
        if c.command.is_some() {
            if let Some(v) = vehicle {
                let e = (0..3).map(|i| (v.position[i] - c.kinematic.position[i]).powi(2)).sum::<f64>().sqrt();
                st.tracking_error_m = Some(e);
                self.result.largest_tracking_error_m = self.result.largest_tracking_error_m.max(e);
            }
        }
        c
    }

    fn setpoint_message(&self, c: &Chosen, target_system: u8, target_component: u8, time_boot_ms: u32) -> MavMessage {
        let p = self.cfg.origin.enu_to_ned(c.kinematic.position);
        let v = vec_enu_to_ned(c.kinematic.velocity);
        let a = vec_enu_to_ned(c.kinematic.acceleration);
        MavMessage::SET_POSITION_TARGET_LOCAL_NED(mav::SET_POSITION_TARGET_LOCAL_NED_DATA {
            time_boot_ms,
            x: p[0] as f32,
            y: p[1] as f32,
            z: p[2] as f32,
            vx: v[0] as f32,
            vy: v[1] as f32,
            vz: v[2] as f32,
            afx: a[0] as f32,
            afy: a[1] as f32,
            afz: a[2] as f32,
            yaw: yaw_enu_to_ned(c.yaw) as f32,
            yaw_rate: 0.0,
            // Position, velocity, acceleration (not force) and yaw are used; the yaw rate is not.
            type_mask: SETPOINT_TYPE_MASK,
            target_system,
            target_component,
            coordinate_frame: mav::MavFrame::MAV_FRAME_LOCAL_NED,
        })
    }
}

/// Where the first step of `c`'s plan starts: the plan's own start (the planner's estimate of the
/// answered state, or its reference), so that consecutive commands give one continuous setpoint
/// path that PX4's position controller pulls the vehicle back onto; restarting each command at the
/// vehicle's own position would forgive every tracking error. A start farther than
/// [`MAX_PLAN_START_OFFSET_M`] from the answered state `s` is not believed (a producer that left
/// it unset): the plan is flown from `s`.
pub fn plan_start(c: &CommandSample, s: &StateSample) -> ([f64; 3], [f64; 3]) {
    let off = (0..3).map(|i| (c.start_position[i] - s.position[i]).powi(2)).sum::<f64>().sqrt();
    if off <= MAX_PLAN_START_OFFSET_M {
        (c.start_position, c.start_velocity)
    } else {
        (s.position, s.velocity)
    }
}

/// The farthest a plan's start may be from the state it answers [m]: the planner re-plans from its
/// reference only within `--replan-from-reference` metres of its estimate (3 m for a PX4 vehicle),
/// and its filter moves the estimate by centimetres.
pub const MAX_PLAN_START_OFFSET_M: f64 = 10.0;

/// Position + velocity + acceleration + yaw; yaw rate ignored (bit 11, 2048).
pub const SETPOINT_TYPE_MASK: mav::PositionTargetTypemask = mav::PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE;

pub fn own_heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(mav::HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: mav::MavType::MAV_TYPE_ONBOARD_CONTROLLER,
        autopilot: mav::MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: mav::MavModeFlag::empty(),
        system_status: mav::MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

fn command_long(target_system: u8, target_component: u8, command: mav::MavCmd, params: [f32; 7], confirmation: u8) -> MavMessage {
    MavMessage::COMMAND_LONG(mav::COMMAND_LONG_DATA {
        param1: params[0],
        param2: params[1],
        param3: params[2],
        param4: params[3],
        param5: params[4],
        param6: params[5],
        param7: params[6],
        command,
        target_system,
        target_component,
        confirmation,
    })
}

pub fn set_message_interval(target_system: u8, target_component: u8, message_id: u32, interval_us: f32) -> MavMessage {
    command_long(
        target_system,
        target_component,
        mav::MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
        [message_id as f32, interval_us, 0.0, 0.0, 0.0, 0.0, 0.0],
        0,
    )
}

/// DO_SET_MODE with PX4's custom main and sub mode.
pub fn set_mode(target_system: u8, target_component: u8, mode: Px4Mode, attempt: u32) -> MavMessage {
    let base = mav::MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.bits() as f32;
    command_long(
        target_system,
        target_component,
        mav::MavCmd::MAV_CMD_DO_SET_MODE,
        [base, mode.main as f32, mode.sub as f32, 0.0, 0.0, 0.0, 0.0],
        attempt.saturating_sub(1).min(255) as u8,
    )
}

fn command_for(a: Action, target_system: u8, target_component: u8) -> MavMessage {
    match a {
        Action::SetMode { mode, attempt } => set_mode(target_system, target_component, mode, attempt),
        Action::Arm { attempt } => command_long(
            target_system,
            target_component,
            mav::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            attempt.saturating_sub(1).min(255) as u8,
        ),
        // Every parameter NaN, as MAVSDK's `takeoff_async_px4` sends it (its unset params are
        // NaN): PX4 climbs to MIS_TAKEOFF_ALT above home, keeps its heading and position.
        Action::Takeoff { attempt } => command_long(
            target_system,
            target_component,
            mav::MavCmd::MAV_CMD_NAV_TAKEOFF,
            [f32::NAN; 7],
            attempt.saturating_sub(1).min(255) as u8,
        ),
        Action::ParamRead { name } => crate::params::request_read(target_system, target_component, name),
        Action::ParamSet { name, value } => crate::params::set_real(target_system, target_component, name, value),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use interfaces::LAYOUT_VERSION;

    fn state(seq: u64, ns: u64) -> StateSample {
        StateSample { layout_version: LAYOUT_VERSION, valid: 1, sequence: seq, monotonic_ns: ns, ..Default::default() }
    }

    fn cmd(state_seq: u64) -> CommandSample {
        CommandSample { state_sequence: state_seq, phase: Phase::Search as u32, status: 0, horizon: 3, ..Default::default() }
    }

    #[test]
    fn the_plan_for_the_latest_state_is_flown_and_the_previous_one_until_the_deadline() {
        let off = 80;
        let s = state(5, 1000);
        assert!(plan_to_fly(1010, Some(&s), Some(&cmd(5)), off).is_ok());
        assert!(plan_to_fly(1010, Some(&s), Some(&cmd(4)), off).is_ok(), "before the deadline");
        assert_eq!(plan_to_fly(1080, Some(&s), Some(&cmd(4)), off).err(), Some(true), "deadline passed: hold");
        assert_eq!(plan_to_fly(1010, Some(&s), Some(&cmd(3)), off).err(), Some(false));
        assert_eq!(plan_to_fly(1090, Some(&s), None, off).err(), Some(true));
        let mut hold = cmd(5);
        hold.status = PlannerStatus::Hold as u32;
        assert_eq!(plan_to_fly(1010, Some(&s), Some(&hold), off).err(), Some(false));
    }

    #[test]
    fn a_plan_is_flown_from_its_own_start_unless_that_is_far_from_the_answered_state() {
        // Re-planned from the reference: the plan starts 1.5 m from where the vehicle is measured,
        // and the first setpoint is the plan's start, not the vehicle.
        let s = StateSample { position: [10.0, 0.0, 5.0], velocity: [4.0, 0.0, 0.0], ..state(7, 1) };
        let c = CommandSample { start_position: [10.0, 1.5, 5.0], start_velocity: [4.0, 0.2, 0.0], ..cmd(7) };
        assert_eq!(plan_start(&c, &s), ([10.0, 1.5, 5.0], [4.0, 0.2, 0.0]));
        // A start left at the origin (a producer that did not set it) is not believed.
        let unset = CommandSample { start_position: [0.0; 3], start_velocity: [0.0; 3], ..cmd(7) };
        assert_eq!(plan_start(&unset, &s), (s.position, s.velocity));
    }

    #[test]
    fn yaw_looks_at_the_nearest_face() {
        let b = WireBox { min: [10.0, -5.0, 0.0], max: [20.0, 5.0, 10.0] };
        // West of the box: look east (ENU yaw 0).
        assert!(yaw_towards_objects([0.0, 0.0, 5.0], &[b], 1.0).abs() < 1e-12);
        // North of it: look south (-pi/2).
        assert!((yaw_towards_objects([15.0, 20.0, 5.0], &[b], 1.0) + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // No map: the held yaw.
        assert_eq!(yaw_towards_objects([0.0; 3], &[], 1.25), 1.25);
    }
}
