//! The bridge's JSON report (`--report FILE`, written at exit): the struct is the runtime's
//! ([`runtime::run_report::bridge::BridgeReport`]), so that the launcher reads what the bridge
//! wrote through the same type; here the statistics it carries.

pub use runtime::run_report::bridge::{BridgeReport, DropCounters, Gap, StreamSummary};

/// Send times of the setpoint stream: count, rate and the largest gap.
#[derive(Clone, Debug, Default)]
pub struct StreamStats {
    first_ns: Option<u64>,
    last_ns: Option<u64>,
    pub sent: u64,
    pub gaps_over_100ms: u64,
    /// Sends outside the schedule, right after a new command arrived.
    pub immediate: u64,
    pub send_errors: u64,
    /// The longest gaps (the largest first), with the monotonic time each one ended: a late send can
    /// then be matched against what else happened on the machine (another process, stolen time).
    worst: Vec<(u64, u64)>,
}

/// How many of the longest gaps the report names.
const WORST_GAPS: usize = 8;

impl StreamStats {
    pub fn record(&mut self, now_ns: u64) {
        if let Some(last) = self.last_ns {
            let gap = now_ns.saturating_sub(last);
            self.gaps_over_100ms += (gap > 100_000_000) as u64;
            if self.worst.len() < WORST_GAPS || gap > self.worst[WORST_GAPS - 1].0 {
                let at = self.worst.partition_point(|&(g, _)| g >= gap);
                self.worst.insert(at, (gap, now_ns));
                self.worst.truncate(WORST_GAPS);
            }
        }
        self.first_ns.get_or_insert(now_ns);
        self.last_ns = Some(now_ns);
        self.sent += 1;
    }

    pub fn summary(&self) -> StreamSummary {
        let duration_s = match (self.first_ns, self.last_ns) {
            (Some(a), Some(b)) => b.saturating_sub(a) as f64 * 1e-9,
            _ => 0.0,
        };
        StreamSummary {
            sent: self.sent,
            duration_s,
            rate_hz: if duration_s > 0.0 { (self.sent.saturating_sub(1)) as f64 / duration_s } else { 0.0 },
            largest_gap_ms: self.worst.first().map_or(0, |&(gap, _)| gap) as f64 * 1e-6,
            gaps_over_100ms: self.gaps_over_100ms,
            immediate_sends: self.immediate,
            send_errors: self.send_errors,
            longest_gaps: self
                .worst
                .iter()
                .map(|&(gap, end)| Gap {
                    gap_ms: gap as f64 * 1e-6,
                    ended_monotonic_s: end as f64 * 1e-9,
                    ended_after_first_s: end.saturating_sub(self.first_ns.unwrap_or(end)) as f64 * 1e-9,
                })
                .collect(),
        }
    }
}

/// Writes the report as pretty JSON (through a temporary file, so a reader never sees half).
pub fn write(path: &std::path::Path, report: &BridgeReport) -> std::io::Result<()> {
    runtime::write_atomic(path, &serde_json::to_vec_pretty(report).map_err(std::io::Error::other)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stream_stats_and_percentiles() {
        let mut s = StreamStats::default();
        for t in [0u64, 50, 100, 250, 300] {
            s.record(t * 1_000_000);
        }
        let sum = s.summary();
        assert_eq!(sum.sent, 5);
        assert!((sum.largest_gap_ms - 150.0).abs() < 1e-9);
        assert_eq!(sum.gaps_over_100ms, 1);
        assert!((sum.rate_hz - 4.0 / 0.3).abs() < 1e-9);
        let gaps: Vec<(u64, u64)> =
            sum.longest_gaps.iter().map(|g| (g.gap_ms.round() as u64, (g.ended_after_first_s * 1e3).round() as u64)).collect();
        assert_eq!(gaps, [(150, 250), (50, 50), (50, 100), (50, 300)], "longest first, ties in time order");
        let mut many = StreamStats::default();
        for i in 0..20u64 {
            // Gap i ms after send i; the eight longest are the last eight.
            many.record(i * (i + 1) / 2 * 1_000_000);
        }
        let longest: Vec<u64> = many.summary().longest_gaps.iter().map(|g| g.gap_ms.round() as u64).collect();
        assert_eq!(longest, [19, 18, 17, 16, 15, 14, 13, 12]);
    }
}
