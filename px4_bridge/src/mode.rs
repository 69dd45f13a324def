//! The bridge's mode state machine: a plain struct driven by the caller's clock (`now_ns`), so
//! every rule is tested without a vehicle. It does no I/O: what it has to say is queued
//! ([`ModeMachine::take_log`]) and printed by the caller after it let go of the shared lock, and
//! what it has to send is returned as [`Action`]s.
//!
//! ```text
//! WaitAutopilot --HEARTBEAT (PX4)--> Preparing: read the limits (PARAM_REQUEST_READ), wait for a
//!     position and EXTENDED_SYS_STATE; a non-PX4 autopilot is refused
//! Preparing --armed, IN_AIR, an allowed start mode--> Priming (hold setpoints streamed)
//!           --on the ground, --arm--> SettingTakeoffAltitude (PARAM_SET MIS_TAKEOFF_ALT)
//!               --> Arming --> TakingOff (NAV_TAKEOFF) --AUTO.LOITER in the air--> Priming
//!           --anything else--> Refused (the reason logged and reported)
//! Priming --prime time, the geometry checked--> Requesting (DO_SET_MODE OFFBOARD, retried)
//! Requesting --ACK accepted / HEARTBEAT OFFBOARD--> Offboard (the plan flown)
//! Offboard --planner silent / tracking error / EKF reset--> Holding (brake, AUTO.LOITER)
//! any --the planner's Done, SIGINT / SIGTERM--> HandingBack (AUTO.LOITER, the hold streamed until
//!     a HEARTBEAT shows the vehicle out of OFFBOARD or the hand-back timeout) --> HandedBack
//! any --a mode change or a disarm the bridge did not ask for--> Released / Refused, for good
//! ```
//! The pilot's word is final: once the vehicle did something the bridge did not ask for, the
//! bridge never asks for OFFBOARD again, and streams only while the vehicle may still be in
//! OFFBOARD (PX4 switches on DO_SET_MODE, so an unanswered request may still take effect).

use interfaces::WireBox;
use runtime::run_report::bridge::{
    Event, EventKind, Failsafe, FailsafeKind, FinalPhase, Handback, HandbackCause, HandbackOutcome, RefusalKind, TakeoverRefusal,
};

use crate::geometry::{Geometry, Violation};
use crate::limits::{VehicleLimits, PARAMS};
use crate::px4_modes::Px4Mode;

pub const MAV_RESULT_ACCEPTED: u8 = 0;
pub const MAV_RESULT_IN_PROGRESS: u8 = 5;
pub const CMD_NAV_TAKEOFF: u16 = 22;
pub const CMD_DO_SET_MODE: u16 = 176;
pub const CMD_COMPONENT_ARM_DISARM: u16 = 400;
/// EXTENDED_SYS_STATE `landed_state` (MAV_LANDED_STATE).
pub const LANDED_UNDEFINED: u8 = 0;
pub const LANDED_ON_GROUND: u8 = 1;
pub const LANDED_IN_AIR: u8 = 2;
/// PX4's takeoff altitude above home for MAV_CMD_NAV_TAKEOFF without an altitude (MAVSDK's
/// `set_takeoff_altitude` sets the same parameter for PX4).
pub const TAKEOFF_ALT_PARAM: &str = "MIS_TAKEOFF_ALT";

const S: u64 = 1_000_000_000;

#[derive(Clone, Debug)]
pub struct ModeConfig {
    /// Hold setpoints streamed before OFFBOARD is asked for (PX4 refuses OFFBOARD without a
    /// stream: `COM_OF_LOSS_T`, "more than 2 Hz" in the offboard docs).
    pub prime_ns: u64,
    /// Wait for a COMMAND_ACK before resending.
    pub ack_timeout_ns: u64,
    /// Wait after a refusal before asking again.
    pub retry_delay_ns: u64,
    /// Requests per goal (OFFBOARD, arming, takeoff, LOITER in a hold) before giving up.
    pub max_attempts: u32,
    /// Arm and take off from the ground (`--arm`); otherwise the vehicle must already hover.
    pub arm: bool,
    /// No command for this long in OFFBOARD: hold, ask for AUTO.LOITER.
    pub planner_loss_ns: u64,
    /// After a DO_SET_MODE, HEARTBEATs may still show the old mode this long (PX4's HEARTBEAT is
    /// 1 Hz), and the vehicle may switch this long after an unanswered request.
    pub confirm_grace_ns: u64,
    /// Nothing from the autopilot for this long: it is lost.
    pub heartbeat_loss_ns: u64,
    /// Modes the takeover may start from (`--takeover-from`).
    pub takeover_from: Vec<Px4Mode>,
    /// The hand-back streams the hold at most this long.
    pub handback_timeout_ns: u64,
    /// Parameter requests are resent this often, and given up on after the timeout.
    pub param_retry_ns: u64,
    pub param_timeout_ns: u64,
    /// `--assume-limits`: flown when the parameters cannot be read.
    pub assumed_limits: Option<VehicleLimits>,
    /// No EXTENDED_SYS_STATE this long after the first HEARTBEAT: the landed state is unknown.
    pub landed_state_timeout_ns: u64,
    /// With `--arm`: MIS_TAKEOFF_ALT, the start's height above the origin [m].
    pub takeoff_altitude_m: f64,
    /// With `--arm`: AUTO.LOITER in the air this long after the takeoff command, or give up.
    pub takeoff_timeout_ns: u64,
    pub geometry: Geometry,
    /// The vehicle this far from the setpoint [m] for longer than `tracking_error_ns`: hold.
    pub max_tracking_error_m: f64,
    pub tracking_error_ns: u64,
    /// Our MAVLink ids (system `None`: the autopilot's): a COMMAND_ACK for anyone else is not ours.
    pub own_sysid: Option<u8>,
    pub own_compid: u8,
}

impl Default for ModeConfig {
    fn default() -> Self {
        Self {
            prime_ns: S,
            ack_timeout_ns: S,
            retry_delay_ns: 300_000_000,
            max_attempts: 5,
            arm: false,
            planner_loss_ns: 3 * S,
            confirm_grace_ns: 2_500_000_000,
            heartbeat_loss_ns: 3 * S,
            takeover_from: vec![Px4Mode::LOITER],
            handback_timeout_ns: 5 * S,
            param_retry_ns: S,
            param_timeout_ns: 5 * S,
            assumed_limits: None,
            landed_state_timeout_ns: 5 * S,
            takeoff_altitude_m: 10.0,
            takeoff_timeout_ns: 60 * S,
            geometry: Geometry {
                bounds_min: [-1e6; 3],
                bounds_max: [1e6; 3],
                z_floor: -1e6,
                start: [0.0; 3],
                start_tolerance_m: 1e9,
                safety_margin_m: 0.0,
            },
            max_tracking_error_m: 8.0,
            tracking_error_ns: 3 * S,
            own_sysid: None,
            own_compid: 191,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Phase {
    WaitAutopilot,
    Preparing,
    SettingTakeoffAltitude {
        attempt: u32,
        sent_ns: u64,
    },
    Arming {
        attempt: u32,
        sent_ns: u64,
        refused_ns: Option<u64>,
    },
    TakingOff {
        attempt: u32,
        sent_ns: u64,
        refused_ns: Option<u64>,
        accepted: bool,
        since_ns: u64,
    },
    Priming {
        since_ns: u64,
    },
    Requesting {
        attempt: u32,
        sent_ns: u64,
        refused_ns: Option<u64>,
    },
    Offboard {
        since_ns: u64,
        confirmed: bool,
    },
    /// Braking to a hold, asking for AUTO.LOITER (attempt 0: not asked yet).
    Holding {
        cause: FailsafeKind,
        since_ns: u64,
        attempt: u32,
        sent_ns: u64,
    },
    HandingBack {
        cause: HandbackCause,
        since_ns: u64,
        attempt: u32,
        sent_ns: u64,
    },
    HandedBack {
        outcome: HandbackOutcome,
    },
    Released {
        reason: String,
    },
    Refused {
        kind: RefusalKind,
        reason: String,
    },
    GaveUp {
        reason: String,
    },
}

/// What the caller must send.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    SetMode {
        mode: Px4Mode,
        attempt: u32,
    },
    Arm {
        attempt: u32,
    },
    /// MAV_CMD_NAV_TAKEOFF (to MIS_TAKEOFF_ALT).
    Takeoff {
        attempt: u32,
    },
    ParamRead {
        name: &'static str,
    },
    ParamSet {
        name: &'static str,
        value: f32,
    },
}

/// What the machine is told each step besides the clock.
#[derive(Clone, Copy, Debug, Default)]
pub struct Inputs<'a> {
    /// The vehicle's latest position [m, scenario ENU].
    pub position: Option<[f64; 3]>,
    /// The map's keep-out boxes (objects and obstacles).
    pub keep_out: &'a [WireBox],
    /// Receipt of the latest planner command.
    pub last_command_ns: Option<u64>,
    /// The planner's latest command is `Phase::Done`.
    pub plan_done: bool,
    /// SIGINT / SIGTERM.
    pub stop_requested: bool,
    /// Distance between the vehicle and the setpoint last sent along the plan [m].
    pub tracking_error_m: Option<f64>,
    /// The limits sample is on `sar/vehicle_limits`.
    pub limits_published: bool,
}

/// A HEARTBEAT of the autopilot, as the machine needs it.
#[derive(Clone, Copy, Debug)]
pub struct Heartbeat<'a> {
    pub sysid: u8,
    /// `MAV_AUTOPILOT_PX4`.
    pub px4: bool,
    /// The HEARTBEAT's `autopilot` (for the refusal's sentence).
    pub autopilot: &'a str,
    pub custom_mode: u32,
    pub armed: bool,
}

pub struct ModeMachine {
    cfg: ModeConfig,
    t0_ns: u64,
    pub phase: Phase,
    /// The latest HEARTBEAT's mode and arming state, and when it came.
    pub mode: Option<Px4Mode>,
    pub armed: bool,
    pub landed_state: Option<u8>,
    pub last_heartbeat_ns: Option<u64>,
    /// Any message of the autopilot's (HEARTBEAT, ODOMETRY, ...): it is alive while they arrive.
    last_heard_ns: Option<u64>,
    pub first_heartbeat_ns: Option<u64>,
    own_ids: Option<(u8, u8)>,
    /// Limits: the values read so far (in [`PARAMS`] order), when reading began and was last asked.
    param_values: [Option<f64>; 5],
    param_started_ns: Option<u64>,
    param_sent_ns: Option<u64>,
    pub limits: Option<VehicleLimits>,
    limits_failure: Option<String>,
    takeoff_altitude_set: bool,
    /// First accepted DO_SET_MODE OFFBOARD, first HEARTBEAT in OFFBOARD, the latest request.
    pub offboard_ack_ns: Option<u64>,
    pub offboard_heartbeat_ns: Option<u64>,
    last_offboard_request_ns: Option<u64>,
    pub offboard_requests: u32,
    heartbeat_lost: bool,
    /// Incremented whenever the hold must be re-latched from the vehicle's state (a new hold, an
    /// EKF reset): the setpoint thread brakes from the state of that moment.
    pub hold_epoch: u64,
    tracking_since_ns: Option<u64>,
    /// The hand-back is over: the process may exit.
    pub finished: bool,
    pub acks_for_others: u64,
    pub ekf_resets: u64,
    pub tracking_error_holds: u64,
    pub refusal: Option<TakeoverRefusal>,
    pub release_reason: Option<String>,
    pub handback: Option<Handback>,
    pub mode_changes: Vec<Event>,
    pub failsafes: Vec<Failsafe>,
    pub events: Vec<Event>,
    log: Vec<String>,
}

impl ModeMachine {
    pub fn new(cfg: ModeConfig, now_ns: u64) -> Self {
        Self {
            cfg,
            t0_ns: now_ns,
            phase: Phase::WaitAutopilot,
            mode: None,
            armed: false,
            landed_state: None,
            last_heartbeat_ns: None,
            last_heard_ns: None,
            first_heartbeat_ns: None,
            own_ids: None,
            param_values: [None; 5],
            param_started_ns: None,
            param_sent_ns: None,
            limits: None,
            limits_failure: None,
            takeoff_altitude_set: false,
            offboard_ack_ns: None,
            offboard_heartbeat_ns: None,
            last_offboard_request_ns: None,
            offboard_requests: 0,
            heartbeat_lost: false,
            hold_epoch: 0,
            tracking_since_ns: None,
            finished: false,
            acks_for_others: 0,
            ekf_resets: 0,
            tracking_error_holds: 0,
            refusal: None,
            release_reason: None,
            handback: None,
            mode_changes: Vec::new(),
            failsafes: Vec::new(),
            events: Vec::new(),
            log: Vec::new(),
        }
    }

    /// Seconds since the machine was created.
    pub fn t(&self, now_ns: u64) -> f64 {
        now_ns.saturating_sub(self.t0_ns) as f64 * 1e-9
    }

    /// The log lines queued since the last call (the caller prints them outside the lock).
    pub fn take_log(&mut self) -> Vec<String> {
        std::mem::take(&mut self.log)
    }

    /// Queues a line for the log without a timeline entry.
    pub fn note(&mut self, line: String) {
        self.log.push(format!("[px4_bridge] {line}"));
    }

    pub fn event(&mut self, now_ns: u64, kind: EventKind, detail: String) {
        self.log.push(format!("[px4_bridge] {:.3} s: {}: {detail}", self.t(now_ns), kind.as_str()));
        self.events.push(Event { t_s: self.t(now_ns), kind, detail });
    }

    fn failsafe(&mut self, now_ns: u64, kind: FailsafeKind, detail: String) {
        self.failsafes.push(Failsafe { t_s: self.t(now_ns), kind, detail: detail.clone() });
        self.log.push(format!("[px4_bridge] {:.3} s: failsafe {}: {detail}", self.t(now_ns), kind.as_str()));
        self.events.push(Event { t_s: self.t(now_ns), kind: EventKind::Failsafe, detail: format!("{}: {detail}", kind.as_str()) });
    }

    /// Whether the vehicle is, or may soon be, in OFFBOARD: the HEARTBEAT says so, or an OFFBOARD
    /// request went out within the confirmation grace (PX4 may act on it with its ACK lost).
    pub fn may_be_offboard(&self, now_ns: u64) -> bool {
        self.mode.is_some_and(|m| m.is_offboard())
            || self.last_offboard_request_ns.is_some_and(|t| now_ns.saturating_sub(t) < self.cfg.confirm_grace_ns)
    }

    /// True while setpoints are to be streamed: the priming hold, the plan or a hold in OFFBOARD,
    /// the hand-back; after a release or a refusal only while the armed vehicle may still be in
    /// OFFBOARD (never leave PX4 in OFFBOARD without a stream: its failsafe would take over).
    pub fn streaming(&self, now_ns: u64) -> bool {
        match self.phase {
            Phase::Priming { .. }
            | Phase::Requesting { .. }
            | Phase::Offboard { .. }
            | Phase::Holding { .. }
            | Phase::HandingBack { .. } => true,
            Phase::Released { .. } | Phase::Refused { .. } | Phase::GaveUp { .. } => self.armed && self.may_be_offboard(now_ns),
            _ => false,
        }
    }

    /// True while the planner's commands are flown (in OFFBOARD, not holding).
    pub fn following_plan(&self) -> bool {
        matches!(self.phase, Phase::Offboard { .. })
    }

    /// True while the autopilot is heard from: a HEARTBEAT has come, and some message of its own
    /// within the loss time. A HEARTBEAT lost on a lossy link beside 30 Hz ODOMETRY is a lost
    /// datagram, not a lost autopilot.
    pub fn autopilot_alive(&self, now_ns: u64) -> bool {
        self.last_heartbeat_ns.is_some()
            && self.last_heard_ns.or(self.last_heartbeat_ns).is_some_and(|t| now_ns.saturating_sub(t) < self.cfg.heartbeat_loss_ns)
    }

    /// Any message of the autopilot's arrived (the HEARTBEAT calls this too).
    pub fn on_message(&mut self, now_ns: u64) {
        self.last_heard_ns = Some(now_ns);
        if self.heartbeat_lost && self.last_heartbeat_ns.is_some() {
            self.heartbeat_lost = false;
            self.event(now_ns, EventKind::Autopilot, "heard again".into());
        }
    }

    pub fn on_heartbeat(&mut self, now_ns: u64, hb: Heartbeat) {
        let mode = Px4Mode::from_custom_mode(hb.custom_mode);
        let first = self.first_heartbeat_ns.is_none();
        if first {
            self.first_heartbeat_ns = Some(now_ns);
            self.own_ids = Some((self.cfg.own_sysid.unwrap_or(hb.sysid), self.cfg.own_compid));
            let armed = if hb.armed { "armed" } else { "disarmed" };
            self.event(now_ns, EventKind::Autopilot, format!("first HEARTBEAT, {}, mode {}, {armed}", hb.autopilot, mode.name()));
        }
        let previous = self.mode;
        let was_armed = self.armed;
        self.on_message(now_ns);
        self.mode = Some(mode);
        self.armed = hb.armed;
        self.last_heartbeat_ns = Some(now_ns);
        if first {
            if !hb.px4 {
                let reason = format!(
                    "the autopilot is {}, not MAV_AUTOPILOT_PX4: its custom modes mean other things (ArduPilot's 4 is GUIDED, \
                     not AUTO), so the bridge never takes it over",
                    hb.autopilot
                );
                self.refuse(now_ns, RefusalKind::NotPx4, reason);
            } else if self.phase == Phase::WaitAutopilot {
                self.phase = Phase::Preparing;
            }
        }
        if let Some(from) = previous.filter(|p| *p != mode) {
            self.mode_changes.push(Event { t_s: self.t(now_ns), kind: EventKind::Mode, detail: mode.name() });
            self.event(now_ns, EventKind::Mode, format!("{} -> {}", from.name(), mode.name()));
            self.on_mode_change(now_ns, from, mode);
        }
        if hb.armed != was_armed && !first {
            self.event(now_ns, EventKind::Arming, if hb.armed { "armed".into() } else { "disarmed".into() });
            if !hb.armed {
                self.on_disarm(now_ns);
            }
        }
        if mode.is_offboard() && self.offboard_heartbeat_ns.is_none() && self.offboard_requests > 0 {
            self.offboard_heartbeat_ns = Some(now_ns);
        }
        match self.phase.clone() {
            // The ACK may be lost on the link: the HEARTBEAT showing OFFBOARD is as good.
            Phase::Requesting { .. } if mode.is_offboard() => self.enter_offboard(now_ns, true),
            Phase::Offboard { since_ns, confirmed } => {
                if mode.is_offboard() {
                    if !confirmed {
                        self.phase = Phase::Offboard { since_ns, confirmed: true };
                    }
                } else if !confirmed && now_ns.saturating_sub(since_ns) > self.cfg.confirm_grace_ns {
                    let reason = format!("OFFBOARD was accepted but the vehicle stayed in {}: commanding stopped for good", mode.name());
                    self.release(now_ns, reason);
                }
            }
            _ => {}
        }
    }

    /// A mode change in the HEARTBEAT: expected only as the answer to the bridge's own request.
    fn on_mode_change(&mut self, now_ns: u64, from: Px4Mode, to: Px4Mode) {
        let unasked = |to: Px4Mode| format!("{} -> {}, not asked for by the bridge", from.name(), to.name());
        match self.phase.clone() {
            Phase::Preparing | Phase::Priming { .. } | Phase::SettingTakeoffAltitude { .. } | Phase::Arming { .. } => {
                let reason = format!("{}: the pilot or the autopilot has the vehicle; no takeover", unasked(to));
                self.refuse(now_ns, RefusalKind::Unrequested, reason);
            }
            // PX4 goes AUTO.TAKEOFF, then AUTO.LOITER at the takeoff altitude.
            Phase::TakingOff { .. } if to == Px4Mode::LOITER || to == Px4Mode::TAKEOFF => {}
            Phase::TakingOff { .. } => {
                let reason = format!("{} during the takeoff: the pilot or the autopilot has the vehicle; no takeover", unasked(to));
                self.refuse(now_ns, RefusalKind::Unrequested, reason);
            }
            Phase::Requesting { .. } if to.is_offboard() => {}
            Phase::Requesting { .. } => {
                let reason = format!("{} while OFFBOARD was being asked for: the pilot or the autopilot has the vehicle", unasked(to));
                self.refuse(now_ns, RefusalKind::Unrequested, reason);
            }
            Phase::Offboard { .. } if !to.is_offboard() => {
                let reason =
                    format!("the vehicle left OFFBOARD for {} (pilot or autopilot failsafe): commanding stopped for good", to.name());
                self.release(now_ns, reason);
            }
            Phase::Holding { cause, .. } if !to.is_offboard() => {
                self.release(now_ns, format!("the vehicle is in {} after the {} hold request", to.name(), cause.as_str()));
            }
            Phase::HandingBack { .. } if !to.is_offboard() => self.finish_handback(now_ns, HandbackOutcome::OutOfOffboard),
            _ => {}
        }
    }

    fn on_disarm(&mut self, now_ns: u64) {
        match self.phase.clone() {
            Phase::Preparing
            | Phase::Priming { .. }
            | Phase::SettingTakeoffAltitude { .. }
            | Phase::TakingOff { .. }
            | Phase::Requesting { .. } => self.refuse(now_ns, RefusalKind::Unrequested, "the vehicle disarmed: no takeover".into()),
            Phase::Offboard { .. } | Phase::Holding { .. } => {
                self.release(now_ns, "the vehicle disarmed: commanding stopped for good".into())
            }
            Phase::HandingBack { .. } => self.finish_handback(now_ns, HandbackOutcome::Disarmed),
            _ => {}
        }
    }

    /// EXTENDED_SYS_STATE's `landed_state`.
    pub fn on_extended_sys_state(&mut self, now_ns: u64, landed_state: u8) {
        if self.landed_state != Some(landed_state) {
            let name = match landed_state {
                LANDED_UNDEFINED => "undefined",
                LANDED_ON_GROUND => "on the ground",
                LANDED_IN_AIR => "in the air",
                3 => "taking off",
                4 => "landing",
                _ => "unknown",
            };
            self.event(now_ns, EventKind::LandedState, name.into());
        }
        self.landed_state = Some(landed_state);
    }

    /// A PARAM_VALUE (decoded).
    pub fn on_param_value(&mut self, now_ns: u64, name: &str, value: f64) {
        if self.limits.is_none() && self.limits_failure.is_none() {
            if let Some(i) = PARAMS.iter().position(|p| *p == name) {
                self.param_values[i] = Some(value);
            }
        }
        if name == TAKEOFF_ALT_PARAM && matches!(self.phase, Phase::SettingTakeoffAltitude { .. }) {
            if (value - self.cfg.takeoff_altitude_m).abs() < 0.05 {
                self.takeoff_altitude_set = true;
            } else {
                self.event(
                    now_ns,
                    EventKind::Takeoff,
                    format!("{TAKEOFF_ALT_PARAM} is {value} m, not {} m yet", self.cfg.takeoff_altitude_m),
                );
            }
        }
    }

    /// True if a COMMAND_ACK with these targets answers the bridge (before the autopilot is
    /// known nothing is ours).
    pub fn ack_is_ours(&self, target_system: u8, target_component: u8) -> bool {
        self.own_ids == Some((target_system, target_component))
    }

    /// A COMMAND_ACK; one for another system or component (a GCS's, another companion's) is
    /// counted and ignored.
    pub fn on_ack(&mut self, now_ns: u64, command: u16, result: u8, target_system: u8, target_component: u8) {
        if !self.ack_is_ours(target_system, target_component) {
            self.acks_for_others += 1;
            return;
        }
        if result == MAV_RESULT_IN_PROGRESS {
            return;
        }
        let accepted = result == MAV_RESULT_ACCEPTED;
        match self.phase.clone() {
            Phase::Requesting { attempt, sent_ns, .. } if command == CMD_DO_SET_MODE => {
                if accepted {
                    self.offboard_ack_ns.get_or_insert(now_ns);
                    self.enter_offboard(now_ns, false);
                } else {
                    self.event(
                        now_ns,
                        EventKind::Offboard,
                        format!("DO_SET_MODE OFFBOARD refused (MAV_RESULT {result}), attempt {attempt}"),
                    );
                    self.phase = Phase::Requesting { attempt, sent_ns, refused_ns: Some(now_ns) };
                }
            }
            Phase::Arming { attempt, sent_ns, .. } if command == CMD_COMPONENT_ARM_DISARM => {
                if accepted {
                    self.event(now_ns, EventKind::Arming, "arm command accepted".into());
                } else {
                    self.event(now_ns, EventKind::Arming, format!("arm command refused (MAV_RESULT {result}), attempt {attempt}"));
                    self.phase = Phase::Arming { attempt, sent_ns, refused_ns: Some(now_ns) };
                }
            }
            Phase::TakingOff { attempt, sent_ns, since_ns, .. } if command == CMD_NAV_TAKEOFF => {
                if accepted {
                    self.event(now_ns, EventKind::Takeoff, "takeoff accepted".into());
                    self.phase = Phase::TakingOff { attempt, sent_ns, refused_ns: None, accepted: true, since_ns };
                } else {
                    self.event(now_ns, EventKind::Takeoff, format!("takeoff refused (MAV_RESULT {result}), attempt {attempt}"));
                    self.phase = Phase::TakingOff { attempt, sent_ns, refused_ns: Some(now_ns), accepted: false, since_ns };
                }
            }
            Phase::Holding { attempt, .. } | Phase::HandingBack { attempt, .. } if command == CMD_DO_SET_MODE && !accepted => {
                self.event(now_ns, EventKind::Loiter, format!("DO_SET_MODE AUTO.LOITER refused (MAV_RESULT {result}), attempt {attempt}"));
            }
            _ => {}
        }
    }

    /// ODOMETRY's `reset_counter` changed: the estimate jumped. Following a plan made on the old
    /// estimate would fly the jump; the bridge brakes to a hold at the new estimate instead.
    pub fn on_ekf_reset(&mut self, now_ns: u64, from: u8, to: u8) {
        self.ekf_resets += 1;
        self.hold_epoch += 1;
        self.event(
            now_ns,
            EventKind::EkfReset,
            format!("ODOMETRY reset_counter {from} -> {to}: the hold is re-latched at the new estimate"),
        );
        if self.following_plan() {
            self.enter_hold(
                now_ns,
                FailsafeKind::EkfReset,
                format!("EKF reset (reset_counter {from} -> {to}): holding, asking for AUTO.LOITER"),
            );
        }
    }

    fn enter_offboard(&mut self, now_ns: u64, confirmed: bool) {
        let since = self.first_heartbeat_ns.map_or(0.0, |t| now_ns.saturating_sub(t) as f64 * 1e-9);
        let how = if confirmed { "in the HEARTBEAT" } else { "accepted" };
        self.event(now_ns, EventKind::Offboard, format!("OFFBOARD {how} {since:.3} s after the first HEARTBEAT"));
        self.phase = Phase::Offboard { since_ns: now_ns, confirmed };
        self.tracking_since_ns = None;
    }

    fn enter_hold(&mut self, now_ns: u64, cause: FailsafeKind, detail: String) {
        self.failsafe(now_ns, cause, detail);
        self.hold_epoch += 1;
        self.phase = Phase::Holding { cause, since_ns: now_ns, attempt: 0, sent_ns: now_ns };
    }

    fn release(&mut self, now_ns: u64, reason: String) {
        self.event(now_ns, EventKind::Released, reason.clone());
        self.release_reason = Some(reason.clone());
        self.phase = Phase::Released { reason };
    }

    fn refuse(&mut self, now_ns: u64, kind: RefusalKind, reason: String) {
        self.event(now_ns, EventKind::TakeoverRefused, reason.clone());
        self.refusal = Some(TakeoverRefusal { t_s: self.t(now_ns), kind, reason: reason.clone() });
        self.phase = Phase::Refused { kind, reason };
        // A refusal is final: with no OFFBOARD to hand back the bridge is done (its caller says
        // why and exits); while the vehicle may still be in OFFBOARD the hold goes on streaming.
        if !self.may_be_offboard(now_ns) {
            self.finished = true;
        }
    }

    fn give_up(&mut self, now_ns: u64, reason: String) {
        self.failsafe(now_ns, FailsafeKind::GaveUp, format!("{reason}: no takeover"));
        self.phase = Phase::GaveUp { reason };
    }

    /// The end (the planner's Done, a stop): hand the vehicle back if it may be in OFFBOARD.
    fn begin_end(&mut self, now_ns: u64, cause: HandbackCause) {
        if self.finished || matches!(self.phase, Phase::HandingBack { .. } | Phase::HandedBack { .. }) {
            return;
        }
        let why = match cause {
            HandbackCause::PlannerDone => "the planner is done",
            HandbackCause::Stop => "stop requested (SIGINT / SIGTERM)",
        };
        self.handback = Some(Handback {
            cause,
            requested_at_s: self.t(now_ns),
            ended_at_s: self.t(now_ns),
            outcome: HandbackOutcome::NotInOffboard,
            loiter_requests: 0,
            final_vehicle_mode: self.mode.map(|m| m.name()),
        });
        if self.armed && self.may_be_offboard(now_ns) {
            let s = self.cfg.handback_timeout_ns as f64 * 1e-9;
            self.event(
                now_ns,
                EventKind::Handback,
                format!("{why}: asking for AUTO.LOITER, streaming the hold until the vehicle is out of OFFBOARD (at most {s:.1} s)"),
            );
            self.hold_epoch += 1;
            self.phase = Phase::HandingBack { cause, since_ns: now_ns, attempt: 0, sent_ns: now_ns };
        } else {
            self.event(now_ns, EventKind::Handback, format!("{why}: the vehicle is not in OFFBOARD, nothing to hand back"));
            self.finished = true;
        }
    }

    fn finish_handback(&mut self, now_ns: u64, outcome: HandbackOutcome) {
        let mode = self.mode.map(|m| m.name());
        let t = self.t(now_ns);
        if let Some(h) = &mut self.handback {
            h.ended_at_s = t;
            h.outcome = outcome;
            h.final_vehicle_mode = mode.clone();
        }
        let said = match outcome {
            HandbackOutcome::OutOfOffboard => format!("handed back: the vehicle is in {}", mode.as_deref().unwrap_or("?")),
            HandbackOutcome::Timeout => "timed out with the vehicle possibly in OFFBOARD: PX4's offboard-loss failsafe takes it".into(),
            HandbackOutcome::Disarmed => "the vehicle disarmed during the hand-back".into(),
            HandbackOutcome::NotInOffboard => "nothing to hand back".into(),
        };
        self.event(now_ns, EventKind::Handback, said);
        self.phase = Phase::HandedBack { outcome };
        self.finished = true;
    }

    /// Advances the machine; appends what to send to `out`.
    pub fn step(&mut self, now_ns: u64, inp: &Inputs, out: &mut Vec<Action>) {
        if self.last_heartbeat_ns.is_some() && !self.autopilot_alive(now_ns) && !self.heartbeat_lost {
            self.heartbeat_lost = true;
            let ms = now_ns.saturating_sub(self.last_heard_ns.or(self.last_heartbeat_ns).unwrap_or(now_ns)) / 1_000_000;
            self.failsafe(
                now_ns,
                FailsafeKind::AutopilotHeartbeatLost,
                format!("nothing from the autopilot for {ms} ms: no states published until it is heard again"),
            );
        }
        if inp.stop_requested {
            self.begin_end(now_ns, HandbackCause::Stop);
        } else if inp.plan_done {
            self.begin_end(now_ns, HandbackCause::PlannerDone);
        }
        if self.phase != Phase::WaitAutopilot && !matches!(self.phase, Phase::Refused { kind: RefusalKind::NotPx4, .. }) {
            self.step_limits(now_ns, out);
        }
        let alive = self.autopilot_alive(now_ns);
        match self.phase.clone() {
            Phase::WaitAutopilot => {}
            Phase::Preparing => self.step_preparing(now_ns, inp, alive, out),
            Phase::SettingTakeoffAltitude { attempt, sent_ns } => {
                if self.takeoff_altitude_set {
                    self.event(now_ns, EventKind::Arming, "COMPONENT_ARM_DISARM arm, attempt 1".into());
                    self.phase = Phase::Arming { attempt: 1, sent_ns: now_ns, refused_ns: None };
                    out.push(Action::Arm { attempt: 1 });
                } else if now_ns.saturating_sub(sent_ns) >= self.cfg.ack_timeout_ns {
                    if attempt >= self.cfg.max_attempts {
                        self.give_up(now_ns, format!("{TAKEOFF_ALT_PARAM} not confirmed after {attempt} PARAM_SETs"));
                    } else {
                        self.phase = Phase::SettingTakeoffAltitude { attempt: attempt + 1, sent_ns: now_ns };
                        out.push(Action::ParamSet { name: TAKEOFF_ALT_PARAM, value: self.cfg.takeoff_altitude_m as f32 });
                    }
                }
            }
            Phase::Arming { attempt, sent_ns, refused_ns } => {
                if self.armed {
                    // At once: PX4 disarms a vehicle left armed on the ground (COM_DISARM_PRFLT).
                    self.event(now_ns, EventKind::Takeoff, format!("MAV_CMD_NAV_TAKEOFF to {} m, attempt 1", self.cfg.takeoff_altitude_m));
                    self.phase = Phase::TakingOff { attempt: 1, sent_ns: now_ns, refused_ns: None, accepted: false, since_ns: now_ns };
                    out.push(Action::Takeoff { attempt: 1 });
                } else if self.retry_due(now_ns, sent_ns, refused_ns) {
                    if attempt >= self.cfg.max_attempts {
                        self.give_up(now_ns, format!("arming refused or unanswered {attempt} times"));
                    } else {
                        self.phase = Phase::Arming { attempt: attempt + 1, sent_ns: now_ns, refused_ns: None };
                        out.push(Action::Arm { attempt: attempt + 1 });
                    }
                }
            }
            Phase::TakingOff { attempt, sent_ns, refused_ns, accepted, since_ns } => {
                if self.armed && self.mode == Some(Px4Mode::LOITER) && self.landed_state == Some(LANDED_IN_AIR) {
                    self.event(now_ns, EventKind::Takeoff, "in the air in AUTO.LOITER".into());
                    self.begin_priming(now_ns);
                } else if now_ns.saturating_sub(since_ns) >= self.cfg.takeoff_timeout_ns {
                    self.give_up(
                        now_ns,
                        format!("not hovering in AUTO.LOITER {:.0} s after the takeoff command", self.t(now_ns) - self.t(since_ns)),
                    );
                } else if !accepted && self.retry_due(now_ns, sent_ns, refused_ns) {
                    if attempt >= self.cfg.max_attempts {
                        self.give_up(now_ns, format!("takeoff refused or unanswered {attempt} times"));
                    } else {
                        self.phase = Phase::TakingOff { attempt: attempt + 1, sent_ns: now_ns, refused_ns: None, accepted, since_ns };
                        out.push(Action::Takeoff { attempt: attempt + 1 });
                    }
                }
            }
            Phase::Priming { since_ns } => {
                if let Some(why) = self.limits_failure.clone() {
                    self.refuse(now_ns, RefusalKind::LimitsUnreadable, limits_refusal(&why));
                    return;
                }
                // The limits are known and on `sar/vehicle_limits` before the OFFBOARD request.
                if now_ns.saturating_sub(since_ns) < self.cfg.prime_ns || !alive || self.limits.is_none() || !inp.limits_published {
                    return;
                }
                if let Err((kind, reason)) = self.takeover_check(inp) {
                    self.refuse(now_ns, kind, reason);
                    return;
                }
                self.request_offboard(now_ns, 1, out);
            }
            Phase::Requesting { attempt, sent_ns, refused_ns } => {
                if !self.retry_due(now_ns, sent_ns, refused_ns) {
                    return;
                }
                if attempt >= self.cfg.max_attempts {
                    self.give_up(now_ns, format!("OFFBOARD refused or unanswered {attempt} times"));
                    return;
                }
                self.request_offboard(now_ns, attempt + 1, out);
            }
            Phase::Offboard { since_ns, .. } => {
                let last = inp.last_command_ns.unwrap_or(0).max(since_ns);
                if now_ns.saturating_sub(last) >= self.cfg.planner_loss_ns {
                    let s = now_ns.saturating_sub(last) as f64 * 1e-9;
                    self.enter_hold(
                        now_ns,
                        FailsafeKind::PlannerLoss,
                        format!("no planner command for {s:.2} s: holding, asking for AUTO.LOITER"),
                    );
                } else if let Some(e) = inp.tracking_error_m {
                    if e > self.cfg.max_tracking_error_m {
                        let since = *self.tracking_since_ns.get_or_insert(now_ns);
                        if now_ns.saturating_sub(since) > self.cfg.tracking_error_ns {
                            self.tracking_error_holds += 1;
                            let s = now_ns.saturating_sub(since) as f64 * 1e-9;
                            let detail = format!(
                                "the vehicle is {e:.1} m from the plan (over {} m for {s:.2} s): holding, asking for AUTO.LOITER",
                                self.cfg.max_tracking_error_m
                            );
                            self.enter_hold(now_ns, FailsafeKind::TrackingError, detail);
                        }
                    } else {
                        self.tracking_since_ns = None;
                    }
                }
                // The hold's first AUTO.LOITER request goes out with the hold's first setpoint.
                if let Phase::Holding { cause, since_ns, .. } = self.phase {
                    self.event(now_ns, EventKind::Loiter, "DO_SET_MODE AUTO.LOITER, attempt 1".into());
                    self.phase = Phase::Holding { cause, since_ns, attempt: 1, sent_ns: now_ns };
                    out.push(Action::SetMode { mode: Px4Mode::LOITER, attempt: 1 });
                }
            }
            Phase::Holding { cause, since_ns, attempt, sent_ns } => {
                if self.last_heartbeat_ns.is_some_and(|t| t > since_ns) && !self.may_be_offboard(now_ns) {
                    let m = self.mode.map_or("?".into(), |m| m.name());
                    self.release(now_ns, format!("the vehicle is in {m} after the {} hold request", cause.as_str()));
                } else if attempt == 0 || (now_ns.saturating_sub(sent_ns) >= self.cfg.ack_timeout_ns && attempt < self.cfg.max_attempts) {
                    // Refused or unanswered: ask again; the hold is streamed meanwhile, and after
                    // the last attempt too (the vehicle may still be in OFFBOARD).
                    self.event(now_ns, EventKind::Loiter, format!("DO_SET_MODE AUTO.LOITER, attempt {}", attempt + 1));
                    self.phase = Phase::Holding { cause, since_ns, attempt: attempt + 1, sent_ns: now_ns };
                    out.push(Action::SetMode { mode: Px4Mode::LOITER, attempt: attempt + 1 });
                }
            }
            Phase::HandingBack { cause, since_ns, attempt, sent_ns } => {
                if self.last_heartbeat_ns.is_some_and(|t| t > since_ns) && !self.may_be_offboard(now_ns) {
                    self.finish_handback(now_ns, HandbackOutcome::OutOfOffboard);
                } else if now_ns.saturating_sub(since_ns) >= self.cfg.handback_timeout_ns {
                    self.finish_handback(now_ns, HandbackOutcome::Timeout);
                } else if attempt == 0 || now_ns.saturating_sub(sent_ns) >= self.cfg.ack_timeout_ns {
                    self.event(now_ns, EventKind::Loiter, format!("DO_SET_MODE AUTO.LOITER (hand-back), attempt {}", attempt + 1));
                    if let Some(h) = &mut self.handback {
                        h.loiter_requests += 1;
                    }
                    self.phase = Phase::HandingBack { cause, since_ns, attempt: attempt + 1, sent_ns: now_ns };
                    out.push(Action::SetMode { mode: Px4Mode::LOITER, attempt: attempt + 1 });
                }
            }
            Phase::HandedBack { .. } | Phase::Released { .. } | Phase::Refused { .. } | Phase::GaveUp { .. } => {}
        }
    }

    fn retry_due(&self, now_ns: u64, sent_ns: u64, refused_ns: Option<u64>) -> bool {
        match refused_ns {
            Some(r) => now_ns.saturating_sub(r) >= self.cfg.retry_delay_ns,
            None => now_ns.saturating_sub(sent_ns) >= self.cfg.ack_timeout_ns,
        }
    }

    fn request_offboard(&mut self, now_ns: u64, attempt: u32, out: &mut Vec<Action>) {
        self.offboard_requests += 1;
        self.last_offboard_request_ns = Some(now_ns);
        self.event(now_ns, EventKind::Offboard, format!("DO_SET_MODE OFFBOARD, attempt {attempt}"));
        self.phase = Phase::Requesting { attempt, sent_ns: now_ns, refused_ns: None };
        out.push(Action::SetMode { mode: Px4Mode::OFFBOARD, attempt });
    }

    fn begin_priming(&mut self, now_ns: u64) {
        self.event(now_ns, EventKind::Priming, "streaming hold setpoints at the current position".into());
        self.hold_epoch += 1;
        self.phase = Phase::Priming { since_ns: now_ns };
    }

    /// The parameter reads: every missing one asked for each `param_retry_ns`, until all came or
    /// the timeout (then `--assume-limits`, or no limits and no takeover).
    fn step_limits(&mut self, now_ns: u64, out: &mut Vec<Action>) {
        if self.limits.is_some() || self.limits_failure.is_some() {
            return;
        }
        let started = *self.param_started_ns.get_or_insert(now_ns);
        if self.param_values.iter().all(|v| v.is_some()) {
            match VehicleLimits::from_params(self.param_values) {
                Ok(l) => {
                    let acc = l.acc_hor.unwrap_or(0.0);
                    let s = format!(
                        "read from the vehicle: MPC_XY_VEL_MAX {} m/s, MPC_Z_VEL_MAX_UP {} m/s, MPC_Z_VEL_MAX_DN {} m/s, \
                         MPC_TILTMAX_AIR {} deg, MPC_ACC_HOR_MAX {acc} m/s^2",
                        l.xy_speed, l.climb, l.sink, l.tilt_deg
                    );
                    self.event(now_ns, EventKind::Limits, s);
                    self.limits = Some(l);
                }
                Err(e) => self.limits_unreadable(now_ns, e),
            }
            return;
        }
        if now_ns.saturating_sub(started) >= self.cfg.param_timeout_ns {
            let missing = VehicleLimits::from_params(self.param_values).err().unwrap_or_default();
            let s = self.cfg.param_timeout_ns as f64 * 1e-9;
            self.limits_unreadable(now_ns, format!("{missing} within {s:.1} s of PARAM_REQUEST_READ"));
            return;
        }
        if self.param_sent_ns.is_none_or(|t| now_ns.saturating_sub(t) >= self.cfg.param_retry_ns) {
            self.param_sent_ns = Some(now_ns);
            for (i, name) in PARAMS.iter().enumerate() {
                if self.param_values[i].is_none() {
                    out.push(Action::ParamRead { name });
                }
            }
        }
    }

    fn limits_unreadable(&mut self, now_ns: u64, why: String) {
        match self.cfg.assumed_limits {
            Some(a) => {
                self.event(now_ns, EventKind::Limits, format!("not read ({why}): flying --assume-limits {a:?}"));
                self.limits = Some(a);
            }
            None => {
                self.event(now_ns, EventKind::Limits, format!("not read: {why}"));
                self.limits_failure = Some(why);
            }
        }
    }

    fn step_preparing(&mut self, now_ns: u64, inp: &Inputs, alive: bool, out: &mut Vec<Action>) {
        if !alive {
            return;
        }
        if let Some(why) = self.limits_failure.clone() {
            self.refuse(now_ns, RefusalKind::LimitsUnreadable, limits_refusal(&why));
            return;
        }
        let since_first = now_ns.saturating_sub(self.first_heartbeat_ns.unwrap_or(now_ns));
        let landed = match self.landed_state {
            Some(l) if l != LANDED_UNDEFINED => l,
            _ => {
                if since_first >= self.cfg.landed_state_timeout_ns {
                    let s = self.cfg.landed_state_timeout_ns as f64 * 1e-9;
                    let reason = format!(
                        "no EXTENDED_SYS_STATE with a landed state within {s:.1} s: in the air or on the ground is unknown; no takeover"
                    );
                    self.refuse(now_ns, RefusalKind::LandedStateUnknown, reason);
                }
                return;
            }
        };
        // The limits may still be on their way: priming waits for them at its end, so that
        // a slow parameter answer does not add to the time to OFFBOARD.
        if inp.position.is_none() {
            return;
        }
        let mode = self.mode.unwrap_or(Px4Mode { main: 0, sub: 0 });
        if self.armed && landed == LANDED_IN_AIR {
            if self.cfg.takeover_from.contains(&mode) {
                self.begin_priming(now_ns);
            } else {
                self.refuse(now_ns, RefusalKind::StartMode, self.start_mode_refusal(mode));
            }
        } else if landed == LANDED_ON_GROUND {
            if self.cfg.arm {
                // Never launch a vehicle the bridge may not take over: the limits first.
                if self.limits.is_none() {
                    return;
                }
                let h = self.cfg.takeoff_altitude_m;
                self.event(now_ns, EventKind::Takeoff, format!("on the ground with --arm: PARAM_SET {TAKEOFF_ALT_PARAM} {h} m"));
                self.phase = Phase::SettingTakeoffAltitude { attempt: 1, sent_ns: now_ns };
                out.push(Action::ParamSet { name: TAKEOFF_ALT_PARAM, value: h as f32 });
            } else {
                let reason =
                    "the vehicle is on the ground and --arm was not given: take off and hold (AUTO.LOITER) first, or run with --arm";
                self.refuse(now_ns, RefusalKind::OnTheGround, reason.into());
            }
        } else {
            let reason =
                format!("the vehicle is {} with landed state {landed}: no takeover", if self.armed { "armed" } else { "disarmed" });
            self.refuse(now_ns, RefusalKind::OnTheGround, reason);
        }
    }

    fn start_mode_refusal(&self, mode: Px4Mode) -> String {
        let allowed: Vec<String> = self.cfg.takeover_from.iter().map(|m| m.name()).collect();
        format!(
            "the vehicle is in {}, not a start mode ({}): a pilot, a return or a landing has it; no takeover",
            mode.name(),
            allowed.join(", ")
        )
    }

    /// The last check before the OFFBOARD request: still hovering in a start mode, and where the
    /// scenario says it should be.
    fn takeover_check(&self, inp: &Inputs) -> Result<(), (RefusalKind, String)> {
        let mode = self.mode.unwrap_or(Px4Mode { main: 0, sub: 0 });
        if !self.armed || self.landed_state != Some(LANDED_IN_AIR) {
            return Err((RefusalKind::OnTheGround, "the vehicle is no longer armed in the air: no takeover".into()));
        }
        if !self.cfg.takeover_from.contains(&mode) {
            return Err((RefusalKind::StartMode, self.start_mode_refusal(mode)));
        }
        let Some(p) = inp.position else { return Err((RefusalKind::OffStart, "no vehicle position".into())) };
        self.cfg.geometry.check_takeover(p, inp.keep_out).map_err(|(v, msg)| {
            let kind = match v {
                Violation::OutOfBounds => RefusalKind::OutOfBounds,
                Violation::BelowFloor => RefusalKind::BelowFloor,
                Violation::InKeepOut => RefusalKind::InKeepOut,
                Violation::OffStart => RefusalKind::OffStart,
            };
            (kind, format!("{msg}: no takeover"))
        })
    }

    pub fn final_phase(&self) -> FinalPhase {
        match self.phase {
            Phase::WaitAutopilot => FinalPhase::WaitAutopilot,
            Phase::Preparing => FinalPhase::Preparing,
            Phase::SettingTakeoffAltitude { .. } => FinalPhase::SettingTakeoffAltitude,
            Phase::Arming { .. } => FinalPhase::Arming,
            Phase::TakingOff { .. } => FinalPhase::TakingOff,
            Phase::Priming { .. } => FinalPhase::Priming,
            Phase::Requesting { .. } => FinalPhase::Requesting,
            Phase::Offboard { .. } => FinalPhase::Offboard,
            Phase::Holding { .. } => FinalPhase::Holding,
            Phase::HandingBack { .. } => FinalPhase::HandingBack,
            Phase::HandedBack { .. } => FinalPhase::HandedBack,
            Phase::Released { .. } => FinalPhase::Released,
            Phase::Refused { .. } => FinalPhase::Refused,
            Phase::GaveUp { .. } => FinalPhase::GaveUp,
        }
    }
}

fn limits_refusal(why: &str) -> String {
    format!(
        "the vehicle's limits could not be read ({why}); the plan's feed-forward cannot be checked against them: \
         no takeover (--assume-limits XY,UP,DN,TILT_DEG flies given ones)"
    )
}

#[cfg(test)]
mod tests;
