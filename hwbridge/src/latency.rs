//! A fixed-bin latency histogram: 10 µs bins up to 100 ms (later samples land in
//! the last bin; the maximum is kept exactly). Quantiles are bin upper edges, so
//! they overstate by at most 10 µs.

use serde::Serialize;

/// Bin width (s).
pub const BIN_S: f64 = 10e-6;
const BINS: usize = 10_000;

/// The histogram.
#[derive(Debug, Clone)]
pub struct Histogram {
    bins: Vec<u32>,
    count: u64,
    max_s: f64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self {
            bins: vec![0; BINS],
            count: 0,
            max_s: 0.0,
        }
    }
}

/// Quantiles of a histogram (s).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct LatencySummary {
    /// Samples.
    pub count: u64,
    /// Median (s).
    pub p50_s: f64,
    /// 99th percentile (s).
    pub p99_s: f64,
    /// Largest (s).
    pub max_s: f64,
}

impl Histogram {
    /// Adds a sample (s); negative or non-finite ones count as zero.
    pub fn record(&mut self, s: f64) {
        let s = if s.is_finite() { s.max(0.0) } else { 0.0 };
        let bin = ((s / BIN_S) as usize).min(BINS - 1);
        self.bins[bin] += 1;
        self.count += 1;
        self.max_s = self.max_s.max(s);
    }

    /// The upper edge of the bin holding quantile `q` (0..=1); 0 when empty.
    #[must_use]
    pub fn quantile_s(&self, q: f64) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.count as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (i, &n) in self.bins.iter().enumerate() {
            seen += u64::from(n);
            if seen >= rank {
                return ((i + 1) as f64 * BIN_S).min(self.max_s.max(BIN_S));
            }
        }
        self.max_s
    }

    /// Count, median, 99th percentile and maximum.
    #[must_use]
    pub fn summary(&self) -> LatencySummary {
        LatencySummary {
            count: self.count,
            p50_s: self.quantile_s(0.5),
            p99_s: self.quantile_s(0.99),
            max_s: self.max_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_a_known_sample() {
        let mut h = Histogram::default();
        assert_eq!(h.summary(), LatencySummary::default());
        // 1..=100 ms in 1 ms steps... of 100 µs: 100 samples, 0.1 ms to 10 ms.
        for i in 1..=100 {
            h.record(i as f64 * 1e-4);
        }
        let s = h.summary();
        assert_eq!(s.count, 100);
        assert!((s.p50_s - 5.0e-3).abs() <= BIN_S + 1e-12, "{s:?}");
        assert!((s.p99_s - 9.9e-3).abs() <= BIN_S + 1e-12, "{s:?}");
        assert_eq!(s.max_s, 1e-2);
        h.record(5.0);
        h.record(f64::NAN);
        assert_eq!(h.summary().max_s, 5.0);
        assert_eq!(h.summary().count, 102);
    }
}
