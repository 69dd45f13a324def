//! Checks every receiver applies to every sample before using it.
//!
//! A sample read from shared memory was written by another process, possibly a driver written
//! against an older layout or a buggy one: nothing in it is trusted. Each `validate_*` function
//! returns the first [`RejectReason`]; receivers count rejections per reason in
//! [`RejectCounters`] and log them (rate-limited by [`RejectCounters::record`]).

use crate::{
    ActuationSample, ActuationSource, CommandSample, CoverageSample, FallbackCause, LimitsSource, MapSample, Phase, PlannerStatus,
    StateSample, VehicleLimitsSample, WireBox, LAYOUT_VERSION, MAX_HORIZON, MAX_OBJECTS, MAX_OBSTACLES,
};

/// Why a sample was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum RejectReason {
    /// `layout_version` is not [`LAYOUT_VERSION`].
    #[error("layout version differs from {LAYOUT_VERSION}")]
    LayoutVersion,
    /// A number that must be finite is NaN or infinite.
    #[error("non-finite number")]
    NonFinite,
    /// A count exceeds the sample's capacity.
    #[error("count exceeds capacity")]
    Capacity,
    /// A box has `min >= max` on some axis.
    #[error("box with min >= max")]
    EmptyBox,
    /// A search distance is not positive.
    #[error("search distance <= 0")]
    NonPositiveDistance,
    /// A face mask has bits outside the six faces, is empty, or `searched_mask` is not a subset.
    #[error("bad face mask")]
    FaceMask,
    /// An enum field (`valid`, `phase`, `status`, `source`, `fallback_cause`) has an unknown value.
    #[error("unknown enum value")]
    UnknownEnum,
    /// `sequence` (or map `version`) did not increase.
    #[error("sequence did not increase")]
    OutOfOrder,
    /// The timestamp is zero or in the future.
    #[error("bad timestamp")]
    Timestamp,
    /// A finite number outside its physical range ([`MAX_ABS_POSITION_M`], [`MAX_ABS_VELOCITY_MPS`],
    /// [`MAX_ABS_FORCE_N`], [`MAX_SEARCH_DISTANCE_M`], a negative `sim_time_s` or
    /// `position_sigma_m`).
    #[error("value out of range")]
    OutOfRange,
}

/// Largest accepted `|coordinate|` of a position or box corner [m] (1000 km from the local origin).
pub const MAX_ABS_POSITION_M: f64 = 1e6;
/// Largest accepted `|component|` of a velocity [m/s].
pub const MAX_ABS_VELOCITY_MPS: f64 = 1e3;
/// Largest accepted `|component|` of a force [N].
pub const MAX_ABS_FORCE_N: f64 = 1e6;
/// Largest accepted camera distance `d` [m].
pub const MAX_SEARCH_DISTANCE_M: f64 = 1e4;

impl RejectReason {
    pub const ALL: [RejectReason; 10] = [
        RejectReason::LayoutVersion,
        RejectReason::NonFinite,
        RejectReason::Capacity,
        RejectReason::EmptyBox,
        RejectReason::NonPositiveDistance,
        RejectReason::FaceMask,
        RejectReason::UnknownEnum,
        RejectReason::OutOfOrder,
        RejectReason::Timestamp,
        RejectReason::OutOfRange,
    ];

    /// snake_case name, for logs and reports.
    pub fn as_str(self) -> &'static str {
        match self {
            RejectReason::LayoutVersion => "layout_version",
            RejectReason::NonFinite => "non_finite",
            RejectReason::Capacity => "capacity",
            RejectReason::EmptyBox => "empty_box",
            RejectReason::NonPositiveDistance => "non_positive_distance",
            RejectReason::FaceMask => "face_mask",
            RejectReason::UnknownEnum => "unknown_enum",
            RejectReason::OutOfOrder => "out_of_order",
            RejectReason::Timestamp => "timestamp",
            RejectReason::OutOfRange => "out_of_range",
        }
    }

    fn index(self) -> usize {
        RejectReason::ALL.iter().position(|r| *r == self).unwrap_or(0)
    }
}

/// Rejections counted per reason (fixed size, no allocation).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RejectCounters {
    counts: [u64; RejectReason::ALL.len()],
}

impl RejectCounters {
    /// Counts a rejection and logs it to stderr: the first 10 of each reason, then every 1000th.
    pub fn record(&mut self, process: &str, sample: &str, reason: RejectReason) {
        let c = &mut self.counts[reason.index()];
        *c += 1;
        if *c <= 10 || (*c).is_multiple_of(1000) {
            // One write(2) per line: `eprintln!` writes each piece of the format on its own, and
            // processes sharing a log file (the fault tests) then interleave mid-line.
            let line = format!("[{process}] rejected {sample} sample: {reason} ({}; {} so far)\n", reason.as_str(), *c);
            let _ = std::io::Write::write_all(&mut std::io::stderr().lock(), line.as_bytes());
        }
    }

    pub fn count(&self, reason: RejectReason) -> u64 {
        self.counts[reason.index()]
    }

    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// `(reason, count)` for every reason with a non-zero count.
    pub fn nonzero(&self) -> impl Iterator<Item = (RejectReason, u64)> + '_ {
        RejectReason::ALL.iter().map(|r| (*r, self.count(*r))).filter(|(_, c)| *c > 0)
    }
}

fn finite(values: &[f64]) -> Result<(), RejectReason> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(RejectReason::NonFinite)
    }
}

/// Finite values within `±limit`.
fn in_range(values: &[f64], limit: f64) -> Result<(), RejectReason> {
    finite(values)?;
    if values.iter().all(|v| v.abs() <= limit) {
        Ok(())
    } else {
        Err(RejectReason::OutOfRange)
    }
}

fn check_version(v: u32) -> Result<(), RejectReason> {
    if v == LAYOUT_VERSION {
        Ok(())
    } else {
        Err(RejectReason::LayoutVersion)
    }
}

/// Timestamps must be set and not lie in the receiver's future (`now_ns` plus 1 s of slack for
/// clock reads on different cores).
fn check_time(t: u64, now_ns: u64) -> Result<(), RejectReason> {
    if t == 0 || t > now_ns.saturating_add(1_000_000_000) {
        Err(RejectReason::Timestamp)
    } else {
        Ok(())
    }
}

/// A valid box: finite corners within [`MAX_ABS_POSITION_M`] with `min < max` on every axis.
pub fn validate_box(b: &WireBox) -> Result<(), RejectReason> {
    finite(&b.min)?;
    finite(&b.max)?;
    in_range(&b.min, MAX_ABS_POSITION_M)?;
    in_range(&b.max, MAX_ABS_POSITION_M)?;
    if (0..3).all(|k| b.min[k] < b.max[k]) {
        Ok(())
    } else {
        Err(RejectReason::EmptyBox)
    }
}

pub fn validate_state(s: &StateSample, now_ns: u64) -> Result<(), RejectReason> {
    check_version(s.layout_version)?;
    if s.valid > 1 {
        return Err(RejectReason::UnknownEnum);
    }
    check_time(s.monotonic_ns, now_ns)?;
    finite(&[s.sim_time_s])?;
    finite(&s.position)?;
    finite(&s.velocity)?;
    finite(&[s.position_sigma_m])?;
    if s.sim_time_s < 0.0 || !(s.position_sigma_m >= 0.0 && s.position_sigma_m <= MAX_ABS_POSITION_M) {
        return Err(RejectReason::OutOfRange);
    }
    in_range(&s.position, MAX_ABS_POSITION_M)?;
    in_range(&s.velocity, MAX_ABS_VELOCITY_MPS)
}

pub fn validate_map(m: &MapSample, now_ns: u64) -> Result<(), RejectReason> {
    check_version(m.layout_version)?;
    check_time(m.monotonic_ns, now_ns)?;
    if m.object_count as usize > MAX_OBJECTS || m.obstacle_count as usize > MAX_OBSTACLES {
        return Err(RejectReason::Capacity);
    }
    for o in &m.objects[..m.object_count as usize] {
        validate_box(&o.bounds)?;
        finite(&[o.search_distance])?;
        if o.search_distance <= 0.0 {
            return Err(RejectReason::NonPositiveDistance);
        }
        if o.search_distance > MAX_SEARCH_DISTANCE_M {
            return Err(RejectReason::OutOfRange);
        }
        if o.face_mask == 0 || o.face_mask >= 1 << 6 || o.searched_mask & !o.face_mask != 0 {
            return Err(RejectReason::FaceMask);
        }
    }
    for b in &m.obstacles[..m.obstacle_count as usize] {
        validate_box(b)?;
    }
    Ok(())
}

pub fn validate_command(c: &CommandSample, now_ns: u64) -> Result<(), RejectReason> {
    check_version(c.layout_version)?;
    if Phase::from_wire(c.phase).is_none()
        || PlannerStatus::from_wire(c.status).is_none()
        || FallbackCause::from_wire(c.fallback_cause).is_none()
        || c.warm_start_accepted > 1
    {
        return Err(RejectReason::UnknownEnum);
    }
    if c.horizon as usize > MAX_HORIZON {
        return Err(RejectReason::Capacity);
    }
    check_time(c.monotonic_ns, now_ns)?;
    check_time(c.state_monotonic_ns, now_ns)?;
    finite(&c.force)?;
    finite(&c.start_position)?;
    finite(&c.start_velocity)?;
    let n = c.horizon as usize;
    for k in 0..n {
        finite(&c.planned_positions[k])?;
        finite(&c.planned_velocities[k])?;
    }
    in_range(&c.force, MAX_ABS_FORCE_N)?;
    in_range(&c.start_position, MAX_ABS_POSITION_M)?;
    in_range(&c.start_velocity, MAX_ABS_VELOCITY_MPS)?;
    for k in 0..n {
        in_range(&c.planned_positions[k], MAX_ABS_POSITION_M)?;
        in_range(&c.planned_velocities[k], MAX_ABS_VELOCITY_MPS)?;
    }
    Ok(())
}

pub fn validate_actuation(a: &ActuationSample, now_ns: u64) -> Result<(), RejectReason> {
    check_version(a.layout_version)?;
    if ActuationSource::from_wire(a.source).is_none() || Phase::from_wire(a.phase).is_none() {
        return Err(RejectReason::UnknownEnum);
    }
    check_time(a.monotonic_ns, now_ns)?;
    finite(&a.force)?;
    in_range(&a.force, MAX_ABS_FORCE_N)
}

/// Largest accepted speed limit in a [`VehicleLimitsSample`] [m/s].
pub const MAX_SPEED_LIMIT_MPS: f64 = 100.0;
/// Largest accepted acceleration limit in a [`VehicleLimitsSample`] [m/s^2].
pub const MAX_ACCEL_LIMIT_MPS2: f64 = 100.0;

/// A known source, known bits only, every known limit finite and positive (a tilt below 90 deg),
/// every unknown one 0.
pub fn validate_limits(l: &VehicleLimitsSample, now_ns: u64) -> Result<(), RejectReason> {
    use crate::limit_bits::*;
    check_version(l.layout_version)?;
    if LimitsSource::from_wire(l.source).is_none() || l.known_mask & !ALL != 0 || l.reserved != 0 {
        return Err(RejectReason::UnknownEnum);
    }
    check_time(l.monotonic_ns, now_ns)?;
    let fields = [
        (HORIZONTAL_SPEED, l.horizontal_speed_max_mps, MAX_SPEED_LIMIT_MPS),
        (CLIMB_SPEED, l.climb_speed_max_mps, MAX_SPEED_LIMIT_MPS),
        (SINK_SPEED, l.sink_speed_max_mps, MAX_SPEED_LIMIT_MPS),
        (TILT, l.tilt_max_deg, 89.0),
        (HORIZONTAL_ACCEL, l.horizontal_accel_max_mps2, MAX_ACCEL_LIMIT_MPS2),
    ];
    for (bit, value, max) in fields {
        finite(&[value])?;
        let ok = if l.known_mask & bit != 0 { value > 0.0 && value <= max } else { value == 0.0 };
        if !ok {
            return Err(RejectReason::OutOfRange);
        }
    }
    Ok(())
}

/// Counts within capacity, `visited <= total` per face and the sums matching the totals, a valid box
/// for every face with cuboids (all zero for one without), a field of view within (0, 180) deg.
pub fn validate_coverage(c: &CoverageSample, now_ns: u64) -> Result<(), RejectReason> {
    check_version(c.layout_version)?;
    if c.object_count as usize > MAX_OBJECTS {
        return Err(RejectReason::Capacity);
    }
    if c.reserved != 0 {
        return Err(RejectReason::UnknownEnum);
    }
    check_time(c.monotonic_ns, now_ns)?;
    finite(&[c.camera_fov_deg])?;
    if !(c.camera_fov_deg > 0.0 && c.camera_fov_deg < 180.0) {
        return Err(RejectReason::OutOfRange);
    }
    let (mut visited, mut total) = (0u64, 0u64);
    for face in c.faces[..c.object_count as usize].iter().flatten() {
        if face.visited > face.total {
            return Err(RejectReason::OutOfRange);
        }
        if face.total > 0 {
            validate_box(&face.cuboids)?;
        } else if face.cuboids != WireBox::default() || face.visited != 0 {
            return Err(RejectReason::OutOfRange);
        }
        visited += u64::from(face.visited);
        total += u64::from(face.total);
    }
    if visited != u64::from(c.cuboids_visited) || total != u64::from(c.cuboids_total) {
        return Err(RejectReason::OutOfRange);
    }
    Ok(())
}

/// Rejects a `sequence` that does not increase (a duplicated or replayed sample).
///
/// [`SequenceCheck::accept_stamped`] also recognises a *restarted* publisher (a process killed and
/// started again counts from its start): a lower sequence with a newer timestamp than the last
/// accepted sample is accepted as a restart and counted ([`SequenceCheck::restarts`]); a repeated
/// sequence, or a lower one with an older timestamp, stays `out_of_order`.
#[derive(Clone, Copy, Debug, Default)]
pub struct SequenceCheck {
    last: Option<u64>,
    last_ns: u64,
    restarts: u64,
}

impl SequenceCheck {
    /// Sequences only: anything that does not increase is `out_of_order`.
    pub fn accept(&mut self, sequence: u64) -> Result<(), RejectReason> {
        match self.last {
            Some(l) if sequence <= l => Err(RejectReason::OutOfOrder),
            _ => {
                self.last = Some(sequence);
                Ok(())
            }
        }
    }

    /// Like [`SequenceCheck::accept`], but a lower sequence with a newer `monotonic_ns` is a
    /// restarted publisher: accepted, counted, and `Ok(true)` is returned.
    pub fn accept_stamped(&mut self, sequence: u64, monotonic_ns: u64) -> Result<bool, RejectReason> {
        let restarted = match self.last {
            Some(l) if sequence == l => return Err(RejectReason::OutOfOrder),
            Some(l) if sequence < l && monotonic_ns <= self.last_ns => return Err(RejectReason::OutOfOrder),
            Some(l) => sequence < l,
            None => false,
        };
        self.last = Some(sequence);
        self.last_ns = monotonic_ns;
        self.restarts += restarted as u64;
        Ok(restarted)
    }

    /// Restarts of the publisher seen by [`SequenceCheck::accept_stamped`].
    pub fn restarts(&self) -> u64 {
        self.restarts
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::WireObject;

    const NOW: u64 = 10_000_000_000;

    fn state() -> StateSample {
        StateSample {
            layout_version: LAYOUT_VERSION,
            valid: 1,
            sequence: 3,
            monotonic_ns: NOW - 1000,
            sim_time_s: 3.0,
            position: [1.0, 2.0, 3.0],
            velocity: [0.0; 3],
            position_sigma_m: 0.5,
        }
    }

    fn map() -> MapSample {
        let mut m = MapSample { version: 1, object_count: 1, obstacle_count: 1, monotonic_ns: NOW, ..Default::default() };
        m.objects[0] =
            WireObject { bounds: WireBox { min: [0.0; 3], max: [1.0; 3] }, search_distance: 27.0, face_mask: 0b1111, searched_mask: 0 };
        m.obstacles[0] = WireBox { min: [5.0; 3], max: [6.0; 3] };
        m
    }

    #[test]
    fn good_samples_pass() {
        assert_eq!(validate_state(&state(), NOW), Ok(()));
        assert_eq!(validate_map(&map(), NOW), Ok(()));
        let c = CommandSample { monotonic_ns: NOW, state_monotonic_ns: NOW - 5, horizon: 12, ..Default::default() };
        assert_eq!(validate_command(&c, NOW), Ok(()));
        let a = ActuationSample { layout_version: LAYOUT_VERSION, monotonic_ns: NOW, ..Default::default() };
        assert_eq!(validate_actuation(&a, NOW), Ok(()));
    }

    #[test]
    fn each_defect_is_named() {
        let mut s = state();
        s.position[1] = f64::NAN;
        assert_eq!(validate_state(&s, NOW), Err(RejectReason::NonFinite));
        let mut s = state();
        s.layout_version = 1;
        assert_eq!(validate_state(&s, NOW), Err(RejectReason::LayoutVersion));
        let mut s = state();
        s.valid = 7;
        assert_eq!(validate_state(&s, NOW), Err(RejectReason::UnknownEnum));
        let mut s = state();
        s.monotonic_ns = NOW + 5_000_000_000;
        assert_eq!(validate_state(&s, NOW), Err(RejectReason::Timestamp));
        let mut s = state();
        s.position[0] = 2e6;
        assert_eq!(validate_state(&s, NOW), Err(RejectReason::OutOfRange));
        let mut s = state();
        s.velocity[2] = -5e3;
        assert_eq!(validate_state(&s, NOW), Err(RejectReason::OutOfRange));
        // The estimate's error: finite and not negative (0, exact, is accepted).
        let mut s = state();
        s.position_sigma_m = -0.1;
        assert_eq!(validate_state(&s, NOW), Err(RejectReason::OutOfRange));
        s.position_sigma_m = f64::NAN;
        assert_eq!(validate_state(&s, NOW), Err(RejectReason::NonFinite));
        s.position_sigma_m = f64::INFINITY;
        assert_eq!(validate_state(&s, NOW), Err(RejectReason::NonFinite));
        s.position_sigma_m = 0.0;
        assert_eq!(validate_state(&s, NOW), Ok(()));

        let mut m = map();
        m.object_count = MAX_OBJECTS as u32 + 1;
        assert_eq!(validate_map(&m, NOW), Err(RejectReason::Capacity));
        let mut m = map();
        m.obstacles[0].max[2] = 5.0;
        assert_eq!(validate_map(&m, NOW), Err(RejectReason::EmptyBox));
        let mut m = map();
        m.objects[0].search_distance = 0.0;
        assert_eq!(validate_map(&m, NOW), Err(RejectReason::NonPositiveDistance));
        let mut m = map();
        m.objects[0].face_mask = 1 << 6;
        assert_eq!(validate_map(&m, NOW), Err(RejectReason::FaceMask));
        let mut m = map();
        m.objects[0].searched_mask = 0b10000;
        assert_eq!(validate_map(&m, NOW), Err(RejectReason::FaceMask));
        // Entries past the counts are not looked at.
        let mut m = map();
        m.obstacles[5].min[0] = f64::INFINITY;
        assert_eq!(validate_map(&m, NOW), Ok(()));

        let mut c = CommandSample { monotonic_ns: NOW, state_monotonic_ns: NOW, horizon: 2, ..Default::default() };
        c.planned_positions[1][0] = f64::NAN;
        assert_eq!(validate_command(&c, NOW), Err(RejectReason::NonFinite));
        c.planned_positions[1][0] = 0.0;
        c.horizon = MAX_HORIZON as u32 + 1;
        assert_eq!(validate_command(&c, NOW), Err(RejectReason::Capacity));
        c.horizon = 2;
        c.status = 99;
        assert_eq!(validate_command(&c, NOW), Err(RejectReason::UnknownEnum));
    }

    #[test]
    fn sequences_must_increase_and_rejections_are_counted() {
        let mut seq = SequenceCheck::default();
        assert!(seq.accept(0).is_ok());
        assert!(seq.accept(1).is_ok());
        assert_eq!(seq.accept(1), Err(RejectReason::OutOfOrder));
        // A restarted publisher counts from 0 again with newer timestamps; a replay does not.
        let mut seq = SequenceCheck::default();
        assert_eq!(seq.accept_stamped(40, 1_000), Ok(false));
        assert_eq!(seq.accept_stamped(40, 2_000), Err(RejectReason::OutOfOrder), "a repeat");
        assert_eq!(seq.accept_stamped(39, 900), Err(RejectReason::OutOfOrder), "an old sample");
        assert_eq!(seq.accept_stamped(0, 5_000), Ok(true), "a restart");
        assert_eq!(seq.accept_stamped(1, 5_100), Ok(false));
        assert_eq!(seq.restarts(), 1);
        let mut counters = RejectCounters::default();
        counters.record("test", "state", RejectReason::OutOfOrder);
        counters.record("test", "state", RejectReason::NonFinite);
        counters.record("test", "state", RejectReason::NonFinite);
        assert_eq!(counters.count(RejectReason::NonFinite), 2);
        assert_eq!(counters.total(), 3);
        assert_eq!(counters.nonzero().count(), 2);
    }

    fn coverage() -> CoverageSample {
        let mut c = CoverageSample { object_count: 1, sequence: 1, monotonic_ns: NOW, map_version: 1, ..Default::default() };
        c.faces[0][1] = crate::FaceCoverage { cuboids: WireBox { min: [1.0; 3], max: [2.0; 3] }, visited: 2, total: 5 };
        c.faces[0][3] = crate::FaceCoverage { cuboids: WireBox { min: [3.0; 3], max: [4.0; 3] }, visited: 0, total: 4 };
        (c.cuboids_visited, c.cuboids_total) = (2, 9);
        c
    }

    #[test]
    fn coverage_counts_boxes_and_the_field_of_view_are_checked() {
        assert_eq!(validate_coverage(&coverage(), NOW), Ok(()));
        let mut c = coverage();
        c.faces[0][1].visited = 6;
        c.cuboids_visited = 6;
        assert_eq!(validate_coverage(&c, NOW), Err(RejectReason::OutOfRange), "visited above total");
        let mut c = coverage();
        c.cuboids_total = 10;
        assert_eq!(validate_coverage(&c, NOW), Err(RejectReason::OutOfRange), "sum differs");
        let mut c = coverage();
        c.faces[0][3].cuboids.max[2] = f64::NAN;
        assert_eq!(validate_coverage(&c, NOW), Err(RejectReason::NonFinite));
        let mut c = coverage();
        c.faces[0][3].cuboids.max[2] = 0.0;
        assert_eq!(validate_coverage(&c, NOW), Err(RejectReason::EmptyBox));
        let mut c = coverage();
        c.faces[0][0].cuboids.max = [1.0; 3];
        assert_eq!(validate_coverage(&c, NOW), Err(RejectReason::OutOfRange), "a box on a face without cuboids");
        let mut c = coverage();
        c.object_count = MAX_OBJECTS as u32 + 1;
        assert_eq!(validate_coverage(&c, NOW), Err(RejectReason::Capacity));
        let mut c = coverage();
        c.camera_fov_deg = 180.0;
        assert_eq!(validate_coverage(&c, NOW), Err(RejectReason::OutOfRange));
        // Past object_count nothing is read.
        let mut c = coverage();
        c.faces[5][0].visited = 99;
        assert_eq!(validate_coverage(&c, NOW), Ok(()));
        let c = CoverageSample { layout_version: 4, ..coverage() };
        assert_eq!(validate_coverage(&c, NOW), Err(RejectReason::LayoutVersion));
    }
}
