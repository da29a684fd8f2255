//! Power spectral density by Welch's method (Hann window, 50 % overlap, linear detrend of
//! each segment so the climb's trends do not leak into the low bins), one-sided, in
//! unit^2/Hz.

use rustfft::{num_complex::Complex, FftPlanner};

/// A one-sided spectrum.
#[derive(Debug, Clone, Default)]
pub struct Psd {
    /// Bin frequencies, Hz.
    pub f_hz: Vec<f64>,
    /// Density, unit^2/Hz.
    pub psd: Vec<f64>,
}

impl Psd {
    /// The power between `lo_hz` and `hi_hz` (the integral of the density), unit^2.
    pub fn band_power(&self, lo_hz: f64, hi_hz: f64) -> f64 {
        let df = match self.f_hz.get(1) {
            Some(f) => *f,
            None => return 0.0,
        };
        self.f_hz
            .iter()
            .zip(&self.psd)
            .filter(|(f, _)| **f >= lo_hz && **f < hi_hz)
            .map(|(_, p)| p * df)
            .sum()
    }
}

/// Welch's accumulator for segments of `n` samples.
struct Welch {
    n: usize,
    window: Vec<f64>,
    u: f64,
    fft: std::sync::Arc<dyn rustfft::Fft<f64>>,
    acc: Vec<f64>,
    buf: Vec<Complex<f64>>,
    // The time index, centred, for the least-squares line of each segment.
    tc: Vec<f64>,
    stt: f64,
    count: usize,
}

impl Welch {
    fn new(n: usize) -> Self {
        let window: Vec<f64> = (0..n)
            .map(|i| 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / n as f64).cos())
            .collect();
        let u: f64 = window.iter().map(|w| w * w).sum();
        let tc: Vec<f64> = (0..n).map(|i| i as f64 - (n as f64 - 1.0) / 2.0).collect();
        let stt: f64 = tc.iter().map(|t| t * t).sum();
        Self {
            n,
            window,
            u,
            fft: FftPlanner::new().plan_fft_forward(n),
            acc: vec![0.0; n / 2 + 1],
            buf: vec![Complex::new(0.0, 0.0); n],
            tc,
            stt,
            count: 0,
        }
    }

    /// Adds one segment of `n` samples.
    fn segment(&mut self, s: &[f64]) {
        let n = self.n;
        let mean = s.iter().sum::<f64>() / n as f64;
        let slope = s.iter().zip(&self.tc).map(|(v, t)| v * t).sum::<f64>() / self.stt;
        for (((b, v), t), w) in self.buf.iter_mut().zip(s).zip(&self.tc).zip(&self.window) {
            *b = Complex::new((v - mean - slope * t) * w, 0.0);
        }
        self.fft.process(&mut self.buf);
        for (k, a) in self.acc.iter_mut().enumerate() {
            *a += self.buf[k].norm_sqr();
        }
        self.count += 1;
    }

    fn finish(&self, fs_hz: f64) -> Psd {
        let n = self.n;
        let scale = 1.0 / (fs_hz * self.u * self.count as f64);
        let psd = self
            .acc
            .iter()
            .enumerate()
            .map(|(k, a)| {
                // One-sided: double every bin except DC and Nyquist.
                let two = if k == 0 || (n.is_multiple_of(2) && k == n / 2) {
                    1.0
                } else {
                    2.0
                };
                a * scale * two
            })
            .collect();
        Psd {
            f_hz: (0..self.acc.len())
                .map(|k| k as f64 * fs_hz / n as f64)
                .collect(),
            psd,
        }
    }
}

/// Welch PSD of `x` sampled at `fs_hz`, with segments of `seg` samples (shortened to the
/// signal if it is shorter).
pub fn welch(x: &[f64], fs_hz: f64, seg: usize) -> Psd {
    let n = seg.min(x.len());
    if n < 16 {
        return Psd::default();
    }
    let mut w = Welch::new(n);
    let mut start = 0;
    while start + n <= x.len() {
        w.segment(&x[start..start + n]);
        start += n / 2;
    }
    w.finish(fs_hz)
}

/// [`welch`] of a signal fed one sample at a time, holding one segment: the same
/// segments, the same numbers.
pub(crate) struct WelchStream {
    seg: usize,
    head: Vec<f64>,
    welch: Option<Welch>,
}

impl WelchStream {
    /// A stream with segments of `seg` samples.
    pub fn new(seg: usize) -> Self {
        Self {
            seg,
            head: Vec::with_capacity(seg),
            welch: None,
        }
    }

    /// Adds the next sample.
    pub fn push(&mut self, x: f64) {
        self.head.push(x);
        if self.head.len() == self.seg {
            let seg = self.seg;
            self.welch
                .get_or_insert_with(|| Welch::new(seg))
                .segment(&self.head);
            self.head.drain(..seg / 2);
        }
    }

    /// The spectrum of every sample pushed, sampled at `fs_hz`.
    pub fn finish(self, fs_hz: f64) -> Psd {
        match &self.welch {
            Some(w) => w.finish(fs_hz),
            None => welch(&self.head, fs_hz, self.seg),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sine_puts_its_power_at_its_frequency_and_white_noise_is_flat() {
        let fs = 100.0;
        let x: Vec<f64> = (0..100_000)
            .map(|i| 2.0 * (std::f64::consts::TAU * 1.25 * i as f64 / fs).sin())
            .collect();
        let p = welch(&x, fs, 4096);
        // A sine of amplitude 2 has power 2.
        let total = p.band_power(1.0, 1.5);
        assert!((total - 2.0).abs() < 0.05, "{total}");
        assert!(p.band_power(3.0, 50.0) < 1e-6);
        // Deterministic white-ish sequence of variance 1/12: density 1/12/(fs/2).
        let mut s = 12345u64;
        let w: Vec<f64> = (0..200_000)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect();
        let p = welch(&w, fs, 1024);
        let level = (1.0 / 12.0) / (fs / 2.0);
        let mid: Vec<f64> = p.psd[20..480].to_vec();
        let avg = mid.iter().sum::<f64>() / mid.len() as f64;
        assert!((avg / level - 1.0).abs() < 0.05, "{avg} vs {level}");
    }

    #[test]
    fn the_stream_gives_the_batch_numbers_bit_for_bit() {
        for len in [10, 100, 4096, 4097, 6144, 10_000] {
            let x: Vec<f64> = (0..len)
                .map(|i| (i as f64 * 0.37).sin() + 1e-3 * i as f64)
                .collect();
            let mut s = WelchStream::new(4096);
            x.iter().for_each(|v| s.push(*v));
            let (a, b) = (welch(&x, 100.0, 4096), s.finish(100.0));
            assert_eq!(a.psd, b.psd, "{len}");
            assert_eq!(a.f_hz, b.f_hz, "{len}");
        }
    }

    #[test]
    fn a_ramp_is_removed_by_the_detrend() {
        let x: Vec<f64> = (0..10_000).map(|i| 3.0 + 0.01 * i as f64).collect();
        let p = welch(&x, 100.0, 1024);
        assert!(p.psd.iter().all(|v| *v < 1e-12), "{:?}", &p.psd[..4]);
    }
}
