//! Real-time loop statistics (wake-up jitter, overruns), with storage reserved before the
//! loop starts so the loop itself never allocates.

use serde::{Deserialize, Serialize};

/// Wake-up lateness and overruns of one periodic loop.
#[derive(Debug)]
pub struct LoopStats {
    name: &'static str,
    rate_hz: f64,
    period_ns: u64,
    lateness_ns: Vec<u64>,
    iterations: u64,
    overruns: u64,
    work_overruns: u64,
    late_wakeups: u64,
    wake_ns: u64,
    work_max_ns: u64,
}

impl LoopStats {
    /// A loop called `name` at `rate_hz`, with room for `iterations` samples (reserved now,
    /// so the loop itself never allocates).
    pub fn new(name: &'static str, rate_hz: f64, iterations: usize) -> Self {
        Self {
            name,
            rate_hz,
            period_ns: (1e9 / rate_hz.max(1e-9)) as u64,
            lateness_ns: Vec::with_capacity(iterations),
            iterations: 0,
            overruns: 0,
            work_overruns: 0,
            late_wakeups: 0,
            wake_ns: 0,
            work_max_ns: 0,
        }
    }

    /// Records a wake-up at `now_ns` for the deadline `deadline_ns`.
    pub fn woke(&mut self, deadline_ns: u64, now_ns: u64) {
        self.iterations += 1;
        self.wake_ns = now_ns;
        let late = now_ns.saturating_sub(deadline_ns);
        if late > self.period_ns {
            self.late_wakeups += 1;
        }
        // Beyond the reserved capacity the sample is dropped rather than reallocating.
        if self.lateness_ns.len() < self.lateness_ns.capacity() {
            self.lateness_ns.push(late);
        }
    }

    /// Records the end of an iteration; finishing after the next deadline is an overrun,
    /// and one whose own work (wake-up to end) took longer than a period is the loop's
    /// fault rather than the scheduler's.
    pub fn finished(&mut self, next_deadline_ns: u64, now_ns: u64) {
        let work = now_ns.saturating_sub(self.wake_ns);
        self.work_max_ns = self.work_max_ns.max(work);
        if now_ns > next_deadline_ns {
            self.overruns += 1;
            if work > self.period_ns {
                self.work_overruns += 1;
            }
        }
    }

    /// Percentiles of the recorded lateness (sorts a copy; call after the loop).
    pub fn summary(&self) -> LoopSummary {
        let mut v = self.lateness_ns.clone();
        v.sort_unstable();
        let pct = |p: f64| -> f64 {
            if v.is_empty() {
                return 0.0;
            }
            let i = ((v.len() - 1) as f64 * p).round() as usize;
            v[i] as f64 * 1e-3
        };
        LoopSummary {
            name: self.name.to_string(),
            rate_hz: self.rate_hz,
            iterations: self.iterations,
            overruns: self.overruns,
            work_overruns: self.work_overruns,
            late_wakeups: self.late_wakeups,
            work_max_us: self.work_max_ns as f64 * 1e-3,
            jitter_p50_us: pct(0.5),
            jitter_p99_us: pct(0.99),
            jitter_max_us: pct(1.0),
        }
    }
}

/// What a real-time loop reports at the end (also written to `realtime_<role>.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LoopSummary {
    /// Loop name, e.g. `plant integration`.
    pub name: String,
    /// Configured rate, Hz.
    pub rate_hz: f64,
    /// Iterations run.
    pub iterations: u64,
    /// Iterations that ended after the next deadline.
    pub overruns: u64,
    /// Of those, iterations whose own work took longer than a period (the rest were late
    /// because the wake-up was: the OS or the host did not run the loop in time).
    #[serde(default)]
    pub work_overruns: u64,
    /// Wake-ups more than one period after their deadline (scheduler or host stalls).
    #[serde(default)]
    pub late_wakeups: u64,
    /// Longest iteration, wake-up to end, us.
    #[serde(default)]
    pub work_max_us: f64,
    /// Median wake-up lateness, us.
    pub jitter_p50_us: f64,
    /// 99th-percentile wake-up lateness, us.
    pub jitter_p99_us: f64,
    /// Largest wake-up lateness, us.
    pub jitter_max_us: f64,
}

impl std::fmt::Display for LoopSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} loop at {} Hz: {} iterations, jitter p50 {:.1} us, p99 {:.1} us, max {:.1} us, {} overruns ({} from the loop's own work, longest iteration {:.1} us; {} wake-ups over a period late)",
            self.name,
            self.rate_hz,
            self.iterations,
            self.jitter_p50_us,
            self.jitter_p99_us,
            self.jitter_max_us,
            self.overruns,
            self.work_overruns,
            self.work_max_us,
            self.late_wakeups
        )
    }
}

/// Logs the summaries and writes them to `out/realtime_<role>.json` when `out` is set.
pub fn report(
    out: Option<&std::path::Path>,
    role: &str,
    loops: &[LoopSummary],
) -> Result<(), super::NodeError> {
    for l in loops {
        tracing::info!("realtime: {l}");
    }
    if let Some(dir) = out {
        let text = serde_json::to_string_pretty(loops).unwrap_or_default();
        super::write_output(dir, &format!("realtime_{role}.json"), &text)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_count_overruns_and_percentiles() {
        let mut s = LoopStats::new("t", 100.0, 4);
        for (i, late) in [0u64, 1000, 2000, 100_000].iter().enumerate() {
            let d = i as u64 * 10_000_000;
            s.woke(d, d + late);
            s.finished(d + 10_000_000, d + if i == 3 { 20_000_000 } else { 5 });
        }
        s.woke(0, 5); // beyond capacity: counted, not stored
        let r = s.summary();
        assert_eq!((r.iterations, r.overruns), (5, 1));
        // The late iteration's work (woke at +100 us, ended at +20 ms) exceeded a period.
        assert_eq!((r.work_overruns, r.late_wakeups), (1, 0));
        let mut s2 = LoopStats::new("t", 100.0, 4);
        // A 25 ms stall: woke 2.5 periods late, worked 5 us, ended after the next deadline.
        s2.woke(0, 25_000_000);
        s2.finished(10_000_000, 25_000_005);
        let r2 = s2.summary();
        assert_eq!(
            (r2.overruns, r2.work_overruns, r2.late_wakeups),
            (1, 0, 1),
            "a stall is not the loop's fault"
        );
        assert_eq!(r.jitter_max_us, 100.0);
        assert_eq!(r.jitter_p50_us, 2.0);
    }
}
