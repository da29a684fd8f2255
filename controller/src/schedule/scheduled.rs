//! The `hinf-schedule` controller: the interpolated continuous controller, discretized by
//! Tustin's method at every tick, plus the interpolated trim command.
//!
//! Per tick, with `T = dt`, `a = T / 2`, `M = I - a A_k` (A_k, B_k, C_k interpolated at the
//! measured Mach, weight and altitude):
//! `z = M^-1 (x + a B_k e)`, `u = C_k z`, `x <- 2 z - x`. This is the bilinear transform
//! `s = (2/T)(z - 1)/(z + 1)` of `C_k (sI - A_k)^-1 B_k` (the state recursion matrix is
//! `(I - aA)^-1 (I + aA)`), which maps every stable continuous pole inside the unit circle at
//! any rate: a 1,000 rad/s pole at 100 Hz lands at -0.67. One 17x17 LU per tick, on the
//! stack; the loop does not allocate.
//!
//! With `schedule_every_ticks = N` (> 1) the schedule is evaluated only on the ticks whose
//! bus sequence number is a multiple of `N`, and every entry of `A_k`, `B_k`, `C_k` and the
//! trim is predicted in between from the last two evaluations (`cur + f (cur - prev)`, `f`
//! the ticks since `cur` over the ticks from `prev` to `cur`): a first-order hold whose
//! error is second order in the update interval. It trades the schedule's cost (a third of
//! a 100 Hz campaign flight) for a flight that is no longer bit-identical to the per-tick one
//! (BENCHMARKS.md, "Monte Carlo campaigns"); both paths of a run, in-process and the process
//! set, predict alike, since the update ticks come from the bus sequence number.
//!
//! The error is `e = (r - y) / output_scale` with `y = [phi, theta, beta, mach]` measured and
//! `r` the inner-loop references; the command is `u_trim(point) + input_scale * u`, then
//! optional rate limits and the position limits ([`crate::law::limit_command`]).
//! Outside the envelope the scheduling point is clamped and the status health is
//! `DEGRADED`; a non-finite result holds the trim command with health `FAILED` and resets
//! the controller state.

use super::artifact::{self, Schedule};
use super::interp::{Interpolator, NodeMatrices, PackedEntries, SchedulePoint};
use super::{ScheduleError, NIO, NK};
use crate::law::{limit_command, Controller};
use bus_schema::{health, ControllerStatus, InnerLoopRef, Measurement, SurfaceCommand};
use nalgebra::{SMatrix, SVector};
use plant::eom::Input;
use plant::vehicle::Limits;
use plant::Plant;
use std::path::Path;

/// Most ticks between two schedule evaluations: 1 s at the default 100 Hz bus, beyond which
/// a first-order prediction of the gains is no longer a small error.
pub const MAX_SCHEDULE_EVERY_TICKS: u64 = 100;

/// The gain-scheduled H-infinity inner loop.
#[derive(Debug, Clone)]
pub struct HinfSchedule {
    interp: Interpolator,
    predictor: Option<Box<GainPredictor>>,
    m: Box<NodeMatrices>,
    x: SVector<f64, NK>,
    input_scale: [f64; 4],
    output_scale: [f64; 4],
    limits: Limits,
    rate_limit: Option<[f64; 4]>,
    last_u: Option<Input>,
    /// The last step's output side, for conditioning a standby: `C_k` of its scheduling
    /// point, its own (unlimited) scaled output `C_k z`, and its trim command.
    last_c: SMatrix<f64, NIO, NK>,
    last_du: SVector<f64, NIO>,
    last_trim: Input,
    last_h: f64,
    node_gamma: Vec<f64>,
    gamma: f64,
    point: SchedulePoint,
    /// The trim input at the envelope centre: held when a step is not finite.
    u_trim: Input,
    status: ControllerStatus,
}

impl HinfSchedule {
    /// Builds the controller from a loaded schedule; `plant` gives the limits and the trim
    /// (the envelope centre).
    pub fn new(s: &Schedule, plant: &Plant) -> Result<Self, ScheduleError> {
        let interp = Interpolator::new(s)?;
        let g = &s.grid;
        let centre = (
            g.mach[g.mach.len() / 2],
            g.weight_lb[g.weight_lb.len() / 2],
            g.alt_ft[g.alt_ft.len() / 2],
        );
        let t = super::design::trim_point(plant, centre.0, centre.1, centre.2, None)?;
        Ok(Self {
            interp,
            predictor: None,
            m: Box::default(),
            x: SVector::zeros(),
            input_scale: s.weights.input_scale,
            output_scale: s.weights.output_scale,
            limits: plant.vehicle.limits,
            rate_limit: None,
            last_u: None,
            last_c: SMatrix::zeros(),
            last_du: SVector::zeros(),
            last_trim: [0.0; 4],
            last_h: 0.0,
            node_gamma: s.nodes.iter().map(|n| n.gamma).collect(),
            gamma: s.gamma,
            point: SchedulePoint {
                at: [centre.0, centre.1, centre.2],
                clamped: false,
                nearest: 0,
            },
            u_trim: t.input,
            status: ControllerStatus {
                sched_index: u64::MAX,
                ..Default::default()
            },
        })
    }

    /// Loads the artifact at `path` and builds the controller; refuses a corrupt, truncated
    /// or stale file with a one-line error.
    pub fn load(path: &Path, plant: &Plant) -> Result<Self, ScheduleError> {
        let s = artifact::load(path, None)?;
        if !artifact::is_current(&s) {
            return Err(ScheduleError::Artifact(format!(
                "{}: built from other vehicle data or code (input hash mismatch); rebuild it with `ghv design schedule --out {}`",
                path.display(),
                path.display()
            )));
        }
        Self::new(&s, plant)
    }

    /// Evaluates the schedule every `n` ticks and predicts the gains in between (1 or 0:
    /// every tick, the exact schedule).
    pub fn set_schedule_every_ticks(&mut self, n: u64) {
        self.predictor = (n > 1).then(|| {
            Box::new(GainPredictor {
                every_ticks: n,
                cur: PackedEntries::default(),
                prev: PackedEntries::default(),
                now: PackedEntries::default(),
                cur_seq: None,
                prev_seq: None,
            })
        });
    }

    /// Sets per-channel rate limits (units per second) or removes them.
    pub fn set_rate_limits(&mut self, r: Option<[f64; 4]>) {
        self.rate_limit = r;
    }

    /// Gamma of the node nearest the last scheduling point.
    pub fn nearest_gamma(&self) -> f64 {
        self.node_gamma
            .get(self.point.nearest)
            .copied()
            .unwrap_or(self.gamma)
    }

    /// The last scheduling point (clamped) and whether it was clamped.
    pub fn schedule_point(&self) -> SchedulePoint {
        self.point
    }

    /// The controller and trim of the last step: interpolated, or predicted between
    /// schedule evaluations.
    pub fn gains(&self) -> &NodeMatrices {
        &self.m
    }

    /// The controller state (scaled units, ZDG coordinates).
    pub fn state(&self) -> &SVector<f64, NK> {
        &self.x
    }

    /// Resets the controller state and the rate limiter.
    pub fn reset(&mut self) {
        self.x = SVector::zeros();
        self.last_u = None;
    }

    /// One Tustin step of the controller `(a, b, c)` from state `x` with error `e`: returns
    /// the output and advances `x`. `None` if `I - dt/2 A` is singular.
    pub fn tustin_step(
        a: &SMatrix<f64, NK, NK>,
        b: &SMatrix<f64, NK, NIO>,
        c: &SMatrix<f64, NIO, NK>,
        x: &mut SVector<f64, NK>,
        e: &SVector<f64, NIO>,
        dt: f64,
    ) -> Option<SVector<f64, NIO>> {
        let h = 0.5 * dt;
        let m = SMatrix::<f64, NK, NK>::identity() - a * h;
        let rhs = *x + b * e * h;
        let z = m.lu().solve(&rhs)?;
        let u = c * z;
        *x = z * 2.0 - *x;
        Some(u)
    }
}

/// The gains between schedule evaluations ([`HinfSchedule::set_schedule_every_ticks`]).
#[derive(Debug, Clone)]
struct GainPredictor {
    every_ticks: u64,
    /// The last evaluation and the one before it, with their bus sequence numbers.
    cur: PackedEntries,
    prev: PackedEntries,
    cur_seq: Option<u64>,
    prev_seq: Option<u64>,
    /// This tick's prediction.
    now: PackedEntries,
}

impl GainPredictor {
    /// This tick's gains into `out`: evaluated on an update tick (a multiple of
    /// `every_ticks`, the first tick, or after a gap in the sequence), where it returns the
    /// point of the evaluation, and predicted otherwise.
    fn step(
        &mut self,
        interp: &Interpolator,
        m: &Measurement,
        out: &mut NodeMatrices,
    ) -> Option<SchedulePoint> {
        let seq = m.seq;
        let due = self.cur_seq.is_none_or(|c| {
            seq.is_multiple_of(self.every_ticks) || seq <= c || seq - c >= self.every_ticks
        });
        if due {
            std::mem::swap(&mut self.prev, &mut self.cur);
            self.prev_seq = self.cur_seq;
            let point = interp.eval_packed(m.mach, m.weight_lb, m.alt_ft, &mut self.cur);
            self.cur_seq = Some(seq);
            interp.unpack(&self.cur, out);
            return Some(point);
        }
        if let (Some(c), Some(p)) = (self.cur_seq, self.prev_seq) {
            if c > p {
                let f = (seq - c) as f64 / (c - p) as f64;
                self.now.extrapolate(&self.cur, &self.prev, f);
                interp.unpack(&self.now, out);
            }
        }
        None
    }
}

impl Controller for HinfSchedule {
    fn boxed_clone(&self) -> Option<Box<dyn Controller>> {
        Some(Box::new(self.clone()))
    }

    fn name(&self) -> &'static str {
        "hinf-schedule"
    }

    fn step(&mut self, m: &Measurement, r: &InnerLoopRef, dt_s: f64) -> SurfaceCommand {
        let t0 = std::time::Instant::now();
        match self.predictor.as_deref_mut() {
            None => {
                self.point = self
                    .interp
                    .eval_into(m.mach, m.weight_lb, m.alt_ft, &mut self.m)
            }
            // Between evaluations the point stays the last evaluation's.
            Some(g) => {
                if let Some(p) = g.step(&self.interp, m, &mut self.m) {
                    self.point = p;
                }
            }
        }
        let y = [m.phi_rad, m.theta_rad, m.beta_rad, m.mach];
        let rf = [r.phi_ref_rad, r.theta_ref_rad, r.beta_ref_rad, r.mach_ref];
        let e = SVector::<f64, NIO>::from_fn(|i, _| (rf[i] - y[i]) / self.output_scale[i]);
        let mut health = if self.point.clamped {
            health::DEGRADED
        } else {
            health::OK
        };
        let dt = if dt_s.is_finite() && dt_s > 0.0 {
            dt_s
        } else {
            0.0
        };
        let out = Self::tustin_step(&self.m.a, &self.m.b, &self.m.c, &mut self.x, &e, dt);
        let mut raw = self.m.trim_u;
        self.last_c = self.m.c;
        self.last_trim = self.m.trim_u;
        self.last_h = 0.5 * dt;
        match out {
            Some(du)
                if du.iter().all(|v| v.is_finite()) && self.x.iter().all(|v| v.is_finite()) =>
            {
                self.last_du = du;
                for i in 0..4 {
                    raw[i] += self.input_scale[i] * du[i];
                }
            }
            _ => {
                health = health::FAILED;
                self.x = SVector::zeros();
            }
        }
        if !raw.iter().all(|v| v.is_finite()) {
            health = health::FAILED;
            raw = self.u_trim;
        }
        if let (Some(rl), Some(last)) = (self.rate_limit, self.last_u) {
            for i in 0..4 {
                let d = rl[i] * dt;
                raw[i] = raw[i].clamp(last[i] - d, last[i] + d);
            }
        }
        let (u, flags) = limit_command(&raw, &self.limits);
        self.last_u = Some(u);
        let (mach, weight, alt) = (self.point.at[0], self.point.at[1], self.point.at[2]);
        self.status = ControllerStatus {
            seq: m.seq,
            sim_time_ns: m.sim_time_ns,
            plant_seq: m.source_seq,
            sched_mach: mach,
            sched_weight_lb: weight,
            sched_alt_ft: alt,
            sched_index: self.point.nearest as u64,
            saturation_flags: flags,
            health,
            loop_time_ns: t0.elapsed().as_nanos() as u64,
            deadline_misses: self.status.deadline_misses,
            sched_clamped: u64::from(self.point.clamped),
            nearest_gamma: self.nearest_gamma(),
            ..Default::default()
        };
        let mut c = SurfaceCommand::mixed(m.source_seq, u[0], u[1], u[2], u[3]);
        c.seq = m.seq;
        c.sim_time_ns = m.sim_time_ns;
        c
    }

    fn status(&self) -> ControllerStatus {
        self.status
    }

    /// Conditioning on the applied command (bumpless transfer by back-calculation, Hanus'
    /// realizable reference in the discrete form): the last step computed
    /// `z = M^-1 (x + B e h)` and output `C z`; the error `e_r` that would have produced the
    /// applied command moves `z` by `dz = G D_d^-1 (u_applied - C z)` with `G = M^-1 B h`
    /// and `D_d = C G`, which changes the state along the law's own input directions only
    /// (the modes an error excites anyway, never the ones it cannot reach). The state takes
    /// half of the implied `2 dz` (Tustin's `x <- 2 z - x`): the full step leaves the zero
    /// at `z = -1` of a strictly proper law's Tustin form on the unit circle, and a
    /// cold-started standby then alternates at the Nyquist rate around the applied command
    /// instead of converging. Measured on the climb (runtime/tests/standby_track.rs): a
    /// standby started cold mid-climb takes over 5 s later with a 0.04 deg elevator jump and
    /// 20 s later with 0.0005 deg. Limits: a standby already consistent with what flew (the
    /// same law from the same start) is left alone; a singular `D_d` (no step yet) skips
    /// the tick; it corrects the command of the last step's scheduling point, so a point
    /// moving fast across the grid leaves an error of one tick of interpolation.
    /// Allocation-free.
    fn track(&mut self, applied: &Input) {
        let target = SVector::<f64, NIO>::from_fn(|i, _| {
            (applied[i] - self.last_trim[i]) / self.input_scale[i]
        });
        // Already consistent (a standby running the same law as the one that flies
        // computes the same command): leave the state alone. Injecting the rounding of
        // `(applied - trim) / scale` every tick would seed the controller's own slow or
        // unstable modes, which a standby that does not fly cannot hold down.
        let err = target - self.last_du;
        if err
            .iter()
            .zip(target.iter())
            .all(|(d, t)| d.abs() <= 1e-9 * t.abs().max(1.0))
        {
            self.last_u = Some(*applied);
            return;
        }
        // Back-calculation along the law's own input directions: the error e_r that would
        // have made the last step output the applied command solves D_d (e_r - e) =
        // target - C z, with D_d = C G and G = M^-1 B h the step's input-to-z map.
        let h = self.last_h;
        let m = SMatrix::<f64, NK, NK>::identity() - self.m.a * h;
        let Some(g) = m.lu().solve(&(self.m.b * h)) else {
            return;
        };
        let Some(inv) = (self.last_c * g).try_inverse() else {
            // No step yet (C = 0), or a degenerate point: nothing to condition on.
            return;
        };
        // Half of it: the whole correction leaves the Tustin form's zero at z = -1 of a
        // strictly proper law undamped (a standby that alternates at the Nyquist rate).
        let dz = g * (inv * err);
        if dz.iter().all(|v| v.is_finite()) {
            self.x += dz;
            self.last_du = target;
        }
        // A rate limit continues from what flew, not from the standby's own command.
        self.last_u = Some(*applied);
    }
}
