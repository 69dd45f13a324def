//! PX4's modes and the commander's rules, as the mock enforces them (PX4's `commander`:
//! `Commander.cpp`, `failsafe/failsafe.cpp`, `ModeUtil/mode_requirements.cpp`).
//!
//! - OFFBOARD is refused unless setpoints arrived at more than 2 Hz over the last second. PX4
//!   accepts it on the ground (armed or not: an offboard takeoff is the MAVSDK way), so does the
//!   mock; a vehicle armed on the ground that does not take off is disarmed after
//!   `COM_DISARM_PRFLT`.
//! - In OFFBOARD, no setpoint for `COM_OF_LOSS_T` is the offboard-loss failsafe, at once (PX4's
//!   mode fallback cannot be deferred by `COM_FAIL_ACT_T`), to what `COM_OBL_RC_ACT` says: 0
//!   Position, 1 Altitude, 2 Stabilized (these need manual control; without it PX4 carries out
//!   `NAV_RCL_ACT`: 1 Hold, 2 Return (default), 3 Land, 5 Terminate, 6 Disarm, 7 Hold), 3 Return,
//!   4 Land, 5 Hold, 6 Terminate, 7 Disarm.
//! - Manual control (an RC) exists only when a pilot does: a manual start mode or a pilot hook.
//!   The manual modes are refused without it (PX4: the mode cannot run).
//! - Arming only on the ground and not in AUTO.RTL / AUTO.LAND; disarming in the air only with
//!   PX4's force code (param2 = 21196); landed for `COM_DISARM_LAND` after a flight, disarmed.
//! - `custom_mode` = main mode in bits 16-23, sub mode in bits 24-31.

use std::collections::VecDeque;

use runtime::run_report::mock_px4::{ArmingChange, ArmingReason, CommandResult, Failsafe, FailsafeKind, LandedState, ModeChange};

pub const MAIN_MANUAL: u8 = 1;
pub const MAIN_ALTCTL: u8 = 2;
pub const MAIN_POSCTL: u8 = 3;
pub const MAIN_AUTO: u8 = 4;
pub const MAIN_ACRO: u8 = 5;
pub const MAIN_OFFBOARD: u8 = 6;
pub const MAIN_STABILIZED: u8 = 7;
pub const SUB_TAKEOFF: u8 = 2;
pub const SUB_LOITER: u8 = 3;
pub const SUB_MISSION: u8 = 4;
pub const SUB_RTL: u8 = 5;
pub const SUB_LAND: u8 = 6;

/// PX4's force code for disarming in the air (MAV_CMD_COMPONENT_ARM_DISARM param2).
pub const FORCE_DISARM: f32 = 21196.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mode {
    pub main: u8,
    pub sub: u8,
}

impl Mode {
    pub const OFFBOARD: Mode = Mode { main: MAIN_OFFBOARD, sub: 0 };
    pub const LOITER: Mode = Mode { main: MAIN_AUTO, sub: SUB_LOITER };
    pub const TAKEOFF: Mode = Mode { main: MAIN_AUTO, sub: SUB_TAKEOFF };
    pub const RTL: Mode = Mode { main: MAIN_AUTO, sub: SUB_RTL };
    pub const LAND: Mode = Mode { main: MAIN_AUTO, sub: SUB_LAND };
    pub const POSCTL: Mode = Mode { main: MAIN_POSCTL, sub: 0 };
    pub const ALTCTL: Mode = Mode { main: MAIN_ALTCTL, sub: 0 };
    pub const MANUAL: Mode = Mode { main: MAIN_MANUAL, sub: 0 };
    pub const STABILIZED: Mode = Mode { main: MAIN_STABILIZED, sub: 0 };

    pub fn custom_mode(self) -> u32 {
        ((self.main as u32) << 16) | ((self.sub as u32) << 24)
    }

    pub fn name(self) -> String {
        match (self.main, self.sub) {
            (MAIN_MANUAL, _) => "MANUAL".into(),
            (MAIN_ALTCTL, _) => "ALTCTL".into(),
            (MAIN_POSCTL, _) => "POSCTL".into(),
            (MAIN_AUTO, SUB_TAKEOFF) => "AUTO.TAKEOFF".into(),
            (MAIN_AUTO, SUB_LOITER) => "AUTO.LOITER".into(),
            (MAIN_AUTO, SUB_MISSION) => "AUTO.MISSION".into(),
            (MAIN_AUTO, SUB_RTL) => "AUTO.RTL".into(),
            (MAIN_AUTO, SUB_LAND) => "AUTO.LAND".into(),
            (MAIN_AUTO, s) => format!("AUTO.sub{s}"),
            (MAIN_ACRO, _) => "ACRO".into(),
            (MAIN_OFFBOARD, _) => "OFFBOARD".into(),
            (MAIN_STABILIZED, _) => "STABILIZED".into(),
            (m, s) => format!("main{m}.sub{s}"),
        }
    }

    /// Modes the mock flies (the others are refused as unsupported: no mission is loaded).
    pub fn known(self) -> bool {
        matches!(self.main, MAIN_MANUAL | MAIN_ALTCTL | MAIN_POSCTL | MAIN_ACRO | MAIN_OFFBOARD | MAIN_STABILIZED)
            || matches!(self, Mode::LOITER | Mode::TAKEOFF | Mode::RTL | Mode::LAND)
    }

    /// Modes flown with the sticks (PX4: they need manual control).
    pub fn manual(self) -> bool {
        matches!(self.main, MAIN_MANUAL | MAIN_ALTCTL | MAIN_POSCTL | MAIN_ACRO | MAIN_STABILIZED)
    }

    pub fn parse(s: &str) -> Result<Mode, String> {
        match s {
            "loiter" | "AUTO.LOITER" => Ok(Mode::LOITER),
            "posctl" | "POSCTL" => Ok(Mode::POSCTL),
            "manual" | "MANUAL" => Ok(Mode::MANUAL),
            "altctl" | "ALTCTL" => Ok(Mode::ALTCTL),
            "stabilized" | "STABILIZED" => Ok(Mode::STABILIZED),
            "rtl" | "AUTO.RTL" => Ok(Mode::RTL),
            "land" | "AUTO.LAND" => Ok(Mode::LAND),
            "takeoff" | "AUTO.TAKEOFF" => Ok(Mode::TAKEOFF),
            "offboard" | "OFFBOARD" => Ok(Mode::OFFBOARD),
            _ => Err(format!("{s:?}: expected loiter, posctl, altctl, manual, stabilized, rtl, land, takeoff or offboard")),
        }
    }
}

/// What a failsafe does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    Mode(Mode),
    /// Motors off where it is (Terminate, Disarm): the vehicle falls.
    Disarm,
    None,
}

/// `NAV_RCL_ACT`'s action (PX4's `fromNavDllOrRclActParam`; an invalid one ends in Return as the
/// mode fallback's last check does).
pub fn rc_loss_action(nav_rcl_act: i32) -> Action {
    match nav_rcl_act {
        1 | 7 => Action::Mode(Mode::LOITER),
        3 => Action::Mode(Mode::LAND),
        5 | 6 => Action::Disarm,
        _ => Action::Mode(Mode::RTL),
    }
}

/// `COM_OBL_RC_ACT`'s action with or without manual control.
pub fn offboard_loss_action(com_obl_rc_act: i32, manual_control: bool, nav_rcl_act: i32) -> Action {
    let manual = |m: Mode| if manual_control { Action::Mode(m) } else { rc_loss_action(nav_rcl_act) };
    match com_obl_rc_act {
        1 => manual(Mode::ALTCTL),
        2 => manual(Mode::STABILIZED),
        3 => Action::Mode(Mode::RTL),
        4 => Action::Mode(Mode::LAND),
        5 => Action::Mode(Mode::LOITER),
        6 | 7 => Action::Disarm,
        _ => manual(Mode::POSCTL),
    }
}

/// `NAV_DLL_ACT`'s action (0: disabled).
pub fn datalink_loss_action(nav_dll_act: i32) -> Action {
    match nav_dll_act {
        1 => Action::Mode(Mode::LOITER),
        2 => Action::Mode(Mode::RTL),
        3 => Action::Mode(Mode::LAND),
        5 | 6 => Action::Disarm,
        _ => Action::None,
    }
}

/// The mode logic; times in ns since the mock's start.
pub struct Commander {
    pub mode: Mode,
    pub armed: bool,
    pub landed: LandedState,
    /// A pilot with an RC is there (manual control signal).
    pub manual_control: bool,
    setpoints: VecDeque<u64>,
    pub last_setpoint_ns: Option<u64>,
    pub armed_at_ns: u64,
    /// Taken off since the last arming (PX4's `_have_taken_off_since_arming`).
    pub taken_off: bool,
    /// On the ground since (the land detector's timer).
    pub on_ground_since_ns: Option<u64>,
    pub timeline: Vec<ModeChange>,
    pub failsafes: Vec<Failsafe>,
    pub arming: Vec<ArmingChange>,
    pub first_offboard_ns: Option<u64>,
}

impl Commander {
    pub fn new(mode: Mode, armed: bool, landed: LandedState, manual_control: bool) -> Self {
        let timeline = vec![ModeChange { t_s: 0.0, mode: mode.name(), reason: "start".into() }];
        Self {
            mode,
            armed,
            landed,
            manual_control,
            setpoints: VecDeque::new(),
            last_setpoint_ns: None,
            armed_at_ns: 0,
            taken_off: armed && landed != LandedState::OnGround,
            on_ground_since_ns: if landed == LandedState::OnGround { Some(0) } else { None },
            timeline,
            failsafes: Vec::new(),
            arming: Vec::new(),
            first_offboard_ns: None,
        }
    }

    /// A valid setpoint (LOCAL_NED, for this system) arrived.
    pub fn on_setpoint(&mut self, now: u64) {
        self.setpoints.push_back(now);
        self.last_setpoint_ns = Some(now);
        self.trim(now);
    }

    fn trim(&mut self, now: u64) {
        while self.setpoints.front().is_some_and(|t| now.saturating_sub(*t) > 1_000_000_000) {
            self.setpoints.pop_front();
        }
    }

    /// Setpoints received over the last second.
    pub fn recent_setpoints(&mut self, now: u64) -> usize {
        self.trim(now);
        self.setpoints.len()
    }

    pub fn on_ground(&self) -> bool {
        self.landed == LandedState::OnGround
    }

    pub fn set_mode(&mut self, now: u64, mode: Mode, reason: String) {
        if mode == self.mode {
            return;
        }
        eprintln!("[mock_px4] {:.3} s: mode {} -> {} ({reason})", now as f64 * 1e-9, self.mode.name(), mode.name());
        if mode == Mode::OFFBOARD && self.first_offboard_ns.is_none() {
            self.first_offboard_ns = Some(now);
        }
        self.mode = mode;
        self.timeline.push(ModeChange { t_s: now as f64 * 1e-9, mode: mode.name(), reason });
    }

    pub fn set_armed(&mut self, now: u64, armed: bool, reason: ArmingReason) {
        if armed == self.armed {
            return;
        }
        eprintln!("[mock_px4] {:.3} s: {} ({reason:?})", now as f64 * 1e-9, if armed { "armed" } else { "disarmed" });
        self.armed = armed;
        if armed {
            self.armed_at_ns = now;
            self.taken_off = false;
        }
        self.arming.push(ArmingChange { t_s: now as f64 * 1e-9, armed, reason });
    }

    /// MAV_CMD_DO_SET_MODE.
    pub fn request_mode(&mut self, now: u64, mode: Mode, from: String) -> CommandResult {
        if !mode.known() {
            return CommandResult::Unsupported;
        }
        if mode.manual() && !self.manual_control {
            eprintln!("[mock_px4] {:.3} s: {} refused: no manual control", now as f64 * 1e-9, mode.name());
            return CommandResult::TemporarilyRejected;
        }
        if mode == Mode::OFFBOARD {
            let n = self.recent_setpoints(now);
            // "More than 2 Hz over the last second".
            if n <= 2 {
                eprintln!("[mock_px4] {:.3} s: OFFBOARD refused: {n} setpoints in the last second", now as f64 * 1e-9);
                return CommandResult::TemporarilyRejected;
            }
        }
        self.set_mode(now, mode, format!("DO_SET_MODE from {from}"));
        CommandResult::Accepted
    }

    /// MAV_CMD_COMPONENT_ARM_DISARM.
    pub fn request_arming(&mut self, now: u64, arm: bool, force: bool) -> CommandResult {
        if arm == self.armed {
            return CommandResult::Accepted;
        }
        if arm {
            // PX4's mode_req_prevent_arming (Return, Land), manual modes need the sticks, OFFBOARD
            // its signal; and a multicopter arms on the ground only.
            let refused = if !self.on_ground() {
                Some("not landed")
            } else if matches!(self.mode, Mode::RTL | Mode::LAND) {
                Some("arming is not allowed in this mode")
            } else if self.mode.manual() && !self.manual_control {
                Some("no manual control")
            } else if self.mode == Mode::OFFBOARD && self.recent_setpoints(now) <= 2 {
                Some("no offboard signal")
            } else {
                None
            };
            if let Some(why) = refused {
                eprintln!("[mock_px4] {:.3} s: arming refused: {why}", now as f64 * 1e-9);
                return CommandResult::TemporarilyRejected;
            }
        } else if !self.on_ground() && !force {
            eprintln!("[mock_px4] {:.3} s: disarming refused: in the air (force with param2 = 21196)", now as f64 * 1e-9);
            return CommandResult::TemporarilyRejected;
        }
        self.set_armed(now, arm, ArmingReason::Command);
        CommandResult::Accepted
    }

    /// Carries out a failsafe.
    pub fn act(&mut self, now: u64, kind: FailsafeKind, what: String, action: Action) {
        let detail = match action {
            Action::Mode(m) => format!("{what} -> {}", m.name()),
            Action::Disarm => format!("{what} -> motors off"),
            Action::None => format!("{what} -> no action"),
        };
        eprintln!("[mock_px4] {:.3} s: failsafe {}: {detail}", now as f64 * 1e-9, kind_name(kind));
        self.failsafes.push(Failsafe { t_s: now as f64 * 1e-9, kind, detail });
        match action {
            Action::Mode(m) => self.set_mode(now, m, format!("failsafe: {}", kind_name(kind))),
            Action::Disarm => self.set_armed(now, false, ArmingReason::Failsafe),
            Action::None => {}
        }
    }

    /// The offboard-loss check; `params` are (COM_OF_LOSS_T [s], COM_OBL_RC_ACT, NAV_RCL_ACT).
    pub fn check_offboard_loss(&mut self, now: u64, of_loss_t: f64, obl_rc_act: i32, nav_rcl_act: i32) {
        if self.mode != Mode::OFFBOARD {
            return;
        }
        let since = now.saturating_sub(self.last_setpoint_ns.unwrap_or(0));
        if since as f64 * 1e-9 <= of_loss_t {
            return;
        }
        let action = offboard_loss_action(obl_rc_act, self.manual_control, nav_rcl_act);
        if !self.armed {
            // Nothing to save: PX4's mode fallback still leaves OFFBOARD.
            let m = match action {
                Action::Mode(m) => m,
                _ => Mode::LOITER,
            };
            self.set_mode(now, m, "offboard signal lost (disarmed)".into());
            return;
        }
        let what = format!(
            "no setpoint for {:.0} ms (COM_OF_LOSS_T {:.1} s), COM_OBL_RC_ACT {obl_rc_act}{}",
            since as f64 * 1e-6,
            of_loss_t,
            if obl_rc_act <= 2 && !self.manual_control { format!(", no manual control: NAV_RCL_ACT {nav_rcl_act}") } else { String::new() }
        );
        self.act(now, FailsafeKind::OffboardLoss, what, action);
    }
}

pub fn kind_name(k: FailsafeKind) -> &'static str {
    match k {
        FailsafeKind::OffboardLoss => "offboard_loss",
        FailsafeKind::DatalinkLoss => "datalink_loss",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn offboard_needs_more_than_2_hz_and_falls_back_after_the_loss_time() {
        let mut m = Commander::new(Mode::LOITER, true, LandedState::InAir, false);
        assert_eq!(m.request_mode(0, Mode::OFFBOARD, "t".into()), CommandResult::TemporarilyRejected);
        m.on_setpoint(100 * MS);
        m.on_setpoint(500 * MS);
        assert_eq!(m.request_mode(600 * MS, Mode::OFFBOARD, "t".into()), CommandResult::TemporarilyRejected, "2 in 1 s is not > 2 Hz");
        m.on_setpoint(700 * MS);
        assert_eq!(m.request_mode(800 * MS, Mode::OFFBOARD, "t".into()), CommandResult::Accepted);
        m.check_offboard_loss(1_600 * MS, 1.0, 5, 2);
        assert_eq!(m.mode, Mode::OFFBOARD);
        m.check_offboard_loss(1_701 * MS, 1.0, 5, 2);
        assert_eq!(m.mode, Mode::LOITER);
        assert_eq!(m.failsafes.len(), 1);
        // Old setpoints do not count.
        assert_eq!(m.request_mode(5_000 * MS, Mode::OFFBOARD, "t".into()), CommandResult::TemporarilyRejected);
        assert_eq!(Mode::LOITER.custom_mode(), 0x0304_0000);
        assert_eq!(m.request_mode(5_000 * MS, Mode { main: 4, sub: 4 }, "t".into()), CommandResult::Unsupported);
    }

    #[test]
    fn com_obl_rc_act_as_px4_reads_it() {
        // Default 0 (Position) without a pilot: NAV_RCL_ACT's Return.
        assert_eq!(offboard_loss_action(0, false, 2), Action::Mode(Mode::RTL));
        assert_eq!(offboard_loss_action(0, true, 2), Action::Mode(Mode::POSCTL));
        assert_eq!(offboard_loss_action(1, true, 2), Action::Mode(Mode::ALTCTL));
        assert_eq!(offboard_loss_action(2, false, 3), Action::Mode(Mode::LAND));
        assert_eq!(offboard_loss_action(2, false, 1), Action::Mode(Mode::LOITER));
        assert_eq!(offboard_loss_action(3, false, 2), Action::Mode(Mode::RTL));
        assert_eq!(offboard_loss_action(4, false, 2), Action::Mode(Mode::LAND));
        assert_eq!(offboard_loss_action(5, false, 2), Action::Mode(Mode::LOITER));
        assert_eq!(offboard_loss_action(6, false, 2), Action::Disarm);
        assert_eq!(offboard_loss_action(7, true, 2), Action::Disarm);
    }

    #[test]
    fn arming_is_for_the_ground_and_manual_modes_need_a_pilot() {
        let mut m = Commander::new(Mode::LOITER, false, LandedState::OnGround, false);
        assert_eq!(m.request_mode(0, Mode::POSCTL, "t".into()), CommandResult::TemporarilyRejected);
        m.set_mode(0, Mode::LAND, "t".into());
        assert_eq!(m.request_arming(0, true, false), CommandResult::TemporarilyRejected);
        m.set_mode(0, Mode::LOITER, "t".into());
        assert_eq!(m.request_arming(0, true, false), CommandResult::Accepted);
        m.landed = LandedState::InAir;
        assert_eq!(m.request_arming(MS, false, false), CommandResult::TemporarilyRejected);
        assert_eq!(m.request_arming(MS, false, true), CommandResult::Accepted);
        assert!(!m.armed);
    }
}
