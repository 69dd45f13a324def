//! `bench soak`: the full pipeline (real P1 and P2 solves) for many ticks in one planner process:
//! the planner runs with `--loop-mission` (once every cuboid is visited it searches the map again
//! on a fresh model), the estimator stops after `ticks`. Reports deadline misses at the
//! controller, fallbacks, search tick times and the planner's RSS (`/proc/<pid>/status` `VmRSS`)
//! after an early tick and at the end.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use interfaces::{FallbackCause, Phase};
use serde::Serialize;

use super::procs::{self, Monitor, Pipeline};
use runtime::cli::{ControllerArgs, EstimatorArgs, ProcessArgs};

use super::Quantiles;
use crate::cli::NodeArgs;
use runtime::run_report::{read_report, ControllerReport, EstimatorReport, MissKind, PlannerReport};

/// Planner RSS growth allowed after the first ticks [KiB].
pub(crate) const TARGET_RSS_GROWTH_KIB: u64 = 1024;

/// Settings of one soak; every field has a default.
#[derive(Clone, Debug)]
pub struct SoakSettings {
    pub scenario: PathBuf,
    pub tick_ms: f64,
    /// States the estimator publishes.
    pub ticks: u64,
    pub load: f64,
    /// The first RSS sample is taken once this state is answered (at most half of `ticks`).
    pub rss_from_tick: u64,
    /// Where the processes and the solver run (as `planner launch --layout`).
    pub layout: runtime::realtime::Layout,
    pub rt_priority: i32,
    pub work_dir: PathBuf,
}

impl Default for SoakSettings {
    fn default() -> Self {
        Self {
            scenario: "scenarios/integrated-fig6.toml".into(),
            tick_ms: 100.0,
            ticks: 3000,
            load: 0.5,
            rss_from_tick: 100,
            layout: runtime::realtime::Layout::for_this_machine(),
            rt_priority: runtime::realtime::IPC_PRIORITY,
            work_dir: std::env::temp_dir().join(format!("sar-bench-soak-{}", std::process::id())),
        }
    }
}

#[derive(Clone, Copy, Debug, Serialize)]
pub struct RssSample {
    /// Newest state answered when sampled.
    pub tick: u64,
    pub vm_rss_kib: u64,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct SoakResult {
    pub scenario: String,
    pub tick_ms: f64,
    pub load: f64,
    pub layout: String,
    pub rt_priority: i32,
    pub wall_s: f64,
    /// States published by the estimator.
    pub ticks: u64,
    pub commands_published: u64,
    /// Times the search was restarted (`--loop-mission`).
    pub mission_loops: u64,
    pub search_ticks: u64,
    pub solves: u64,
    /// At the controller: no command by the deadline.
    pub deadline_misses: u64,
    pub late_commands: u64,
    /// Commands published after their deadline (planner).
    pub late_publications: u64,
    pub missing_actuations: u64,
    /// Search ticks that flew a fallback (shifted or braking).
    pub fallbacks: u64,
    /// Every command not from a fresh solve or P1, by cause (holds while preparing included).
    pub fallback_causes: BTreeMap<String, u64>,
    /// Guidance + model build + solve per P2 solve [ms].
    pub tick_time_ms: Quantiles,
    /// State -> command at the controller [us].
    pub state_to_command_us: Quantiles,
    pub rss_start: Option<RssSample>,
    pub rss_end: Option<RssSample>,
    pub rss_growth_kib: i64,
    /// Every 250 ticks.
    pub rss_series: Vec<RssSample>,
    pub zero_deadline_misses: bool,
    pub rss_growth_within_target: bool,
    /// Every deadline miss and late command at the controller, with the planner's answer to that
    /// state (the work directory with the flight logs is kept when there is one).
    pub misses: Vec<SoakMiss>,
}

#[derive(Clone, Debug, Serialize)]
pub struct SoakMiss {
    pub state_sequence: u64,
    pub kind: MissKind,
    pub after_deadline_us: f64,
    /// The planner's command for that state ("-" when it published none).
    pub planner_phase: String,
    pub planner_status: String,
    pub planner_cause: String,
    /// Deadline - publication at the planner [us].
    pub planner_slack_us: Option<f64>,
}

pub fn run(s: &SoakSettings, progress: bool) -> Result<SoakResult, super::BenchError> {
    std::fs::create_dir_all(&s.work_dir).map_err(|e| format!("{}: {e}", s.work_dir.display()))?;
    let bin = procs::bin_dir()?;
    let planner_exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let prefix = format!("sarbench_soak_{}_", std::process::id());
    let report = |name: &str| s.work_dir.join(format!("{name}_report.json"));
    // The harness (command monitor, /proc sampling) stays off the IPC core, beside the solver.
    let _ = runtime::realtime::pin_current_thread(&s.layout.solver_cpus());
    let mut monitor = Monitor::new(&prefix)?;
    let planner_args = NodeArgs {
        loop_mission: true,
        report: Some(report("planner")),
        solver_cpus: runtime::realtime::cpu_list_arg(&s.layout.solver_cpus()),
        rt_priority: s.rt_priority,
        plan: crate::cli::PlanFlags { max_steps: Some(1_000_000_000), ..Default::default() },
        ..NodeArgs::new(s.scenario.clone(), &prefix, s.tick_ms)
    }
    .to_argv();
    let cpus = s.layout.process_cpus();
    let controller_args = ControllerArgs {
        report: Some(report("controller")),
        rt_priority: s.rt_priority,
        ..ControllerArgs::new(s.scenario.clone(), &prefix, s.tick_ms)
    }
    .to_argv();
    let estimator_args = EstimatorArgs {
        load: s.load,
        max_ticks: Some(s.ticks.saturating_sub(1)),
        report: Some(report("estimator")),
        rt_priority: s.rt_priority,
        ..EstimatorArgs::new(s.scenario.clone(), &prefix, s.tick_ms)
    }
    .to_argv();
    let planner = procs::spawn(&planner_exe, &planner_args, &cpus, &s.work_dir.join("planner.log"))?;
    let controller = procs::spawn(&bin.join("controller_stub"), &controller_args, &cpus, &s.work_dir.join("controller.log"));
    let estimator = procs::spawn(&bin.join("estimator_stub"), &estimator_args, &cpus, &s.work_dir.join("estimator.log"));
    let (controller, estimator) = match (controller, estimator) {
        (Ok(c), Ok(e)) => (c, e),
        (c, e) => {
            let mut planner = planner;
            procs::stop(&mut planner, Duration::from_secs(2));
            for mut x in [c.ok(), e.ok()].into_iter().flatten() {
                procs::stop(&mut x, Duration::from_secs(2));
            }
            return Err("cannot start the stubs".into());
        }
    };
    let mut pipeline = Pipeline { planner, controller, estimator };
    let planner_pid = pipeline.planner.id();
    let tick = Duration::from_secs_f64(s.tick_ms * 1e-3);
    let limit = Duration::from_secs(60) + tick.mul_f64(1.5 * s.ticks as f64);
    let rss_from = s.rss_from_tick.min(s.ticks / 2);
    let mut result = SoakResult {
        scenario: s.scenario.to_string_lossy().into(),
        tick_ms: s.tick_ms,
        load: s.load,
        layout: s.layout.as_str().into(),
        rt_priority: s.rt_priority,
        ..Default::default()
    };
    let t0 = Instant::now();
    let mut last_print = Instant::now();
    let mut failure = None;
    let mut next_series = 0;
    loop {
        std::thread::sleep(Duration::from_millis(50));
        let newest = monitor.poll();
        if let Some(n) = newest {
            let sample = || procs::vm_rss_kib(planner_pid).map(|kib| RssSample { tick: n, vm_rss_kib: kib });
            if result.rss_start.is_none() && n >= rss_from {
                result.rss_start = sample();
            }
            if n >= next_series {
                result.rss_series.extend(sample());
                next_series = n - n % 250 + 250;
            }
            if progress && last_print.elapsed() >= Duration::from_secs(10) {
                last_print = Instant::now();
                eprintln!(
                    "[bench soak] {:>6.0} s  tick {n:>5} of {}  planner RSS {} KiB",
                    t0.elapsed().as_secs_f64(),
                    s.ticks,
                    procs::vm_rss_kib(planner_pid).unwrap_or(0)
                );
            }
        }
        // The estimator stops by itself after its last tick.
        if let Ok(Some(status)) = pipeline.estimator.try_wait() {
            if !status.success() {
                failure = Some(format!("estimator exited ({status})"));
            }
            break;
        }
        if let Some(why) = pipeline.exited() {
            failure = Some(why);
            break;
        }
        if t0.elapsed() > limit {
            failure = Some(format!("timeout after {limit:?}"));
            break;
        }
    }
    // The last state's answer, then the planner's RSS at the end (before it writes its report).
    std::thread::sleep(tick);
    let newest = monitor.poll().unwrap_or(0);
    result.rss_end = procs::vm_rss_kib(planner_pid).map(|kib| RssSample { tick: newest, vm_rss_kib: kib });
    result.wall_s = t0.elapsed().as_secs_f64();
    let clean = pipeline.stop(tick);
    let leftovers = monitor.finish(true);
    if let Some(why) = failure {
        return Err(format!("bench soak: {why} (logs in {})", s.work_dir.display()).into());
    }
    if !clean {
        eprintln!("[bench soak] warning: a process had to be killed (logs in {})", s.work_dir.display());
    }
    if !leftovers.is_empty() {
        eprintln!("[bench soak] warning: {} iceoryx2 files of {prefix} left", leftovers.len());
    }
    let planner: PlannerReport = read_report(&report("planner"))?;
    let controller: ControllerReport = read_report(&report("controller"))?;
    let estimator: EstimatorReport = read_report(&report("estimator"))?;
    result.ticks = estimator.states_published;
    result.commands_published = planner.commands_published;
    result.deadline_misses = controller.deadline_misses;
    result.late_commands = controller.late_commands;
    result.late_publications = planner.late_publications;
    result.missing_actuations = estimator.missing_actuations;
    let mut previous_total = 0;
    for t in &planner.ticks {
        if t.phase == Phase::Search {
            result.search_ticks += 1;
            if t.status.is_fallback() {
                result.fallbacks += 1;
            }
            // A restart clears the model: the next commands carry no cuboids until it is rebuilt.
            if t.cuboids_total == 0 && previous_total > 0 {
                result.mission_loops += 1;
            }
            previous_total = t.cuboids_total;
        }
        if t.cause != FallbackCause::None {
            *result.fallback_causes.entry(t.cause.as_str().to_string()).or_default() += 1;
        }
    }
    let by_state: BTreeMap<u64, &runtime::run_report::PlannerTick> = planner.ticks.iter().map(|t| (t.state_sequence, t)).collect();
    for m in &controller.misses {
        let t = by_state.get(&m.state_sequence);
        let field = |f: fn(&runtime::run_report::PlannerTick) -> &'static str| t.map_or("-".to_string(), |t| f(t).to_string());
        result.misses.push(SoakMiss {
            state_sequence: m.state_sequence,
            kind: m.kind,
            after_deadline_us: m.after_deadline_us,
            planner_phase: field(|t| t.phase.as_str()),
            planner_status: field(|t| t.status.as_str()),
            planner_cause: field(|t| t.cause.as_str()),
            planner_slack_us: t.map(|t| t.slack_us),
        });
    }
    result.solves = planner.solves.len() as u64;
    result.tick_time_ms = Quantiles::of(&planner.solves.iter().map(|x| x.tick_ms).collect::<Vec<_>>());
    result.state_to_command_us = Quantiles::of(&controller.state_to_command_us);
    if let (Some(a), Some(b)) = (result.rss_start, result.rss_end) {
        result.rss_growth_kib = b.vm_rss_kib as i64 - a.vm_rss_kib as i64;
    }
    result.zero_deadline_misses = result.deadline_misses == 0;
    result.rss_growth_within_target =
        result.rss_start.is_some() && result.rss_end.is_some() && result.rss_growth_kib < TARGET_RSS_GROWTH_KIB as i64;
    Ok(result)
}

pub fn markdown(r: &SoakResult) -> String {
    let rss = |x: &Option<RssSample>| x.map_or("-".to_string(), |x| format!("{} KiB (tick {})", x.vm_rss_kib, x.tick));
    let mut s = format!(
        "Soak: {} at {} ms per tick, load {}, layout {}, SCHED_FIFO {}, {:.0} s wall\n\n",
        r.scenario, r.tick_ms, r.load, r.layout, r.rt_priority, r.wall_s
    );
    s += "| metric | value | target |\n|---|---|---|\n";
    s += &format!("| ticks (states published) | {} | >= 3000 |\n", r.ticks);
    s += &format!("| search ticks / solves / mission loops | {} / {} / {} | |\n", r.search_ticks, r.solves, r.mission_loops);
    s += &format!(
        "| deadline misses (controller) | {} | 0 ({}) |\n",
        r.deadline_misses,
        if r.zero_deadline_misses { "met" } else { "missed" }
    );
    s += &format!(
        "| late commands / late publications / missing actuations | {} / {} / {} | 0 |\n",
        r.late_commands, r.late_publications, r.missing_actuations
    );
    s += &format!("| search fallbacks (shifted or braking) | {} | |\n", r.fallbacks);
    let causes: Vec<String> = r.fallback_causes.iter().map(|(k, v)| format!("{k} {v}")).collect();
    s += &format!("| non-solve commands by cause | {} | |\n", if causes.is_empty() { "-".into() } else { causes.join(", ") });
    let q = &r.tick_time_ms;
    s += &format!("| search tick time p50 / p95 / p99 / max [ms] | {:.1} / {:.1} / {:.1} / {:.1} | |\n", q.p50, q.p95, q.p99, q.max);
    let q = &r.state_to_command_us;
    s += &format!(
        "| state -> command p50 / p99 / max [ms] | {:.1} / {:.1} / {:.1} | < {:.0} (deadline) |\n",
        q.p50 * 1e-3,
        q.p99 * 1e-3,
        q.max * 1e-3,
        r.tick_ms * 0.8
    );
    s += &format!("| planner RSS start | {} | |\n", rss(&r.rss_start));
    s += &format!("| planner RSS end | {} | |\n", rss(&r.rss_end));
    s += &format!(
        "| planner RSS growth | {} KiB | < {} KiB ({}) |\n",
        r.rss_growth_kib,
        TARGET_RSS_GROWTH_KIB,
        if r.rss_growth_within_target { "met" } else { "missed" }
    );
    if !r.misses.is_empty() {
        s += "\n| missed state | at the controller | after deadline [ms] | planner phase / status / cause | planner slack [ms] |\n|---|---|---|---|---|\n";
        for m in &r.misses {
            let slack = m.planner_slack_us.map_or("-".to_string(), |x| format!("{:.1}", x * 1e-3));
            s += &format!(
                "| {} | {} | {:.1} | {} / {} / {} | {slack} |\n",
                m.state_sequence,
                m.kind,
                m.after_deadline_us * 1e-3,
                m.planner_phase,
                m.planner_status,
                m.planner_cause
            );
        }
    }
    s
}

/// `planner bench soak [flags]`.
pub fn cli(a: &super::cli::SoakArgs) -> Result<(), super::BenchError> {
    use super::BenchError;
    let d = SoakSettings::default();
    let parsed = (|| -> Result<(SoakSettings, Option<PathBuf>), String> {
        let s = SoakSettings {
            scenario: a.scenario.clone().unwrap_or(d.scenario.clone()),
            tick_ms: a.tick_ms,
            ticks: a.ticks,
            load: a.load,
            rss_from_tick: a.rss_from_tick,
            layout: match &a.layout {
                None => d.layout,
                Some(v) => runtime::realtime::Layout::parse(v).map_err(|e| e.to_string())?,
            },
            rt_priority: a.rt_priority,
            work_dir: a.work_dir.clone().unwrap_or(d.work_dir.clone()),
        };
        if !(s.tick_ms > 0.0) || s.ticks < 2 || !(0.0..=1.0).contains(&s.load) {
            return Err("--tick-ms must be > 0, --ticks >= 2, --load within [0, 1]".into());
        }
        Ok((s, a.json.clone()))
    })();
    let (settings, json) = parsed.map_err(BenchError::Usage)?;
    super::cli::require_scenario(&settings.scenario)?;
    eprintln!(
        "[bench soak] {} ticks at {} ms (about {:.0} s) ...",
        settings.ticks,
        settings.tick_ms,
        settings.ticks as f64 * settings.tick_ms * 1e-3
    );
    let result = run(&settings, true)?;
    if result.misses.is_empty() && !a.keep_work_dir {
        let _ = std::fs::remove_dir_all(&settings.work_dir);
    } else {
        eprintln!("[bench soak] logs, reports and flight logs kept in {}", settings.work_dir.display());
    }
    println!("{}", markdown(&result));
    if let Some(f) = json {
        super::write_json(&f, &result)?;
    }
    Ok(())
}
