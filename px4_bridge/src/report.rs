//! The bridge's JSON report (`--report FILE`, written at exit) and the statistics it carries.

use serde::Serialize;

use crate::framing::ParseCounters;
use crate::mode::Event;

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

/// One gap of the stream and when it ended (`CLOCK_MONOTONIC`, and since the first setpoint).
#[derive(Clone, Debug, Default, Serialize)]
pub struct Gap {
    pub gap_ms: f64,
    pub ended_monotonic_s: f64,
    pub ended_after_first_s: f64,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct StreamSummary {
    pub sent: u64,
    /// From the first setpoint to the last.
    pub duration_s: f64,
    pub rate_hz: f64,
    pub largest_gap_ms: f64,
    pub gaps_over_100ms: u64,
    pub immediate_sends: u64,
    pub send_errors: u64,
    /// The longest gaps (at most 8), longest first.
    pub longest_gaps: Vec<Gap>,
}

/// Latencies [us]; percentiles over every value (a run keeps at most a few hundred thousand).
#[derive(Clone, Debug, Default)]
pub struct Histogram {
    values: Vec<f64>,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct HistogramSummary {
    pub count: usize,
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
}

impl Histogram {
    pub fn record(&mut self, us: f64) {
        if self.values.len() < 1_000_000 {
            self.values.push(us);
        }
    }

    pub fn summary(&self) -> HistogramSummary {
        let mut v = self.values.clone();
        v.sort_by(|a, b| a.total_cmp(b));
        let q = |p: f64| if v.is_empty() { 0.0 } else { v[((v.len() - 1) as f64 * p).round() as usize] };
        HistogramSummary { count: v.len(), p50_us: q(0.5), p99_us: q(0.99), max_us: v.last().copied().unwrap_or(0.0) }
    }
}

/// Inputs dropped by the bridge.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct DropCounters {
    #[serde(flatten)]
    pub parse: ParseCounters,
    /// Frames from a system or component other than the autopilot.
    pub other_systems: u64,
    /// Frames before the autopilot's first HEARTBEAT (its identity unknown yet).
    pub before_autopilot: u64,
    /// ODOMETRY / LOCAL_POSITION_NED with a NaN (or infinite) position, velocity or needed attitude.
    pub non_finite_states: u64,
    /// ODOMETRY in a frame the bridge does not convert.
    pub unsupported_frames: u64,
    /// States older than the latest one received (by the autopilot's timestamp).
    pub out_of_order_states: u64,
    /// Known messages the bridge has no use for (not an error; counted for the record).
    pub unused_messages: u64,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct Report {
    pub mavlink: String,
    /// `mlockall` held (see `--no-lock-memory`).
    pub memory_locked: bool,
    pub autopilot_sysid: Option<u32>,
    pub autopilot_compid: Option<u8>,
    pub setpoint_stream: StreamSummary,
    /// First HEARTBEAT -> the accepted DO_SET_MODE OFFBOARD / the first HEARTBEAT in OFFBOARD.
    pub first_heartbeat_to_offboard_ack_s: Option<f64>,
    pub first_heartbeat_to_offboard_heartbeat_s: Option<f64>,
    pub offboard_requests: u32,
    pub final_phase: String,
    pub mode_changes: Vec<Event>,
    pub failsafes: Vec<Event>,
    pub events: Vec<Event>,
    pub drops: DropCounters,
    pub states_received: u64,
    pub states_published: u64,
    /// Ticks whose latest vehicle state was older than a tick (refused, not published).
    pub states_refused_stale: u64,
    /// Ticks without a current autopilot HEARTBEAT (nothing published).
    pub states_suppressed_heartbeat_lost: u64,
    pub commands_received: u64,
    pub commands_rejected: Vec<(String, u64)>,
    /// Commands that answer no state this run published (or an older one than the latest).
    pub commands_stale: u64,
    /// Commands flown (their first setpoint sent).
    pub commands_flown: u64,
    /// States without a command by their deadline (a hold was streamed).
    pub deadline_holds: u64,
    pub maps_received: u64,
    /// Command publication (`CommandSample::monotonic_ns`) to the first setpoint that carries it.
    pub command_to_setpoint_latency: HistogramSummary,
    /// Command publication to its receipt by the bridge's IPC thread (part of the above).
    pub command_receive_latency: HistogramSummary,
    pub message_interval_acks: u64,
}

/// Writes the report as pretty JSON (through a temporary file, so a reader never sees half).
pub fn write(path: &std::path::Path, report: &Report) -> std::io::Result<()> {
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
        let mut h = Histogram::default();
        for i in 1..=100 {
            h.record(i as f64);
        }
        let hs = h.summary();
        assert_eq!(hs.count, 100);
        assert_eq!(hs.p50_us, 51.0);
        assert_eq!(hs.p99_us, 99.0);
        assert_eq!(hs.max_us, 100.0);
    }
}
