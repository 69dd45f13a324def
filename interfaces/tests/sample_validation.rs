//! Property and fuzz tests of sample validation (`interfaces::validate`).
//!
//! - **Fuzz over raw bytes**: arbitrary byte arrays are reinterpreted as each sample type (a safe
//!   copy into a zeroed value: every field is a number, so every bit pattern is a valid value) and
//!   validated: validation never panics, and it accepts a sample exactly when an independent
//!   restatement of the wire contract (`docs/interfaces.md`) holds.
//! - **Corruptions**: a valid sample with one field broken (NaN/inf, out of range, wrong layout
//!   version, counts above capacity, inverted boxes, unknown enums) is rejected with that reason.

use std::mem::{size_of, MaybeUninit};

use interfaces::validate::*;
use interfaces::*;
use proptest::prelude::*;

const NOW: u64 = 50_000_000_000;

/// `bytes` (at least `size_of::<T>()` of them) as a `T`.
fn from_bytes<T: Copy>(bytes: &[u8]) -> T {
    assert!(bytes.len() >= size_of::<T>());
    let mut v = MaybeUninit::<T>::zeroed();
    // SAFETY: the copy stays within both buffers (checked above); T is one of the wire types,
    // which are `#[repr(C)]` plain numbers without padding (compile-time size checks in
    // `interfaces`), so every bit pattern is a valid T.
    unsafe {
        std::ptr::copy_nonoverlapping(bytes.as_ptr(), v.as_mut_ptr() as *mut u8, size_of::<T>());
        v.assume_init()
    }
}

fn fin(v: &[f64], limit: f64) -> bool {
    v.iter().all(|x| x.is_finite() && x.abs() <= limit)
}

fn time_ok(t: u64) -> bool {
    t != 0 && t <= NOW + 1_000_000_000
}

fn box_ok(b: &WireBox) -> bool {
    fin(&b.min, MAX_ABS_POSITION_M) && fin(&b.max, MAX_ABS_POSITION_M) && (0..3).all(|k| b.min[k] < b.max[k])
}

// The contract, restated independently of `validate.rs`.
fn state_ok(s: &StateSample) -> bool {
    s.layout_version == LAYOUT_VERSION
        && s.valid <= 1
        && time_ok(s.monotonic_ns)
        && s.sim_time_s.is_finite()
        && s.sim_time_s >= 0.0
        && fin(&s.position, MAX_ABS_POSITION_M)
        && fin(&s.velocity, MAX_ABS_VELOCITY_MPS)
}

fn map_ok(m: &MapSample) -> bool {
    m.layout_version == LAYOUT_VERSION
        && time_ok(m.monotonic_ns)
        && (m.object_count as usize) <= MAX_OBJECTS
        && (m.obstacle_count as usize) <= MAX_OBSTACLES
        && m.objects[..m.object_count as usize].iter().all(|o| {
            box_ok(&o.bounds)
                && o.search_distance.is_finite()
                && o.search_distance > 0.0
                && o.search_distance <= MAX_SEARCH_DISTANCE_M
                && o.face_mask != 0
                && o.face_mask < 64
                && o.searched_mask & !o.face_mask == 0
        })
        && m.obstacles[..m.obstacle_count as usize].iter().all(box_ok)
}

fn command_ok(c: &CommandSample) -> bool {
    let n = c.horizon as usize;
    c.layout_version == LAYOUT_VERSION
        && c.phase <= 3
        && c.status <= 4
        && c.fallback_cause <= 8
        && c.warm_start_accepted <= 1
        && n <= MAX_HORIZON
        && time_ok(c.monotonic_ns)
        && time_ok(c.state_monotonic_ns)
        && fin(&c.force, MAX_ABS_FORCE_N)
        && (0..n).all(|k| fin(&c.planned_positions[k], MAX_ABS_POSITION_M) && fin(&c.planned_velocities[k], MAX_ABS_VELOCITY_MPS))
}

fn actuation_ok(a: &ActuationSample) -> bool {
    a.layout_version == LAYOUT_VERSION && a.source <= 1 && a.phase <= 3 && time_ok(a.monotonic_ns) && fin(&a.force, MAX_ABS_FORCE_N)
}

/// Arbitrary bytes; half of them with the right layout version in front, so that the checks
/// past it are reached.
fn raw(size: usize) -> impl Strategy<Value = Vec<u8>> {
    (proptest::collection::vec(any::<u8>(), size), any::<bool>()).prop_map(move |(mut b, fix_version)| {
        if fix_version {
            b[..4].copy_from_slice(&LAYOUT_VERSION.to_ne_bytes());
        }
        b
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4096, ..ProptestConfig::default() })]

    #[test]
    fn raw_state_bytes(b in raw(size_of::<StateSample>()), small in any::<bool>()) {
        let mut s: StateSample = from_bytes(&b);
        if small {
            // Make the rest plausible so that each later check gets exercised.
            s.valid &= 1;
            s.monotonic_ns = s.monotonic_ns % (NOW + 2_000_000_000);
        }
        prop_assert_eq!(validate_state(&s, NOW).is_ok(), state_ok(&s), "{:?}", s);
    }

    #[test]
    fn raw_map_bytes(b in raw(size_of::<MapSample>()), counts in (0u32..40, 0u32..70)) {
        let mut m: MapSample = from_bytes(&b);
        let _ = validate_map(&m, NOW);
        m.object_count = counts.0;
        m.obstacle_count = counts.1;
        m.monotonic_ns = NOW;
        prop_assert_eq!(validate_map(&m, NOW).is_ok(), map_ok(&m));
    }

    #[test]
    fn raw_command_bytes(b in raw(size_of::<CommandSample>()), plausible in any::<bool>()) {
        let mut c: CommandSample = from_bytes(&b);
        prop_assert_eq!(validate_command(&c, NOW).is_ok(), command_ok(&c));
        if plausible {
            c.phase %= 5;
            c.status %= 6;
            c.fallback_cause %= 10;
            c.warm_start_accepted &= 1;
            c.horizon %= 40;
            c.monotonic_ns = NOW;
            c.state_monotonic_ns = NOW - 1;
        }
        prop_assert_eq!(validate_command(&c, NOW).is_ok(), command_ok(&c));
    }

    #[test]
    fn raw_actuation_bytes(b in raw(size_of::<ActuationSample>()), plausible in any::<bool>()) {
        let mut a: ActuationSample = from_bytes(&b);
        if plausible {
            a.source &= 1;
            a.phase &= 3;
            a.monotonic_ns = NOW;
        }
        prop_assert_eq!(validate_actuation(&a, NOW).is_ok(), actuation_ok(&a));
    }

    /// Valid maps built from geometry: accepted; one field broken: rejected with its reason.
    #[test]
    fn map_corruptions_are_named(
        lo in proptest::array::uniform3(-1e5..1e5f64),
        size in proptest::array::uniform3(0.1..1e3f64),
        d in 0.1..1e3f64,
        mask in 1u32..64,
        which in 0usize..7,
        bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)],
    ) {
        let b = WireBox { min: lo, max: [lo[0] + size[0], lo[1] + size[1], lo[2] + size[2]] };
        let mut m = MapSample { version: 1, object_count: 1, obstacle_count: 1, monotonic_ns: NOW, ..Default::default() };
        m.objects[0] = WireObject { bounds: b, search_distance: d, face_mask: mask, searched_mask: 0 };
        m.obstacles[0] = b;
        prop_assert_eq!(validate_map(&m, NOW), Ok(()));
        let want = match which {
            0 => { m.obstacles[0].min[which % 3] = bad; RejectReason::NonFinite }
            1 => { m.objects[0].bounds.max = m.objects[0].bounds.min; RejectReason::EmptyBox }
            2 => { m.object_count = MAX_OBJECTS as u32 + 1 + (mask % 5); RejectReason::Capacity }
            3 => { m.obstacle_count = MAX_OBSTACLES as u32 + 1; RejectReason::Capacity }
            4 => { m.layout_version = LAYOUT_VERSION + mask; RejectReason::LayoutVersion }
            5 => { m.objects[0].search_distance = -d; RejectReason::NonPositiveDistance }
            _ => { m.obstacles[0].max[2] = 2.0 * MAX_ABS_POSITION_M; RejectReason::OutOfRange }
        };
        prop_assert_eq!(validate_map(&m, NOW), Err(want));
    }

    /// Valid states from physical values: accepted; one field broken: rejected with its reason.
    #[test]
    fn state_corruptions_are_named(
        p in proptest::array::uniform3(-1e5..1e5f64),
        v in proptest::array::uniform3(-50.0..50.0f64),
        which in 0usize..6,
        axis in 0usize..3,
    ) {
        let mut s = StateSample { layout_version: LAYOUT_VERSION, valid: 1, sequence: 1, monotonic_ns: NOW - 5, sim_time_s: 1.0, position: p, velocity: v };
        prop_assert_eq!(validate_state(&s, NOW), Ok(()));
        let want = match which {
            0 => { s.position[axis] = f64::NAN; RejectReason::NonFinite }
            1 => { s.velocity[axis] = f64::INFINITY; RejectReason::NonFinite }
            2 => { s.position[axis] = 1e7; RejectReason::OutOfRange }
            3 => { s.layout_version = 0; RejectReason::LayoutVersion }
            4 => { s.valid = 2 + axis as u32; RejectReason::UnknownEnum }
            _ => { s.monotonic_ns = NOW + 2_000_000_000; RejectReason::Timestamp }
        };
        prop_assert_eq!(validate_state(&s, NOW), Err(want));
    }
}
