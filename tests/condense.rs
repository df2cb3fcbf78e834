//! Condensed predictions against step-by-step forward simulation, and the discretisation
//! against the analytic triple integrator.

use mca_codegen::condense::{simulate_axis, PredictionMap};
use mca_codegen::model::{apply, Quantity, NX};
use mca_codegen::Tuning;
use mca_runtime::{Chain, ChainState};
use proptest::prelude::*;

const QUANTITIES: [Quantity; 10] = [
    Quantity::S,
    Quantity::V,
    Quantity::A,
    Quantity::Theta,
    Quantity::Omega,
    Quantity::Alpha,
    Quantity::F,
    Quantity::G,
    Quantity::SBrk,
    Quantity::ThetaBrk,
];

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn condensed_prediction_equals_forward_simulation(
        n in 1usize..160,
        x0 in prop::array::uniform6(-1.0f64..1.0),
        seed in prop::collection::vec(-20.0f64..20.0, 320),
    ) {
        let tuning = Tuning::default();
        let inputs = &seed[..2 * n];
        let states = simulate_axis(&x0, inputs, tuning.dt);
        for q in QUANTITIES {
            let c = q.functional(&tuning);
            let map = PredictionMap::new(&c, n, tuning.dt);
            for k in 0..n {
                let predicted: f64 = (0..2 * n).map(|j| map.m[(k, j)] * inputs[j]).sum::<f64>()
                    + (0..NX).map(|j| map.f[(k, j)] * x0[j]).sum::<f64>();
                let simulated = apply(&c, &states[k]);
                prop_assert!((predicted - simulated).abs() <= 1e-10,
                    "{q:?} k={k}: {predicted} vs {simulated}");
            }
        }
    }
}

#[test]
fn discretisation_is_the_analytic_triple_integrator() {
    // Piecewise-constant jerk: integrate the closed form segment by segment in continuous
    // time and compare with the discrete model sample by sample.
    let dt = 0.01;
    let chain = Chain::new(dt);
    let jerks: Vec<f64> = (0..500).map(|i| ((i as f64) * 0.37).sin() * 3.0).collect();
    let mut x = ChainState {
        p: 0.02,
        v: -0.1,
        a: 0.3,
    };
    let (mut p, mut v, mut a) = (x.p, x.v, x.a);
    for &j in &jerks {
        x = chain.step(x, j);
        // p(t) = p + v t + a t²/2 + j t³/6 over one sample, evaluated as a polynomial in t.
        let t = dt;
        p += v * t + a * t * t / 2.0 + j * t * t * t / 6.0;
        v += a * t + j * t * t / 2.0;
        a += j * t;
        assert!((x.p - p).abs() < 1e-12 && (x.v - v).abs() < 1e-12 && (x.a - a).abs() < 1e-12);
    }
    // And for constant jerk over the whole interval, the single closed form at T = 5 s.
    let (j, steps) = (0.8, 500);
    let mut y = ChainState::default();
    for _ in 0..steps {
        y = chain.step(y, j);
    }
    let t = steps as f64 * dt;
    assert!((y.p - j * t.powi(3) / 6.0).abs() < 1e-10);
    assert!((y.v - j * t * t / 2.0).abs() < 1e-11);
    assert!((y.a - j * t).abs() < 1e-12);
}
