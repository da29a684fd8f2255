//! A flight digested for its report: read from its log (streamed) or from memory, folded
//! into every figure ([`Digested`]), with its faults and its log's metadata.

use crate::data::{schedule_grid, FlightData};
use crate::digest::{Digest, Digested};
use bus_schema::Fault;
use controller::schedule::Grid;
use ghv_flight::scenario::Scenario;
use std::collections::BTreeMap;
use std::path::Path;

/// A flight digested for its report: every figure folded from its ticks
/// ([`Digested`]), its faults and its log's `ghv.flight` metadata. Reading a log into one
/// holds a bounded part of it, however long the flight.
pub struct Flight {
    /// The fold of the ticks.
    pub digest: Digested,
    /// The faults, in log order (a supervisor's may be added).
    pub faults: Vec<Fault>,
    /// The log's `ghv.flight` metadata (empty for an in-process run).
    pub metadata: BTreeMap<String, String>,
    /// The gain schedule's grid the flight flew, if any.
    pub grid: Option<Grid>,
}

impl Flight {
    /// A flight in memory on the gain schedule `grid`, digested as a log of it would be;
    /// `plot`: keep the rows the plots draw (a nominal twin needs only its spectra).
    pub fn from_data(scn: &Scenario, d: &FlightData, grid: Option<Grid>, plot: bool) -> Self {
        let grid = d.schedule_grid().or(grid);
        let mut g = Digest::new(scn, grid.as_ref(), plot);
        d.feed(&mut g);
        Self {
            digest: g.finish(),
            faults: d.faults.clone(),
            metadata: d.metadata.clone(),
            grid,
        }
    }

    /// Streams the run's MCAP log at `path` (two passes, bounded memory); the grid is the
    /// one the log records, else `grid`; `plot` as for [`Flight::from_data`]. The ticks
    /// of `history` (the plant's `history.csv`) after the log's last one are the span the
    /// log misses (its recorder died): they are judged from the history
    /// ([`Digest::gap_tick`]).
    pub fn from_mcap(
        scn: &Scenario,
        path: &Path,
        grid: Option<Grid>,
        plot: bool,
        history: Option<&Path>,
    ) -> Result<Self, String> {
        let metadata = recorder::tools::metadata(path)
            .map_err(|e| e.to_string())?
            .remove(recorder::tools::FLIGHT_METADATA)
            .unwrap_or_default();
        let grid = schedule_grid(&metadata).or(grid);
        let mut g = Digest::new(scn, grid.as_ref(), plot);
        let pass = crate::stream::stream_log(path, &mut g)?;
        if let (Some(h), Some(last_ns)) = (history, g.last_ns()) {
            ghv_flight::history::for_each_row(h, |x| {
                if x.sim_time_ns > last_ns {
                    g.gap_tick(&x);
                }
            })?;
        }
        Ok(Self {
            digest: g.finish(),
            faults: pass.faults,
            metadata,
            grid,
        })
    }
}
