//! Flying the runs: each run's scenario from (campaign, run index), flown in-process with
//! the runner's steps (the same the processes call), judged by the report's criteria, on
//! every core with a progress bar.

use crate::spec::Campaign;
use bus_schema::PlantState;
use controller::schedule::Grid;
use ghv_flight::runner::{
    build_controllers, run_in_process, setup_from_parts, setup_plant_from, Controllers,
};
use ghv_report::{summarize, FlightData};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use plant::Plant;
use rayon::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// One criterion of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Criterion {
    /// The report's check name.
    pub name: String,
    /// Measured value.
    pub value: f64,
    /// Its limit.
    pub limit: f64,
    /// Whether the run could be judged on it.
    pub evaluated: bool,
    /// Whether it passed.
    pub pass: bool,
}

/// One row: a run's draws, criteria and verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Run index.
    pub run: u64,
    /// `ok`, or `error: ...` when the run could not be flown (e.g. no trim).
    pub status: String,
    /// Every evaluated criterion passed (false for an error).
    pub pass: bool,
    /// The drawn values, in the campaign's dispersion order.
    pub draws: Vec<f64>,
    /// The report's criteria.
    pub criteria: Vec<Criterion>,
    /// Final Mach.
    pub final_mach: f64,
    /// Final altitude, ft.
    pub final_alt_ft: f64,
    /// Digest of the state history (see [`history_digest`]), hex.
    pub digest: String,
}

/// Percentile-envelope samples of one run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    /// Simulated time, s.
    pub t_s: Vec<f64>,
    /// Mach.
    pub mach: Vec<f64>,
    /// Altitude, ft.
    pub alt_ft: Vec<f64>,
    /// Pitch angle, deg.
    pub theta_deg: Vec<f64>,
    /// Applied elevator, deg.
    pub elevator_deg: Vec<f64>,
}

/// A flown run.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// Its row.
    pub row: Row,
    /// Its envelope samples.
    pub trace: Trace,
}

/// FNV-1a over 64-bit words.
fn fnv_words(h: &mut u64, w: u64) {
    for b in w.to_le_bytes() {
        *h ^= u64::from(b);
        *h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
}

/// Digest of exactly what `history.csv` holds (seq, time, the 13 states, Mach, alpha,
/// beta, the applied inputs), over the values' bits: equal digests mean equal files.
pub fn history_digest(history: &[PlantState]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for s in history {
        fnv_words(&mut h, s.seq);
        fnv_words(&mut h, s.sim_time_ns);
        for v in s.state_vector() {
            fnv_words(&mut h, v.to_bits());
        }
        for v in [
            s.mach,
            s.alpha_rad,
            s.beta_rad,
            s.applied_aileron_deg,
            s.applied_elevator_deg,
            s.applied_rudder_deg,
            s.applied_equivalence_ratio,
        ] {
            fnv_words(&mut h, v.to_bits());
        }
    }
    h
}

/// [`history_digest`] of a `history.csv` file's text (its values read back bit for bit).
pub fn history_csv_digest(text: &str) -> Result<u64, String> {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for (i, line) in text.lines().enumerate().skip(1) {
        for (j, f) in line.split(',').enumerate() {
            let w = if j < 2 {
                f.parse::<u64>()
                    .map_err(|e| format!("line {}: column {}: {e}", i + 1, j + 1))?
            } else {
                f.parse::<f64>()
                    .map_err(|e| format!("line {}: column {}: {e}", i + 1, j + 1))?
                    .to_bits()
            };
            fnv_words(&mut h, w);
        }
    }
    Ok(h)
}

/// What every run shares: the campaign, the nominal plant (built once) and the grid of
/// the schedule flown.
pub struct Flyer<'a> {
    /// The campaign.
    pub campaign: &'a Campaign,
    nominal: Plant,
    grid: Option<Grid>,
    /// Controllers built once, copied per run (None: a kind that cannot be copied is
    /// built per run).
    template: Option<std::sync::Mutex<Controllers>>,
}

impl<'a> Flyer<'a> {
    /// Builds the nominal plant and prepares the controller (a missing schedule is built
    /// here, once, with its progress bar).
    pub fn new(campaign: &'a Campaign) -> Result<Self, String> {
        let nominal = plant::build_plant(plant::AeroKind::Ghv, None).map_err(|e| e.to_string())?;
        let (scn, _, _) = campaign.scenario(0)?;
        let spec = scn
            .controller()
            .builtin("controller")
            .map_err(|e| e.to_string())?;
        spec.prepare(&nominal).map_err(|e| e.to_string())?;
        let grid = FlightData {
            metadata: spec.metadata(),
            ..Default::default()
        }
        .schedule_grid();
        let built = build_controllers(&scn, &nominal).map_err(|e| e.to_string())?;
        let copyable = built.0.boxed_clone().is_some()
            && built.1.as_ref().is_none_or(|b| b.boxed_clone().is_some());
        Ok(Self {
            campaign,
            nominal,
            grid,
            template: copyable.then(|| std::sync::Mutex::new(built)),
        })
    }

    /// Fresh controllers for a run: copies of the template, or built anew.
    fn controllers(&self, scn: &ghv_flight::scenario::Scenario) -> Result<Controllers, String> {
        match &self.template {
            Some(t) => {
                let g = t.lock().map_err(|_| "controller template poisoned")?;
                let (c, b) = &*g;
                Ok((
                    c.boxed_clone().ok_or("controller copy")?,
                    match b {
                        Some(b) => Some(b.boxed_clone().ok_or("backup controller copy")?),
                        None => None,
                    },
                ))
            }
            None => build_controllers(scn, &self.nominal).map_err(|e| e.to_string()),
        }
    }

    /// Flies run `run`; a run that cannot be flown (or panics) gives an error row.
    pub fn fly(&self, run: u64) -> RunResult {
        match catch_unwind(AssertUnwindSafe(|| self.try_fly(run))) {
            Ok(Ok(r)) => r,
            Ok(Err(e)) => self.error(run, e),
            Err(p) => {
                let msg = p
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_else(|| "unknown panic".into());
                self.error(run, format!("panic: {msg}"))
            }
        }
    }

    fn error(&self, run: u64, e: String) -> RunResult {
        let c = self.campaign;
        let draws = c
            .dispersions
            .iter()
            .map(|d| crate::draw::draw(c.seed, run, &d.path, &d.dist))
            .collect();
        RunResult {
            row: Row {
                run,
                status: format!("error: {}", e.lines().next().unwrap_or("")),
                pass: false,
                draws,
                criteria: Vec::new(),
                final_mach: f64::NAN,
                final_alt_ft: f64::NAN,
                digest: String::new(),
            },
            trace: Trace::default(),
        }
    }

    fn try_fly(&self, run: u64) -> Result<RunResult, String> {
        let (scn, _, draws) = self.campaign.scenario(run)?;
        let p = setup_plant_from(&scn, self.nominal.clone()).map_err(|e| e.to_string())?;
        let (c, b) = self.controllers(&scn)?;
        let mut s = setup_from_parts(&scn, p, c, b).map_err(|e| e.to_string())?;
        let out = run_in_process(&mut s, scn.ticks());
        let digest = format!("{:016x}", history_digest(&out.history));
        let every =
            ((f64::from(scn.rates.bus_hz) / self.campaign.trace_hz).round() as usize).max(1);
        let mut trace = Trace::default();
        for h in out.history.iter().step_by(every) {
            trace.t_s.push(h.sim_time_ns as f64 * 1e-9);
            trace.mach.push(h.mach);
            trace.alt_ft.push(h.alt_ft);
            trace.theta_deg.push(h.theta_rad.to_degrees());
            trace.elevator_deg.push(h.applied_elevator_deg);
        }
        let last = out.history.last().copied().unwrap_or_default();
        let data = FlightData::from_run(out);
        let sum = summarize(&scn, &data, self.grid.as_ref());
        let criteria = sum
            .checks
            .iter()
            .map(|c| Criterion {
                name: c.name.clone(),
                value: c.value,
                limit: c.limit,
                evaluated: c.evaluated,
                pass: c.pass,
            })
            .collect();
        Ok(RunResult {
            row: Row {
                run,
                status: "ok".into(),
                pass: sum.pass,
                draws,
                criteria,
                final_mach: last.mach,
                final_alt_ft: last.alt_ft,
                digest,
            },
            trace,
        })
    }

    /// Flies `runs` on `threads` threads (0: every core), in any order, and returns the
    /// results in the order of `runs`; `progress` draws a bar with the ETA on stderr.
    pub fn fly_all(&self, runs: &[u64], threads: usize, progress: bool) -> Vec<RunResult> {
        let bar = if progress {
            ProgressBar::with_draw_target(Some(runs.len() as u64), ProgressDrawTarget::stderr())
        } else {
            ProgressBar::hidden()
        };
        bar.set_style(
            ProgressStyle::with_template(
                "{msg} [{elapsed_precise}] {wide_bar} {pos}/{len} runs, {per_sec}, ETA {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_message(self.campaign.name.clone());
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool");
        let out = pool.install(|| {
            runs.par_iter()
                .map(|&k| {
                    let r = self.fly(k);
                    bar.inc(1);
                    r
                })
                .collect()
        });
        bar.finish_and_clear();
        out
    }
}
