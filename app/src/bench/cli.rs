//! Command line of `planner bench ...`.

use std::path::{Path, PathBuf};

use super::BenchError;

use world::scenario::Scenario;

/// `planner bench NAME`.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub bench: Bench,
}

#[derive(clap::Subcommand, Debug)]
pub enum Bench {
    /// P2 tick times, steps and coverage per configuration on one scenario, in one run.
    P2(P2Args),
    /// The P1 study of the paper's Fig. 7 (solve time against waypoints), and Fig. 4.
    P1(P1Args),
    /// Per-hop IPC latency and CPU of the three processes, per wake-up and load.
    Ipc(IpcArgs),
    /// A long pipeline run: deadline misses, memory growth, tick times.
    Soak(SoakArgs),
    /// P2 tick times and steps on gen-world worlds of 1-8 objects (and as many obstacles), 900 x 900 m.
    Scale(ScaleArgs),
}

#[derive(clap::Args, Debug)]
pub struct ScaleArgs {
    /// Comma-separated world seeds (default 1).
    #[arg(long)]
    pub seeds: Option<String>,
    /// Object counts A..B, each world with as many obstacles (default 1..8).
    #[arg(long)]
    pub objects: Option<String>,
    /// Comma-separated configurations (default: default).
    #[arg(long)]
    pub configs: Option<String>,
    /// Search step cap per world (default: 10 per cuboid, at least the world's max_steps).
    #[arg(long)]
    pub max_steps: Option<usize>,
    /// Also writes each world's TOML here (seed{S}-o{K}.toml), for `planner simulate` of another build.
    #[arg(long)]
    pub worlds_out: Option<PathBuf>,
    /// Writes the result as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
pub struct P2Args {
    /// The scenario (TOML).
    #[arg(long)]
    pub scenario: PathBuf,
    /// Comma-separated configurations (paper, compact, compact+prune, compact+prune+warm;
    /// also paper+tuned-highs, compact+prune+warm+highs-defaults, paper-as-written, old-default).
    #[arg(long)]
    pub configs: Option<String>,
    /// Override of the scenario's `search.max_steps`.
    #[arg(long)]
    pub max_steps: Option<usize>,
    /// Tick budget [ms] of the configurations that have one (the compact ones; 0: none).
    /// Default: the planner's. The budget is wall-clock, so with it what is flown depends on the
    /// machine's speed and load; without it only on the model.
    #[arg(long)]
    pub tick_budget_ms: Option<f64>,
    /// Writes the result as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
pub struct P1Args {
    /// Trials per waypoint count.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub trials: Option<u64>,
    /// Waypoint counts, A..B.
    #[arg(long)]
    pub waypoints: Option<String>,
    /// P1 horizon [steps].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub horizon: Option<u64>,
    /// HiGHS time limit per solve [s].
    #[arg(long)]
    pub time_limit: Option<f64>,
    /// Seed of the random waypoints.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Writes the result as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Writes the Fig. 7 plot here.
    #[arg(long)]
    pub svg: Option<PathBuf>,
    /// Also solves the paper's Fig. 4 scenario (e.g. scenarios/paper-fig4.toml).
    #[arg(long)]
    pub fig4: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
pub struct IpcArgs {
    /// Measured samples per configuration.
    #[arg(long, default_value_t = 10_000)]
    pub samples: usize,
    /// Ticks before measuring.
    #[arg(long, default_value_t = 200)]
    pub warmup: usize,
    /// Wall time per tick [ms].
    #[arg(long, default_value_t = 3.0)]
    pub tick_ms: f64,
    /// Comma-separated wake-ups: event, spin-then-block.
    #[arg(long, default_value = "event,spin-then-block")]
    pub wakes: String,
    /// Comma-separated estimator loads (fractions of a core).
    #[arg(long, default_value = "0,0.5")]
    pub loads: String,
    /// Spin window of spin-then-block [us].
    #[arg(long, default_value_t = runtime::wait::DEFAULT_SPIN_US)]
    pub spin_us: u64,
    /// Process placement: ipc-core, split, planner-alone or float.
    #[arg(long, default_value = "ipc-core")]
    pub pinning: String,
    /// SCHED_FIFO priority of the IPC threads (0: none).
    #[arg(long, default_value_t = runtime::realtime::IPC_PRIORITY)]
    pub rt_priority: i32,
    /// The scenario the processes load (default scenarios/paper-fig5.toml).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Writes the result as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Reports and logs of the runs (default: a temporary directory).
    #[arg(long)]
    pub work_dir: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
pub struct SoakArgs {
    /// States the estimator publishes.
    #[arg(long, default_value_t = 3000)]
    pub ticks: u64,
    /// Wall time per tick [ms].
    #[arg(long, default_value_t = 100.0)]
    pub tick_ms: f64,
    /// The estimator's load (fraction of a core).
    #[arg(long, default_value_t = 0.5)]
    pub load: f64,
    /// CPU layout, as `planner launch --layout`.
    #[arg(long, value_parser = ["ipc-core", "float"])]
    pub layout: Option<String>,
    /// The scenario (default scenarios/integrated-fig6.toml).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// The first RSS sample once this state is answered.
    #[arg(long, default_value_t = 100)]
    pub rss_from_tick: u64,
    /// SCHED_FIFO priority of the IPC threads (0: none).
    #[arg(long, default_value_t = runtime::realtime::IPC_PRIORITY)]
    pub rt_priority: i32,
    /// Writes the result as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Reports and logs of the run (default: a temporary directory).
    #[arg(long)]
    pub work_dir: Option<PathBuf>,
    /// Keep the work directory also without a deadline miss.
    #[arg(long)]
    pub keep_work_dir: bool,
}

/// The usage error when a pipeline benchmark's scenario file is not there.
pub(super) fn require_scenario(path: &Path) -> Result<(), BenchError> {
    if path.exists() {
        Ok(())
    } else {
        Err(BenchError::Usage(format!("{}: no such scenario (run from the repository root or pass --scenario)", path.display())))
    }
}

pub fn main(args: &BenchArgs) -> Result<(), BenchError> {
    match &args.bench {
        Bench::P2(a) => p2(a),
        Bench::P1(a) => p1(a),
        Bench::Ipc(a) => super::ipc::cli(a),
        Bench::Soak(a) => super::soak::cli(a),
        Bench::Scale(a) => scale(a),
    }
}

fn scale(a: &ScaleArgs) -> Result<(), BenchError> {
    let usage = |m: &str| Err(BenchError::Usage(m.to_string()));
    let mut cfg = super::scale::ScaleConfig::default();
    if let Some(v) = &a.seeds {
        match v.split(',').map(|s| s.trim().parse::<u64>()).collect::<Result<Vec<_>, _>>() {
            Ok(seeds) if !seeds.is_empty() => cfg.seeds = seeds,
            _ => return usage("--seeds: expected comma-separated integers, e.g. 1,2,3"),
        }
    }
    if let Some(r) = &a.objects {
        match r.split_once("..").and_then(|(a, b)| Some((a.parse::<usize>().ok()?, b.parse::<usize>().ok()?))) {
            Some((a, b)) if a >= 1 && a <= b && b <= world::scenario::MAX_OBJECTS => cfg.objects = a..=b,
            _ => return usage("--objects: expected A..B with 1 <= A <= B, e.g. 1..8"),
        }
    }
    if let Some(v) = &a.configs {
        cfg.configs = v.split(',').map(str::to_string).collect();
        if let Some(bad) = cfg.configs.iter().find(|c| super::scale::options_for(c).is_none()) {
            return usage(&format!("--configs: unknown configuration {bad} (known: {})", super::scale::CONFIGURATIONS.join(", ")));
        }
    }
    if a.max_steps == Some(0) {
        return usage("--max-steps: expected >= 1");
    }
    cfg.max_steps = a.max_steps;
    let result = super::scale::run(&cfg, a.worlds_out.as_deref(), true)?;
    println!("{}", super::scale::markdown(&result));
    if let Some(f) = &a.json {
        super::write_json(f, &result)?;
    }
    Ok(())
}

fn p2(a: &P2Args) -> Result<(), BenchError> {
    let configs: Vec<String> = match &a.configs {
        None => super::p2::CONFIGURATIONS.iter().map(|s| s.to_string()).collect(),
        Some(v) => v.split(',').map(str::to_string).collect(),
    };
    let known = |c: &str| super::p2::CONFIGURATIONS.contains(&c) || super::p2::EXTRA_CONFIGURATIONS.contains(&c);
    if let Some(bad) = configs.iter().find(|c| !known(c.as_str())) {
        return Err(BenchError::Usage(format!("--configs: unknown configuration {bad}")));
    }
    if let Some(ms) = a.tick_budget_ms.filter(|ms| !ms.is_finite() || *ms < 0.0) {
        return Err(BenchError::Usage(format!("--tick-budget-ms: expected a number >= 0 (0: none), got {ms}")));
    }
    let scn = Scenario::load(&a.scenario)?;
    let names: Vec<&str> = configs.iter().map(String::as_str).collect();
    let settings = super::p2::RunSettings { max_steps: a.max_steps, tick_budget_ms: a.tick_budget_ms };
    let result = super::p2::run(&scn, &names, &settings, true);
    println!("{}", super::p2::markdown(&result));
    if let Some(f) = &a.json {
        super::write_json(f, &result)?;
    }
    Ok(())
}

fn p1(a: &P1Args) -> Result<(), BenchError> {
    let mut cfg = super::p1::P1BenchConfig::default();
    if let Some(n) = a.trials {
        cfg.trials = n as usize;
    }
    if let Some(n) = a.horizon {
        cfg.horizon = n as usize;
    }
    if let Some(t) = a.time_limit {
        if !(t > 0.0) {
            return Err(BenchError::Usage("--time-limit: expected seconds > 0".into()));
        }
        cfg.time_limit_s = t;
    }
    if let Some(seed) = a.seed {
        cfg.seed = seed;
    }
    if let Some(r) = &a.waypoints {
        match r.split_once("..").and_then(|(a, b)| Some((a.parse::<usize>().ok()?, b.parse::<usize>().ok()?))) {
            Some((a, b)) if a >= 1 && a <= b => cfg.waypoint_counts = (a..=b).collect(),
            _ => return Err(BenchError::Usage("--waypoints: expected A..B, e.g. 2..10".into())),
        }
    }
    // The scenario is read before the study runs, so a bad path fails at once.
    let fig4_scenario = a.fig4.as_deref().map(Scenario::load).transpose()?;
    let result = super::p1::run(&cfg, true);
    println!("{}", super::p1::markdown(&result));
    let fig4_report = fig4_scenario.map(|scn| {
        let r = super::p1::fig4(&scn, cfg.time_limit_s.max(120.0));
        println!("{}", r.1);
        r.0
    });
    if let Some(f) = &a.json {
        super::write_json(f, &serde_json::json!({ "study": result, "fig4": fig4_report }))?;
    }
    if let Some(f) = &a.svg {
        super::write_output(f, &super::p1::svg(&result))?;
    }
    Ok(())
}
