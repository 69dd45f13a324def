//! Thread scheduling: the IPC threads of the three processes run under `SCHED_FIFO` (when the
//! process may), so that a wake-up for a state, a command or a deadline preempts the solver and
//! the estimator's load at once; the solver and load threads stay under `SCHED_OTHER`. Without
//! the permission (no `CAP_SYS_NICE`) everything runs under `SCHED_OTHER` and the pipeline still
//! works, with larger latency outliers on a busy machine.

use nix::sched::{sched_getaffinity, sched_setaffinity, CpuSet};
use nix::unistd::{sysconf, Pid, SysconfVar};

/// Why a scheduling, pinning or layout request was refused.
#[derive(Debug, thiserror::Error)]
pub enum RealtimeError {
    #[error("SCHED_FIFO {priority}: {source}")]
    Priority {
        priority: i32,
        #[source]
        source: std::io::Error,
    },
    #[error("mlockall: {0}")]
    LockMemory(#[source] std::io::Error),
    #[error("CPU {0} out of range")]
    CpuOutOfRange(usize),
    #[error("sched_setaffinity {cpus:?}: {source}")]
    Affinity {
        cpus: Vec<usize>,
        #[source]
        source: std::io::Error,
    },
    #[error("--layout ipc-core needs at least 2 CPUs; this machine has 1 (use float)")]
    LayoutNeedsTwoCpus,
    #[error("--layout: expected ipc-core or float, got {0:?}")]
    UnknownLayout(String),
    #[error("{flag}: bad CPU list {list:?} (expected e.g. 0,1)")]
    BadCpuList { flag: String, list: String },
    #[error("{flag}: CPU {cpu} not available (this machine has {available})")]
    CpuNotAvailable { flag: String, cpu: usize, available: usize },
}

/// Default `SCHED_FIFO` priority of the IPC threads (1..=99; low, below kernel threads).
pub const IPC_PRIORITY: i32 = 20;

/// Puts the calling thread under `SCHED_FIFO` at `priority`; `Err` names why not.
///
/// Raw libc: nix has no `sched_setscheduler` (nor `pthread_setschedparam`). On Linux pid 0 names
/// the calling thread, not the process, which is what the IPC threads need.
pub fn raise_current_thread(priority: i32) -> Result<(), RealtimeError> {
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: pid 0 is the calling thread; `param` is a valid sched_param that outlives the call.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Ok(())
    } else {
        Err(RealtimeError::Priority { priority, source: std::io::Error::last_os_error() })
    }
}

/// Locks the process's pages, present and future, in RAM (`mlockall`).
///
/// Without swap the kernel can still drop file-backed pages, the program's own code among them,
/// when another process eats the memory; the next instruction on such a page waits for the disk,
/// at any priority. A process with a deadline toward the autopilot locks itself before it spawns
/// its threads, so their stacks are locked too. Needs `CAP_IPC_LOCK` or a large enough
/// `RLIMIT_MEMLOCK`; without either it returns the error and the caller goes on unlocked.
pub fn lock_memory() -> Result<(), RealtimeError> {
    use nix::sys::mman::{mlockall, MlockAllFlags};
    mlockall(MlockAllFlags::MCL_CURRENT | MlockAllFlags::MCL_FUTURE).map_err(|e| RealtimeError::LockMemory(e.into()))
}

/// Puts the calling thread back under `SCHED_OTHER` (threads inherit the policy of their parent).
pub fn normal_current_thread() {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: as in `raise_current_thread` (raw libc for the same reason).
    unsafe { libc::sched_setscheduler(0, libc::SCHED_OTHER, &param) };
}

/// The three processes' IPC threads, in the order a state's wake-ups should run on a shared core.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Estimator,
    Controller,
    Planner,
}

impl Role {
    pub fn name(self) -> &'static str {
        match self {
            Self::Estimator => "estimator",
            Self::Controller => "controller",
            Self::Planner => "planner",
        }
    }

    /// Offset above the base priority: planner > estimator > controller.
    ///
    /// One state wakes the planner and the controller, and iceoryx2's `notify` is one system call
    /// per listener, in the order the listeners connected. A listener above the notifier on the
    /// same core preempts it when that call returns. So the planner, whose answer is the critical
    /// path, sits above the estimator: it runs as soon as it is told, before the estimator's work
    /// after the publication. The controller sits below the estimator, so it cannot take the core
    /// before the planner is told: with the controller above the estimator, whichever of the two
    /// connected first ran first, and the planner's hop changed from one run to the next
    /// (docs/performance.md, "Priorities").
    fn offset(self) -> i32 {
        match self {
            Self::Planner => 2,
            Self::Estimator => 1,
            Self::Controller => 0,
        }
    }
}

/// `raise_current_thread` to `base` plus the role's offset unless `base` is 0; reports a failure on
/// stderr once.
pub fn apply(role: Role, base: i32) {
    if base <= 0 {
        return;
    }
    let process = role.name();
    let priority = (base + role.offset()).min(99);
    if let Err(e) = raise_current_thread(priority) {
        eprintln!("[{process}] note: SCHED_FIFO {priority} not available ({e}); running under SCHED_OTHER");
    }
}

/// `sched_setaffinity` mask of `cpus`; `Err` names a CPU outside the mask's range.
///
/// Returns the raw libc mask (a spawner passes it to `sched_setaffinity` in a `pre_exec` closure),
/// which nix's `CpuSet` does not give out, so this one builds it with libc.
pub fn cpu_set(cpus: &[usize]) -> Result<libc::cpu_set_t, RealtimeError> {
    // SAFETY: a zeroed cpu_set_t is a valid empty set.
    let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
    for &c in cpus {
        if c >= libc::CPU_SETSIZE as usize {
            return Err(RealtimeError::CpuOutOfRange(c));
        }
        // SAFETY: `c` is below CPU_SETSIZE (checked above), so the bit lies inside `set`.
        unsafe { libc::CPU_SET(c, &mut set) };
    }
    Ok(set)
}

/// nix's mask of `cpus`; `Err` names a CPU outside the mask's range (as [`cpu_set`] does).
fn nix_cpu_set(cpus: &[usize]) -> Result<CpuSet, RealtimeError> {
    let mut set = CpuSet::new();
    for &c in cpus {
        set.set(c).map_err(|_| RealtimeError::CpuOutOfRange(c))?;
    }
    Ok(set)
}

/// Pins the calling thread (not the process) to `cpus`; threads it creates afterwards inherit
/// the mask. An empty list leaves it as it is.
pub fn pin_current_thread(cpus: &[usize]) -> Result<(), RealtimeError> {
    if cpus.is_empty() {
        return Ok(());
    }
    let set = nix_cpu_set(cpus)?;
    // Pid 0 is the calling thread.
    sched_setaffinity(Pid::from_raw(0), &set).map_err(|e| RealtimeError::Affinity { cpus: cpus.to_vec(), source: std::io::Error::from(e) })
}

/// Online CPUs outside the calling thread's affinity mask (empty when it may run anywhere).
///
/// Housekeeping threads (the flight-log writer) move there. On a kernel without kernel preemption
/// (this machine's boots with `Dynamic Preempt: none`), a `SCHED_OTHER` thread inside a `write(2)`
/// on the IPC core holds off a `SCHED_FIFO` wake-up there until the system call returns.
pub fn cpus_outside_current_mask() -> Vec<usize> {
    let Ok(set) = sched_getaffinity(Pid::from_raw(0)) else {
        return vec![];
    };
    (0..cpu_count().min(CpuSet::count())).filter(|&c| !set.is_set(c).unwrap_or(true)).collect()
}

/// Online CPUs of the machine (not of the calling thread's mask: a process started on the IPC
/// core still places its solver on the others).
pub fn cpu_count() -> usize {
    match sysconf(SysconfVar::_NPROCESSORS_ONLN) {
        Ok(Some(n)) if n >= 1 => n as usize,
        _ => 1,
    }
}

/// Where the pipeline's threads run (`--layout`).
///
/// On the two-core target the default is [`Layout::IpcCore`]: every hop of a tick (state ->
/// planner and controller, command -> controller, actuation -> estimator) is then a wake-up on
/// the core the sender is running on, several times cheaper than waking a halted core from the
/// other (`bench ipc --pinning split`; figures in docs/performance.md, "Where the processes
/// run"). The solver, the only thread with long bursts of work, gets the other core
/// to itself; the IPC threads are `SCHED_FIFO`, so the estimator's own work on their core waits
/// for them, not the other way round.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// The three processes (and the launcher) on the last CPU; the planner's solver thread on
    /// the others.
    IpcCore,
    /// No pinning: the kernel places every thread.
    Float,
}

impl Layout {
    /// `ipc-core` on two or more CPUs, otherwise `float`.
    pub fn for_this_machine() -> Self {
        if cpu_count() >= 2 {
            Self::IpcCore
        } else {
            Self::Float
        }
    }

    pub fn parse(s: &str) -> Result<Self, RealtimeError> {
        match s {
            "ipc-core" if cpu_count() >= 2 => Ok(Self::IpcCore),
            "ipc-core" => Err(RealtimeError::LayoutNeedsTwoCpus),
            "float" => Ok(Self::Float),
            other => Err(RealtimeError::UnknownLayout(other.to_string())),
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Self::IpcCore => "ipc-core",
            Self::Float => "float",
        }
    }

    /// CPUs of the three processes' threads other than the solver (empty: unpinned).
    pub fn process_cpus(self) -> Vec<usize> {
        match self {
            Self::IpcCore => vec![cpu_count() - 1],
            Self::Float => vec![],
        }
    }

    /// CPUs of the planner's solver thread (empty: unpinned).
    pub fn solver_cpus(self) -> Vec<usize> {
        match self {
            Self::IpcCore => (0..cpu_count() - 1).collect(),
            Self::Float => vec![],
        }
    }
}

/// `"0,1"` for `--solver-cpus` and similar flags.
pub fn cpu_list_arg(cpus: &[usize]) -> String {
    cpus.iter().map(usize::to_string).collect::<Vec<_>>().join(",")
}

/// Parses `"0,1"` (as written by [`cpu_list_arg`]; `""`: no pinning); `flag` names the option in
/// errors.
pub fn parse_cpu_list(flag: &str, list: &str) -> Result<Vec<usize>, RealtimeError> {
    if list.trim().is_empty() {
        return Ok(vec![]);
    }
    let cpus = list
        .split(',')
        .map(|c| c.trim().parse::<usize>().map_err(|_| RealtimeError::BadCpuList { flag: flag.to_string(), list: list.to_string() }))
        .collect::<Result<Vec<_>, _>>()?;
    if let Some(c) = cpus.iter().find(|c| **c >= cpu_count()) {
        return Err(RealtimeError::CpuNotAvailable { flag: flag.to_string(), cpu: *c, available: cpu_count() });
    }
    Ok(cpus)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_masks_refuse_cpus_outside_the_set() {
        let past = libc::CPU_SETSIZE as usize;
        assert!(matches!(cpu_set(&[past]), Err(RealtimeError::CpuOutOfRange(c)) if c == past));
        assert!(matches!(pin_current_thread(&[past]), Err(RealtimeError::CpuOutOfRange(c)) if c == past));
        assert_eq!(pin_current_thread(&[past]).unwrap_err().to_string(), format!("CPU {past} out of range"));
        assert!(cpu_set(&[0, past - 1]).is_ok());
        assert!(pin_current_thread(&[]).is_ok());
    }

    #[test]
    fn a_pinned_thread_sees_the_other_cpus_outside_its_mask() {
        let n = cpu_count();
        assert!(n >= std::thread::available_parallelism().map_or(1, |p| p.get()));
        // A thread of its own, so the test harness's threads keep their mask.
        let (outside_before, outside_after) = std::thread::spawn(|| {
            let before = cpus_outside_current_mask();
            pin_current_thread(&[0]).unwrap();
            (before, cpus_outside_current_mask())
        })
        .join()
        .unwrap();
        assert!(outside_before.iter().all(|&c| c < n));
        assert_eq!(outside_after, (1..n).collect::<Vec<_>>());
    }

    #[test]
    fn sched_fifo_is_granted_or_refused_with_a_reason() {
        std::thread::spawn(|| match raise_current_thread(1) {
            Ok(()) => normal_current_thread(),
            Err(e) => assert!(matches!(e, RealtimeError::Priority { priority: 1, .. }), "{e}"),
        })
        .join()
        .unwrap();
    }
}
