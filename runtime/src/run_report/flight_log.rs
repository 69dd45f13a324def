//! The JSON-lines flight log next to each process report.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::Serialize;

/// Streams records to a JSON-lines file from a writer thread of its own.
///
/// The processes record from their `SCHED_FIFO` IPC threads, and a `write(2)` to a file can block
/// for many milliseconds (measured in a soak: docs/performance.md, "bench soak"). So
/// [`FlightLog::record`] only serialises the record and hands the line to a bounded queue; the writer
/// thread (`SCHED_OTHER`, off the IPC core when the process is pinned to it, draining the queue
/// every [`FlightLog::POLL_PERIOD`]) writes it out through a buffer, flushed at least every
/// [`FlightLog::FLUSH_PERIOD`] (a crashed process loses at most its last second) and at the end.
/// A full queue drops the record and counts it (said at the end, and `finish` returns false), so a
/// stalled disk cannot stall the IPC thread. A write error is reported once and the log given up:
/// losing the log must not stop the process.
pub struct FlightLog {
    path: PathBuf,
    lines: Option<crossbeam::channel::Sender<Vec<u8>>>,
    writer: Option<std::thread::JoinHandle<WriterOutcome>>,
    dropped: u64,
}

/// What the writer thread reports when the log is finished.
struct WriterOutcome {
    ok: bool,
    longest_write: Duration,
}

impl FlightLog {
    pub const FLUSH_PERIOD: Duration = Duration::from_secs(1);
    /// The planner records about 3 lines per tick: minutes at 100 ms ticks, seconds at 3 ms.
    const QUEUE_LINES: usize = 8192;
    /// How often the writer drains the queue: 20 ms holds about 60 lines at 3 ms ticks.
    const POLL_PERIOD: Duration = Duration::from_millis(20);
    const BUFFER_BYTES: usize = 64 * 1024;

    pub fn create(path: &Path) -> std::io::Result<Self> {
        Self::open(path, false)
    }

    /// As [`Self::create`], but a restarted process (`append`) goes on after its predecessor's
    /// records (a killed writer's last line may be cut: it is ended first, and skipped on reading).
    pub fn open(path: &Path, append: bool) -> std::io::Result<Self> {
        let mut file = std::fs::OpenOptions::new().create(true).write(true).append(append).truncate(!append).open(path)?;
        if append && std::fs::read(path).is_ok_and(|b| b.last().is_some_and(|c| *c != b'\n')) {
            file.write_all(b"\n")?;
        }
        let (tx, rx) = crossbeam::channel::bounded::<Vec<u8>>(Self::QUEUE_LINES);
        let shown = path.display().to_string();
        // Read on the creating (IPC) thread: the writer leaves that thread's CPUs if it is pinned.
        let elsewhere = crate::realtime::cpus_outside_current_mask();
        let writer = std::thread::Builder::new().name("flight-log".into()).spawn(move || {
            // Threads inherit the creator's policy; the writer must never preempt an IPC thread.
            crate::realtime::normal_current_thread();
            // Nor hold one off: off the IPC core, its write(2)s cannot delay a wake-up there.
            let _ = crate::realtime::pin_current_thread(&elsewhere);
            let mut out = std::io::BufWriter::with_capacity(Self::BUFFER_BYTES, file);
            let mut outcome = WriterOutcome { ok: true, longest_write: Duration::ZERO };
            let mut last_flush = Instant::now();
            let timed = |outcome: &mut WriterOutcome, f: &mut dyn FnMut() -> std::io::Result<()>| {
                let t0 = Instant::now();
                if outcome.ok {
                    if let Err(e) = f() {
                        eprintln!("[flight log] {shown}: {e}: no more records are written");
                        outcome.ok = false;
                    }
                }
                outcome.longest_write = outcome.longest_write.max(t0.elapsed());
            };
            // Polled, not woken: a sender only makes a system call (futex wake, an inter-processor
            // interrupt across cores) when the receiver is blocked on the queue, and it never is.
            'run: loop {
                loop {
                    match rx.try_recv() {
                        Ok(line) => timed(&mut outcome, &mut || out.write_all(&line)),
                        Err(crossbeam::channel::TryRecvError::Empty) => break,
                        Err(crossbeam::channel::TryRecvError::Disconnected) => break 'run,
                    }
                }
                if last_flush.elapsed() >= Self::FLUSH_PERIOD {
                    last_flush = Instant::now();
                    timed(&mut outcome, &mut || out.flush());
                }
                std::thread::sleep(Self::POLL_PERIOD);
            }
            timed(&mut outcome, &mut || out.flush());
            outcome
        })?;
        Ok(Self { path: path.to_path_buf(), lines: Some(tx), writer: Some(writer), dropped: 0 })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn record<T: Serialize>(&mut self, record: &T) {
        let Some(tx) = self.lines.as_ref() else { return };
        let mut line = Vec::with_capacity(256);
        if serde_json::to_writer(&mut line, record).is_err() {
            self.dropped += 1;
            return;
        }
        line.push(b'\n');
        match tx.try_send(line) {
            Ok(()) => {}
            Err(crossbeam::channel::TrySendError::Full(_)) => self.dropped += 1,
            // The writer gave up (a write error, reported there).
            Err(crossbeam::channel::TrySendError::Disconnected(_)) => self.lines = None,
        }
    }

    /// Closes the queue, waits for the writer to write everything out; false if any record was lost.
    pub fn finish(mut self) -> bool {
        self.lines = None;
        let outcome = self.writer.take().and_then(|w| w.join().ok()).unwrap_or(WriterOutcome { ok: false, longest_write: Duration::ZERO });
        eprintln!(
            "[flight log] {}: longest write {:.0} us (writer thread), {} records dropped (queue full)",
            self.path.display(),
            outcome.longest_write.as_secs_f64() * 1e6,
            self.dropped
        );
        outcome.ok && self.dropped == 0
    }
}

impl Drop for FlightLog {
    /// A log dropped without [`FlightLog::finish`] (an error path) still gets its records written.
    fn drop(&mut self) {
        self.lines = None;
        if let Some(w) = self.writer.take() {
            let _ = w.join();
        }
    }
}

/// Finishes an optional flight log at the end of a run; returns its path for the report (and says
/// on stderr when records were lost).
pub fn close_flight_log(log: Option<FlightLog>, process: &str) -> Option<PathBuf> {
    let log = log?;
    let path = log.path().to_path_buf();
    if !log.finish() {
        eprintln!("[{process}] the flight log is incomplete");
    }
    Some(path)
}

/// Records to an optional flight log (none without `--report`).
pub fn record<T: Serialize>(log: &mut Option<FlightLog>, r: &T) {
    if let Some(l) = log.as_mut() {
        l.record(r);
    }
}
