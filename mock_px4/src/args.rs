//! Command-line flags.

use clap::Parser;

pub fn parse_xyz(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s.split(',').map(|p| p.trim().parse::<f64>().map_err(|e| format!("{p:?}: {e}"))).collect::<Result<_, _>>()?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([*x, *y, *z]),
        _ => Err(format!("{s:?}: expected X,Y,Z")),
    }
}

/// A MAVLink vehicle simulator that speaks like PX4 and enforces its offboard rules.
#[derive(Parser, Debug, Clone)]
#[command(name = "mock_px4", version)]
pub struct Args {
    /// Where telemetry goes (the bridge's udpin address; PX4 SITL's offboard link sends to 14540).
    #[arg(long, default_value = "127.0.0.1:14540")]
    pub remote: String,
    /// Local UDP address (PX4 SITL sends from 14580; port 0 picks a free one).
    #[arg(long, default_value = "0.0.0.0:14580")]
    pub bind: String,
    /// Our MAVLink system id.
    #[arg(long, default_value_t = 1)]
    pub sysid: u8,
    /// Start position, local NED [m] (PX4's local frame).
    #[arg(long, default_value = "0,0,0", value_parser = parse_xyz)]
    pub start: [f64; 3],
    /// Start yaw, NED (clockwise from north) [deg].
    #[arg(long, default_value_t = 0.0)]
    pub start_yaw_deg: f64,
    /// Start mode: loiter (AUTO.LOITER, armed, in the air, as after a takeoff), posctl, altctl,
    /// manual; add --disarmed to start on the ground.
    #[arg(long, default_value = "loiter")]
    pub start_mode: String,
    /// Start disarmed on the ground (the bridge's --arm or an operator must arm).
    #[arg(long)]
    pub disarmed: bool,
    /// The paper's agent: mass [kg], drag eta per dT, dT [s], force limit [N], speed limit [m/s].
    #[arg(long, default_value_t = 3.35)]
    pub mass: f64,
    #[arg(long, default_value_t = 0.2)]
    pub drag: f64,
    #[arg(long, default_value_t = 1.0)]
    pub dt: f64,
    #[arg(long, default_value_t = 20.0)]
    pub u_max: f64,
    #[arg(long, default_value_t = 15.0)]
    pub v_max: f64,
    /// Internal integration step [ms].
    #[arg(long, default_value_t = 10.0)]
    pub step_ms: f64,
    /// ODOMETRY and LOCAL_POSITION_NED rate [Hz] (SET_MESSAGE_INTERVAL may change it within 30-50 Hz).
    #[arg(long, default_value_t = 30.0)]
    pub state_hz: f64,
    /// COM_OF_LOSS_T: offboard setpoint loss time [s].
    #[arg(long, default_value_t = 1.0)]
    pub of_loss_t: f64,
    /// Link faults: loss probability per datagram (both directions).
    #[arg(long, default_value_t = 0.0)]
    pub loss: f64,
    /// Link faults: fixed delay per datagram [ms].
    #[arg(long, default_value_t = 0.0)]
    pub delay_ms: f64,
    /// Link faults: extra uniform delay in [0, J] ms per datagram.
    #[arg(long, default_value_t = 0.0)]
    pub jitter_ms: f64,
    /// Seed of the fault generator.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Test hook, the pilot: switch to POSCTL this long after the first entry into OFFBOARD [s].
    /// (The mock also accepts MAV_CMD_DO_SET_MODE from any system, as PX4 does from a GCS.)
    #[arg(long)]
    pub pilot_posctl_after_offboard_s: Option<f64>,
    /// Stop after this long [s] (default: at SIGINT / SIGTERM).
    #[arg(long)]
    pub duration_s: Option<f64>,
    /// JSON report written at exit.
    #[arg(long)]
    pub report: Option<std::path::PathBuf>,
}
