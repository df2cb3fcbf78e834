//! The hexapod emulator: kinematics round trip, actuator limits, closed loop with mismatch;
//! and the soft tilt-rate constraint.

use mca::hexapod::{Geometry, Hexapod, Pose};
use mca::reference_solver::solve_qp;
use mca::scenario;
use mca::simulate::{simulate, PlantKind, SimConfig, SolverKind};
use mca_codegen::{Algorithm, AxisPreview, Formulation, StepInput, Tuning};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn inverse_and_forward_kinematics_round_trip(
        x in -0.5f64..0.5, y in -0.5f64..0.5, z in -0.2f64..0.2,
        roll in -15f64..15.0, pitch in -15f64..15.0, yaw in -10f64..10.0,
    ) {
        let h = Hexapod::new(Geometry::default());
        let pose = Pose::new(x, y, z, roll.to_radians(), pitch.to_radians(), yaw.to_radians());
        let l = h.leg_lengths(&pose);
        // From the neutral pose, as at start-up (a simulation starts from the previous pose).
        let back = h.pose(&l, &Pose::zeros()).unwrap();
        prop_assert!((back - pose).amax() < 1e-9, "{pose:?} -> {back:?}");
    }
}

#[test]
fn workspace_of_the_mpc_fits_the_stroke() {
    // The MPC's translational disc (0.5 m) with 6° of tilt on both axes (the paper's runs tilt
    // less than 5°) stays inside the actuators' stroke: end stops are not normal operation.
    let h = Hexapod::new(Geometry::default());
    for i in 0..72 {
        let a = (i as f64 * 5.0).to_radians();
        for t in [-6f64, 6.0] {
            let pose = Pose::new(
                0.5 * a.cos(),
                0.5 * a.sin(),
                0.0,
                t.to_radians(),
                -t.to_radians(),
                0.0,
            );
            let l = h.leg_lengths(&pose);
            assert!(
                l.min() > h.min_length() && l.max() < h.max_length(),
                "{pose:?}: {l:?}"
            );
        }
    }
}

#[test]
fn emulator_closed_loop_respects_the_actuators_and_never_fails() {
    let drive = scenario::builtin("step", 0.01).unwrap();
    // Frequency splitting on the generated solver (the product's path), the benchmark on
    // the reference path (Clarabel, with its relaxed retry).
    for (algorithm, solver) in [
        (Algorithm::FrequencySplitting, SolverKind::Generated),
        (Algorithm::Benchmark, SolverKind::Reference),
    ] {
        let cfg = SimConfig {
            plant: PlantKind::Emulator,
            max_steps: Some(1600),
            solver,
            ..SimConfig::reference(algorithm, 40)
        };
        assert!(cfg.soft_tilt_rate(), "soft by default on the emulator");
        let run = simulate(&drive, &cfg).unwrap();
        let s = &run.summary;
        assert_eq!(s.solver_failures, 0, "{:?}", s.status_counts);
        // The actuators clamp at their limits by construction, so what can fail is whether a
        // limit ever engaged: none does, and the stroke keeps a margin.
        let u = run.summary.actuator.unwrap();
        assert_eq!(u.saturated_steps, 0, "{u:?}");
        assert!(u.stroke_fraction < 0.9, "{u:?}");
        assert_eq!(u.fk_failures, 0);
        // Mismatch costs some tracking, not the loop: with the lag compensated (the default),
        // within 2 % of the model plant's RMSE.
        let model = simulate(
            &drive,
            &SimConfig {
                plant: PlantKind::Model,
                ..cfg.clone()
            },
        )
        .unwrap();
        eprintln!(
            "{algorithm:?}: RMSE {} on the emulator, {} on the model plant",
            s.rmse_total, model.summary.rmse_total
        );
        assert!(
            (s.rmse_total - model.summary.rmse_total).abs() <= 0.02 * model.summary.rmse_total,
            "{} vs {}",
            s.rmse_total,
            model.summary.rmse_total
        );
    }
}

fn input_with_tilt_rate(omega_deg_s: f64, alpha: f64, f_ref: f64) -> StepInput {
    let p = AxisPreview {
        f: vec![f_ref; 40],
        a: vec![0.0; 40],
        g: vec![f_ref; 40],
    };
    let theta = f_ref / 9.81;
    StepInput {
        x0: [
            [0.0, 0.0, 0.0, theta, omega_deg_s.to_radians(), alpha],
            [0.0; 6],
        ],
        preview: [p.clone(), p],
    }
}

#[test]
fn soft_tilt_rate_matches_hard_inside_and_relaxes_outside() {
    let tuning = Tuning::default();
    let hard = Formulation::new(&tuning, Algorithm::FrequencySplitting, 40);
    let soft = hard.clone().with_soft_tilt_rate(true);
    let s = &tuning.reference_solver;
    // A gentle reference that never asks for the bound: the slack is not used and both
    // reach the same optimum.
    let inside = input_with_tilt_rate(0.2, 0.0, 0.05);
    let (h, o) = (
        solve_qp(&hard.sparse(&inside), s),
        solve_qp(&soft.sparse(&inside), s),
    );
    assert!(h.status.is_solved() && o.status.is_solved());
    assert!(
        (h.objective - o.objective).abs() <= 1e-6 * h.objective.abs().max(1e-6),
        "{} {}",
        h.objective,
        o.objective
    );
    assert!(soft.max_slack(&o.z, true) < 1e-6);
    // Measured beyond the bound and still accelerating hard (as a lagging platform can be):
    // the hard problem must brake the tilt within one sample; the soft one overshoots a
    // little, at a lower cost.
    let outside = input_with_tilt_rate(3.4, 2.0, 0.5);
    let (h, o) = (
        solve_qp(&hard.sparse(&outside), s),
        solve_qp(&soft.sparse(&outside), s),
    );
    assert!(h.status.is_solved() && o.status.is_solved());
    assert!(
        o.objective < h.objective,
        "{} !< {}",
        o.objective,
        h.objective
    );
    let slack = soft.max_slack(&o.z, true);
    assert!(slack > 1e-6, "slack {slack}");
    // Condensed and sparse soft forms agree.
    let c = solve_qp(&soft.condensed(&outside), s);
    assert!(
        (c.objective - o.objective).abs() <= 1e-5 * o.objective.abs(),
        "{} {}",
        c.objective,
        o.objective
    );
    assert!(soft.sparse(&outside).max_violation(&o.z) < 1e-6);
}

/// Smith predictor against the measured state on the three scenarios (the generated solver,
/// the default soft bound): the measured tilt rate stays within the threshold plus the slack
/// the plans chose plus the position loop's overshoot (0.005 °/s), where uncompensated it
/// passes by the lag; the braking point passes the disc by at most the loop's overshoot
/// (under 5 mm), a tenth of the uncompensated excess; every other hard limit holds; tracking is no
/// worse than uncompensated by more than 5 %.
#[test]
fn the_smith_predictor_holds_the_tilt_rate_and_the_disc_on_the_lagging_platform() {
    use mca::simulate::Compensation;
    for name in scenario::BUILTIN {
        let drive = scenario::builtin(name, 0.01).unwrap();
        let run = |compensation| {
            let cfg = SimConfig {
                plant: PlantKind::Emulator,
                solver: SolverKind::Generated,
                compensation,
                ..SimConfig::reference(Algorithm::FrequencySplitting, 40)
            };
            simulate(&drive, &cfg).unwrap().summary
        };
        let (none, smith) = (run(Compensation::None), run(Compensation::Smith));
        let model = simulate(
            &drive,
            &SimConfig {
                solver: SolverKind::Generated,
                ..SimConfig::reference(Algorithm::FrequencySplitting, 40)
            },
        )
        .unwrap()
        .summary;
        assert_eq!(
            (none.compensation.as_str(), smith.compensation.as_str()),
            ("none", "smith")
        );
        let what = format!("{name}: none {:?}, smith {:?}", none.margins, smith.margins);
        assert_eq!(smith.solver_failures, 0, "{what}");
        assert!(none.max_tilt_rate_excess_deg_s > 0.1, "{what}");
        assert!(
            smith.max_tilt_rate_excess_deg_s <= smith.max_slack_deg_s + 0.005,
            "{name}: {} °/s over with {} °/s of planned slack",
            smith.max_tilt_rate_excess_deg_s,
            smith.max_slack_deg_s
        );
        // Uncompensated, the lag carries the braking point past the disc; compensated, the
        // MPC plans within R/‖h‖₁ and the platform's braking point stays within R.
        assert!(none.margins.s_brk_radius < 0.0, "{what}");
        let m = &smith.margins;
        assert!(m.s_brk_radius >= 0.0, "{what}");
        assert!(m.s >= 0.0 && m.v >= 0.0 && m.a >= 0.0, "{what}");
        assert!(m.theta_deg >= 0.0 && m.theta_brk_deg >= 0.0, "{what}");
        // The disc shrunk by ‖h‖₁ (3 %) costs some tracking: within 5 % of the model plant's.
        assert!(smith.rmse_total <= 1.05 * model.rmse_total, "{what}");
        let params = mca::emulator::EmulatorParams::default();
        let lag =
            mca::closed_loop::compensation::PlatformLag::of(&params.actuator, params.substeps);
        let planned = smith
            .planning_disc_radius_m
            .expect("the planning radius is reported");
        assert!((planned - 0.5 / lag.peak_gain()).abs() < 1e-12, "{what}");
        assert_eq!(none.planning_disc_radius_m, None, "{what}");
    }
}
