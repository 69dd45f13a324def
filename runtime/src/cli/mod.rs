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

use std::process::ExitCode;

use serde::{Deserialize, Serialize};

use crate::wait::{WakeMode, DEFAULT_SPIN_US};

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
