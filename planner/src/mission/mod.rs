//! The mission: one core that decides where the vehicle goes and what is reported, used alike by
//! the closed loop in one process (`planner simulate`) and the pipeline's planner process
//! (`planner node`). They differ only in how a state arrives, where the command goes, and when a
//! solve runs (in-process, or on the node's solver thread against a deadline).
//!
//! - [`options`]: the planner's one typed, validated settings.
//! - [`core`]: [`MissionCore`], the phases (hold, assessment P1 with re-plans, search P2, done),
//!   visit bookkeeping and every command handed out.
//! - [`jobs`]: the planning work as data ([`Job`] -> [`Outcome`]) and the [`Worker`] that runs it.
//! - [`fallback`]: the one fallback (checked by the one safety check, `crate::safety`).
//! - [`visits`]: `V(n)`, owned by the core; [`credit`]: what earns it (a position in the cuboid, or its cell imaged).
//! - [`estimate`]: the filtered position and the margins against its error.
//! - [`progress`]: the search progress per face, for the ground station.
//! - [`summary`]: the mission summary (coverage, clearance and first contact, status, reasons).

pub mod core;
pub mod credit;
pub mod estimate;
pub mod fallback;
pub mod jobs;
pub mod options;
pub mod progress;
pub mod summary;
pub mod visits;

pub use self::core::{Command, LimitsAfterStart, MissionCore, MissionEnd, MissionPhase, SolveInfo};
pub use jobs::{AssessJob, Job, Outcome, StepJob, Worker, WorkerHooks};
pub use options::{OptionsError, PlannerOptions};

use world::model::cuboids::SearchCuboid;
use world::model::geometry::Aabb;
use world::scenario::Scenario;

/// Boxes the agent must keep out of, grown by the safety margin.
pub fn grown_keep_out(scn: &Scenario) -> Vec<Aabb> {
    grown_keep_out_with(scn, 0.0)
}

/// Boxes the agent must keep out of, grown by the safety margin plus `extra_m` (the estimate's
/// error, [`estimate::EstimateMargins::keep_out_extra_m`]).
pub(crate) fn grown_keep_out_with(scn: &Scenario, extra_m: f64) -> Vec<Aabb> {
    scn.keep_out_boxes().iter().map(|b| b.inflated(scn.agent.safety_margin + extra_m)).collect()
}

/// A box named by its corners (a map numbers only what has been revealed, so an index would not
/// name the scenario's box).
pub fn box_label(kind: &str, b: &Aabb) -> String {
    format!("{kind} [{:.1}, {:.1}, {:.1}]-[{:.1}, {:.1}, {:.1}]", b.min[0], b.min[1], b.min[2], b.max[0], b.max[1], b.max[2])
}

/// Names of the boxes of [`grown_keep_out`], in its order, for messages.
pub(crate) fn keep_out_labels(scn: &Scenario) -> Vec<String> {
    scn.obstacles
        .iter()
        .map(|b| box_label("the obstacle", b))
        .chain(scn.objects.iter().map(|o| box_label("the object", &o.bounds)))
        .collect()
}

/// A finite box around everything in the scenario, for the guidance grid.
pub fn guidance_area(scn: &Scenario, cuboids: &[SearchCuboid]) -> Aabb {
    let mut lo = scn.agent.start;
    let mut hi = scn.agent.start;
    let boxes = scn.keep_out_boxes();
    for b in boxes.iter().chain(cuboids.iter().map(|c| &c.bounds)) {
        for k in 0..3 {
            lo[k] = lo[k].min(b.min[k]);
            hi[k] = hi[k].max(b.max[k]);
        }
    }
    let mut area = Aabb::new(lo.map(|v| v - 60.0), hi.map(|v| v + 60.0));
    for k in 0..3 {
        area.min[k] = area.min[k].max(scn.bounds.min[k]);
        area.max[k] = area.max[k].min(scn.bounds.max[k]);
    }
    area
}
