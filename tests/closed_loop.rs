//! Closed loop on the model plant: every scenario and algorithm at N = 40 over the full drive
//! (frequency splitting on the reference path, and the generated solver within 0.002 % of
//! its RMSE; the benchmark on the generated solver, whose every step tests/generated.rs checks
//! against Clarabel), and every horizon of the paper's study (25 to 150) over the step.

use mca::scenario;
use mca::simulate::{simulate, SimConfig, SolverKind};
use mca_codegen::Algorithm;

fn config(algorithm: Algorithm, horizon: usize, steps: Option<usize>) -> SimConfig {
    SimConfig {
        max_steps: steps,
        ..SimConfig::reference(algorithm, horizon)
    }
}

/// The benchmark algorithm's loop on the generated solver over the full drive: every limit
/// held, every step solved; its total RMSE.
fn check_generated(name: &str, algorithm: Algorithm) -> f64 {
    let drive = scenario::builtin(name, 0.01).unwrap();
    let cfg = SimConfig {
        solver: SolverKind::Generated,
        ..config(algorithm, 40, None)
    };
    let s = simulate(&drive, &cfg).unwrap().summary;
    let what = format!("{name} {} generated", algorithm.as_str());
    assert_eq!(s.steps, drive.len(), "{what}");
    assert_eq!(s.solver_failures, 0, "{what}: {:?}", s.status_counts);
    assert_eq!(s.constraint_violations, 0, "{what}: {:?}", s.margins);
    assert_eq!(s.tilt_rate_exceedance_steps, 0, "{what}: {:?}", s.margins);
    assert!(s.rmse_total.is_finite() && s.rmse_total > 0.0, "{what}");
    s.rmse_total
}

fn check(name: &str, algorithm: Algorithm, horizon: usize, steps: Option<usize>) -> f64 {
    let drive = scenario::builtin(name, 0.01).unwrap();
    let run = simulate(&drive, &config(algorithm, horizon, steps)).unwrap();
    let s = &run.summary;
    let what = format!("{name} {} N={horizon}", algorithm.as_str());
    assert_eq!(s.steps, steps.unwrap_or(drive.len()), "{what}");
    assert_eq!(s.solver_failures, 0, "{what}: {:?}", s.status_counts);
    assert_eq!(
        s.constraint_violations, 0,
        "{what}: margins {:?}",
        s.margins
    );
    assert_eq!(s.tilt_rate_exceedance_steps, 0, "{what}: {:?}", s.margins);
    // Every margin non-negative (to the violation tolerance), every limit respected.
    let m = &s.margins;
    for (k, v) in [
        ("omega", m.omega_deg_s),
        ("theta", m.theta_deg),
        ("v", m.v),
        ("a", m.a),
        ("s", m.s),
        ("theta_brk", m.theta_brk_deg),
        ("s_brk", m.s_brk_radius),
    ] {
        assert!(v > -1e-4, "{what}: margin {k} = {v}");
    }
    // Tracking is real: the error is finite and well below the reference's own RMS.
    let rms_ref = (run
        .trace
        .iter()
        .map(|r| r.reference[0].0.powi(2) + r.reference[1].0.powi(2))
        .sum::<f64>()
        / run.trace.len() as f64)
        .sqrt();
    assert!(
        s.rmse_total.is_finite() && s.rmse_total < 0.6 * rms_ref,
        "{what}: {} vs {rms_ref}",
        s.rmse_total
    );
    if steps.is_none() && horizon == 40 {
        // The generated solver closes the same loop: each axis's RMSE within 0.002 % of the
        // reference path's total (both solve each step to the optimum, to their tolerances).
        let cfg = SimConfig {
            solver: mca::simulate::SolverKind::Generated,
            ..config(algorithm, horizon, steps)
        };
        let g = simulate(&drive, &cfg).unwrap().summary;
        assert_eq!(g.constraint_violations, 0, "{what} generated");
        assert_eq!(g.tilt_rate_exceedance_steps, 0, "{what} generated");
        assert_eq!(
            g.solver_failures, 0,
            "{what} generated: {:?}",
            g.status_counts
        );
        for (axis, r, gen) in [
            ("long", s.rmse_long, g.rmse_long),
            ("lat", s.rmse_lat, g.rmse_lat),
            ("total", s.rmse_total, g.rmse_total),
        ] {
            assert!(
                (gen - r).abs() <= 2e-5 * s.rmse_total,
                "{what} {axis}: generated {gen} vs reference {r}"
            );
        }
    }
    s.rmse_total
}

#[test]
fn step_both_algorithms_full_drive() {
    let fs = check("step", Algorithm::FrequencySplitting, 40, None);
    let bm = check_generated("step", Algorithm::Benchmark);
    // The paper's headline on the step: frequency splitting tracks better.
    assert!(fs < bm, "fs {fs} vs benchmark {bm}");
}

#[test]
fn multisine_both_algorithms_full_drive() {
    let fs = check("multisine", Algorithm::FrequencySplitting, 40, None);
    let bm = check_generated("multisine", Algorithm::Benchmark);
    assert!(fs < bm, "fs {fs} vs benchmark {bm}");
}

#[test]
fn slalom_both_algorithms_full_drive() {
    let fs = check("slalom", Algorithm::FrequencySplitting, 40, None);
    let bm = check_generated("slalom", Algorithm::Benchmark);
    assert!(fs < bm, "fs {fs} vs benchmark {bm}");
}

#[test]
fn every_horizon_of_the_study_runs() {
    // The step's onset (5 s) and two seconds of tilt-rate saturation.
    for n in [25, 30, 35, 50, 100, 150] {
        check("step", Algorithm::FrequencySplitting, n, Some(700));
    }
    check("step", Algorithm::Benchmark, 150, Some(700));
}

#[test]
fn parallel_runs_equal_sequential_runs_in_order() {
    let runs: Vec<_> = [
        ("slalom", Algorithm::Benchmark),
        ("step", Algorithm::FrequencySplitting),
    ]
    .iter()
    .map(|&(name, algorithm)| {
        let cfg = SimConfig {
            max_steps: Some(700),
            solver: SolverKind::Generated,
            ..SimConfig::reference(algorithm, 30)
        };
        (scenario::builtin(name, 0.01).unwrap(), cfg)
    })
    .collect();
    let parallel = mca::simulate::simulate_all(&runs);
    assert_eq!(parallel.len(), runs.len());
    for ((drive, cfg), par) in runs.iter().zip(parallel) {
        let (par, seq) = (par.unwrap(), simulate(drive, cfg).unwrap());
        assert_eq!(par.summary.scenario, drive.name);
        assert_eq!(par.summary.rmse_total, seq.summary.rmse_total);
        assert_eq!(par.trace.len(), seq.trace.len());
    }
}

/// A work budget that ends some steps short must not spoil the steps after them: an
/// unfinished step leaves the working set its refinement stopped at for the next step to
/// shift. (When the next step shifted the working set of two steps before, misplaced by a
/// stage, or started cold, it ran out of budget again: at d91b84c, 4 436 of the slalom's
/// 5 001 steps ended unfinished at this budget, and the RMSE rose by 0.8 %.)
#[test]
fn a_tight_work_budget_ends_few_steps_and_keeps_the_tracking() {
    let drive = scenario::builtin("slalom", 0.01).unwrap();
    let exact_cfg = SimConfig {
        solver: SolverKind::Generated,
        ..config(Algorithm::FrequencySplitting, 40, None)
    };
    let mut tight = exact_cfg.clone();
    // 600 work units per step (10 ms × 0.8 × 0.075 units/µs): about half the slalom's p99.
    tight.tuning.generated_solver.units_per_us = 0.075;
    assert_eq!(
        tight
            .tuning
            .generated_solver
            .work_budget(tight.tuning.deadline_us()),
        600
    );
    let exact = simulate(&drive, &exact_cfg).unwrap().summary;
    let s = simulate(&drive, &tight).unwrap().summary;
    eprintln!(
        "exact rmse {} failures {}; budget 600: rmse {} failures {} {:?}",
        exact.rmse_total, exact.solver_failures, s.rmse_total, s.solver_failures, s.status_counts
    );
    assert_eq!(exact.solver_failures, 0);
    assert_eq!(s.constraint_violations, 0, "{:?}", s.margins);
    assert!(
        s.solver_failures * 3 <= s.steps,
        "{} of {} steps unfinished: {:?}",
        s.solver_failures,
        s.steps,
        s.status_counts
    );
    let rel = (s.rmse_total - exact.rmse_total).abs() / exact.rmse_total;
    assert!(
        rel < 5e-3,
        "rmse {} against {}",
        s.rmse_total,
        exact.rmse_total
    );
}

/// In the soft tilt-rate mode the dual active-set steps hold a soft side as one more limit
/// (on the excess its penalty weighs) and change one at a time, so they converge where the
/// primal-dual steps, flipping every side at once, cycle. Before, the dual steps flipped the
/// sides the same way, cycled too and ended stalled for the ADMM fallback: in this loop at
/// steps 780 and 1281 (the benchmark algorithm, N = 150, soft, the multisine; at f0d49e6).
#[test]
fn soft_tilt_rate_dual_steps_finish_without_the_admm_fallback() {
    let drive = scenario::builtin("multisine", 0.01).unwrap();
    let cfg = SimConfig {
        solver: SolverKind::Generated,
        soft_tilt_rate: Some(true),
        ..config(Algorithm::Benchmark, 150, Some(1300))
    };
    // The N = 150 solver's workspace needs the run threads' stack, as `mca simulate` gives it.
    let s = std::thread::Builder::new()
        .stack_size(mca::simulate::RUN_THREAD_STACK)
        .spawn(move || simulate(&drive, &cfg).unwrap().summary)
        .unwrap()
        .join()
        .unwrap();
    let work = s.generated.as_ref().expect("generated solver's work");
    assert_eq!(s.solver_failures, 0, "{:?}", s.status_counts);
    for fallback in ["admm_refined", "admm", "unfinished"] {
        assert_eq!(work.paths.get(fallback), None, "{:?}", work.paths);
    }
}
