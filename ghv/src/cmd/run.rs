//! `ghv run [SCENARIO.toml] [--mode lockstep|realtime] [--controller NAME] [--out DIR] [--in-process]`.

use anyhow::{anyhow, bail, Context, Result};
use ghv::runner::{history_csv, run_in_process, setup};
use ghv::scenario::{Mode, Scenario, DEFAULT_SCENARIO};
use std::path::PathBuf;

/// Arguments of `ghv run`.
#[derive(clap::Args)]
pub struct RunArgs {
    /// Scenario file (default: the embedded configs/scenarios/hold_m6.toml).
    pub scenario: Option<PathBuf>,
    /// Override the scenario's mode.
    #[arg(long)]
    pub mode: Option<Mode>,
    /// Override the scenario's controller.
    #[arg(long)]
    pub controller: Option<String>,
    /// Output folder.
    #[arg(long, default_value = "runs/latest")]
    pub out: PathBuf,
    /// Step plant, controller and guidance in this process, without the bus.
    #[arg(long)]
    pub in_process: bool,
}

/// Loads the scenario named by the arguments, with overrides applied and validated.
pub fn scenario(a: &RunArgs) -> Result<Scenario> {
    let mut s = match &a.scenario {
        Some(p) => Scenario::load(p).map_err(|e| anyhow!(e))?,
        None => Scenario::from_toml(DEFAULT_SCENARIO, "<embedded hold_m6.toml>")
            .map_err(|e| anyhow!(e))?,
    };
    if let Some(m) = a.mode {
        s.mode = m;
    }
    if let Some(c) = &a.controller {
        if !controller::control::CONTROLLERS.contains(&c.as_str()) {
            bail!(
                "--controller: unknown controller `{c}` (available: {})",
                controller::control::CONTROLLERS.join(", ")
            );
        }
        s.controller = c.clone();
    }
    Ok(s)
}

/// Runs `ghv run`.
pub fn run(a: &RunArgs) -> Result<()> {
    let scn = scenario(a)?;
    if !a.in_process {
        bail!("the multi-process runtime is not built yet; run with --in-process");
    }
    if scn.mode == Mode::Realtime {
        bail!("--in-process runs lockstep only (it has no wall-clock deadlines)");
    }
    let mut s = setup(&scn, &scn.controller).map_err(|e| anyhow!(e))?;
    let t0 = std::time::Instant::now();
    let out = run_in_process(&mut s, scn.ticks());
    let wall = t0.elapsed().as_secs_f64();
    std::fs::create_dir_all(&a.out).with_context(|| format!("{}", a.out.display()))?;
    let hist = a.out.join("history.csv");
    std::fs::write(&hist, history_csv(&out.history))
        .with_context(|| format!("{}", hist.display()))?;
    let first = &out.history[0];
    let last = out.history.last().unwrap_or(first);
    let finite = out
        .history
        .iter()
        .all(|h| h.state_vector().iter().all(|v| v.is_finite()));
    println!(
        "{}: {} ticks in-process, {:.1} s simulated in {:.3} s wall ({:.0}x real time)",
        scn.name,
        scn.ticks(),
        scn.duration_s,
        wall,
        scn.duration_s / wall.max(1e-9)
    );
    println!(
        "  altitude {:.1} -> {:.1} ft, Mach {:.4} -> {:.4}, phi {:.2e} rad, beta {:.2e} rad at the end",
        first.alt_ft, last.alt_ft, first.mach, last.mach, last.phi_rad, last.beta_rad
    );
    println!("  history: {}", hist.display());
    if !finite {
        bail!("the run produced non-finite states; see {}", hist.display());
    }
    Ok(())
}
