//! Settings of the live loop: the watchdog, the fade-in, the return to neutral and when it
//! counts as reached, how samples come onto the clock, the axes' signs.

use crate::plant::AxisOutput;

/// How input samples, arriving at their own rate, are brought onto the controller's clock.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Resample {
    /// The newest sample, held until the next one (no added delay).
    #[default]
    Hold,
    /// Linear between the two newest samples, one input period late (smooth, delayed).
    Linear,
}

/// When the platform counts as at neutral: every axis within these of rest at the origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeutralTolerance {
    /// |s|, m. Default 1e-3.
    pub s: f64,
    /// |v|, m/s. Default 1e-3.
    pub v: f64,
    /// |θ|, °. Default 0.05.
    pub theta_deg: f64,
    /// |ω|, °/s. Default 0.05.
    pub omega_deg_s: f64,
}

impl Default for NeutralTolerance {
    fn default() -> Self {
        Self {
            s: 1e-3,
            v: 1e-3,
            theta_deg: 0.05,
            omega_deg_s: 0.05,
        }
    }
}

impl NeutralTolerance {
    /// Whether both axes are at neutral.
    pub fn holds(&self, out: &[AxisOutput; 2]) -> bool {
        out.iter().all(|o| {
            o.trans.p.abs() <= self.s
                && o.trans.v.abs() <= self.v
                && o.tilt.p.abs().to_degrees() <= self.theta_deg
                && o.tilt.v.abs().to_degrees() <= self.omega_deg_s
        })
    }
}

/// Settings of the live loop.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveSettings {
    /// Input silence after which the input counts as lost, s. Default 0.1.
    pub watchdog_s: f64,
    /// Time over which the cue fades back in when the input returns (and at the first
    /// input), s; 0 switches at once. Default 0.5.
    pub resume_s: f64,
    /// Time constant τ of the return to neutral, s (a triple pole at −1/τ per chain; the
    /// MPC's limits bound it further). Default [`mca_runtime::solver::neutral::RETURN_TIME_S`]
    /// (0.5), the runtime's own after a non-finite input.
    pub return_time_s: f64,
    /// How samples are brought onto the clock. Default [`Resample::Hold`].
    pub resample: Resample,
    /// When the platform is at neutral.
    pub neutral: NeutralTolerance,
    /// Longest a shutdown waits for neutral before it stops anyway, s. Default 30.
    pub shutdown_timeout_s: f64,
    /// Axes `[long, lat]` whose input sign is reversed (a game with another convention).
    /// Default neither.
    pub flip: [bool; 2],
}

impl Default for LiveSettings {
    fn default() -> Self {
        Self {
            watchdog_s: 0.1,
            resume_s: 0.5,
            return_time_s: mca_runtime::solver::neutral::RETURN_TIME_S,
            resample: Resample::Hold,
            neutral: NeutralTolerance::default(),
            shutdown_timeout_s: 30.0,
            flip: [false; 2],
        }
    }
}
