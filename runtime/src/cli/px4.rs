//! The PX4 bridge's and the mock autopilot's command lines (the launcher starts both for
//! `--vehicle mock-px4`).

use clap::Parser;
use serde::{Deserialize, Serialize};

use super::{parse_xyz, ProcessArgs, ProcessFlags};
use crate::run_report::mock_px4::{AutopilotKind, OdometryFrame};

// The bridge has every process's flags (`ProcessFlags`), with defaults for a bridge started by hand
// beside a planner on the default prefix, and its own words for them (a doc comment here would
// become the command's description).
#[derive(Parser, Serialize, Deserialize, Debug, Clone, PartialEq)]
#[command(name = "px4_bridge", version)]
#[command(mut_arg("prefix", |a| a.required(false).default_value("sar_").help("iceoryx2 prefix of the run (the planner's --prefix)")))]
#[command(mut_arg("tick_ms", |a| a
    .required(false)
    .default_value("1000")
    .help("Planner tick [ms]: one StateSample per tick (in real time a tick is the scenario's dT)")))]
#[command(mut_arg("deadline_fraction", |a| a.help("A state's deadline as a fraction of the tick (the planner's --deadline-fraction)")))]
#[command(mut_arg("report", |a| a.help("JSON report written at exit")))]
#[command(mut_arg("rt_priority", |a| a.help("SCHED_FIFO base priority of the bridge's threads (they run at base + 1; 0: SCHED_OTHER)")))]
pub struct BridgeArgs {
    /// MAVLink address: udpin:HOST:PORT, udpout:HOST:PORT, udpbcast:HOST:PORT or serial:DEVICE:BAUD.
    #[arg(long, default_value = "udpin:0.0.0.0:14540")]
    pub mavlink: String,
    /// The run's prefix and timing, the report, the priority.
    #[command(flatten)]
    #[serde(flatten)]
    pub process: ProcessFlags,
    /// Seconds between the plan's entries (default: one tick).
    #[arg(long)]
    pub plan_dt_s: Option<f64>,
    /// Scenario (ENU) coordinates of PX4's local origin (the EKF origin: where the autopilot's
    /// local NED frame has its zero). No default: without it the bridge refuses to start (exit 2),
    /// since a wrong origin flies the whole plan displaced.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_xyz)]
    pub origin: Option<[f64; 3]>,
    /// Scenario (ENU) start of the mission [m]: the vehicle must be within `--start-tolerance-m`
    /// of it before the bridge takes over; with `--arm` its height above the origin is the takeoff
    /// altitude. Required.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_xyz)]
    pub start: Option<[f64; 3]>,
    /// Largest distance from `--start` at which the bridge still takes over [m].
    #[arg(long, default_value_t = 3.0)]
    pub start_tolerance_m: f64,
    /// The scenario's box, XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX [m, ENU]: setpoints are clamped into it and
    /// the vehicle must be inside before the takeover. Required.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_bounds)]
    pub bounds: Option<[f64; 6]>,
    /// Lowest setpoint altitude [m, ENU z] (default: the bounds' ZMIN + 1 m, clear of the ground).
    #[arg(long, allow_hyphen_values = true)]
    pub z_floor: Option<f64>,
    /// Keep-out boxes of the map (objects and obstacles) grown by this much for the takeover check [m].
    #[arg(long, default_value_t = 1.0)]
    pub safety_margin: f64,
    /// Limits used when the autopilot does not answer PARAM_REQUEST_READ: MPC_XY_VEL_MAX,
    /// MPC_Z_VEL_MAX_UP, MPC_Z_VEL_MAX_DN [m/s] and MPC_TILTMAX_AIR [deg] as XY,UP,DN,TILT_DEG.
    /// Without it unreadable limits refuse the takeover.
    #[arg(long, value_parser = parse_assumed_limits)]
    pub assume_limits: Option<[f64; 4]>,
    /// How long the parameters are asked for (PARAM_REQUEST_READ, resent every second) [s].
    #[arg(long, default_value_t = 5.0)]
    pub param_timeout_s: f64,
    /// Modes the bridge may take the vehicle over from (comma-separated PX4 names). MANUAL,
    /// POSCTL, ALTCTL, ACRO, STABILIZED, RATTITUDE, AUTO.RTL, AUTO.LAND and OFFBOARD are refused.
    #[arg(long, value_delimiter = ',', default_value = "AUTO.LOITER", value_parser = parse_start_mode)]
    pub takeover_from: Vec<String>,
    /// At the end (the planner's Done, SIGINT / SIGTERM) the bridge asks for AUTO.LOITER and streams
    /// the hold until the vehicle is out of OFFBOARD, at most this long [s].
    #[arg(long, default_value_t = 5.0)]
    pub handback_timeout_s: f64,
    /// A distance between the vehicle and the setpoint above this [m] ...
    #[arg(long, default_value_t = 8.0)]
    pub max_tracking_error_m: f64,
    /// ... for longer than this many ticks makes the bridge hold and ask for AUTO.LOITER.
    #[arg(long, default_value_t = 3)]
    pub tracking_error_ticks: u32,
    /// Setpoint stream rate [Hz].
    #[arg(long, default_value_t = 20.0)]
    pub setpoint_hz: f64,
    /// No planner command for this long in OFFBOARD: ask for AUTO.LOITER [s].
    #[arg(long, default_value_t = 3.0)]
    pub planner_loss_s: f64,
    /// Nothing from the autopilot (HEARTBEAT or any message of its own) for this long: the autopilot
    /// is lost, no states are published [s].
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
    /// Do not lock the bridge's memory in RAM (by default it calls mlockall, so that another
    /// process's appetite for memory cannot page its code out and stall the setpoint stream).
    #[arg(long)]
    pub no_lock_memory: bool,
}

impl ProcessArgs for BridgeArgs {}

/// PX4 modes a takeover is never allowed from: a pilot flies (MANUAL, POSCTL, ALTCTL, ACRO,
/// STABILIZED, RATTITUDE), the vehicle is going home or landing (AUTO.RTL, AUTO.LAND: taking it
/// over would cancel a failsafe's or the operator's decision), or another offboard controller has it.
pub const NEVER_TAKEOVER_FROM: [&str; 9] =
    ["MANUAL", "POSCTL", "ALTCTL", "ACRO", "STABILIZED", "RATTITUDE", "AUTO.RTL", "AUTO.LAND", "OFFBOARD"];

/// PX4 modes `--takeover-from` may name (the vehicle flies itself, hovering or on a mission).
pub const TAKEOVER_MODES: [&str; 5] = ["AUTO.LOITER", "AUTO.MISSION", "AUTO.READY", "AUTO.FOLLOW_TARGET", "AUTO.PRECLAND"];

fn parse_start_mode(s: &str) -> Result<String, String> {
    let m = s.trim().to_ascii_uppercase();
    if NEVER_TAKEOVER_FROM.contains(&m.as_str()) {
        return Err(format!("{m} is never a takeover mode: a pilot, a return or a landing has the vehicle"));
    }
    if !TAKEOVER_MODES.contains(&m.as_str()) {
        return Err(format!("{m:?}: not a PX4 mode the bridge takes over from ({})", TAKEOVER_MODES.join(", ")));
    }
    Ok(m)
}

/// `XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX`, each min below its max.
pub fn parse_bounds(s: &str) -> Result<[f64; 6], String> {
    let v = parse_numbers(s)?;
    match v.as_slice() {
        [a, b, c, d, e, f] if a < d && b < e && c < f => Ok([*a, *b, *c, *d, *e, *f]),
        [_, _, _, _, _, _] => Err(format!("{s:?}: each minimum must be below its maximum")),
        _ => Err(format!("{s:?}: expected XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX")),
    }
}

/// `XY,UP,DN,TILT_DEG`: three positive speeds [m/s] and a tilt within (0, 89] deg.
pub fn parse_assumed_limits(s: &str) -> Result<[f64; 4], String> {
    let v = parse_numbers(s)?;
    match v.as_slice() {
        [xy, up, dn, tilt] if *xy > 0.0 && *up > 0.0 && *dn > 0.0 && *tilt > 0.0 && *tilt <= 89.0 => Ok([*xy, *up, *dn, *tilt]),
        _ => Err(format!("{s:?}: expected XY,UP,DN,TILT_DEG (speeds > 0 m/s, tilt within (0, 89] deg)")),
    }
}

fn parse_numbers(s: &str) -> Result<Vec<f64>, String> {
    let v: Vec<f64> = s.split(',').map(|p| p.trim().parse::<f64>().map_err(|e| format!("{p:?}: {e}"))).collect::<Result<_, _>>()?;
    if v.iter().all(|x| x.is_finite()) {
        Ok(v)
    } else {
        Err(format!("{s:?}: not finite"))
    }
}

impl Default for BridgeArgs {
    fn default() -> Self {
        BridgeArgs::parse_from(["px4_bridge"])
    }
}

#[derive(Parser, Serialize, Deserialize, Debug, Clone, PartialEq)]
#[command(name = "mock_px4", version)]
pub struct MockPx4Args {
    /// Where telemetry goes (the bridge's udpin address; PX4 SITL's offboard link sends to 14540).
    #[arg(long, default_value = "127.0.0.1:14540")]
    pub remote: String,
    /// Local UDP address (PX4 SITL sends from 14580; port 0 picks a free one).
    #[arg(long, default_value = "0.0.0.0:14580")]
    pub bind: String,
    /// Our MAVLink system id.
    #[arg(long, default_value_t = 1)]
    pub sysid: u8,
    /// Start position, local NED [m] (PX4's local frame). With --disarmed the vehicle stands on the
    /// ground below it (NED z = 0).
    #[arg(long, default_value = "0,0,0", value_parser = parse_xyz)]
    pub start: [f64; 3],
    /// Start yaw, NED (clockwise from north) [deg].
    #[arg(long, default_value_t = 0.0)]
    pub start_yaw_deg: f64,
    /// Start mode: loiter (AUTO.LOITER, armed, hovering, as after a takeoff), posctl, altctl,
    /// manual (a pilot flying with sticks centred), rtl, land; add --disarmed to start on the ground.
    #[arg(long, default_value = "loiter")]
    pub start_mode: String,
    /// Start disarmed on the ground (the bridge's --arm or an operator must arm).
    #[arg(long)]
    pub disarmed: bool,
    /// The vehicle's mass [kg].
    #[arg(long, default_value_t = 3.35)]
    pub mass: f64,
    /// The vehicle's linear drag as the paper's model has it: the fraction `eta` of the air-relative
    /// velocity lost per `--dt` seconds (drag force `eta m / dT` N per m/s).
    #[arg(long, default_value_t = 0.2)]
    pub drag: f64,
    #[arg(long, default_value_t = 1.0)]
    pub dt: f64,
    /// The planner's force and speed limits [N], [m/s]: not used by the mock's flight, which PX4's
    /// limits govern (MPC_XY_VEL_MAX, MPC_TILTMAX_AIR, ...: see --param); kept so that one
    /// scenario's agent is passed whole.
    #[arg(long, default_value_t = 20.0)]
    pub u_max: f64,
    #[arg(long, default_value_t = 15.0)]
    pub v_max: f64,
    /// Internal integration step [ms].
    #[arg(long, default_value_t = 4.0)]
    pub step_ms: f64,
    /// ODOMETRY and LOCAL_POSITION_NED rate [Hz] (SET_MESSAGE_INTERVAL may change it within 30-50 Hz).
    #[arg(long, default_value_t = 30.0)]
    pub state_hz: f64,
    /// COM_OF_LOSS_T, the offboard setpoint loss time [s] (the same as --param COM_OF_LOSS_T=S).
    #[arg(long)]
    pub of_loss_t: Option<f64>,
    /// A PX4 parameter's value, NAME=VALUE (repeatable; e.g. MPC_XY_VEL_MAX=9, COM_OBL_RC_ACT=5).
    #[arg(long)]
    pub param: Vec<String>,
    /// Constant wind, NED [m/s] (where the air moves to).
    #[arg(long, default_value = "0,0,0", value_parser = parse_xyz)]
    pub wind: [f64; 3],
    /// Gusts on top of the wind: standard deviation per axis [m/s] (0: none; from --seed).
    #[arg(long, default_value_t = 0.0)]
    pub gusts: f64,
    /// Link faults: loss probability per datagram (both directions).
    #[arg(long, default_value_t = 0.0)]
    pub loss: f64,
    /// Link faults: fixed delay per datagram [ms].
    #[arg(long, default_value_t = 0.0)]
    pub delay_ms: f64,
    /// Link faults: extra uniform delay in [0, J] ms per datagram.
    #[arg(long, default_value_t = 0.0)]
    pub jitter_ms: f64,
    /// Seed of the fault generator, the gusts and the estimate's drift.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Test hook, the estimator: an EKF reset this long after the start [s] (ODOMETRY's
    /// reset_counter goes up by one and the estimate jumps by about a metre).
    #[arg(long)]
    pub ekf_reset_at_s: Option<f64>,
    /// Test hook: the frame of ODOMETRY's pose (local-frd: a vehicle without a heading reference).
    #[arg(long, value_enum, default_value_t = OdometryFrame::LocalNed)]
    pub odometry_frame: OdometryFrame,
    /// Test hook: the autopilot the HEARTBEAT claims (ardupilot: MAV_AUTOPILOT_ARDUPILOTMEGA with
    /// PX4's custom modes).
    #[arg(long, value_enum, default_value_t = AutopilotKind::Px4)]
    pub autopilot: AutopilotKind,
    /// Test hook: never answer a parameter request (PARAM_REQUEST_READ / _LIST, PARAM_SET).
    #[arg(long)]
    pub no_param_answers: bool,
    /// Test hook: accept DO_SET_MODE OFFBOARD without sending its COMMAND_ACK (the HEARTBEAT shows it).
    #[arg(long)]
    pub drop_offboard_ack: bool,
    /// Test hook: every S seconds a COMMAND_ACK (DO_SET_MODE, ACCEPTED) addressed to another
    /// system (42/1), which a bridge must ignore [s].
    #[arg(long)]
    pub stray_ack_every_s: Option<f64>,
    /// Test hook, the pilot: switch to POSCTL this long after the first entry into OFFBOARD [s].
    /// (The mock also accepts MAV_CMD_DO_SET_MODE from any system, as PX4 does from a GCS.)
    #[arg(long)]
    pub pilot_posctl_after_offboard_s: Option<f64>,
    /// Test hook, the pilot: switch to MODE at T seconds after the mock's start, T:MODE (repeatable;
    /// MODE one of the --start-mode names, or offboard).
    #[arg(long)]
    pub pilot_mode_at_s: Vec<String>,
    /// Stop after this long [s] (default: at SIGINT / SIGTERM).
    #[arg(long)]
    pub duration_s: Option<f64>,
    /// JSON report written at exit (and the flown path in a flight log beside it).
    #[arg(long)]
    pub report: Option<std::path::PathBuf>,
}

impl ProcessArgs for MockPx4Args {}

impl Default for MockPx4Args {
    fn default() -> Self {
        MockPx4Args::parse_from(["mock_px4"])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::assert_round_trip as round_trip;

    #[test]
    fn every_bridge_flag_survives_the_round_trip() {
        let mut a = BridgeArgs::default();
        assert_eq!(a.mavlink, "udpin:0.0.0.0:14540");
        // The shared flags with the bridge's defaults.
        let p = &a.process;
        assert_eq!((p.prefix.as_str(), p.tick_ms, p.deadline_fraction, p.report.clone(), p.rt_priority), ("sar_", 1000.0, 0.8, None, 20));
        round_trip(&a);
        a.mavlink = "udpin:127.0.0.1:15000".into();
        a.process.prefix = "x_".into();
        a.process.tick_ms = 250.0;
        a.plan_dt_s = Some(1.0);
        a.process.deadline_fraction = 0.7;
        a.origin = Some([60.0, 230.5, -1.0]);
        a.start = Some([60.0, 230.0, 10.0]);
        round_trip(&a);
        // Values that start with a minus sign are values, not flags.
        a.origin = Some([-60.0, 230.5, -1.0]);
        a.start = Some([-60.0, 230.0, 10.0]);
        a.start_tolerance_m = 2.5;
        a.bounds = Some([-100.0, 0.0, 0.0, 300.0, 400.0, 80.5]);
        a.z_floor = Some(-2.5);
        a.safety_margin = 1.5;
        a.assume_limits = Some([10.0, 3.0, 1.5, 35.0]);
        a.param_timeout_s = 7.0;
        a.takeover_from = vec!["AUTO.LOITER".into(), "AUTO.MISSION".into()];
        a.handback_timeout_s = 9.0;
        a.max_tracking_error_m = 6.5;
        a.tracking_error_ticks = 5;
        a.setpoint_hz = 25.0;
        a.planner_loss_s = 2.0;
        a.heartbeat_loss_s = 4.0;
        a.prime_s = 1.5;
        a.max_attempts = 7;
        a.arm = true;
        a.autopilot_sysid = Some(3);
        a.sysid = Some(4);
        a.compid = 190;
        a.state_hz = 40.0;
        a.process.rt_priority = 0;
        a.no_lock_memory = true;
        a.process.report = Some("b.json".into());
        round_trip(&a);
    }

    #[test]
    fn the_bridge_refuses_pilot_and_landing_modes_and_bad_geometry_at_parse_time() {
        let parse = |extra: &[&str]| BridgeArgs::try_parse_from(std::iter::once("px4_bridge").chain(extra.iter().copied()));
        assert_eq!(parse(&[]).unwrap().takeover_from, ["AUTO.LOITER"]);
        assert_eq!(parse(&["--takeover-from", "auto.loiter,AUTO.MISSION"]).unwrap().takeover_from, ["AUTO.LOITER", "AUTO.MISSION"]);
        for m in NEVER_TAKEOVER_FROM {
            let e = parse(&["--takeover-from", &format!("AUTO.LOITER,{m}")]).unwrap_err();
            assert_eq!(e.exit_code(), 2, "{m}");
        }
        assert!(parse(&["--takeover-from", "FLYING"]).is_err());
        assert!(parse(&["--bounds", "0,0,0,10,10"]).is_err());
        assert!(parse(&["--bounds", "0,0,10,10,10,5"]).is_err(), "zmin above zmax");
        assert!(parse(&["--assume-limits", "10,3,1,95"]).is_err(), "tilt over 89 deg");
        assert!(parse(&["--assume-limits", "10,3,1"]).is_err());
        assert!(parse(&[]).unwrap().origin.is_none(), "the origin has no default");
    }

    #[test]
    fn every_mock_flag_survives_the_round_trip() {
        let mut a = MockPx4Args::default();
        round_trip(&a);
        a.remote = "127.0.0.1:15000".into();
        a.bind = "127.0.0.1:0".into();
        a.sysid = 2;
        a.start = [1.0, 2.0, -10.0];
        a.start_yaw_deg = 90.0;
        a.start_mode = "posctl".into();
        a.disarmed = true;
        a.mass = 2.0;
        a.drag = 0.3;
        a.dt = 0.5;
        a.u_max = 10.0;
        a.v_max = 5.0;
        a.step_ms = 5.0;
        a.state_hz = 50.0;
        a.of_loss_t = Some(0.5);
        a.param = vec!["MPC_XY_VEL_MAX=9".into(), "COM_OBL_RC_ACT=5".into()];
        a.wind = [3.0, -1.0, 0.5];
        a.gusts = 0.7;
        a.loss = 0.1;
        a.delay_ms = 10.0;
        a.jitter_ms = 50.0;
        a.seed = 7;
        a.ekf_reset_at_s = Some(4.0);
        a.odometry_frame = OdometryFrame::LocalFrd;
        a.autopilot = AutopilotKind::Ardupilot;
        a.no_param_answers = true;
        a.drop_offboard_ack = true;
        a.stray_ack_every_s = Some(0.5);
        a.pilot_posctl_after_offboard_s = Some(3.0);
        a.pilot_mode_at_s = vec!["1.5:posctl".into(), "8:rtl".into()];
        a.duration_s = Some(9.0);
        a.report = Some("m.json".into());
        round_trip(&a);
    }
}
