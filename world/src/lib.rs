//! The mission's world, free of any solver: what the planner, the stubs and the drivers share.
//!
//! - [`scenario`]: the scenario file (TOML, validated with the bad key named).
//! - [`model`]: geometry, the agent's dynamics (`x_t = Phi x_{t-1} + Gamma u_{t-1}`), the camera
//!   (`r(d) = 2 d tan(phi/2)`), search cuboids and their coverage.
//! - [`coverage`]: the camera coverage of a flown path, with occlusion (the summary's `coverage`).
//! - [`imaging`]: the camera's record of imaged face points, sample by sample (coverage and `V(n)` credit).
//! - [`limits`]: the motion limits in force (scenario, vehicle, the paper's per-axis box) and their sources.
//! - [`map`]: wire maps ([`interfaces::MapSample`]) to and from the scenario's boxes.
//! - [`reveal`]: the mapping stand-in that reveals the ground truth within sensing range.

pub mod coverage;
pub mod imaging;
pub mod limits;
pub mod map;
pub mod model;
pub mod reveal;
pub mod scenario;
