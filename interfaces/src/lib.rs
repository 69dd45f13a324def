//! Wire types exchanged between the planner, the estimator and the flight controller.
//!
//! Every sample is `#[repr(C)]`, `Copy`, of fixed size and free of pointers, so it can be placed
//! in iceoryx2 shared memory and read in place by another process (zero-copy). Units are SI,
//! positions and velocities are in the local world frame **ENU** (x east, y north, z up, metres,
//! origin at the scenario's origin); see `docs/interfaces.md` for rates and the timing contract.
//!
//! A real driver (for example a PX4 offboard bridge) is written against this crate alone.

use iceoryx2::prelude::ZeroCopySend;

/// Bumped whenever the layout of any sample changes; receivers reject other versions.
pub const LAYOUT_VERSION: u32 = 1;
/// Objects of interest a [`MapSample`] can carry.
pub const MAX_OBJECTS: usize = 32;
/// Obstacles a [`MapSample`] can carry.
pub const MAX_OBSTACLES: usize = 64;
/// Longest planning horizon a [`CommandSample`] can carry.
pub const MAX_HORIZON: usize = 32;

/// An axis-aligned box `min <= p <= max` [m, ENU].
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct WireBox {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

/// The estimator's state of the vehicle, published once per tick.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct StateSample {
    /// Must equal [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// 1 when the estimate can be planned on, 0 when the estimator has lost it.
    pub valid: u32,
    /// Strictly increasing per estimator run.
    pub sequence: u64,
    /// `CLOCK_MONOTONIC` time at publication [ns].
    pub monotonic_ns: u64,
    /// Simulation (or mission) time of the estimate [s].
    pub sim_time_s: f64,
    /// Position [m, ENU].
    pub position: [f64; 3],
    /// Velocity [m/s, ENU].
    pub velocity: [f64; 3],
}

/// An object of interest: its box, the camera distance and which faces to search.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct WireObject {
    pub bounds: WireBox,
    /// Camera distance `d` from each searched face [m].
    pub search_distance: f64,
    /// Bit mask of faces to search: bit 0 `-x`, 1 `+x`, 2 `-y`, 3 `+y`, 4 `-z`, 5 `+z`.
    pub face_mask: u32,
    pub _pad: u32,
}

/// The map the planner plans on (the assessment phase's 3D map as boxes).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
pub struct MapSample {
    pub layout_version: u32,
    /// Increases whenever the content changes.
    pub version: u32,
    pub object_count: u32,
    pub obstacle_count: u32,
    pub objects: [WireObject; MAX_OBJECTS],
    pub obstacles: [WireBox; MAX_OBSTACLES],
}

impl Default for MapSample {
    fn default() -> Self {
        Self {
            layout_version: LAYOUT_VERSION,
            version: 0,
            object_count: 0,
            obstacle_count: 0,
            objects: [WireObject::default(); MAX_OBJECTS],
            obstacles: [WireBox::default(); MAX_OBSTACLES],
        }
    }
}

/// Mission phase carried by a command.
///
/// Carried on the wire as a `u32` ([`CommandSample::phase`]) so that an unknown value read from
/// shared memory is a rejected sample, never an invalid enum.
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Phase {
    #[default]
    Hold = 0,
    Assessment = 1,
    Search = 2,
    Done = 3,
}

/// How the command was obtained.
/// Carried on the wire as a `u32` ([`CommandSample::status`]).
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PlannerStatus {
    /// Solved to the configured gap.
    #[default]
    Optimal = 0,
    /// Time limit hit with a feasible incumbent.
    TimeLimited = 1,
    /// No usable solution; the previous plan shifted by one step.
    FallbackShifted = 2,
    /// No usable solution and the shifted plan was unsafe; braking.
    FallbackBraking = 3,
    /// Not planning (stale or missing state, mission done).
    Hold = 4,
}

/// The planner's answer to one [`StateSample`].
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
pub struct CommandSample {
    pub layout_version: u32,
    /// A [`Phase`] as `u32`.
    pub phase: u32,
    /// A [`PlannerStatus`] as `u32`.
    pub status: u32,
    /// Planned steps in `planned_positions` / `planned_velocities`.
    pub horizon: u32,
    pub sequence: u64,
    /// `sequence` of the state this command answers.
    pub state_sequence: u64,
    /// `CLOCK_MONOTONIC` time by which the controller needs it [ns].
    pub deadline_ns: u64,
    /// `CLOCK_MONOTONIC` time at publication [ns].
    pub monotonic_ns: u64,
    /// Force to apply over the next step `u_{t|t}` [N, ENU].
    pub force: [f64; 3],
    /// `p_{t+k+1|t}` for `k < horizon` [m, ENU].
    pub planned_positions: [[f64; 3]; MAX_HORIZON],
    /// `v_{t+k+1|t}` for `k < horizon` [m/s, ENU].
    pub planned_velocities: [[f64; 3]; MAX_HORIZON],
    /// Model build plus solve time of this tick [us].
    pub solve_us: u64,
    /// Binary variables in this tick's model.
    pub binaries: u32,
    /// Cuboids visited so far.
    pub cuboids_visited: u32,
    pub cuboids_total: u32,
    pub _pad: u32,
}

impl Default for CommandSample {
    fn default() -> Self {
        Self {
            layout_version: LAYOUT_VERSION,
            phase: Phase::Hold as u32,
            status: PlannerStatus::Hold as u32,
            horizon: 0,
            sequence: 0,
            state_sequence: 0,
            deadline_ns: 0,
            monotonic_ns: 0,
            force: [0.0; 3],
            planned_positions: [[0.0; 3]; MAX_HORIZON],
            planned_velocities: [[0.0; 3]; MAX_HORIZON],
            solve_us: 0,
            binaries: 0,
            cuboids_visited: 0,
            cuboids_total: 0,
            _pad: 0,
        }
    }
}

// Compile-time size checks: a layout change must bump LAYOUT_VERSION and these numbers together.
const _: () = assert!(core::mem::size_of::<WireBox>() == 48);
const _: () = assert!(core::mem::size_of::<StateSample>() == 80);
const _: () = assert!(core::mem::size_of::<WireObject>() == 64);
const _: () = assert!(core::mem::size_of::<MapSample>() == 16 + 64 * MAX_OBJECTS + 48 * MAX_OBSTACLES);
const _: () = assert!(core::mem::size_of::<CommandSample>() == 48 + 24 + 2 * 24 * MAX_HORIZON + 24);

impl Phase {
    pub fn from_wire(v: u32) -> Option<Self> {
        [Phase::Hold, Phase::Assessment, Phase::Search, Phase::Done].into_iter().find(|p| *p as u32 == v)
    }
}

impl PlannerStatus {
    pub fn from_wire(v: u32) -> Option<Self> {
        [
            PlannerStatus::Optimal,
            PlannerStatus::TimeLimited,
            PlannerStatus::FallbackShifted,
            PlannerStatus::FallbackBraking,
            PlannerStatus::Hold,
        ]
        .into_iter()
        .find(|p| *p as u32 == v)
    }

    pub fn is_fallback(self) -> bool {
        matches!(self, PlannerStatus::FallbackShifted | PlannerStatus::FallbackBraking)
    }
}
