//! PX4 parameters over MAVLink's parameter protocol: PARAM_REQUEST_READ by name, PARAM_VALUE
//! decoded, PARAM_SET.
//!
//! PARAM_VALUE carries every value in a `float` field. PX4 stores `int32` parameters bytewise in
//! it (`mavlink_parameters.cpp`: `memcpy(&msg.param_value, &val, sizeof(int32_t))` for
//! `MAV_PARAM_TYPE_INT32`, the "bytewise" encoding of the parameter protocol, as
//! `MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE`); a cast would read garbage. Floats
//! (`MAV_PARAM_TYPE_REAL32`) are the float itself. The limits the bridge reads are all floats in
//! PX4, but the decoder does not assume it: a firmware that made one an integer still reads right.

use mavlink::dialects::common::{self as mav, MavMessage, MavParamType};

/// A decoded PARAM_VALUE.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamValue {
    pub name: String,
    pub value: f64,
}

/// The parameter's name: up to 16 bytes, NUL-terminated when shorter.
pub fn param_name(id: &[u8; 16]) -> String {
    let end = id.iter().position(|&b| b == 0).unwrap_or(16);
    String::from_utf8_lossy(&id[..end]).into_owned()
}

/// A name as PARAM_REQUEST_READ / PARAM_SET carry it (`None` if longer than 16 bytes).
pub fn param_id(name: &str) -> Option<[u8; 16]> {
    let b = name.as_bytes();
    if b.len() > 16 {
        return None;
    }
    let mut id = [0u8; 16];
    id[..b.len()].copy_from_slice(b);
    Some(id)
}

/// The value of PARAM_VALUE's float field under PX4's bytewise encoding of `param_type`; `None`
/// for a type without a numeric meaning here (64-bit types cannot travel in 4 bytes).
pub fn decode_value(param_value: f32, param_type: MavParamType) -> Option<f64> {
    use MavParamType::*;
    let bits = param_value.to_bits();
    let v = match param_type {
        MAV_PARAM_TYPE_REAL32 => param_value as f64,
        MAV_PARAM_TYPE_INT32 => bits as i32 as f64,
        MAV_PARAM_TYPE_UINT32 => bits as f64,
        MAV_PARAM_TYPE_INT16 => (bits as u16) as i16 as f64,
        MAV_PARAM_TYPE_UINT16 => (bits as u16) as f64,
        MAV_PARAM_TYPE_INT8 => (bits as u8) as i8 as f64,
        MAV_PARAM_TYPE_UINT8 => (bits as u8) as f64,
        _ => return None,
    };
    v.is_finite().then_some(v)
}

/// PARAM_VALUE as name and value.
pub fn decode(p: &mav::PARAM_VALUE_DATA) -> Option<ParamValue> {
    let id: [u8; 16] = p.param_id.into();
    Some(ParamValue { name: param_name(&id), value: decode_value(p.param_value, p.param_type)? })
}

/// PARAM_REQUEST_READ by name (`param_index` -1: the id is used).
pub fn request_read(target_system: u8, target_component: u8, name: &str) -> MavMessage {
    MavMessage::PARAM_REQUEST_READ(mav::PARAM_REQUEST_READ_DATA {
        param_index: -1,
        target_system,
        target_component,
        param_id: param_id(name).unwrap_or([0; 16]).into(),
    })
}

/// PARAM_SET of a float parameter (PX4 answers with the PARAM_VALUE it now holds).
pub fn set_real(target_system: u8, target_component: u8, name: &str, value: f32) -> MavMessage {
    MavMessage::PARAM_SET(mav::PARAM_SET_DATA {
        param_value: value,
        target_system,
        target_component,
        param_id: param_id(name).unwrap_or([0; 16]).into(),
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn value(name: &str, param_value: f32, param_type: MavParamType) -> mav::PARAM_VALUE_DATA {
        mav::PARAM_VALUE_DATA { param_value, param_count: 1000, param_index: 7, param_id: param_id(name).unwrap().into(), param_type }
    }

    #[test]
    fn int32_travels_bit_exact_in_the_float_field() {
        // PX4 copies the int32's bytes into the float: read them back as bits, not as a number.
        for i in [0i32, 1, -1, 42, 1_000_000, i32::MAX, i32::MIN, 0x7f80_0001] {
            let carried = f32::from_bits(i as u32);
            let got = decode(&value("COM_RC_IN_MODE", carried, MavParamType::MAV_PARAM_TYPE_INT32));
            assert_eq!(got.map(|p| p.value), Some(i as f64), "{i:#x}");
        }
        // The value 3 cast to a float would be 3.0, whose bits are 0x40400000: a cast-reader's
        // 3 is the bytewise reader's 1077936128.
        assert_eq!(decode_value(3.0, MavParamType::MAV_PARAM_TYPE_INT32), Some(0x4040_0000 as f64));
        assert_eq!(decode_value(f32::from_bits(0xffff), MavParamType::MAV_PARAM_TYPE_INT16), Some(-1.0));
        assert_eq!(decode_value(f32::from_bits(200), MavParamType::MAV_PARAM_TYPE_UINT8), Some(200.0));
    }

    #[test]
    fn floats_names_and_messages() {
        let p = decode(&value("MPC_XY_VEL_MAX", 12.0, MavParamType::MAV_PARAM_TYPE_REAL32)).unwrap();
        assert_eq!(p, ParamValue { name: "MPC_XY_VEL_MAX".into(), value: 12.0 });
        assert!(decode(&value("X", f32::NAN, MavParamType::MAV_PARAM_TYPE_REAL32)).is_none(), "a NaN is no limit");
        assert!(decode(&value("X", 1.0, MavParamType::MAV_PARAM_TYPE_REAL64)).is_none());
        // Exactly 16 characters: no terminator.
        assert_eq!(param_name(&param_id("ABCDEFGHIJKLMNOP").unwrap()), "ABCDEFGHIJKLMNOP");
        assert!(param_id("ABCDEFGHIJKLMNOPQ").is_none());
        let MavMessage::PARAM_REQUEST_READ(r) = request_read(1, 1, "MPC_TILTMAX_AIR") else { panic!() };
        assert_eq!((r.param_index, r.target_system, r.target_component), (-1, 1, 1));
        assert_eq!(param_name(&r.param_id.into()), "MPC_TILTMAX_AIR");
        // Through the wire encoding and the bridge's parser.
        let frame = crate::framing::encode(
            mavlink::MavHeader { system_id: 1, component_id: 1, sequence: 0 },
            &MavMessage::PARAM_VALUE(value("MPC_ACC_HOR_MAX", 5.0, MavParamType::MAV_PARAM_TYPE_REAL32)),
        );
        let mut parser = crate::framing::Parser::new();
        parser.push(&frame);
        let MavMessage::PARAM_VALUE(back) = parser.next_frame().unwrap().message else { panic!() };
        assert_eq!(decode(&back).unwrap().value, 5.0);
    }
}
