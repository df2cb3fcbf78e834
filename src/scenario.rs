//! Scenarios: the paper's three test drives and drive files.
//!
//! - `step`: rest 5 s, +0.8 m/s² for 8 s, rest 12 s (25 s), both axes; default k = 1.
//! - `multisine`: Σ Aᵢ sin(2π fᵢ t) with fᵢ = 0.1, 0.15, 0.2, 0.5 Hz and Aᵢ = 1, 0.8, 0.1,
//!   0.6 m/s², both axes, 40 s (two periods of the 20 s pattern); default k = 0.3.
//! - `slalom`: a synthetic stand-in for the paper's recorded slalom (not public), 50 s,
//!   default k = 0.2; its formula is [`slalom`]'s documentation and the README's.
//! - any other argument is a drive: a CSV file (the contract of [`crate::drive`]), a CarSim
//!   text export or a KITTI raw drive folder.

use crate::drive::faults::SampleTiming;
pub use crate::drive::Drive;
use crate::drive::{self, DriveError};
use std::f64::consts::PI;
use std::path::Path;

/// Names of the built-in scenarios.
pub const BUILTIN: [&str; 3] = ["step", "multisine", "slalom"];

/// Error naming a scenario.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// Neither a built-in name nor a file.
    #[error(
        "unknown scenario `{0}`: expected step, multisine, slalom, or the path of a drive (CSV file, CarSim export or KITTI folder)"
    )]
    Unknown(String),
    /// The drive file is malformed.
    #[error(transparent)]
    Drive(#[from] DriveError),
}

/// Loads a built-in scenario by name, or a drive file by path.
pub fn load(spec: &str, dt: f64) -> Result<Drive, ScenarioError> {
    if let Some(d) = builtin(spec, dt) {
        return Ok(d);
    }
    let path = Path::new(spec);
    let looks_like_file = spec.ends_with(".csv") || path.exists() || spec.contains('/');
    if !looks_like_file {
        return Err(ScenarioError::Unknown(spec.into()));
    }
    let samples = drive::read_any(path)?;
    let (t0, a_long, a_lat) = samples.resample(dt);
    Ok(Drive {
        name: spec.into(),
        t0,
        dt,
        a_long,
        a_lat,
        default_scale: 1.0,
        timing: Some(SampleTiming::of(&samples.t)),
    })
}

/// A built-in scenario at sample time `dt`, or `None` for an unknown name.
pub fn builtin(name: &str, dt: f64) -> Option<Drive> {
    let (duration, scale, f): (f64, f64, fn(f64) -> (f64, f64)) = match name {
        "step" => (25.0, 1.0, |t| (step(t), step(t))),
        "multisine" => (40.0, 0.3, |t| (multisine(t), multisine(t))),
        "slalom" => (50.0, 0.2, slalom),
        _ => return None,
    };
    let count = (duration / dt).round() as usize + 1;
    let (a_long, a_lat) = (0..count).map(|i| f(i as f64 * dt)).unzip();
    Some(Drive {
        name: name.into(),
        t0: 0.0,
        dt,
        a_long,
        a_lat,
        default_scale: scale,
        timing: None,
    })
}

/// The paper's step: 0.8 m/s² from 5 s to 13 s, zero otherwise.
pub fn step(t: f64) -> f64 {
    if (5.0..13.0).contains(&t) {
        0.8
    } else {
        0.0
    }
}

/// The paper's multisine, m/s².
pub fn multisine(t: f64) -> f64 {
    [(0.1, 1.0), (0.15, 0.8), (0.2, 0.1), (0.5, 0.6)]
        .iter()
        .map(|&(f, a)| a * (2.0 * PI * f * t).sin())
        .sum()
}

/// Smooth 0→1 ramp over `[t0, t0 + len]` (raised cosine).
fn ramp(t: f64, t0: f64, len: f64) -> f64 {
    let x = ((t - t0) / len).clamp(0.0, 1.0);
    0.5 - 0.5 * (PI * x).cos()
}

/// Synthetic slalom `(a_long, a_lat)` at time `t`, m/s², standing in for the paper's
/// recorded drive (a 0.2 Hz, ≈4 m/s² slalom; the recording is not public):
///
/// - lateral: `a_lat = 4 · e(t) · sin(2π·0.2·(t − 3))` for t ≥ 3 s, where the envelope
///   e(t) rises over 3–6 s and falls over 44–47 s (raised cosines), so the car weaves for
///   about 40 s (8 cycles at full amplitude) and drives straight at the ends;
/// - longitudinal: the driver pulls away, `+1.5 m/s² · bump(0–3 s)` (a raised-cosine pulse),
///   then, while weaving, the tyres' cornering drag slows the car at twice the slalom
///   frequency, `−0.1 · a_lat²/4`, and it brakes at the end, `−2 m/s² · bump(46–50 s)`.
///
/// where `bump(t_a–t_b)` is `sin²(π (t − t_a)/(t_b − t_a))` inside the interval, 0 outside.
pub fn slalom(t: f64) -> (f64, f64) {
    let bump = |ta: f64, tb: f64| {
        if (ta..=tb).contains(&t) {
            (PI * (t - ta) / (tb - ta)).sin().powi(2)
        } else {
            0.0
        }
    };
    let env = ramp(t, 3.0, 3.0) * (1.0 - ramp(t, 44.0, 3.0));
    let a_lat = if t >= 3.0 {
        4.0 * env * (2.0 * PI * 0.2 * (t - 3.0)).sin()
    } else {
        0.0
    };
    let a_long = 1.5 * bump(0.0, 3.0) - 0.1 * a_lat * a_lat / 4.0 - 2.0 * bump(46.0, 50.0);
    (a_long, a_lat)
}
