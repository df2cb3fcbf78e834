//! The frequency split: complementary, −3 dB at the cut-off, causal and zero-phase.

use mca::filter::LowPass;
use mca::split::split;
use mca_codegen::tuning::Filter;
use std::f64::consts::{FRAC_1_SQRT_2, PI};

fn gain(h: (f64, f64)) -> f64 {
    h.0.hypot(h.1)
}

#[test]
fn low_pass_is_minus_3_db_at_the_cut_off_for_every_order() {
    for order in 1..=8 {
        for fc in [0.2, 0.5, 2.0] {
            let lp = LowPass::butterworth(order, fc, 0.01);
            assert!(
                (gain(lp.response(fc)) - FRAC_1_SQRT_2).abs() < 1e-12,
                "order {order} fc {fc}"
            );
            let dc = gain(lp.response(0.0));
            assert!((dc - 1.0).abs() < 1e-9, "order {order} fc {fc}: dc {dc}");
            // Monotone roll-off, and steeper with the order.
            assert!(gain(lp.response(4.0 * fc)) < gain(lp.response(2.0 * fc)));
            // Zero-phase pair: the combined gain |H|² is −3 dB at f_c.
            let zp = LowPass::butterworth_zero_phase(order, fc, 0.01);
            let g2 = gain(zp.response(fc)).powi(2);
            assert!(
                (g2 - FRAC_1_SQRT_2).abs() < 1e-9,
                "order {order} fc {fc}: {g2}"
            );
        }
    }
}

#[test]
fn first_order_complement_is_minus_3_db_too() {
    let lp = LowPass::butterworth(1, 0.5, 0.01);
    let h = lp.response(0.5);
    assert!((gain((1.0 - h.0, -h.1)) - FRAC_1_SQRT_2).abs() < 1e-12);
}

/// Steady-state amplitude of the filter's output for a sine at `f`, measured by simulation.
fn measured_gain(filter: &Filter, f: f64) -> (f64, f64) {
    let dt = 0.01;
    let x: Vec<f64> = (0..20000)
        .map(|i| (2.0 * PI * f * i as f64 * dt).sin())
        .collect();
    let (a, g) = split(&x, filter, dt);
    // Skip the start-up; least-squares amplitude over whole periods in the middle.
    let amp = |y: &[f64]| {
        let (mut s, mut c) = (0.0, 0.0);
        let range = 8000..16000;
        for i in range.clone() {
            let w = 2.0 * PI * f * i as f64 * dt;
            s += y[i] * w.sin();
            c += y[i] * w.cos();
        }
        2.0 * s.hypot(c) / range.len() as f64
    };
    (amp(&a), amp(&g))
}

#[test]
fn split_is_exactly_complementary_and_measured_minus_3_db() {
    let x: Vec<f64> = (0..5000)
        .map(|i| (i as f64 * 0.013).sin() + 0.3 * (i as f64 * 0.21).cos() + 0.5)
        .collect();
    for zero_phase in [false, true] {
        for order in [1, 2, 4] {
            let f = Filter {
                cutoff_hz: 0.5,
                order,
                zero_phase,
            };
            let (a, g) = split(&x, &f, 0.01);
            for i in 0..x.len() {
                assert_eq!(a[i] + g[i], x[i] - g[i] + g[i]);
                assert!((a[i] + g[i] - x[i]).abs() <= 1e-15 * x[i].abs().max(1.0));
            }
        }
    }
    let causal = Filter {
        cutoff_hz: 0.5,
        order: 1,
        zero_phase: false,
    };
    let (ha, hg) = measured_gain(&causal, 0.5);
    assert!(
        (hg - FRAC_1_SQRT_2).abs() < 2e-3 && (ha - FRAC_1_SQRT_2).abs() < 2e-3,
        "{ha} {hg}"
    );
    let zp = Filter {
        cutoff_hz: 0.5,
        order: 2,
        zero_phase: true,
    };
    let (_, hg) = measured_gain(&zp, 0.5);
    assert!((hg - FRAC_1_SQRT_2).abs() < 2e-3, "{hg}");
}

#[test]
fn causal_split_starts_in_steady_state() {
    // A drive that starts at a sustained acceleration is all tilt from the first sample.
    let x = vec![1.2; 300];
    let (a, g) = split(&x, &Filter::default(), 0.01);
    assert!(a.iter().all(|v| v.abs() < 1e-12) && g.iter().all(|v| (v - 1.2).abs() < 1e-12));
}
