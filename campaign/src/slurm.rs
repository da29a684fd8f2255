//! A campaign as a Slurm job array: task i of N flies shard i/N into `DIR/shards/i`, and a
//! merge job that depends on the whole array (`afterany`, so it runs even when a task
//! failed) merges them into `DIR`, failing with the missing shards named. `sbatch --wait`
//! on the merge job then returns its exit code (a cancelled `afterok` job would return 0).

use std::path::{Path, PathBuf};
use std::process::Command;

/// What the job needs.
#[derive(Debug, Clone)]
pub struct SlurmJob {
    /// The `ghv` executable (absolute, visible from the compute nodes).
    pub ghv: PathBuf,
    /// Output folder (absolute, on a filesystem the nodes share).
    pub dir: PathBuf,
    /// Campaign name (job names).
    pub name: String,
    /// Array tasks.
    pub array: u64,
    /// Threads per task (`--cpus-per-task`).
    pub cpus_per_task: u64,
    /// Extra `#SBATCH` options (partition, account, time...), one per line.
    pub sbatch_options: Vec<String>,
}

fn sh_quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+=:,".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

impl SlurmJob {
    /// The array job script.
    pub fn shard_script(&self) -> String {
        let d = self.dir.display().to_string();
        let mut s = String::from("#!/bin/bash\n# Written by `ghv campaign slurm`: task i of the array flies shard i of the campaign.\n");
        s += &format!("#SBATCH --job-name=ghv-{}\n", self.name);
        s += &format!("#SBATCH --array=0-{}\n", self.array - 1);
        s += &format!("#SBATCH --cpus-per-task={}\n", self.cpus_per_task);
        s += &format!("#SBATCH --output={d}/slurm/shard-%a.out\n");
        for o in &self.sbatch_options {
            s += &format!("#SBATCH {o}\n");
        }
        s += "set -euo pipefail\n";
        s += &format!(
            "exec {} campaign {} --shard \"$SLURM_ARRAY_TASK_ID/{}\" --out {}/shards/\"$SLURM_ARRAY_TASK_ID\" --threads {}\n",
            sh_quote(&self.ghv.display().to_string()),
            sh_quote(&format!("{d}/campaign.toml")),
            self.array,
            sh_quote(&d),
            self.cpus_per_task
        );
        s
    }

    /// The merge job script (submitted with `--dependency=afterany:ARRAY`).
    pub fn merge_script(&self) -> String {
        let d = self.dir.display().to_string();
        let mut s = String::from("#!/bin/bash\n# Written by `ghv campaign slurm`: merges the shards once every task has ended; fails naming missing shards.\n");
        s += &format!("#SBATCH --job-name=ghv-{}-merge\n", self.name);
        s += &format!("#SBATCH --output={d}/slurm/merge.out\n");
        for o in &self.sbatch_options {
            s += &format!("#SBATCH {o}\n");
        }
        s += "set -euo pipefail\n";
        let shards: Vec<String> = (0..self.array)
            .map(|i| sh_quote(&format!("{d}/shards/{i}")))
            .collect();
        s += &format!(
            "exec {} campaign merge --expect {} --out {} {}\n",
            sh_quote(&self.ghv.display().to_string()),
            self.array,
            sh_quote(&d),
            shards.join(" ")
        );
        s
    }

    /// Writes both scripts into `DIR/slurm/`; returns their paths.
    pub fn write(&self) -> Result<(PathBuf, PathBuf), String> {
        let sd = self.dir.join("slurm");
        std::fs::create_dir_all(&sd).map_err(|e| format!("{}: {e}", sd.display()))?;
        let a = sd.join("shards.sbatch");
        let b = sd.join("merge.sbatch");
        std::fs::write(&a, self.shard_script()).map_err(|e| format!("{}: {e}", a.display()))?;
        std::fs::write(&b, self.merge_script()).map_err(|e| format!("{}: {e}", b.display()))?;
        Ok((a, b))
    }
}

/// `sbatch --parsable ARGS SCRIPT`: the job id.
pub fn sbatch(args: &[&str], script: &Path) -> Result<String, String> {
    let out = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .arg(script)
        .output()
        .map_err(|e| format!("sbatch: {e} (is Slurm installed? scripts/slurm-local.sh start)"))?;
    let text = String::from_utf8_lossy(&out.stdout).trim().to_string();
    if !out.status.success() {
        return Err(format!(
            "sbatch {}: {} {}",
            script.display(),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    // --parsable prints `jobid` or `jobid;cluster`.
    Ok(text.split(';').next().unwrap_or("").to_string())
}

/// `sbatch --parsable --wait ARGS SCRIPT`: the job id and the job's exit code (sbatch
/// returns it once the job has ended).
pub fn sbatch_wait(args: &[&str], script: &Path) -> Result<(String, i32), String> {
    let out = Command::new("sbatch")
        .arg("--parsable")
        .arg("--wait")
        .args(args)
        .arg(script)
        .output()
        .map_err(|e| format!("sbatch: {e}"))?;
    let id = String::from_utf8_lossy(&out.stdout)
        .lines()
        .next()
        .unwrap_or("")
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_string();
    Ok((id, out.status.code().unwrap_or(1)))
}
