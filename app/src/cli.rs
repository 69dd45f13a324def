//! The `planner` command line: one clap struct per subcommand. The launcher writes the planner
//! node's command line from [`NodeArgs`] ([`NodeArgs::to_argv`]), so a flag is spelled once.

use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};
use runtime::cli::{parse_xyz, ProcessFlags, WakeArgs};
use runtime::realtime::IPC_PRIORITY;
use serde::{Deserialize, Serialize};

use planner::milp::{OptionValue, SolverProfile};
use planner::mission::credit::Credit;
use planner::mission::estimate::Prediction;
use planner::mission::options::OptionsError;
use planner::mission::PlannerOptions;
use planner::search::{Formulation, VisitOrder};
use world::scenario::CuboidMode;

/// The search planner: the paper's P1 (assessment) and P2 (rolling-horizon search) for a UAV.
#[derive(Parser, Debug)]
#[command(name = "planner", version)]
pub struct PlannerCli {
    #[command(subcommand)]
    pub command: Command,
}

// Parsed once at start-up and matched once: boxing the large variants would buy nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand, Debug)]
pub enum Command {
    /// The closed loop in one process: the mission core, the plant and the map stand-in.
    Simulate(SimulateArgs),
    /// The pipeline: the planner node, the vehicle (stubs or PX4) and the map stand-in as
    /// separate processes over iceoryx2, supervised; one summary at the end.
    Launch(LaunchArgs),
    /// The planner process of the pipeline (started by `launch`).
    Node(NodeArgs),
    /// The ground station (`sar_station`): the live 3D view of every vehicle's link in the
    /// browser; every argument is passed on (`planner station --help` shows them).
    Station(StationArgs),
    /// Benchmarks: p2, p1, ipc, soak.
    Bench(crate::bench::cli::BenchArgs),
    /// A random scenario (objects, obstacles, optionally an assessment) as TOML.
    GenWorld(crate::world_gen::GenWorldArgs),
}

/// How the planner plans: the flags shared by `simulate`, `launch` and `node`.
#[derive(clap::Args, Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct PlanFlags {
    /// (P1) and (P2) as the paper writes them, or the compact obstacle-aware models (default).
    #[arg(long, value_enum)]
    pub formulation: Option<Formulation>,
    /// Cuboid sizing: the paper's cell-sized cuboids, or ones that guarantee the cell is imaged
    /// (default: the scenario's `search.cuboid_mode`).
    #[arg(long, value_enum)]
    pub cuboids: Option<CuboidMode>,
    /// What earns a cuboid its visit: its cell imaged by the camera along the measured path
    /// (default), or a measured position inside it (the paper's `V(n)`).
    #[arg(long, value_enum)]
    pub credit: Option<Credit>,
    /// Aim the distance target at the nearest cuboid's centroid, as the paper (default: sweep
    /// guidance, a target running ahead along a visiting order of the cuboids).
    #[arg(long)]
    pub no_sweep: bool,
    /// With sweep guidance, fly a head-on approach straight into the first cuboid and brake there
    /// (default: join its row by a lead-in, arriving already moving along the row).
    #[arg(long)]
    pub no_lead_in: bool,
    /// The lead-in's length in steps of full-speed travel (default 1; 2 with a PX4 vehicle, which
    /// tracks behind the plan and needs the room to settle on the row's plane before the cell).
    #[arg(long, value_name = "STEPS")]
    pub lead_in_steps: Option<f64>,
    /// Every setting as the paper has it (no pruning, no warm start, HiGHS defaults, cell-sized
    /// cuboids, avoidance at the samples); the other flags still apply on top.
    #[arg(long)]
    pub paper: bool,
    /// The map's sensing range [m]: no step commits beyond what the map has seen.
    #[arg(long)]
    pub sensing_range: Option<f64>,
    /// Create every P2 binary, not only those within the reachable boxes.
    #[arg(long)]
    pub no_prune: bool,
    /// Do not offer HiGHS the shifted previous plan as a start.
    #[arg(long)]
    pub no_warm_start: bool,
    /// Do not offer straight pursuits of the target as starts.
    #[arg(long)]
    pub no_pursuit_start: bool,
    /// Do not bound positions to where a plan can beat the warm start.
    #[arg(long)]
    pub no_incumbent_prune: bool,
    /// Passes of the incumbent boxes (>= 1; default 1).
    #[arg(long)]
    pub incumbent_passes: Option<usize>,
    /// Base HiGHS settings of the P2 solves (default real-time).
    #[arg(long, value_enum)]
    pub highs_profile: Option<SolverProfile>,
    /// Keep only the samples out of obstacles, as the paper does (default: the segments too).
    #[arg(long)]
    pub sample_avoidance: bool,
    /// An extra HiGHS option for the P2 solves (repeatable); a wrong name or value is refused.
    #[arg(long, value_name = "NAME=VALUE", value_parser = parse_highs_option)]
    pub highs: Vec<String>,
    /// Override of the scenario's `search.max_steps`.
    #[arg(long)]
    pub max_steps: Option<usize>,
    /// `k`: visits are credited, and obstacles kept, with `k` sigmas of the filtered position's
    /// error to spare (default 3; docs/formulation.md, "Margins against the state estimate's error").
    #[arg(long)]
    pub credit_sigmas: Option<f64>,
    /// Per-step error of the position filter's prediction [m] (default 0.02).
    #[arg(long)]
    pub estimate_process_sigma: Option<f64>,
    /// The position filter's prediction: `step-velocity`, the paper's `p + dT v` (default; what the
    /// stubs fly), or `mean-velocity`, `p + dT (v_prev + v) / 2` for a vehicle whose own controller
    /// changes the velocity within a step. Default: `mean-velocity` with a PX4 vehicle.
    #[arg(long, value_enum)]
    pub filter_prediction: Option<Prediction>,
    /// How the next P2 distance target is chosen: the nearest (default; with the sweep guidance
    /// also weighing climb and turn) or the first of a tour through all searchable cuboids.
    #[arg(long, value_enum)]
    pub visit_order: Option<VisitOrder>,
    /// P2 tick budget [ms]: HiGHS stops with its incumbent once the tick has taken it (default
    /// 40; 0: no budget, only the scenario's time limit, as the paper solves).
    #[arg(long)]
    pub tick_budget_ms: Option<f64>,
    /// After each P2 MILP, fix its binaries and solve the exact squared objective (a QP).
    #[arg(long)]
    pub qp_polish: bool,
    /// Start each P2 solve from the previous plan's own state for this tick while the measured
    /// position is within this many metres of it on every axis (else from the measured state, as
    /// the paper); for a vehicle whose own controller tracks the plan (PX4). The keep-out boxes
    /// grow by it and the MPC's targets shrink by it (docs/formulation.md, "Re-planning from the
    /// reference"). 0: from the measured state. Default: 3 with a PX4 vehicle (`launch --vehicle
    /// mock-px4|mavlink`), else the measured state.
    #[arg(long, value_name = "METRES")]
    pub replan_from_reference: Option<f64>,
}

fn parse_highs_option(s: &str) -> Result<String, String> {
    match s.split_once('=') {
        Some((k, _)) if !k.is_empty() => Ok(s.to_string()),
        _ => Err(format!("{s:?}: expected NAME=VALUE (a HiGHS option)")),
    }
}

impl PlanFlags {
    /// The validated options (HiGHS checks the `--highs` options here).
    pub fn options(&self) -> Result<PlannerOptions, OptionsError> {
        let mut o = if self.paper { PlannerOptions::paper() } else { PlannerOptions::default() };
        if let Some(f) = self.formulation {
            o.formulation = f;
        }
        if let Some(c) = self.cuboids {
            o.cuboids = Some(c);
        }
        if let Some(c) = self.credit {
            o.credit = c;
        }
        o.sweep &= !self.no_sweep;
        o.lead_in &= !self.no_lead_in;
        if let Some(n) = self.lead_in_steps {
            o.lead_in_steps = n;
        }
        o.sensing_range = self.sensing_range;
        o.prune &= !self.no_prune;
        o.warm_start &= !self.no_warm_start;
        o.pursuit_start &= !self.no_pursuit_start;
        o.incumbent_prune &= !self.no_incumbent_prune;
        o.segment_avoidance &= !self.sample_avoidance;
        if let Some(n) = self.incumbent_passes {
            o.incumbent_passes = n;
        }
        if let Some(p) = self.highs_profile {
            o.solver_profile = p;
        }
        for kv in &self.highs {
            let (k, v) = kv.split_once('=').unwrap_or((kv, ""));
            o.highs_options.push((k.to_string(), OptionValue::parse(v)));
        }
        o.max_steps = self.max_steps;
        if let Some(k) = self.credit_sigmas {
            o.estimate.credit_sigmas = k;
        }
        if let Some(q) = self.estimate_process_sigma {
            o.estimate.process_sigma_m = q;
        }
        if let Some(p) = self.filter_prediction {
            o.estimate.prediction = p;
        }
        if let Some(v) = self.visit_order {
            o.visit_order = v;
        }
        match self.tick_budget_ms {
            Some(0.0) => o.tick_budget_ms = None,
            Some(ms) => o.tick_budget_ms = Some(ms),
            None => {}
        }
        o.qp_polish |= self.qp_polish;
        match self.replan_from_reference {
            Some(0.0) => o.replan_from = planner::mission::options::ReplanFrom::Measured,
            Some(tolerance_m) => o.replan_from = planner::mission::options::ReplanFrom::Reference { tolerance_m },
            None => {}
        }
        o.validate()?;
        Ok(o)
    }
}

/// `planner station ...`: the arguments of `sar_station`.
#[derive(clap::Args, Clone, Debug, PartialEq)]
#[command(disable_help_flag = true)]
pub struct StationArgs {
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    pub args: Vec<String>,
}

/// `planner simulate SCENARIO.toml`.
#[derive(clap::Args, Clone, Debug, PartialEq)]
pub struct SimulateArgs {
    /// The scenario (TOML).
    pub scenario: PathBuf,
    #[command(flatten)]
    pub plan: PlanFlags,
    /// Writes trajectory.csv and the plots (SVG) here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Writes the summary JSON here (default: standard output).
    #[arg(long)]
    pub summary_json: Option<PathBuf>,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
}

/// `planner node`: the planner process of the pipeline.
#[derive(clap::Args, Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct NodeArgs {
    /// The scenario (TOML).
    #[arg(long)]
    pub scenario: PathBuf,
    /// The run's prefix and timing, the report, the priority.
    #[command(flatten)]
    #[serde(flatten)]
    pub process: ProcessFlags,
    /// Mission progress, written every tick; a restarted planner resumes from it.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// CPUs of the solver thread, e.g. `1` or `0-1` (default: not pinned).
    #[arg(long, default_value = "")]
    pub solver_cpus: String,
    /// Test hook: every P2 solve takes this much longer [ms].
    #[arg(long, default_value_t = 0)]
    pub solve_delay_ms: u64,
    #[command(flatten)]
    #[serde(flatten)]
    pub wake: WakeArgs,
    /// Answer each state as soon as its command is known (benchmarks of the IPC path).
    #[arg(long)]
    pub answer_immediately: bool,
    /// Start the mission again when it is done (soak benchmarks).
    #[arg(long)]
    pub loop_mission: bool,
    /// Test hook: every P2 solve fails.
    #[arg(long)]
    pub inject_solver_failure: bool,
    /// Test hook: the solver thread panics on its first P2 solve.
    #[arg(long)]
    pub inject_solver_panic: bool,
    /// Hold every state and start no solve until the vehicle's limits (`sar/vehicle_limits`) have
    /// arrived; then fly, per limit, the tighter of the scenario's and the vehicle's.
    #[arg(long)]
    pub await_vehicle_limits: bool,
    /// Share of the vehicle's limits planned with, in (0, 1]: PX4's position loop needs the rest
    /// to correct tracking errors (docs/formulation.md, "Multicopter limits").
    #[arg(long, default_value_t = crate::pipeline::planner_node::DEFAULT_VEHICLE_LIMIT_FRACTION, value_parser = parse_fraction)]
    pub vehicle_limit_fraction: f64,
    #[command(flatten)]
    #[serde(flatten)]
    pub plan: PlanFlags,
}

/// `--vehicle-limit-fraction`: a number in (0, 1].
fn parse_fraction(text: &str) -> Result<f64, String> {
    let v: f64 = text.parse().map_err(|e| format!("{text:?}: {e}"))?;
    if v > 0.0 && v <= 1.0 {
        Ok(v)
    } else {
        Err(format!("must be in (0, 1], got {v}"))
    }
}

impl NodeArgs {
    pub fn new(scenario: PathBuf, prefix: &str, tick_ms: f64) -> Self {
        NodeArgs {
            scenario,
            process: ProcessFlags::new(prefix, tick_ms),
            checkpoint: None,
            solver_cpus: String::new(),
            solve_delay_ms: 0,
            wake: WakeArgs::default(),
            answer_immediately: false,
            loop_mission: false,
            inject_solver_failure: false,
            inject_solver_panic: false,
            await_vehicle_limits: false,
            vehicle_limit_fraction: crate::pipeline::planner_node::DEFAULT_VEHICLE_LIMIT_FRACTION,
            plan: PlanFlags::default(),
        }
    }

    /// `node` and the flags: the planner binary's command line for this process.
    pub fn to_argv(&self) -> Vec<String> {
        std::iter::once("node".to_string()).chain(runtime::cli::to_argv(self)).collect()
    }
}

/// The vehicle the pipeline flies.
#[derive(ValueEnum, Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Vehicle {
    /// The estimator stub (plant and map) and the controller stub.
    #[default]
    Stub,
    /// The PX4 bridge and the mock autopilot (MAVLink over UDP on this machine), the map stand-in.
    MockPx4,
    /// The PX4 bridge to whatever autopilot is at `--mavlink`, the map stand-in; real time.
    Mavlink,
}

/// What the supervisor does when a child fails.
#[derive(ValueEnum, Serialize, Deserialize, Clone, Copy, Debug, Default, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Restart {
    /// Restart it (at most 3 times in 60 s, 0.5 s apart); the planner resumes from its checkpoint.
    #[default]
    OnFailure,
    /// End the run.
    Never,
}

/// `planner launch SCENARIO.toml`.
#[derive(clap::Args, Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct LaunchArgs {
    /// The scenario (TOML).
    #[serde(skip)]
    pub scenario: PathBuf,
    /// The vehicle: the stubs, the mock autopilot over MAVLink, or a real autopilot.
    #[arg(long, value_enum, default_value_t = Vehicle::Stub)]
    pub vehicle: Vehicle,
    /// Wall time per tick [ms] (default 100 with the stubs; with a PX4 vehicle a tick is the
    /// scenario's dT, real time, and only that value is accepted).
    #[arg(long)]
    pub tick_ms: Option<f64>,
    /// A state's command is due this fraction of a tick after the state's timestamp.
    #[arg(long, default_value_t = 0.8)]
    pub deadline_fraction: f64,
    /// Writes trajectory.csv, the plots, the processes' reports and flight logs here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Writes the summary JSON here (default: standard output).
    #[arg(long)]
    pub summary_json: Option<PathBuf>,
    /// Fraction of one core the estimator stub burns (a real estimator's CPU use).
    #[arg(long, default_value_t = 0.0)]
    pub load: f64,
    /// iceoryx2 prefix of the run.
    #[arg(long, default_value = "sar_")]
    pub prefix: String,
    /// CPU layout: every IPC thread on one core and the solver on the others, or no pinning
    /// (default: ipc-core on a machine with two or more CPUs).
    #[arg(long, value_parser = ["ipc-core", "float"])]
    pub layout: Option<String>,
    /// Seed of the estimator stub's noise.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Process noise of the estimator stub's plant: sigma of the velocity per step [m/s].
    #[arg(long)]
    pub process_noise: Option<f64>,
    /// Measurement noise of the estimator stub: sigma of the published position [m].
    #[arg(long)]
    pub measurement_noise: Option<f64>,
    /// End the run after this long [s] (the summary says aborted).
    #[arg(long)]
    pub timeout_s: Option<f64>,
    /// Test hook: every P2 solve takes this much longer [ms].
    #[arg(long)]
    pub solve_delay_ms: Option<u64>,
    /// Test hook: every P2 solve fails.
    #[arg(long)]
    pub inject_solver_failure: bool,
    /// Test hook: the solver thread panics on its first P2 solve.
    #[arg(long)]
    pub inject_solver_panic: bool,
    /// SCHED_FIFO priority of the IPC threads (0: SCHED_OTHER).
    #[arg(long, default_value_t = IPC_PRIORITY)]
    pub rt_priority: i32,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
    /// What the supervisor does when a child fails.
    #[arg(long, value_enum, default_value_t = Restart::OnFailure)]
    pub restart: Restart,
    /// The off-board link: `zenoh` (built-in loopback configuration) or `zenoh:CONFIG` (a Zenoh
    /// JSON5 file, e.g. config/zenoh/vehicle.json5). `sar_link` then runs beside the vehicle's
    /// processes under the same supervisor and publishes to a ground station (docs/station.md).
    #[arg(long, value_name = "zenoh[:CONFIG]")]
    pub link: Option<String>,
    /// The vehicle's id on the link: its keys are `sar/<id>/...`.
    #[arg(long, default_value = "uav1")]
    pub link_vehicle: String,
    /// The station's endpoint for the link, replacing its configuration's (tcp/HOST:PORT).
    #[arg(long)]
    pub link_connect: Option<String>,
    /// `--vehicle mavlink`: the autopilot's MAVLink address (udpin:HOST:PORT, serial:DEVICE:BAUD, ...).
    #[arg(long, default_value = "udpin:0.0.0.0:14540")]
    pub mavlink: String,
    /// `--vehicle mavlink`: the scenario (ENU) coordinates of PX4's local origin, the EKF origin
    /// (where the autopilot's local NED frame has its zero). Required with `--vehicle mavlink`.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_xyz)]
    pub origin: Option<[f64; 3]>,
    /// With a PX4 vehicle: the bridge takes over only within this distance of the scenario's start [m].
    #[arg(long, default_value_t = 3.0)]
    pub start_tolerance_m: f64,
    /// With a PX4 vehicle: modes the bridge may take the vehicle over from (comma-separated PX4
    /// names; default AUTO.LOITER; pilot, return and landing modes are never allowed).
    #[arg(long, value_delimiter = ',')]
    pub takeover_from: Vec<String>,
    /// With a PX4 vehicle that does not answer parameter requests: the limits to assume,
    /// XY,UP,DN,TILT_DEG (MPC_XY_VEL_MAX, MPC_Z_VEL_MAX_UP, MPC_Z_VEL_MAX_DN [m/s], MPC_TILTMAX_AIR
    /// [deg]); without it unreadable limits refuse the takeover.
    #[arg(long, value_parser = runtime::cli::parse_assumed_limits)]
    pub assume_limits: Option<[f64; 4]>,
    /// `--vehicle mock-px4`: a PX4 parameter of the mock, NAME=VALUE (repeatable; e.g.
    /// MPC_XY_VEL_MAX=9).
    #[arg(long)]
    pub mock_param: Vec<String>,
    /// `--vehicle mock-px4`: constant wind at the mock, NED [m/s] (where the air moves to).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_xyz, default_value = "0,0,0")]
    pub mock_wind: [f64; 3],
    /// `--vehicle mock-px4`: the mock's start mode (loiter, posctl, altctl, manual, rtl, land).
    #[arg(long, default_value = "loiter")]
    pub mock_start_mode: String,
    /// `--vehicle mock-px4`: the mock starts disarmed on the ground below the scenario's start.
    #[arg(long)]
    pub mock_disarmed: bool,
    /// `--vehicle mock-px4`, test hook: the mock starts this far from the scenario's start, ENU [m]
    /// (the bridge must then refuse the takeover).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_xyz, default_value = "0,0,0")]
    pub mock_start_offset: [f64; 3],
    /// `--vehicle mavlink`: arm the vehicle (otherwise the operator arms it).
    #[arg(long)]
    pub arm: bool,
    /// `--vehicle mock-px4`: loss probability per datagram of the mock's link.
    #[arg(long, default_value_t = 0.0)]
    pub mock_loss: f64,
    /// `--vehicle mock-px4`: fixed delay per datagram of the mock's link [ms].
    #[arg(long, default_value_t = 0.0)]
    pub mock_delay_ms: f64,
    /// `--vehicle mock-px4`: extra uniform delay in [0, J] ms per datagram.
    #[arg(long, default_value_t = 0.0)]
    pub mock_jitter_ms: f64,
    /// `--vehicle mock-px4`, test hook: the pilot switches to POSCTL this long after OFFBOARD [s].
    #[arg(long)]
    pub pilot_posctl_after_s: Option<f64>,
    /// With a PX4 vehicle: no planner command for this long in OFFBOARD and the bridge asks for
    /// AUTO.LOITER [s].
    #[arg(long, default_value_t = 3.0)]
    pub planner_loss_s: f64,
    #[command(flatten)]
    #[serde(flatten)]
    pub plan: PlanFlags,
}

impl LaunchArgs {
    /// `launch SCENARIO` and the flags: the planner binary's command line for this run.
    pub fn to_argv(&self) -> Vec<String> {
        ["launch".to_string(), self.scenario.display().to_string()].into_iter().chain(runtime::cli::to_argv(self)).collect()
    }
}

/// The whole command line, parsed (for the tests of [`LaunchArgs::to_argv`] and
/// [`NodeArgs::to_argv`]).
pub fn parse(argv: &[String]) -> Result<PlannerCli, clap::Error> {
    PlannerCli::try_parse_from(std::iter::once("planner".to_string()).chain(argv.iter().cloned()))
}

#[cfg(test)]
mod tests;
