//! `ghv trim`, `ghv linearize`, `ghv plant derivative`, `ghv vehicle tables`.

use anyhow::{anyhow, bail, Context, Result};
use plant::eom::{INPUT_NAMES, OUTPUT_NAMES, STATE_NAMES};
use plant::oppoint::{check_envelope, OperatingPoint};
use plant::{build_plant, AeroKind, Plant};
use serde_json::json;
use std::path::PathBuf;

/// Options shared by the plant commands.
#[derive(clap::Args, Clone)]
pub struct ModelArgs {
    /// Aerodynamic model: ghv (spline tables), ghv-poly (published fits), stengel-m15.
    #[arg(long, default_value = "ghv", value_parser = parse_kind)]
    pub aero: AeroKind,
    /// Vehicle data folder (vehicle.toml, aero/*.csv, aero_polynomials.json); default: embedded configs/vehicle/ghv.
    #[arg(long)]
    pub vehicle: Option<PathBuf>,
}

fn parse_kind(s: &str) -> Result<AeroKind, String> {
    s.parse()
}

impl ModelArgs {
    /// Builds the plant these options name.
    pub fn plant(&self) -> Result<Plant> {
        build_plant(self.aero, self.vehicle.as_deref()).map_err(|e| anyhow!("{e}"))
    }
}

/// A flight condition given by Mach, altitude and weight.
#[derive(clap::Args, Clone)]
pub struct ConditionArgs {
    /// Mach number.
    #[arg(long, allow_negative_numbers = true)]
    pub mach: Option<f64>,
    /// Altitude, ft.
    #[arg(long = "alt-ft", allow_negative_numbers = true)]
    pub alt_ft: Option<f64>,
    /// Weight, lb.
    #[arg(long = "weight-lb", allow_negative_numbers = true)]
    pub weight_lb: Option<f64>,
}

/// Arguments of `ghv trim`.
#[derive(clap::Args)]
pub struct TrimArgs {
    #[command(flatten)]
    cond: ConditionArgs,
    #[command(flatten)]
    model: ModelArgs,
    /// Print JSON (an operating-point file plus trim figures).
    #[arg(long)]
    json: bool,
}

/// Arguments of `ghv linearize`.
#[derive(clap::Args)]
pub struct LinearizeArgs {
    #[command(flatten)]
    cond: ConditionArgs,
    /// Operating-point JSON file instead of a trim condition.
    #[arg(long = "operating-point", conflicts_with_all = ["mach", "alt_ft", "weight_lb"])]
    operating_point: Option<PathBuf>,
    #[command(flatten)]
    model: ModelArgs,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// `ghv plant ...` subcommands.
#[derive(clap::Subcommand)]
pub enum PlantCommand {
    /// State derivative and derived quantities at an operating point.
    Derivative(DerivativeArgs),
}

/// Arguments of `ghv plant derivative`.
#[derive(clap::Args)]
pub struct DerivativeArgs {
    /// Operating-point JSON file.
    #[arg(long = "operating-point")]
    operating_point: PathBuf,
    #[command(flatten)]
    model: ModelArgs,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

/// `ghv vehicle ...` subcommands.
#[derive(clap::Subcommand)]
pub enum VehicleCommand {
    /// Sample the published polynomial fits onto the spline-table grid as CSV files.
    Tables(TablesArgs),
}

/// Arguments of `ghv vehicle tables`.
#[derive(clap::Args)]
pub struct TablesArgs {
    /// Polynomial file (default: the embedded configs/vehicle/ghv/aero_polynomials.json).
    #[arg(long)]
    polynomials: Option<PathBuf>,
    /// Output folder for the 28 CSV tables.
    #[arg(long)]
    out: PathBuf,
}

fn condition(c: &ConditionArgs) -> Result<(f64, f64, f64)> {
    let need = |v: Option<f64>, flag: &str| v.ok_or_else(|| anyhow!("missing --{flag}"));
    let m = need(c.mach, "mach")?;
    let h = need(c.alt_ft, "alt-ft")?;
    let w = need(c.weight_lb, "weight-lb")?;
    plant::ranges::check_condition(["--mach", "--alt-ft", "--weight-lb"], m, h, w)
        .map_err(|e| anyhow!(e))?;
    Ok((m, h, w))
}

fn trim_at(plant: &Plant, c: &ConditionArgs) -> Result<plant::trim::TrimPoint> {
    let (m, h, w) = condition(c)?;
    let [lo, hi] = plant.aero.mach_range();
    if !(lo..=hi).contains(&m) {
        bail!("--mach {m} is outside the aero data ({lo} to {hi})");
    }
    plant::trim::trim(plant, m, h, w, &Default::default()).map_err(|e| anyhow!("{e}"))
}

/// Runs `ghv trim`.
pub fn trim(a: &TrimArgs) -> Result<()> {
    let plant = a.model.plant()?;
    let t = trim_at(&plant, &a.cond)?;
    let mut op = OperatingPoint::new(&t.state, &t.input);
    op.alpha_deg = Some(t.alpha_deg);
    op.residual_norm = Some(t.residual_norm);
    op.iterations = Some(t.iterations as u64);
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&op)?);
    } else {
        outln!(
            "trimmed in {} iterations, residual {:.2e}\n  alpha {:.4} deg, elevator {:.4} deg, equivalence ratio {:.5}\n  u {:.2} fps, w {:.2} fps, theta {:.6} rad",
            t.iterations,
            t.residual_norm,
            t.alpha_deg,
            t.input[1],
            t.input[3],
            t.state[3],
            t.state[5],
            t.state[7]
        );
    }
    Ok(())
}

fn read_op(path: &std::path::Path) -> Result<OperatingPoint> {
    let text = plant::ranges::read_text(path).map_err(|e| anyhow!(e))?;
    OperatingPoint::from_json(&text, &path.display().to_string()).map_err(|e| anyhow!(e))
}

fn rows<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> Vec<Vec<f64>> {
    (0..R)
        .map(|i| (0..C).map(|j| m[(i, j)]).collect())
        .collect()
}

/// Runs `ghv linearize`.
pub fn linearize(a: &LinearizeArgs) -> Result<()> {
    let plant = a.model.plant()?;
    let (x0, u0) = match &a.operating_point {
        Some(p) => {
            let op = read_op(p)?;
            let (x, u) = op.arrays();
            check_envelope(&plant, &x).map_err(|e| anyhow!("{}: {e}", p.display()))?;
            (x, u)
        }
        None => {
            let t = trim_at(&plant, &a.cond)?;
            (t.state, t.input)
        }
    };
    let lin = plant::linearize::linearize(&plant, &x0, &u0);
    let origin = match &a.operating_point {
        Some(p) => p.display().to_string(),
        None => "the trim condition".into(),
    };
    lin.check_finite().map_err(|e| anyhow!("{origin}: {e}"))?;
    let ev = lin.eigenvalues().map_err(|e| anyhow!("{origin}: A: {e}"))?;
    if a.json {
        let v = json!({
            "x0": x0, "u0": u0,
            "state_names": STATE_NAMES, "input_names": INPUT_NAMES, "output_names": OUTPUT_NAMES,
            "A": rows(&lin.a), "B": rows(&lin.b), "C": rows(&lin.c), "D": rows(&lin.d),
            "eigenvalues": ev.iter().map(|e| json!({"re": e.0, "im": e.1})).collect::<Vec<_>>(),
        });
        outln!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        outln!("eigenvalues of A (13 states):");
        for (re, im) in ev {
            outln!("  {re:+.6e} {im:+.6e}i");
        }
    }
    Ok(())
}

/// Runs `ghv plant derivative`.
pub fn derivative(a: &DerivativeArgs) -> Result<()> {
    let plant = a.model.plant()?;
    let op = read_op(&a.operating_point)?;
    let (x, u) = op.arrays();
    check_envelope(&plant, &x).map_err(|e| anyhow!("{}: {e}", a.operating_point.display()))?;
    let (xdot, derived) = plant.derivative(&x, &u);
    if let Some(v) = xdot.iter().find(|v| !v.is_finite()) {
        bail!(
            "{}: the state derivative has a non-finite entry ({v}): the plant cannot be evaluated at this operating point",
            a.operating_point.display()
        );
    }
    if a.json {
        let v = json!({"state_names": STATE_NAMES, "xdot": xdot, "derived": derived});
        outln!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        for (n, v) in STATE_NAMES.iter().zip(xdot) {
            outln!("  d/dt {n:<10} {v:+.9e}");
        }
        outln!("{}", serde_json::to_string_pretty(&derived)?);
    }
    Ok(())
}

/// Runs `ghv vehicle tables`.
pub fn tables(a: &TablesArgs) -> Result<()> {
    use plant::aero::poly::AeroPolynomials;
    use plant::aero::tables::{AeroTables, TableGrid};
    let poly = match &a.polynomials {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("{}", p.display()))?;
            AeroPolynomials::from_json(&text, &p.display().to_string())?
        }
        None => AeroPolynomials::from_json(plant::model::DEFAULT_POLYNOMIALS_JSON, "<embedded>")?,
    };
    std::fs::create_dir_all(&a.out).with_context(|| format!("{}", a.out.display()))?;
    for (name, text) in AeroTables::csv_from_polynomials(&poly, &TableGrid::default_grid()) {
        let p = a.out.join(name);
        std::fs::write(&p, text).with_context(|| format!("{}", p.display()))?;
    }
    outln!("wrote 28 tables to {}", a.out.display());
    Ok(())
}
