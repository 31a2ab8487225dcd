//! Running statistics for the report: a mean and maximum, and a fixed-bin histogram of
//! times that gives percentiles without keeping (or allocating for) every sample.

use serde::Serialize;

/// Mean and maximum, as the report writes them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct MeanMax {
    /// Mean.
    pub mean: f64,
    /// Maximum.
    pub max: f64,
}

/// Mean, 99th percentile and maximum, as the report writes them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct MeanP99Max {
    /// Mean.
    pub mean: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Maximum.
    pub max: f64,
}

/// A running mean and maximum.
#[derive(Clone, Copy, Debug, Default)]
pub struct Stats {
    sum: f64,
    max: f64,
    count: u64,
}

impl Stats {
    /// Adds a sample.
    pub fn add(&mut self, v: f64) {
        self.sum += v;
        self.max = if self.count == 0 { v } else { self.max.max(v) };
        self.count += 1;
    }

    /// Adds every sample of `other`.
    pub fn merge(&mut self, other: &Stats) {
        if other.count > 0 {
            self.max = if self.count == 0 {
                other.max
            } else {
                self.max.max(other.max)
            };
            self.sum += other.sum;
            self.count += other.count;
        }
    }

    /// Samples added.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Mean and maximum (zeros when empty).
    pub fn mean_max(&self) -> MeanMax {
        MeanMax {
            mean: self.sum / self.count.max(1) as f64,
            max: self.max,
        }
    }
}

/// Width of a histogram bin, milliseconds.
const BIN_MS: f64 = 0.01;

/// Bins: 0 to 100 ms; longer times go into the last bin (the maximum is kept exactly).
const BINS: usize = 10_000;

/// Times in milliseconds, binned at 10 µs.
#[derive(Clone, Debug)]
pub struct Histogram {
    bins: Vec<u32>,
    stats: Stats,
}

impl Default for Histogram {
    fn default() -> Self {
        Histogram {
            bins: vec![0; BINS],
            stats: Stats::default(),
        }
    }
}

impl Histogram {
    /// Adds a time.
    pub fn add(&mut self, ms: f64) {
        let bin = ((ms.max(0.0) / BIN_MS) as usize).min(BINS - 1);
        self.bins[bin] += 1;
        self.stats.add(ms);
    }

    /// Times added.
    pub fn count(&self) -> u64 {
        self.stats.count()
    }

    /// Adds every time of `other`.
    pub fn merge(&mut self, other: &Histogram) {
        for (a, b) in self.bins.iter_mut().zip(&other.bins) {
            *a += b;
        }
        self.stats.merge(&other.stats);
    }

    /// Times above `ms` (to the bin's resolution).
    pub fn above(&self, ms: f64) -> u64 {
        let first = ((ms / BIN_MS) as usize + 1).min(BINS);
        self.bins[first..].iter().map(|&n| u64::from(n)).sum()
    }

    /// The time below which `q` of the times lie (the upper edge of its bin).
    pub fn quantile(&self, q: f64) -> f64 {
        let count = self.count();
        if count == 0 {
            return 0.0;
        }
        let wanted = ((q * count as f64).ceil() as u64).clamp(1, count);
        let mut seen = 0;
        for (i, &n) in self.bins.iter().enumerate() {
            seen += u64::from(n);
            if seen >= wanted {
                return ((i + 1) as f64 * BIN_MS).min(self.stats.max);
            }
        }
        self.stats.max
    }

    /// Mean, 99th percentile and maximum.
    pub fn summary(&self) -> MeanP99Max {
        let MeanMax { mean, max } = self.stats.mean_max();
        MeanP99Max {
            mean,
            p99: self.quantile(0.99),
            max,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_come_from_the_bins() {
        let mut h = Histogram::default();
        for i in 0..1000 {
            h.add(f64::from(i) * 0.01);
        }
        let s = h.summary();
        assert!((s.mean - 4.995).abs() < 1e-9);
        assert!((s.p99 - 9.9).abs() < 0.011, "{}", s.p99);
        assert!((s.max - 9.99).abs() < 1e-9);
        assert_eq!(h.above(9.0), 99);
        h.add(250.0);
        assert_eq!(h.summary().max, 250.0);
        assert_eq!(h.above(14.3), 1);
    }

    #[test]
    fn empty_statistics_are_zero() {
        assert_eq!(Histogram::default().summary(), MeanP99Max::default());
        assert_eq!(Stats::default().mean_max(), MeanMax::default());
    }
}
