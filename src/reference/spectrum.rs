//! Cut-off selection by power spectrum (`--cutoff auto`): the paper's suggestion in its
//! "limitations and future work" that the split frequency follow the signal.
//!
//! The chosen cut-off is the frequency that splits the scaled reference's power equally: half
//! of the power lies below it (the low-frequency part, rendered by tilt) and half above it
//! (the high-frequency part, rendered by translation). The spectrum is the periodogram of the
//! Hann-windowed signal, summed over both axes (the split has one cut-off for both); the DC bin
//! counts as low-frequency power, since a sustained acceleration can only be tilt. The
//! crossing is interpolated linearly between bin centres.

use rustfft::{num_complex::Complex, FftPlanner};

/// One-sided power spectrum of `x` at sample time `dt`: `(frequencies (Hz), power)` of the
/// Hann-windowed signal, bins 0 ..= n/2.
pub fn power_spectrum(x: &[f64], dt: f64) -> (Vec<f64>, Vec<f64>) {
    let n = x.len();
    if n < 2 {
        return (vec![0.0], vec![x.iter().map(|v| v * v).sum()]);
    }
    let mut buf: Vec<Complex<f64>> = x
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let w = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos();
            Complex::new(v * w, 0.0)
        })
        .collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    let bins = n / 2 + 1;
    let freq = (0..bins).map(|k| k as f64 / (n as f64 * dt)).collect();
    let power = (0..bins)
        .map(|k| {
            // One-sided: the negative-frequency twin of every bin but DC and Nyquist.
            let twin = if k == 0 || (n % 2 == 0 && k == n / 2) {
                1.0
            } else {
                2.0
            };
            twin * buf[k].norm_sqr()
        })
        .collect();
    (freq, power)
}

/// The equal-power cut-off of the signals `xs` (all at sample time `dt`), Hz; `None` when they
/// carry no power.
pub fn equal_power_cutoff(xs: &[&[f64]], dt: f64) -> Option<f64> {
    let mut freq = Vec::new();
    let mut power: Vec<f64> = Vec::new();
    for x in xs {
        let (f, p) = power_spectrum(x, dt);
        if power.is_empty() {
            (freq, power) = (f, p);
        } else if p.len() == power.len() {
            power.iter_mut().zip(&p).for_each(|(a, b)| *a += b);
        }
    }
    let total: f64 = power.iter().sum();
    if !(total.is_finite() && total > 0.0) {
        return None;
    }
    // Cumulative power at each bin's upper edge; interpolate between the centres, treating
    // each bin's power as spread over [f_k − Δ/2, f_k + Δ/2].
    let half = 0.5 * total;
    let df = freq.get(1).copied().unwrap_or(0.0);
    let mut acc = 0.0;
    for (k, p) in power.iter().enumerate() {
        if acc + p >= half {
            let frac = if *p > 0.0 { (half - acc) / p } else { 0.0 };
            let lo = (freq[k] - 0.5 * df).max(0.0);
            let hi = freq[k] + 0.5 * df;
            return Some(lo + frac * (hi - lo));
        }
        acc += p;
    }
    freq.last().copied()
}

/// The equal-power cut-off of a drive's two axes, Hz (the scale does not move it).
pub fn drive_cutoff(drive: &crate::scenario::Drive) -> Option<f64> {
    equal_power_cutoff(&[&drive.a_long, &drive.a_lat], drive.dt)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn parseval_holds_for_the_unwindowed_part() {
        // A sine on an exact bin keeps 3/8 of its power through the Hann window.
        let n = 1000;
        let x: Vec<f64> = (0..n)
            .map(|i| (2.0 * PI * 50.0 * i as f64 / n as f64).sin())
            .collect();
        let (_, p) = power_spectrum(&x, 0.01);
        let energy: f64 = x.iter().map(|v| v * v).sum();
        let total: f64 = p.iter().sum::<f64>() / n as f64;
        assert!((total / energy - 0.375).abs() < 1e-9, "{}", total / energy);
    }
}
