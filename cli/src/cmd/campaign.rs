//! `ghv campaign CAMPAIGN.toml [--runs N] [--out DIR] [--shard i/N] [--threads T]`, and
//! `ghv campaign rerun DIR --run K`, `ghv campaign merge DIR... --out OUT`,
//! `ghv campaign slurm CAMPAIGN.toml --array N [--submit [--wait]]`.

use anyhow::{anyhow, bail, Context, Result};
use ghv_campaign::output::{self, RunOptions};
use ghv_campaign::slurm::{self, SlurmJob};
use ghv_campaign::{history_csv_digest, Campaign};
use std::path::{Path, PathBuf};

/// Arguments of `ghv campaign`.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct CampaignArgs {
    /// Rerun, merge or Slurm.
    #[command(subcommand)]
    pub command: Option<CampaignCommand>,
    /// Fly a campaign.
    #[command(flatten)]
    pub fly: FlyArgs,
}

/// Flying a campaign file.
#[derive(clap::Args)]
pub struct FlyArgs {
    /// Campaign file (configs/campaigns/*.toml).
    #[arg(required = true)]
    pub campaign: Option<PathBuf>,
    /// Override the campaign's number of runs.
    #[arg(long)]
    pub runs: Option<u64>,
    /// Output folder (default: runs/campaigns/NAME, or .../shard-I for a shard).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Fly only the deterministic slice I of N (runs I, I+N, I+2N, ...; 0-based).
    #[arg(long)]
    pub shard: Option<String>,
    /// Threads (default: every core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// No progress bar.
    #[arg(long)]
    pub no_progress: bool,
    /// Draw a shard's report plots too (a whole campaign always has them).
    #[arg(long)]
    pub plots: bool,
}

/// `ghv campaign` subcommands.
#[derive(clap::Subcommand)]
pub enum CampaignCommand {
    /// Fly one run of a campaign again through the process set, with its full log and
    /// report, and check its history against the campaign's row.
    Rerun(RerunArgs),
    /// Merge shard folders into exactly the rows of the unsharded campaign.
    Merge(MergeArgs),
    /// Write (and with --submit submit) a Slurm job array of the campaign's shards and a
    /// merge job.
    Slurm(SlurmArgs),
}

/// Arguments of `ghv campaign rerun`.
#[derive(clap::Args)]
pub struct RerunArgs {
    /// The campaign's output folder.
    pub dir: PathBuf,
    /// Run index.
    #[arg(long)]
    pub run: u64,
    /// Output folder (default: DIR/rerun/run-NNNNNN).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Fly it in-process instead of as the process set.
    #[arg(long)]
    pub in_process: bool,
    /// Skip the flight's report.
    #[arg(long)]
    pub no_report: bool,
}

/// Arguments of `ghv campaign merge`.
#[derive(clap::Args)]
pub struct MergeArgs {
    /// Shard folders.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Number of shards expected (default: as the shards say).
    #[arg(long)]
    pub expect: Option<u64>,
}

/// Arguments of `ghv campaign slurm`.
#[derive(clap::Args)]
pub struct SlurmArgs {
    /// Campaign file.
    pub campaign: PathBuf,
    /// Number of array tasks (shards).
    #[arg(long)]
    pub array: u64,
    /// Override the campaign's number of runs.
    #[arg(long)]
    pub runs: Option<u64>,
    /// Output folder, on a filesystem every node sees (default: runs/campaigns/NAME).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// CPUs (threads) per array task.
    #[arg(long, default_value_t = 1)]
    pub cpus_per_task: u64,
    /// Extra sbatch option for both jobs, e.g. --sbatch-option=--partition=short (repeatable).
    #[arg(long = "sbatch-option", allow_hyphen_values = true)]
    pub sbatch_options: Vec<String>,
    /// Submit the jobs (sbatch) after writing them.
    #[arg(long)]
    pub submit: bool,
    /// With --submit: wait until the merge job has ended (sbatch --wait) and exit with its
    /// status.
    #[arg(long, requires = "submit")]
    pub wait: bool,
}

fn default_out(c: &Campaign) -> PathBuf {
    PathBuf::from("runs/campaigns").join(&c.name)
}

/// Runs `ghv campaign`.
pub fn run(a: &CampaignArgs) -> Result<()> {
    match &a.command {
        Some(CampaignCommand::Rerun(r)) => rerun(r),
        Some(CampaignCommand::Merge(m)) => merge(m),
        Some(CampaignCommand::Slurm(s)) => slurm_cmd(s),
        None => fly(&a.fly),
    }
}

fn print_summary(s: &ghv_campaign::report::CampaignSummary, dir: &Path) {
    let [lo, hi] = s.pass_rate_wilson95;
    outln!(
        "  pass rate {}/{} = {:.1} % (95 % Wilson {:.1}-{:.1} %), {} errors",
        s.passed,
        s.runs,
        100.0 * s.pass_rate,
        100.0 * lo,
        100.0 * hi,
        s.errors
    );
    for c in s.criteria.iter().filter(|c| c.failed > 0) {
        outln!(
            "    {}: {} of {} failed (limit {}, max {:.4})",
            c.name,
            c.failed,
            c.evaluated,
            c.limit,
            c.max
        );
    }
    if let Some(d) = s.failure_drivers.first() {
        outln!(
            "  strongest failure driver: {} (Spearman {:+.2})",
            d.parameter,
            d.spearman
        );
    }
    outln!(
        "  rows: {}, summary: {}, report: {}",
        dir.join("rows.csv").display(),
        dir.join("summary.json").display(),
        dir.join("report/campaign.md").display()
    );
}

fn fly(a: &FlyArgs) -> Result<()> {
    let file = a
        .campaign
        .as_ref()
        .ok_or_else(|| anyhow!("a campaign file is required"))?;
    let mut c = Campaign::load(file).map_err(|e| anyhow!(e))?;
    let shard = a
        .shard
        .as_deref()
        .map(output::parse_shard)
        .transpose()
        .map_err(|e| anyhow!(e))?;
    let out = a.out.clone().unwrap_or_else(|| match shard {
        Some((i, _)) => default_out(&c).join(format!("shard-{i}")),
        None => default_out(&c),
    });
    let o = RunOptions {
        runs: a.runs,
        shard,
        threads: a.threads,
        progress: !a.no_progress,
        plots: a.plots,
    };
    let r = output::run(&mut c, &out, &o).map_err(|e| anyhow!(e))?;
    let t = &r.summary.timing;
    outln!(
        "{}: {} runs{} in {:.1} s on {} threads ({:.0} flights per hour)",
        c.name,
        r.rows.len(),
        match shard {
            Some((i, n)) => format!(" (shard {i}/{n} of {})", c.runs),
            None => String::new(),
        },
        t.wall_s,
        t.threads,
        t.flights_per_hour
    );
    print_summary(&r.summary, &out);
    Ok(())
}

fn merge(a: &MergeArgs) -> Result<()> {
    let r = output::merge(&a.dirs, &a.out, a.expect).map_err(|e| anyhow!(e))?;
    let t = &r.summary.timing;
    outln!(
        "{}: merged {} shards, {} runs ({:.1} s of flights summed over the shards, slowest {:.1} s)",
        r.campaign.name,
        t.shards.len(),
        r.rows.len(),
        t.wall_s,
        t.shards.iter().map(|x| x.1).fold(0.0, f64::max)
    );
    print_summary(&r.summary, &a.out);
    Ok(())
}

fn rerun(a: &RerunArgs) -> Result<()> {
    let l = output::load(&a.dir).map_err(|e| anyhow!(e))?;
    let c = &l.campaign;
    if a.run >= c.runs {
        bail!(
            "--run {}: the campaign has runs 0..{} (0-based)",
            a.run,
            c.runs
        );
    }
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| a.dir.join("rerun").join(format!("run-{:06}", a.run)));
    std::fs::create_dir_all(&out).with_context(|| format!("{}", out.display()))?;
    let (scn, _, _) = c.scenario(a.run).map_err(|e| anyhow!(e))?;
    outln!(
        "run {} of {}: scenario {}",
        a.run,
        c.name,
        out.join(ghv_fly::SCENARIO).display()
    );
    let mut opts = ghv_fly::FlyOptions::new(
        &out,
        format!(
            "run {} of campaign `{}` ({})",
            a.run,
            c.name,
            a.dir.display()
        ),
    );
    opts.in_process = a.in_process;
    let f = ghv_fly::fly(&scn, &opts)?;
    crate::cmd::run::print_flight(&f);
    if !a.no_report && f.reportable() {
        crate::cmd::run::report_and_print(&f, false)?;
    }
    crate::cmd::run::check_flight(&f)?;
    let hist = out.join("history.csv");
    let text = std::fs::read_to_string(&hist).with_context(|| format!("{}", hist.display()))?;
    let digest = format!(
        "{:016x}",
        history_csv_digest(&text).map_err(|e| anyhow!("{}: {e}", hist.display()))?
    );
    let row = l
        .rows
        .as_ref()
        .and_then(|rows| rows.iter().find(|r| r.run == a.run));
    match row {
        Some(r) if r.digest == digest => outln!(
            "  history identical to the campaign's row {} (digest {digest})",
            a.run
        ),
        Some(r) => bail!(
            "the rerun's history (digest {digest}) differs from the campaign's row {} (digest {})",
            a.run,
            r.digest
        ),
        None => outln!(
            "  history digest {digest} (no row {} in {} to compare with)",
            a.run,
            a.dir.join("rows.csv").display()
        ),
    }
    Ok(())
}

fn slurm_cmd(a: &SlurmArgs) -> Result<()> {
    if a.array == 0 || a.array > 100_000 {
        bail!("--array {}: must be within 1..=100000", a.array);
    }
    let mut c = Campaign::load(&a.campaign).map_err(|e| anyhow!(e))?;
    if let Some(r) = a.runs {
        c.runs = r;
    }
    if a.array > c.runs {
        bail!(
            "--array {}: more tasks than the campaign's {} runs",
            a.array,
            c.runs
        );
    }
    let out = a.out.clone().unwrap_or_else(|| default_out(&c));
    std::fs::create_dir_all(&out).with_context(|| format!("{}", out.display()))?;
    let dir = std::fs::canonicalize(&out).with_context(|| format!("{}", out.display()))?;
    // Stale shards of an earlier submission must never be merged into this one.
    let _ = std::fs::remove_dir_all(dir.join("shards"));
    for f in ["rows.csv", "traces.csv", "summary.json", "shard.json"] {
        let _ = std::fs::remove_file(dir.join(f));
    }
    output::write_campaign(&dir, &c).map_err(|e| anyhow!(e))?;
    let job = SlurmJob {
        ghv: std::env::current_exe().context("the ghv executable")?,
        dir: dir.clone(),
        name: c.name.clone(),
        array: a.array,
        cpus_per_task: a.cpus_per_task.max(1),
        sbatch_options: a.sbatch_options.clone(),
    };
    let (shards, merge) = job.write().map_err(|e| anyhow!(e))?;
    outln!(
        "{}: {} runs in {} array tasks; jobs {} and {}",
        c.name,
        c.runs,
        a.array,
        shards.display(),
        merge.display()
    );
    if !a.submit {
        outln!(
            "  submit: A=$(sbatch --parsable {}) && sbatch --dependency=afterany:$A {}",
            shards.display(),
            merge.display()
        );
        return Ok(());
    }
    let array_id = slurm::sbatch(&[], &shards).map_err(|e| anyhow!(e))?;
    let dep = format!("--dependency=afterany:{array_id}");
    outln!("  submitted array job {array_id}");
    if !a.wait {
        let merge_id = slurm::sbatch(&[&dep], &merge).map_err(|e| anyhow!(e))?;
        outln!(
            "  submitted merge job {merge_id} (after every task); the merged rows will be in {}",
            dir.join("rows.csv").display()
        );
        return Ok(());
    }
    let t0 = std::time::Instant::now();
    let (merge_id, code) = slurm::sbatch_wait(&[&dep], &merge).map_err(|e| anyhow!(e))?;
    let log = dir.join("slurm/merge.out");
    let tail = std::fs::read_to_string(&log).unwrap_or_default();
    outln!(
        "  merge job {merge_id} ended with exit code {code} after {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    if code != 0 || !dir.join("rows.csv").exists() {
        let last = tail
            .lines()
            .rev()
            .find(|l| l.starts_with("error:"))
            .unwrap_or("(no error line; see the log)");
        bail!(
            "the Slurm campaign did not merge (job {merge_id}, exit {code}): {last} [log {}; task logs {}/slurm/shard-*.out]",
            log.display(),
            dir.display()
        );
    }
    out!("{tail}");
    Ok(())
}
