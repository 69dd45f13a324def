//! How an IPC thread waits for its next sample (`--wake`, the same in all three processes).
//!
//! - [`WakeMode::Event`] (default): block on the `WaitSet` until a listener, the solver's wake-up
//!   or the timeout fires. No CPU is spent waiting; the cross-process wake-up costs a few tens of
//!   microseconds (futex/eventfd wake, scheduler, context switch).
//! - [`WakeMode::SpinThenBlock`]: each process knows when its next sample is due from the tick
//!   schedule (the planner and the controller expect state `k + 1` at `T_k + tick`; the
//!   controller and the estimator expect the answer right after the state). It blocks on the
//!   `WaitSet` until `window` before that time (a `timerfd`, nanosecond precision, attached to
//!   the same `WaitSet`, since the `WaitSet`'s own timeout is rounded up to whole milliseconds),
//!   then polls the subscriber until the sample is there or `window` after the expected time,
//!   then blocks again. It trades up to `2 * window` of CPU per expected sample for a wake-up
//!   without the scheduler in the path. The poll loop yields (`sched_yield`) each turn so that a
//!   `SCHED_FIFO` peer of the same priority on the same core (the sender) still runs.
//!
//! `planner bench ipc` compares the two (latency against CPU).

use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::time::Duration;

use iceoryx2::prelude::*;
use iceoryx2::waitset::{WaitSetGuard, WaitSetRunError, WaitSetRunResult};
use interfaces::monotonic_ns;

/// Why the wait's timer could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum WaitError {
    #[error("timerfd_create: {0}")]
    TimerCreate(#[source] std::io::Error),
    #[error("timerfd rejected by iceoryx2")]
    TimerRejected,
    /// iceoryx2's attach error, as its Debug text (its type differs between attach calls).
    #[error("attach {what}: {detail}")]
    Attach { what: &'static str, detail: String },
}

/// Default spin window on each side of the expected time [us].
pub const DEFAULT_SPIN_US: u64 = 200;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WakeMode {
    /// Block on the `WaitSet` (event wake-ups only).
    Event,
    /// Block until `window_ns` before the expected sample, then poll until `window_ns` after it.
    SpinThenBlock { window_ns: u64 },
}

impl WakeMode {
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Event => "event",
            Self::SpinThenBlock { .. } => "spin-then-block",
        }
    }
}

/// A non-blocking `CLOCK_MONOTONIC` timerfd that the `WaitSet` multiplexes: a deadline with
/// nanosecond precision (the `WaitSet`'s own timeout is rounded up to whole milliseconds). The
/// spin-then-block window and the estimator's tick. Arm it, wait, disarm it.
#[derive(Debug)]
pub struct DeadlineTimer {
    fd: OwnedFd,
    ice_fd: FileDescriptor,
}

impl DeadlineTimer {
    pub fn new() -> Result<Self, WaitError> {
        // Timer slack 1 ns: a SCHED_OTHER thread's timer would otherwise fire up to 50 us late.
        // SAFETY: prctl with plain integer arguments.
        unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) };
        // SAFETY: plain syscall; the returned descriptor is owned below.
        let raw = unsafe { libc::timerfd_create(libc::CLOCK_MONOTONIC, libc::TFD_NONBLOCK | libc::TFD_CLOEXEC) };
        if raw < 0 {
            return Err(WaitError::TimerCreate(std::io::Error::last_os_error()));
        }
        // SAFETY: `raw` is a fresh descriptor nobody else owns.
        let fd = unsafe { OwnedFd::from_raw_fd(raw) };
        // Non-owning: `fd` closes the descriptor.
        let ice_fd = FileDescriptor::non_owning_new(fd.as_raw_fd()).ok_or(WaitError::TimerRejected)?;
        Ok(Self { fd, ice_fd })
    }

    /// Keep the guard while waiting.
    pub fn attach<'w>(&'w self, waitset: &'w WaitSet<ipc::Service>) -> Result<WaitSetGuard<'w, 'w, ipc::Service>, WaitError> {
        waitset.attach_notification(self).map_err(|e| WaitError::Attach { what: "timer", detail: format!("{e:?}") })
    }

    /// Fires once at `at_ns` (`CLOCK_MONOTONIC`, absolute, as `interfaces::monotonic_ns`).
    pub fn arm_at(&self, at_ns: u64) {
        let spec = libc::itimerspec {
            it_interval: libc::timespec { tv_sec: 0, tv_nsec: 0 },
            it_value: libc::timespec { tv_sec: (at_ns / 1_000_000_000) as libc::time_t, tv_nsec: (at_ns % 1_000_000_000) as libc::c_long },
        };
        // SAFETY: valid descriptor and itimerspec; the old value is not requested.
        unsafe { libc::timerfd_settime(self.fd.as_raw_fd(), libc::TFD_TIMER_ABSTIME, &spec, std::ptr::null_mut()) };
    }

    /// Disarms and consumes a pending expiry (the `WaitSet` is level-triggered).
    pub fn disarm(&self) {
        let zero =
            libc::itimerspec { it_interval: libc::timespec { tv_sec: 0, tv_nsec: 0 }, it_value: libc::timespec { tv_sec: 0, tv_nsec: 0 } };
        let mut count = 0u64;
        // SAFETY: valid descriptor; reading 8 bytes into a u64 (non-blocking, may fail with EAGAIN).
        unsafe {
            libc::timerfd_settime(self.fd.as_raw_fd(), 0, &zero, std::ptr::null_mut());
            libc::read(self.fd.as_raw_fd(), (&mut count as *mut u64).cast(), 8);
        }
    }
}

impl FileDescriptorBased for DeadlineTimer {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.ice_fd
    }
}

impl SynchronousMultiplexing for DeadlineTimer {}

/// The IPC thread's wait: [`Waiter::wait`] replaces `WaitSet::wait_and_process_once_with_timeout`.
#[derive(Debug)]
pub struct Waiter {
    mode: WakeMode,
    timer: Option<DeadlineTimer>,
}

impl Waiter {
    pub fn new(mode: WakeMode) -> Result<Self, WaitError> {
        let timer = match mode {
            WakeMode::Event => None,
            WakeMode::SpinThenBlock { .. } => Some(DeadlineTimer::new()?),
        };
        Ok(Self { mode, timer })
    }

    pub fn mode(&self) -> WakeMode {
        self.mode
    }

    /// Attaches the window timer (spin-then-block only); keep the guard while waiting.
    pub fn attach<'w>(&'w self, waitset: &'w WaitSet<ipc::Service>) -> Result<Option<WaitSetGuard<'w, 'w, ipc::Service>>, WaitError> {
        match &self.timer {
            None => Ok(None),
            Some(t) => {
                waitset.attach_notification(t).map(Some).map_err(|e| WaitError::Attach { what: "window timer", detail: format!("{e:?}") })
            }
        }
    }

    /// Waits at most `timeout` for the `WaitSet`; with spin-then-block and an `expected_ns` (the
    /// `CLOCK_MONOTONIC` time the next sample is due), polls `ready` around that time instead.
    /// Returns as the `WaitSet` call would (`AllEventsHandled` after a poll hit).
    pub fn wait(
        &self,
        waitset: &WaitSet<ipc::Service>,
        timeout: Duration,
        expected_ns: Option<u64>,
        mut ready: impl FnMut() -> bool,
    ) -> Result<WaitSetRunResult, WaitSetRunError> {
        let block = |t: Duration| waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, t);
        let (WakeMode::SpinThenBlock { window_ns }, Some(timer), Some(expected)) = (self.mode, &self.timer, expected_ns) else {
            return block(timeout);
        };
        let now = monotonic_ns();
        let give_up = now.saturating_add(u64::try_from(timeout.as_nanos()).unwrap_or(u64::MAX));
        let (open, close) = (expected.saturating_sub(window_ns), expected.saturating_add(window_ns).min(give_up));
        if now < open {
            // Block until the window opens (the timer), an event or the timeout.
            timer.arm_at(open);
            let r = block(timeout);
            timer.disarm();
            if !matches!(r, Ok(WaitSetRunResult::AllEventsHandled)) || monotonic_ns() < open {
                return r;
            }
        }
        while monotonic_ns() < close {
            if ready() {
                return Ok(WaitSetRunResult::AllEventsHandled);
            }
            std::thread::yield_now();
        }
        if ready() {
            return Ok(WaitSetRunResult::AllEventsHandled);
        }
        // The window closed without the sample: events only, for the rest of the timeout (also
        // when none is left: the WaitSet call is where SIGTERM is noticed).
        block(Duration::from_nanos(give_up.saturating_sub(monotonic_ns())))
    }
}
