//! The platform's internal model: one triple integrator per degree of freedom.
//!
//! The paper (eq. "triple_integrator") models each translational and rotational degree of
//! freedom as position, velocity and acceleration driven by jerk. With the jerk held
//! constant over a sample of length `dt` (zero-order hold) the integration is exact:
//!
//! ```text
//! p⁺ = p + dt·v + dt²/2·a + dt³/6·j
//! v⁺ =     v    + dt·a    + dt²/2·j
//! a⁺ =              a     + dt·j
//! ```
//!
//! so the discrete model, the condensed prediction and the simulated plant all use the same
//! coefficients, computed here once.

/// Standard gravity g, in m/s². The tilt part of the specific force is g·sin θ.
pub const GRAVITY: f64 = 9.81;

/// State of one triple integrator: position, velocity, acceleration.
///
/// Units follow the degree of freedom: m, m/s, m/s² for translation (s, v, a);
/// rad, rad/s, rad/s² for tilt (θ, ω, α).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ChainState {
    /// Position (m or rad).
    pub p: f64,
    /// Velocity (m/s or rad/s).
    pub v: f64,
    /// Acceleration (m/s² or rad/s²).
    pub a: f64,
}

impl ChainState {
    /// The state as an array `[p, v, a]`.
    pub const fn to_array(self) -> [f64; 3] {
        [self.p, self.v, self.a]
    }

    /// A state from an array `[p, v, a]`.
    pub const fn from_array(x: [f64; 3]) -> Self {
        Self {
            p: x[0],
            v: x[1],
            a: x[2],
        }
    }
}

/// The exact discretisation of a triple integrator at sample time `dt`.
///
/// `x⁺ = A·x + B·j` with `A = [[1, dt, dt²/2], [0, 1, dt], [0, 0, 1]]` and
/// `B = [dt³/6, dt²/2, dt]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chain {
    /// State transition matrix A (row major).
    pub a: [[f64; 3]; 3],
    /// Input vector B (jerk to state).
    pub b: [f64; 3],
}

impl Chain {
    /// The discrete model for sample time `dt` in seconds.
    pub fn new(dt: f64) -> Self {
        let dt2 = dt * dt;
        Self {
            a: [[1.0, dt, 0.5 * dt2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]],
            b: [dt2 * dt / 6.0, 0.5 * dt2, dt],
        }
    }

    /// One sample with constant jerk `j` (m/s³ or rad/s³).
    pub fn step(&self, x: ChainState, j: f64) -> ChainState {
        let x = x.to_array();
        let mut out = [0.0; 3];
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.a[i][0] * x[0] + self.a[i][1] * x[1] + self.a[i][2] * x[2] + self.b[i] * j;
        }
        ChainState::from_array(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_matches_closed_form_integration() {
        // Analytic solution of p''' = j from (p0, v0, a0) after time t.
        let (p0, v0, a0, j, dt) = (0.1, -0.3, 0.7, 2.5, 0.01);
        let x = Chain::new(dt).step(
            ChainState {
                p: p0,
                v: v0,
                a: a0,
            },
            j,
        );
        let p = p0 + v0 * dt + a0 * dt * dt / 2.0 + j * dt * dt * dt / 6.0;
        let v = v0 + a0 * dt + j * dt * dt / 2.0;
        let a = a0 + j * dt;
        assert!((x.p - p).abs() < 1e-15 && (x.v - v).abs() < 1e-15 && (x.a - a).abs() < 1e-15);
    }
}
