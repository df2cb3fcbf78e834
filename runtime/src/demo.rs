//! A self-contained closed loop that runs the same on a host and on a microcontroller: the
//! paper's step scenario on the MPC's own model, so a target's commands can be compared with
//! the host's step by step.
//!
//! - drive: `f̂ = k·0.8 m/s²` on both axes for 5 s ≤ t < 13 s, else 0 (the paper's step);
//! - split: `Ĝ` = first-order Butterworth low-pass of f̂ at `cutoff_hz` (bilinear, pre-warped,
//!   started at rest), `â = f̂ − Ĝ`; the preview runs a copy of the filter N samples ahead (the
//!   drive is known in advance, as in the paper);
//! - plant: the exact triple integrators with `f = a + g·sin θ` (a series for sin, so no `libm`
//!   call beyond the square root).

use crate::model::GRAVITY;
use crate::problem::{AXES, NU, NX};
use crate::real::Real;
use crate::solver::{References, Solver, StepOutput};

/// What the demo loop needs besides the solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DemoConfig<T> {
    /// Scale k of the step (1 in the paper).
    pub scale: T,
    /// Cut-off of the split, Hz (0.5 in the paper).
    pub cutoff_hz: T,
    /// Time of the first step, s.
    pub t0: T,
    /// Number of steps.
    pub steps: usize,
}

/// One step of the demo: time, command, status, iterations and the plant's specific force.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DemoStep<T> {
    /// Step index.
    pub index: usize,
    /// The solver's output.
    pub output: StepOutput<T>,
    /// Plant specific force per axis before the command acts, m/s².
    pub f: [T; AXES],
    /// Reference f̂ per axis at the same instant, m/s².
    pub f_ref: [T; AXES],
}

/// The scaled step reference at time `t`.
fn step_reference<T: Real>(t: T, scale: T) -> T {
    if t >= T::of(5.0) && t < T::of(13.0) {
        scale * T::of(0.8)
    } else {
        T::ZERO
    }
}

/// sin by its Taylor series to x⁹ (|θ| ≤ 30° here: error below 1e-8).
fn sin<T: Real>(x: T) -> T {
    let x2 = x * x;
    x * (T::ONE
        - x2 / T::of(6.0)
            * (T::ONE
                - x2 / T::of(20.0) * (T::ONE - x2 / T::of(42.0) * (T::ONE - x2 / T::of(72.0)))))
}

/// Runs the loop, calling `report` after every step. Never allocates.
pub fn run<T: Real, const N: usize>(
    solver: &mut Solver<'_, T, N>,
    refs: &mut References<T, N>,
    cfg: &DemoConfig<T>,
    dt: T,
    mut report: impl FnMut(&DemoStep<T>),
) {
    // First-order low-pass by the bilinear transform, pre-warped at the cut-off.
    let w = T::of(core::f64::consts::PI) * cfg.cutoff_hz * dt;
    let kk = tan(w);
    let b0 = kk / (T::ONE + kk);
    let a1 = (kk - T::ONE) / (kk + T::ONE);
    let filter = |state: &mut (T, T), x: T| {
        // y = b0 (x + x₋₁) − a1 y₋₁, state = (x₋₁, y₋₁)
        let y = b0 * (x + state.0) - a1 * state.1;
        *state = (x, y);
        y
    };
    let a = [
        [T::ONE, dt, dt * dt / T::of(2.0)],
        [T::ZERO, T::ONE, dt],
        [T::ZERO, T::ZERO, T::ONE],
    ];
    let b = [dt * dt * dt / T::of(6.0), dt * dt / T::of(2.0), dt];
    let integrate = |x: [T; 3], j: T| {
        [
            a[0][0] * x[0] + a[0][1] * x[1] + a[0][2] * x[2] + b[0] * j,
            a[1][1] * x[1] + a[1][2] * x[2] + b[1] * j,
            a[2][2] * x[2] + b[2] * j,
        ]
    };
    let mut x = [[T::ZERO; NX]; AXES];
    let mut lp = (T::ZERO, T::ZERO);
    let time = |i: usize| cfg.t0 + dt * T::of(i as f64);
    for i in 0..cfg.steps {
        // Preview k = 1..N from the present filter state.
        let mut ahead = lp;
        for k in 0..N {
            let f = step_reference(time(i + k + 1), cfg.scale);
            let g = filter(&mut ahead, f);
            for ax in 0..AXES {
                refs.f[ax][k] = f;
                refs.g[ax][k] = g;
                refs.a[ax][k] = f - g;
            }
        }
        let f_now = step_reference(time(i), cfg.scale);
        let plant_f: [T; AXES] =
            core::array::from_fn(|ax| x[ax][2] + T::of(GRAVITY) * sin(x[ax][3]));
        let out = solver.step(&x, refs);
        report(&DemoStep {
            index: i,
            output: out,
            f: plant_f,
            f_ref: [f_now; AXES],
        });
        for ax in 0..AXES {
            let [j, jr]: [T; NU] = out.command[ax];
            let t = integrate([x[ax][0], x[ax][1], x[ax][2]], j);
            let r = integrate([x[ax][3], x[ax][4], x[ax][5]], jr);
            x[ax] = [t[0], t[1], t[2], r[0], r[1], r[2]];
        }
        // Advance the present filter state by one sample.
        let _ = filter(&mut lp, step_reference(time(i + 1), cfg.scale));
    }
}

/// tan by sin/cos series (the argument is π f_c dt ≈ 0.016 here).
fn tan<T: Real>(x: T) -> T {
    let x2 = x * x;
    let c = T::ONE - x2 / T::of(2.0) * (T::ONE - x2 / T::of(12.0) * (T::ONE - x2 / T::of(30.0)));
    sin(x) / c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_match_std() {
        for &x in &[0.0f64, 0.1, -0.3, 0.52] {
            assert!((sin(x) - x.sin()).abs() < 1e-8);
        }
        assert!((tan(0.016f64) - 0.016f64.tan()).abs() < 1e-12);
    }
}
