//! Adaptive washout weights (paper, section "Washout").
//!
//! `w_s = k1 / (k2 (|s| − s_0)² + Δ)` and `w_θ = k3 / (k2 (|θ| − θ_0)² + Δ)`: small near the
//! neutral position, rising steeply towards the limits, so one setting serves every scenario.
//!
//! How they enter the MPC (the paper leaves it open): the weights are evaluated once per step
//! from the *measured* platform state of each axis and held constant over the horizon. The
//! step's problem is then a convex QP whose Hessian is affine in (w_s, w_θ) of each axis.

use crate::tuning::Washout;

/// The washout weights of one axis at one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WashoutWeights {
    /// w_s, weight on s², per m².
    pub w_s: f64,
    /// w_θ, weight on θ², per rad².
    pub w_theta: f64,
}

/// Weights for displacement `s` (m) and tilt `theta` (rad).
pub fn weights(s: f64, theta: f64, w: &Washout) -> WashoutWeights {
    let ds = s.abs() - w.s_0;
    let dt = theta.abs() - w.theta_0_deg.to_radians();
    WashoutWeights {
        w_s: w.k1 / (w.k2 * ds * ds + w.delta),
        w_theta: w.k3 / (w.k2 * dt * dt + w.delta),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neutral_and_limit_values() {
        let w = Washout::default();
        let n = weights(0.0, 0.0, &w);
        assert!((n.w_s - 1.0 / (50.0 * 0.25 + 0.01)).abs() < 1e-12);
        let th0 = 30f64.to_radians();
        assert!((n.w_theta - 0.1 / (50.0 * th0 * th0 + 0.01)).abs() < 1e-12);
        let l = weights(-0.5, th0, &w);
        assert!((l.w_s - 100.0).abs() < 1e-9 && (l.w_theta - 10.0).abs() < 1e-9);
        // Symmetric in the sign of the state, increasing towards the limit.
        assert_eq!(weights(0.3, 0.1, &w), weights(-0.3, -0.1, &w));
        assert!(weights(0.4, 0.0, &w).w_s > weights(0.2, 0.0, &w).w_s);
    }
}
