//! PX4's parameters the mock flies by, with PX4's defaults, and their MAVLink encoding.
//!
//! Defaults are PX4's (the `*_params.yaml` beside each module: `mc_pos_control`'s
//! `multicopter_position_control_{gain,limits}_params.yaml`, `multicopter_autonomous_params.yaml`,
//! `multicopter_takeoff_land_params.yaml`, `commander_params.yaml`, `navigator`'s RTL and mission
//! parameters). An INT32 parameter travels in PARAM_VALUE / PARAM_SET's float field as its bits
//! (PX4's `mavlink_parameters.cpp` copies the `int32_t` into the `float` with memcpy: the "bytewise"
//! encoding MAVSDK and QGroundControl expect from PX4), never as a numeric cast.

use std::collections::BTreeMap;

/// MAV_PARAM_TYPE of a parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Real32,
    Int32,
}

/// One parameter: its value as a number (an INT32's integer value, exactly, in an f64).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Param {
    pub name: &'static str,
    pub kind: Kind,
    pub value: f64,
}

use Kind::{Int32, Real32};

/// The table, in PARAM_VALUE index order.
const DEFAULTS: &[(&str, Kind, f64)] = &[
    // mc_pos_control: limits.
    ("MPC_XY_VEL_MAX", Real32, 12.0),
    ("MPC_Z_VEL_MAX_UP", Real32, 3.0),
    ("MPC_Z_VEL_MAX_DN", Real32, 1.5),
    ("MPC_TILTMAX_AIR", Real32, 45.0),
    ("MPC_THR_HOVER", Real32, 0.5),
    ("MPC_THR_MIN", Real32, 0.12),
    ("MPC_THR_MAX", Real32, 1.0),
    ("MPC_THR_XY_MARG", Real32, 0.3),
    // mc_pos_control: gains.
    ("MPC_XY_P", Real32, 0.95),
    ("MPC_Z_P", Real32, 1.0),
    ("MPC_XY_VEL_P_ACC", Real32, 1.8),
    ("MPC_XY_VEL_I_ACC", Real32, 0.4),
    ("MPC_XY_VEL_D_ACC", Real32, 0.2),
    ("MPC_Z_VEL_P_ACC", Real32, 4.0),
    ("MPC_Z_VEL_I_ACC", Real32, 2.0),
    ("MPC_Z_VEL_D_ACC", Real32, 0.0),
    ("MPC_VELD_LP", Real32, 5.0),
    // Autonomous modes (the mock's TAKEOFF, LOITER braking, RTL, LAND).
    ("MPC_ACC_HOR_MAX", Real32, 5.0),
    ("MPC_ACC_HOR", Real32, 3.0),
    ("MPC_XY_CRUISE", Real32, 5.0),
    ("MPC_Z_V_AUTO_UP", Real32, 3.0),
    ("MPC_Z_V_AUTO_DN", Real32, 1.5),
    ("MPC_TKO_SPEED", Real32, 1.5),
    ("MPC_LAND_SPEED", Real32, 0.7),
    ("MPC_LAND_ALT1", Real32, 10.0),
    ("MPC_LAND_ALT2", Real32, 5.0),
    ("MC_YAWRATE_MAX", Real32, 200.0),
    ("MIS_TAKEOFF_ALT", Real32, 2.5),
    ("RTL_RETURN_ALT", Real32, 60.0),
    ("RTL_DESCEND_ALT", Real32, 30.0),
    ("RTL_LAND_DELAY", Real32, 0.0),
    // Commander.
    ("COM_OF_LOSS_T", Real32, 1.0),
    ("COM_OBL_RC_ACT", Int32, 0.0),
    ("COM_DISARM_PRFLT", Real32, 10.0),
    ("COM_DISARM_LAND", Real32, 2.0),
    ("COM_FAIL_ACT_T", Real32, 5.0),
    ("COM_DL_LOSS_T", Int32, 10.0),
    ("COM_RC_IN_MODE", Int32, 3.0),
    ("COM_RCL_EXCEPT", Int32, 0.0),
    ("COM_DLL_EXCEPT", Int32, 0.0),
    ("NAV_DLL_ACT", Int32, 0.0),
    ("NAV_RCL_ACT", Int32, 2.0),
    ("MAV_SYS_ID", Int32, 1.0),
];

/// The parameters in force.
#[derive(Clone, Debug)]
pub struct Params {
    table: Vec<Param>,
}

impl Default for Params {
    fn default() -> Self {
        Self { table: DEFAULTS.iter().map(|&(name, kind, value)| Param { name, kind, value }).collect() }
    }
}

impl Params {
    pub fn len(&self) -> usize {
        self.table.len()
    }

    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.table.iter().position(|p| p.name == name)
    }

    pub fn at(&self, index: usize) -> Option<Param> {
        self.table.get(index).copied()
    }

    /// A parameter's value by name; panics on a name not in the table (a typo in the mock).
    pub fn get(&self, name: &str) -> f64 {
        self.table[self.index_of(name).unwrap_or_else(|| panic!("no parameter {name}"))].value
    }

    /// Sets a parameter by name (an INT32 rounded to its integer); false if there is no such one.
    pub fn set(&mut self, name: &str, value: f64) -> bool {
        let Some(i) = self.index_of(name) else { return false };
        let p = &mut self.table[i];
        p.value = match p.kind {
            Real32 => value as f32 as f64,
            Int32 => value.round().clamp(i32::MIN as f64, i32::MAX as f64),
        };
        true
    }

    /// `NAME=VALUE` (the `--param` flag).
    pub fn set_from_arg(&mut self, arg: &str) -> Result<(), String> {
        let (name, value) = arg.split_once('=').ok_or_else(|| format!("--param {arg:?}: expected NAME=VALUE"))?;
        let value: f64 = value.trim().parse().map_err(|e| format!("--param {arg:?}: {e}"))?;
        if !value.is_finite() {
            return Err(format!("--param {arg:?}: not a finite number"));
        }
        if self.set(name.trim(), value) {
            Ok(())
        } else {
            Err(format!("--param {arg:?}: the mock has no parameter {}", name.trim()))
        }
    }

    /// Every parameter's value by name (the report's `params_in_force`).
    pub fn snapshot(&self) -> BTreeMap<String, f64> {
        self.table.iter().map(|p| (p.name.to_string(), p.value)).collect()
    }
}

/// The float field of PARAM_VALUE for `p` (an INT32's bits, as PX4 sends them).
pub fn encode(p: &Param) -> f32 {
    match p.kind {
        Real32 => p.value as f32,
        Int32 => f32::from_bits((p.value as i32) as u32),
    }
}

/// The value a PARAM_SET's float field carries for a parameter of `kind` (an INT32's bits).
pub fn decode(kind: Kind, field: f32) -> f64 {
    match kind {
        Real32 => field as f64,
        Int32 => field.to_bits() as i32 as f64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn int32_parameters_travel_as_their_bits() {
        let mut p = Params::default();
        assert!(p.set("COM_OBL_RC_ACT", 5.0));
        let q = p.at(p.index_of("COM_OBL_RC_ACT").unwrap()).unwrap();
        let field = encode(&q);
        assert_eq!(field.to_bits(), 5, "memcpy of the int32 5, not 5.0f32 ({:#x})", 5.0f32.to_bits());
        assert_eq!(decode(Int32, field), 5.0);
        assert_eq!(decode(Int32, f32::from_bits(-1i32 as u32)), -1.0);
        let v = p.at(p.index_of("MPC_XY_VEL_MAX").unwrap()).unwrap();
        assert_eq!(encode(&v), 12.0);
    }

    #[test]
    fn the_flag_sets_known_parameters_only() {
        let mut p = Params::default();
        p.set_from_arg("MPC_XY_VEL_MAX=9").unwrap();
        assert_eq!(p.get("MPC_XY_VEL_MAX"), 9.0);
        assert!(p.set_from_arg("MPC_NOPE=1").is_err());
        assert!(p.set_from_arg("MPC_XY_VEL_MAX").is_err());
        assert!(p.set_from_arg("MPC_XY_VEL_MAX=nan").is_err());
    }
}
