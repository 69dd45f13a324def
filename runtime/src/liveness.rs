//! Notices when a periodic input (states, commands, actuations) stops arriving and when it comes
//! back, so that a process whose peer died says so (a log line each way, counted in its report)
//! instead of waiting silently.

use std::time::Duration;

/// One periodic input of a process.
#[derive(Clone, Debug)]
pub struct InputWatch {
    process: &'static str,
    input: &'static str,
    /// Silence longer than this is an outage [ns].
    timeout_ns: u64,
    last_ns: Option<u64>,
    silent_since_ns: Option<u64>,
    /// Outages so far.
    pub outages: u64,
    /// Longest outage that ended [ms] (time from the last sample before it to the first after).
    pub longest_outage_ms: f64,
}

impl InputWatch {
    pub fn new(process: &'static str, input: &'static str, timeout_ns: u64) -> Self {
        Self { process, input, timeout_ns, last_ns: None, silent_since_ns: None, outages: 0, longest_outage_ms: 0.0 }
    }

    /// A sample arrived at `now_ns`.
    pub fn seen(&mut self, now_ns: u64) {
        if self.silent_since_ns.take().is_some() {
            let gap_ms = now_ns.saturating_sub(self.last_ns.unwrap_or(now_ns)) as f64 * 1e-6;
            self.longest_outage_ms = self.longest_outage_ms.max(gap_ms);
            eprintln!("[{}] {} samples again after {gap_ms:.0} ms", self.process, self.input);
        }
        self.last_ns = Some(now_ns);
    }

    /// Declares an outage when the input has been silent too long; true while it lasts.
    pub fn check(&mut self, now_ns: u64) -> bool {
        if self.silent_since_ns.is_some() {
            return true;
        }
        let Some(last) = self.last_ns else { return false };
        if now_ns.saturating_sub(last) > self.timeout_ns {
            self.silent_since_ns = Some(now_ns);
            self.outages += 1;
            eprintln!(
                "[{}] stale: no {} sample for {:.0} ms (its publisher stopped?)",
                self.process,
                self.input,
                now_ns.saturating_sub(last) as f64 * 1e-6
            );
        }
        self.silent_since_ns.is_some()
    }

    /// True while an outage is declared.
    pub fn is_silent(&self) -> bool {
        self.silent_since_ns.is_some()
    }

    /// How long until [`InputWatch::check`] could declare an outage (for the wait timeout).
    ///
    /// Never below 1 ms: a caller that waits on this and does not call `check` (or calls it
    /// for another input first) must not be handed a zero timeout, or its loop would spin; under
    /// `SCHED_FIFO` that starves every other process on its core (seen in `bench ipc`).
    pub fn time_to_check(&self, now_ns: u64) -> Duration {
        const MIN_WAIT: Duration = Duration::from_millis(1);
        match (self.last_ns, self.silent_since_ns) {
            (Some(last), None) => Duration::from_nanos((last + self.timeout_ns + 1).saturating_sub(now_ns)).max(MIN_WAIT),
            _ => Duration::from_secs(1),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_outage_is_declared_once_and_ends_with_the_next_sample() {
        let ms = 1_000_000;
        let mut w = InputWatch::new("test", "state", 300 * ms);
        assert!(!w.check(10_000 * ms), "nothing seen yet: no outage");
        w.seen(1_000 * ms);
        assert!(!w.check(1_200 * ms));
        assert_eq!(w.time_to_check(1_200 * ms), Duration::from_nanos(100 * ms + 1));
        // Overdue but not yet checked: a short wait, never zero (a zero timeout spins the loop).
        assert_eq!(w.time_to_check(1_350 * ms), Duration::from_millis(1));
        assert!(w.check(1_301 * ms));
        assert!(w.check(1_900 * ms));
        assert_eq!(w.outages, 1);
        w.seen(2_000 * ms);
        assert!(!w.check(2_100 * ms));
        assert!((w.longest_outage_ms - 1_000.0).abs() < 1e-9);
    }
}
