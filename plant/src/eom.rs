//! Equations of motion (flat earth, constant g): eqs. 2-11, 2-16, 2-17 with the aero
//! forces and moments of eqs. 3-2, 3-3, 3-5, 3-6, and a fixed-step RK4 integrator.
//!
//! The spec prints the cross-product matrix of eq. 2-6 and the direction cosine matrix
//! of eq. 2-2 with OCR typos; the code uses the standard rigid-body forms (Stevens &
//! Lewis), and the tests prove them (energy, angular momentum, orthonormality).

use crate::aero::{AeroCoefficients, AeroInput, AeroModel};
use crate::atmosphere::Atmosphere;
use crate::dispersion::{ActuatorDispersion, Dispersion, PlantDispersion};
use crate::units::{rad_to_deg, G0_FTPS2};
use crate::vehicle::{MassProperties, Vehicle};
use serde::Serialize;

/// Number of states.
pub const N_STATES: usize = 13;
/// Number of inputs.
pub const N_INPUTS: usize = 4;
/// Number of linearization outputs.
pub const N_OUTPUTS: usize = 4;

/// State vector `[north_ft, east_ft, alt_ft, u_fps, v_fps, w_fps, phi_rad, theta_rad,
/// psi_rad, p_radps, q_radps, r_radps, weight_lb]`.
pub type State = [f64; N_STATES];
/// Input vector `[aileron_deg, elevator_deg, rudder_deg, equivalence_ratio]`.
pub type Input = [f64; N_INPUTS];

/// State names, in order.
pub const STATE_NAMES: [&str; N_STATES] = [
    "north_ft",
    "east_ft",
    "alt_ft",
    "u_fps",
    "v_fps",
    "w_fps",
    "phi_rad",
    "theta_rad",
    "psi_rad",
    "p_radps",
    "q_radps",
    "r_radps",
    "weight_lb",
];
/// Input names, in order.
pub const INPUT_NAMES: [&str; N_INPUTS] = [
    "aileron_deg",
    "elevator_deg",
    "rudder_deg",
    "equivalence_ratio",
];
/// Output names of the linearization (the controller's feedback), in order.
pub const OUTPUT_NAMES: [&str; N_OUTPUTS] = ["phi_rad", "theta_rad", "beta_rad", "mach"];

/// State indices.
pub mod ix {
    /// North position, ft.
    pub const NORTH: usize = 0;
    /// East position, ft.
    pub const EAST: usize = 1;
    /// Altitude, ft.
    pub const ALT: usize = 2;
    /// Body x velocity, ft/s.
    pub const U: usize = 3;
    /// Body y velocity, ft/s.
    pub const V: usize = 4;
    /// Body z velocity, ft/s.
    pub const W: usize = 5;
    /// Roll angle, rad.
    pub const PHI: usize = 6;
    /// Pitch angle, rad.
    pub const THETA: usize = 7;
    /// Heading, rad.
    pub const PSI: usize = 8;
    /// Roll rate, rad/s.
    pub const P: usize = 9;
    /// Pitch rate, rad/s.
    pub const Q: usize = 10;
    /// Yaw rate, rad/s.
    pub const R: usize = 11;
    /// Weight, lb.
    pub const WEIGHT: usize = 12;
}

/// Input indices.
pub mod iu {
    /// Aileron, deg.
    pub const AILERON: usize = 0;
    /// Elevator, deg.
    pub const ELEVATOR: usize = 1;
    /// Rudder, deg (positive trailing edge right).
    pub const RUDDER: usize = 2;
    /// Equivalence ratio.
    pub const ER: usize = 3;
}

/// Mixes aileron and elevator into left and right elevons (eq. 2-20).
#[inline]
pub fn mix_elevons(aileron_deg: f64, elevator_deg: f64) -> (f64, f64) {
    (aileron_deg + elevator_deg, -aileron_deg + elevator_deg)
}

/// Switches that remove physics, for tests and comparisons.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantOptions {
    /// Aerodynamic forces and moments on.
    pub aero: bool,
    /// Thrust and fuel flow on.
    pub propulsion: bool,
}

impl Default for PlantOptions {
    fn default() -> Self {
        Self {
            aero: true,
            propulsion: true,
        }
    }
}

/// Quantities derived while evaluating the state derivative.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Derived {
    /// Mach number.
    pub mach: f64,
    /// True airspeed, ft/s.
    pub airspeed_fps: f64,
    /// Angle of attack, rad.
    pub alpha_rad: f64,
    /// Sideslip, rad.
    pub beta_rad: f64,
    /// Flight-path angle, rad.
    pub gamma_rad: f64,
    /// Dynamic pressure, lb/ft^2.
    pub qbar_psf: f64,
    /// Air density, slug/ft^3.
    pub rho_slugft3: f64,
    /// Net thrust, lbf.
    pub thrust_lbf: f64,
    /// Fuel flow, lb/s.
    pub fuel_flow_lbps: f64,
    /// C.g. aft of the MRC, ft.
    pub x_cg_ft: f64,
    /// Roll inertia, slug ft^2.
    pub ixx_slug_ft2: f64,
    /// Pitch inertia, slug ft^2.
    pub iyy_slug_ft2: f64,
    /// Yaw inertia, slug ft^2.
    pub izz_slug_ft2: f64,
    /// Left elevon, deg.
    pub left_elevon_deg: f64,
    /// Right elevon, deg.
    pub right_elevon_deg: f64,
    /// Total aerodynamic coefficients (moments about the MRC).
    pub coefficients: AeroCoefficients,
    /// True if an aero table or fit was evaluated outside its data.
    pub aero_extrapolated: bool,
    /// True if the vehicle is at its empty weight (engine out of fuel).
    pub fuel_exhausted: bool,
}

/// Input after position limits, and which channels were limited.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitedInput {
    /// The input actually applied.
    pub input: Input,
    /// Per channel: true if the command was outside its limits (or an elevon was).
    pub saturated: [bool; N_INPUTS],
}

/// The nonlinear plant: vehicle data, aerodynamic model, atmosphere.
#[derive(Debug, Clone)]
pub struct Plant {
    /// Vehicle data.
    pub vehicle: Vehicle,
    /// Aerodynamic model.
    pub aero: AeroModel,
    /// Atmosphere model.
    pub atmosphere: Atmosphere,
    /// Physics switches.
    pub options: PlantOptions,
    /// Dispersed aerodynamics, mass properties, propulsion and atmosphere (None: the
    /// nominal plant, evaluated exactly as before dispersions existed).
    pub dispersion: Option<Box<PlantDispersion>>,
    /// Actuator errors, applied by the stepper's applied-input path (None: ideal).
    pub actuator: Option<ActuatorDispersion>,
}

impl Plant {
    /// Builds a plant from its parts.
    pub fn new(vehicle: Vehicle, aero: AeroModel, atmosphere: Atmosphere) -> Self {
        Self {
            vehicle,
            aero,
            atmosphere,
            options: PlantOptions::default(),
            dispersion: None,
            actuator: None,
        }
    }

    /// This plant with the dispersion `d` (the identity leaves it nominal).
    pub fn with_dispersion(mut self, d: &Dispersion) -> Self {
        self.dispersion = d.active().map(Box::new);
        self.actuator = (!d.actuator.is_identity()).then_some(d.actuator);
        self
    }

    /// Air data at `alt_ft` as this plant flies it (its atmosphere dispersion applied).
    #[inline]
    pub fn air_at(&self, alt_ft: f64) -> crate::atmosphere::AirData {
        let air = self.atmosphere.at(alt_ft);
        match self.dispersion.as_deref() {
            None => air,
            Some(d) => d.air(air),
        }
    }

    /// Whether anything is dispersed.
    pub fn is_dispersed(&self) -> bool {
        self.dispersion.is_some() || self.actuator.is_some()
    }

    /// Applies the configured position limits (eq. 2-20 elevons included).
    pub fn apply_limits(&self, u: &Input) -> LimitedInput {
        let l = &self.vehicle.limits;
        let mut out = *u;
        let mut sat = [false; N_INPUTS];
        let clamp = |v: f64, r: [f64; 2], s: &mut bool| {
            *s = v < r[0] || v > r[1];
            v.clamp(r[0], r[1])
        };
        out[iu::AILERON] = clamp(u[iu::AILERON], l.aileron_deg, &mut sat[iu::AILERON]);
        out[iu::ELEVATOR] = clamp(u[iu::ELEVATOR], l.elevator_deg, &mut sat[iu::ELEVATOR]);
        out[iu::RUDDER] = clamp(u[iu::RUDDER], l.rudder_deg, &mut sat[iu::RUDDER]);
        out[iu::ER] = clamp(u[iu::ER], l.equivalence_ratio, &mut sat[iu::ER]);
        // Elevon limits bind on the mix: scale back aileron first, keeping pitch authority.
        let (le, re) = mix_elevons(out[iu::AILERON], out[iu::ELEVATOR]);
        let [lo, hi] = l.elevon_deg;
        if le < lo || le > hi || re < lo || re > hi {
            let e = out[iu::ELEVATOR].clamp(lo, hi);
            let room = (hi - e).min(e - lo).max(0.0);
            if out[iu::ELEVATOR] != e {
                sat[iu::ELEVATOR] = true;
            }
            out[iu::ELEVATOR] = e;
            if out[iu::AILERON].abs() > room {
                sat[iu::AILERON] = true;
                out[iu::AILERON] = out[iu::AILERON].clamp(-room, room);
            }
        }
        LimitedInput {
            input: out,
            saturated: sat,
        }
    }

    /// Mass properties at `weight_lb`.
    #[inline]
    pub fn mass_properties(&self, weight_lb: f64) -> MassProperties {
        self.vehicle.mass.at(weight_lb)
    }

    /// State derivative at `(x, u)` (inputs used as given: limits are the caller's step).
    #[inline]
    pub fn derivative(&self, x: &State, u: &Input) -> (State, Derived) {
        let g = G0_FTPS2;
        let geo = &self.vehicle.geometry;
        let (uu, vv, ww) = (x[ix::U], x[ix::V], x[ix::W]);
        let (p, q, r) = (x[ix::P], x[ix::Q], x[ix::R]);
        let (phi, theta, psi) = (x[ix::PHI], x[ix::THETA], x[ix::PSI]);
        let weight = x[ix::WEIGHT];
        let vt = (uu * uu + vv * vv + ww * ww).sqrt();
        let alpha = ww.atan2(uu);
        let sin_beta = if vt > 0.0 {
            (vv / vt).clamp(-1.0, 1.0)
        } else {
            0.0
        };
        let beta = sin_beta.asin();
        let mut air = self.atmosphere.at(x[ix::ALT]);
        let disp = self.dispersion.as_deref();
        if let Some(d) = disp {
            air = d.air(air);
        }
        let mach = vt / air.sound_speed_fps;
        let qbar = 0.5 * air.rho_slugft3 * vt * vt;
        let (le, re) = mix_elevons(u[iu::AILERON], u[iu::ELEVATOR]);
        let inv2v = if vt > 0.0 { 0.5 / vt } else { 0.0 };

        // The wind-axis trigonometry from the velocity components themselves (exact
        // identities of alpha = atan2(w, u) and beta = asin(v / V)): four libm calls fewer
        // per derivative, a tenth of its cost.
        let vuw = (uu * uu + ww * ww).sqrt();
        let (ca, sa) = if vuw > 0.0 {
            (uu / vuw, ww / vuw)
        } else {
            (1.0, 0.0)
        };
        let (cb, sb) = if vt > 0.0 {
            (vuw / vt, sin_beta)
        } else {
            (1.0, 0.0)
        };
        let mut coefficients = AeroCoefficients::default();
        let mut extrapolated = false;
        let (mut xa, mut ya, mut za) = (0.0, 0.0, 0.0);
        let (mut la, mut ma, mut na) = (0.0, 0.0, 0.0);
        let fuel_exhausted = weight <= self.vehicle.empty_weight_lb;
        let mut mp = self.mass_properties(weight);
        if let Some(d) = disp {
            d.mass(&mut mp);
        }
        if self.options.aero {
            let inp = AeroInput {
                mach,
                alpha_deg: rad_to_deg(alpha),
                beta_rad: beta,
                left_elevon_deg: le,
                right_elevon_deg: re,
                // Data rudder is positive trailing edge left; the public one right.
                rudder_data_deg: -u[iu::RUDDER],
                elevator_deg: u[iu::ELEVATOR],
                p_hat: p * geo.b_ref_ft * inv2v,
                q_hat: q * geo.c_ref_ft * inv2v,
                r_hat: r * geo.b_ref_ft * inv2v,
            };
            let (c, ext) = match disp {
                None => self.aero.coefficients(&inp),
                Some(d) => self
                    .aero
                    .coefficients_scaled(&inp, &d.aero_scale, &d.total_scale),
            };
            coefficients = c;
            extrapolated = ext;
            let qs = qbar * geo.s_ref_ft2;
            let (drag, side, lift) = (qs * c.cd, qs * c.cy, qs * c.cl_lift);
            // Eq. 3-3: [X Y Z] = H_B^S [-D, Y, -L].
            xa = -drag * ca * cb - side * ca * sb + lift * sa;
            ya = -drag * sb + side * cb;
            za = -drag * cb * sa - side * sa * sb - lift * ca;
            // Eqs. 3-5 and 3-6: moments about the MRC moved to the c.g.
            la = qs * geo.b_ref_ft * c.cl_roll;
            ma = qs * geo.c_ref_ft * c.cm - mp.x_cg_ft * za;
            na = qs * geo.b_ref_ft * c.cn + mp.x_cg_ft * ya;
        }
        let mut prop = if self.options.propulsion && !fuel_exhausted {
            self.vehicle.propulsion.at(mach, qbar, u[iu::ER])
        } else {
            Default::default()
        };
        if let Some(d) = disp {
            prop.thrust_lbf *= d.thrust_scale;
            prop.fuel_flow_lbps *= d.fuel_flow_scale;
        }
        let wdot = -prop.fuel_flow_lbps;
        let m = weight / g;
        let mdot = wdot / g;

        let (sphi, cphi) = phi.sin_cos();
        let (sth, cth) = theta.sin_cos();
        let (spsi, cpsi) = psi.sin_cos();
        let fx = xa + prop.thrust_lbf - m * g * sth;
        let fy = ya + m * g * cth * sphi;
        let fz = za + m * g * cth * cphi;
        // Eq. 2-11: mdot V + m Vdot = F - m (omega x V).
        let mrate = if self.vehicle.dynamics.mass_rate_term {
            mdot / m
        } else {
            0.0
        };
        let udot = fx / m + r * vv - q * ww - mrate * uu;
        let vdot = fy / m + p * ww - r * uu - mrate * vv;
        let wdot_b = fz / m + q * uu - p * vv - mrate * ww;
        // Eq. 2-16 with diagonal inertia: Idot omega + I omegadot = M - omega x (I omega).
        let (ixx, iyy, izz) = (mp.ixx_slug_ft2, mp.iyy_slug_ft2, mp.izz_slug_ft2);
        let (dix, diy, diz) = if self.vehicle.dynamics.inertia_rate_term {
            (mp.dixx_dw * wdot, mp.diyy_dw * wdot, mp.dizz_dw * wdot)
        } else {
            (0.0, 0.0, 0.0)
        };
        let pdot = (la - (izz - iyy) * q * r - dix * p) / ixx;
        let qdot = (ma - (ixx - izz) * r * p - diy * q) / iyy;
        let rdot = (na - (iyy - ixx) * p * q - diz * r) / izz;
        // Inverse of eq. 2-17.
        let phidot = p + (sth / cth) * (q * sphi + r * cphi);
        let thetadot = q * cphi - r * sphi;
        let psidot = (q * sphi + r * cphi) / cth;
        // Body velocity to north-east-down; altitude is minus down.
        let ndot = uu * cth * cpsi
            + vv * (sphi * sth * cpsi - cphi * spsi)
            + ww * (cphi * sth * cpsi + sphi * spsi);
        let edot = uu * cth * spsi
            + vv * (sphi * sth * spsi + cphi * cpsi)
            + ww * (cphi * sth * spsi - sphi * cpsi);
        let hdot = uu * sth - vv * sphi * cth - ww * cphi * cth;

        let xdot = [
            ndot, edot, hdot, udot, vdot, wdot_b, phidot, thetadot, psidot, pdot, qdot, rdot, wdot,
        ];
        let derived = Derived {
            mach,
            airspeed_fps: vt,
            alpha_rad: alpha,
            beta_rad: beta,
            gamma_rad: if vt > 0.0 {
                (hdot / vt).clamp(-1.0, 1.0).asin()
            } else {
                0.0
            },
            qbar_psf: qbar,
            rho_slugft3: air.rho_slugft3,
            thrust_lbf: prop.thrust_lbf,
            fuel_flow_lbps: prop.fuel_flow_lbps,
            x_cg_ft: mp.x_cg_ft,
            ixx_slug_ft2: ixx,
            iyy_slug_ft2: iyy,
            izz_slug_ft2: izz,
            left_elevon_deg: le,
            right_elevon_deg: re,
            coefficients,
            aero_extrapolated: extrapolated,
            fuel_exhausted,
        };
        (xdot, derived)
    }

    /// Linearization outputs `[phi_rad, theta_rad, beta_rad, mach]` at `(x, u)`.
    pub fn outputs(&self, x: &State) -> [f64; N_OUTPUTS] {
        let vt = (x[ix::U].powi(2) + x[ix::V].powi(2) + x[ix::W].powi(2)).sqrt();
        let beta = if vt > 0.0 {
            (x[ix::V] / vt).clamp(-1.0, 1.0).asin()
        } else {
            0.0
        };
        let a = self.air_at(x[ix::ALT]).sound_speed_fps;
        [x[ix::PHI], x[ix::THETA], beta, vt / a]
    }

    /// One classical RK4 step of `dt_s` with the input held; allocates nothing.
    #[inline]
    pub fn rk4_step(&self, x: &mut State, u: &Input, dt_s: f64) {
        let add = |a: &State, k: &State, h: f64| {
            let mut o = *a;
            for i in 0..N_STATES {
                o[i] += h * k[i];
            }
            o
        };
        let (k1, _) = self.derivative(x, u);
        let (k2, _) = self.derivative(&add(x, &k1, 0.5 * dt_s), u);
        let (k3, _) = self.derivative(&add(x, &k2, 0.5 * dt_s), u);
        let (k4, _) = self.derivative(&add(x, &k3, dt_s), u);
        for i in 0..N_STATES {
            x[i] += dt_s / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        // Weight never drops below empty: the engine has nothing left to burn.
        x[ix::WEIGHT] = x[ix::WEIGHT].max(self.vehicle.empty_weight_lb);
    }
}

/// Body-to-NED direction cosine matrix (rows: north, east, down).
pub fn body_to_ned(phi: f64, theta: f64, psi: f64) -> [[f64; 3]; 3] {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = psi.sin_cos();
    [
        [ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
        [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
        [-st, sf * ct, cf * ct],
    ]
}
