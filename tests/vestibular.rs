//! The vestibular model against the published transfer functions: the discrete filters'
//! step responses against the closed-form step responses of the continuous ones (residues
//! at the poles −1/τ), and the false-cue measure on a signal whose answer follows from them.

use mca::vestibular::{self, Otolith, SemicircularCanal, TransferFunction};

/// Evaluates a polynomial (highest power first) at `s`.
fn eval(p: &[f64], s: f64) -> f64 {
    p.iter().fold(0.0, |acc, c| acc * s + c)
}

/// Derivative of a polynomial (highest power first).
fn derivative(p: &[f64]) -> Vec<f64> {
    let n = p.len() - 1;
    p[..n]
        .iter()
        .enumerate()
        .map(|(i, c)| c * (n - i) as f64)
        .collect()
}

/// Closed-form unit-step response of `tf` with distinct real poles `poles`:
/// y(t) = N(0)/D(0) + Σ N(p)/(p D'(p)) e^{pt}.
fn step_response(tf: &TransferFunction, poles: &[f64], t: f64) -> f64 {
    let dd = derivative(&tf.den);
    tf.dc_gain()
        + poles
            .iter()
            .map(|&p| eval(&tf.num, p) / (p * eval(&dd, p)) * (p * t).exp())
            .sum::<f64>()
}

/// Largest error of the Tustin filter's response to a sampled unit step from `from_t` on.
/// Tustin integrates the input trapezoidally, so the sampled step (0 before k = 0, 1 from
/// k = 0) acts like a continuous step half a sample early: compared with y(t + dt/2).
fn max_error(tf: &TransferFunction, poles: &[f64], dt: f64, from_t: f64, secs: f64) -> f64 {
    let n = (secs / dt) as usize;
    let y = tf.tustin(dt).apply(&vec![1.0; n]);
    (0..n)
        .filter(|&k| k as f64 * dt >= from_t)
        .map(|k| (y[k] - step_response(tf, poles, (k as f64 + 0.5) * dt)).abs())
        .fold(0.0, f64::max)
}

#[test]
fn otolith_step_response_matches_the_transfer_function() {
    let o = Otolith::default();
    let tf = o.transfer_function();
    let poles = [-1.0 / o.tau_l, -1.0 / o.tau_s];
    // Published shape: starts at 0, overshoots K towards K τ_a/τ_L-ish, settles at K.
    assert!((tf.dc_gain() - 0.4).abs() < 1e-12);
    let peak = (0..3000)
        .map(|k| step_response(&tf, &poles, k as f64 * 0.01))
        .fold(0.0, f64::max);
    assert!(peak > 0.4 && peak < 0.4 * o.tau_a / o.tau_l, "{peak}");
    assert!((step_response(&tf, &poles, 200.0) - 0.4).abs() < 1e-9);
    // The discretisation at the MPC's 0.01 s and at a finer 1 ms.
    let coarse = max_error(&tf, &poles, 0.01, 0.0, 60.0);
    let fine = max_error(&tf, &poles, 0.001, 0.0, 60.0);
    assert!(coarse < 1e-4, "{coarse}");
    assert!(fine < coarse / 5.0, "{fine} vs {coarse}");
}

#[test]
fn canal_step_response_matches_the_transfer_function() {
    let c = SemicircularCanal::default();
    let tf = c.transfer_function();
    let poles = [-1.0 / c.tau_a, -1.0 / c.tau_l, -1.0 / c.tau_s];
    // A step in angular velocity is perceived at first (gain ≈ 1), then fades with τ_L and
    // turns slightly negative through the adaptation τ_a.
    assert_eq!(tf.dc_gain(), 0.0);
    let at = |t: f64| step_response(&tf, &poles, t);
    assert!(at(0.05) > 0.98 && at(0.05) < 1.0, "{}", at(0.05));
    assert!(
        (at(c.tau_l) - (-1.0f64).exp()).abs() < 0.1,
        "{}",
        at(c.tau_l)
    );
    assert!(at(30.0) < 0.0);
    // After the 5 ms transient (which 0.01 s cannot resolve) the filter follows it.
    let err = max_error(&tf, &poles, 0.01, 0.05, 200.0);
    assert!(err < 1e-3, "{err}");
    let fine = max_error(&tf, &poles, 0.0005, 0.05, 200.0);
    assert!(fine < err / 5.0, "{fine} vs {err}");
}

#[test]
fn false_rotation_time_follows_the_canal_step_response() {
    // 5 °/s of pitch rate held for 20 s: perceived above 3 °/s while the step response
    // is above 0.6, which for these time constants is about τ_L ln(1/0.6) s.
    let dt = 0.01;
    let c = SemicircularCanal::default();
    let tf = c.transfer_function();
    let poles = [-1.0 / c.tau_a, -1.0 / c.tau_l, -1.0 / c.tau_s];
    let n = 2000;
    let expect = dt
        * (0..n)
            .filter(|&k| 5.0 * step_response(&tf, &poles, k as f64 * dt) > 3.0)
            .count() as f64;
    assert!((expect - 2.6).abs() < 0.5, "{expect}");
    // Axis 0: 5 °/s of tilt rate and 0.5 m/s² against a vehicle's −0.5; axis 1 at rest.
    let axes = [
        vestibular::AxisMotion {
            f_platform: vec![0.5; n],
            f_vehicle: vec![-0.5; n],
            omega: vec![5f64.to_radians(); n],
        },
        vestibular::AxisMotion {
            f_platform: vec![0.0; n],
            f_vehicle: vec![0.0; n],
            omega: vec![0.0; n],
        },
    ];
    let p = vestibular::perceived(&axes, dt);
    assert!((p.false_rotation_s[0] - expect).abs() <= 2.0 * dt, "{p:?}");
    assert_eq!(p.false_rotation_s[1], 0.0);
    // The specific force is of the wrong sign above threshold all the time on axis 0.
    assert!((p.wrong_sign_s[0] - n as f64 * dt).abs() < 1e-9);
    assert_eq!(p.wrong_sign_s[1], 0.0);
    // Perceived f: 0.4·(0.5 − (−0.5)) at steady state, and more before it settles.
    assert!(p.rmse_f[0] > 0.3 && p.rmse_f[0] < 0.6, "{p:?}");
    assert!(p.max_perceived_rotation_deg_s[0] > 4.5 && p.max_perceived_rotation_deg_s[0] < 5.0);
}
