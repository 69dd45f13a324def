//! The mock's JSON report.

use serde::Serialize;

use crate::link::LinkCounters;
use crate::px4::{Failsafe, ModeChange};

#[derive(Clone, Debug, Default, Serialize)]
pub struct SetpointStats {
    /// Valid setpoints (LOCAL_NED, for this system).
    pub received: u64,
    /// Setpoints in another frame (ignored, as PX4 does).
    pub ignored_frame: u64,
    /// Setpoints for another system.
    pub ignored_target: u64,
    /// Setpoints with a NaN in a field the type mask says is used.
    pub ignored_non_finite: u64,
    /// Valid setpoints received while in OFFBOARD, their rate and the largest gap between two.
    pub in_offboard: u64,
    pub offboard_rate_hz: f64,
    pub offboard_largest_gap_ms: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct ModeRequest {
    pub t_s: f64,
    pub mode: String,
    pub from: String,
    pub result: u8,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct Report {
    pub mode_timeline: Vec<ModeChange>,
    pub failsafes: Vec<Failsafe>,
    pub mode_requests: Vec<ModeRequest>,
    pub arm_requests: u64,
    pub final_mode: String,
    pub armed: bool,
    pub max_speed: f64,
    pub final_speed: f64,
    /// Local NED [m].
    pub final_position_ned: [f64; 3],
    pub setpoints: SetpointStats,
    pub link: LinkCounters,
    pub message_interval_requests: u64,
    /// Every 100 ms: [t_s, x, y, z (NED), speed, in OFFBOARD (1/0)].
    pub samples: Vec<[f64; 6]>,
    pub duration_s: f64,
}

pub fn write(path: &std::path::Path, report: &Report) -> std::io::Result<()> {
    runtime::write_atomic(path, &serde_json::to_vec_pretty(report).map_err(std::io::Error::other)?)
}
