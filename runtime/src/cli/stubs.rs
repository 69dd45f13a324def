//! The stubs' command lines.

use std::path::PathBuf;

use clap::Parser;
use serde::{Deserialize, Serialize};

use super::{ProcessArgs, ProcessFlags, WakeArgs};

/// Stands in for the state estimator and the vehicle (the simulated plant), and for the 3D mapping
/// (reveals the scenario's objects and obstacles as the vehicle comes within sensing range).
/// With `--map-only` it is the mapping stand-in alone, revealing from the states another process
/// publishes (a real vehicle's, through the PX4 bridge).
#[derive(Parser, Serialize, Deserialize, Clone, Debug, PartialEq)]
#[command(name = "estimator_stub", version)]
pub struct EstimatorArgs {
    /// The scenario (TOML): the plant's agent, the start, the ground truth to reveal.
    #[arg(long)]
    pub scenario: PathBuf,
    /// The run's prefix and timing (the estimator keeps no deadline: it checks the fraction only),
    /// the report, the priority.
    #[command(flatten)]
    #[serde(flatten)]
    pub process: ProcessFlags,
    /// Fraction of one core burnt on a second thread, standing in for a real estimator's CPU use.
    #[arg(long, default_value_t = 0.0)]
    pub load: f64,
    /// Seed of the noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Process noise: sigma of the velocity disturbance per step [m/s].
    #[arg(long, default_value_t = 0.0)]
    pub process_noise: f64,
    /// Measurement noise: sigma of the published position [m].
    #[arg(long, default_value_t = 0.0)]
    pub measurement_noise: f64,
    /// The mapping stand-in's sensing range [m] (a mission without an assessment is mapped whole).
    #[arg(long, default_value_t = 100.0)]
    pub sensing_range: f64,
    /// State subscribers to wait for before the clock starts (no state is lost).
    #[arg(long, default_value_t = 2)]
    pub wait_subscribers: usize,
    /// Give up waiting for the subscribers after this long [s].
    #[arg(long, default_value_t = 30.0)]
    pub startup_timeout_s: f64,
    /// Stop after this many states.
    #[arg(long)]
    pub max_ticks: Option<u64>,
    #[command(flatten)]
    #[serde(flatten)]
    pub wake: WakeArgs,
    /// After a restart: fly on from the flight log's last state, with the sequence after it.
    #[arg(long)]
    pub resume: bool,
    /// The mapping stand-in only: no plant, no states; maps from the published states.
    #[arg(long)]
    pub map_only: bool,
}

impl ProcessArgs for EstimatorArgs {}

impl EstimatorArgs {
    pub fn new(scenario: PathBuf, prefix: &str, tick_ms: f64) -> Self {
        EstimatorArgs {
            scenario,
            process: ProcessFlags::new(prefix, tick_ms),
            load: 0.0,
            seed: 1,
            process_noise: 0.0,
            measurement_noise: 0.0,
            sensing_range: 100.0,
            wait_subscribers: 2,
            startup_timeout_s: 30.0,
            max_ticks: None,
            wake: WakeArgs::default(),
            resume: false,
            map_only: false,
        }
    }

    pub fn validate(&self) -> Result<(), String> {
        self.process.timing().map_err(|e| e.to_string())?;
        if !(self.sensing_range > 0.0) || !(0.0..=1.0).contains(&self.load) {
            return Err("--sensing-range must be > 0, --load within [0, 1]".into());
        }
        if !(self.process_noise >= 0.0) || !(self.measurement_noise >= 0.0) || !(self.startup_timeout_s > 0.0) {
            return Err("--process-noise and --measurement-noise must be >= 0, --startup-timeout-s > 0".into());
        }
        Ok(())
    }
}

/// Stands in for the flight controller: forwards the command answering each state to the plant,
/// or holds (brakes to hover) when none has arrived by the state's deadline.
#[derive(Parser, Serialize, Deserialize, Clone, Debug, PartialEq)]
#[command(name = "controller_stub", version)]
pub struct ControllerArgs {
    /// The scenario (TOML): the agent's model for the hold.
    #[arg(long)]
    pub scenario: PathBuf,
    /// The run's prefix and timing, the report, the priority.
    #[command(flatten)]
    #[serde(flatten)]
    pub process: ProcessFlags,
    #[command(flatten)]
    #[serde(flatten)]
    pub wake: WakeArgs,
    /// After a restart: go on after the predecessor's flight-log records.
    #[arg(long)]
    pub resume: bool,
}

impl ProcessArgs for ControllerArgs {}

impl ControllerArgs {
    pub fn new(scenario: PathBuf, prefix: &str, tick_ms: f64) -> Self {
        ControllerArgs { scenario, process: ProcessFlags::new(prefix, tick_ms), wake: WakeArgs::default(), resume: false }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::assert_round_trip as round_trip;
    use crate::cli::WakeKind;

    #[test]
    fn every_estimator_flag_survives_the_round_trip() {
        let mut a = EstimatorArgs::new("s.toml".into(), "p_", 250.0);
        round_trip(&a);
        a.load = 0.5;
        a.seed = 9;
        a.process_noise = 0.2;
        a.measurement_noise = 0.5;
        a.sensing_range = 60.0;
        a.process.report = Some("r.json".into());
        a.process.deadline_fraction = 0.5;
        a.wait_subscribers = 3;
        a.startup_timeout_s = 5.0;
        a.max_ticks = Some(40);
        a.process.rt_priority = 0;
        a.wake = WakeArgs { wake: WakeKind::SpinThenBlock, spin_us: 90 };
        a.resume = true;
        a.map_only = true;
        round_trip(&a);
    }

    #[test]
    fn every_controller_flag_survives_the_round_trip() {
        let mut a = ControllerArgs::new("s.toml".into(), "p_", 100.0);
        round_trip(&a);
        a.process.deadline_fraction = 0.6;
        a.process.report = Some("c.json".into());
        a.process.rt_priority = 5;
        a.wake = WakeArgs { wake: WakeKind::SpinThenBlock, spin_us: 300 };
        a.resume = true;
        round_trip(&a);
    }

    #[test]
    fn a_missing_required_flag_is_refused() {
        assert!(EstimatorArgs::try_parse_from(["e", "--prefix", "p", "--tick-ms", "1"]).is_err());
        assert!(ControllerArgs::try_parse_from(["c", "--scenario", "s", "--prefix", "p", "--tick-ms", "x"]).is_err());
    }
}
