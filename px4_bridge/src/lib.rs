//! `px4_bridge`: the PX4 offboard bridge between the planner (iceoryx2 samples, ENU) and a PX4
//! autopilot (MAVLink 2, local NED). See `docs/px4.md`.
//!
//! Threads: the link thread ([`vehicle`]) reads the autopilot, the setpoint thread ([`setpoint`])
//! streams setpoints and runs the mode machine ([`mode`]), the main thread ([`ipc`]) publishes
//! states and receives commands. They share [`shared::Shared`].

// Per-axis vector arithmetic reads best indexed.
#![allow(clippy::needless_range_loop)]

pub mod age;
pub mod args;
pub mod brake;
pub mod frames;
pub mod framing;
pub mod geometry;
pub mod interp;
pub mod ipc;
pub mod limits;
pub mod link;
pub mod mode;
pub mod params;
pub mod px4_modes;
pub mod realtime;
pub mod report;
pub mod setpoint;
pub mod shared;
pub mod vehicle;
