//! Command-line flags.

use clap::Parser;

fn parse_origin(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s.split(',').map(|p| p.trim().parse::<f64>().map_err(|e| format!("{p:?}: {e}"))).collect::<Result<_, _>>()?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([*x, *y, *z]),
        _ => Err(format!("{s:?}: expected X,Y,Z")),
    }
}

/// PX4 offboard bridge: vehicle states out to the planner, its plans in as MAVLink setpoints.
#[derive(Parser, Debug, Clone)]
#[command(name = "px4_bridge", version)]
pub struct Args {
    /// MAVLink address: udpin:HOST:PORT, udpout:HOST:PORT, udpbcast:HOST:PORT or serial:DEVICE:BAUD.
    #[arg(long, default_value = "udpin:0.0.0.0:14540")]
    pub mavlink: String,
    /// iceoryx2 prefix of the run (the planner's --prefix).
    #[arg(long, default_value = "sar_")]
    pub prefix: String,
    /// Planner tick [ms]: one StateSample per tick (in real time a tick is the scenario's dT).
    #[arg(long, default_value_t = 1000.0)]
    pub tick_ms: f64,
    /// Seconds between the plan's entries (default: one tick).
    #[arg(long)]
    pub plan_dt_s: Option<f64>,
    /// A state's deadline as a fraction of the tick (the planner's --deadline-fraction).
    #[arg(long, default_value_t = 0.8)]
    pub deadline_fraction: f64,
    /// Scenario (ENU) coordinates of PX4's local origin.
    #[arg(long, default_value = "0,0,0", value_parser = parse_origin)]
    pub origin: [f64; 3],
    /// Setpoint stream rate [Hz].
    #[arg(long, default_value_t = 20.0)]
    pub setpoint_hz: f64,
    /// No planner command for this long in OFFBOARD: ask for AUTO.LOITER [s].
    #[arg(long, default_value_t = 3.0)]
    pub planner_loss_s: f64,
    /// No autopilot HEARTBEAT for this long: the autopilot is lost, no states are published [s].
    #[arg(long, default_value_t = 3.0)]
    pub heartbeat_loss_s: f64,
    /// Hold setpoints streamed before OFFBOARD is asked for [s] (PX4 needs a stream first).
    #[arg(long, default_value_t = 1.0)]
    pub prime_s: f64,
    /// Requests for OFFBOARD (and for arming, and for LOITER) before giving up.
    #[arg(long, default_value_t = 5)]
    pub max_attempts: u32,
    /// Arm the vehicle (COMPONENT_ARM_DISARM) before asking for OFFBOARD; without it the bridge
    /// waits for the operator to arm.
    #[arg(long)]
    pub arm: bool,
    /// Only this system is the autopilot (default: the first flight controller's HEARTBEAT).
    #[arg(long)]
    pub autopilot_sysid: Option<u32>,
    /// Our MAVLink system id (default: the autopilot's, as a companion computer on the vehicle).
    #[arg(long)]
    pub sysid: Option<u32>,
    /// Our MAVLink component id (191: MAV_COMP_ID_ONBOARD_COMPUTER).
    #[arg(long, default_value_t = 191)]
    pub compid: u8,
    /// ODOMETRY / LOCAL_POSITION_NED rate asked for with SET_MESSAGE_INTERVAL [Hz].
    #[arg(long, default_value_t = 30.0)]
    pub state_hz: f64,
    /// SCHED_FIFO base priority of the bridge's threads (they run at base + 1; 0: SCHED_OTHER).
    #[arg(long, default_value_t = 20)]
    pub rt_priority: i32,
    /// JSON report written at exit.
    #[arg(long)]
    pub report: Option<std::path::PathBuf>,
}
