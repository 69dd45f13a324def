//! The planner node's solver thread: runs the mission's [`Job`]s on a [`Worker`] (P1, model
//! builds, P2 solves) and returns the [`Outcome`]s as plain data over crossbeam channels (iceoryx2
//! ports stay on the IPC thread), then wakes the IPC thread through [`WakeSender`].

use std::thread::JoinHandle;

use crossbeam::channel::{Receiver, Sender};

use planner::mission::{Job, Outcome, Worker};
use runtime::wake::WakeSender;

pub fn spawn(
    mut worker: Worker,
    cpus: Vec<usize>,
    jobs: Receiver<Job>,
    outcomes: Sender<Outcome>,
    mut wake: WakeSender,
) -> std::io::Result<JoinHandle<()>> {
    std::thread::Builder::new().name("solver".into()).spawn(move || {
        block_termination_signals();
        runtime::realtime::normal_current_thread();
        if let Err(e) = runtime::realtime::pin_current_thread(&cpus) {
            eprintln!("[planner] note: solver thread not moved to CPUs {cpus:?} ({e}); it shares the IPC thread's");
        }
        while let Ok(job) = jobs.recv() {
            let Some(outcome) = worker.run(job) else { break };
            if outcomes.send(outcome).is_err() {
                break;
            }
            wake.wake();
        }
    })
}

/// SIGINT / SIGTERM go to the IPC thread, whose WaitSet turns them into a clean stop.
fn block_termination_signals() {
    // SAFETY: plain libc calls on a local, initialised signal set.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
    }
}
