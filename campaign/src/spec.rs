//! Campaign files: a base scenario, its dispersions with their distributions, the number
//! of runs and the seed. Every problem is one line naming the file and the field.
//!
//! ```toml
//! name = "climb_aero_mass"
//! scenario = "../scenarios/climb_m5_m7.toml"   # relative to this file
//! runs = 1000
//! seed = 19
//! # duration_s = 300.0                         # optional: shorten the base scenario
//! # plant_integration_hz = 100                 # optional: the base's [rates] value
//! # [controller] kind = "lqr-point" ...        # optional: replaces the scenario's slot
//!
//! [dispersions.aero]
//! lift = { dist = "normal", mean = 1.0, sigma = 0.05 }
//! drag = { dist = "truncated-normal", mean = 1.0, sigma = 0.1, min = 0.8, max = 1.2 }
//! [dispersions.initial]
//! mach_offset = { dist = "uniform", min = -0.05, max = 0.05 }
//! [dispersions.sensors.theta_deg]
//! noise = { dist = "uniform", min = 0.0, max = 0.02 }
//! ```

use crate::draw::{self, Dist};
use ghv_flight::scenario::{Scenario, DEFAULT_SCENARIO};
use std::path::{Path, PathBuf};

/// Where a drawn value goes in the run's scenario.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// `[dispersion.GROUP] FIELD` (a plant dispersion).
    Plant {
        /// Group, e.g. `aero`.
        group: String,
        /// Field, e.g. `lift`.
        field: String,
    },
    /// `[sensors.channels.CHANNEL] FIELD` (noise, bias, disturbance).
    Sensor {
        /// Channel, e.g. `theta_deg`.
        channel: String,
        /// `noise`, `bias` or `disturbance`.
        field: String,
    },
    /// An offset added to `[initial] FIELD`.
    Initial {
        /// `mach`, `alt_ft` or `weight_lb`.
        field: String,
    },
}

/// One dispersed parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Dispersed {
    /// Its path under `dispersions`, e.g. `aero.lift` (the rows' column name).
    pub path: String,
    /// Its distribution.
    pub dist: Dist,
    /// Where it goes.
    pub target: Target,
}

/// A loaded campaign.
#[derive(Debug, Clone)]
pub struct Campaign {
    /// Name.
    pub name: String,
    /// The file, as errors name it.
    pub file: String,
    /// Number of runs.
    pub runs: u64,
    /// Seed of every draw.
    pub seed: u64,
    /// The base scenario as a table, every path in it absolute.
    pub base: toml::Table,
    /// The dispersed parameters, in the order of the rows' columns.
    pub dispersions: Vec<Dispersed>,
    /// Samples per second of the envelope traces.
    pub trace_hz: f64,
    /// The `[dispersions]` table as written (for the output folder's copy).
    pub dispersions_table: toml::Table,
}

/// Initial-condition offsets: (field under `dispersions.initial`, `[initial]` field, range).
pub const INITIAL: [(&str, &str, f64, f64); 3] = [
    ("mach_offset", "mach", -2.0, 2.0),
    ("alt_offset_ft", "alt_ft", -20_000.0, 20_000.0),
    ("weight_offset_lb", "weight_lb", -100_000.0, 100_000.0),
];

/// Sensor fields: (name, range).
pub const SENSOR_FIELDS: [(&str, f64, f64); 3] = [
    ("noise", 0.0, 1e4),
    ("disturbance", 0.0, 1e4),
    ("bias", -1e4, 1e4),
];

/// Keys of the campaign file's top level.
const TOP_KEYS: [&str; 9] = [
    "name",
    "scenario",
    "runs",
    "seed",
    "duration_s",
    "plant_integration_hz",
    "controller",
    "dispersions",
    "trace_hz",
];

/// Keys whose values are paths, in the slots that have them.
const PATH_KEYS: [(&str, &str); 7] = [
    ("guidance", "gains"),
    ("guidance", "cwd"),
    ("controller", "schedule"),
    ("controller", "weights"),
    ("controller", "cwd"),
    ("backup_controller", "schedule"),
    ("backup_controller", "weights"),
];

/// Largest number of runs a campaign may ask for.
pub const MAX_RUNS: u64 = 10_000_000;

fn absolutize(t: &mut toml::Table, section: &str, key: &str, base: &Path) {
    let Some(toml::Value::Table(s)) = t.get_mut(section) else {
        return;
    };
    if let Some(toml::Value::String(p)) = s.get_mut(key) {
        let pb = PathBuf::from(&*p);
        if pb.is_relative() {
            *p = base.join(pb).display().to_string();
        }
    }
}

/// `t` with every path of the slots made absolute against `base`.
fn absolutize_all(t: &mut toml::Table, base: &Path) {
    for (section, key) in PATH_KEYS {
        absolutize(t, section, key, base);
    }
}

/// A TOML syntax error in one line: `line N: message` (the line of the error's span).
fn toml_error(text: &str, e: &toml::de::Error) -> String {
    let msg = e.message().trim().lines().next().unwrap_or("invalid TOML");
    match e.span() {
        Some(s) => {
            let at = s.start.min(text.len());
            let line = text.as_bytes()[..at]
                .iter()
                .filter(|&&b| b == b'\n')
                .count()
                + 1;
            format!("line {line}: {msg}")
        }
        None => msg.to_string(),
    }
}

fn abs_dir(p: &Path) -> PathBuf {
    let d = p.parent().unwrap_or(Path::new("."));
    let d = if d.as_os_str().is_empty() {
        Path::new(".")
    } else {
        d
    };
    std::fs::canonicalize(d).unwrap_or_else(|_| d.to_path_buf())
}

impl Campaign {
    /// Reads a campaign file.
    pub fn load(path: &Path) -> Result<Self, String> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| format!("{file}: {e}"))?;
        Self::from_toml(&text, &file, &abs_dir(path))
    }

    /// Parses campaign text; `dir` is the folder relative paths are read from.
    pub fn from_toml(text: &str, file: &str, dir: &Path) -> Result<Self, String> {
        let bad = |field: &str, msg: String| format!("{file}: {field}: {msg}");
        let t: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| format!("{file}: {}", toml_error(text, &e)))?;
        if let Some(k) = t.keys().find(|k| !TOP_KEYS.contains(&k.as_str())) {
            return Err(bad(
                k,
                format!("unknown field (available: {})", TOP_KEYS.join(", ")),
            ));
        }
        let name = match t.get("name") {
            Some(toml::Value::String(s)) if !s.is_empty() => s.clone(),
            Some(v) => return Err(bad("name", format!("must be a non-empty string, got {v}"))),
            None => return Err(format!("{file}: missing field `name`")),
        };
        let int = |k: &str| int_field(&t, k, file);
        let runs = match int("runs")? {
            None => return Err(format!("{file}: missing field `runs`")),
            Some(r) if r >= 1 && (r as u64) <= MAX_RUNS => r as u64,
            Some(r) => {
                return Err(bad(
                    "runs",
                    format!("must be within 1..={MAX_RUNS}, got {r}"),
                ))
            }
        };
        let seed = match int("seed")? {
            None => 0,
            Some(s) if s >= 0 => s as u64,
            Some(s) => return Err(bad("seed", format!("must be zero or positive, got {s}"))),
        };
        let float = |k: &str| float_field(&t, k, file);
        let trace_hz = float("trace_hz")?.unwrap_or(1.0);
        if !(trace_hz.is_finite() && trace_hz > 0.0 && trace_hz <= 100.0) {
            return Err(bad(
                "trace_hz",
                format!("must be within (0, 100] Hz, got {trace_hz}"),
            ));
        }
        let base = base_table(&t, file, dir)?;
        let mut dispersions_table = toml::Table::new();
        let dispersions = match t.get("dispersions") {
            None => Vec::new(),
            Some(toml::Value::Table(d)) => {
                dispersions_table = d.clone();
                parse_dispersions(d, file)?
            }
            Some(v) => return Err(bad("dispersions", format!("must be a table, got {v}"))),
        };
        Ok(Self {
            name,
            file: file.to_string(),
            runs,
            seed,
            base,
            dispersions,
            trace_hz,
            dispersions_table,
        })
    }

    /// The campaign as a self-contained file (its base scenario beside it as
    /// `base_scenario.toml`), for an output folder: loading it gives the same draws and
    /// the same run scenarios.
    pub fn to_files(&self) -> Result<(String, String), String> {
        let mut t = toml::Table::new();
        t.insert("name".into(), toml::Value::String(self.name.clone()));
        t.insert(
            "scenario".into(),
            toml::Value::String("base_scenario.toml".into()),
        );
        t.insert("runs".into(), toml::Value::Integer(self.runs as i64));
        t.insert("seed".into(), toml::Value::Integer(self.seed as i64));
        t.insert("trace_hz".into(), toml::Value::Float(self.trace_hz));
        t.insert(
            "dispersions".into(),
            toml::Value::Table(self.dispersions_table.clone()),
        );
        Ok((
            toml::to_string(&t).map_err(|e| e.to_string())?,
            toml::to_string(&self.base).map_err(|e| e.to_string())?,
        ))
    }

    /// The scenario text of run `run` and its drawn values (in [`Self::dispersions`] order).
    pub fn run_scenario(&self, run: u64) -> Result<(String, Vec<f64>), String> {
        let mut t = self.base.clone();
        let draws: Vec<f64> = self
            .dispersions
            .iter()
            .map(|d| draw::draw(self.seed, run, &d.path, &d.dist))
            .collect();
        t.insert(
            "name".into(),
            toml::Value::String(format!("{}_run{run:06}", self.name)),
        );
        let table = |t: &mut toml::Table, k: &str| -> Result<toml::Table, String> {
            match t.remove(k) {
                None => Ok(toml::Table::new()),
                Some(toml::Value::Table(s)) => Ok(s),
                Some(v) => Err(format!("scenario: {k}: must be a table, got {v}")),
            }
        };
        let mut disp = table(&mut t, "dispersion")?;
        let mut sensors = table(&mut t, "sensors")?;
        let mut initial = table(&mut t, "initial")?;
        let mut sensors_used = sensor_noise_on(&sensors);
        for (d, &v) in self.dispersions.iter().zip(&draws) {
            match &d.target {
                Target::Plant { group, field } => {
                    let g = disp
                        .entry(group.clone())
                        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                    if let toml::Value::Table(g) = g {
                        g.insert(field.clone(), toml::Value::Float(v));
                    }
                }
                Target::Sensor { channel, field } => {
                    sensors_used = true;
                    let ch = sensors
                        .entry("channels")
                        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                    if let toml::Value::Table(ch) = ch {
                        let c = ch
                            .entry(channel.clone())
                            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                        if let toml::Value::Table(c) = c {
                            c.insert(field.clone(), toml::Value::Float(v));
                        }
                    }
                }
                Target::Initial { field } => {
                    let nominal = match initial.get(field) {
                        Some(toml::Value::Float(f)) => *f,
                        Some(toml::Value::Integer(i)) => *i as f64,
                        _ => return Err(format!("scenario: initial.{field}: missing")),
                    };
                    initial.insert(field.clone(), toml::Value::Float(nominal + v));
                }
            }
        }
        if sensors_used {
            // Each run its own noise realisation, from (seed, run) like every draw.
            let s = draw::key(self.seed, run, "sensors.seed") >> 1;
            sensors.insert("seed".into(), toml::Value::Integer(s as i64));
        }
        if !disp.is_empty() {
            t.insert("dispersion".into(), toml::Value::Table(disp));
        }
        if !sensors.is_empty() {
            t.insert("sensors".into(), toml::Value::Table(sensors));
        }
        t.insert("initial".into(), toml::Value::Table(initial));
        let text = toml::to_string(&t).map_err(|e| e.to_string())?;
        Ok((text, draws))
    }

    /// The parsed scenario of run `run`, as `ghv run` reads the same text from a file.
    pub fn scenario(&self, run: u64) -> Result<(Scenario, String, Vec<f64>), String> {
        let (text, draws) = self.run_scenario(run)?;
        let scn = Scenario::from_toml(&text, &format!("{} run {run}", self.file))?;
        Ok((scn, text, draws))
    }

    /// The runs of shard `index` of `count`: every `count`-th run from `index`.
    pub fn shard_runs(&self, index: u64, count: u64) -> Vec<u64> {
        (index..self.runs).step_by(count as usize).collect()
    }
}

/// Whether the base scenario's `[sensors]` already adds anything.
fn sensor_noise_on(s: &toml::Table) -> bool {
    let Some(toml::Value::Table(ch)) = s.get("channels") else {
        return false;
    };
    ch.values().any(|c| {
        let toml::Value::Table(c) = c else {
            return false;
        };
        ["noise", "disturbance", "bias"]
            .iter()
            .any(|k| match c.get(*k) {
                Some(toml::Value::Float(f)) => *f != 0.0,
                Some(toml::Value::Integer(i)) => *i != 0,
                _ => false,
            })
    })
}

/// The `[dispersions]` section: every leaf a distribution table, at a known path.
fn parse_dispersions(d: &toml::Table, file: &str) -> Result<Vec<Dispersed>, String> {
    let bad = |field: &str, msg: String| format!("{file}: dispersions.{field}: {msg}");
    let groups = [
        "aero",
        "mass",
        "propulsion",
        "atmosphere",
        "actuator",
        "sensors",
        "initial",
    ];
    let mut out = Vec::new();
    for (g, v) in d {
        let toml::Value::Table(gt) = v else {
            return Err(bad(g, format!("must be a table, got {v}")));
        };
        if !groups.contains(&g.as_str()) {
            return Err(bad(
                g,
                format!("unknown group (available: {})", groups.join(", ")),
            ));
        }
        match g.as_str() {
            "sensors" => {
                for (ch, cv) in gt {
                    let path = format!("sensors.{ch}");
                    if !plant::sensors::CHANNELS.contains(&ch.as_str()) {
                        return Err(bad(
                            &path,
                            format!(
                                "unknown channel (available: {})",
                                plant::sensors::CHANNELS.join(", ")
                            ),
                        ));
                    }
                    let toml::Value::Table(ct) = cv else {
                        return Err(bad(&path, format!("must be a table, got {cv}")));
                    };
                    for (f, fv) in ct {
                        let path = format!("sensors.{ch}.{f}");
                        let Some((_, lo, hi)) = SENSOR_FIELDS.iter().find(|s| s.0 == f) else {
                            return Err(bad(
                                &path,
                                "unknown field (available: noise, disturbance, bias)".into(),
                            ));
                        };
                        let dist = Dist::parse(fv, *lo, *hi).map_err(|e| bad(&path, e))?;
                        out.push(Dispersed {
                            path,
                            dist,
                            target: Target::Sensor {
                                channel: ch.clone(),
                                field: f.clone(),
                            },
                        });
                    }
                }
            }
            "initial" => {
                for (f, fv) in gt {
                    let path = format!("initial.{f}");
                    let Some((_, field, lo, hi)) = INITIAL.iter().find(|s| s.0 == f) else {
                        return Err(bad(
                            &path,
                            format!(
                                "unknown field (available: {})",
                                INITIAL.map(|i| i.0).join(", ")
                            ),
                        ));
                    };
                    let dist = Dist::parse(fv, *lo, *hi).map_err(|e| bad(&path, e))?;
                    out.push(Dispersed {
                        path,
                        dist,
                        target: Target::Initial {
                            field: field.to_string(),
                        },
                    });
                }
            }
            _ => {
                for (f, fv) in gt {
                    let path = format!("{g}.{f}");
                    let Some(prm) = plant::dispersion::Dispersion::params()
                        .iter()
                        .find(|p| p.path == path)
                    else {
                        let avail: Vec<&str> = plant::dispersion::Dispersion::params()
                            .iter()
                            .filter_map(|p| p.path.strip_prefix(&format!("{g}.")))
                            .collect();
                        return Err(bad(
                            &path,
                            format!("unknown parameter (available: {})", avail.join(", ")),
                        ));
                    };
                    let dist = Dist::parse(fv, prm.min, prm.max).map_err(|e| bad(&path, e))?;
                    out.push(Dispersed {
                        path,
                        dist,
                        target: Target::Plant {
                            group: g.clone(),
                            field: f.clone(),
                        },
                    });
                }
            }
        }
    }
    Ok(out)
}

/// A whole-number field of the campaign table.
fn int_field(t: &toml::Table, k: &str, file: &str) -> Result<Option<i64>, String> {
    match t.get(k) {
        None => Ok(None),
        Some(toml::Value::Integer(i)) => Ok(Some(*i)),
        Some(v) => Err(format!("{file}: {k}: must be a whole number, got {v}")),
    }
}

/// A number field of the campaign table (an integer is accepted as a number).
fn float_field(t: &toml::Table, k: &str, file: &str) -> Result<Option<f64>, String> {
    match t.get(k) {
        None => Ok(None),
        Some(toml::Value::Float(f)) => Ok(Some(*f)),
        Some(toml::Value::Integer(i)) => Ok(Some(*i as f64)),
        Some(v) => Err(format!("{file}: {k}: must be a number, got {v}")),
    }
}

/// The scenario table every run of the campaign starts from: the named (or embedded)
/// scenario with its relative paths made absolute and the campaign's `duration_s`,
/// `plant_integration_hz` and `[controller]` applied, checked to be a valid scenario that flies in-process.
fn base_table(t: &toml::Table, file: &str, dir: &Path) -> Result<toml::Table, String> {
    let bad = |field: &str, msg: String| format!("{file}: {field}: {msg}");
    let float = |k: &str| float_field(t, k, file);
    // The base scenario, with its relative paths made absolute.
    let (mut base, base_name) = match t.get("scenario") {
        None => (
            DEFAULT_SCENARIO
                .parse::<toml::Table>()
                .map_err(|e| format!("embedded scenario: {e}"))?,
            ghv_flight::scenario::DEFAULT_SCENARIO_NAME.to_string(),
        ),
        Some(toml::Value::String(s)) => {
            let p = PathBuf::from(s);
            let p = if p.is_relative() { dir.join(p) } else { p };
            let st = std::fs::read_to_string(&p)
                .map_err(|e| bad("scenario", format!("{}: {e}", p.display())))?;
            let mut bt: toml::Table = st.parse().map_err(|e: toml::de::Error| {
                bad(
                    "scenario",
                    format!("{}: {}", p.display(), toml_error(&st, &e)),
                )
            })?;
            absolutize_all(&mut bt, &abs_dir(&p));
            (bt, p.display().to_string())
        }
        Some(v) => return Err(bad("scenario", format!("must be a file name, got {v}"))),
    };
    if let Some(d) = float("duration_s")? {
        if !(d.is_finite() && d > 0.0) {
            return Err(bad(
                "duration_s",
                format!("must be a positive number of seconds, got {d}"),
            ));
        }
        base.insert("duration_s".into(), toml::Value::Float(d));
    }
    let plant_hz = int_field(t, "plant_integration_hz", file)?;
    if let Some(hz) = plant_hz {
        // Range and the bus-rate multiple are the scenario's own check, below.
        let rates = base
            .entry("rates")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        let toml::Value::Table(rates) = rates else {
            return Err(bad(
                "scenario",
                format!("{base_name}: rates: must be a table"),
            ));
        };
        rates.insert("plant_integration_hz".into(), toml::Value::Integer(hz));
    }
    if let Some(c) = t.get("controller") {
        let toml::Value::Table(ct) = c else {
            return Err(bad(
                "controller",
                "must be a table with a `kind` (e.g. [controller] kind = \"lqr-point\")".into(),
            ));
        };
        let mut wrap = toml::Table::new();
        wrap.insert("controller".into(), toml::Value::Table(ct.clone()));
        absolutize_all(&mut wrap, dir);
        base.insert(
            "controller".into(),
            wrap.remove("controller").unwrap_or(c.clone()),
        );
    }
    // The exact table every run starts from: a round trip through text, so that a
    // campaign read back from its output folder starts from the same bits.
    let base: toml::Table = toml::to_string(&base)
        .map_err(|e| format!("{file}: {e}"))?
        .parse()
        .map_err(|e: toml::de::Error| format!("{file}: {e}"))?;
    // The base must be a valid scenario, flyable in-process.
    let scn = Scenario::from_toml(
        &toml::to_string(&base).map_err(|e| e.to_string())?,
        &base_name,
    )
    .map_err(|e| {
        // An error in the campaign's own [controller] table is the campaign file's.
        let own_controller = e.field.starts_with("controller") && t.contains_key("controller");
        match plant_hz {
            Some(hz) if e.field == "rates" && e.message.contains("plant_integration_hz") => {
                bad("plant_integration_hz", format!("{hz}: {}", e.message))
            }
            _ if own_controller => {
                ghv_config::ConfigError::new(file, e.field, e.message).to_string()
            }
            _ => format!("{file}: scenario: {e}"),
        }
    })?;
    if let Err(e) = scn.controller().builtin("controller") {
        return Err(bad(
            "controller",
            format!("{e}; a campaign flies in-process, so the slot needs a Rust controller kind"),
        ));
    }
    if let Some(g) = scn.guidance_process() {
        return Err(bad(
            "scenario",
            format!(
                "the guidance is an external {}; a campaign flies in-process",
                g.describe()
            ),
        ));
    }
    Ok(base)
}
