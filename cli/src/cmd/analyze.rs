//! `ghv analyze modes`: the chapter-4 mode analysis (numerics in `plant::modes`) written
//! as JSON and CSV and drawn as PNG plots like thesis Figures 13, 14, 18, 19 and 20.

use anyhow::{bail, Context, Result};
use ghv_report::modes::{
    eigenvalues_csv, norms_csv, plot_eigenvalues, plot_eigenvectors, plot_norms,
};
use plant::modes::{sweep, Axis, SweepOptions};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use super::plant::ModelArgs;

/// `ghv analyze` subcommands.
#[derive(clap::Subcommand)]
pub enum AnalyzeCommand {
    /// Chapter-4 mode analysis: eigenvalues, eigenvectors, classification and block norms vs Mach.
    Modes(ModesArgs),
}

/// Arguments of `ghv analyze modes`.
#[derive(clap::Args)]
pub struct ModesArgs {
    /// Output folder for modes.json, eigenvalues.csv, norms.csv and the PNG plots.
    #[arg(long, default_value = "runs/modes")]
    pub out: PathBuf,
    /// First Mach number of the sweep.
    #[arg(
        long = "mach-start",
        default_value_t = 2.0,
        allow_negative_numbers = true
    )]
    pub mach_start: f64,
    /// Last Mach number of the sweep (included).
    #[arg(
        long = "mach-end",
        default_value_t = 23.0,
        allow_negative_numbers = true
    )]
    pub mach_end: f64,
    /// Mach step of the sweep.
    #[arg(
        long = "mach-step",
        default_value_t = 0.25,
        allow_negative_numbers = true
    )]
    pub mach_step: f64,
    /// Trim altitude, ft.
    #[arg(
        long = "alt-ft",
        default_value_t = 70_000.0,
        allow_negative_numbers = true
    )]
    pub alt_ft: f64,
    /// Trim weight, lb.
    #[arg(
        long = "weight-lb",
        default_value_t = 225_000.0,
        allow_negative_numbers = true
    )]
    pub weight_lb: f64,
    /// TrueType font for plot text (default: the embedded DejaVu Sans).
    #[arg(long)]
    pub font: Option<PathBuf>,
    /// Write only the JSON and CSV files, no plots.
    #[arg(long = "no-plots")]
    pub no_plots: bool,
    #[command(flatten)]
    model: ModelArgs,
}

/// Runs `ghv analyze`.
pub fn run(c: &AnalyzeCommand) -> Result<()> {
    match c {
        AnalyzeCommand::Modes(a) => modes(a),
    }
}

fn modes(a: &ModesArgs) -> Result<()> {
    let opts = SweepOptions {
        mach_start: a.mach_start,
        mach_end: a.mach_end,
        mach_step: a.mach_step,
        alt_ft: a.alt_ft,
        weight_lb: a.weight_lb,
    };
    // Validate before any slow work or file output.
    opts.machs()?;
    if !a.no_plots {
        ghv_report::plot::register_font(a.font.as_deref()).map_err(|e| anyhow::anyhow!(e))?;
    }
    let plant = a.model.plant()?;
    let t0 = Instant::now();
    let sw = sweep(&plant, &opts)?;
    let t_sweep = t0.elapsed();
    if sw.points.is_empty() {
        bail!(
            "no Mach number of {}..{} could be trimmed at {} ft, {} lb (first reason: {})",
            opts.mach_start,
            opts.mach_end,
            opts.alt_ft,
            opts.weight_lb,
            sw.skipped.first().map_or("none", |s| s.reason.as_str())
        );
    }
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create output folder {}", a.out.display()))?;
    write(
        &a.out.join("modes.json"),
        &serde_json::to_string_pretty(&sw)?,
    )?;
    write(&a.out.join("eigenvalues.csv"), &eigenvalues_csv(&sw))?;
    write(&a.out.join("norms.csv"), &norms_csv(&sw))?;
    let t1 = Instant::now();
    if !a.no_plots {
        for axis in [Axis::Longitudinal, Axis::Lateral] {
            let name = axis.name();
            let p = a.out.join(format!("{name}_eigenvalues.png"));
            plot_eigenvalues(&sw, axis, &p)
                .map_err(|e| anyhow::anyhow!("drawing {}: {e}", p.display()))?;
            let p = a.out.join(format!("{name}_eigenvectors.png"));
            plot_eigenvectors(&sw, axis, &p)
                .map_err(|e| anyhow::anyhow!("drawing {}: {e}", p.display()))?;
        }
        let p = a.out.join("norms.png");
        plot_norms(&sw, &p).map_err(|e| anyhow::anyhow!("drawing {}: {e}", p.display()))?;
    }
    // writeln instead of println so a closed pipe (`| head`) is an error, not a panic.
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "mode analysis: {} Mach points analysed, {} skipped; sweep {:.2} s, plots {:.2} s -> {}",
        sw.points.len(),
        sw.skipped.len(),
        t_sweep.as_secs_f64(),
        t1.elapsed().as_secs_f64(),
        a.out.display()
    )?;
    for s in &sw.skipped {
        writeln!(out, "  skipped Mach {:.2}: {}", s.mach, s.reason)?;
    }
    Ok(())
}

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}
