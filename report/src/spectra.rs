//! Spectra of the outputs and surfaces (Welch), and their band powers against the nominal
//! twin of a disturbed run.

use crate::data::Aligned;
use crate::psd;
use bus_schema::{PlantState, SurfaceCommand};
use serde::Serialize;

/// Band powers of one signal, `[below 0.2 Hz, 0.2-4 Hz, above 4 Hz]`, unit^2.
#[derive(Debug, Clone, Serialize)]
pub struct BandPowers {
    /// Signal name with unit.
    pub signal: String,
    /// This run.
    pub run: [f64; 3],
    /// The nominal twin (same flight without noise or disturbance), if flown.
    pub nominal: Option<[f64; 3]>,
}

/// Signals whose spectra the report shows: (name with unit, from truth or command).
type Sig = (&'static str, fn(&PlantState, &SurfaceCommand) -> f64);
const OUTPUT_SIGNALS: [Sig; 4] = [
    ("phi (deg)", |x, _| x.phi_rad.to_degrees()),
    ("theta (deg)", |x, _| x.theta_rad.to_degrees()),
    ("beta (deg)", |x, _| x.beta_rad.to_degrees()),
    ("Mach", |x, _| x.mach),
];
const SURFACE_SIGNALS: [Sig; 4] = [
    ("aileron (deg)", |_, c| c.aileron_deg),
    ("elevator (deg)", |_, c| c.elevator_deg),
    ("rudder (deg)", |_, c| c.rudder_deg),
    ("equivalence ratio", |_, c| c.equivalence_ratio),
];

fn signal(a: &Aligned, f: fn(&PlantState, &SurfaceCommand) -> f64) -> Vec<f64> {
    a.truth
        .iter()
        .zip(&a.commands)
        .map(|(x, c)| f(x, c))
        .collect()
}

/// Welch segment: ~41 s at 100 Hz, resolving 0.025 Hz.
const PSD_SEGMENT: usize = 4096;
const BANDS_HZ: [(f64, f64); 3] = [(0.0, 0.2), (0.2, 4.0), (4.0, f64::INFINITY)];

fn sample_rate_hz(a: &Aligned) -> f64 {
    match (a.t_s.first(), a.t_s.get(1)) {
        (Some(x), Some(y)) if y > x => 1.0 / (y - x),
        _ => 100.0,
    }
}

/// One signal's spectrum: (name with unit, this run, the nominal twin).
pub(crate) type SpecRow = (String, psd::Psd, Option<psd::Psd>);

/// Spectra of the output and surface signals, and their band powers.
pub(crate) fn spectra(
    a: &Aligned,
    nominal: Option<&Aligned>,
) -> (Vec<BandPowers>, Vec<SpecRow>, Vec<SpecRow>) {
    let fs = sample_rate_hz(a);
    let mut bands = Vec::new();
    let mut out = Vec::new();
    let mut sur = Vec::new();
    for (set, rows) in [(&OUTPUT_SIGNALS, &mut out), (&SURFACE_SIGNALS, &mut sur)] {
        for (name, f) in set.iter() {
            let p = psd::welch(&signal(a, *f), fs, PSD_SEGMENT);
            let pn = nominal.map(|n| psd::welch(&signal(n, *f), sample_rate_hz(n), PSD_SEGMENT));
            bands.push(BandPowers {
                signal: name.to_string(),
                run: BANDS_HZ.map(|(lo, hi)| p.band_power(lo, hi)),
                nominal: pn
                    .as_ref()
                    .map(|q| BANDS_HZ.map(|(lo, hi)| q.band_power(lo, hi))),
            });
            rows.push((name.to_string(), p, pn));
        }
    }
    (bands, out, sur)
}
