//! The state history (`history.csv`): one row per bus tick, every state, the air data and
//! the applied command. `{:?}` prints each f64 so that it reads back bit for bit, so two
//! files compare equal exactly when the histories do. The plant process streams it to disk
//! while it flies ([`Stream`]), so its memory stays flat however long the flight.

use bus_schema::PlantState;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};

/// The header line, with its newline.
pub fn header() -> String {
    let mut s = String::from("seq,sim_time_ns");
    for n in plant::eom::STATE_NAMES {
        s.push(',');
        s.push_str(n);
    }
    s.push_str(",mach,alpha_rad,beta_rad,applied_aileron_deg,applied_elevator_deg,applied_rudder_deg,applied_equivalence_ratio\n");
    s
}

/// The columns after the states (the header's order): air data and the applied command.
fn air_and_applied(h: &mut PlantState) -> [&mut f64; 7] {
    [
        &mut h.mach,
        &mut h.alpha_rad,
        &mut h.beta_rad,
        &mut h.applied_aileron_deg,
        &mut h.applied_elevator_deg,
        &mut h.applied_rudder_deg,
        &mut h.applied_equivalence_ratio,
    ]
}

/// Appends one row, with its newline.
pub fn row(out: &mut String, h: &PlantState) {
    let _ = write!(out, "{},{}", h.seq, h.sim_time_ns);
    for v in h.state_vector() {
        let _ = write!(out, ",{v:?}");
    }
    let mut c = *h;
    for v in air_and_applied(&mut c) {
        let _ = write!(out, ",{:?}", *v);
    }
    out.push('\n');
}

/// The whole file for an in-memory history.
pub fn csv(history: &[PlantState]) -> String {
    let mut s = header();
    for h in history {
        row(&mut s, h);
    }
    s
}

/// Reads `history.csv` (or a `.partial` one a dead plant left) row by row, handing each
/// back as a [`PlantState`] with the columns the file holds (the rest zero); keeps none.
/// A torn last line (the plant killed mid-write) ends the read; any other bad line is an
/// error naming the file and line.
pub fn for_each_row(path: &Path, mut f: impl FnMut(PlantState)) -> Result<(), String> {
    use std::io::BufRead as _;
    let file = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = std::io::BufReader::new(file).lines().enumerate().peekable();
    let want = header();
    match lines.next() {
        Some((_, Ok(h))) if h == want.trim_end() => {}
        _ => {
            return Err(format!(
                "{}: line 1: not a GHV history (expected the header `{}`)",
                path.display(),
                want.trim_end()
            ))
        }
    }
    while let Some((i, line)) = lines.next() {
        let line = line.map_err(|e| format!("{}: line {}: {e}", path.display(), i + 1))?;
        let v: Vec<&str> = line.split(',').collect();
        let parsed = (v.len() == 22)
            .then(|| {
                let seq = v[0].parse::<u64>().ok()?;
                let t = v[1].parse::<u64>().ok()?;
                let mut x = [0.0; 20];
                for (k, c) in v[2..].iter().enumerate() {
                    x[k] = c.parse::<f64>().ok()?;
                }
                Some((seq, t, x))
            })
            .flatten();
        let Some((seq, sim_time_ns, x)) = parsed else {
            if lines.peek().is_none() {
                break;
            }
            return Err(format!(
                "{}: line {}: not a history row ({} columns)",
                path.display(),
                i + 1,
                v.len()
            ));
        };
        let mut h = PlantState {
            seq,
            sim_time_ns,
            ..Default::default()
        };
        let mut sv = [0.0; 13];
        sv.copy_from_slice(&x[..13]);
        h.set_state_vector(&sv);
        for (f, v) in air_and_applied(&mut h).into_iter().zip(&x[13..]) {
            *f = *v;
        }
        f(h);
    }
    Ok(())
}

/// States per block handed to the writer thread (10 s of flight at 100 Hz).
pub const BLOCK_STATES: usize = 1000;
/// Blocks in flight between the loop and the writer: the loop waits only when the writer
/// is this many blocks (40 s of flight) behind.
pub const BLOCKS: usize = 4;

/// `history.csv` written while the flight goes on: the loop fills fixed blocks of states
/// (no allocation after start-up: the blocks circulate between the loop and a writer
/// thread), the thread formats and appends them to `history.csv.partial`, renamed to
/// `history.csv` when the flight ends. A plant that dies leaves the `.partial` file with
/// every block handed over.
pub struct Stream {
    block: Vec<PlantState>,
    full: Option<SyncSender<Vec<PlantState>>>,
    empty: Receiver<Vec<PlantState>>,
    writer: Option<std::thread::JoinHandle<std::io::Result<()>>>,
    partial: PathBuf,
    path: PathBuf,
}

impl Stream {
    /// Creates `dir/history.csv.partial` and starts the writer thread.
    pub fn create(dir: &Path) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let path = dir.join("history.csv");
        let partial = dir.join("history.csv.partial");
        let mut file = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(&partial)?);
        file.write_all(header().as_bytes())?;
        let (full_tx, full_rx) = sync_channel::<Vec<PlantState>>(BLOCKS);
        let (empty_tx, empty_rx) = sync_channel::<Vec<PlantState>>(BLOCKS + 1);
        for _ in 0..BLOCKS {
            let _ = empty_tx.send(Vec::with_capacity(BLOCK_STATES));
        }
        let writer = std::thread::Builder::new().name("history".into()).spawn(
            move || -> std::io::Result<()> {
                let mut text = String::with_capacity(BLOCK_STATES * 400);
                while let Ok(mut b) = full_rx.recv() {
                    text.clear();
                    for h in &b {
                        row(&mut text, h);
                    }
                    file.write_all(text.as_bytes())?;
                    b.clear();
                    // The loop may be gone already (the last block).
                    let _ = empty_tx.send(b);
                }
                file.flush()?;
                file.into_inner().map_err(|e| e.into_error())?.sync_data()
            },
        )?;
        Ok(Self {
            block: Vec::with_capacity(BLOCK_STATES),
            full: Some(full_tx),
            empty: empty_rx,
            writer: Some(writer),
            partial,
            path,
        })
    }

    /// Appends one state; hands a full block to the writer and takes an empty one.
    pub fn push(&mut self, h: PlantState) {
        self.block.push(h);
        if self.block.len() < BLOCK_STATES {
            return;
        }
        let Ok(next) = self.empty.recv() else {
            // The writer failed: keep the states here; `finish` reports its error.
            return;
        };
        let b = std::mem::replace(&mut self.block, next);
        if let Some(tx) = &self.full {
            let _ = tx.send(b);
        }
    }

    /// Hands over the last states, waits for the writer, renames the file; returns its
    /// path.
    pub fn finish(mut self) -> std::io::Result<PathBuf> {
        let last = std::mem::take(&mut self.block);
        if let Some(tx) = self.full.take() {
            let _ = tx.send(last);
        }
        let res = match self.writer.take().map(|w| w.join()) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(std::io::Error::other("the history writer panicked")),
            None => Ok(()),
        };
        res?;
        std::fs::rename(&self.partial, &self.path)?;
        Ok(self.path.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_streamed_history_equals_the_in_memory_file() {
        let dir = std::env::temp_dir().join(format!("ghv-history-{}", std::process::id()));
        let states: Vec<PlantState> = (0..2_345u64)
            .map(|k| PlantState {
                seq: k,
                sim_time_ns: k * 10_000_000,
                mach: 5.0 + k as f64 * 1e-3,
                alt_ft: 70_000.0 + (k as f64).sqrt(),
                applied_elevator_deg: -(k as f64) / 7.0,
                ..Default::default()
            })
            .collect();
        let mut s = Stream::create(&dir).unwrap();
        for h in &states {
            s.push(*h);
        }
        let p = s.finish().unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), csv(&states));
        assert!(!dir.join("history.csv.partial").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
