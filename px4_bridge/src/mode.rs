//! The bridge's mode state machine: a plain struct driven by the caller's clock (`now_ns`), so it
//! is tested without a vehicle.
//!
//! ```text
//! WaitAutopilot --HEARTBEAT + a position--> Priming (hold setpoints streamed)
//! Priming --prime time passed, armed--> Requesting (DO_SET_MODE OFFBOARD, retried on refusal)
//!         --prime time passed, disarmed, --arm--> Arming (COMPONENT_ARM_DISARM, retried)
//! Requesting --COMMAND_ACK accepted / HEARTBEAT OFFBOARD--> Offboard (commanding)
//! Offboard --planner silent--> LoiterRequested (DO_SET_MODE AUTO.LOITER, hold streamed)
//! Offboard / LoiterRequested --HEARTBEAT not OFFBOARD--> Released (no more setpoints, ever)
//! Requesting / Arming --attempts exhausted--> GaveUp (no more setpoints)
//! ```
//! The pilot's authority is final: once the vehicle leaves OFFBOARD the machine never asks for it
//! again.

use crate::px4_modes::Px4Mode;
use serde::Serialize;

pub const MAV_RESULT_ACCEPTED: u8 = 0;
pub const MAV_RESULT_IN_PROGRESS: u8 = 5;
pub const CMD_DO_SET_MODE: u16 = 176;
pub const CMD_COMPONENT_ARM_DISARM: u16 = 400;

#[derive(Clone, Copy, Debug)]
pub struct ModeConfig {
    /// Hold setpoints streamed before OFFBOARD is asked for.
    pub prime_ns: u64,
    /// Wait for a COMMAND_ACK before resending.
    pub ack_timeout_ns: u64,
    /// Wait after a refusal before asking again.
    pub retry_delay_ns: u64,
    /// Requests per goal (OFFBOARD, arming, LOITER) before giving up.
    pub max_attempts: u32,
    /// Arm the vehicle (`--arm`); otherwise wait for the operator.
    pub arm: bool,
    /// No command for this long in OFFBOARD: ask for AUTO.LOITER.
    pub planner_loss_ns: u64,
    /// After an accepted DO_SET_MODE, HEARTBEATs may still show the old mode this long.
    pub confirm_grace_ns: u64,
    /// No HEARTBEAT for this long: the autopilot is lost.
    pub heartbeat_loss_ns: u64,
}

impl Default for ModeConfig {
    fn default() -> Self {
        Self {
            prime_ns: 1_000_000_000,
            ack_timeout_ns: 1_000_000_000,
            retry_delay_ns: 300_000_000,
            max_attempts: 5,
            arm: false,
            planner_loss_ns: 3_000_000_000,
            confirm_grace_ns: 2_500_000_000,
            heartbeat_loss_ns: 3_000_000_000,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Phase {
    WaitAutopilot,
    Priming { since_ns: u64, told_operator: bool },
    Arming { attempt: u32, sent_ns: u64, refused_ns: Option<u64> },
    Requesting { attempt: u32, sent_ns: u64, refused_ns: Option<u64> },
    Offboard { since_ns: u64, confirmed: bool },
    LoiterRequested { attempt: u32, sent_ns: u64 },
    Released { reason: String },
    GaveUp { reason: String },
}

/// What the caller must send.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    SetMode { mode: Px4Mode, attempt: u32 },
    Arm { attempt: u32 },
}

/// A line of the report's timeline.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Event {
    /// Seconds since the machine was created.
    pub t_s: f64,
    pub kind: String,
    pub detail: String,
}

pub struct ModeMachine {
    cfg: ModeConfig,
    t0_ns: u64,
    pub phase: Phase,
    /// The latest HEARTBEAT's mode and arming state, and when it came.
    pub mode: Option<Px4Mode>,
    pub armed: bool,
    pub last_heartbeat_ns: Option<u64>,
    /// Any message of the autopilot's (HEARTBEAT, ODOMETRY, ...): it is alive while they arrive.
    last_heard_ns: Option<u64>,
    pub first_heartbeat_ns: Option<u64>,
    /// First accepted DO_SET_MODE OFFBOARD, first HEARTBEAT in OFFBOARD.
    pub offboard_ack_ns: Option<u64>,
    pub offboard_heartbeat_ns: Option<u64>,
    pub offboard_requests: u32,
    heartbeat_lost: bool,
    pub mode_changes: Vec<Event>,
    pub failsafes: Vec<Event>,
    pub events: Vec<Event>,
}

impl ModeMachine {
    pub fn new(cfg: ModeConfig, now_ns: u64) -> Self {
        Self {
            cfg,
            t0_ns: now_ns,
            phase: Phase::WaitAutopilot,
            mode: None,
            armed: false,
            last_heartbeat_ns: None,
            last_heard_ns: None,
            first_heartbeat_ns: None,
            offboard_ack_ns: None,
            offboard_heartbeat_ns: None,
            offboard_requests: 0,
            heartbeat_lost: false,
            mode_changes: Vec::new(),
            failsafes: Vec::new(),
            events: Vec::new(),
        }
    }

    fn t(&self, now_ns: u64) -> f64 {
        now_ns.saturating_sub(self.t0_ns) as f64 * 1e-9
    }

    fn event(&mut self, now_ns: u64, kind: &str, detail: String) {
        eprintln!("[px4_bridge] {:.3} s: {kind}: {detail}", self.t(now_ns));
        let e = Event { t_s: self.t(now_ns), kind: kind.into(), detail };
        self.events.push(e);
    }

    fn failsafe(&mut self, now_ns: u64, kind: &str, detail: String) {
        self.failsafes.push(Event { t_s: self.t(now_ns), kind: kind.into(), detail: detail.clone() });
        self.event(now_ns, &format!("failsafe {kind}"), detail);
    }

    /// True while setpoints are to be streamed (before OFFBOARD as the priming hold, in it as the
    /// plan or a hold, and while LOITER is being asked for).
    pub fn streaming(&self) -> bool {
        matches!(
            self.phase,
            Phase::Priming { .. }
                | Phase::Arming { .. }
                | Phase::Requesting { .. }
                | Phase::Offboard { .. }
                | Phase::LoiterRequested { .. }
        )
    }

    /// True while the planner's commands are flown (in OFFBOARD, not asking for LOITER).
    pub fn following_plan(&self) -> bool {
        matches!(self.phase, Phase::Offboard { .. })
    }

    /// True while the autopilot is heard from: a HEARTBEAT has come, and some message of its own
    /// within the loss time. A HEARTBEAT lost on a lossy link beside 30 Hz ODOMETRY is a lost
    /// datagram, not a lost autopilot (at 10 % loss two HEARTBEATs in a row go missing every few
    /// minutes, and with jitter that was a 3 s gap).
    pub fn autopilot_alive(&self, now_ns: u64) -> bool {
        self.last_heartbeat_ns.is_some()
            && self.last_heard_ns.or(self.last_heartbeat_ns).is_some_and(|t| now_ns.saturating_sub(t) < self.cfg.heartbeat_loss_ns)
    }

    /// Any message of the autopilot's arrived (the HEARTBEAT calls this too).
    pub fn on_message(&mut self, now_ns: u64) {
        self.last_heard_ns = Some(now_ns);
        if self.heartbeat_lost && self.last_heartbeat_ns.is_some() {
            self.heartbeat_lost = false;
            self.event(now_ns, "autopilot", "heard again".into());
        }
    }

    pub fn on_heartbeat(&mut self, now_ns: u64, custom_mode: u32, armed: bool) {
        let mode = Px4Mode::from_custom_mode(custom_mode);
        if self.first_heartbeat_ns.is_none() {
            self.first_heartbeat_ns = Some(now_ns);
            self.event(now_ns, "autopilot", format!("first HEARTBEAT, mode {}, {}", mode.name(), if armed { "armed" } else { "disarmed" }));
        }
        if self.mode != Some(mode) {
            let from = self.mode.map_or("none".into(), |m| m.name());
            self.mode_changes.push(Event { t_s: self.t(now_ns), kind: "mode".into(), detail: mode.name() });
            self.event(now_ns, "mode", format!("{from} -> {}", mode.name()));
        }
        if armed != self.armed {
            self.event(now_ns, "arming", if armed { "armed".into() } else { "disarmed".into() });
        }
        self.on_message(now_ns);
        self.mode = Some(mode);
        self.armed = armed;
        self.last_heartbeat_ns = Some(now_ns);
        if mode.is_offboard() && self.offboard_heartbeat_ns.is_none() && self.offboard_requests > 0 {
            self.offboard_heartbeat_ns = Some(now_ns);
        }
        match self.phase.clone() {
            Phase::Requesting { .. } if mode.is_offboard() => {
                self.enter_offboard(now_ns, true);
            }
            Phase::Offboard { since_ns, confirmed } => {
                if mode.is_offboard() {
                    if !confirmed {
                        self.phase = Phase::Offboard { since_ns, confirmed: true };
                    }
                } else if confirmed || now_ns.saturating_sub(since_ns) > self.cfg.confirm_grace_ns {
                    let reason =
                        format!("the vehicle left OFFBOARD for {} (pilot or autopilot failsafe): commanding stopped for good", mode.name());
                    self.release(now_ns, reason);
                }
            }
            Phase::LoiterRequested { .. } if !mode.is_offboard() => {
                self.release(now_ns, format!("the vehicle is in {} after the planner-loss hold request", mode.name()));
            }
            _ => {}
        }
    }

    pub fn on_ack(&mut self, now_ns: u64, command: u16, result: u8) {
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
                    self.event(now_ns, "offboard", format!("DO_SET_MODE OFFBOARD refused (MAV_RESULT {result}), attempt {attempt}"));
                    self.phase = Phase::Requesting { attempt, sent_ns, refused_ns: Some(now_ns) };
                }
            }
            Phase::Arming { attempt, sent_ns, .. } if command == CMD_COMPONENT_ARM_DISARM => {
                if accepted {
                    self.event(now_ns, "arming", "arm command accepted".into());
                    self.armed = true;
                    self.phase = Phase::Priming { since_ns: 0, told_operator: true };
                } else {
                    self.event(now_ns, "arming", format!("arm command refused (MAV_RESULT {result}), attempt {attempt}"));
                    self.phase = Phase::Arming { attempt, sent_ns, refused_ns: Some(now_ns) };
                }
            }
            Phase::LoiterRequested { attempt, .. } if command == CMD_DO_SET_MODE && !accepted => {
                self.event(now_ns, "loiter", format!("DO_SET_MODE AUTO.LOITER refused (MAV_RESULT {result}), attempt {attempt}"));
            }
            _ => {}
        }
    }

    fn enter_offboard(&mut self, now_ns: u64, confirmed: bool) {
        let since = self.first_heartbeat_ns.map_or(0.0, |t| now_ns.saturating_sub(t) as f64 * 1e-9);
        self.event(
            now_ns,
            "offboard",
            format!("OFFBOARD {} {since:.3} s after the first HEARTBEAT", if confirmed { "in the HEARTBEAT" } else { "accepted" }),
        );
        self.phase = Phase::Offboard { since_ns: now_ns, confirmed };
    }

    fn release(&mut self, now_ns: u64, reason: String) {
        self.event(now_ns, "released", reason.clone());
        self.phase = Phase::Released { reason };
    }

    /// Advances the machine; `have_position` once a vehicle state is known, `last_command_ns` the
    /// receipt of the latest planner command. Returns what to send.
    pub fn step(&mut self, now_ns: u64, have_position: bool, last_command_ns: Option<u64>) -> Option<Action> {
        if self.last_heartbeat_ns.is_some() && !self.autopilot_alive(now_ns) && !self.heartbeat_lost {
            self.heartbeat_lost = true;
            let ms = now_ns.saturating_sub(self.last_heard_ns.or(self.last_heartbeat_ns).unwrap_or(now_ns)) / 1_000_000;
            self.failsafe(
                now_ns,
                "autopilot_heartbeat_lost",
                format!("nothing from the autopilot for {ms} ms: no states published until it is heard again"),
            );
        }
        let alive = self.autopilot_alive(now_ns);
        match self.phase.clone() {
            Phase::WaitAutopilot => {
                if alive && have_position {
                    self.event(now_ns, "priming", "streaming hold setpoints at the current position".into());
                    self.phase = Phase::Priming { since_ns: now_ns, told_operator: false };
                }
                None
            }
            Phase::Priming { since_ns, told_operator } => {
                // since_ns 0: re-entered after arming (already primed).
                if since_ns != 0 && now_ns.saturating_sub(since_ns) < self.cfg.prime_ns || !alive {
                    return None;
                }
                if self.armed {
                    self.offboard_requests += 1;
                    self.phase = Phase::Requesting { attempt: 1, sent_ns: now_ns, refused_ns: None };
                    self.event(now_ns, "offboard", "DO_SET_MODE OFFBOARD, attempt 1".into());
                    Some(Action::SetMode { mode: Px4Mode::OFFBOARD, attempt: 1 })
                } else if self.cfg.arm {
                    self.phase = Phase::Arming { attempt: 1, sent_ns: now_ns, refused_ns: None };
                    self.event(now_ns, "arming", "COMPONENT_ARM_DISARM arm, attempt 1".into());
                    Some(Action::Arm { attempt: 1 })
                } else {
                    if !told_operator {
                        self.event(now_ns, "arming", "vehicle disarmed: waiting for the operator to arm (or run with --arm)".into());
                        self.phase = Phase::Priming { since_ns, told_operator: true };
                    }
                    None
                }
            }
            Phase::Arming { attempt, sent_ns, refused_ns } => {
                if self.armed {
                    self.phase = Phase::Priming { since_ns: 0, told_operator: true };
                    return None;
                }
                let due = match refused_ns {
                    Some(r) => now_ns.saturating_sub(r) >= self.cfg.retry_delay_ns,
                    None => now_ns.saturating_sub(sent_ns) >= self.cfg.ack_timeout_ns,
                };
                if !due {
                    return None;
                }
                if attempt >= self.cfg.max_attempts {
                    self.give_up(now_ns, format!("arming refused {attempt} times"));
                    return None;
                }
                self.phase = Phase::Arming { attempt: attempt + 1, sent_ns: now_ns, refused_ns: None };
                Some(Action::Arm { attempt: attempt + 1 })
            }
            Phase::Requesting { attempt, sent_ns, refused_ns } => {
                let due = match refused_ns {
                    Some(r) => now_ns.saturating_sub(r) >= self.cfg.retry_delay_ns,
                    None => now_ns.saturating_sub(sent_ns) >= self.cfg.ack_timeout_ns,
                };
                if !due {
                    return None;
                }
                if attempt >= self.cfg.max_attempts {
                    self.give_up(now_ns, format!("OFFBOARD refused or unanswered {attempt} times"));
                    return None;
                }
                self.offboard_requests += 1;
                self.event(now_ns, "offboard", format!("DO_SET_MODE OFFBOARD, attempt {}", attempt + 1));
                self.phase = Phase::Requesting { attempt: attempt + 1, sent_ns: now_ns, refused_ns: None };
                Some(Action::SetMode { mode: Px4Mode::OFFBOARD, attempt: attempt + 1 })
            }
            Phase::Offboard { since_ns, .. } => {
                let last = last_command_ns.unwrap_or(0).max(since_ns);
                if now_ns.saturating_sub(last) >= self.cfg.planner_loss_ns {
                    let s = now_ns.saturating_sub(last) as f64 * 1e-9;
                    self.failsafe(now_ns, "planner_loss", format!("no planner command for {s:.2} s: holding, asking for AUTO.LOITER"));
                    self.phase = Phase::LoiterRequested { attempt: 1, sent_ns: now_ns };
                    return Some(Action::SetMode { mode: Px4Mode::LOITER, attempt: 1 });
                }
                None
            }
            Phase::LoiterRequested { attempt, sent_ns } => {
                // Unanswered or refused: ask again (a hold is streamed meanwhile).
                if now_ns.saturating_sub(sent_ns) >= self.cfg.ack_timeout_ns && attempt < self.cfg.max_attempts {
                    self.phase = Phase::LoiterRequested { attempt: attempt + 1, sent_ns: now_ns };
                    return Some(Action::SetMode { mode: Px4Mode::LOITER, attempt: attempt + 1 });
                }
                None
            }
            Phase::Released { .. } | Phase::GaveUp { .. } => None,
        }
    }

    fn give_up(&mut self, now_ns: u64, reason: String) {
        self.failsafe(now_ns, "gave_up", format!("{reason}: no setpoints streamed from now on"));
        self.phase = Phase::GaveUp { reason };
    }

    pub fn phase_name(&self) -> &'static str {
        match self.phase {
            Phase::WaitAutopilot => "wait_autopilot",
            Phase::Priming { .. } => "priming",
            Phase::Arming { .. } => "arming",
            Phase::Requesting { .. } => "requesting",
            Phase::Offboard { .. } => "offboard",
            Phase::LoiterRequested { .. } => "loiter_requested",
            Phase::Released { .. } => "released",
            Phase::GaveUp { .. } => "gave_up",
        }
    }
}

#[cfg(test)]
mod tests;
