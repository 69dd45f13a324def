//! PX4's custom modes as carried in HEARTBEAT `custom_mode` and MAV_CMD_DO_SET_MODE.
//!
//! `custom_mode` = `main << 16 | sub << 24` (PX4's `px4_custom_mode` union: bits 16-23 the main
//! mode, bits 24-31 the sub mode). DO_SET_MODE carries `param1` = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
//! `param2` = main mode, `param3` = sub mode.

pub const MAIN_MANUAL: u8 = 1;
pub const MAIN_ALTCTL: u8 = 2;
pub const MAIN_POSCTL: u8 = 3;
pub const MAIN_AUTO: u8 = 4;
pub const MAIN_ACRO: u8 = 5;
pub const MAIN_OFFBOARD: u8 = 6;
pub const MAIN_STABILIZED: u8 = 7;

pub const SUB_AUTO_READY: u8 = 1;
pub const SUB_AUTO_TAKEOFF: u8 = 2;
pub const SUB_AUTO_LOITER: u8 = 3;
pub const SUB_AUTO_MISSION: u8 = 4;
pub const SUB_AUTO_RTL: u8 = 5;
pub const SUB_AUTO_LAND: u8 = 6;

/// A PX4 mode (main, sub).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Px4Mode {
    pub main: u8,
    pub sub: u8,
}

impl Px4Mode {
    pub const OFFBOARD: Px4Mode = Px4Mode { main: MAIN_OFFBOARD, sub: 0 };
    pub const LOITER: Px4Mode = Px4Mode { main: MAIN_AUTO, sub: SUB_AUTO_LOITER };
    pub const POSCTL: Px4Mode = Px4Mode { main: MAIN_POSCTL, sub: 0 };
    pub const TAKEOFF: Px4Mode = Px4Mode { main: MAIN_AUTO, sub: SUB_AUTO_TAKEOFF };
    pub const RTL: Px4Mode = Px4Mode { main: MAIN_AUTO, sub: SUB_AUTO_RTL };
    pub const LAND: Px4Mode = Px4Mode { main: MAIN_AUTO, sub: SUB_AUTO_LAND };
    pub const MISSION: Px4Mode = Px4Mode { main: MAIN_AUTO, sub: SUB_AUTO_MISSION };

    /// The mode of a PX4 name ([`Px4Mode::name`]'s inverse for the named modes).
    pub fn from_name(name: &str) -> Option<Self> {
        let name = name.trim().to_ascii_uppercase();
        let mains = [MAIN_MANUAL, MAIN_ALTCTL, MAIN_POSCTL, MAIN_ACRO, MAIN_OFFBOARD, MAIN_STABILIZED, 8];
        let subs = [SUB_AUTO_READY, SUB_AUTO_TAKEOFF, SUB_AUTO_LOITER, SUB_AUTO_MISSION, SUB_AUTO_RTL, SUB_AUTO_LAND, 7, 8, 9];
        mains
            .iter()
            .map(|&main| Px4Mode { main, sub: 0 })
            .chain(subs.iter().map(|&sub| Px4Mode { main: MAIN_AUTO, sub }))
            .find(|m| m.name() == name)
    }

    pub fn from_custom_mode(custom_mode: u32) -> Self {
        Px4Mode { main: ((custom_mode >> 16) & 0xff) as u8, sub: ((custom_mode >> 24) & 0xff) as u8 }
    }

    pub fn custom_mode(self) -> u32 {
        ((self.main as u32) << 16) | ((self.sub as u32) << 24)
    }

    pub fn is_offboard(self) -> bool {
        self.main == MAIN_OFFBOARD
    }

    /// PX4's name, e.g. `OFFBOARD`, `AUTO.LOITER`.
    pub fn name(self) -> String {
        let main = match self.main {
            MAIN_MANUAL => "MANUAL",
            MAIN_ALTCTL => "ALTCTL",
            MAIN_POSCTL => "POSCTL",
            MAIN_AUTO => "AUTO",
            MAIN_ACRO => "ACRO",
            MAIN_OFFBOARD => "OFFBOARD",
            MAIN_STABILIZED => "STABILIZED",
            8 => "RATTITUDE",
            _ => return format!("main{}.sub{}", self.main, self.sub),
        };
        if self.main != MAIN_AUTO {
            return main.to_string();
        }
        let sub = match self.sub {
            SUB_AUTO_READY => "READY",
            SUB_AUTO_TAKEOFF => "TAKEOFF",
            SUB_AUTO_LOITER => "LOITER",
            SUB_AUTO_MISSION => "MISSION",
            SUB_AUTO_RTL => "RTL",
            SUB_AUTO_LAND => "LAND",
            7 => "RTGS",
            8 => "FOLLOW_TARGET",
            9 => "PRECLAND",
            s => return format!("AUTO.sub{s}"),
        };
        format!("AUTO.{sub}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encoding_matches_px4() {
        // PX4: OFFBOARD is 0x00060000, AUTO.LOITER 0x03040000.
        assert_eq!(Px4Mode::OFFBOARD.custom_mode(), 0x0006_0000);
        assert_eq!(Px4Mode::LOITER.custom_mode(), 0x0304_0000);
        assert_eq!(Px4Mode::from_custom_mode(0x0304_0000), Px4Mode::LOITER);
        assert_eq!(Px4Mode::LOITER.name(), "AUTO.LOITER");
        assert_eq!(Px4Mode::POSCTL.name(), "POSCTL");
        assert!(Px4Mode::from_custom_mode(0x0006_0000).is_offboard());
        for m in [Px4Mode::LOITER, Px4Mode::POSCTL, Px4Mode::OFFBOARD, Px4Mode::RTL, Px4Mode::LAND, Px4Mode::TAKEOFF, Px4Mode::MISSION] {
            assert_eq!(Px4Mode::from_name(&m.name()), Some(m));
        }
        assert_eq!(Px4Mode::from_name("auto.loiter"), Some(Px4Mode::LOITER));
        assert_eq!(Px4Mode::from_name("HOVER"), None);
        // Every name `--takeover-from` accepts is a mode.
        let all = ["AUTO.LOITER", "AUTO.MISSION", "AUTO.READY", "AUTO.FOLLOW_TARGET", "AUTO.PRECLAND"].join(",");
        let a = <runtime::cli::BridgeArgs as clap::Parser>::try_parse_from(["px4_bridge", "--takeover-from", &all]).unwrap();
        assert_eq!(a.takeover_from.len(), 5);
        for n in &a.takeover_from {
            assert!(Px4Mode::from_name(n).is_some(), "{n}");
        }
    }
}
