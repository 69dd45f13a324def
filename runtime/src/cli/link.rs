//! The off-board link's command line (`sar_link`), here so that the launcher writes it without
//! linking Zenoh.

use std::path::PathBuf;

use clap::Parser;
use serde::{Deserialize, Serialize};

use super::ProcessArgs;

/// `sar_link`: publishes the vehicle's allow-listed services (state, plan and tick report, map,
/// coverage) over Zenoh under `sar/<vehicle>/...`; reads nothing from the network.
#[derive(Parser, Serialize, Deserialize, Clone, Debug, PartialEq)]
#[command(name = "sar_link", version)]
pub struct LinkArgs {
    /// iceoryx2 prefix of the run.
    #[arg(long)]
    pub prefix: String,
    /// The vehicle's id: its keys are `sar/<vehicle>/<topic>`.
    #[arg(long, default_value = "uav1")]
    pub vehicle: String,
    /// Zenoh configuration (JSON5; e.g. config/zenoh/vehicle.json5, with its access control and
    /// credentials). Default: built in, loopback, no authentication.
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// The station's endpoint, replacing the configuration's (default with the built-in
    /// configuration: tcp/127.0.0.1:7447).
    #[arg(long)]
    pub connect: Option<String>,
    /// Publish at most one plan per this many ms (0: every command; a slow radio wants 1000).
    #[arg(long, default_value_t = 0)]
    pub plan_period_ms: u64,
    /// Publish at most one state per this many ms (0: every state).
    #[arg(long, default_value_t = 0)]
    pub state_period_ms: u64,
    /// Publish the latest map again every this many ms (a station that joins late gets it).
    #[arg(long, default_value_t = 2000)]
    pub map_period_ms: u64,
    /// Publish at most one coverage sample per this many ms (0: every one; the planner sends one
    /// per visit, and a sample is 10.8 kB).
    #[arg(long, default_value_t = 1000)]
    pub coverage_period_ms: u64,
    /// CPUs the link's threads run on (e.g. "1"; default: as started).
    #[arg(long)]
    pub cpus: Option<String>,
    /// JSON report written at exit (samples and bytes published per topic).
    #[arg(long)]
    pub report: Option<PathBuf>,
}

impl ProcessArgs for LinkArgs {}

/// A vehicle id: 1 to 32 ASCII letters, digits, `_` or `-` (one Zenoh key segment, never a
/// wildcard).
pub fn valid_vehicle_id(id: &str) -> bool {
    (1..=32).contains(&id.len()) && id.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
}

impl LinkArgs {
    pub fn new(prefix: &str) -> Self {
        LinkArgs {
            prefix: prefix.into(),
            vehicle: "uav1".into(),
            zenoh_config: None,
            connect: None,
            plan_period_ms: 0,
            state_period_ms: 0,
            map_period_ms: 2000,
            coverage_period_ms: 1000,
            cpus: None,
            report: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_command_line_round_trips() {
        let a = LinkArgs {
            vehicle: "uav7".into(),
            zenoh_config: Some("config/zenoh/vehicle.json5".into()),
            connect: Some("tcp/127.0.0.1:7000".into()),
            plan_period_ms: 1000,
            state_period_ms: 200,
            map_period_ms: 5000,
            coverage_period_ms: 900,
            cpus: Some("1".into()),
            report: Some("/tmp/link.json".into()),
            ..LinkArgs::new("p_")
        };
        let mut argv = vec!["sar_link".to_string()];
        argv.extend(a.to_argv());
        assert_eq!(LinkArgs::parse_from(argv), a);
    }
}
