//! Signs of a faulty input in a drive: a frozen sensor, a spike, a recording that ends while
//! the vehicle still accelerates, lost samples; and how irregular its sample times are
//! (recorded buses jitter by tens of milliseconds, which the resampling absorbs: reported,
//! not a fault).
//!
//! They are found, not repaired: the controller is fed the drive as it is (every step holds
//! the platform's limits whatever the input, README "What it promises under faults"), and
//! `summary.json` reports what was found as `input_faults`, so that a run on a faulty
//! recording is not mistaken for a run on a clean one.

use super::Drive;
use serde::Serialize;

/// What the checks call a fault. Defaults in the field docs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaultChecks {
    /// A frozen sensor: both axes repeat one value bit for bit for at least this long, s.
    /// Default 0.5 (a real sensor's noise changes the last digits every sample). Runs held at
    /// exactly zero on both axes are not counted (a vehicle at rest, or a zeroed channel).
    pub hold_s: f64,
    /// A spike: a sample this far from the line between the samples `spike_window_s` before
    /// and after it, on either axis, m/s². Default 10 (a road vehicle does not change its
    /// acceleration by 1 g and back within half a second).
    pub spike_m_s2: f64,
    /// Half the window of the spike test, s. Default 0.25.
    pub spike_window_s: f64,
    /// The drive ends accelerating: |a| at its last sample above this on either axis, m/s².
    /// Default 0.1.
    pub ends_above_m_s2: f64,
}

impl Default for FaultChecks {
    fn default() -> Self {
        Self {
            hold_s: 0.5,
            spike_m_s2: 10.0,
            spike_window_s: 0.25,
            ends_above_m_s2: 0.1,
        }
    }
}

/// How a recording was sampled before it was resampled to the MPC's grid.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct SampleTiming {
    /// Median interval between samples, s.
    pub median_interval_s: f64,
    /// Intervals more than [`SampleTiming::IRREGULAR`] of the median away from it.
    pub irregular_intervals: usize,
    /// The largest |interval − median|, s.
    pub max_interval_error_s: f64,
    /// The longest interval, s.
    pub longest_interval_s: f64,
    /// Intervals longer than [`SampleTiming::GAP`] times the median: samples lost (a fault).
    pub gaps: usize,
}

impl SampleTiming {
    /// The fraction of the median interval beyond which an interval is irregular: 0.1.
    pub const IRREGULAR: f64 = 0.1;
    /// How many median intervals make a gap: 2 (at least one sample lost).
    pub const GAP: f64 = 2.0;

    /// The timing of sample times `t` (increasing, at least two).
    pub fn of(t: &[f64]) -> Self {
        // Only the order statistics and counts are needed, so the intervals are sorted once.
        let mut dts: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        if dts.is_empty() {
            return Self::default();
        }
        dts.sort_by(f64::total_cmp);
        let median = dts[dts.len() / 2];
        let errors = || dts.iter().map(|d| (d - median).abs());
        Self {
            median_interval_s: median,
            irregular_intervals: errors().filter(|e| *e > Self::IRREGULAR * median).count(),
            max_interval_error_s: errors().fold(0.0, f64::max),
            longest_interval_s: dts[dts.len() - 1],
            gaps: dts.iter().filter(|d| **d > Self::GAP * median).count(),
        }
    }
}

/// What [`check`] found in a drive (`summary.json`'s `input_faults`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct InputFaults {
    /// Runs in which both axes hold one nonzero value for at least
    /// [`FaultChecks::hold_s`]; counted on recorded drives only (a synthetic drive's plateaus
    /// are exact by design).
    pub held_runs: usize,
    /// The longest such run, s (0 if none).
    pub held_longest_s: f64,
    /// Spikes: samples that leave the line between their neighbours
    /// [`FaultChecks::spike_window_s`] away by more than [`FaultChecks::spike_m_s2`] (those
    /// within two half-windows of each other counted as one).
    pub spikes: usize,
    /// Whether the drive ends accelerating (a recording cut mid-manoeuvre).
    pub ends_accelerating: bool,
    /// The recording's sample timing, for drives read from a file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub timing: Option<SampleTiming>,
}

impl InputFaults {
    /// Whether a fault was found (irregular sample times alone are not one; lost samples are).
    pub fn any(&self) -> bool {
        self.held_runs > 0
            || self.spikes > 0
            || self.ends_accelerating
            || self.timing.is_some_and(|t| t.gaps > 0)
    }

    /// One line naming what was found, for the CLI.
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if self.held_runs > 0 {
            parts.push(format!(
                "{} held run(s), the longest {:.2} s",
                self.held_runs, self.held_longest_s
            ));
        }
        if self.spikes > 0 {
            parts.push(format!("{} spike(s)", self.spikes));
        }
        if self.ends_accelerating {
            parts.push("ends accelerating".to_string());
        }
        if let Some(t) = self.timing.filter(|t| t.gaps > 0) {
            parts.push(format!(
                "{} gap(s) in the samples, the longest {:.3} s (median interval {:.3} s)",
                t.gaps, t.longest_interval_s, t.median_interval_s
            ));
        }
        parts.join("; ")
    }
}

/// Checks a drive on its MPC grid.
pub fn check(drive: &Drive, checks: &FaultChecks) -> InputFaults {
    let (long, lat) = (&drive.a_long, &drive.a_lat);
    let n = drive.len();
    let mut out = InputFaults {
        timing: drive.timing,
        ..InputFaults::default()
    };
    if n == 0 {
        return out;
    }
    if drive.timing.is_some() {
        let hold = (checks.hold_s / drive.dt).round().max(1.0) as usize;
        let mut start = 0;
        for i in 1..=n {
            let same = i < n
                && long[i].to_bits() == long[start].to_bits()
                && lat[i].to_bits() == lat[start].to_bits();
            if same {
                continue;
            }
            let len = i - start;
            let at_zero = long[start] == 0.0 && lat[start] == 0.0;
            if len > hold && !at_zero {
                out.held_runs += 1;
                out.held_longest_s = out.held_longest_s.max((len - 1) as f64 * drive.dt);
            }
            start = i;
        }
    }
    let w = (checks.spike_window_s / drive.dt).round().max(1.0) as usize;
    let off_line = |a: &[f64], i: usize| (a[i] - 0.5 * (a[i - w] + a[i + w])).abs();
    // A spike also leaves the line of the samples whose window ends on it: flagged samples
    // within two half-windows of each other are one spike.
    let mut last: Option<usize> = None;
    for i in w..n.saturating_sub(w) {
        if off_line(long, i) > checks.spike_m_s2 || off_line(lat, i) > checks.spike_m_s2 {
            out.spikes += last.is_none_or(|l| i - l > 2 * w) as usize;
            last = Some(i);
        }
    }
    out.ends_accelerating =
        long[n - 1].abs() > checks.ends_above_m_s2 || lat[n - 1].abs() > checks.ends_above_m_s2;
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drive(a_long: Vec<f64>, a_lat: Vec<f64>, recorded: bool) -> Drive {
        Drive {
            name: "test".into(),
            t0: 0.0,
            dt: 0.01,
            a_long,
            a_lat,
            default_scale: 1.0,
            timing: recorded.then(|| SampleTiming::of(&[0.0, 0.01, 0.02])),
        }
    }

    /// A smooth manoeuvre that starts and ends at rest: no fault.
    fn smooth(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| {
                2.0 * (std::f64::consts::PI * i as f64 / (n - 1) as f64)
                    .sin()
                    .powi(2)
            })
            .collect()
    }

    #[test]
    fn a_clean_drive_has_no_fault() {
        let d = drive(smooth(2000), smooth(2000), true);
        let f = check(&d, &FaultChecks::default());
        assert!(!f.any(), "{f:?}");
    }

    #[test]
    fn each_fault_is_found_and_counted_once() {
        let checks = FaultChecks::default();
        let (mut long, mut lat) = (smooth(3000), smooth(3000));
        // Frozen for 2 s from sample 500, a 100 m/s² spike at 1500, a cut at 2400.
        let (l, r) = (long[500], lat[500]);
        long[500..700].fill(l);
        lat[500..700].fill(r);
        long[1500] = 100.0;
        long.truncate(2400);
        lat.truncate(2400);
        let f = check(&drive(long.clone(), lat.clone(), true), &checks);
        assert_eq!(f.held_runs, 1, "{f:?}");
        assert!((f.held_longest_s - 1.99).abs() < 1e-9, "{f:?}");
        assert_eq!(f.spikes, 1, "{f:?}");
        assert!(f.ends_accelerating, "{f:?}");
        // A synthetic drive's plateaus are not a frozen sensor; a drive at rest is not either.
        let f = check(&drive(long, lat, false), &checks);
        assert_eq!(f.held_runs, 0, "{f:?}");
        let f = check(&drive(vec![0.0; 500], vec![0.0; 500], true), &checks);
        assert!(!f.any(), "{f:?}");
    }

    #[test]
    fn sample_timing_counts_intervals_off_the_median() {
        let t = [0.0, 0.1, 0.2, 0.33, 0.4, 0.5, 0.9];
        let s = SampleTiming::of(&t);
        assert!((s.median_interval_s - 0.1).abs() < 1e-12, "{s:?}");
        // 0.13, 0.07 and 0.4 are more than 10 % off 0.1; 0.4 is a gap.
        assert_eq!(s.irregular_intervals, 3, "{s:?}");
        assert!((s.max_interval_error_s - 0.3).abs() < 1e-12, "{s:?}");
        assert!((s.longest_interval_s - 0.4).abs() < 1e-12, "{s:?}");
        assert_eq!(s.gaps, 1, "{s:?}");
        let lost = InputFaults {
            timing: Some(s),
            ..InputFaults::default()
        };
        assert!(lost.any() && lost.describe().contains("1 gap"), "{lost:?}");
        let jittered = SampleTiming::of(&[0.0, 0.13, 0.2, 0.33, 0.4]);
        assert_eq!(jittered.gaps, 0, "{jittered:?}");
        let jitter_only = InputFaults {
            timing: Some(jittered),
            ..InputFaults::default()
        };
        assert!(!jitter_only.any(), "{jitter_only:?}");
    }
}
