//! The schedule artifact and its codec (the only place that knows the byte format).
//!
//! File layout: `b"GHVSCHED"`, format version (u32 LE), payload length (u64 LE), SHA-256 of
//! the payload (32 bytes), then the payload: a bincode 2 (serde, standard config) encoding of
//! [`Schedule`]. Loading checks each in turn, so a foreign, truncated, corrupt, old-format or
//! stale file is refused with one line that says how to rebuild it; nothing panics.
//!
//! Dependency note: bincode is pinned to 2.x. RUSTSEC-2025-0141 flags bincode as unmaintained
//! (2.x receives no more releases and 3.0.0 is a tombstone that does not compile). It is used
//! only here, behind [`encode`] / [`decode`], so replacing it touches this file alone.

use super::grid::Grid;
use super::weights::Weights;
use super::{ScheduleError, NIO, NK};
use crate::synthesis::StateSpace;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::Path;

/// File magic.
pub const MAGIC: &[u8; 8] = b"GHVSCHED";
/// Byte-format version; bump on any change of [`Schedule`].
pub const FORMAT_VERSION: u32 = 1;
/// Version of the design algorithm, part of the input hash (bump when the design changes).
pub const ALGORITHM_VERSION: &str = "schedule-design-1";
const HEADER: usize = 8 + 4 + 8 + 32;
/// Most bytes the decoder may claim for the strings and vectors it allocates (Table 6
/// claims about 17 MB): a forged length inside a payload whose checksum was recomputed is
/// refused before it is allocated.
const MAX_DECODED_BYTES: usize = 256 << 20;
/// Largest artifact read, bytes (Table 6 is about 10 MB; a forged or foreign file is refused
/// before it is read whole).
pub const MAX_ARTIFACT_BYTES: u64 = 1 << 30;

/// One node of the schedule: controller matrices (row-major) and trim values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScheduleNode {
    /// `(mach, weight_lb, alt_ft)`.
    pub point: (f64, f64, f64),
    /// Trim input `[aileron_deg, elevator_deg, rudder_deg, ER]`.
    pub trim_u: [f64; 4],
    /// Trim outputs `[phi, theta, beta, mach]`.
    pub trim_y: [f64; 4],
    /// Trim alpha, deg.
    pub trim_alpha_deg: f64,
    /// `A_k`, 17 x 17, row-major, scaled units.
    pub ak: Vec<f64>,
    /// `B_k`, 17 x 4, row-major.
    pub bk: Vec<f64>,
    /// `C_k`, 4 x 17, row-major.
    pub ck: Vec<f64>,
    /// Gamma the controller was built at.
    pub gamma: f64,
    /// gamma_opt of this node (bisection estimate).
    pub gamma_opt: f64,
}

impl ScheduleNode {
    /// The controller as a state-space system (scaled units, `D = 0`).
    pub fn controller(&self) -> StateSpace {
        StateSpace {
            a: nalgebra::DMatrix::from_row_slice(NK, NK, &self.ak),
            b: nalgebra::DMatrix::from_row_slice(NK, NIO, &self.bk),
            c: nalgebra::DMatrix::from_row_slice(NIO, NK, &self.ck),
            d: nalgebra::DMatrix::zeros(NIO, NIO),
        }
    }
}

/// A built gain schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    /// [`FORMAT_VERSION`] at build time.
    pub format_version: u32,
    /// SHA-256 of the inputs ([`input_hash`]).
    pub input_hash: [u8; 32],
    /// Crate version and algorithm version.
    pub code_version: String,
    /// The grid.
    pub grid: Grid,
    /// The weights (with the input/output scaling).
    pub weights: Weights,
    /// Shift applied to the altitude pole of the design model.
    pub integrator_shift: f64,
    /// Gamma of every controller (the grid-wide policy).
    pub gamma: f64,
    /// Largest node gamma_opt.
    pub gamma_opt_max: f64,
    /// Node where it occurs.
    pub gamma_opt_argmax: u64,
    /// Nodes in grid order.
    pub nodes: Vec<ScheduleNode>,
}

/// `controller <crate version> / <algorithm version>`.
pub fn code_version() -> String {
    format!(
        "controller {} / {ALGORITHM_VERSION}",
        env!("CARGO_PKG_VERSION")
    )
}

/// SHA-256 over the vehicle data (embedded vehicle.toml and polynomials), a probe of the
/// plant model (derivative at two reference states: catches model code changes), the
/// weights, the grid and the code version.
pub fn input_hash(grid: &Grid, weights: &Weights) -> [u8; 32] {
    let mut h = Sha256::new();
    h.update(b"vehicle\0");
    h.update(plant::model::DEFAULT_VEHICLE_TOML.as_bytes());
    h.update(plant::model::DEFAULT_POLYNOMIALS_JSON.as_bytes());
    h.update(b"probe\0");
    if let Ok(p) = plant::build_plant(plant::AeroKind::Ghv, None) {
        for (mach, alt) in [(5.0, 70_000.0), (7.0, 90_000.0)] {
            let a = p.atmosphere.at(alt).sound_speed_fps * mach;
            let mut x = [0.0; plant::eom::N_STATES];
            x[plant::eom::ix::ALT] = alt;
            x[plant::eom::ix::U] = a * 0.999;
            x[plant::eom::ix::W] = a * 0.04;
            x[plant::eom::ix::THETA] = 0.04;
            x[plant::eom::ix::WEIGHT] = 200_000.0;
            let (xd, _) = p.derivative(&x, &[0.1, -8.0, 0.1, 0.3]);
            for v in xd {
                h.update(v.to_le_bytes());
            }
        }
    }
    h.update(b"weights\0");
    h.update(
        serde_json::to_string(weights)
            .unwrap_or_default()
            .as_bytes(),
    );
    h.update(b"grid\0");
    for axis in [&grid.mach, &grid.weight_lb, &grid.alt_ft] {
        h.update((axis.len() as u64).to_le_bytes());
        for v in axis {
            h.update(v.to_le_bytes());
        }
    }
    h.update(b"code\0");
    h.update(code_version().as_bytes());
    h.finalize().into()
}

/// Hex form of a hash.
pub fn hex(h: &[u8; 32]) -> String {
    h.iter().map(|b| format!("{b:02x}")).collect()
}

/// Serializes a schedule to the file format.
pub fn encode(s: &Schedule) -> Result<Vec<u8>, ScheduleError> {
    let payload = bincode::serde::encode_to_vec(s, bincode::config::standard())
        .map_err(|e| ScheduleError::Artifact(format!("encoding the schedule: {e}")))?;
    let mut out = Vec::with_capacity(HEADER + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&Sha256::digest(&payload));
    out.extend_from_slice(&payload);
    Ok(out)
}

fn rebuild_hint(origin: &str) -> String {
    format!("rebuild it with `ghv design schedule --out {origin}`")
}

/// Parses the file format; `origin` names the file in errors. Checks magic, version,
/// length, checksum, then the shapes of every node.
pub fn decode(bytes: &[u8], origin: &str) -> Result<Schedule, ScheduleError> {
    let fail =
        |why: String| ScheduleError::Artifact(format!("{origin}: {why}; {}", rebuild_hint(origin)));
    if bytes.len() >= 8 && &bytes[..8] != MAGIC {
        // Not an artifact at all (a scenario or weights file given as `schedule`, say):
        // writing a schedule over it would destroy the user's file, so no rebuild hint.
        return Err(ScheduleError::Artifact(format!(
            "{origin}: not a GHV schedule artifact (bad magic); point `schedule` at a file `ghv design schedule` wrote, or leave it out for the default one"
        )));
    }
    if bytes.len() < HEADER {
        return Err(fail(format!("truncated header ({} bytes)", bytes.len())));
    }
    let ver = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]);
    if ver != FORMAT_VERSION {
        return Err(fail(format!(
            "format version {ver}, this build reads version {FORMAT_VERSION}"
        )));
    }
    let mut len8 = [0u8; 8];
    len8.copy_from_slice(&bytes[12..20]);
    let len = u64::from_le_bytes(len8);
    let have = (bytes.len() - HEADER) as u64;
    if have != len {
        return Err(fail(if have < len {
            format!("truncated: payload has {have} of {len} bytes")
        } else {
            format!("{} trailing bytes after the payload", have - len)
        }));
    }
    let payload = &bytes[HEADER..];
    if Sha256::digest(payload).as_slice() != &bytes[20..52] {
        return Err(fail("checksum mismatch (corrupt file)".into()));
    }
    let (s, used): (Schedule, usize) = bincode::serde::decode_from_slice(
        payload,
        bincode::config::standard().with_limit::<MAX_DECODED_BYTES>(),
    )
    .map_err(|e| fail(format!("undecodable payload: {e}")))?;
    if used != payload.len() {
        return Err(fail("payload longer than the schedule it encodes".into()));
    }
    validate(&s).map_err(fail)?;
    Ok(s)
}

/// Structural checks of a decoded schedule.
fn validate(s: &Schedule) -> Result<(), String> {
    s.grid.validate().map_err(|e| e.to_string())?;
    s.weights.validate("weights").map_err(|e| e.to_string())?;
    if s.nodes.len() != s.grid.len() {
        return Err(format!(
            "{} nodes for a grid of {}",
            s.nodes.len(),
            s.grid.len()
        ));
    }
    for (i, n) in s.nodes.iter().enumerate() {
        if n.ak.len() != NK * NK || n.bk.len() != NK * NIO || n.ck.len() != NIO * NK {
            return Err(format!("node {i}: controller matrices have the wrong size"));
        }
        let finite =
            n.ak.iter()
                .chain(&n.bk)
                .chain(&n.ck)
                .chain(&n.trim_u)
                .chain(&n.trim_y)
                .all(|v| v.is_finite());
        if !finite {
            return Err(format!("node {i}: non-finite entry"));
        }
        let p = s.grid.point(i);
        if n.point != p {
            return Err(format!(
                "node {i}: point {:?} is not grid point {p:?}",
                n.point
            ));
        }
    }
    Ok(())
}

/// Writes a schedule (creating the parent directory; write to a temp file then rename).
pub fn save(s: &Schedule, path: &Path) -> Result<(), ScheduleError> {
    let bytes = encode(s)?;
    let io = |e: std::io::Error| ScheduleError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    };
    if let Some(d) = path.parent() {
        if !d.as_os_str().is_empty() {
            std::fs::create_dir_all(d).map_err(io)?;
        }
    }
    // A name of its own per writer: tests and processes may build the same artifact at once.
    static WRITERS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = WRITERS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = path.with_extension(format!("bin.{}.{n}.tmp", std::process::id()));
    std::fs::write(&tmp, &bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// Reads a schedule file and checks it; with `expect` also checks that it was built from
/// these inputs (grid + weights + vehicle + code).
pub fn load(path: &Path, expect: Option<&[u8; 32]>) -> Result<Schedule, ScheduleError> {
    let origin = path.display().to_string();
    let bytes = plant::ranges::read_bounded(path, MAX_ARTIFACT_BYTES)
        .map_err(|e| ScheduleError::Artifact(format!("{e}; {}", rebuild_hint(&origin))))?;
    let s = decode(&bytes, &origin)?;
    if let Some(h) = expect {
        if &s.input_hash != h {
            return Err(ScheduleError::Artifact(format!(
                "{origin}: built from other inputs (hash {} , expected {}: vehicle data, weights, grid or code changed); {}",
                &hex(&s.input_hash)[..12],
                &hex(h)[..12],
                rebuild_hint(&origin)
            )));
        }
    }
    Ok(s)
}

/// True if the file's own inputs (its grid and weights) hash to what it carries, i.e. the
/// vehicle data and code have not changed since it was built.
pub fn is_current(s: &Schedule) -> bool {
    input_hash(&s.grid, &s.weights) == s.input_hash
}
