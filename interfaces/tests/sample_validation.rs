//! Property and fuzz tests of sample validation (`interfaces::validate`).
//!
//! - **Fuzz over raw bytes**: arbitrary byte arrays are reinterpreted as each sample type (a safe
//!   copy into a zeroed value: every field is a number, so every bit pattern is a valid value) and
//!   validated: validation never panics, and it accepts a sample exactly when an independent
//!   restatement of the wire contract (`docs/interfaces.md`) holds.
//! - **Corruptions**: a valid sample with one field broken (NaN/inf, out of range, wrong layout
//!   version, counts above capacity, inverted boxes, unknown enums) is rejected with that reason.
//! - **Valid maps on purpose** (`valid_map`): random bytes almost never make a valid map, so maps
//!   are also generated valid by construction (any counts up to capacity, boxes up to the range
//!   limit, every face mask, garbage past the counts); each is accepted, and each of its entries
//!   broken in one named way is rejected with that reason.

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
        && s.position_sigma_m.is_finite()
        && s.position_sigma_m >= 0.0
        && s.position_sigma_m <= MAX_ABS_POSITION_M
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
        && fin(&c.start_position, MAX_ABS_POSITION_M)
        && fin(&c.start_velocity, MAX_ABS_VELOCITY_MPS)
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
            s.monotonic_ns %= NOW + 2_000_000_000;
        }
        prop_assert_eq!(validate_state(&s, NOW).is_ok(), state_ok(&s), "{:?}", s);
    }

    #[test]
    fn raw_map_bytes(b in raw(size_of::<MapSample>()), counts in (0u32..40, 0u32..70)) {
        let mut m: MapSample = from_bytes(&b);
        prop_assert_eq!(validate_map(&m, NOW).is_ok(), map_ok(&m));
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
        let mut s = StateSample { layout_version: LAYOUT_VERSION, valid: 1, sequence: 1, monotonic_ns: NOW - 5, sim_time_s: 1.0, position: p, velocity: v, position_sigma_m: 0.0 };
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

/// One valid box: `min < max` on every axis, inside `+-MAX_ABS_POSITION_M` (sometimes exactly on
/// the limit).
fn valid_box() -> impl Strategy<Value = WireBox> {
    let limit = MAX_ABS_POSITION_M;
    (proptest::array::uniform3(-limit..limit - 1e3), proptest::array::uniform3(1e-3..1e3f64), proptest::array::uniform3(any::<bool>()))
        .prop_map(move |(lo, size, on_limit)| {
            let mut b = WireBox { min: lo, max: [0, 1, 2].map(|k| lo[k] + size[k]) };
            for k in 0..3 {
                if on_limit[k] {
                    // Alternate which side touches the limit.
                    if k % 2 == 0 {
                        b.min[k] = -limit;
                    } else {
                        b.max[k] = limit;
                        b.min[k] = limit - size[k];
                    }
                }
            }
            b
        })
}

/// One valid object of interest: any non-empty face mask, any subset of it already searched, a
/// search distance in `(0, MAX_SEARCH_DISTANCE_M]`.
fn valid_object() -> impl Strategy<Value = WireObject> {
    (valid_box(), prop_oneof![1e-3..MAX_SEARCH_DISTANCE_M, Just(MAX_SEARCH_DISTANCE_M)], 1u32..64, any::<u32>()).prop_map(
        |(bounds, search_distance, face_mask, searched)| WireObject {
            bounds,
            search_distance,
            face_mask,
            searched_mask: searched & face_mask,
        },
    )
}

/// A valid map with `objects` and `obstacles` entries in use (counts drawn up to capacity), any
/// accepted timestamp, and invalid garbage in every entry past the counts (which must be ignored).
fn valid_map(min_count: usize) -> impl Strategy<Value = MapSample> {
    (
        proptest::collection::vec(valid_object(), min_count..=MAX_OBJECTS),
        proptest::collection::vec(valid_box(), min_count..=MAX_OBSTACLES),
        1u64..=NOW + 1_000_000_000,
        any::<u32>(),
    )
        .prop_map(|(objects, obstacles, monotonic_ns, version)| {
            let garbage = WireBox { min: [f64::NAN; 3], max: [f64::NEG_INFINITY; 3] };
            let mut m = MapSample {
                layout_version: LAYOUT_VERSION,
                version,
                object_count: objects.len() as u32,
                obstacle_count: obstacles.len() as u32,
                monotonic_ns,
                objects: [WireObject { bounds: garbage, search_distance: -1.0, face_mask: 0, searched_mask: 7 }; MAX_OBJECTS],
                obstacles: [garbage; MAX_OBSTACLES],
            };
            m.objects[..objects.len()].copy_from_slice(&objects);
            m.obstacles[..obstacles.len()].copy_from_slice(&obstacles);
            m
        })
}

/// One way to break one entry (or field) of a valid map, and the reason validation must give.
#[derive(Clone, Copy, Debug)]
enum MapCorruption {
    LayoutVersion,
    ZeroTimestamp,
    FutureTimestamp,
    TooManyObjects,
    TooManyObstacles,
    ObjectCornerNotFinite,
    ObjectBoxEmpty,
    ObjectCornerOutOfRange,
    DistanceNotFinite,
    DistanceNotPositive,
    DistanceTooLarge,
    FaceMaskEmpty,
    FaceMaskUnknownBit,
    SearchedNotSubset,
    ObstacleCornerNotFinite,
    ObstacleBoxInverted,
    ObstacleCornerOutOfRange,
}

impl MapCorruption {
    const ALL: [MapCorruption; 17] = [
        MapCorruption::LayoutVersion,
        MapCorruption::ZeroTimestamp,
        MapCorruption::FutureTimestamp,
        MapCorruption::TooManyObjects,
        MapCorruption::TooManyObstacles,
        MapCorruption::ObjectCornerNotFinite,
        MapCorruption::ObjectBoxEmpty,
        MapCorruption::ObjectCornerOutOfRange,
        MapCorruption::DistanceNotFinite,
        MapCorruption::DistanceNotPositive,
        MapCorruption::DistanceTooLarge,
        MapCorruption::FaceMaskEmpty,
        MapCorruption::FaceMaskUnknownBit,
        MapCorruption::SearchedNotSubset,
        MapCorruption::ObstacleCornerNotFinite,
        MapCorruption::ObstacleBoxInverted,
        MapCorruption::ObstacleCornerOutOfRange,
    ];

    /// Breaks `m` (object `i`, obstacle `j`, axis `k`, with `bad` a NaN or an infinity) and returns
    /// the reason validation must give.
    fn apply(self, m: &mut MapSample, i: usize, j: usize, k: usize, bad: f64) -> RejectReason {
        let corner = |b: &mut WireBox, v: f64| if k.is_multiple_of(2) { b.min[k] = v } else { b.max[k] = v };
        match self {
            MapCorruption::LayoutVersion => {
                m.layout_version = LAYOUT_VERSION + 1 + k as u32;
                RejectReason::LayoutVersion
            }
            MapCorruption::ZeroTimestamp => {
                m.monotonic_ns = 0;
                RejectReason::Timestamp
            }
            MapCorruption::FutureTimestamp => {
                m.monotonic_ns = NOW + 1_000_000_001;
                RejectReason::Timestamp
            }
            MapCorruption::TooManyObjects => {
                m.object_count = (MAX_OBJECTS + 1 + i) as u32;
                RejectReason::Capacity
            }
            MapCorruption::TooManyObstacles => {
                m.obstacle_count = (MAX_OBSTACLES + 1 + j) as u32;
                RejectReason::Capacity
            }
            MapCorruption::ObjectCornerNotFinite => {
                corner(&mut m.objects[i].bounds, bad);
                RejectReason::NonFinite
            }
            MapCorruption::ObjectBoxEmpty => {
                m.objects[i].bounds.max[k] = m.objects[i].bounds.min[k];
                RejectReason::EmptyBox
            }
            MapCorruption::ObjectCornerOutOfRange => {
                // Finite, and still min < max: only the range is wrong.
                if k.is_multiple_of(2) {
                    m.objects[i].bounds.min[k] = -2.0 * MAX_ABS_POSITION_M;
                } else {
                    m.objects[i].bounds.max[k] = 2.0 * MAX_ABS_POSITION_M;
                }
                RejectReason::OutOfRange
            }
            MapCorruption::DistanceNotFinite => {
                m.objects[i].search_distance = bad;
                RejectReason::NonFinite
            }
            MapCorruption::DistanceNotPositive => {
                m.objects[i].search_distance = if k == 0 { 0.0 } else { -m.objects[i].search_distance };
                RejectReason::NonPositiveDistance
            }
            MapCorruption::DistanceTooLarge => {
                m.objects[i].search_distance = MAX_SEARCH_DISTANCE_M * 1.000001;
                RejectReason::OutOfRange
            }
            MapCorruption::FaceMaskEmpty => {
                m.objects[i].face_mask = 0;
                m.objects[i].searched_mask = 0;
                RejectReason::FaceMask
            }
            MapCorruption::FaceMaskUnknownBit => {
                m.objects[i].face_mask |= 1 << (6 + k);
                RejectReason::FaceMask
            }
            MapCorruption::SearchedNotSubset => {
                let o = &mut m.objects[i];
                if o.face_mask == 63 {
                    o.face_mask = 62;
                }
                // The lowest face not in the mask, marked searched.
                o.searched_mask |= 1 << (!o.face_mask).trailing_zeros();
                RejectReason::FaceMask
            }
            MapCorruption::ObstacleCornerNotFinite => {
                corner(&mut m.obstacles[j], bad);
                RejectReason::NonFinite
            }
            MapCorruption::ObstacleBoxInverted => {
                let b = &mut m.obstacles[j];
                std::mem::swap(&mut b.min[k], &mut b.max[k]);
                RejectReason::EmptyBox
            }
            MapCorruption::ObstacleCornerOutOfRange => {
                corner(&mut m.obstacles[j], if k.is_multiple_of(2) { -1.5 * MAX_ABS_POSITION_M } else { 1.5 * MAX_ABS_POSITION_M });
                RejectReason::OutOfRange
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1024, ..ProptestConfig::default() })]

    /// Every map built valid (any counts up to capacity, corners up to the range limit, any face
    /// masks, garbage past the counts) is accepted, and the independent restatement agrees.
    #[test]
    fn valid_maps_are_accepted(m in valid_map(0)) {
        prop_assert!(map_ok(&m), "the strategy made an invalid map: {:?}", m);
        prop_assert_eq!(validate_map(&m, NOW), Ok(()));
    }

    /// A valid map with one entry broken in one named way (any object or obstacle, not only the
    /// first) is rejected with that reason; the same break past the counts is ignored.
    #[test]
    fn valid_maps_with_one_entry_broken_are_rejected_with_its_reason(
        m in valid_map(1),
        corruption in proptest::sample::select(MapCorruption::ALL.to_vec()),
        i in any::<proptest::sample::Index>(),
        j in any::<proptest::sample::Index>(),
        k in 0usize..3,
        bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)],
    ) {
        prop_assert_eq!(validate_map(&m, NOW), Ok(()));
        let (i, j) = (i.index(m.object_count as usize), j.index(m.obstacle_count as usize));
        let mut broken = m;
        let want = corruption.apply(&mut broken, i, j, k, bad);
        prop_assert_eq!(validate_map(&broken, NOW), Err(want), "{:?} of object {} / obstacle {}", corruption, i, j);
        prop_assert!(!map_ok(&broken));
        // Entries past the counts are not looked at: break the first unused one instead.
        let per_entry = !matches!(
            corruption,
            MapCorruption::LayoutVersion | MapCorruption::ZeroTimestamp | MapCorruption::FutureTimestamp
                | MapCorruption::TooManyObjects | MapCorruption::TooManyObstacles
        );
        if per_entry && (m.object_count as usize) < MAX_OBJECTS && (m.obstacle_count as usize) < MAX_OBSTACLES {
            let mut unused = m;
            let (ui, uj) = (m.object_count as usize, m.obstacle_count as usize);
            unused.objects[ui] = m.objects[0];
            unused.obstacles[uj] = m.obstacles[0];
            corruption.apply(&mut unused, ui, uj, k, bad);
            prop_assert_eq!(validate_map(&unused, NOW), Ok(()), "{:?} past the counts", corruption);
        }
    }
}

fn px4_limits(now: u64) -> interfaces::VehicleLimitsSample {
    use interfaces::limit_bits::*;
    interfaces::VehicleLimitsSample {
        layout_version: LAYOUT_VERSION,
        source: interfaces::LimitsSource::Vehicle as u32,
        monotonic_ns: now,
        known_mask: HORIZONTAL_SPEED | CLIMB_SPEED | SINK_SPEED | TILT,
        reserved: 0,
        horizontal_speed_max_mps: 9.0,
        climb_speed_max_mps: 2.5,
        sink_speed_max_mps: 1.2,
        tilt_max_deg: 35.0,
        horizontal_accel_max_mps2: 0.0,
    }
}

#[test]
fn vehicle_limits_carry_known_positive_limits_and_zero_for_the_unknown_ones() {
    use interfaces::validate::validate_limits;
    let now = interfaces::monotonic_ns();
    assert_eq!(validate_limits(&px4_limits(now), now), Ok(()));
    let mut with_accel = px4_limits(now);
    with_accel.known_mask |= interfaces::limit_bits::HORIZONTAL_ACCEL;
    with_accel.horizontal_accel_max_mps2 = 3.0;
    assert_eq!(validate_limits(&with_accel, now), Ok(()));
    type Spoil = fn(&mut interfaces::VehicleLimitsSample);
    let bad: [(&str, Spoil, RejectReason); 8] = [
        ("layout", |l| l.layout_version += 1, RejectReason::LayoutVersion),
        ("zeroed source", |l| l.source = 0, RejectReason::UnknownEnum),
        ("unknown bit", |l| l.known_mask |= 1 << 9, RejectReason::UnknownEnum),
        ("NaN speed", |l| l.horizontal_speed_max_mps = f64::NAN, RejectReason::NonFinite),
        ("zero climb", |l| l.climb_speed_max_mps = 0.0, RejectReason::OutOfRange),
        ("negative sink", |l| l.sink_speed_max_mps = -1.2, RejectReason::OutOfRange),
        ("tilt of 90 deg", |l| l.tilt_max_deg = 90.0, RejectReason::OutOfRange),
        ("an unknown limit with a value", |l| l.horizontal_accel_max_mps2 = 3.0, RejectReason::OutOfRange),
    ];
    for (what, spoil, reason) in bad {
        let mut l = px4_limits(now);
        spoil(&mut l);
        assert_eq!(validate_limits(&l, now), Err(reason), "{what}");
    }
}
