//! The ground station: one Zenoh router that every vehicle's link connects to, the checks of
//! [`link::ingest::Inbox`] on every sample that arrives, and rerun's web viewer showing what
//! passed, live (and recorded to an `.rrd` file the same viewer replays).
//!
//! It is read-only: it declares Zenoh subscribers and nothing else (no publisher, no queryable),
//! and its access control (`config/zenoh/station.json5`) refuses to route any publication towards
//! a vehicle. Losing it changes nothing on board.
//!
//! - [`settings`]: the command line and the checked settings.
//! - [`footprint`]: the camera footprint on the face being imaged (the paper's camera model).
//! - [`view`]: what is drawn for each vehicle.
//! - [`viewer_assets`]: the web viewer's files with a page that reaches only the station.
//! - [`process`]: the `sar_station` process.

pub mod footprint;
pub mod process;
pub mod settings;
pub mod view;
pub mod viewer_assets;
