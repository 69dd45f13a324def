//! PX4's parameter protocol over a real UDP socket: PARAM_REQUEST_READ by name and by index,
//! PARAM_REQUEST_LIST, PARAM_SET, INT32 values as their bits in the float field.

mod common;

use std::collections::BTreeMap;
use std::time::Duration;

use common::*;
use mavlink::dialects::common::{self as mav, MavMessage};
use runtime::run_report::mock_px4::FailsafeKind;

fn read(c: &mut Peer, name: &str, index: i16) -> Option<mav::PARAM_VALUE_DATA> {
    c.send(&MavMessage::PARAM_REQUEST_READ(mav::PARAM_REQUEST_READ_DATA {
        param_index: index,
        target_system: 1,
        target_component: 1,
        param_id: name.into(),
    }));
    let mut out = None;
    c.recv_until(2 * S, |_, m| {
        if let MavMessage::PARAM_VALUE(p) = m {
            out = Some(p.clone());
            return true;
        }
        false
    });
    out
}

fn set(c: &mut Peer, name: &str, value: f32, kind: mav::MavParamType) -> mav::PARAM_VALUE_DATA {
    c.send(&MavMessage::PARAM_SET(mav::PARAM_SET_DATA {
        param_value: value,
        target_system: 1,
        target_component: 1,
        param_id: name.into(),
        param_type: kind,
    }));
    let mut out = None;
    c.recv_until(2 * S, |_, m| {
        if let MavMessage::PARAM_VALUE(p) = m {
            if p.param_id.to_str().unwrap() == name {
                out = Some(p.clone());
                return true;
            }
        }
        false
    });
    out.unwrap_or_else(|| panic!("no PARAM_VALUE after PARAM_SET {name}"))
}

#[test]
fn parameters_by_name_by_index_listed_and_set_with_px4s_int32_encoding() {
    let mut m = Mock::start("params", &["--param", "MPC_XY_P=1.1"]);
    let c = &mut m.peer;
    let v = read(c, "MPC_XY_VEL_MAX", -1).expect("MPC_XY_VEL_MAX by name");
    assert_eq!((v.param_value, v.param_type), (12.0, mav::MavParamType::MAV_PARAM_TYPE_REAL32));
    let count = v.param_count;
    let by_index = read(c, "", v.param_index as i16).expect("by index");
    assert_eq!(by_index.param_id.to_str().unwrap(), "MPC_XY_VEL_MAX");
    assert_eq!(by_index.param_count, count);
    assert_eq!(read(c, "MPC_XY_P", -1).unwrap().param_value, 1.1, "--param set it");
    // INT32: the bits of the int in the float (PX4's memcpy), not the number.
    let obl = read(c, "COM_OBL_RC_ACT", -1).unwrap();
    assert_eq!((obl.param_type, obl.param_value.to_bits()), (mav::MavParamType::MAV_PARAM_TYPE_INT32, 0));
    let rcl = read(c, "NAV_RCL_ACT", -1).unwrap();
    assert_eq!(rcl.param_value.to_bits(), 2, "2 as int32 bits ({:e} as a float)", rcl.param_value);
    assert!(read(c, "NO_SUCH_PARAM", -1).is_none(), "PX4 does not answer an unknown name");
    assert!(read(c, "", count as i16).is_none(), "nor an index past the end");

    // The whole list, each index once.
    c.send(&MavMessage::PARAM_REQUEST_LIST(mav::PARAM_REQUEST_LIST_DATA { target_system: 1, target_component: 1 }));
    let mut all: BTreeMap<u16, (String, f32, mav::MavParamType)> = BTreeMap::new();
    c.recv_until(3 * S, |_, m| {
        if let MavMessage::PARAM_VALUE(p) = m {
            assert_eq!(p.param_count, count);
            all.insert(p.param_index, (p.param_id.to_str().unwrap().to_string(), p.param_value, p.param_type));
        }
        all.len() == count as usize
    });
    assert_eq!(all.len(), count as usize);
    assert_eq!(*all.keys().last().unwrap(), count - 1);
    let names: Vec<&str> = all.values().map(|v| v.0.as_str()).collect();
    for required in [
        "MPC_XY_VEL_MAX",
        "MPC_Z_VEL_MAX_UP",
        "MPC_Z_VEL_MAX_DN",
        "MPC_TILTMAX_AIR",
        "MPC_ACC_HOR_MAX",
        "MPC_XY_P",
        "MPC_Z_P",
        "MPC_XY_VEL_P_ACC",
        "MPC_XY_VEL_I_ACC",
        "MPC_XY_VEL_D_ACC",
        "MPC_Z_VEL_P_ACC",
        "MPC_Z_VEL_I_ACC",
        "MPC_Z_VEL_D_ACC",
        "COM_OF_LOSS_T",
        "COM_OBL_RC_ACT",
        "COM_DISARM_PRFLT",
        "MIS_TAKEOFF_ALT",
        "NAV_DLL_ACT",
        "COM_RCL_EXCEPT",
    ] {
        assert!(names.contains(&required), "{required} not served");
    }
    for int32 in ["COM_OBL_RC_ACT", "NAV_DLL_ACT", "COM_RCL_EXCEPT"] {
        assert!(all.values().any(|v| v.0 == int32 && v.2 == mav::MavParamType::MAV_PARAM_TYPE_INT32), "{int32}");
    }

    // PARAM_SET: applied and answered with the value in force.
    let s = set(c, "MPC_XY_VEL_MAX", 9.0, mav::MavParamType::MAV_PARAM_TYPE_REAL32);
    assert_eq!(s.param_value, 9.0);
    let s = set(c, "COM_OBL_RC_ACT", f32::from_bits(4), mav::MavParamType::MAV_PARAM_TYPE_INT32);
    assert_eq!(s.param_value.to_bits(), 4);
    assert_eq!(read(c, "COM_OBL_RC_ACT", -1).unwrap().param_value.to_bits(), 4);

    // And it acts: the offboard loss now lands (COM_OBL_RC_ACT 4).
    let here = c.odometry(S);
    c.stream([here.x, here.y, here.z], Duration::from_millis(1200), |_, _| {});
    assert_eq!(c.set_mode(6, 0), mav::MavResult::MAV_RESULT_ACCEPTED);
    assert!(c.wait_mode(LAND, 3 * S).is_some(), "AUTO.LAND after the offboard loss");
    let r = m.stop();
    assert_eq!(r.params_in_force["MPC_XY_VEL_MAX"], 9.0);
    assert_eq!(r.params_in_force["COM_OBL_RC_ACT"], 4.0);
    assert_eq!(
        r.params.sets.iter().map(|s| (s.name.as_str(), s.value)).collect::<Vec<_>>(),
        [("MPC_XY_VEL_MAX", 9.0), ("COM_OBL_RC_ACT", 4.0)]
    );
    assert_eq!(r.params.list_requests, 1);
    assert_eq!(r.params.unknown_reads, 2);
    assert_eq!(r.failsafes[0].kind, FailsafeKind::OffboardLoss);
    assert!(r.failsafes[0].detail.ends_with("AUTO.LAND"), "{}", r.failsafes[0].detail);
}

#[test]
fn an_unknown_parameter_on_the_command_line_is_refused() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_mock_px4"))
        .args(["--bind", "127.0.0.1:0", "--param", "MPC_NO_SUCH=1", "--duration-s", "1"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no parameter MPC_NO_SUCH"));
}
