//! `ghv design ...`: gain-schedule build, verification, the frozen-controller experiment
//! and the Monte Carlo weight search (library code in `controller::schedule`).

use anyhow::{bail, Context};
use controller::schedule::artifact;
use controller::schedule::design::{build_schedule, BuildOptions};
use controller::schedule::grid::Grid;
use controller::schedule::search::{search_weights, SearchOptions};
use controller::schedule::verify::{self, Summary, VerifyOptions};
use controller::schedule::weights::{default_weights, Weights};
use std::path::PathBuf;
use std::time::Instant;

/// Grid flags (Table 6 by default).
#[derive(clap::Args, Clone)]
pub struct GridArgs {
    /// Mach axis START:STOP:STEP.
    #[arg(long, default_value = "4.9:7.1:0.1")]
    pub mach: String,
    /// Weight axis (lb) START:STOP:STEP.
    #[arg(long, default_value = "160000:230000:5000")]
    pub weight: String,
    /// Altitude axis (ft) START:STOP:STEP.
    #[arg(long, default_value = "68000:92000:2000")]
    pub alt: String,
}

impl GridArgs {
    fn grid(&self) -> anyhow::Result<Grid> {
        Ok(Grid::from_specs(&self.mach, &self.weight, &self.alt)?)
    }
}

/// `ghv design` subcommands.
#[derive(clap::Subcommand)]
pub enum DesignCommand {
    /// Build the gain schedule (trim, linearize, synthesize at every node) on all cores.
    Schedule {
        /// Weights file (default: the embedded configs/weights/default.toml).
        #[arg(long)]
        weights: Option<PathBuf>,
        /// Output artifact (default: `$GHV_SCHEDULE`, else ghv/ghv_schedule.bin in the
        /// user's cache directory, the artifact `ghv run` flies).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Grid.
        #[command(flatten)]
        grid: GridArgs,
    },
    /// Verify a schedule: interpolated controller on the fresh linear plant at every node and
    /// at seeded random off-node points; exits non-zero if any point fails.
    Verify {
        /// Artifact (default: the one `ghv run` flies, see `ghv design schedule --help`).
        schedule: Option<PathBuf>,
        /// Random off-node points.
        #[arg(long, default_value_t = 2000)]
        off_node: usize,
        /// Seed of the off-node points.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Write every point's figures as CSV.
        #[arg(long)]
        csv: Option<PathBuf>,
    },
    /// Load and check a schedule artifact (magic, version, length, checksum, every node's
    /// shapes and values) without verifying it; prints its summary.
    Check {
        /// Artifact (default: the one `ghv run` flies).
        schedule: Option<PathBuf>,
    },
    /// Experiment: one node's controller, frozen, on the plant as Mach or altitude moves away.
    Frozen {
        /// Artifact (default: the one `ghv run` flies, see `ghv design schedule --help`).
        schedule: Option<PathBuf>,
        /// Node Mach.
        #[arg(long, default_value_t = 6.0)]
        mach: f64,
        /// Node weight, lb.
        #[arg(long, default_value_t = 195_000.0)]
        weight: f64,
        /// Node altitude, ft.
        #[arg(long, default_value_t = 80_000.0)]
        alt: f64,
    },
    /// The LQR point design (`lqr-point`) as JSON: trim, gain on the design states, limits:
    /// everything an external controller needs to apply the same law.
    Lqr {
        /// Design Mach.
        #[arg(long, default_value_t = controller::lqr_point::LQR_POINT.0)]
        mach: f64,
        /// Design altitude, ft.
        #[arg(long, default_value_t = controller::lqr_point::LQR_POINT.1)]
        alt_ft: f64,
        /// Design weight, lb.
        #[arg(long, default_value_t = controller::lqr_point::LQR_POINT.2)]
        weight_lb: f64,
        /// JSON on stdout (the only output; accepted for symmetry with the other exports).
        #[arg(long)]
        json: bool,
    },
    /// Write one node's design model and weights as a case file (configs/hinf-cases format,
    /// plus the generalized plant under "P"), e.g. for scripts/slycot_baseline.py.
    ExportCase {
        /// Weights file (default: the embedded default).
        #[arg(long)]
        weights: Option<PathBuf>,
        /// Mach.
        #[arg(long, default_value_t = 6.0)]
        mach: f64,
        /// Weight, lb.
        #[arg(long, default_value_t = 195_000.0)]
        weight: f64,
        /// Altitude, ft.
        #[arg(long, default_value_t = 80_000.0)]
        alt: f64,
        /// Output JSON.
        #[arg(long)]
        out: PathBuf,
    },
    /// Monte Carlo weight search (section 5.3, Figure 27) on a hard node.
    SearchWeights {
        /// Candidates to draw.
        #[arg(long, default_value_t = 200)]
        samples: usize,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Base weights (formulation, scaling, backoff; the seven parameters per channel
        /// are drawn).
        #[arg(long)]
        base: Option<PathBuf>,
        /// Where to write the winner.
        #[arg(long, default_value = "configs/weights/searched.toml")]
        out: PathBuf,
        /// Grid the best candidates are tested on.
        #[command(flatten)]
        grid: GridArgs,
    },
}

fn load_weights(p: &Option<PathBuf>) -> anyhow::Result<Weights> {
    Ok(match p {
        Some(p) => Weights::load(p)?,
        None => default_weights(),
    })
}

/// The artifact named on the command line, else the default one.
fn artifact_path(p: &Option<PathBuf>) -> anyhow::Result<PathBuf> {
    match p {
        Some(p) => Ok(p.clone()),
        None => Ok(controller::schedule::store::default_path()?),
    }
}

fn plant() -> anyhow::Result<plant::Plant> {
    plant::build_plant(plant::AeroKind::Ghv, None).context("building the plant")
}

/// Runs `ghv design`.
pub fn run(c: &DesignCommand) -> anyhow::Result<()> {
    match c {
        DesignCommand::Schedule { weights, out, grid } => schedule(weights, out, grid),
        DesignCommand::Verify {
            schedule,
            off_node,
            seed,
            csv,
        } => verify_schedule(schedule, *off_node, *seed, csv),
        DesignCommand::Check { schedule } => check(schedule),
        DesignCommand::Frozen {
            schedule,
            mach,
            weight,
            alt,
        } => frozen(schedule, *mach, *weight, *alt),
        DesignCommand::Lqr {
            mach,
            alt_ft,
            weight_lb,
            json: _,
        } => lqr_json(*mach, *alt_ft, *weight_lb),
        DesignCommand::ExportCase {
            weights,
            mach,
            weight,
            alt,
            out,
        } => export_case(weights, *mach, *weight, *alt, out),
        DesignCommand::SearchWeights {
            samples,
            seed,
            base,
            out,
            grid,
        } => search(*samples, *seed, base, out, grid),
    }
}

/// `ghv design schedule`: builds the artifact and prints its summary line.
fn schedule(
    weights: &Option<PathBuf>,
    out: &Option<PathBuf>,
    grid: &GridArgs,
) -> anyhow::Result<()> {
    let (w, g, p) = (load_weights(weights)?, grid.grid()?, plant()?);
    let out = &artifact_path(out)?;
    let t0 = Instant::now();
    let s = build_schedule(
        &p,
        &g,
        &w,
        &BuildOptions {
            progress: true,
            ..Default::default()
        },
    )?;
    let dt = t0.elapsed();
    artifact::save(&s, out)?;
    let size = std::fs::metadata(out).map(|m| m.len()).unwrap_or(0);
    outln!(
        "{}: {} nodes ({}x{}x{}), weights `{}` ({:?}), gamma {:.4} = {} x max gamma_opt {:.4} (node {}), built in {:.1} s, {} bytes, inputs {}",
        out.display(),
        g.len(),
        g.mach.len(),
        g.weight_lb.len(),
        g.alt_ft.len(),
        w.name,
        w.formulation,
        s.gamma,
        w.gamma_backoff,
        s.gamma_opt_max,
        s.gamma_opt_argmax,
        dt.as_secs_f64(),
        size,
        &artifact::hex(&s.input_hash)[..16]
    );
    Ok(())
}

/// `ghv design verify`: every node and seeded off-node points; fails if any point fails.
fn verify_schedule(
    schedule: &Option<PathBuf>,
    off_node: usize,
    seed: u64,
    csv: &Option<PathBuf>,
) -> anyhow::Result<()> {
    let schedule = &artifact_path(schedule)?;
    let s = artifact::load(schedule, None)?;
    let p = plant()?;
    let t0 = Instant::now();
    let r = verify::verify(
        &p,
        &s,
        &VerifyOptions {
            off_node,
            seed,
            progress: true,
            nodes: true,
        },
    )?;
    if let Some(path) = csv {
        let mut t = String::from("mach,weight_lb,alt_ft,on_node,abscissa,input_margin,input_w,output_margin,output_w,gain_abscissa,gain_channel,pass\n");
        for x in &r {
            t.push_str(&format!(
                "{},{},{},{},{:.6e},{:.6},{:.4},{:.6},{:.4},{:.6e},{},{}\n",
                x.at[0],
                x.at[1],
                x.at[2],
                x.on_node,
                x.abscissa,
                x.input_margin.0,
                x.input_margin.1,
                x.output_margin.0,
                x.output_margin.1,
                x.gain_abscissa.0,
                x.gain_abscissa.1,
                x.pass()
            ));
        }
        std::fs::write(path, t).with_context(|| path.display().to_string())?;
    }
    let sum = Summary::of(&r).context("no points to verify")?;
    outln!(
        "{} (weights `{}`, gamma {:.4}), verified in {:.1} s",
        schedule.display(),
        s.weights.name,
        s.gamma,
        t0.elapsed().as_secs_f64()
    );
    outln!("{sum}");
    if !sum.pass() {
        bail!(
            "{}: {} of {} points fail the acceptance criteria",
            schedule.display(),
            sum.failed.0 + sum.failed.1,
            r.len()
        );
    }
    outln!("PASS");
    Ok(())
}

/// `ghv design check`: loads and checks an artifact, prints its summary.
fn check(schedule: &Option<PathBuf>) -> anyhow::Result<()> {
    let path = artifact_path(schedule)?;
    let s = artifact::load(&path, None)?;
    outln!(
        "{}: ok: {} nodes ({}x{}x{}), weights `{}`, gamma {:.4}, inputs {}{}",
        path.display(),
        s.nodes.len(),
        s.grid.mach.len(),
        s.grid.weight_lb.len(),
        s.grid.alt_ft.len(),
        s.weights.name,
        s.gamma,
        &artifact::hex(&s.input_hash)[..16],
        if artifact::is_current(&s) {
            ""
        } else {
            " (stale: built from other vehicle data or code)"
        }
    );
    Ok(())
}

/// `ghv design frozen`: one node's controller, frozen, as Mach or altitude moves away.
fn frozen(schedule: &Option<PathBuf>, mach: f64, weight: f64, alt: f64) -> anyhow::Result<()> {
    plant::ranges::check_condition(["--mach", "--alt", "--weight"], mach, alt, weight)
        .map_err(anyhow::Error::msg)?;
    let s = artifact::load(&artifact_path(schedule)?, None)?;
    let p = plant()?;
    let node = s.grid.nearest([mach, weight, alt]);
    let (m0, w0, h0) = s.grid.point(node);
    let mut pts = Vec::new();
    for dm in [-0.2, -0.1, -0.05, -0.02, 0.02, 0.05, 0.1, 0.2] {
        pts.push([m0 + dm, w0, h0]);
    }
    for dh in [
        -4000.0, -2000.0, -1000.0, -500.0, 500.0, 1000.0, 2000.0, 4000.0,
    ] {
        pts.push([m0, w0, h0 + dh]);
    }
    let r = verify::frozen(&p, &s, node, &pts)?;
    outln!(
        "controller of node {node} (M {m0}, {w0} lb, {h0} ft), frozen; weights `{}`",
        s.weights.name
    );
    outln!("   mach   alt_ft   abscissa    in_margin  out_margin  gain20%  stable");
    for x in &r {
        outln!(
            "{:7.3} {:8.0} {:11.3e} {:10.4} {:10.4} {:10.3e}  {}",
            x.at[0],
            x.at[2],
            x.abscissa,
            x.input_margin.0,
            x.output_margin.0,
            x.gain_abscissa.0,
            if x.stable() { "yes" } else { "NO" }
        );
    }
    Ok(())
}

/// `ghv design export-case`: one node's design model, weights and generalized plant as JSON.
fn export_case(
    weights: &Option<PathBuf>,
    mach: f64,
    weight: f64,
    alt: f64,
    out: &std::path::Path,
) -> anyhow::Result<()> {
    plant::ranges::check_condition(["--mach", "--alt", "--weight"], mach, alt, weight)
        .map_err(anyhow::Error::msg)?;
    let w = load_weights(weights)?;
    let p = plant()?;
    let dm = controller::schedule::design::design_model(&p, mach, weight, alt, &w, None)?;
    let gp = controller::schedule::design::generalized_plant(&dm.g, &w)?;
    let m = |x: &nalgebra::DMatrix<f64>| {
        serde_json::Value::Array(
            (0..x.nrows())
                .map(|i| (0..x.ncols()).map(|j| x[(i, j)]).collect::<Vec<_>>().into())
                .collect(),
        )
    };
    let tf = |f: &controller::schedule::weights::FirstOrder| {
        let t = f.tf();
        serde_json::json!({"num": t.num, "den": t.den})
    };
    let v = serde_json::json!({
        "name": format!("ghv_m{mach}_w{weight}_h{alt}_{}", w.name),
        "description": format!("GHV design model (scaled, altitude shift {}) at Mach {mach}, {weight} lb, {alt} ft; weights `{}` ({:?}); P is the generalized plant the schedule synthesizes", controller::schedule::design::INTEGRATOR_SHIFT, w.name, w.formulation),
        "G": {"A": m(&dm.g.a), "B": m(&dm.g.b), "C": m(&dm.g.c), "D": m(&dm.g.d)},
        "W1": w.channels.iter().map(|c| tf(&c.w1)).collect::<Vec<_>>(),
        "W2": w.channels.iter().map(|c| serde_json::json!({"num": [c.w2], "den": [1.0]})).collect::<Vec<_>>(),
        "W3": w.channels.iter().map(|c| tf(&c.w3)).collect::<Vec<_>>(),
        "P": {"A": m(&gp.p.a), "B": m(&gp.p.b), "C": m(&gp.p.c), "D": m(&gp.p.d), "nmeas": gp.nmeas, "ncon": gp.ncon},
    });
    std::fs::write(out, serde_json::to_string_pretty(&v)?)
        .with_context(|| out.display().to_string())?;
    outln!(
        "{}: {}",
        out.display(),
        v["description"].as_str().unwrap_or("")
    );
    Ok(())
}

/// `ghv design search-weights`: the Monte Carlo weight search; writes the winner.
fn search(
    samples: usize,
    seed: u64,
    base: &Option<PathBuf>,
    out: &std::path::Path,
    grid: &GridArgs,
) -> anyhow::Result<()> {
    let b = load_weights(base)?;
    let g = grid.grid()?;
    let p = plant()?;
    let res = search_weights(
        &p,
        &b,
        &g,
        &SearchOptions {
            samples,
            seed,
            progress: true,
            ..Default::default()
        },
    )?;
    outln!("{}", res.report);
    let Some(win) = res.winner else {
        bail!("no candidate stabilized every node of the grid; try more --samples");
    };
    if let Some(d) = out.parent() {
        if !d.as_os_str().is_empty() {
            std::fs::create_dir_all(d).with_context(|| d.display().to_string())?;
        }
    }
    std::fs::write(out, win.to_toml()).with_context(|| out.display().to_string())?;
    outln!("winner written to {}", out.display());
    Ok(())
}

/// `ghv design lqr`: the LQR point design as JSON on stdout.
fn lqr_json(mach: f64, alt_ft: f64, weight_lb: f64) -> anyhow::Result<()> {
    use controller::law::DESIGN_STATES;
    use plant::eom::ix;
    plant::ranges::check_condition(
        ["--mach", "--alt-ft", "--weight-lb"],
        mach,
        alt_ft,
        weight_lb,
    )
    .map_err(anyhow::Error::msg)?;
    let p = plant()?;
    let c = controller::lqr_point::LqrPoint::design(
        &p,
        mach,
        alt_ft,
        weight_lb,
        &controller::lqr_point::LqrWeights::default(),
    )?;
    let (x, u) = c.trim();
    let k = c.gain();
    let l = &p.vehicle.limits;
    let j = serde_json::json!({
        "controller": "lqr-point",
        "design_point": {"mach": mach, "alt_ft": alt_ft, "weight_lb": weight_lb},
        "state_names": plant::eom::STATE_NAMES,
        "design_states": DESIGN_STATES,
        "design_state_names": DESIGN_STATES.map(|i| plant::eom::STATE_NAMES[i]),
        "x_trim": x.as_slice(),
        "u_trim": u,
        "input_names": ["aileron_deg", "elevator_deg", "rudder_deg", "equivalence_ratio"],
        "gain": (0..4).map(|i| (0..9).map(|jj| k[(i, jj)]).collect::<Vec<f64>>()).collect::<Vec<_>>(),
        "law": "u = u_trim - gain * (x[design_states] - x_ref[design_states]) (each row summed left to right), then each of the four inputs clamped to its limits (NaN: mid-range); elevons = (aileron + elevator, -aileron + elevator), not clamped (an elevon past elevon_deg only sets its saturation bit)",
        "track_references": true,
        "v_trim_fps": (x[ix::U] * x[ix::U] + x[ix::V] * x[ix::V] + x[ix::W] * x[ix::W]).sqrt(),
        "target": "x_ref = x_trim, except (with track_references and a reference whose mach_ref is positive): alt_ft = measured alt_ft; u_fps, w_fps = x_trim's * (V_ref / v_trim_fps) with V_ref = mach_ref * (vt_fps / mach) of the measurement; v_fps = V_ref * sin(beta_ref_rad); phi_rad = phi_ref_rad; theta_rad = theta_ref_rad",
        "limits": {
            "aileron_deg": l.aileron_deg,
            "elevator_deg": l.elevator_deg,
            "rudder_deg": l.rudder_deg,
            "equivalence_ratio": l.equivalence_ratio,
            "elevon_deg": l.elevon_deg,
        },
        "closed_loop_abscissa": c.closed_loop_abscissa(),
    });
    outln!("{}", serde_json::to_string_pretty(&j)?);
    Ok(())
}
