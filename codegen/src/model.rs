//! One axis of the platform as the MPC sees it: a translational and a tilt triple integrator.
//!
//! Axis state `x = [s, v, a, θ, ω, α]` (m, m/s, m/s², rad, rad/s, rad/s²), input
//! `u = [j, j_ang]` (m/s³, rad/s³). Longitudinal is surge + pitch, lateral is sway + roll.
//! Every quantity the cost or the constraints use is a linear functional `c·x` of this state;
//! the MPC linearises the tilt part of the specific force, G ≈ g·θ (the plants use g·sin θ).

use crate::tuning::Tuning;
use mca_runtime::GRAVITY;

/// Number of states per axis.
pub const NX: usize = 6;
/// Number of inputs per axis.
pub const NU: usize = 2;
/// Number of axes (longitudinal, lateral).
pub const AXES: usize = 2;

/// A quantity of one axis that is a linear functional of its state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// Displacement s, m.
    S,
    /// Velocity v, m/s.
    V,
    /// Acceleration a, m/s².
    A,
    /// Tilt θ, rad.
    Theta,
    /// Tilt rate ω, rad/s.
    Omega,
    /// Angular acceleration α, rad/s².
    Alpha,
    /// Specific force f = a + g·θ (linearised), m/s².
    F,
    /// Tilt-coordination part G = g·θ (linearised), m/s².
    G,
    /// Braking displacement s_brk = s + c_v v T_s + ½ c_u a T_s², m.
    SBrk,
    /// Braking tilt θ_brk = θ + c_ω ω T_θ + ½ c_u α T_θ², rad.
    ThetaBrk,
}

/// The quantities of the runtime's rows ([`mca_runtime::problem::Row`]), in its row order.
pub const ROW_QUANTITIES: [Quantity; mca_runtime::problem::ROWS] = [
    Quantity::Omega,
    Quantity::Theta,
    Quantity::ThetaBrk,
    Quantity::V,
    Quantity::A,
    Quantity::S,
    Quantity::SBrk,
];

impl Quantity {
    /// The functional `c` with `quantity = c·x` for the axis state `x = [s, v, a, θ, ω, α]`.
    pub fn functional(self, tuning: &Tuning) -> [f64; NX] {
        let g = GRAVITY;
        match self {
            Quantity::S => [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            Quantity::V => [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
            Quantity::A => [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
            Quantity::Theta => [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
            Quantity::Omega => [0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            Quantity::Alpha => [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            Quantity::F => [0.0, 0.0, 1.0, g, 0.0, 0.0],
            Quantity::G => [0.0, 0.0, 0.0, g, 0.0, 0.0],
            Quantity::SBrk => {
                let [c0, c1, c2] = crate::braking::s_brk(&tuning.braking);
                [c0, c1, c2, 0.0, 0.0, 0.0]
            }
            Quantity::ThetaBrk => {
                let [c0, c1, c2] = crate::braking::theta_brk(&tuning.braking);
                [0.0, 0.0, 0.0, c0, c1, c2]
            }
        }
    }
}

/// Evaluates `c·x`.
pub fn apply(c: &[f64; NX], x: &[f64; NX]) -> f64 {
    c.iter().zip(x).map(|(a, b)| a * b).sum()
}
