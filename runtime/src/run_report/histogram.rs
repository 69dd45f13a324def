//! Bounded latency summaries: a fixed-size log-bucket histogram.

use serde::{Deserialize, Serialize};

/// Count, extremes, mean and quantiles of a latency series, from a [`Histogram`].
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct LatencySummary {
    pub count: u64,
    pub min: f64,
    pub max: f64,
    pub mean: f64,
    pub p50: f64,
    pub p99: f64,
    pub p999: f64,
    /// Bound of the quantiles' relative error (min, max, mean are exact).
    pub relative_error: f64,
}

/// A fixed-size histogram of non-negative values (latencies in us), so that summaries of any
/// number of samples take the same memory: log-spaced buckets from [`Histogram::LOW`] to
/// [`Histogram::HIGH`], each `GROWTH` times the previous; a quantile is reported as the geometric
/// middle of its bucket, within `sqrt(GROWTH) - 1` (1 %) of a sample of that rank. Values below
/// `LOW` (sub-0.1 us) share the first bucket, values above `HIGH` (1000 s) the last; min and max
/// are kept exactly, and quantiles are clamped to them.
#[derive(Clone, Debug)]
pub struct Histogram {
    counts: Vec<u64>,
    count: u64,
    sum: f64,
    min: f64,
    max: f64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram {
    const LOW: f64 = 0.1;
    const HIGH: f64 = 1e9;
    const GROWTH: f64 = 1.02;

    fn buckets() -> usize {
        ((Self::HIGH / Self::LOW).ln() / Self::GROWTH.ln()).ceil() as usize + 1
    }

    pub fn new() -> Self {
        // Allocated once, here: about 9 KiB.
        Self { counts: vec![0; Self::buckets()], count: 0, sum: 0.0, min: f64::INFINITY, max: f64::NEG_INFINITY }
    }

    pub fn record(&mut self, v: f64) {
        if !v.is_finite() {
            return;
        }
        let i = if v <= Self::LOW { 0 } else { (((v / Self::LOW).ln() / Self::GROWTH.ln()) as usize).min(self.counts.len() - 1) };
        self.counts[i] += 1;
        self.count += 1;
        self.sum += v;
        self.min = self.min.min(v);
        self.max = self.max.max(v);
    }

    /// The value of rank [`crate::quantile::nearest_rank`] (as [`crate::percentile`] of the
    /// recorded values), to within the bucket.
    pub fn quantile(&self, q: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let rank = crate::quantile::nearest_rank(self.count, q);
        let mut seen = 0;
        for (i, n) in self.counts.iter().enumerate() {
            seen += n;
            if seen >= rank {
                let middle = Self::LOW * Self::GROWTH.powf(i as f64 + 0.5);
                return middle.clamp(self.min, self.max);
            }
        }
        self.max
    }

    pub fn summary(&self) -> LatencySummary {
        if self.count == 0 {
            return LatencySummary::default();
        }
        LatencySummary {
            count: self.count,
            min: self.min,
            max: self.max,
            mean: self.sum / self.count as f64,
            p50: self.quantile(0.5),
            p99: self.quantile(0.99),
            p999: self.quantile(0.999),
            relative_error: Self::GROWTH.sqrt() - 1.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_quantiles_are_within_the_stated_error() {
        let mut h = Histogram::new();
        let mut values: Vec<f64> = (1..=10_000).map(|i| (i as f64 * 0.7919).sin().abs() * 5_000.0 + 3.0).collect();
        for v in &values {
            h.record(*v);
        }
        values.sort_by(f64::total_cmp);
        let s = h.summary();
        for (q, got) in [(0.5, s.p50), (0.99, s.p99), (0.999, s.p999)] {
            let want = crate::percentile(&values, q);
            assert!((got - want).abs() <= s.relative_error * want + 1e-9, "q {q}: {got} vs {want}");
        }
        assert_eq!((s.count, s.min, s.max), (10_000, values[0], values[9_999]));
    }

    #[test]
    fn percentiles_by_nearest_rank_in_the_same_memory_for_any_count() {
        // 1..=1000 us: the q-quantile by nearest rank is ceil(1000 q) us, within 1 %.
        let mut h = Histogram::new();
        let buckets = h.counts.len();
        for v in 1..=1000 {
            h.record(v as f64);
        }
        h.record(f64::NAN);
        let s = h.summary();
        let near = |got: f64, want: f64| (got - want).abs() <= s.relative_error * want;
        assert!(near(s.p50, 500.0) && near(s.p99, 990.0) && near(s.p999, 999.0), "{s:?}");
        assert_eq!((s.count, s.min, s.max, s.mean), (1000, 1.0, 1000.0, 500.5), "NaN is not recorded");
        // A million more (a long mission): the same buckets, no growth.
        for i in 0..1_000_000u32 {
            h.record(f64::from(i % 5000));
        }
        assert_eq!((h.counts.len(), h.summary().count), (buckets, 1_001_000));
        assert_eq!(Histogram::new().summary().count, 0);
    }
}
