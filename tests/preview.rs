//! Operation without a known drive: the references are causal (a step's references do not
//! depend on the drive's future), the hold predictor holds, the running scale follows the
//! paper's formula on the drive so far, and the closed loop stays within every limit.

use mca::preview::{self, Preview};
use mca::scenario::{self, Drive};
use mca::simulate::{simulate, SimConfig, SolverKind};
use mca_codegen::{Algorithm, Tuning};

fn truncated(d: &Drive, len: usize) -> Drive {
    Drive {
        a_long: d.a_long[..len].to_vec(),
        a_lat: d.a_lat[..len].to_vec(),
        ..d.clone()
    }
}

#[test]
fn references_and_scale_use_the_past_only() {
    let tuning = Tuning::default();
    for name in ["step", "slalom"] {
        let d = scenario::builtin(name, 0.01).unwrap();
        let (full, k_full) = preview::causal_references(&d, None, &tuning);
        for cut in [300, 777, 2000] {
            let (part, k_part) = preview::causal_references(&truncated(&d, cut), None, &tuning);
            assert_eq!(&k_full[..cut], &k_part[..], "{name} {cut}");
            for ax in 0..2 {
                assert_eq!(&full[ax].f[..cut], &part[ax].f[..], "{name} {cut}");
                assert_eq!(&full[ax].g[..cut], &part[ax].g[..], "{name} {cut}");
            }
        }
        // Never scaled up; bounded by the floors at the start.
        assert!(k_full.windows(2).all(|w| w[1] <= w[0]), "{name}");
        // At most the tilt-rate formula at the 1 m/s³ floor, 0.4448.
        assert!(k_full[0] <= 0.4449, "{name}: {}", k_full[0]);
        let h = preview::hold(&full[1], 1000, 40);
        assert!(h.f.iter().all(|v| *v == full[1].f[1000]) && h.f.len() == 40);
    }
}

#[test]
fn running_scale_is_the_papers_formula_on_the_low_pass_rate() {
    // A ramp to 2 m/s² over 4 s on one axis: the low-pass rate settles at 0.5 m/s³ (below the
    // 1 m/s³ floor), so k_ω stays at the floor's 0.4448 and k_θ = 4.905 / max|a| rules.
    let tuning = Tuning::default();
    let n = 1001;
    let ramp: Vec<f64> = (0..n).map(|i| (i as f64 * 0.01 / 2.0).min(2.0)).collect();
    let d = Drive {
        name: "ramp".into(),
        t0: 0.0,
        dt: 0.01,
        a_long: ramp.clone(),
        a_lat: vec![0.0; n],
        default_scale: 1.0,
        timing: None,
    };
    let k = preview::running_scale(&d, &tuning);
    let g = mca_runtime::GRAVITY;
    let k_omega_floor = (3f64).to_radians() * g * 30f64.to_radians().cos() / 1.0;
    assert!((k[0] - k_omega_floor).abs() < 1e-12, "{}", k[0]);
    assert!((k[n - 1] - k_omega_floor.min(g * 0.5 / 2.0)).abs() < 1e-12);
    assert!((k_omega_floor - 0.4448).abs() < 1e-4);
}

#[test]
fn closed_loop_without_preview_respects_every_limit() {
    for (name, algorithm) in [
        ("step", Algorithm::FrequencySplitting),
        ("slalom", Algorithm::Benchmark),
    ] {
        let d = scenario::builtin(name, 0.01).unwrap();
        for scale in [None, Some(d.default_scale)] {
            let cfg = SimConfig {
                solver: SolverKind::Generated,
                preview: Preview::None,
                scale,
                ..SimConfig::reference(algorithm, 40)
            };
            let s = simulate(&d, &cfg).unwrap().summary;
            assert_eq!(s.preview, "none");
            assert_eq!(
                s.constraint_violations, 0,
                "{name} {scale:?}: {:?}",
                s.margins
            );
            assert_eq!(s.tilt_rate_exceedance_steps, 0, "{name} {scale:?}");
            assert_eq!(s.solver_failures, 0, "{name} {scale:?}");
            if scale.is_none() {
                assert!(s.scale < d.default_scale, "{name}: running k {}", s.scale);
            } else {
                assert_eq!(s.scale, d.default_scale);
            }
        }
    }
}
