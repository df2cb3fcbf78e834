//! References of the MPC: scaling and the frequency split (paper, "Methodology").
//!
//! `f̂ = k·a_veh`; the low-pass part `Ĝ = LP(f̂)` is the tilt-coordination reference and the
//! high-pass part is its exact complement `â = f̂ − Ĝ`, so `â + Ĝ = f̂` holds to the last bit
//! of rounding. The low-pass is a Butterworth of the tuning's order at the cut-off, causal by
//! default, zero-phase on request (the drive is known in advance).

use crate::scenario::Drive;
use mca_codegen::tuning::Filter;
use mca_codegen::AxisPreview;

/// The references of one axis over the whole drive, m/s².
#[derive(Clone, Debug, PartialEq)]
pub struct AxisReference {
    /// Scaled specific force f̂.
    pub f: Vec<f64>,
    /// High-pass part â.
    pub a: Vec<f64>,
    /// Low-pass part Ĝ.
    pub g: Vec<f64>,
}

pub use mca_codegen::filter::complementary_split as split;

impl AxisReference {
    /// Scales the vehicle acceleration by `k` and splits it.
    pub fn new(a_veh: &[f64], k: f64, filter: &Filter, dt: f64) -> Self {
        let f: Vec<f64> = a_veh.iter().map(|a| k * a).collect();
        let (a, g) = split(&f, filter, dt);
        Self { f, a, g }
    }

    /// The preview seen at step `i`: samples i+1 ..= i+N, the last sample held past the end
    /// (zeros for an empty reference).
    pub fn preview(&self, i: usize, n: usize) -> AxisPreview {
        // Past the end the last sample holds; an empty reference previews zeros.
        let pick = |v: &Vec<f64>| -> Vec<f64> {
            (i + 1..=i + n)
                .map(|j| v.get(j).or(v.last()).copied().unwrap_or(0.0))
                .collect()
        };
        AxisPreview {
            f: pick(&self.f),
            a: pick(&self.a),
            g: pick(&self.g),
        }
    }
}

/// The references of both axes of a drive.
pub fn references(drive: &Drive, k: f64, filter: &Filter) -> [AxisReference; 2] {
    [
        AxisReference::new(&drive.a_long, k, filter, drive.dt),
        AxisReference::new(&drive.a_lat, k, filter, drive.dt),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preview_holds_the_last_sample_and_tolerates_empty_references() {
        let r = AxisReference {
            f: vec![1.0, 2.0, 3.0],
            a: vec![0.0; 3],
            g: vec![1.0, 2.0, 3.0],
        };
        assert_eq!(r.preview(0, 4).f, vec![2.0, 3.0, 3.0, 3.0]);
        let empty = AxisReference {
            f: vec![],
            a: vec![],
            g: vec![],
        };
        assert_eq!(empty.preview(5, 3).g, vec![0.0; 3]);
    }
}
