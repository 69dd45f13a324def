//! [`ProcessSet`]: starts the pipeline's processes, restarts what crashes by a [`RestartPolicy`],
//! and stops them all (SIGTERM, then SIGKILL after a grace period) in reverse start order.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::{Child, Command};
use std::time::{Duration, Instant};

/// One process: a name for messages, the program and its arguments.
#[derive(Clone, Debug)]
pub struct ProcessSpec {
    pub name: String,
    pub program: PathBuf,
    pub argv: Vec<String>,
    /// Restarted by the policy when it fails. A vehicle link is not: after the PX4 bridge dies the
    /// autopilot's own failsafe holds, and taking OFFBOARD back is the operator's decision.
    pub restartable: bool,
    /// Started in a process group of its own, so that the terminal's Ctrl-C (sent to the
    /// launcher's foreground group) does not reach it: the stand-in of a system outside the
    /// launcher's authority (`mock_px4`, a vehicle), which the launcher stops itself, last.
    pub own_process_group: bool,
}

impl ProcessSpec {
    /// A restartable process started with `args` (its typed command line).
    pub fn new(name: &str, program: PathBuf, args: &impl crate::cli::ProcessArgs) -> Self {
        ProcessSpec { name: name.into(), program, argv: args.to_argv(), restartable: true, own_process_group: false }
    }
}

/// What to do when a process exits before it is stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RestartPolicy {
    /// Any exit before the stop ends the run.
    Never,
    /// A process that fails (non-zero status or a signal) is started again after `backoff`, at most
    /// `max_restarts` times within `window`; one more failure within the window ends the run. A
    /// process that exits with status 0 on its own is not restarted.
    OnFailure { max_restarts: u32, window: Duration, backoff: Duration },
}

impl RestartPolicy {
    /// The default: 3 restarts within 60 s, 0.5 s apart.
    pub fn on_failure() -> Self {
        RestartPolicy::OnFailure { max_restarts: 3, window: Duration::from_secs(60), backoff: Duration::from_millis(500) }
    }

    pub fn parse(text: &str) -> Result<Self, SupervisorError> {
        match text {
            "never" => Ok(RestartPolicy::Never),
            "on-failure" => Ok(Self::on_failure()),
            other => Err(SupervisorError::UnknownPolicy(other.to_string())),
        }
    }
}

/// Why the supervisor could not do what it was asked.
#[derive(Debug, thiserror::Error)]
pub enum SupervisorError {
    #[error("--restart: expected on-failure or never, got {0:?}")]
    UnknownPolicy(String),
    #[error("cannot start {name} ({program}): {source}")]
    Spawn {
        name: String,
        program: String,
        #[source]
        source: std::io::Error,
    },
}

/// What [`ProcessSet::poll`] saw.
#[derive(Clone, Debug, PartialEq)]
pub enum ProcessEvent {
    /// The process failed and will be started again after the backoff.
    Restarting { name: String, status: String },
    /// The process was started again.
    Restarted { name: String },
    /// The process exited and is not restarted (the run should end).
    Exited { name: String, status: String },
}

struct Supervised {
    spec: ProcessSpec,
    child: Option<Child>,
    /// Restart times within the policy's window.
    restarts: Vec<Instant>,
    total_restarts: u32,
    /// A restart is due at this time.
    restart_at: Option<Instant>,
}

pub struct ProcessSet {
    procs: Vec<Supervised>,
    policy: RestartPolicy,
}

impl ProcessSet {
    /// Starts `specs` in order; on a failure to start, the ones already started are stopped.
    pub fn start(specs: Vec<ProcessSpec>, policy: RestartPolicy) -> Result<Self, SupervisorError> {
        let mut set = ProcessSet { procs: Vec::new(), policy };
        for spec in specs {
            match spawn(&spec) {
                Ok(child) => {
                    set.procs.push(Supervised { spec, child: Some(child), restarts: Vec::new(), total_restarts: 0, restart_at: None })
                }
                Err(e) => {
                    set.stop_all(Duration::from_secs(2));
                    return Err(e);
                }
            }
        }
        Ok(set)
    }

    /// Reaps exited processes and restarts them by the policy; returns what happened.
    pub fn poll(&mut self) -> Vec<ProcessEvent> {
        let mut events = Vec::new();
        let now = Instant::now();
        for p in &mut self.procs {
            if let Some(at) = p.restart_at {
                if now >= at {
                    p.restart_at = None;
                    match spawn(&p.spec) {
                        Ok(child) => {
                            p.child = Some(child);
                            p.restarts.push(now);
                            p.total_restarts += 1;
                            events.push(ProcessEvent::Restarted { name: p.spec.name.clone() });
                        }
                        Err(e) => events.push(ProcessEvent::Exited { name: p.spec.name.clone(), status: e.to_string() }),
                    }
                }
                continue;
            }
            let Some(child) = p.child.as_mut() else { continue };
            let Ok(Some(status)) = child.try_wait() else { continue };
            p.child = None;
            let text = status.to_string();
            match self.policy {
                RestartPolicy::OnFailure { max_restarts, window, backoff } if !status.success() && p.spec.restartable => {
                    p.restarts.retain(|t| now.duration_since(*t) < window);
                    if (p.restarts.len() as u32) < max_restarts {
                        p.restart_at = Some(now + backoff);
                        events.push(ProcessEvent::Restarting { name: p.spec.name.clone(), status: text });
                    } else {
                        events.push(ProcessEvent::Exited {
                            name: p.spec.name.clone(),
                            status: format!("{text}, after {max_restarts} restarts within {window:?}"),
                        });
                    }
                }
                _ => events.push(ProcessEvent::Exited { name: p.spec.name.clone(), status: text }),
            }
        }
        events
    }

    /// Restarts per process.
    pub fn restarts(&self) -> BTreeMap<String, u32> {
        self.procs.iter().map(|p| (p.spec.name.clone(), p.total_restarts)).collect()
    }

    /// The pid of a running process.
    pub fn pid(&self, name: &str) -> Option<u32> {
        self.procs.iter().find(|p| p.spec.name == name)?.child.as_ref().map(Child::id)
    }

    /// Waits up to `timeout` for a process to exit by itself (a bridge handing the vehicle back);
    /// `true` once it has (or was not running).
    pub fn wait_exit(&mut self, name: &str, timeout: Duration) -> bool {
        let Some(p) = self.procs.iter_mut().find(|p| p.spec.name == name) else { return true };
        p.restart_at = None;
        let t0 = Instant::now();
        loop {
            match p.child.as_mut().map(|c| c.try_wait()) {
                None | Some(Ok(Some(_))) | Some(Err(_)) => {
                    p.child = None;
                    return true;
                }
                Some(Ok(None)) if t0.elapsed() >= timeout => return false,
                Some(Ok(None)) => std::thread::sleep(Duration::from_millis(20)),
            }
        }
    }

    /// Stops one process (SIGTERM, then SIGKILL after `grace`); `false` if it had to be killed.
    pub fn stop(&mut self, name: &str, grace: Duration) -> bool {
        let Some(p) = self.procs.iter_mut().find(|p| p.spec.name == name) else { return true };
        p.restart_at = None;
        match p.child.take() {
            Some(mut child) => stop_child(&p.spec.name, &mut child, grace),
            None => true,
        }
    }

    /// Stops every process, the last started first.
    pub fn stop_all(&mut self, grace: Duration) {
        let names: Vec<String> = self.procs.iter().rev().map(|p| p.spec.name.clone()).collect();
        for n in names {
            self.stop(&n, grace);
        }
    }

    /// Every process has exited (after [`Self::stop_all`]).
    pub fn all_exited(&self) -> bool {
        self.procs.iter().all(|p| p.child.is_none())
    }
}

impl Drop for ProcessSet {
    fn drop(&mut self) {
        self.stop_all(Duration::from_secs(2));
    }
}

fn spawn(spec: &ProcessSpec) -> Result<Child, SupervisorError> {
    let mut cmd = Command::new(&spec.program);
    cmd.args(&spec.argv);
    if spec.own_process_group {
        use std::os::unix::process::CommandExt as _;
        cmd.process_group(0);
    }
    cmd.spawn().map_err(|source| SupervisorError::Spawn { name: spec.name.clone(), program: spec.program.display().to_string(), source })
}

/// SIGTERM, then SIGKILL after `grace`; returns whether it exited by itself.
pub fn stop_child(name: &str, child: &mut Child, grace: Duration) -> bool {
    if let Ok(Some(_)) = child.try_wait() {
        return true;
    }
    // SAFETY: kill(2) on the pid of a child we spawned and have not reaped.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGTERM);
    }
    let t0 = Instant::now();
    while t0.elapsed() < grace {
        if let Ok(Some(_)) = child.try_wait() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    eprintln!("[launch] {name} did not stop within {grace:?}: killed");
    let _ = child.kill();
    let _ = child.wait();
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sh(name: &str, script: &str) -> ProcessSpec {
        ProcessSpec {
            name: name.into(),
            program: "/bin/sh".into(),
            argv: vec!["-c".into(), script.into()],
            restartable: true,
            own_process_group: false,
        }
    }

    fn poll_until(set: &mut ProcessSet, want: usize) -> Vec<ProcessEvent> {
        let mut seen = Vec::new();
        let t0 = Instant::now();
        while seen.len() < want && t0.elapsed() < Duration::from_secs(10) {
            seen.extend(set.poll());
            std::thread::sleep(Duration::from_millis(5));
        }
        seen
    }

    #[test]
    fn a_failing_process_is_restarted_up_to_the_limit_then_reported() {
        let policy = RestartPolicy::OnFailure { max_restarts: 2, window: Duration::from_secs(60), backoff: Duration::from_millis(10) };
        let mut set = ProcessSet::start(vec![sh("crash", "exit 3"), sh("calm", "sleep 30")], policy).unwrap();
        let events = poll_until(&mut set, 5);
        let names: Vec<&str> = events
            .iter()
            .map(|e| match e {
                ProcessEvent::Restarting { .. } => "restarting",
                ProcessEvent::Restarted { .. } => "restarted",
                ProcessEvent::Exited { .. } => "exited",
            })
            .collect();
        assert_eq!(names, ["restarting", "restarted", "restarting", "restarted", "exited"], "{events:?}");
        assert!(matches!(&events[4], ProcessEvent::Exited { name, status } if name == "crash" && status.contains("after 2 restarts")));
        assert_eq!(set.restarts()["crash"], 2);
        assert_eq!(set.restarts()["calm"], 0);
        assert!(set.pid("calm").is_some());
        set.stop_all(Duration::from_secs(2));
        assert!(set.all_exited());
    }

    #[test]
    fn wait_exit_waits_for_a_process_to_end_by_itself_and_no_longer() {
        let mut set = ProcessSet::start(vec![sh("quick", "sleep 0.2"), sh("slow", "sleep 30")], RestartPolicy::Never).unwrap();
        assert!(set.wait_exit("quick", Duration::from_secs(5)));
        let t0 = Instant::now();
        assert!(!set.wait_exit("slow", Duration::from_millis(300)));
        assert!(t0.elapsed() >= Duration::from_millis(300));
        assert!(set.pid("slow").is_some(), "still running: wait_exit sends no signal");
        set.stop_all(Duration::from_secs(2));
        assert!(set.all_exited());
    }

    #[test]
    fn a_clean_exit_or_the_never_policy_is_not_restarted() {
        let mut set = ProcessSet::start(vec![sh("done", "exit 0")], RestartPolicy::on_failure()).unwrap();
        assert_eq!(poll_until(&mut set, 1), vec![ProcessEvent::Exited { name: "done".into(), status: "exit status: 0".into() }]);
        let mut set = ProcessSet::start(vec![sh("crash", "exit 1")], RestartPolicy::Never).unwrap();
        assert_eq!(poll_until(&mut set, 1), vec![ProcessEvent::Exited { name: "crash".into(), status: "exit status: 1".into() }]);
        assert_eq!(set.restarts()["crash"], 0);
        let link = ProcessSpec { restartable: false, ..sh("link", "exit 1") };
        let mut set = ProcessSet::start(vec![link], RestartPolicy::on_failure()).unwrap();
        assert_eq!(poll_until(&mut set, 1), vec![ProcessEvent::Exited { name: "link".into(), status: "exit status: 1".into() }]);
    }
}
