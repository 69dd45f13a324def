//! How old a vehicle state already was when it arrived: the link delay beyond the least delay
//! seen, estimated from the autopilot's own timestamps.
//!
//! `offset = receipt (our clock) - sample time (the autopilot's clock)` is the clock offset plus the
//! delay. Its minimum over the run is the offset plus the least delay; a state's age at receipt is
//! `offset - minimum`. The minimum creeps up by 1 ms per second (1000 ppm) so that a drift between
//! the two clocks is followed, and restarts when the autopilot's clock jumps back (a reboot).

#[derive(Clone, Copy, Debug, Default)]
pub struct AgeEstimator {
    min_offset_ns: Option<i128>,
    last_receipt_ns: u64,
    last_sample_ns: u64,
}

/// Creep of the minimum [ns per ns]: 1000 ppm.
const CREEP_DIV: i128 = 1000;

impl AgeEstimator {
    /// The age at receipt [ns] of a state sampled at `sample_ns` (autopilot clock) and received at
    /// `receipt_ns` (CLOCK_MONOTONIC).
    pub fn age_at_receipt(&mut self, receipt_ns: u64, sample_ns: u64) -> u64 {
        let offset = receipt_ns as i128 - sample_ns as i128;
        if sample_ns + 10_000_000_000 < self.last_sample_ns {
            self.min_offset_ns = None; // the autopilot restarted its clock
        }
        let min = match self.min_offset_ns {
            None => offset,
            Some(m) => (m + (receipt_ns.saturating_sub(self.last_receipt_ns) as i128) / CREEP_DIV).min(offset),
        };
        self.min_offset_ns = Some(min);
        self.last_receipt_ns = receipt_ns;
        self.last_sample_ns = sample_ns;
        (offset - min).max(0) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn a_delay_spike_is_seen_and_a_constant_delay_is_not() {
        let mut a = AgeEstimator::default();
        // The autopilot's clock is 5 s behind ours; the link takes 20 ms, then 170 ms once.
        let clock = 5_000 * MS;
        for k in 0..100u64 {
            let sample = k * 33 * MS;
            assert!(a.age_at_receipt(clock + sample + 20 * MS, sample) < MS);
        }
        let sample = 100 * 33 * MS;
        let age = a.age_at_receipt(clock + sample + 170 * MS, sample);
        assert!((149 * MS..=151 * MS).contains(&age), "{age}");
    }

    #[test]
    fn clock_drift_is_followed_and_a_reboot_restarts() {
        let mut a = AgeEstimator::default();
        // The autopilot's clock runs 100 ppm slow: its offset grows 0.1 ms per second.
        for k in 0..6000u64 {
            let ours = k * 100 * MS;
            let theirs = ours - ours / 10_000;
            assert!(a.age_at_receipt(ours + 10 * MS, theirs) < 2 * MS, "at {k}");
        }
        // A reboot: the autopilot's clock starts from 0 again.
        assert_eq!(a.age_at_receipt(700_000 * MS, 0), 0);
    }
}
