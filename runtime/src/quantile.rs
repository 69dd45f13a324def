//! Quantiles by nearest rank, the one rule every latency and tick-time figure uses: exact over a
//! sample ([`Quantiles`], [`percentile`]) and to within a bucket over a stream
//! ([`crate::run_report::Histogram`]).

use serde::{Deserialize, Serialize};

/// The 1-based rank of the `q`-quantile among `count` values: `ceil(q * count)`, at least 1 and at
/// most `count` (0 when there are no values).
pub fn nearest_rank(count: u64, q: f64) -> u64 {
    if count == 0 {
        return 0;
    }
    ((q * count as f64).ceil() as u64).clamp(1, count)
}

/// The nearest-rank `q`-quantile of values sorted ascending (0 for none).
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    match nearest_rank(sorted.len() as u64, q) {
        0 => 0.0,
        rank => sorted[rank as usize - 1],
    }
}

/// The quantiles the benchmark tables print, of one sample (unsorted; 0 everywhere for none).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Quantiles {
    pub p50: f64,
    pub p95: f64,
    pub p99: f64,
    pub p99_9: f64,
    pub max: f64,
}

impl Quantiles {
    pub fn of(values: &[f64]) -> Self {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        Self {
            p50: percentile(&v, 0.5),
            p95: percentile(&v, 0.95),
            p99: percentile(&v, 0.99),
            p99_9: percentile(&v, 0.999),
            max: v.last().copied().unwrap_or(0.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_of_a_hundred_values() {
        // 1..=100 in reverse: the q-quantile by nearest rank is the value ceil(100 q).
        let values: Vec<f64> = (1..=100).rev().map(f64::from).collect();
        let q = Quantiles::of(&values);
        assert_eq!((q.p50, q.p95, q.p99, q.p99_9, q.max), (50.0, 95.0, 99.0, 100.0, 100.0));
        assert_eq!(Quantiles::of(&[]), Quantiles::default());
        assert_eq!(percentile(&[7.0], 0.0), 7.0);
        assert_eq!((nearest_rank(3, 0.5), nearest_rank(3, 1.0), nearest_rank(0, 0.5)), (2, 3, 0));
    }
}
