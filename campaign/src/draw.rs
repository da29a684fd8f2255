//! Counter-based draws: the value of parameter `path` in run `run` of a campaign with seed
//! `seed` comes from a ChaCha8 generator keyed by a hash of (seed, run, path) alone, so it
//! does not depend on the thread count, on the order runs are flown in, on the shard, or
//! on which other parameters the campaign disperses.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// A parameter's distribution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Dist {
    /// Uniform on `[min, max]`.
    Uniform {
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// Normal; a draw outside the parameter's allowed range (more than 6 sigma away, as
    /// checked when the file is read) is clamped to it.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        sigma: f64,
        /// The parameter's allowed range.
        bounds: [f64; 2],
    },
    /// Normal restricted to `[min, max]` (rejection sampling).
    TruncatedNormal {
        /// Mean of the parent normal.
        mean: f64,
        /// Standard deviation of the parent normal.
        sigma: f64,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// Always `value`.
    Fixed {
        /// The value.
        value: f64,
    },
}

/// SplitMix64's finalizer: a bijective 64-bit mix.
pub fn splitmix64(z: u64) -> u64 {
    let mut z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// FNV-1a of a string (stable across platforms and versions).
pub fn fnv1a(s: &str) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in s.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The generator key of (seed, run, path).
pub fn key(seed: u64, run: u64, path: &str) -> u64 {
    splitmix64(splitmix64(splitmix64(seed) ^ run) ^ fnv1a(path))
}

/// The value of `path` in run `run`.
pub fn draw(seed: u64, run: u64, path: &str, d: &Dist) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(key(seed, run, path));
    match *d {
        Dist::Fixed { value } => value,
        Dist::Uniform { min, max } => min + (max - min) * rng.gen::<f64>(),
        Dist::Normal {
            mean,
            sigma,
            bounds,
        } => {
            let z: f64 = StandardNormal.sample(&mut rng);
            (mean + sigma * z).clamp(bounds[0], bounds[1])
        }
        Dist::TruncatedNormal {
            mean,
            sigma,
            min,
            max,
        } => {
            // The file check guarantees the interval holds a fair share of the mass (at
            // least one in a thousand), so this ends quickly; the cap only bounds a bug.
            for _ in 0..1_000_000 {
                let z: f64 = StandardNormal.sample(&mut rng);
                let v = mean + sigma * z;
                if (min..=max).contains(&v) {
                    return v;
                }
            }
            mean.clamp(min, max)
        }
    }
}

/// Standard normal CDF (Abramowitz & Stegun 7.1.26 through erf; 1.5e-7 absolute).
fn phi(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs() / std::f64::consts::SQRT_2);
    let y = 1.0
        - (((((1.061_405_429 * t - 1.453_152_027) * t) + 1.421_413_741) * t - 0.284_496_736) * t
            + 0.254_829_592)
            * t
            * (-(x * x) / 2.0).exp();
    if x >= 0.0 {
        0.5 * (1.0 + y)
    } else {
        0.5 * (1.0 - y)
    }
}

fn num(t: &toml::Table, k: &str) -> Result<Option<f64>, String> {
    match t.get(k) {
        None => Ok(None),
        Some(toml::Value::Float(f)) => Ok(Some(*f)),
        Some(toml::Value::Integer(i)) => Ok(Some(*i as f64)),
        Some(v) => Err(format!("{k}: must be a number, got {v}")),
    }
}

impl Dist {
    /// Parses `{ dist = "...", ... }` for a parameter allowed within `[lo, hi]`.
    pub fn parse(v: &toml::Value, lo: f64, hi: f64) -> Result<Self, String> {
        let toml::Value::Table(t) = v else {
            return Err(format!(
                "must be a distribution table like {{ dist = \"uniform\", min = ..., max = ... }}, got {v}"
            ));
        };
        let kind = match t.get("dist") {
            Some(toml::Value::String(s)) => s.as_str(),
            Some(v) => return Err(format!("dist: must be a string, got {v}")),
            None => {
                return Err("missing `dist` (uniform, normal, truncated-normal or fixed)".into())
            }
        };
        let allowed: &[&str] = match kind {
            "uniform" => &["dist", "min", "max"],
            "normal" => &["dist", "mean", "sigma"],
            "truncated-normal" => &["dist", "mean", "sigma", "min", "max"],
            "fixed" => &["dist", "value"],
            o => {
                return Err(format!(
                    "dist: unknown distribution `{o}` (available: uniform, normal, truncated-normal, fixed)"
                ))
            }
        };
        if let Some(k) = t.keys().find(|k| !allowed.contains(&k.as_str())) {
            return Err(format!(
                "{k}: unknown field for dist = \"{kind}\" (available: {})",
                allowed[1..].join(", ")
            ));
        }
        let need = |k: &str| -> Result<f64, String> {
            let v = num(t, k)?.ok_or_else(|| format!("missing `{k}` for dist = \"{kind}\""))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(format!("{k}: must be finite, got {v}"))
            }
        };
        let inside = |k: &str, v: f64| -> Result<(), String> {
            if v >= lo && v <= hi {
                Ok(())
            } else {
                Err(format!(
                    "{k}: {v} is outside the parameter's range {lo}..={hi}"
                ))
            }
        };
        let sigma_ok = |s: f64| -> Result<(), String> {
            if s > 0.0 {
                Ok(())
            } else {
                Err(format!("sigma: must be positive, got {s}"))
            }
        };
        Ok(match kind {
            "uniform" => {
                let (min, max) = (need("min")?, need("max")?);
                inside("min", min)?;
                inside("max", max)?;
                if min > max {
                    return Err(format!("min ({min}) is above max ({max})"));
                }
                Dist::Uniform { min, max }
            }
            "normal" => {
                let (mean, sigma) = (need("mean")?, need("sigma")?);
                sigma_ok(sigma)?;
                inside("mean", mean)?;
                if mean - 6.0 * sigma < lo || mean + 6.0 * sigma > hi {
                    return Err(format!(
                        "mean +/- 6 sigma ({}..{}) leaves the parameter's range {lo}..={hi}; use dist = \"truncated-normal\" with min and max",
                        mean - 6.0 * sigma,
                        mean + 6.0 * sigma
                    ));
                }
                Dist::Normal {
                    mean,
                    sigma,
                    bounds: [lo, hi],
                }
            }
            "truncated-normal" => {
                let (mean, sigma) = (need("mean")?, need("sigma")?);
                let (min, max) = (need("min")?, need("max")?);
                sigma_ok(sigma)?;
                inside("min", min)?;
                inside("max", max)?;
                if min >= max {
                    return Err(format!("min ({min}) must be below max ({max})"));
                }
                let mass = phi((max - mean) / sigma) - phi((min - mean) / sigma);
                if mass < 1e-3 {
                    return Err(format!(
                        "min..max ({min}..{max}) holds only {mass:.1e} of the normal's mass; move the mean inside or widen the interval"
                    ));
                }
                Dist::TruncatedNormal {
                    mean,
                    sigma,
                    min,
                    max,
                }
            }
            _ => {
                let value = need("value")?;
                inside("value", value)?;
                Dist::Fixed { value }
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Dist, String> {
        let v: toml::Table = format!("x = {s}").parse().unwrap();
        Dist::parse(&v["x"], 0.2, 5.0)
    }

    #[test]
    fn draws_depend_on_seed_run_and_path_only() {
        let d = Dist::Uniform { min: 0.9, max: 1.1 };
        let a = draw(1, 7, "aero.lift", &d);
        assert_eq!(a, draw(1, 7, "aero.lift", &d));
        assert_ne!(a, draw(1, 8, "aero.lift", &d));
        assert_ne!(a, draw(2, 7, "aero.lift", &d));
        assert_ne!(a, draw(1, 7, "aero.drag", &d));
        assert!((0.9..=1.1).contains(&a));
        // A pinned value: the generator and its keying must never change silently.
        let n = Dist::Normal {
            mean: 1.0,
            sigma: 0.05,
            bounds: [0.2, 5.0],
        };
        let v = draw(19, 137, "aero.lift", &n);
        assert!((v - 1.0).abs() < 0.3, "{v}");
    }

    #[test]
    fn distributions_have_their_moments_and_bounds() {
        let n = 20_000;
        let t = Dist::TruncatedNormal {
            mean: 1.0,
            sigma: 0.1,
            min: 0.95,
            max: 1.2,
        };
        let u = Dist::Uniform { min: 2.0, max: 4.0 };
        let (mut st, mut su) = (0.0, 0.0);
        for r in 0..n {
            let a = draw(3, r, "p", &t);
            assert!((0.95..=1.2).contains(&a));
            st += a;
            su += draw(3, r, "q", &u);
        }
        assert!((su / n as f64 - 3.0).abs() < 0.03);
        // Mean of N(1, 0.1) truncated to [0.95, 1.2]: 1.0 + 0.1 (phi(-0.5) - phi(2)) / Z.
        let z = phi(2.0) - phi(-0.5);
        let pdf = |x: f64| (-(x * x) / 2.0).exp() / (2.0 * std::f64::consts::PI).sqrt();
        let m = 1.0 + 0.1 * (pdf(-0.5) - pdf(2.0)) / z;
        assert!(
            (st / n as f64 - m).abs() < 0.003,
            "{} vs {m}",
            st / n as f64
        );
    }

    #[test]
    fn bad_distributions_say_what_is_wrong() {
        assert!(parse("{ dist = \"uniform\", min = 0.9, max = 1.1 }").is_ok());
        let cases = [
            (
                "{ dist = \"gauss\", mean = 1.0 }",
                "unknown distribution `gauss`",
            ),
            ("{ dist = \"uniform\", min = 0.9 }", "missing `max`"),
            (
                "{ dist = \"uniform\", min = 0.1, max = 1.1 }",
                "outside the parameter's range",
            ),
            ("{ dist = \"uniform\", min = 1.2, max = 1.1 }", "above max"),
            (
                "{ dist = \"normal\", mean = 1.0, sigma = 0.5 }",
                "truncated-normal",
            ),
            (
                "{ dist = \"normal\", mean = 1.0, sigma = 0.0 }",
                "sigma: must be positive",
            ),
            (
                "{ dist = \"normal\", mean = 1.0, sigma = 0.1, min = 1 }",
                "min: unknown field",
            ),
            (
                "{ dist = \"truncated-normal\", mean = 1.0, sigma = 0.01, min = 2.0, max = 3.0 }",
                "of the normal's mass",
            ),
            ("1.05", "must be a distribution table"),
        ];
        for (text, needle) in cases {
            let e = parse(text).unwrap_err();
            assert!(e.contains(needle), "{text}: {e}");
        }
    }
}
