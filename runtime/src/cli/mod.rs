//! Typed command lines: one clap struct per process, parsed by the process itself and turned back
//! into an argument vector ([`ProcessArgs::to_argv`]) by whoever starts it (the launcher, the
//! benchmarks, the tests), so that every flag is spelled in one place and `--help` is generated.
//!
//! [`to_argv`] goes through the struct's serde form: a field `tick_ms` is the flag `--tick-ms`, a
//! `bool` is a switch, an `Option` that is `None` is left out, a list of numbers is one
//! comma-separated value (`--origin 1,2,3`), a list of strings is the flag repeated. Each struct's
//! round trip (`parse(to_argv(x)) == x`) is tested with every field away from its default.

mod link;
mod px4;
mod station;
mod stubs;

pub use link::{valid_vehicle_id, LinkArgs};
pub use px4::{parse_assumed_limits, BridgeArgs, MockPx4Args};
pub use station::StationArgs;
pub use stubs::{ControllerArgs, EstimatorArgs};

use std::path::PathBuf;
use std::process::ExitCode;

use serde::{Deserialize, Serialize};

use crate::realtime::IPC_PRIORITY;
use crate::wait::{WakeMode, DEFAULT_SPIN_US};
use crate::{Timing, TimingError};

/// A state's command is due this fraction of a tick after the state's timestamp, by default.
pub const DEFAULT_DEADLINE_FRACTION: f64 = 0.8;

/// The flags every pipeline process has (`#[command(flatten)]`, `#[serde(flatten)]`): the run's
/// iceoryx2 prefix and timing, the report, the IPC thread's priority. The launcher gives every
/// process the same values; each checks its timing with [`ProcessFlags::timing`].
#[derive(clap::Args, Clone, Debug, PartialEq, Serialize, Deserialize)]
// No description of its own: flattened into a command without one (the bridge's), it would be that
// command's.
#[command(about = None, long_about = None)]
pub struct ProcessFlags {
    /// iceoryx2 prefix of the run (every process of one run has the same).
    #[arg(long)]
    pub prefix: String,
    /// Wall time per tick (one dT of simulated time) [ms].
    #[arg(long)]
    pub tick_ms: f64,
    /// A state's command is due this fraction of a tick after the state's timestamp.
    #[arg(long, default_value_t = DEFAULT_DEADLINE_FRACTION)]
    pub deadline_fraction: f64,
    /// JSON report written at exit (its flight log beside it, as it goes).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// SCHED_FIFO priority of the IPC thread (0: SCHED_OTHER).
    #[arg(long, default_value_t = IPC_PRIORITY)]
    pub rt_priority: i32,
}

impl ProcessFlags {
    /// The defaults, with the run's prefix and tick.
    pub fn new(prefix: &str, tick_ms: f64) -> Self {
        ProcessFlags {
            prefix: prefix.into(),
            tick_ms,
            deadline_fraction: DEFAULT_DEADLINE_FRACTION,
            report: None,
            rt_priority: IPC_PRIORITY,
        }
    }

    /// `--tick-ms` and `--deadline-fraction`, checked by [`Timing::checked`] (the one rule).
    pub fn timing(&self) -> Result<Timing, TimingError> {
        Timing::checked(self.tick_ms, self.deadline_fraction)
    }
}

/// A process's arguments: parsed from its command line, and written back into one.
pub trait ProcessArgs: clap::Parser + Serialize {
    /// The arguments (without the program name) that parse back into `self`.
    fn to_argv(&self) -> Vec<String> {
        to_argv(self)
    }
}

/// The flags of a serialisable argument struct (see the module documentation).
pub fn to_argv<T: Serialize + ?Sized>(args: &T) -> Vec<String> {
    let value = serde_json::to_value(args).expect("argument structs serialise");
    let serde_json::Value::Object(fields) = value else { panic!("argument structs serialise to a map") };
    let mut argv = Vec::new();
    for (name, value) in fields {
        let flag = format!("--{}", name.replace('_', "-"));
        match value {
            serde_json::Value::Null | serde_json::Value::Bool(false) => {}
            serde_json::Value::Bool(true) => argv.push(flag),
            serde_json::Value::Number(n) => argv.extend([flag, n.to_string()]),
            serde_json::Value::String(s) => argv.extend([flag, s]),
            serde_json::Value::Array(items) if items.iter().all(|v| v.is_number()) => {
                if !items.is_empty() {
                    let joined: Vec<String> = items.iter().map(|v| v.to_string()).collect();
                    argv.extend([flag, joined.join(",")]);
                }
            }
            serde_json::Value::Array(items) => {
                for item in items {
                    let text = match item {
                        serde_json::Value::String(s) => s,
                        other => other.to_string(),
                    };
                    argv.extend([flag.clone(), text]);
                }
            }
            serde_json::Value::Object(_) => panic!("{flag}: nested argument structs need #[serde(flatten)]"),
        }
    }
    argv
}

/// The `main` of a process: parse the flags (clap prints the usage and exits 2 on bad ones, the
/// help on `--help`), run, and turn an error into one logged line and exit status 1.
pub fn run_main<A: clap::Parser, E: std::fmt::Display>(process: &str, run: impl FnOnce(A) -> Result<(), E>) -> ExitCode {
    match run(A::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("[{process}] error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// `X,Y,Z` as three finite numbers.
pub fn parse_xyz(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s.split(',').map(|p| p.trim().parse::<f64>().map_err(|e| format!("{p:?}: {e}"))).collect::<Result<_, _>>()?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([*x, *y, *z]),
        _ => Err(format!("{s:?}: expected X,Y,Z")),
    }
}

/// How an IPC thread waits (runtime::wait), the same flags in every process.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WakeKind {
    /// Block on the WaitSet (event wake-ups only).
    #[default]
    Event,
    /// Block until the spin window before the expected sample, then poll.
    SpinThenBlock,
}

#[derive(clap::Args, Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WakeArgs {
    /// How the IPC thread waits for its next sample.
    #[arg(long, value_enum, default_value_t = WakeKind::Event)]
    pub wake: WakeKind,
    /// The spin window on each side of the expected time with `--wake spin-then-block` [us].
    #[arg(long, default_value_t = DEFAULT_SPIN_US, value_parser = clap::value_parser!(u64).range(1..))]
    pub spin_us: u64,
}

impl Default for WakeArgs {
    fn default() -> Self {
        WakeArgs { wake: WakeKind::Event, spin_us: DEFAULT_SPIN_US }
    }
}

impl WakeArgs {
    pub fn mode(&self) -> WakeMode {
        match self.wake {
            WakeKind::Event => WakeMode::Event,
            WakeKind::SpinThenBlock => WakeMode::SpinThenBlock { window_ns: self.spin_us * 1000 },
        }
    }
}

/// `parse(to_argv(a)) == a`, for the round-trip tests of each process's arguments.
#[cfg(test)]
pub(crate) fn assert_round_trip<A: ProcessArgs + PartialEq + std::fmt::Debug>(a: &A) {
    let argv = a.to_argv();
    let back = A::try_parse_from(std::iter::once("p".to_string()).chain(argv.clone())).unwrap_or_else(|e| panic!("{argv:?}: {e}"));
    assert_eq!(&back, a, "{argv:?}");
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser, Serialize, Debug, PartialEq)]
    struct Demo {
        #[arg(long)]
        tick_ms: f64,
        #[arg(long)]
        resume: bool,
        #[arg(long)]
        report: Option<String>,
        #[arg(long, value_parser = parse_xyz)]
        origin: [f64; 3],
        #[arg(long)]
        highs: Vec<String>,
        #[command(flatten)]
        #[serde(flatten)]
        wake: WakeArgs,
    }

    #[test]
    fn to_argv_spells_each_kind_of_field_as_clap_parses_it() {
        let d = Demo {
            tick_ms: 250.5,
            resume: true,
            report: None,
            origin: [1.0, -2.5, 3.0],
            highs: vec!["a=1".into(), "b=x".into()],
            wake: WakeArgs { wake: WakeKind::SpinThenBlock, spin_us: 150 },
        };
        let argv = to_argv(&d);
        assert!(!argv.contains(&"--report".to_string()), "a None is left out: {argv:?}");
        assert_eq!(argv.iter().filter(|a| *a == "--highs").count(), 2, "{argv:?}");
        let back = Demo::try_parse_from(std::iter::once("demo".to_string()).chain(argv.clone())).unwrap();
        assert_eq!(back, d, "{argv:?}");
        assert_eq!(back.wake.mode(), WakeMode::SpinThenBlock { window_ns: 150_000 });
    }

    #[test]
    fn every_process_checks_its_timing_by_the_one_rule() {
        #[derive(Parser, Debug)]
        struct P {
            #[command(flatten)]
            p: ProcessFlags,
        }
        let parse = |extra: &[&str]| P::try_parse_from(["p", "--prefix", "x_"].iter().chain(extra)).unwrap().p;
        let ok = parse(&["--tick-ms", "100"]);
        assert_eq!(ok.timing(), Ok(Timing { tick_ms: 100.0, deadline_fraction: DEFAULT_DEADLINE_FRACTION }));
        assert_eq!(ok, ProcessFlags::new("x_", 100.0));
        assert_eq!(parse(&["--tick-ms", "100", "--deadline-fraction", "0.5"]).timing().map(|t| t.deadline_offset_ns()), Ok(50_000_000));
        // A deadline at the next state (1), none (0), past it, or no tick: refused, by every process.
        for f in ["1", "0", "1.5", "-0.2", "NaN"] {
            let e = parse(&["--tick-ms", "100", &format!("--deadline-fraction={f}")]).timing().unwrap_err();
            assert!(e.to_string().contains("--deadline-fraction within (0, 1)"), "{f}: {e}");
        }
        assert!(parse(&["--tick-ms", "0"]).timing().is_err());
        assert!(P::try_parse_from(["p", "--tick-ms", "100"]).is_err(), "--prefix is required");
    }

    #[test]
    fn wake_flags_parse_and_refuse() {
        #[derive(Parser, Debug)]
        struct W {
            #[command(flatten)]
            w: WakeArgs,
        }
        assert_eq!(W::try_parse_from(["w"]).unwrap().w.mode(), WakeMode::Event);
        assert_eq!(W::try_parse_from(["w", "--wake", "spin-then-block"]).unwrap().w.mode(), WakeMode::SpinThenBlock { window_ns: 200_000 });
        assert!(W::try_parse_from(["w", "--wake", "poll"]).is_err());
        assert!(W::try_parse_from(["w", "--wake", "spin-then-block", "--spin-us", "0"]).is_err());
    }
}
