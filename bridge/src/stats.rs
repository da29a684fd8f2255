//! Round trips over the link, measured on one host's clock (the `mono_ns` stamps of two
//! hosts are not comparable), and the `link_<role>.json` the report reads.

pub use ghv_flight::link::{LinkReport, Outage, Quantiles};

/// Most samples one series keeps (a day of 100 Hz ticks); later ones are counted only.
pub const MAX_SAMPLES: usize = 8_640_000;

/// Round-trip samples, ns, in a buffer sized once.
#[derive(Debug)]
pub struct Series {
    v: Vec<u64>,
    dropped: u64,
}

impl Series {
    /// Room for `n` samples (at most [`MAX_SAMPLES`]).
    pub fn with_capacity(n: usize) -> Self {
        Self {
            v: Vec::with_capacity(n.clamp(1, MAX_SAMPLES)),
            dropped: 0,
        }
    }

    /// Adds one sample; beyond the buffer it is counted, not kept (no reallocation while
    /// the flight runs).
    pub fn push(&mut self, ns: u64) {
        if self.v.len() < self.v.capacity() {
            self.v.push(ns);
        } else {
            self.dropped += 1;
        }
    }

    /// The series' figures.
    pub fn summary(&self) -> Quantiles {
        let mut v = self.v.clone();
        v.sort_unstable();
        let q = |p: f64| -> f64 {
            if v.is_empty() {
                return 0.0;
            }
            let i = ((v.len() as f64 - 1.0) * p).round() as usize;
            v[i] as f64 * 1e-3
        };
        Quantiles {
            count: v.len() as u64 + self.dropped,
            p50_us: q(0.5),
            p90_us: q(0.9),
            p99_us: q(0.99),
            max_us: q(1.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_a_known_series() {
        let mut s = Series::with_capacity(100);
        for i in 1..=100 {
            s.push(i * 1000);
        }
        s.push(1);
        let q = s.summary();
        assert_eq!(q.count, 101);
        assert_eq!(q.p50_us, 51.0);
        assert_eq!(q.max_us, 100.0);
        assert_eq!(q.p99_us, 99.0);
    }
}
