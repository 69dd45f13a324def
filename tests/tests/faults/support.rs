//! What every fault test shares: the run of one test's processes, and small readers of its reports.

use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use app::cli::NodeArgs;
use interfaces::services;
use runtime::cli::{ControllerArgs, EstimatorArgs, ProcessArgs};
use serde_json::Value;
use tests::{bin_dir, repo_root};

pub(crate) const SCENARIO: &str = "scenarios/paper-fig5.toml";

/// The processes of one test: one iceoryx2 prefix, one output directory, one process group.
/// A watchdog kills the group after `limit`; dropping the run kills what is still running.
pub(crate) struct Run {
    pub(crate) name: String,
    pub(crate) prefix: String,
    pub(crate) out: PathBuf,
    pub(crate) tick_ms: u64,
    pub(crate) pgid: Arc<AtomicI32>,
    pub(crate) children: Vec<(String, Child)>,
    pub(crate) done: Arc<AtomicBool>,
    pub(crate) fired: Arc<AtomicBool>,
}

impl Run {
    pub(crate) fn new(name: &str, tick_ms: u64, limit: Duration) -> Self {
        let prefix = format!("sarfault_{name}_{}_", std::process::id());
        let out = std::env::temp_dir().join(format!("sar-fault-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        std::fs::create_dir_all(&out).expect("output directory");
        let (pgid, done, fired) = (Arc::new(AtomicI32::new(0)), Arc::new(AtomicBool::new(false)), Arc::new(AtomicBool::new(false)));
        let (g, d, f) = (pgid.clone(), done.clone(), fired.clone());
        std::thread::spawn(move || {
            let t0 = Instant::now();
            while !d.load(Ordering::Relaxed) {
                if t0.elapsed() > limit {
                    let pg = g.load(Ordering::Relaxed);
                    if pg > 0 {
                        // SAFETY: kill(2) on the process group of the processes this test started.
                        unsafe { libc::kill(-pg, libc::SIGKILL) };
                    }
                    f.store(true, Ordering::Relaxed);
                    return;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
        });
        Self { name: name.into(), prefix, out, tick_ms, pgid, children: Vec::new(), done, fired }
    }

    pub(crate) fn path(&self, file: &str) -> PathBuf {
        self.out.join(file)
    }

    /// Starts `what` ("planner", "controller", "estimator") with the run's settings; `report` is
    /// its report file name, `extra` more flags.
    pub(crate) fn start(&mut self, what: &str, report: &str, extra: &[&str]) {
        // The command line from the process's typed arguments, as the launcher writes it.
        let (scenario, tick, report) = (PathBuf::from(SCENARIO), self.tick_ms as f64, Some(self.path(report)));
        let (program, argv) = match what {
            "planner" => {
                (bin_dir().join("planner"), NodeArgs { rt_priority: 0, report, ..NodeArgs::new(scenario, &self.prefix, tick) }.to_argv())
            }
            "controller" => (
                bin_dir().join("controller_stub"),
                ControllerArgs { rt_priority: 0, report, ..ControllerArgs::new(scenario, &self.prefix, tick) }.to_argv(),
            ),
            "estimator" => (
                bin_dir().join("estimator_stub"),
                EstimatorArgs { rt_priority: 0, report, ..EstimatorArgs::new(scenario, &self.prefix, tick) }.to_argv(),
            ),
            other => panic!("unknown process {other}"),
        };
        let log = std::fs::OpenOptions::new().create(true).append(true).open(self.path("processes.log")).expect("log file");
        let mut cmd = Command::new(program);
        cmd.current_dir(repo_root())
            .args(argv)
            .args(extra)
            .stdout(Stdio::null())
            .stderr(log)
            .process_group(self.pgid.load(Ordering::Relaxed));
        let child = cmd.spawn().unwrap_or_else(|e| panic!("start {what}: {e}"));
        if self.pgid.load(Ordering::Relaxed) == 0 {
            self.pgid.store(child.id() as i32, Ordering::Relaxed);
        }
        self.children.push((what.into(), child));
    }

    pub(crate) fn child(&mut self, what: &str) -> &mut Child {
        let (_, c) = self.children.iter_mut().rev().find(|(n, _)| n == what).unwrap_or_else(|| panic!("no {what}"));
        c
    }

    pub(crate) fn alive(&mut self, what: &str) -> bool {
        matches!(self.child(what).try_wait(), Ok(None))
    }

    /// `kill -9`: no chance to clean up or write a report.
    pub(crate) fn kill9(&mut self, what: &str) {
        let c = self.child(what);
        let _ = c.kill();
        let _ = c.wait();
    }

    /// SIGTERM to every running process, waiting for each to exit: the estimator first (no new
    /// states), then the controller, then the planner (so neither counts the others' stop as an
    /// outage of what it consumes), whatever order they were started or restarted in.
    pub(crate) fn stop_all(&mut self) -> Vec<(String, ExitStatus)> {
        let rank = |name: &str| ["estimator", "controller", "planner"].iter().position(|n| *n == name).unwrap_or(3);
        let mut order: Vec<usize> = (0..self.children.len()).collect();
        order.sort_by_key(|&i| rank(&self.children[i].0));
        let mut out = Vec::new();
        for i in order {
            let (name, c) = &mut self.children[i];
            if let Ok(None) = c.try_wait() {
                // SAFETY: kill(2) on a child this test started and has not reaped.
                unsafe { libc::kill(c.id() as i32, libc::SIGTERM) };
                let status = c.wait().expect("wait");
                out.push((name.clone(), status));
            }
        }
        out
    }

    pub(crate) fn log(&self) -> String {
        std::fs::read_to_string(self.path("processes.log")).unwrap_or_default()
    }

    pub(crate) fn report(&self, file: &str) -> Value {
        let text = std::fs::read_to_string(self.path(file)).unwrap_or_else(|e| panic!("{file}: {e}\n{}", self.log()));
        serde_json::from_str(&text).expect("report parses")
    }

    /// Stops everything, removes the prefix's last segment and checks that nothing is left.
    pub(crate) fn finish(&mut self) {
        for (name, status) in self.stop_all() {
            assert!(status.success(), "{} {name} exit: {status}\n{}", self.name, self.log());
        }
        assert!(!self.fired.load(Ordering::Relaxed), "watchdog fired: the test hung\n{}", self.log());
        // SAFETY: no process of this prefix runs any more.
        unsafe { services::remove_domain_segment(&self.prefix) }.expect("remove the domain segment");
        let left = services::leftover_files(&self.prefix);
        assert!(left.is_empty(), "iceoryx2 files of {} left behind: {left:?}", self.prefix);
    }
}

impl Drop for Run {
    fn drop(&mut self) {
        for (_, c) in self.children.iter_mut() {
            if let Ok(None) = c.try_wait() {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
        self.done.store(true, Ordering::Relaxed);
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.out);
        }
    }
}

pub(crate) fn u(v: &Value, path: &[&str]) -> u64 {
    let mut x = v;
    for k in path {
        x = &x[*k];
    }
    x.as_u64().unwrap_or_else(|| panic!("{path:?} not an integer in {v:#}"))
}

/// Waits until `cond` holds, polling every 20 ms; fails the test after `limit`.
pub(crate) fn wait_for(what: &str, limit: Duration, mut cond: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !cond() {
        assert!(t0.elapsed() < limit, "timed out after {limit:?} waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

pub(crate) fn empty(v: &Value) -> bool {
    v.as_object().is_none_or(|m| m.is_empty())
}
