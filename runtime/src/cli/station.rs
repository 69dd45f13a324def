//! The ground station's command line (`sar_station`, `planner station`), here beside the other
//! processes' so that `docs/cli.md` is generated from it.

use std::path::PathBuf;

use clap::Parser;
use serde::{Deserialize, Serialize};

use super::ProcessArgs;

/// `sar_station`: the live ground station (read-only). Listens for the vehicles' links over Zenoh
/// and serves rerun's web viewer; prints the viewer's URL.
#[derive(Parser, Serialize, Deserialize, Clone, Debug, PartialEq)]
#[command(name = "sar_station", version)]
pub struct StationArgs {
    /// Zenoh configuration (JSON5; e.g. config/zenoh/station.json5, with its access control and
    /// the vehicles' credentials). Default: built in, loopback, no authentication.
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// The endpoint the vehicles connect to, replacing the configuration's (default with the
    /// built-in configuration: tcp/127.0.0.1:7447).
    #[arg(long)]
    pub listen: Option<String>,
    /// Address the viewer's servers bind to (the web page and the data stream).
    #[arg(long, default_value = "127.0.0.1")]
    pub bind: String,
    /// Port of the web viewer (HTTP).
    #[arg(long, default_value_t = 9090)]
    pub web_port: u16,
    /// Port of the viewer's data stream (rerun's gRPC server).
    #[arg(long, default_value_t = 9876)]
    pub grpc_port: u16,
    /// Also record everything shown to this file (.rrd), which the same viewer replays.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// JSON report written at exit (and every few seconds while running): per vehicle and topic
    /// the samples accepted and dropped (by reason), bytes, and the latency.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// A sample published longer ago than this is dropped as stale [ms].
    #[arg(long, default_value_t = 2000)]
    pub max_age_ms: u64,
    /// The viewer keeps at most this much data in memory for late viewers [MiB].
    #[arg(long, default_value_t = 512)]
    pub memory_limit_mib: u64,
    /// Stop after this long [s] (default: until SIGINT / SIGTERM).
    #[arg(long)]
    pub duration_s: Option<f64>,
}

impl ProcessArgs for StationArgs {}

impl Default for StationArgs {
    fn default() -> Self {
        StationArgs {
            zenoh_config: None,
            listen: None,
            bind: "127.0.0.1".into(),
            web_port: 9090,
            grpc_port: 9876,
            record: None,
            report: None,
            max_age_ms: 2000,
            memory_limit_mib: 512,
            duration_s: None,
        }
    }
}
