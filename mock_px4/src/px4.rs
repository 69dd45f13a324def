//! PX4's modes and offboard rules, as the mock enforces them.
//!
//! - OFFBOARD is refused unless setpoints arrived at more than 2 Hz over the last second.
//! - In OFFBOARD, no setpoint for `COM_OF_LOSS_T` (1 s) is a failsafe to AUTO.LOITER (PX4's
//!   `COM_OBL_RC_ACT` "position hold").
//! - Setpoints in a frame other than MAV_FRAME_LOCAL_NED are ignored (counted).
//! - `custom_mode` = main mode in bits 16-23, sub mode in bits 24-31.

use std::collections::VecDeque;

use serde::Serialize;

pub const MAIN_MANUAL: u8 = 1;
pub const MAIN_ALTCTL: u8 = 2;
pub const MAIN_POSCTL: u8 = 3;
pub const MAIN_AUTO: u8 = 4;
pub const MAIN_ACRO: u8 = 5;
pub const MAIN_OFFBOARD: u8 = 6;
pub const SUB_LOITER: u8 = 3;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mode {
    pub main: u8,
    pub sub: u8,
}

impl Mode {
    pub const OFFBOARD: Mode = Mode { main: MAIN_OFFBOARD, sub: 0 };
    pub const LOITER: Mode = Mode { main: MAIN_AUTO, sub: SUB_LOITER };
    pub const POSCTL: Mode = Mode { main: MAIN_POSCTL, sub: 0 };

    pub fn custom_mode(self) -> u32 {
        ((self.main as u32) << 16) | ((self.sub as u32) << 24)
    }

    pub fn name(self) -> String {
        match (self.main, self.sub) {
            (MAIN_MANUAL, _) => "MANUAL".into(),
            (MAIN_ALTCTL, _) => "ALTCTL".into(),
            (MAIN_POSCTL, _) => "POSCTL".into(),
            (MAIN_AUTO, SUB_LOITER) => "AUTO.LOITER".into(),
            (MAIN_AUTO, s) => format!("AUTO.sub{s}"),
            (MAIN_ACRO, _) => "ACRO".into(),
            (MAIN_OFFBOARD, _) => "OFFBOARD".into(),
            (m, s) => format!("main{m}.sub{s}"),
        }
    }

    /// Modes the mock flies (the others are refused as unsupported).
    pub fn known(self) -> bool {
        matches!(self.main, MAIN_MANUAL | MAIN_ALTCTL | MAIN_POSCTL | MAIN_ACRO | MAIN_OFFBOARD) || self == Mode::LOITER
    }

    pub fn parse(s: &str) -> Result<Mode, String> {
        match s {
            "loiter" | "AUTO.LOITER" => Ok(Mode::LOITER),
            "posctl" | "POSCTL" => Ok(Mode::POSCTL),
            "manual" | "MANUAL" => Ok(Mode { main: MAIN_MANUAL, sub: 0 }),
            "altctl" | "ALTCTL" => Ok(Mode { main: MAIN_ALTCTL, sub: 0 }),
            _ => Err(format!("{s:?}: expected loiter, posctl, altctl or manual")),
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct ModeChange {
    pub t_s: f64,
    pub mode: String,
    pub reason: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct Failsafe {
    pub t_s: f64,
    pub kind: String,
    pub detail: String,
}

/// The mode logic; times in ns since the mock's start.
pub struct ModeLogic {
    pub mode: Mode,
    pub armed: bool,
    pub of_loss_ns: u64,
    setpoints: VecDeque<u64>,
    pub last_setpoint_ns: Option<u64>,
    pub timeline: Vec<ModeChange>,
    pub failsafes: Vec<Failsafe>,
    pub first_offboard_ns: Option<u64>,
}

/// MAV_RESULT values.
pub const ACCEPTED: u8 = 0;
pub const TEMPORARILY_REJECTED: u8 = 1;
pub const UNSUPPORTED: u8 = 3;

impl ModeLogic {
    pub fn new(mode: Mode, armed: bool, of_loss_ns: u64) -> Self {
        let timeline = vec![ModeChange { t_s: 0.0, mode: mode.name(), reason: "start".into() }];
        Self {
            mode,
            armed,
            of_loss_ns,
            setpoints: VecDeque::new(),
            last_setpoint_ns: None,
            timeline,
            failsafes: Vec::new(),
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

    /// MAV_CMD_DO_SET_MODE; returns the MAV_RESULT.
    pub fn request_mode(&mut self, now: u64, mode: Mode, from: String) -> u8 {
        if !mode.known() {
            return UNSUPPORTED;
        }
        if mode == Mode::OFFBOARD {
            let n = self.recent_setpoints(now);
            // "More than 2 Hz over the last second".
            if n <= 2 {
                eprintln!("[mock_px4] {:.3} s: OFFBOARD refused: {n} setpoints in the last second", now as f64 * 1e-9);
                return TEMPORARILY_REJECTED;
            }
        }
        self.set_mode(now, mode, format!("DO_SET_MODE from {from}"));
        ACCEPTED
    }

    /// The offboard-loss failsafe.
    pub fn tick(&mut self, now: u64) {
        if self.mode == Mode::OFFBOARD {
            let since = now.saturating_sub(self.last_setpoint_ns.unwrap_or(0));
            if since > self.of_loss_ns {
                let detail =
                    format!("no setpoint for {:.0} ms (COM_OF_LOSS_T {:.1} s)", since as f64 * 1e-6, self.of_loss_ns as f64 * 1e-9);
                eprintln!("[mock_px4] {:.3} s: failsafe offboard_loss: {detail}", now as f64 * 1e-9);
                self.failsafes.push(Failsafe { t_s: now as f64 * 1e-9, kind: "offboard_loss".into(), detail });
                self.set_mode(now, Mode::LOITER, "failsafe: offboard setpoints lost".into());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn offboard_needs_more_than_2_hz_and_falls_back_after_the_loss_time() {
        let mut m = ModeLogic::new(Mode::LOITER, true, 1_000 * MS);
        assert_eq!(m.request_mode(0, Mode::OFFBOARD, "t".into()), TEMPORARILY_REJECTED);
        m.on_setpoint(100 * MS);
        m.on_setpoint(500 * MS);
        assert_eq!(m.request_mode(600 * MS, Mode::OFFBOARD, "t".into()), TEMPORARILY_REJECTED, "2 in 1 s is not > 2 Hz");
        m.on_setpoint(700 * MS);
        assert_eq!(m.request_mode(800 * MS, Mode::OFFBOARD, "t".into()), ACCEPTED);
        m.tick(1_600 * MS);
        assert_eq!(m.mode, Mode::OFFBOARD);
        m.tick(1_701 * MS);
        assert_eq!(m.mode, Mode::LOITER);
        assert_eq!(m.failsafes.len(), 1);
        // Old setpoints do not count.
        assert_eq!(m.request_mode(5_000 * MS, Mode::OFFBOARD, "t".into()), TEMPORARILY_REJECTED);
        assert_eq!(Mode::LOITER.custom_mode(), 0x0304_0000);
        assert_eq!(m.request_mode(5_000 * MS, Mode { main: 4, sub: 4 }, "t".into()), UNSUPPORTED);
    }
}
