//! A fixed-size, lock-free histogram of tick lateness in microseconds: one writer (the streamer)
//! records with relaxed atomic adds, any reader computes percentiles without stopping it.
//!
//! Buckets are exact below 64 us, then 32 per power of two (at most 1/32 relative error), up to
//! 2^41 us; the maximum is kept exactly.

use std::sync::atomic::{AtomicU64, Ordering};

const EXACT: usize = 64;
const SUB_BUCKETS: usize = 32;
const OCTAVES: usize = 36;
const BUCKETS: usize = EXACT + OCTAVES * SUB_BUCKETS;

pub struct LatencyHistogram {
    counts: [AtomicU64; BUCKETS],
    total: AtomicU64,
    max_us: AtomicU64,
}

fn bucket_of(value_us: u64) -> usize {
    if value_us < EXACT as u64 {
        return value_us as usize;
    }
    let msb = 63 - value_us.leading_zeros() as usize; // >= 6
    let octave = (msb - 6).min(OCTAVES - 1);
    let shift = octave + 1;
    let mantissa = ((value_us >> shift) as usize).min(2 * SUB_BUCKETS - 1); // in 32..64
    EXACT + octave * SUB_BUCKETS + (mantissa - SUB_BUCKETS)
}

/// Largest value that falls into a bucket.
fn bucket_upper(bucket: usize) -> u64 {
    if bucket < EXACT {
        return bucket as u64;
    }
    let octave = (bucket - EXACT) / SUB_BUCKETS;
    let mantissa = ((bucket - EXACT) % SUB_BUCKETS + SUB_BUCKETS) as u64;
    ((mantissa + 1) << (octave + 1)) - 1
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        LatencyHistogram {
            counts: [const { AtomicU64::new(0) }; BUCKETS],
            total: AtomicU64::new(0),
            max_us: AtomicU64::new(0),
        }
    }
}

impl LatencyHistogram {
    /// Records one value. Meant for a single writer; concurrent writers would only lose counts.
    pub fn record(&self, value_us: u64) {
        let bucket = &self.counts[bucket_of(value_us)];
        bucket.store(bucket.load(Ordering::Relaxed) + 1, Ordering::Relaxed);
        self.total
            .store(self.total.load(Ordering::Relaxed) + 1, Ordering::Relaxed);
        if value_us > self.max_us.load(Ordering::Relaxed) {
            self.max_us.store(value_us, Ordering::Relaxed);
        }
    }

    pub fn count(&self) -> u64 {
        self.total.load(Ordering::Relaxed)
    }

    pub fn max_us(&self) -> u64 {
        self.max_us.load(Ordering::Relaxed)
    }

    /// The value at quantile `q` (0..=1), rounded up to its bucket's upper edge and capped at the
    /// maximum; 0 when empty.
    pub fn quantile_us(&self, q: f64) -> u64 {
        let total: u64 = self.counts.iter().map(|c| c.load(Ordering::Relaxed)).sum();
        if total == 0 {
            return 0;
        }
        let rank = ((q.clamp(0.0, 1.0) * total as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (bucket, count) in self.counts.iter().enumerate() {
            seen += count.load(Ordering::Relaxed);
            if seen >= rank {
                return bucket_upper(bucket).min(self.max_us());
            }
        }
        self.max_us()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_are_monotonic_and_tight() {
        let mut last = 0;
        for value in (0..5_000u64).chain([1 << 20, (1 << 20) + 12345, u64::MAX / 2]) {
            let bucket = bucket_of(value);
            assert!(bucket >= last || value > 5_000);
            last = bucket;
            if value < 1 << 40 {
                let upper = bucket_upper(bucket);
                assert!(upper >= value, "{value} -> {bucket} -> {upper}");
                assert!(upper - value <= value / 32, "{value} -> {upper}");
            }
        }
    }

    #[test]
    fn quantiles_of_a_known_distribution() {
        let h = LatencyHistogram::default();
        assert_eq!(h.quantile_us(0.99), 0);
        for v in 1..=1000u64 {
            h.record(v);
        }
        h.record(40_000);
        assert_eq!(h.count(), 1001);
        let p50 = h.quantile_us(0.5);
        assert!((490..=520).contains(&p50), "{p50}");
        let p99 = h.quantile_us(0.99);
        assert!((980..=1023).contains(&p99), "{p99}");
        assert_eq!(h.quantile_us(1.0), 40_000);
        assert_eq!(h.max_us(), 40_000);
    }
}
