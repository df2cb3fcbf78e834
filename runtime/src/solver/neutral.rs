//! The return to neutral that a step with non-finite input tracks ([`super::Solver::step`]).
//!
//! From the state x₀, each chain of each axis (translation `[s, v, a]`, tilt `[θ, ω, α]`) is
//! driven to rest at the centre by the jerk `u = −(p³ x₁ + 3p² x₂ + 3p x₃)`, a triple pole at
//! `−p = −1/τ`, and the MPC tracks that motion as its cue: `â_k = a_k`, `Ĝ_k = g θ_k`,
//! `f̂_k = â_k + Ĝ_k`. The MPC keeps every limit on the way; the poles set how fast it goes.

use super::dense::ChainModel;
use super::{Path, References, Solver, StepOutput, StepStats};
use crate::model::GRAVITY;
use crate::problem::{AXES, NU, NX};
use crate::real::Real;
use crate::status::StepStatus;

/// τ of the return to neutral, s (a triple pole at −1/τ per chain): the settled state is
/// reached in about 6τ. `mca serve`'s `--return-time-s` defaults to it.
pub const RETURN_TIME_S: f64 = 0.5;

/// The references of a return to neutral from `x0` over the horizon, with time constant
/// `tau` (s), on the problem's chain model.
pub fn return_to_neutral<T: Real, const N: usize>(
    chain: &ChainModel<T>,
    x0: &[[T; NX]; AXES],
    tau: T,
) -> References<T, N> {
    let rate = T::ONE / tau;
    let gain = [
        rate * rate * rate,
        T::of(3.0) * rate * rate,
        T::of(3.0) * rate,
    ];
    let step = |x: [T; 3]| -> [T; 3] {
        let u = -(gain[0] * x[0] + gain[1] * x[1] + gain[2] * x[2]);
        chain.step::<3, 1>(&x, &[u])
    };
    let mut refs = References::default();
    for ax in 0..AXES {
        let x = &x0[ax];
        let (mut trans, mut tilt) = ([x[0], x[1], x[2]], [x[3], x[4], x[5]]);
        for k in 0..N {
            trans = step(trans);
            tilt = step(tilt);
            let (acc, grav) = (trans[2], T::of(GRAVITY) * tilt[0]);
            refs.f[ax][k] = acc + grav;
            refs.a[ax][k] = acc;
            refs.g[ax][k] = grav;
        }
    }
    refs
}

impl<T: Real, const N: usize> Solver<'_, T, N> {
    /// Non-finite input: a return to neutral. From the measured state where it is finite,
    /// else from where the last command took the platform by the model, the step is solved
    /// as any other on the cue of a return to rest at the centre (this module's, τ =
    /// [`RETURN_TIME_S`]), so its command holds every limit; without such a state
    /// (a cold solver and a non-finite measurement), zero jerk. The status says the input
    /// was not finite whatever the solve did; consecutive faults warm-start each other, and
    /// the first step with good input starts cold.
    pub(super) fn fault(&mut self, x0: &[[T; NX]; AXES]) -> StepOutput<T> {
        let finite = |x: &[[T; NX]; AXES]| x.iter().flatten().all(|v| v.is_finite());
        let start = if finite(x0) {
            Some(*x0)
        } else {
            self.predicted.filter(finite)
        };
        if !core::mem::replace(&mut self.in_fault, false) {
            // The working set is the cue's: start the neutral one cold.
            self.start_cold();
        }
        let (command, mut stats) = match start {
            Some(x) => {
                let cue = return_to_neutral(&self.chain, &x, T::of(RETURN_TIME_S));
                let out = self.solve_step(&x, &cue);
                (out.command, out.stats)
            }
            None => ([[T::ZERO; NU]; AXES], StepStats::default()),
        };
        self.in_fault = true;
        stats.path = Path::Fault;
        StepOutput {
            command,
            status: StepStatus::NumericalTrouble,
            stats,
        }
    }
}
