//! `ghv hinfsyn CASE.json`: optimal H-infinity mixed-sensitivity synthesis for a case file.

use anyhow::{bail, Context};
use controller::synthesis::case::HinfCase;
use controller::synthesis::{hinfsyn, HinfOptions, HinfSolution};
use nalgebra::DMatrix;
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::io::Write as _;

/// Arguments of `ghv hinfsyn`.
#[derive(clap::Args)]
pub struct HinfsynArgs {
    /// Case file in the format of configs/hinf-cases.
    pub case: std::path::PathBuf,
    /// Print the full result (controller matrices, poles) as JSON.
    #[arg(long)]
    pub json: bool,
    /// Relative tolerance of the gamma bisection.
    #[arg(long, default_value_t = 1e-3)]
    pub rtol: f64,
    /// The controller is built at BACKOFF times the best feasible gamma.
    #[arg(long, default_value_t = 1.001)]
    pub backoff: f64,
}

fn matrix(m: &DMatrix<f64>) -> Value {
    Value::Array(
        (0..m.nrows())
            .map(|i| Value::Array((0..m.ncols()).map(|j| json!(m[(i, j)])).collect()))
            .collect(),
    )
}

fn report(case: &HinfCase, args: &HinfsynArgs, sol: &HinfSolution) -> Value {
    let chk = sol.check.as_ref();
    json!({
        "case": case.name,
        "file": args.case.display().to_string(),
        "gamma": sol.gamma,
        "gamma_opt_estimate": sol.gamma_opt_estimate,
        "gamma_lower_bound": sol.gamma_lower,
        "rtol": args.rtol,
        "backoff": args.backoff,
        "gamma_tests": sol.gamma_tests,
        "achieved_norm": chk.and_then(|c| c.achieved_norm),
        "closed_loop_stable": chk.map(|c| c.stable),
        "closed_loop_poles": chk
            .map(|c| c.poles.iter().map(|l| json!([l.re, l.im])).collect::<Vec<_>>()),
        "expected_gamma_opt_full": case.expected.as_ref().map(|e| e.gamma_opt_full),
        "controller": {
            "coordinates": "ZDG central controller; state = estimate of the generalized plant \
                            state [x_G; x_W1; x_W2; x_W3] in the plant's coordinates",
            "states": sol.k.nstates(),
            "Ak": matrix(&sol.k.a),
            "Bk": matrix(&sol.k.b),
            "Ck": matrix(&sol.k.c),
            "Dk": matrix(&sol.k.d),
        },
    })
}

/// Runs `ghv hinfsyn`.
pub fn run(args: &HinfsynArgs) -> anyhow::Result<()> {
    let file = args.case.display().to_string();
    let case = HinfCase::from_path(&args.case)?;
    let gp = case
        .generalized_plant()
        .with_context(|| format!("{file}: building the mixed-sensitivity plant"))?;
    let opts = HinfOptions {
        rtol: args.rtol,
        backoff: args.backoff,
        verify: true,
        ..HinfOptions::default()
    };
    let sol = hinfsyn(&gp.p, gp.nmeas, gp.ncon, &opts)
        .with_context(|| format!("{file}: H-infinity synthesis failed"))?;
    let chk = sol.check.as_ref().context("closed-loop check missing")?;
    let mut out = String::new();
    if args.json {
        out = serde_json::to_string_pretty(&report(&case, args, &sol))?;
        out.push('\n');
    } else {
        let _ = writeln!(out, "case               {}", case.name);
        let _ = writeln!(out, "plant order        {} (generalized)", gp.p.nstates());
        let _ = writeln!(out, "gamma              {:.6}", sol.gamma);
        let _ = writeln!(
            out,
            "gamma_opt in       [{:.6}, {:.6}] after {} tests",
            sol.gamma_lower, sol.gamma_opt_estimate, sol.gamma_tests
        );
        if let Some(e) = &case.expected {
            let _ = writeln!(out, "expected gamma_opt {:.6}", e.gamma_opt_full);
        }
        match chk.achieved_norm {
            Some(n) => writeln!(out, "achieved ||Tzw||   {n:.6}"),
            None => writeln!(out, "achieved ||Tzw||   (loop unstable)"),
        }?;
        let _ = writeln!(out, "closed loop stable {}", chk.stable);
        let kmax = sol
            .k
            .a
            .iter()
            .chain(sol.k.b.iter())
            .chain(sol.k.c.iter())
            .chain(sol.k.d.iter())
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let _ = writeln!(
            out,
            "controller         {} states (ZDG coordinates), max |entry| {kmax:.3e}",
            sol.k.nstates()
        );
    }
    let mut stdout = std::io::stdout().lock();
    match stdout
        .write_all(out.as_bytes())
        .and_then(|()| stdout.flush())
    {
        // A closed pipe (`| head`) is the reader's choice, not a failure of the synthesis.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
        r => r.context("writing to stdout")?,
    }
    if !chk.stable {
        bail!("{file}: the synthesized closed loop is not stable");
    }
    if let Some(n) = chk.achieved_norm {
        if n > sol.gamma * (1.0 + 1e-4) {
            bail!(
                "{file}: achieved norm {n} exceeds gamma {} (1 + 1e-4)",
                sol.gamma
            );
        }
    }
    Ok(())
}
