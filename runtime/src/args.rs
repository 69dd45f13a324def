//! A small `--flag VALUE` parser shared by the pipeline's processes (std only).

use std::collections::{HashMap, HashSet};
use std::str::FromStr;

#[derive(Debug, Default)]
pub struct Args {
    values: HashMap<String, String>,
    switches: HashSet<String>,
    pub positional: Vec<String>,
}

/// `value_flags` take one value, `switch_flags` none; anything else starting with `-` is an error.
pub fn parse(args: &[String], value_flags: &[&str], switch_flags: &[&str]) -> Result<Args, String> {
    let mut out = Args::default();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if value_flags.contains(&a.as_str()) {
            let v = it.next().ok_or_else(|| format!("{a}: expected a value"))?;
            out.values.insert(a.clone(), v.clone());
        } else if switch_flags.contains(&a.as_str()) {
            out.switches.insert(a.clone());
        } else if a.starts_with('-') && a.len() > 1 {
            return Err(format!("unknown flag {a}"));
        } else {
            out.positional.push(a.clone());
        }
    }
    Ok(out)
}

impl Args {
    pub fn has(&self, flag: &str) -> bool {
        self.switches.contains(flag)
    }

    pub fn opt<T: FromStr>(&self, flag: &str) -> Result<Option<T>, String> {
        match self.values.get(flag) {
            None => Ok(None),
            Some(v) => v.parse().map(Some).map_err(|_| format!("{flag}: cannot parse {v:?}")),
        }
    }

    pub fn get<T: FromStr>(&self, flag: &str, default: T) -> Result<T, String> {
        Ok(self.opt(flag)?.unwrap_or(default))
    }

    pub fn required<T: FromStr>(&self, flag: &str) -> Result<T, String> {
        self.opt(flag)?.ok_or_else(|| format!("missing {flag}"))
    }
}

/// The common `main` of the three processes: parse the flags (bad ones: usage, exit 2), run, and
/// turn an error into one logged line and exit 1.
pub fn run_process(
    argv: &[String],
    value_flags: &[&str],
    switch_flags: &[&str],
    usage: &str,
    process: &str,
    run: impl FnOnce(&Args) -> Result<(), String>,
) -> std::process::ExitCode {
    let a = match parse(argv, value_flags, switch_flags) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {e}\n{usage}");
            return std::process::ExitCode::from(2);
        }
    };
    match run(&a) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("[{process}] error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
