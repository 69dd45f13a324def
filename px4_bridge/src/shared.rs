//! What the bridge's three threads share: the link thread writes the vehicle's state and feeds
//! the mode machine, the IPC thread publishes states and stores commands, the setpoint thread
//! streams. One mutex; every critical section is short and never does I/O (no socket or serial
//! write, no `eprintln!`: log lines are queued under the lock and printed after it).

use std::collections::VecDeque;
use std::net::SocketAddr;
use std::sync::atomic::AtomicBool;
use std::sync::{Condvar, Mutex, MutexGuard};

use interfaces::{CommandSample, StateSample, WireBox};

use crate::mode::ModeMachine;
use runtime::run_report::bridge::DropCounters;

/// Where the latest vehicle state came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StateSource {
    Odometry,
    LocalPositionNed,
}

/// The vehicle's latest state, converted to the scenario's ENU frame.
#[derive(Clone, Copy, Debug)]
pub struct VehicleState {
    pub position: [f64; 3],
    pub velocity: [f64; 3],
    /// 1-sigma position error, the largest axis's [m] (`StateSample::position_sigma_m`).
    pub position_sigma_m: f64,
    /// ENU yaw [rad] (counter-clockwise from east), when the autopilot sent an attitude.
    pub yaw: Option<f64>,
    /// `CLOCK_MONOTONIC` at receipt [ns].
    pub received_ns: u64,
    /// How old it already was at receipt (link delay beyond the least seen) [ns].
    pub age_at_receipt_ns: u64,
    pub source: StateSource,
}

/// States published this run, newest last (the commands answer them).
pub const PUBLISHED_KEPT: usize = 64;

pub struct State {
    pub machine: ModeMachine,
    /// The autopilot's (system, component), once its HEARTBEAT came.
    pub autopilot: Option<(u32, u8)>,
    pub vehicle: Option<VehicleState>,
    pub published: VecDeque<StateSample>,
    /// The latest accepted command and its receipt time.
    pub command: Option<(CommandSample, u64)>,
    /// Set by the IPC thread when a command arrives, cleared by the setpoint thread.
    pub command_new: bool,
    pub last_command_ns: Option<u64>,
    /// The latest command is the planner's `Phase::Done`.
    pub plan_done: bool,
    /// Boxes of the map's objects (the yaw looks at the nearest one).
    pub objects: Vec<WireBox>,
    /// The map's objects and obstacles: no takeover inside one (grown by the margin).
    pub keep_out: Vec<WireBox>,
    /// Distance between the vehicle and the last setpoint sent along the plan [m].
    pub tracking_error_m: Option<f64>,
    /// The limits sample is on `sar/vehicle_limits`.
    pub limits_published: bool,
    /// The autopilot's UDP address, latched at its first HEARTBEAT, and its MAV_AUTOPILOT.
    pub autopilot_address: Option<SocketAddr>,
    pub autopilot_kind: Option<String>,
    pub drops: DropCounters,
    pub states_received: u64,
    pub message_interval_acks: u64,
    pub heartbeats_other_address: u64,
    pub odometry_local_frd_refused: u64,
}

pub struct Shared {
    pub state: Mutex<State>,
    /// Wakes the setpoint thread (a new command, the stop).
    pub wake: Condvar,
    /// Every thread ends (set by the setpoint thread once the hand-back is over).
    pub stop: AtomicBool,
    /// SIGINT / SIGTERM arrived: the hand-back begins.
    pub stop_requested: AtomicBool,
}

impl Shared {
    pub fn new(machine: ModeMachine) -> Self {
        Shared {
            state: Mutex::new(State {
                machine,
                autopilot: None,
                vehicle: None,
                published: VecDeque::with_capacity(PUBLISHED_KEPT),
                command: None,
                command_new: false,
                last_command_ns: None,
                plan_done: false,
                objects: Vec::new(),
                keep_out: Vec::new(),
                tracking_error_m: None,
                limits_published: false,
                autopilot_address: None,
                autopilot_kind: None,
                drops: DropCounters::default(),
                states_received: 0,
                message_interval_acks: 0,
                heartbeats_other_address: 0,
                odometry_local_frd_refused: 0,
            }),
            wake: Condvar::new(),
            stop: AtomicBool::new(false),
            stop_requested: AtomicBool::new(false),
        }
    }

    /// The lock; a panicked thread does not take the others down with it.
    pub fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl State {
    /// The published state with this sequence.
    pub fn published_state(&self, sequence: u64) -> Option<&StateSample> {
        self.published.iter().rev().find(|s| s.sequence == sequence)
    }
}
