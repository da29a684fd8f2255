//! The log's clock. A log written since issue 28 stamps every message on the flight's
//! clock anchored at a real date: log time = epoch + simulated time, the epoch being the
//! wall-clock start of the flight (or a date pinned with `--log-epoch`), so Foxglove's
//! timeline shows when the flight flew and two flights line up by date. Publish time is
//! on the same clock: a bus sample is published at its tick's simulated time and filed
//! under it (the recorder's lag is wall-clock only; in lockstep the plant waits for it),
//! and a sample that carries no simulated time of its own (a launcher heartbeat) is filed
//! when it arrives, its publish time then being its log time as the MCAP specification
//! asks when the publish time is not known. Lockstep logs so stay deterministic where the
//! data is: with the epoch pinned, the tick-driven channels have the same log times run to
//! run and the `foxglove.*` messages the same bytes, whatever the wall clock did (bus
//! payloads carry their publishers' wall-clock `mono_ns` stamps, as they always did).
//!
//! Logs written before carry log time = simulated time from 0 (1 January 1970 in a
//! viewer) and no [`LOG_TIME_METADATA`] record; every reader here takes both (see
//! [`Convention`]).

use std::collections::BTreeMap;

/// Name of the metadata record that says how a log's times are stamped.
pub const LOG_TIME_METADATA: &str = "ghv.log_time";
/// `convention` of a log stamped epoch + simulated time.
pub const EPOCH_PLUS_SIM: &str = "epoch+sim";
/// Latest epoch accepted: 2500-01-01T00:00:00Z (u64 nanoseconds reach 2554).
pub const MAX_EPOCH_NS: u64 = 16_725_225_600 * 1_000_000_000;

/// How a log's message times relate to the simulated time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Convention {
    /// Before issue 28: log time = publish time = simulated time from 0.
    SimulatedTime,
    /// Log time = `epoch_ns` + simulated time (ns since 1970-01-01T00:00:00Z).
    EpochPlusSim {
        /// The flight's simulated time 0, ns since the Unix epoch.
        epoch_ns: u64,
    },
}

impl Convention {
    /// The log time of simulated time 0, ns (0 for the old convention).
    pub fn epoch_ns(self) -> u64 {
        match self {
            Convention::SimulatedTime => 0,
            Convention::EpochPlusSim { epoch_ns } => epoch_ns,
        }
    }

    /// The simulated time of a log time, ns.
    pub fn sim_ns(self, log_time_ns: u64) -> u64 {
        log_time_ns.saturating_sub(self.epoch_ns())
    }

    /// One line for a person (`ghv log info`).
    pub fn describe(self) -> String {
        match self {
            Convention::SimulatedTime => {
                "simulated time from 0 (a log written before issue 28: no ghv.log_time record)"
                    .into()
            }
            Convention::EpochPlusSim { epoch_ns } => format!(
                "epoch + simulated time, epoch {} ({epoch_ns} ns)",
                format_rfc3339(epoch_ns)
            ),
        }
    }

    /// The convention the metadata records of a log declare.
    pub fn of(metadata: &BTreeMap<String, BTreeMap<String, String>>) -> Result<Self, String> {
        let Some(m) = metadata.get(LOG_TIME_METADATA) else {
            return Ok(Convention::SimulatedTime);
        };
        match m.get("convention").map(String::as_str) {
            Some(EPOCH_PLUS_SIM) => {}
            other => {
                return Err(format!(
                    "metadata {LOG_TIME_METADATA}: unknown convention {:?}",
                    other
                        .unwrap_or("(none)")
                        .escape_default()
                        .take(40)
                        .collect::<String>()
                ))
            }
        }
        let epoch_ns = m
            .get("epoch_ns")
            .and_then(|v| v.parse::<u64>().ok())
            .filter(|v| *v <= MAX_EPOCH_NS)
            .ok_or_else(|| {
                format!("metadata {LOG_TIME_METADATA}: epoch_ns missing or not a time before 2500")
            })?;
        Ok(Convention::EpochPlusSim { epoch_ns })
    }

    /// The metadata record that declares this convention (empty for the old one, which
    /// had none).
    pub fn record(self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        if let Convention::EpochPlusSim { epoch_ns } = self {
            m.insert("convention".into(), EPOCH_PLUS_SIM.into());
            m.insert("epoch_ns".into(), epoch_ns.to_string());
            m.insert("epoch".into(), format_rfc3339(epoch_ns));
            m.insert(
                "log_time".into(),
                "epoch + the simulated time the message was recorded at: its own sim_time_ns (every tick-driven topic and the foxglove.* channels made from a plant state); a heartbeat without one (sim_time_ns 0, e.g. the launcher's) at the newest simulated time recorded when it arrived".into(),
            );
            m.insert(
                "publish_time".into(),
                "epoch + the sim_time_ns its publisher stamped (equal to the log time); the log time where the publisher stamped none".into(),
            );
        }
        m
    }
}

/// Days since 1970-01-01 of a proleptic Gregorian date (H. Hinnant's algorithm).
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// The date of a day count since 1970-01-01.
fn civil_from_days(z: i64) -> (i64, i64, i64) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    (yoe + era * 400 + i64::from(m <= 2), m, d)
}

/// `ns` since the Unix epoch as RFC 3339 UTC with milliseconds
/// (`2026-12-18T18:27:42.581Z`).
pub fn format_rfc3339(ns: u64) -> String {
    let s = (ns / 1_000_000_000) as i64;
    let ms = (ns % 1_000_000_000) / 1_000_000;
    let (y, m, d) = civil_from_days(s.div_euclid(86_400));
    let t = s.rem_euclid(86_400);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}.{ms:03}Z",
        t / 3600,
        t / 60 % 60,
        t % 60
    )
}

/// Parses an epoch given on the command line: seconds since 1970-01-01T00:00:00Z (`0`,
/// `1767225600`, `1.5`) or an RFC 3339 date (`2026-01-01T00:00:00Z`, with optional
/// fraction and a `Z` or `+HH:MM` offset); returns ns. At most [`MAX_EPOCH_NS`].
pub fn parse_epoch(s: &str) -> Result<u64, String> {
    let bad = |why: &str| {
        format!(
            "`{}`: {why} (give seconds since 1970-01-01T00:00:00Z, e.g. 0, or an RFC 3339 date, e.g. 2026-01-01T00:00:00Z)",
            s.escape_default().take(60).collect::<String>()
        )
    };
    let t = s.trim();
    let ns = if t.bytes().all(|b| b.is_ascii_digit() || b == b'.') && !t.is_empty() {
        let (int, frac) = t.split_once('.').unwrap_or((t, ""));
        if int.is_empty() || frac.contains('.') || frac.len() > 9 {
            return Err(bad("not a number of seconds"));
        }
        let secs: u64 = int.parse().map_err(|_| bad("too large"))?;
        let frac_ns: u64 = if frac.is_empty() {
            0
        } else {
            format!("{frac:0<9}")
                .parse()
                .map_err(|_| bad("not a number"))?
        };
        secs.checked_mul(1_000_000_000)
            .and_then(|v| v.checked_add(frac_ns))
            .ok_or_else(|| bad("too large"))?
    } else {
        parse_rfc3339(t).ok_or_else(|| bad("not a date"))?
    };
    if ns > MAX_EPOCH_NS {
        return Err(bad("after 2500-01-01"));
    }
    Ok(ns)
}

fn parse_rfc3339(t: &str) -> Option<u64> {
    let b = t.as_bytes();
    if b.len() < 20 || b[4] != b'-' || b[7] != b'-' || !matches!(b[10], b'T' | b't' | b' ') {
        return None;
    }
    if b[13] != b':' || b[16] != b':' {
        return None;
    }
    let num = |r: std::ops::Range<usize>| -> Option<i64> {
        let s = t.get(r)?;
        if s.bytes().all(|c| c.is_ascii_digit()) {
            s.parse().ok()
        } else {
            None
        }
    };
    let (y, mo, d) = (num(0..4)?, num(5..7)?, num(8..10)?);
    let (h, mi, sec) = (num(11..13)?, num(14..16)?, num(17..19)?);
    let days_in = |y: i64, m: i64| {
        days_from_civil(if m == 12 { y + 1 } else { y }, m % 12 + 1, 1) - days_from_civil(y, m, 1)
    };
    if !(1..=12).contains(&mo) || d < 1 || d > days_in(y, mo) || h > 23 || mi > 59 || sec > 59 {
        return None;
    }
    let mut rest = &t[19..];
    let mut frac_ns = 0u64;
    if let Some(r) = rest.strip_prefix('.') {
        let n = r.bytes().take_while(u8::is_ascii_digit).count();
        if n == 0 || n > 9 {
            return None;
        }
        frac_ns = format!("{:0<9}", &r[..n]).parse().ok()?;
        rest = &r[n..];
    }
    let offset_s: i64 = match rest {
        "Z" | "z" => 0,
        o if o.len() == 6 && (o.starts_with('+') || o.starts_with('-')) && &o[3..4] == ":" => {
            let oh: i64 = o[1..3].parse().ok()?;
            let om: i64 = o[4..6].parse().ok()?;
            if oh > 23 || om > 59 {
                return None;
            }
            let v = oh * 3600 + om * 60;
            if o.starts_with('-') {
                -v
            } else {
                v
            }
        }
        _ => return None,
    };
    let secs = days_from_civil(y, mo, d) * 86_400 + h * 3600 + mi * 60 + sec - offset_s;
    let secs = u64::try_from(secs).ok()?;
    secs.checked_mul(1_000_000_000)?.checked_add(frac_ns)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates_round_trip() {
        assert_eq!(format_rfc3339(0), "1970-01-01T00:00:00.000Z");
        let ns = parse_epoch("2026-12-18T18:27:42.581Z").unwrap();
        assert_eq!(format_rfc3339(ns), "2026-12-18T18:27:42.581Z");
        assert_eq!(
            parse_epoch("2000-02-29T00:00:00Z").unwrap(),
            951_782_400_000_000_000
        );
        assert_eq!(
            parse_epoch("2026-01-01T01:00:00+01:00").unwrap(),
            parse_epoch("2026-01-01T00:00:00Z").unwrap()
        );
        assert_eq!(parse_epoch("0").unwrap(), 0);
        assert_eq!(parse_epoch("1.25").unwrap(), 1_250_000_000);
        assert_eq!(
            parse_epoch("1767225600").unwrap(),
            parse_epoch("2026-01-01T00:00:00Z").unwrap()
        );
        for d in 0..200_000i64 {
            let (y, m, dd) = civil_from_days(d * 7 - 700_000);
            assert_eq!(days_from_civil(y, m, dd), d * 7 - 700_000);
        }
    }

    #[test]
    fn bad_epochs_are_refused_in_one_line() {
        for s in [
            "",
            "-1",
            "1e9",
            "x",
            "2026-02-30T00:00:00Z",
            "2026-01-01",
            "2026-01-01T00:00:00",
            "1.2.3",
            "99999999999999999999",
            "2600-01-01T00:00:00Z",
            "1969-12-31T23:59:59Z",
            "1.0000000001",
        ] {
            let e = parse_epoch(s).unwrap_err();
            assert!(e.lines().count() == 1 && e.contains("RFC 3339"), "{s}: {e}");
        }
    }

    #[test]
    fn conventions_from_metadata() {
        let mut md = BTreeMap::new();
        assert_eq!(Convention::of(&md).unwrap(), Convention::SimulatedTime);
        let c = Convention::EpochPlusSim {
            epoch_ns: 1_700_000_000_123_000_000,
        };
        md.insert(LOG_TIME_METADATA.to_string(), c.record());
        assert_eq!(Convention::of(&md).unwrap(), c);
        assert_eq!(c.sim_ns(1_700_000_001_123_000_000), 1_000_000_000);
        md.get_mut(LOG_TIME_METADATA)
            .unwrap()
            .insert("convention".into(), "other".into());
        assert!(Convention::of(&md).is_err());
    }
}
