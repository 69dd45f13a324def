//! What a run leaves behind on disk: the per-tick trajectory CSV and the SVG pictures (the records
//! they are drawn from are the planner's, `planner::report`).

pub mod csv;
pub mod face_coverage;
pub mod svg;
