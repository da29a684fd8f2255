//! `ghv log info | export | recover`.

use anyhow::{anyhow, Result};
use std::path::PathBuf;

/// `ghv log` subcommands.
#[derive(clap::Subcommand)]
pub enum LogCommand {
    /// Channels, message counts, duration and gaps of a log, and how its times are stamped.
    Info {
        /// MCAP log.
        log: PathBuf,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Export every topic of a log as CSV (one file per topic).
    Export {
        /// MCAP log.
        log: PathBuf,
        /// Output folder.
        #[arg(long = "csv")]
        csv: PathBuf,
    },
    /// Rewrite a truncated or corrupt log (e.g. from a killed recorder) into a complete,
    /// indexed file of what verifies; reports what was dropped, fails if nothing is usable.
    Recover {
        /// Possibly truncated MCAP log.
        input: PathBuf,
        /// Output MCAP file.
        output: PathBuf,
    },
}

/// Runs `ghv log`.
pub fn run(c: &LogCommand) -> Result<()> {
    match c {
        LogCommand::Info { log, json } => {
            let i = recorder::tools::info(log).map_err(|e| anyhow!(e))?;
            if *json {
                outln!("{}", serde_json::to_string_pretty(&i)?);
                return Ok(());
            }
            outln!(
                "{}: {} messages, {:.3} s, {}",
                log.display(),
                i.messages,
                i.duration_s,
                if i.has_summary {
                    "finalized"
                } else {
                    "no summary (not finalized)"
                }
            );
            let conv = recorder::tools::convention(log).map_err(|e| anyhow!(e))?;
            outln!("  log time: {}", conv.describe());
            outln!("  starts {} (times below: simulated time, s)", i.start);
            for (name, entries) in &i.metadata {
                outln!("  metadata {name}:");
                for (k, v) in entries {
                    // The grid is long and for tools, the convention's prose is the line
                    // above; the rest is for a person.
                    let prose = name == recorder::logtime::LOG_TIME_METADATA
                        && (k == "log_time" || k == "publish_time");
                    if k != "schedule_grid" && !prose {
                        outln!("    {k}: {v}");
                    }
                }
            }
            for ch in &i.channels {
                outln!(
                    "  {:<20} {:<26} {:>9} msgs  {:>10.3} .. {:>10.3} s  gaps {} (longest {:.3} s){}",
                    ch.topic,
                    ch.schema,
                    ch.count,
                    ch.first_ns as f64 * 1e-9,
                    ch.last_ns as f64 * 1e-9,
                    ch.gaps,
                    ch.longest_interval_ns as f64 * 1e-9,
                    pacing_note(&ch.topic, &i)
                );
            }
            Ok(())
        }
        LogCommand::Export { log, csv } => {
            let files = recorder::tools::export_csv(log, csv).map_err(|e| anyhow!(e))?;
            for (f, n) in files {
                outln!("{f}: {n} rows");
            }
            Ok(())
        }
        LogCommand::Recover { input, output } => {
            let r = recorder::tools::recover(input, output).map_err(|e| anyhow!(e))?;
            outln!(
                "{}: {} messages from {:.3} s to {:.3} s rewritten to {}{}",
                input.display(),
                r.messages,
                r.first_ns as f64 * 1e-9,
                r.last_ns as f64 * 1e-9,
                output.display(),
                if r.input_was_complete {
                    " (input was already complete)"
                } else {
                    ""
                }
            );
            if !r.problems.is_empty() {
                outln!(
                    "  dropped {} chunk(s) or unreadable span(s) and {} message(s) that did not verify; {} problem(s):",
                    r.dropped_chunks,
                    r.dropped_messages,
                    r.problems.len()
                );
                const SHOWN: usize = 20;
                for p in r.problems.iter().take(SHOWN) {
                    outln!("  {p}");
                }
                if r.problems.len() > SHOWN {
                    outln!("  ... and {} more", r.problems.len() - SHOWN);
                }
            }
            Ok(())
        }
    }
}

/// Why a channel's gaps are no loss: heartbeats are paced by the wall clock (each process
/// beats 10 times a wall-clock second), so in a lockstep flight, which runs faster than
/// real time, they are far apart in simulated time and irregular.
fn pacing_note(topic: &str, i: &recorder::tools::LogInfo) -> &'static str {
    let lockstep = i
        .metadata
        .get(recorder::tools::FLIGHT_METADATA)
        .and_then(|m| m.get("mode"))
        .is_some_and(|m| m == "lockstep");
    if topic == "/heartbeat" && lockstep {
        "  [wall-clock paced: 10 Hz per process of wall time, sparse in lockstep's simulated time]"
    } else {
        ""
    }
}
