//! What a run leaves behind, as records: the trajectory's rows and what the pictures are drawn from
//! (the CSV and the SVG files themselves are written by the application, `app::report`).

use interfaces::Phase;
use serde::Serialize;

use world::model::geometry::{Aabb, Vec3};

/// One executed step of the closed loop (one row of the trajectory CSV).
#[derive(Clone, Debug, Serialize)]
pub struct TickRecord {
    /// Step index, 0 for the first control applied.
    pub step: usize,
    /// Assessment or search (hold when the pipeline's planner had not answered that step).
    pub phase: Phase,
    /// Position after applying `control` [m].
    pub position: Vec3,
    /// Velocity after applying `control` [m/s].
    pub velocity: Vec3,
    /// Force applied during this step [N].
    pub control: Vec3,
    /// Cuboids visited after this step.
    pub visited: usize,
    /// Model build plus solve wall time of the tick that produced `control` [ms]
    /// (0 for assessment steps after the one-off P1 solve).
    pub tick_ms: f64,
    /// Binary variables of that tick's model.
    pub binaries: usize,
    /// Solver outcome / plan origin ("optimal", "time_limited", "fallback_shifted", ...).
    pub status: String,
    /// Whether the warm start was feasible and handed to HiGHS.
    pub warm_start_accepted: bool,
    /// Branch-and-bound nodes of that tick.
    pub nodes: i64,
}

/// Everything the pictures need, independent of how the run was produced (simulate or pipeline).
#[derive(Clone, Debug, Default)]
pub struct FlightLog {
    pub scenario: String,
    /// Surveillance bounds (may be infinite on some sides).
    pub bounds: Option<Aabb>,
    pub objects: Vec<Aabb>,
    pub obstacles: Vec<Aabb>,
    /// Search cuboids and whether each was visited.
    pub cuboids: Vec<(Aabb, bool)>,
    pub start: Vec3,
    /// Executed positions, one per step (the start not included).
    pub positions: Vec<Vec3>,
    /// Phase of each executed position (assessment or search).
    pub phases: Vec<Phase>,
    /// P1 waypoints (empty without an assessment phase).
    pub waypoints: Vec<Vec3>,
    /// The last plan over the horizon, drawn as the future trajectory.
    pub last_plan: Vec<Vec3>,
}
