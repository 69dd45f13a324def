//! `SCHED_FIFO` for the bridge's threads, as the pipeline's IPC threads have (docs/interfaces.md):
//! the bridge takes the estimator's slot, base + 1 (21 by default), below the planner's (22), so
//! the setpoint stream, the vehicle's states and the commands are not delayed by other work.

/// Puts the calling thread under `SCHED_FIFO` at `base + 1`; `base <= 0` leaves it alone. Without
/// the permission it says so once per thread and goes on under `SCHED_OTHER`.
pub fn raise(thread: &str, base: i32) {
    if base <= 0 {
        return;
    }
    let priority = (base + 1).min(99);
    let param = libc::sched_param { sched_priority: priority };
    // SAFETY: pid 0 is the calling thread; `param` is a valid sched_param.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } != 0 {
        eprintln!("[px4_bridge] note: {thread}: SCHED_FIFO {priority} not available ({}); SCHED_OTHER", std::io::Error::last_os_error());
    }
}
