//! Aerodynamic coefficients (eqs. 3-1 and 3-4): the 28 component coefficients of the
//! winged-cone data, evaluated from spline tables ([`tables`]), from the published
//! polynomial fits ([`poly`]), or the Stengel Mach-15 validation fits ([`stengel`]).

pub mod poly;
pub mod stengel;
pub mod tables;

/// The 28 component coefficients, in a fixed order shared by tables and polynomials.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[allow(non_camel_case_types)]
pub enum Coef {
    /// Basic lift.
    CL_a,
    /// Lift, right elevon.
    CL_dre,
    /// Lift, left elevon.
    CL_dle,
    /// Basic drag.
    CD_a,
    /// Drag, right elevon.
    CD_dre,
    /// Drag, left elevon.
    CD_dle,
    /// Drag, rudder.
    CD_dr,
    /// Side force per rad of beta.
    CY_b,
    /// Side force, right elevon.
    CY_dre,
    /// Side force, left elevon.
    CY_dle,
    /// Side force, rudder.
    CY_dr,
    /// Rolling moment per rad of beta.
    Cl_b,
    /// Rolling moment, right elevon.
    Cl_dre,
    /// Rolling moment, left elevon.
    Cl_dle,
    /// Rolling moment, rudder.
    Cl_dr,
    /// Roll damping.
    Cl_p,
    /// Rolling moment due to yaw rate.
    Cl_r,
    /// Basic pitching moment about the MRC.
    Cm_a,
    /// Pitching moment, right elevon.
    Cm_dre,
    /// Pitching moment, left elevon.
    Cm_dle,
    /// Pitching moment, rudder.
    Cm_dr,
    /// Pitch damping.
    Cm_q,
    /// Yawing moment per rad of beta.
    Cn_b,
    /// Yawing moment, right elevon.
    Cn_dre,
    /// Yawing moment, left elevon.
    Cn_dle,
    /// Yawing moment, rudder.
    Cn_dr,
    /// Yawing moment due to roll rate.
    Cn_p,
    /// Yaw damping.
    Cn_r,
}

/// Which surface deflection a coefficient depends on, if any.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Surface {
    /// Depends on Mach and alpha only.
    None,
    /// Right elevon.
    RightElevon,
    /// Left elevon.
    LeftElevon,
    /// Rudder (data convention: positive trailing edge left).
    Rudder,
}

impl Coef {
    /// All coefficients in table order.
    pub const ALL: [Coef; 28] = [
        Coef::CL_a,
        Coef::CL_dre,
        Coef::CL_dle,
        Coef::CD_a,
        Coef::CD_dre,
        Coef::CD_dle,
        Coef::CD_dr,
        Coef::CY_b,
        Coef::CY_dre,
        Coef::CY_dle,
        Coef::CY_dr,
        Coef::Cl_b,
        Coef::Cl_dre,
        Coef::Cl_dle,
        Coef::Cl_dr,
        Coef::Cl_p,
        Coef::Cl_r,
        Coef::Cm_a,
        Coef::Cm_dre,
        Coef::Cm_dle,
        Coef::Cm_dr,
        Coef::Cm_q,
        Coef::Cn_b,
        Coef::Cn_dre,
        Coef::Cn_dle,
        Coef::Cn_dr,
        Coef::Cn_p,
        Coef::Cn_r,
    ];

    /// Name as in the data files (`CL_a`, `Cm_dre`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Coef::CL_a => "CL_a",
            Coef::CL_dre => "CL_dre",
            Coef::CL_dle => "CL_dle",
            Coef::CD_a => "CD_a",
            Coef::CD_dre => "CD_dre",
            Coef::CD_dle => "CD_dle",
            Coef::CD_dr => "CD_dr",
            Coef::CY_b => "CY_b",
            Coef::CY_dre => "CY_dre",
            Coef::CY_dle => "CY_dle",
            Coef::CY_dr => "CY_dr",
            Coef::Cl_b => "Cl_b",
            Coef::Cl_dre => "Cl_dre",
            Coef::Cl_dle => "Cl_dle",
            Coef::Cl_dr => "Cl_dr",
            Coef::Cl_p => "Cl_p",
            Coef::Cl_r => "Cl_r",
            Coef::Cm_a => "Cm_a",
            Coef::Cm_dre => "Cm_dre",
            Coef::Cm_dle => "Cm_dle",
            Coef::Cm_dr => "Cm_dr",
            Coef::Cm_q => "Cm_q",
            Coef::Cn_b => "Cn_b",
            Coef::Cn_dre => "Cn_dre",
            Coef::Cn_dle => "Cn_dle",
            Coef::Cn_dr => "Cn_dr",
            Coef::Cn_p => "Cn_p",
            Coef::Cn_r => "Cn_r",
        }
    }

    /// The deflection this coefficient depends on.
    pub fn surface(self) -> Surface {
        let n = self.name();
        if n.ends_with("_dre") {
            Surface::RightElevon
        } else if n.ends_with("_dle") {
            Surface::LeftElevon
        } else if n.ends_with("_dr") {
            Surface::Rudder
        } else {
            Surface::None
        }
    }

    /// Position in [`Coef::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
}

/// Arguments of an aerodynamic evaluation, in the data's units and conventions.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AeroInput {
    /// Mach number.
    pub mach: f64,
    /// Angle of attack, deg.
    pub alpha_deg: f64,
    /// Sideslip, rad.
    pub beta_rad: f64,
    /// Left elevon, deg, trailing edge up positive.
    pub left_elevon_deg: f64,
    /// Right elevon, deg, trailing edge up positive.
    pub right_elevon_deg: f64,
    /// Rudder in the data convention (trailing edge left positive), deg.
    pub rudder_data_deg: f64,
    /// Elevator (mean elevon), deg; used by the longitudinal-only Stengel fits.
    pub elevator_deg: f64,
    /// Nondimensional roll rate P b / (2V).
    pub p_hat: f64,
    /// Nondimensional pitch rate Q c / (2V).
    pub q_hat: f64,
    /// Nondimensional yaw rate R b / (2V).
    pub r_hat: f64,
}

/// Total force and moment coefficients (moments about the MRC).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct AeroCoefficients {
    /// Lift coefficient (stability axes).
    pub cl_lift: f64,
    /// Drag coefficient (stability axes).
    pub cd: f64,
    /// Side-force coefficient.
    pub cy: f64,
    /// Rolling-moment coefficient.
    pub cl_roll: f64,
    /// Pitching-moment coefficient about the MRC.
    pub cm: f64,
    /// Yawing-moment coefficient about the MRC.
    pub cn: f64,
}

/// Sums the 28 component values into totals as eqs. 3-1 and 3-4 prescribe.
#[inline]
pub fn assemble(c: &[f64; 28], inp: &AeroInput) -> AeroCoefficients {
    use Coef::*;
    let v = |k: Coef| c[k.index()];
    AeroCoefficients {
        cl_lift: v(CL_a) + v(CL_dle) + v(CL_dre),
        cd: v(CD_a) + v(CD_dle) + v(CD_dre) + v(CD_dr),
        cy: v(CY_b) * inp.beta_rad + v(CY_dle) + v(CY_dre) + v(CY_dr),
        cl_roll: v(Cl_b) * inp.beta_rad
            + v(Cl_dle)
            + v(Cl_dre)
            + v(Cl_dr)
            + v(Cl_p) * inp.p_hat
            + v(Cl_r) * inp.r_hat,
        cm: v(Cm_a) + v(Cm_dle) + v(Cm_dre) + v(Cm_dr) + v(Cm_q) * inp.q_hat,
        cn: v(Cn_b) * inp.beta_rad
            + v(Cn_dle)
            + v(Cn_dre)
            + v(Cn_dr)
            + v(Cn_p) * inp.p_hat
            + v(Cn_r) * inp.r_hat,
    }
}

/// Deflection argument of a coefficient.
#[inline]
pub fn deflection_of(surface: Surface, inp: &AeroInput) -> f64 {
    match surface {
        Surface::None => 0.0,
        Surface::RightElevon => inp.right_elevon_deg,
        Surface::LeftElevon => inp.left_elevon_deg,
        Surface::Rudder => inp.rudder_data_deg,
    }
}

/// An aerodynamic model the plant can use.
#[derive(Debug, Clone)]
pub enum AeroModel {
    /// Cubic-spline tables (the default `ghv` model).
    Tables(Box<tables::AeroTables>),
    /// The published polynomial fits evaluated directly (`ghv-poly`, the reference).
    Poly(Box<poly::AeroPolynomials>),
    /// Wang & Stengel longitudinal Mach-15 fits (`stengel-m15`, validation only).
    Stengel(stengel::StengelAero),
}

impl AeroModel {
    /// Total coefficients at `inp`; the flag is true if any table was extrapolated.
    #[inline]
    pub fn coefficients(&self, inp: &AeroInput) -> (AeroCoefficients, bool) {
        match self {
            AeroModel::Tables(t) => t.coefficients(inp),
            AeroModel::Poly(p) => p.coefficients(inp),
            AeroModel::Stengel(s) => (s.coefficients(inp), false),
        }
    }

    /// Total coefficients with the components scaled: `component_scale` per component
    /// ([`Coef::ALL`] order), `total_scale` (lift, drag, pitch) on the totals of a model
    /// without components (Stengel).
    #[inline]
    pub fn coefficients_scaled(
        &self,
        inp: &AeroInput,
        component_scale: &[f64; 28],
        total_scale: &[f64; 3],
    ) -> (AeroCoefficients, bool) {
        match self {
            AeroModel::Tables(t) => t.coefficients_scaled(inp, component_scale),
            AeroModel::Poly(p) => p.coefficients_scaled(inp, component_scale),
            AeroModel::Stengel(s) => {
                let mut c = s.coefficients(inp);
                c.cl_lift *= total_scale[0];
                c.cd *= total_scale[1];
                c.cm *= total_scale[2];
                (c, false)
            }
        }
    }

    /// Mach range the model has data for.
    pub fn mach_range(&self) -> [f64; 2] {
        match self {
            AeroModel::Tables(t) => t.mach_range(),
            AeroModel::Poly(_) => poly::MACH_VALID,
            AeroModel::Stengel(_) => [10.0, 20.0],
        }
    }
}
