//! The classical washout filter (Reid and Nahon, 1985), the algorithm most motion software
//! runs, as the MPC's comparison (`--algorithm classical`). Per axis (surge with pitch, sway
//! with roll), from the scaled reference f̂:
//!
//! - **Translation**: `a = k_t s³ / ((s² + 2ζ_hp ω_hp s + ω_hp²)(s + ω_b)) · f̂`, a
//!   third-order high-pass: the onset of a cue passes, its sustained part does not, and the
//!   three zeros at the origin bring velocity and position back to neutral (washout).
//! - **Tilt coordination**: `θ = asin(LP(f̂)/g)` with `LP = ω_lp² / (s² + 2ζ_lp ω_lp s +
//!   ω_lp²)`, limited to the tilt limit and, sample by sample, to the tilt-rate threshold
//!   (3 °/s): the sustained part is rendered by gravity, below perception.
//! - **Scaling and limiting**: the filters' motion is realised on a reference chain per
//!   channel (the translational acceleration reaches the high-pass output in one sample; the
//!   tilt rate reaches the limited tilt's rate in two, deadbeat, so the rate limit holds at
//!   every sample); the platform follows the reference by state feedback with a triple pole
//!   at −ω_track (on the model plant it is the reference exactly); and the runtime's safe
//!   command limits every move so that the next state holds every hard limit and the braking
//!   disc, whatever the drive.
//!
//! The filters are discretised by the bilinear transform, pre-warped at their natural
//! frequencies. **Parameters** (`study::classical_tuning::tune`): with ζ = 1, ω_b = ω_hp/4
//! and the tilt low-pass at the frequency split's cut-off, for each ω_hp of a grid the
//! largest gain k_t ≤ 1 that keeps the paper's three scenarios, at their scales, inside every
//! hard limit with no help from the limiter, and of those the ω_hp with the least sum of the
//! three RMSEs; then the largest ω_track of a grid with which the three stay inside the
//! workspace on the emulator too (its lag and transport delay are what the tracker must not
//! amplify). `mca.toml`'s `[classical]` holds the result (a test reruns the procedure).

use crate::filter::{FilterState, Section};
use crate::plant::VIOLATION_TOL;
use mca_codegen::tuning::Classical as Params;
use mca_codegen::Tuning;
use mca_runtime::problem::Problem;
use mca_runtime::solver::safe_command;
use mca_runtime::{Chain, ChainState, GRAVITY};

/// The bilinear constant pre-warped at ω (rad/s): `ω / tan(ω dt / 2)`.
fn prewarp(w: f64, dt: f64) -> f64 {
    w / (0.5 * w * dt).tan()
}

/// The translational channel's sections: the second-order high-pass, then the first-order
/// one with the gain k_t.
pub fn translation_sections(p: &Params, dt: f64) -> Vec<Section> {
    let w = p.hp_omega;
    let hp2 = Section::bilinear2(
        [1.0, 0.0, 0.0],
        [1.0, 2.0 * p.hp_zeta * w, w * w],
        prewarp(w, dt),
    );
    let hp1 = Section::bilinear1(
        [p.gain, 0.0],
        [1.0, p.hp_omega_b],
        prewarp(p.hp_omega_b, dt),
    );
    vec![hp2, hp1]
}

/// The tilt-coordination low-pass (of f̂, before `asin(·/g)`).
pub fn tilt_sections(p: &Params, dt: f64) -> Vec<Section> {
    let w = p.lp_omega;
    vec![Section::bilinear2(
        [0.0, 0.0, w * w],
        [1.0, 2.0 * p.lp_zeta * w, w * w],
        prewarp(w, dt),
    )]
}

/// The analog transfer functions at `s = jω` (ω in rad/s) as `(re, im)`: the translational
/// channel and the tilt low-pass, for checking the discretisation.
pub fn analog_response(p: &Params, w: f64) -> [(f64, f64); 2] {
    type C = (f64, f64);
    let mul = |a: C, b: C| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
    let div = |a: C, b: C| {
        let d = b.0 * b.0 + b.1 * b.1;
        ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
    };
    let s = (0.0, w);
    let quad = |zeta: f64, wn: f64| (wn * wn - w * w, 2.0 * zeta * wn * w);
    let s3 = mul(mul(s, s), s);
    let trans = div(
        (p.gain * s3.0, p.gain * s3.1),
        mul(quad(p.hp_zeta, p.hp_omega), (p.hp_omega_b, w)),
    );
    let tilt = div((p.lp_omega * p.lp_omega, 0.0), quad(p.lp_zeta, p.lp_omega));
    [trans, tilt]
}

/// One axis of the classical washout in operation.
#[derive(Clone, Debug)]
struct Axis {
    translation: FilterState,
    tilt: FilterState,
    /// The limited tilt command, rad.
    theta: f64,
    /// The reference motion of the translational chain (s, v, a).
    trans_ref: ChainState,
    /// The reference motion of the tilt chain (θ, ω, α).
    tilt_ref: ChainState,
}

/// What one step of the classical washout gives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClassicalStep {
    /// The command per axis `[j, j_ang]`.
    pub command: [[f64; 2]; 2],
    /// Whether the limiter changed the command materially (by more than
    /// [`VIOLATION_TOL`] in the next acceleration of some chain).
    pub limited: bool,
    /// Whether every hard limit can be met at the next state (false: the state is already
    /// beyond what one sample can correct; the command comes closest).
    pub feasible: bool,
}

/// The classical washout (see the module documentation).
#[derive(Clone, Debug)]
pub struct ClassicalWashout {
    dt: f64,
    chain: Chain,
    axes: [Axis; 2],
    theta_max: f64,
    omega_max: f64,
    /// `[p³, 3p², 3p]` for p = ω_track.
    track: [f64; 3],
    limiter: Option<Problem<'static, f64>>,
    soft_tilt_rate: bool,
}

impl ClassicalWashout {
    /// At rest at neutral, with the tuning's `[classical]` parameters and limits; `limiter`
    /// (the problem data whose rows hold the hard limits) limits every command, and with
    /// `soft_tilt_rate` the tilt rate is not one of its limits.
    pub fn new(
        tuning: &Tuning,
        limiter: Option<Problem<'static, f64>>,
        soft_tilt_rate: bool,
    ) -> Self {
        let p = &tuning.classical;
        let dt = tuning.dt;
        let axis = Axis {
            translation: FilterState::at_rest(translation_sections(p, dt)),
            tilt: FilterState::at_rest(tilt_sections(p, dt)),
            theta: 0.0,
            trans_ref: ChainState::default(),
            tilt_ref: ChainState::default(),
        };
        let w = p.track_omega;
        Self {
            dt,
            chain: Chain::new(dt),
            axes: [axis.clone(), axis],
            theta_max: tuning.limits.theta(),
            omega_max: tuning.limits.omega(),
            track: [w * w * w, 3.0 * w * w, 3.0 * w],
            limiter,
            soft_tilt_rate,
        }
    }

    /// Back at rest at neutral: the filters, the tilt command and the reference motion.
    pub fn reset(&mut self) {
        for axis in &mut self.axes {
            axis.translation.reset();
            axis.tilt.reset();
            axis.theta = 0.0;
            axis.trans_ref = ChainState::default();
            axis.tilt_ref = ChainState::default();
        }
    }

    /// One step: the scaled reference f̂ now per axis (m/s²) and the platform's state per
    /// axis `[s, v, a, θ, ω, α]`.
    pub fn step(&mut self, f_hat: [f64; 2], x0: &[[f64; 6]; 2]) -> ClassicalStep {
        let dt = self.dt;
        let mut command = [[0.0; 2]; 2];
        for (ax, axis) in self.axes.iter_mut().enumerate() {
            // Translation: the reference's acceleration reaches the high-pass output.
            let a = axis.translation.push(f_hat[ax]);
            let j_trans = (a - axis.trans_ref.a) / dt;
            // Tilt coordination, limited in angle, then in rate.
            let sin_max = self.theta_max.sin();
            let target = (axis.tilt.push(f_hat[ax]) / GRAVITY)
                .clamp(-sin_max, sin_max)
                .asin();
            let step = (target - axis.theta).clamp(-self.omega_max * dt, self.omega_max * dt);
            axis.theta += step;
            let rate = step / dt;
            // Deadbeat on (ω, α) towards (rate, 0): ω reaches the mean of the last two rates.
            let r = axis.tilt_ref;
            let j_tilt = -((r.v - rate) / (dt * dt) + 1.5 * r.a / dt);
            // The platform follows the reference.
            let follow = |reference: &ChainState, x: &[f64]| {
                self.track[0] * (reference.p - x[0])
                    + self.track[1] * (reference.v - x[1])
                    + self.track[2] * (reference.a - x[2])
            };
            command[ax] = [
                j_trans + follow(&axis.trans_ref, &x0[ax][0..3]),
                j_tilt + follow(&axis.tilt_ref, &x0[ax][3..6]),
            ];
            axis.trans_ref = self.chain.step(axis.trans_ref, j_trans);
            axis.tilt_ref = self.chain.step(axis.tilt_ref, j_tilt);
        }
        match &self.limiter {
            Some(problem) => {
                let (limited, feasible) =
                    safe_command::limit(problem, x0, command, self.soft_tilt_rate);
                // Material only: a change that moves the next acceleration of some chain by
                // more than the tolerance of a limit (the filters' own rate limit sits on
                // the threshold, where the limiter's arithmetic differs in the last bits).
                let moved = (0..2).any(|ax| {
                    (0..2).any(|c| (limited[ax][c] - command[ax][c]).abs() * dt > VIOLATION_TOL)
                });
                ClassicalStep {
                    command: limited,
                    limited: moved,
                    feasible,
                }
            }
            None => ClassicalStep {
                command,
                limited: false,
                feasible: true,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::cascade_response;
    use crate::plant::{ModelPlant, Plant};

    fn close(a: (f64, f64), b: (f64, f64), tol: f64) -> bool {
        (a.0 - b.0).hypot(a.1 - b.1) <= tol * b.0.hypot(b.1).max(1e-300)
    }

    #[test]
    fn the_discrete_filters_are_the_analog_ones_on_the_warped_axis() {
        // The bilinear transform maps the analog frequency K tan(ω dt / 2) to ω exactly; at
        // each filter's own natural frequency (pre-warped) the two agree exactly.
        let p = Params::default();
        let dt = 0.01;
        let trans = translation_sections(&p, dt);
        let tilt = tilt_sections(&p, dt);
        let k = prewarp(p.lp_omega, dt);
        for f in [0.01, 0.05, 0.2, 0.5, 1.0, 3.0, 10.0] {
            let w = 2.0 * std::f64::consts::PI * f;
            let analog = analog_response(&p, k * (0.5 * w * dt).tan());
            assert!(
                close(cascade_response(&tilt, dt, f), analog[1], 1e-9),
                "tilt at {f} Hz"
            );
        }
        // Translation: two sections warped at two frequencies; at each it holds for its own.
        let w = p.hp_omega;
        let f = w / (2.0 * std::f64::consts::PI);
        let digital = cascade_response(&trans[..1], dt, f);
        let analog = (-w * w, 0.0);
        let quad = (0.0, 2.0 * p.hp_zeta * w * w);
        let expect = (
            (analog.0 * quad.0 + analog.1 * quad.1) / (quad.0 * quad.0 + quad.1 * quad.1),
            (analog.1 * quad.0 - analog.0 * quad.1) / (quad.0 * quad.0 + quad.1 * quad.1),
        );
        assert!(close(digital, expect, 1e-9), "{digital:?} {expect:?}");
        // Below the frequencies that matter the whole channel is the analog one to 0.1 %.
        for f in [0.02, 0.1, 0.3, 1.0] {
            let w = 2.0 * std::f64::consts::PI * f;
            assert!(
                close(
                    cascade_response(&trans, dt, f),
                    analog_response(&p, w)[0],
                    1e-3
                ),
                "translation at {f} Hz"
            );
        }
        // High-pass of order three: nothing at DC; low-pass: unity at DC.
        assert!(cascade_response(&trans, dt, 0.0).0.abs() < 1e-12);
        assert!((cascade_response(&tilt, dt, 0.0).0 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_sustained_cue_is_tilt_below_the_rate_threshold_and_translation_washes_out() {
        let tuning = Tuning::default();
        let mut w = ClassicalWashout::new(&tuning, None, false);
        let mut plant = ModelPlant::new(tuning.dt);
        let f = 1.0; // m/s², held for 60 s
        let mut max_rate: f64 = 0.0;
        for _ in 0..6000 {
            let out = plant.output();
            max_rate = max_rate.max(out[0].tilt.v.abs());
            let step = w.step([f, 0.0], &[out[0].state(), out[1].state()]);
            plant.step(step.command);
        }
        let out = plant.output();
        assert!(
            max_rate <= tuning.limits.omega() * (1.0 + 1e-9),
            "{max_rate}"
        );
        // Gravity renders it all: g sin θ = f, and the platform is back at the centre.
        assert!((out[0].g - f).abs() < 1e-6, "{}", out[0].g);
        assert!(out[0].trans.p.abs() < 1e-3 && out[0].trans.v.abs() < 1e-4);
        assert!(out[1].trans.p == 0.0 && out[1].tilt.p == 0.0);
    }
}
