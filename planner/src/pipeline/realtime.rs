//! Thread scheduling: the IPC threads of the three processes run under `SCHED_FIFO` (when the
//! process may), so that a wake-up for a state, a command or a deadline preempts the solver and
//! the estimator's load at once; the solver and load threads stay under `SCHED_OTHER`. Without
//! the permission (no `CAP_SYS_NICE`) everything runs under `SCHED_OTHER` and the pipeline still
//! works, with larger latency outliers on a busy machine.

/// Default `SCHED_FIFO` priority of the IPC threads (1..=99; low, below kernel threads).
pub const IPC_PRIORITY: i32 = 20;

/// Puts the calling thread under `SCHED_FIFO` at `priority`; `Err` names why not.
pub fn raise_current_thread(priority: i32) -> Result<(), String> {
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: pid 0 is the calling thread; `param` is a valid sched_param.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error().to_string())
    }
}

/// Puts the calling thread back under `SCHED_OTHER` (threads inherit the policy of their parent).
pub fn normal_current_thread() {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: as above.
    unsafe { libc::sched_setscheduler(0, libc::SCHED_OTHER, &param) };
}

/// `raise_current_thread` unless `priority` is 0; reports the outcome on stderr once.
pub fn apply(process: &str, priority: i32) {
    if priority <= 0 {
        return;
    }
    if let Err(e) = raise_current_thread(priority) {
        eprintln!("[{process}] note: SCHED_FIFO {priority} not available ({e}); running under SCHED_OTHER");
    }
}
