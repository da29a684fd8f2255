//! Monte Carlo dispersion campaigns (issue 19): thousands of dispersed flights of a base
//! scenario on every core, each reproducible alone, sliced into shards and merged back
//! into exactly the unsharded rows, on one machine or as a Slurm job array.
//!
//! Data flow: campaign file ([`spec`]) -> per run, the draws of (seed, run index, parameter)
//! ([`draw`], counter-based) written into the run's scenario text (`[dispersion]`,
//! `[sensors]`, `[initial]`) -> the runner's in-process flight and the report's criteria
//! ([`fly`], rayon) -> `rows.csv`/`traces.csv` ([`rows`]) -> summary and report
//! ([`report`], [`stats`]) in an output folder ([`output`], which also merges shards) ->
//! [`slurm`] job arrays. The run's scenario text is what `ghv campaign rerun` flies through
//! the process set, so a rerun's history equals the campaign's row bit for bit.

pub mod draw;
pub mod fly;
pub mod output;
pub mod report;
pub mod rows;
pub mod slurm;
pub mod spec;
pub mod stats;

pub use fly::{history_csv_digest, history_digest, Flyer, Row};
pub use output::{merge, parse_shard, RunOptions};
pub use spec::Campaign;
