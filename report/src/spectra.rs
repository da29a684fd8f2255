//! Spectra of the outputs and surfaces (Welch), and their band powers against the nominal
//! twin of a disturbed run.

use crate::digest::{Digested, SIGNALS};
use crate::psd;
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

const BANDS_HZ: [(f64, f64); 3] = [(0.0, 0.2), (0.2, 4.0), (4.0, f64::INFINITY)];

/// One signal's spectrum: (name with unit, this run, the nominal twin).
pub(crate) type SpecRow = (String, psd::Psd, Option<psd::Psd>);

/// Spectra of the output and surface signals ([`SIGNALS`]: the first four, then the
/// last four), and their band powers.
pub(crate) fn spectra(
    run: &Digested,
    nominal: Option<&Digested>,
) -> (Vec<BandPowers>, Vec<SpecRow>, Vec<SpecRow>) {
    let mut bands = Vec::new();
    let mut rows = Vec::new();
    for (k, (name, _)) in SIGNALS.iter().enumerate() {
        let p = run.spectra[k].clone();
        let pn = nominal.map(|n| n.spectra[k].clone());
        bands.push(BandPowers {
            signal: name.to_string(),
            run: BANDS_HZ.map(|(lo, hi)| p.band_power(lo, hi)),
            nominal: pn
                .as_ref()
                .map(|q| BANDS_HZ.map(|(lo, hi)| q.band_power(lo, hi))),
        });
        rows.push((name.to_string(), p, pn));
    }
    let sur = rows.split_off(4);
    (bands, rows, sur)
}
