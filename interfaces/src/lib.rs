//! Wire types exchanged between the planner, the estimator and the flight controller.
//!
//! Every sample is `#[repr(C)]`, `Copy`, of fixed size and free of pointers, so it can be placed
//! in iceoryx2 shared memory and read in place by another process (zero-copy). Units are SI,
//! positions and velocities are in the local world frame **ENU** (x east, y north, z up, metres,
//! origin at the scenario's origin); times are `CLOCK_MONOTONIC` nanoseconds ([`monotonic_ns`]),
//! which all processes on one machine share. See `docs/interfaces.md` for rates and the timing
//! contract.
//!
//! - [`services`]: the service names and their one set of QoS settings (every process builds its
//!   ports there, so two processes can never disagree).
//! - [`validate`]: the checks every receiver applies to every sample, with a [`validate::RejectReason`].
//!
//! A real driver (for example a PX4 offboard bridge) is written against this crate alone.
//!
//! # Safety (the `ZeroCopySend` contract)
//! Each type here is self-contained: no pointers, references or heap handles, `#[repr(C)]` so that
//! every process compiled from this crate agrees on the layout, and only fields for which any bit
//! pattern is a valid value (numbers; enums travel as `u32` and are decoded with `from_wire`).

pub mod services;
pub mod validate;

use iceoryx2::prelude::ZeroCopySend;

/// Bumped whenever the layout of any sample changes; receivers reject other versions.
pub const LAYOUT_VERSION: u32 = 6;
/// Objects of interest a [`MapSample`] can carry.
pub const MAX_OBJECTS: usize = 32;
/// Obstacles a [`MapSample`] can carry.
pub const MAX_OBSTACLES: usize = 64;
/// Longest planning horizon a [`CommandSample`] can carry.
pub const MAX_HORIZON: usize = 32;

/// `CLOCK_MONOTONIC` now [ns]: the time base of every timestamp on the wire.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// An axis-aligned box `min <= p <= max` [m, ENU]; valid only with `min < max` on every axis.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct WireBox {
    /// Lower corner [m, ENU].
    pub min: [f64; 3],
    /// Upper corner [m, ENU].
    pub max: [f64; 3],
}

/// The estimator's state of the vehicle, published once per tick (every `tick_ms` of wall time,
/// one `dT` of simulated time).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct StateSample {
    /// Must equal [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// 1 when the estimate can be planned on, 0 when the estimator has lost it (the planner then
    /// holds). Any other value is rejected.
    pub valid: u32,
    /// Strictly increasing per estimator run, starting at 0; the command answering this state
    /// carries it back as [`CommandSample::state_sequence`].
    pub sequence: u64,
    /// `CLOCK_MONOTONIC` time at publication [ns]; the tick's deadline is measured from it.
    pub monotonic_ns: u64,
    /// Simulation (mission) time of the estimate [s]: `sequence * dT` for the stub.
    pub sim_time_s: f64,
    /// Position [m, ENU].
    pub position: [f64; 3],
    /// Velocity [m/s, ENU].
    pub velocity: [f64; 3],
    /// 1-sigma error of `position` per axis [m], finite and `>= 0` (0: exact). The largest axis's
    /// when the estimator's errors differ by axis. The planner credits visits and keeps its
    /// clearance with margins of this (docs/formulation.md, "Margins against the state estimate's
    /// error").
    pub position_sigma_m: f64,
}

/// Faces of a box in wire order (bit `i` of [`WireObject::face_mask`]): `-x +x -y +y -z +z`.
pub const FACE_NAMES: [&str; 6] = ["-x", "+x", "-y", "+y", "-z", "+z"];

/// An object of interest: its box, the camera distance and which faces to search.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct WireObject {
    /// The object's box [m, ENU]; the planner also keeps out of it.
    pub bounds: WireBox,
    /// Camera distance `d` from each searched face [m], > 0.
    pub search_distance: f64,
    /// Bit mask of faces to search: bit 0 `-x`, 1 `+x`, 2 `-y`, 3 `+y`, 4 `-z`, 5 `+z`
    /// ([`FACE_NAMES`]); no other bit may be set.
    pub face_mask: u32,
    /// Bit mask of faces already searched (e.g. by another vehicle); the planner marks their
    /// cuboids visited. Subset of `face_mask`.
    pub searched_mask: u32,
}

/// The map the planner plans on (the assessment phase's 3D map as boxes). Published by the
/// estimator (the mapping stand-in) whenever its content changes; the planner plans (P2) on the
/// latest valid one it has received.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
pub struct MapSample {
    /// Must equal [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// Increases whenever the content changes (1 for the first map); a receiver ignores a version
    /// it already has.
    pub version: u32,
    /// Entries of `objects` in use, `<= MAX_OBJECTS`.
    pub object_count: u32,
    /// Entries of `obstacles` in use, `<= MAX_OBSTACLES`.
    pub obstacle_count: u32,
    /// `CLOCK_MONOTONIC` time at publication [ns].
    pub monotonic_ns: u64,
    /// Objects of interest (searched and avoided); entries past `object_count` are ignored.
    pub objects: [WireObject; MAX_OBJECTS],
    /// Obstacles (avoided) [m, ENU]; entries past `obstacle_count` are ignored.
    pub obstacles: [WireBox; MAX_OBSTACLES],
}

impl Default for MapSample {
    fn default() -> Self {
        Self {
            layout_version: LAYOUT_VERSION,
            version: 0,
            object_count: 0,
            obstacle_count: 0,
            monotonic_ns: 0,
            objects: [WireObject::default(); MAX_OBJECTS],
            obstacles: [WireBox::default(); MAX_OBSTACLES],
        }
    }
}

/// Mission phase carried by a command ([`CommandSample::phase`], as `u32`, so that an unknown value
/// read from shared memory is a rejected sample, never an invalid enum).
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Not flying the mission yet (waiting for a state or a map, or solving P1): brake to hover.
    #[default]
    Hold = 0,
    /// Flying the assessment plan (P1), open loop.
    Assessment = 1,
    /// Searching (P2), one solve per tick.
    Search = 2,
    /// Mission over (every cuboid visited, or the step limit): brake to hover.
    Done = 3,
}

/// How the command's force was obtained ([`CommandSample::status`], as `u32`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlannerStatus {
    /// Solved to the configured gap (or the P1 plan, solved to its gap).
    #[default]
    Optimal = 0,
    /// Time limit hit with a feasible incumbent.
    TimeLimited = 1,
    /// No usable solution in time; the latest plan shifted to this state, checked safe.
    FallbackShifted = 2,
    /// No usable solution in time and no safe shifted plan: braking.
    FallbackBraking = 3,
    /// Not planning (waiting for a state or map, P1 or the search model being prepared, mission
    /// done): braking.
    Hold = 4,
}

/// Why a command is a fallback or a hold ([`CommandSample::fallback_cause`], as `u32`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FallbackCause {
    /// Not a fallback.
    #[default]
    None = 0,
    /// The solve for this state was still running at the deadline.
    SolveLate = 1,
    /// The solver was still busy with an earlier state, so this state was never solved.
    SolverBusy = 2,
    /// The solve finished in time without a usable (safe) plan.
    NoSolution = 3,
    /// P1, the search model or a new map is being prepared; nothing to fly yet.
    Preparing = 4,
    /// The state was marked invalid by the estimator.
    InvalidState = 5,
    /// The mission is over.
    MissionDone = 6,
    /// The state was older than one tick when it arrived (a stalled estimator or transport): not
    /// planned on, answered with a braking hold.
    StaleState = 7,
    /// The plan in hand is not safe on the newest map (a box revealed on its path), or its braking
    /// path would leave the space the map has seen: braking (P1 is re-planned meanwhile).
    PlanUnsafe = 8,
}

/// The planner's answer to one [`StateSample`], published before that state's deadline.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
pub struct CommandSample {
    /// Must equal [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// A [`Phase`] as `u32`.
    pub phase: u32,
    /// A [`PlannerStatus`] as `u32`.
    pub status: u32,
    /// Planned steps in `planned_positions` / `planned_velocities`, `<= MAX_HORIZON`.
    pub horizon: u32,
    /// Strictly increasing per planner run.
    pub sequence: u64,
    /// `sequence` of the state this command answers.
    pub state_sequence: u64,
    /// `monotonic_ns` of the state this command answers [ns].
    pub state_monotonic_ns: u64,
    /// `CLOCK_MONOTONIC` time by which the controller needs it [ns]:
    /// `state_monotonic_ns + deadline_fraction * tick`.
    pub deadline_ns: u64,
    /// `CLOCK_MONOTONIC` time at publication [ns] (before `deadline_ns` unless late).
    pub monotonic_ns: u64,
    /// Force to apply over the next step `u_{t|t}` [N, ENU], `|u_i| <= u_max` per axis.
    pub force: [f64; 3],
    /// The state the plan is rolled out from [m, ENU]: the answered state as the planner estimated
    /// it, or, when it re-plans from its reference, where its previous plan put the vehicle now.
    /// A controller that flies the planned positions starts the first step here, so that its
    /// setpoints run along the plan rather than restart from the vehicle at every command.
    pub start_position: [f64; 3],
    /// The velocity of that state [m/s, ENU].
    pub start_velocity: [f64; 3],
    /// `p_{t+k+1|t}` for `k < horizon` [m, ENU]: entry 0 is where the vehicle should be one `dT`
    /// after the answered state.
    pub planned_positions: [[f64; 3]; MAX_HORIZON],
    /// `v_{t+k+1|t}` for `k < horizon` [m/s, ENU].
    pub planned_velocities: [[f64; 3]; MAX_HORIZON],
    /// Guidance + model build + solve wall time of the plan this command comes from [us]
    /// (0 for holds and for shifted plans computed earlier).
    pub solve_us: u64,
    /// Branch-and-bound nodes of that solve.
    pub nodes: u64,
    /// Binary variables in that solve's model.
    pub binaries: u32,
    /// Cuboids visited so far (planner's view, on its map).
    pub cuboids_visited: u32,
    /// Cuboids on the planner's map.
    pub cuboids_total: u32,
    /// A [`FallbackCause`] as `u32`.
    pub fallback_cause: u32,
    /// 1 when the solve's warm start was feasible and handed to the solver, else 0.
    pub warm_start_accepted: u32,
    /// `version` of the [`MapSample`] the plan was made on (0: none yet).
    pub map_version: u32,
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
            state_monotonic_ns: 0,
            deadline_ns: 0,
            monotonic_ns: 0,
            force: [0.0; 3],
            start_position: [0.0; 3],
            start_velocity: [0.0; 3],
            planned_positions: [[0.0; 3]; MAX_HORIZON],
            planned_velocities: [[0.0; 3]; MAX_HORIZON],
            solve_us: 0,
            nodes: 0,
            binaries: 0,
            cuboids_visited: 0,
            cuboids_total: 0,
            fallback_cause: FallbackCause::None as u32,
            warm_start_accepted: 0,
            map_version: 0,
        }
    }
}

/// Where an actuation's force came from ([`ActuationSample::source`], as `u32`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ActuationSource {
    /// The force of the command answering this state, received before its deadline.
    #[default]
    Command = 0,
    /// No fresh command by the deadline: braking to hover (a deadline miss).
    Hold = 1,
}

/// What the controller sends to the plant once per state: the force to apply over the next `dT`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct ActuationSample {
    /// Must equal [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// An [`ActuationSource`] as `u32`.
    pub source: u32,
    /// Strictly increasing per controller run.
    pub sequence: u64,
    /// `sequence` of the state this actuation answers (the plant applies it from that state).
    pub state_sequence: u64,
    /// `sequence` of the command applied (meaningless for a hold).
    pub command_sequence: u64,
    /// `CLOCK_MONOTONIC` time at publication [ns].
    pub monotonic_ns: u64,
    /// Force [N, ENU].
    pub force: [f64; 3],
    /// The command's [`Phase`] as `u32` (the last known phase for a hold).
    pub phase: u32,
    /// Reserved, 0.
    pub reserved: u32,
}

/// Where a [`VehicleLimitsSample`]'s numbers come from ([`VehicleLimitsSample::source`], as `u32`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LimitsSource {
    /// Not a valid source (a zeroed sample).
    #[default]
    Unknown = 0,
    /// Read from the autopilot's parameters (PX4: `MPC_XY_VEL_MAX`, `MPC_Z_VEL_MAX_UP`,
    /// `MPC_Z_VEL_MAX_DN`, `MPC_TILTMAX_AIR`, `MPC_ACC_HOR_MAX`) with PARAM_REQUEST_READ.
    Vehicle = 1,
    /// Not read: the operator's `--assume-limits` (an autopilot that does not answer parameter
    /// requests); the numbers are the flag's.
    Assumed = 2,
}

impl LimitsSource {
    pub fn from_wire(v: u32) -> Option<Self> {
        [LimitsSource::Vehicle, LimitsSource::Assumed].into_iter().find(|p| *p as u32 == v)
    }
    pub fn as_str(self) -> &'static str {
        match self {
            LimitsSource::Unknown => "unknown",
            LimitsSource::Vehicle => "vehicle",
            LimitsSource::Assumed => "assumed",
        }
    }
}

/// Bits of [`VehicleLimitsSample::known_mask`]: which limits the sample carries.
pub mod limit_bits {
    /// `horizontal_speed_max_mps` (`MPC_XY_VEL_MAX`).
    pub const HORIZONTAL_SPEED: u32 = 1 << 0;
    /// `climb_speed_max_mps` (`MPC_Z_VEL_MAX_UP`).
    pub const CLIMB_SPEED: u32 = 1 << 1;
    /// `sink_speed_max_mps` (`MPC_Z_VEL_MAX_DN`).
    pub const SINK_SPEED: u32 = 1 << 2;
    /// `tilt_max_deg` (`MPC_TILTMAX_AIR`).
    pub const TILT: u32 = 1 << 3;
    /// `horizontal_accel_max_mps2` (`MPC_ACC_HOR_MAX`).
    pub const HORIZONTAL_ACCEL: u32 = 1 << 4;
    /// Every bit in use.
    pub const ALL: u32 = (1 << 5) - 1;
}

/// The vehicle's own motion limits, published by a driver (the PX4 bridge) once it has read them
/// from the autopilot, before it takes the vehicle over (history 1: a late subscriber still gets
/// it). The planner flies the tighter of these and the scenario's `[agent]` limits.
/// A field whose bit in `known_mask` is clear is not known and must be 0.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct VehicleLimitsSample {
    /// Must equal [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// A [`LimitsSource`] as `u32`.
    pub source: u32,
    /// `CLOCK_MONOTONIC` time at publication [ns].
    pub monotonic_ns: u64,
    /// Bits of [`limit_bits`]: which of the fields below are known.
    pub known_mask: u32,
    /// Reserved, 0.
    pub reserved: u32,
    /// Largest horizontal speed, a norm over x and y [m/s] (`MPC_XY_VEL_MAX`).
    pub horizontal_speed_max_mps: f64,
    /// Largest climb rate [m/s] (`MPC_Z_VEL_MAX_UP`).
    pub climb_speed_max_mps: f64,
    /// Largest sink rate, positive [m/s] (`MPC_Z_VEL_MAX_DN`).
    pub sink_speed_max_mps: f64,
    /// Largest tilt in flight [deg] (`MPC_TILTMAX_AIR`): the horizontal acceleration is at most
    /// `g tan(tilt)`.
    pub tilt_max_deg: f64,
    /// Largest horizontal acceleration of the autopilot's own trajectories [m/s^2]
    /// (`MPC_ACC_HOR_MAX`).
    pub horizontal_accel_max_mps2: f64,
}

/// One face of one object: how far the planner's search of it has come.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
pub struct FaceCoverage {
    /// The smallest box holding every search cuboid of this face [m, ENU]; all zero when the face
    /// has none (`total == 0`).
    pub cuboids: WireBox,
    /// Search cuboids of this face visited so far (the planner's `V(n)`), `<= total`.
    pub visited: u32,
    /// Search cuboids of this face on the planner's map.
    pub total: u32,
}

/// The planner's search progress per face of every object, published by the planner node when it
/// changes (a cuboid visited, a new map) and at least once a second. It is what an operator's
/// ground station shows as coverage; nothing on board reads it.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
pub struct CoverageSample {
    /// Must equal [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// Entries of `faces` in use (the map's objects), `<= MAX_OBJECTS`.
    pub object_count: u32,
    /// Strictly increasing per planner run.
    pub sequence: u64,
    /// `CLOCK_MONOTONIC` time at publication [ns].
    pub monotonic_ns: u64,
    /// `version` of the [`MapSample`] the cuboids come from (0: none yet).
    pub map_version: u32,
    /// Cuboids visited over all faces (the sum of `visited`).
    pub cuboids_visited: u32,
    /// Cuboids on the map (the sum of `total`).
    pub cuboids_total: u32,
    /// Reserved, 0.
    pub reserved: u32,
    /// The camera's field of view `varphi` [deg], within (0, 180): the footprint on a surface at
    /// distance `d` is a square of side `2 d tan(varphi / 2)`.
    pub camera_fov_deg: f64,
    /// Per object (index as in the map) and face (wire order, [`FACE_NAMES`]); entries past
    /// `object_count` are ignored.
    pub faces: [[FaceCoverage; 6]; MAX_OBJECTS],
}

impl Default for CoverageSample {
    fn default() -> Self {
        Self {
            layout_version: LAYOUT_VERSION,
            object_count: 0,
            sequence: 0,
            monotonic_ns: 0,
            map_version: 0,
            cuboids_visited: 0,
            cuboids_total: 0,
            reserved: 0,
            camera_fov_deg: 60.0,
            faces: [[FaceCoverage::default(); 6]; MAX_OBJECTS],
        }
    }
}

// Compile-time size checks: a layout change must bump LAYOUT_VERSION and these numbers together.
const _: () = assert!(core::mem::size_of::<WireBox>() == 48);
const _: () = assert!(core::mem::size_of::<StateSample>() == 88);
const _: () = assert!(core::mem::size_of::<WireObject>() == 64);
const _: () = assert!(core::mem::size_of::<MapSample>() == 24 + 64 * MAX_OBJECTS + 48 * MAX_OBSTACLES);
const _: () = assert!(core::mem::size_of::<CommandSample>() == 16 + 40 + 24 + 48 + 2 * 24 * MAX_HORIZON + 16 + 24);
const _: () = assert!(core::mem::size_of::<ActuationSample>() == 8 + 32 + 24 + 8);
const _: () = assert!(core::mem::size_of::<VehicleLimitsSample>() == 24 + 40);
const _: () = assert!(core::mem::size_of::<FaceCoverage>() == 48 + 8);
const _: () = assert!(core::mem::size_of::<CoverageSample>() == 48 + 56 * 6 * MAX_OBJECTS);
const _: () = assert!(MAX_OBJECTS >= 32 && MAX_OBSTACLES >= 64);

impl Phase {
    pub fn from_wire(v: u32) -> Option<Self> {
        [Phase::Hold, Phase::Assessment, Phase::Search, Phase::Done].into_iter().find(|p| *p as u32 == v)
    }
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::Hold => "hold",
            Phase::Assessment => "assessment",
            Phase::Search => "search",
            Phase::Done => "done",
        }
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

    pub fn as_str(self) -> &'static str {
        match self {
            PlannerStatus::Optimal => "optimal",
            PlannerStatus::TimeLimited => "time_limited",
            PlannerStatus::FallbackShifted => "fallback_shifted",
            PlannerStatus::FallbackBraking => "fallback_braking",
            PlannerStatus::Hold => "hold",
        }
    }
}

impl FallbackCause {
    pub fn from_wire(v: u32) -> Option<Self> {
        use FallbackCause::*;
        [None, SolveLate, SolverBusy, NoSolution, Preparing, InvalidState, MissionDone, StaleState, PlanUnsafe]
            .into_iter()
            .find(|p| *p as u32 == v)
    }
    pub fn as_str(self) -> &'static str {
        match self {
            FallbackCause::None => "none",
            FallbackCause::SolveLate => "solve_late",
            FallbackCause::SolverBusy => "solver_busy",
            FallbackCause::NoSolution => "no_solution",
            FallbackCause::Preparing => "preparing",
            FallbackCause::InvalidState => "invalid_state",
            FallbackCause::MissionDone => "mission_done",
            FallbackCause::StaleState => "stale_state",
            FallbackCause::PlanUnsafe => "plan_unsafe",
        }
    }
}

impl ActuationSource {
    pub fn from_wire(v: u32) -> Option<Self> {
        [ActuationSource::Command, ActuationSource::Hold].into_iter().find(|p| *p as u32 == v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reports are read by people and by older readers: the JSON spelling of each status enum must
    /// stay the text `as_str` prints, and read back to the same variant.
    #[test]
    fn serde_spelling_is_the_printed_name() {
        fn check<T: serde::Serialize + serde::de::DeserializeOwned + PartialEq + core::fmt::Debug + Copy>(
            all: &[T],
            name: fn(T) -> &'static str,
        ) {
            assert!(all.len() >= 4);
            for &v in all {
                let json = serde_json::to_string(&v).unwrap();
                assert_eq!(json, format!("\"{}\"", name(v)));
                assert_eq!(serde_json::from_str::<T>(&json).unwrap(), v);
            }
        }
        let phases: Vec<Phase> = (0..16).filter_map(Phase::from_wire).collect();
        let statuses: Vec<PlannerStatus> = (0..16).filter_map(PlannerStatus::from_wire).collect();
        let causes: Vec<FallbackCause> = (0..16).filter_map(FallbackCause::from_wire).collect();
        check(&phases, Phase::as_str);
        check(&statuses, PlannerStatus::as_str);
        check(&causes, FallbackCause::as_str);
        assert!(serde_json::from_str::<PlannerStatus>("\"fallback\"").is_err());
    }
}
