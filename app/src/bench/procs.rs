//! The three pipeline processes run by a benchmark (`bench ipc`, `bench soak`): spawned pinned to
//! CPUs, watched through a command monitor, sampled in `/proc`, stopped cleanly.

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use interfaces::services::{self, Receiver};
use interfaces::CommandSample;

/// The directory of the running `planner` binary (the stubs are built next to it).
pub fn bin_dir() -> Result<PathBuf, String> {
    let exe = std::env::current_exe().map_err(|e| format!("current_exe: {e}"))?;
    let dir = exe.parent().ok_or("no binary directory")?.to_path_buf();
    for bin in ["estimator_stub", "controller_stub"] {
        if !dir.join(bin).exists() {
            return Err(format!("{} missing: build with cargo build --release --workspace", dir.join(bin).display()));
        }
    }
    Ok(dir)
}

pub use runtime::realtime::cpu_count;

/// Starts `program args`, pinned to `cpus` (empty: unpinned) before it runs a single instruction of
/// its own, so every thread it creates inherits the mask; stderr goes to `log`.
pub fn spawn(program: &Path, args: &[String], cpus: &[usize], log: &Path) -> Result<Child, String> {
    let log_file = std::fs::File::create(log).map_err(|e| format!("{}: {e}", log.display()))?;
    let mut cmd = Command::new(program);
    cmd.args(args).stdout(Stdio::null()).stderr(log_file);
    if !cpus.is_empty() {
        let set = runtime::realtime::cpu_set(cpus).map_err(|e| e.to_string())?;
        // SAFETY: the closure only calls sched_setaffinity (async-signal-safe) in the child.
        unsafe {
            cmd.pre_exec(move || {
                if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
    }
    cmd.spawn().map_err(|e| format!("cannot start {}: {e}", program.display()))
}

/// CPU time of a process's main thread (the IPC thread in all three processes) [ns], from
/// `/proc/<pid>/task/<pid>/schedstat` (nanosecond accounting, unlike the tick-based `stat`).
pub(crate) fn main_thread_cpu_ns(pid: u32) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/schedstat")).ok()?;
    text.split_whitespace().next()?.parse().ok()
}

/// utime + stime of the whole process (every thread) [ns], from `/proc/<pid>/stat`.
pub(crate) fn process_cpu_ns(pid: u32) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = &text[text.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: u64 = f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?;
    // SAFETY: sysconf with a valid name.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) }.max(1) as u64;
    Some(ticks * 1_000_000_000 / hz)
}

/// `VmRSS` of a process [KiB], from `/proc/<pid>/status`.
pub fn vm_rss_kib(pid: u32) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = text.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// SIGTERM, then SIGKILL after `grace`; true when it exited by itself in time.
pub fn stop(child: &mut Child, grace: Duration) -> bool {
    runtime::process::stop_child("benchmark child", child, grace)
}

/// Waits up to `limit` for `child` to exit.
pub fn wait_for(child: &mut Child, limit: Duration) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if let Ok(Some(_)) = child.try_wait() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    false
}

/// The benchmark's own view of a run: a command subscriber, drained by polling (it is not on the
/// latency path), that tracks the newest state answered.
pub(crate) struct Monitor {
    pub prefix: String,
    // Field order = drop order: ports before the node.
    commands: Receiver<CommandSample>,
    _node: Node<ipc::Service>,
    pub newest_state: Option<u64>,
}

impl Monitor {
    /// Creates the run's first node (it also removes what dead processes of this prefix left).
    pub fn new(prefix: &str) -> Result<Self, String> {
        let node = services::create_node("bench", prefix).map_err(|e| e.to_string())?;
        let topic = services::command(&node).map_err(|e| e.to_string())?;
        if topic.publisher_count() > 0 {
            return Err(format!("iceoryx2 prefix {prefix} is in use by a live run"));
        }
        let commands = topic.receiver().map_err(|e| e.to_string())?;
        Ok(Self { prefix: prefix.into(), commands, _node: node, newest_state: None })
    }

    /// Drains the commands published since the last call; returns the newest state answered.
    pub fn poll(&mut self) -> Option<u64> {
        let mut newest = self.newest_state;
        let _ = self.commands.drain(|c| newest = Some(newest.map_or(c.state_sequence, |n| n.max(c.state_sequence))));
        self.newest_state = newest;
        newest
    }

    /// Drops the monitor's ports and node, removes the prefix's last file and lists what is left.
    pub fn finish(self, children_exited: bool) -> Vec<PathBuf> {
        let prefix = self.prefix.clone();
        drop(self);
        if children_exited {
            // SAFETY: every process of this prefix (the benchmark's children) has exited and the
            // monitor's node is dropped.
            let _ = unsafe { services::remove_domain_segment(&prefix) };
        }
        services::leftover_files(&prefix)
    }
}

/// The pipeline's three processes of one benchmark run.
pub(crate) struct Pipeline {
    pub planner: Child,
    pub controller: Child,
    pub estimator: Child,
}

impl Pipeline {
    /// Ends the estimator first (no new states), gives the last state a moment to be answered,
    /// then signals the planner and the controller together, and only then waits for all three:
    /// on a shared core a `SCHED_FIFO` process that busy-waits keeps a same-priority peer from
    /// ever running its exit, so no process is waited for long before every one is told. True
    /// when all three exited by themselves.
    pub fn stop(&mut self, tick: Duration) -> bool {
        let signal = |c: &Child| {
            // SAFETY: kill(2) on a child we started and have not reaped.
            unsafe { libc::kill(c.id() as i32, libc::SIGTERM) };
        };
        signal(&self.estimator);
        wait_for(&mut self.estimator, Duration::from_secs(2));
        std::thread::sleep(tick.max(Duration::from_millis(20)));
        signal(&self.controller);
        signal(&self.planner);
        let mut clean = true;
        for c in [&mut self.controller, &mut self.planner, &mut self.estimator] {
            if !wait_for(c, Duration::from_secs(5)) {
                clean = false;
                let _ = c.kill();
                wait_for(c, Duration::from_secs(5));
            }
        }
        clean
    }

    /// The first process that exited, if any.
    pub fn exited(&mut self) -> Option<String> {
        for (name, c) in [("planner", &mut self.planner), ("controller", &mut self.controller), ("estimator", &mut self.estimator)] {
            if let Ok(Some(status)) = c.try_wait() {
                return Some(format!("{name} exited ({status})"));
            }
        }
        None
    }

    pub fn pids(&self) -> [u32; 3] {
        [self.estimator.id(), self.planner.id(), self.controller.id()]
    }
}
