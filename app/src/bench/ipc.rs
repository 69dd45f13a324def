//! `bench ipc`: the pipeline's IPC alone. The three real processes run at a fast tick with the
//! planner answering every state at once (`planner node --answer-immediately`: a braking hold, no
//! solve), so the latencies are the hops and the processing around them. One run per wake-up
//! mechanism (`--wake event|spin-then-block`, see `pipeline::wait`) and estimator load; for each:
//! per-hop latency (from the processes' own reports: receive time - publication time, one
//! `CLOCK_MONOTONIC`), state -> command at the controller, and the CPU time of each process's
//! IPC thread over the measured samples (`/proc/<pid>/task/<pid>/schedstat`).

use std::path::PathBuf;

use runtime::cli::{ControllerArgs, EstimatorArgs, ProcessArgs};

use crate::cli::NodeArgs;
use std::time::{Duration, Instant};

use serde::Serialize;

use super::procs::{self, Monitor, Pipeline};
use runtime::run_report::{read_report, ControllerReport, EstimatorReport, PlannerReport};

/// Per-hop p99 the pipeline should meet under load with event wake-ups [us].
pub(crate) const TARGET_HOP_P99_US: f64 = 100.0;

/// Settings of one `bench ipc` invocation; every field has a default.
#[derive(Clone, Debug)]
pub struct IpcSettings {
    /// Scenario the processes load (only the agent model matters here).
    pub scenario: PathBuf,
    /// Wall time per tick [ms].
    pub tick_ms: f64,
    /// Measured samples per configuration (after `warmup`).
    pub samples: usize,
    /// Ticks run before measuring (page faults, first wake-ups).
    pub warmup: usize,
    /// Wake-up mechanisms, each run once per load.
    pub wakes: Vec<String>,
    /// Estimator loads (fraction of a core).
    pub loads: Vec<f64>,
    /// Spin window of `spin-then-block` [us].
    pub spin_us: u64,
    /// `ipc-core` (the pipeline's layout, `realtime::Layout::IpcCore`: all three processes on
    /// the last CPU, the planner's solver thread on the others), `split` (estimator and its load
    /// on CPU 1, planner and controller on CPU 0), `planner-alone` (planner on CPU 0; estimator,
    /// its load and the controller on CPU 1) or `float` (all on every CPU).
    pub pinning: String,
    /// `SCHED_FIFO` priority of the IPC threads (0: none).
    pub rt_priority: i32,
    /// Reports and logs of the runs.
    pub work_dir: PathBuf,
}

impl Default for IpcSettings {
    fn default() -> Self {
        Self {
            scenario: "scenarios/paper-fig5.toml".into(),
            tick_ms: 3.0,
            samples: 10_000,
            warmup: 200,
            wakes: vec!["event".into(), "spin-then-block".into()],
            loads: vec![0.0, 0.5],
            spin_us: runtime::wait::DEFAULT_SPIN_US,
            pinning: "ipc-core".into(),
            rt_priority: runtime::realtime::IPC_PRIORITY,
            work_dir: std::env::temp_dir().join(format!("sar-bench-ipc-{}", std::process::id())),
        }
    }
}

/// Latency quantiles of one hop [us] (the table prints p50 / p99 / p99.9 / max).
pub(crate) type Latency = runtime::Quantiles;

/// CPU used by one process over the measured samples.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct ProcessCpu {
    /// Its IPC thread (the main thread: waiting, waking, receiving, sending) per sample [us].
    pub ipc_thread_us_per_sample: f64,
    /// The same as a share of one core [%].
    pub ipc_thread_percent: f64,
    /// Every thread of the process (the estimator's includes its load thread) [% of one core];
    /// from `utime + stime`, counted in clock ticks (10 ms), so coarse over a short window.
    pub process_percent: f64,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct Hops {
    pub estimator_to_planner: Latency,
    pub planner_to_controller: Latency,
    pub controller_to_estimator: Latency,
    /// The state's second subscriber (same publication as `estimator_to_planner`).
    pub estimator_to_controller: Latency,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct CpuUse {
    pub estimator: ProcessCpu,
    pub planner: ProcessCpu,
    pub controller: ProcessCpu,
    /// Sum of the three IPC threads [% of one core].
    pub ipc_threads_percent: f64,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct ConfigurationResult {
    /// `<wake>/<idle|load F>`.
    pub name: String,
    pub wake: String,
    pub load: f64,
    pub samples: usize,
    /// Receive - publication per hop [us].
    pub hops: Hops,
    /// State publication -> command received at the controller, no solve [us].
    pub state_to_command: Latency,
    pub cpu: CpuUse,
    /// Deadline misses at the controller over the whole run (warm-up included).
    pub deadline_misses: u64,
    pub missing_actuations: u64,
    /// Every hop's p99 <= [`TARGET_HOP_P99_US`].
    pub hop_p99_within_target: bool,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct IpcResult {
    pub tick_ms: f64,
    pub samples: usize,
    pub warmup: usize,
    pub spin_us: u64,
    pub pinning: String,
    pub rt_priority: i32,
    pub target_hop_p99_us: f64,
    pub configurations: Vec<ConfigurationResult>,
}

/// Where one `--pinning` puts the threads: CPUs of the estimator, planner and controller
/// processes, and of the planner's solver thread (empty: unpinned).
pub struct Placement {
    pub processes: [Vec<usize>; 3],
    pub solver: Vec<usize>,
}

pub fn placement(pinning: &str) -> Result<Placement, String> {
    use runtime::realtime::Layout;
    let n = procs::cpu_count();
    let fixed = |processes: [Vec<usize>; 3]| Ok(Placement { processes, solver: vec![] });
    match pinning {
        "split" if n >= 2 => fixed([vec![1], vec![0], vec![0]]),
        "planner-alone" if n >= 2 => fixed([vec![1], vec![0], vec![1]]),
        "ipc-core" if n >= 2 => {
            let ipc = Layout::IpcCore.process_cpus();
            Ok(Placement { processes: [ipc.clone(), ipc.clone(), ipc], solver: Layout::IpcCore.solver_cpus() })
        }
        "split" | "planner-alone" | "ipc-core" | "float" => fixed([vec![], vec![], vec![]]),
        other => Err(format!("--pinning: expected ipc-core, split, planner-alone or float, got {other:?}")),
    }
}

fn load_name(load: f64) -> String {
    if load > 0.0 {
        format!("load {load}")
    } else {
        "idle".into()
    }
}

pub fn run(s: &IpcSettings, progress: bool) -> Result<IpcResult, super::BenchError> {
    let place = placement(&s.pinning)?;
    // The harness (command monitor, /proc sampling) stays off the IPC core, beside the solver.
    let _ = runtime::realtime::pin_current_thread(&place.solver);
    std::fs::create_dir_all(&s.work_dir).map_err(|e| format!("{}: {e}", s.work_dir.display()))?;
    let mut result = IpcResult {
        tick_ms: s.tick_ms,
        samples: s.samples,
        warmup: s.warmup,
        spin_us: s.spin_us,
        pinning: s.pinning.clone(),
        rt_priority: s.rt_priority,
        target_hop_p99_us: TARGET_HOP_P99_US,
        configurations: Vec::new(),
    };
    let mut index = 0;
    for wake in &s.wakes {
        for &load in &s.loads {
            index += 1;
            if progress {
                eprintln!("[bench ipc] {wake}, {}: {} samples at {} ms per tick ...", load_name(load), s.samples, s.tick_ms);
            }
            let c = run_one(s, wake, load, &place, index)?;
            if progress {
                eprintln!(
                    "[bench ipc]   hop p99 {:.0} / {:.0} / {:.0} us, state->command p99 {:.0} us, IPC CPU {:.1} %",
                    c.hops.estimator_to_planner.p99,
                    c.hops.planner_to_controller.p99,
                    c.hops.controller_to_estimator.p99,
                    c.state_to_command.p99,
                    c.cpu.ipc_threads_percent
                );
            }
            result.configurations.push(c);
        }
    }
    Ok(result)
}

struct CpuSnapshot {
    at: Instant,
    sequence: u64,
    thread_ns: [u64; 3],
    process_ns: [u64; 3],
}

fn snapshot(p: &Pipeline, sequence: u64) -> CpuSnapshot {
    let pids = p.pids();
    CpuSnapshot {
        at: Instant::now(),
        sequence,
        thread_ns: pids.map(|pid| procs::main_thread_cpu_ns(pid).unwrap_or(0)),
        process_ns: pids.map(|pid| procs::process_cpu_ns(pid).unwrap_or(0)),
    }
}

fn run_one(s: &IpcSettings, wake: &str, load: f64, place: &Placement, index: usize) -> Result<ConfigurationResult, super::BenchError> {
    let bin = procs::bin_dir()?;
    let planner_exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let prefix = format!("sarbench_ipc_{}_{index}_", std::process::id());
    let dir = s.work_dir.join(format!("{index}"));
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let report = |name: &str| dir.join(format!("{name}_report.json"));
    let mut monitor = Monitor::new(&prefix)?;
    let wake_args = runtime::cli::WakeArgs {
        wake: if wake == "spin-then-block" { runtime::cli::WakeKind::SpinThenBlock } else { runtime::cli::WakeKind::Event },
        spin_us: s.spin_us,
    };
    // The planner answers at once here, so its solver thread idles; placed as in the pipeline anyway.
    let planner_args = NodeArgs {
        answer_immediately: true,
        report: Some(report("planner")),
        solver_cpus: runtime::realtime::cpu_list_arg(&place.solver),
        rt_priority: s.rt_priority,
        wake: wake_args.clone(),
        ..NodeArgs::new(s.scenario.clone(), &prefix, s.tick_ms)
    }
    .to_argv();
    let controller_args = ControllerArgs {
        report: Some(report("controller")),
        rt_priority: s.rt_priority,
        wake: wake_args.clone(),
        ..ControllerArgs::new(s.scenario.clone(), &prefix, s.tick_ms)
    }
    .to_argv();
    let estimator_args = EstimatorArgs {
        load,
        max_ticks: Some((s.warmup + s.samples + 2) as u64),
        report: Some(report("estimator")),
        rt_priority: s.rt_priority,
        wake: wake_args,
        ..EstimatorArgs::new(s.scenario.clone(), &prefix, s.tick_ms)
    }
    .to_argv();
    // The subscribers first (the estimator starts its clock once they are there).
    let planner = procs::spawn(&planner_exe, &planner_args, &place.processes[1], &dir.join("planner.log"))?;
    let controller = match procs::spawn(&bin.join("controller_stub"), &controller_args, &place.processes[2], &dir.join("controller.log")) {
        Ok(c) => c,
        Err(e) => {
            let mut p = planner;
            procs::stop(&mut p, Duration::from_secs(2));
            return Err(e.into());
        }
    };
    let estimator = procs::spawn(&bin.join("estimator_stub"), &estimator_args, &place.processes[0], &dir.join("estimator.log"));
    let estimator = match estimator {
        Ok(e) => e,
        Err(e) => {
            let (mut p, mut c) = (planner, controller);
            procs::stop(&mut p, Duration::from_secs(2));
            procs::stop(&mut c, Duration::from_secs(2));
            return Err(e.into());
        }
    };
    let mut pipeline = Pipeline { planner, controller, estimator };
    let tick = Duration::from_secs_f64(s.tick_ms * 1e-3);
    // Generous: startup plus twice the nominal run time.
    let limit = Duration::from_secs(30) + tick.mul_f64(2.0 * (s.warmup + s.samples) as f64);
    let (start_seq, end_seq) = (s.warmup as u64, (s.warmup + s.samples) as u64);
    let (mut first, mut last) = (None::<CpuSnapshot>, None::<CpuSnapshot>);
    let t0 = Instant::now();
    let mut failure = None;
    while last.is_none() {
        std::thread::sleep(Duration::from_millis(5));
        let newest = monitor.poll();
        match newest {
            Some(n) if n >= end_seq && first.is_some() => last = Some(snapshot(&pipeline, n)),
            Some(n) if n >= start_seq && first.is_none() => first = Some(snapshot(&pipeline, n)),
            _ => {}
        }
        if last.is_some() {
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
    // The estimator stops by itself after its last tick.
    procs::wait_for(&mut pipeline.estimator, tick * 10 + Duration::from_secs(2));
    let clean = pipeline.stop(tick);
    let leftovers = monitor.finish(true);
    if let Some(why) = failure {
        return Err(format!("bench ipc {wake}, {}: {why} (logs in {})", load_name(load), dir.display()).into());
    }
    if !clean {
        eprintln!("[bench ipc] warning: a process had to be killed (logs in {})", dir.display());
    }
    if !leftovers.is_empty() {
        eprintln!("[bench ipc] warning: {} iceoryx2 files of {prefix} left", leftovers.len());
    }
    let planner: PlannerReport = read_report(&report("planner"))?;
    let controller: ControllerReport = read_report(&report("controller"))?;
    let estimator: EstimatorReport = read_report(&report("estimator"))?;
    let window = |v: &[f64]| -> Vec<f64> { v.iter().skip(s.warmup).take(s.samples).copied().collect() };
    let hops = Hops {
        estimator_to_planner: Latency::of(&window(&planner.state_latency_us)),
        planner_to_controller: Latency::of(&window(&controller.command_latency_us)),
        controller_to_estimator: Latency::of(&window(&estimator.actuation_latency_us)),
        estimator_to_controller: Latency::of(&window(&controller.state_latency_us)),
    };
    let samples = window(&controller.state_to_command_us).len();
    let (Some(a), Some(b)) = (first, last) else { return Err("no measurement window".into()) };
    let wall_ns = b.at.duration_since(a.at).as_nanos().max(1) as f64;
    let counted = b.sequence.saturating_sub(a.sequence).max(1) as f64;
    let per = |i: usize| ProcessCpu {
        ipc_thread_us_per_sample: b.thread_ns[i].saturating_sub(a.thread_ns[i]) as f64 * 1e-3 / counted,
        ipc_thread_percent: 100.0 * b.thread_ns[i].saturating_sub(a.thread_ns[i]) as f64 / wall_ns,
        process_percent: 100.0 * b.process_ns[i].saturating_sub(a.process_ns[i]) as f64 / wall_ns,
    };
    let (e, p, c) = (per(0), per(1), per(2));
    let within = [hops.estimator_to_planner.p99, hops.planner_to_controller.p99, hops.controller_to_estimator.p99]
        .iter()
        .all(|p| *p <= TARGET_HOP_P99_US);
    Ok(ConfigurationResult {
        name: format!("{wake}/{}", load_name(load)),
        wake: wake.into(),
        load,
        samples,
        hops,
        state_to_command: Latency::of(&window(&controller.state_to_command_us)),
        cpu: CpuUse {
            estimator: e,
            planner: p,
            controller: c,
            ipc_threads_percent: e.ipc_thread_percent + p.ipc_thread_percent + c.ipc_thread_percent,
        },
        deadline_misses: controller.deadline_misses,
        missing_actuations: estimator.missing_actuations,
        hop_p99_within_target: within,
    })
}

fn cell(l: &Latency) -> String {
    format!("{:.0} / {:.0} / {:.0} / {:.0}", l.p50, l.p99, l.p99_9, l.max)
}

pub fn markdown(r: &IpcResult) -> String {
    let mut s = format!(
        "IPC latency [us, p50 / p99 / p99.9 / max], tick {} ms, {} samples per configuration after {} warm-up, planner answers at once (no solve), pinning {}, SCHED_FIFO {}; CPU = the IPC threads' share of one core\n\n",
        r.tick_ms, r.samples, r.warmup, r.pinning, r.rt_priority
    );
    s += "| configuration | estimator -> planner | planner -> controller | controller -> estimator | state -> command | IPC CPU est / plan / ctrl [%] | IPC CPU [us/sample] | misses | hop p99 <= 100 us |\n";
    s += "|---|---|---|---|---|---|---|---|---|\n";
    for c in &r.configurations {
        let h = &c.hops;
        s += &format!(
            "| {} | {} | {} | {} | {} | {:.1} / {:.1} / {:.1} | {:.1} | {} | {} |\n",
            c.name,
            cell(&h.estimator_to_planner),
            cell(&h.planner_to_controller),
            cell(&h.controller_to_estimator),
            cell(&c.state_to_command),
            c.cpu.estimator.ipc_thread_percent,
            c.cpu.planner.ipc_thread_percent,
            c.cpu.controller.ipc_thread_percent,
            c.cpu.estimator.ipc_thread_us_per_sample + c.cpu.planner.ipc_thread_us_per_sample + c.cpu.controller.ipc_thread_us_per_sample,
            c.deadline_misses,
            if c.hop_p99_within_target { "yes" } else { "no" }
        );
    }
    s
}

/// `planner bench ipc [flags]`.
pub fn cli(a: &super::cli::IpcArgs) -> Result<(), super::BenchError> {
    use super::BenchError;
    let d = IpcSettings::default();
    let parsed = (|| -> Result<(IpcSettings, Option<PathBuf>), String> {
        let s = IpcSettings {
            scenario: a.scenario.clone().unwrap_or(d.scenario.clone()),
            tick_ms: a.tick_ms,
            samples: a.samples,
            warmup: a.warmup,
            wakes: a.wakes.split(',').map(str::to_string).collect(),
            loads: a
                .loads
                .split(',')
                .map(|x| x.parse::<f64>().map_err(|_| format!("--loads: bad number {x:?}")))
                .collect::<Result<_, _>>()?,
            spin_us: a.spin_us,
            pinning: a.pinning.clone(),
            rt_priority: a.rt_priority,
            work_dir: a.work_dir.clone().unwrap_or(d.work_dir.clone()),
        };
        if !(s.tick_ms > 0.0) || s.samples == 0 || s.spin_us == 0 || s.wakes.is_empty() || s.loads.is_empty() {
            return Err("--tick-ms, --samples and --spin-us must be > 0; --wakes and --loads not empty".into());
        }
        if let Some(w) = s.wakes.iter().find(|w| !["event", "spin-then-block"].contains(&w.as_str())) {
            return Err(format!("--wakes: unknown {w:?} (event, spin-then-block)"));
        }
        if let Some(l) = s.loads.iter().find(|l| !(0.0..=1.0).contains(*l)) {
            return Err(format!("--loads: {l} outside [0, 1]"));
        }
        placement(&s.pinning)?;
        Ok((s, a.json.clone()))
    })();
    let (settings, json) = parsed.map_err(BenchError::Usage)?;
    super::cli::require_scenario(&settings.scenario)?;
    let result = run(&settings, true)?;
    let _ = std::fs::remove_dir_all(&settings.work_dir);
    println!("{}", markdown(&result));
    if let Some(f) = json {
        super::write_json(&f, &result)?;
    }
    Ok(())
}
