//! The sparse and the condensed form of a step's problem reach the same optimum.

use mca::reference_solver::solve_qp;
use mca::scenario;
use mca::simulate::{simulate, SimConfig};
use mca::split;
use mca_codegen::{Algorithm, Formulation, StepInput};

fn config(algorithm: Algorithm, horizon: usize, steps: usize) -> SimConfig {
    SimConfig {
        max_steps: Some(steps),
        ..SimConfig::reference(algorithm, horizon)
    }
}

#[test]
fn sparse_and_condensed_forms_agree_on_closed_loop_states() {
    for (name, algorithm, picks) in [
        ("slalom", Algorithm::FrequencySplitting, [400, 900, 1300]),
        ("step", Algorithm::Benchmark, [520, 700, 1400]),
    ] {
        let drive = scenario::builtin(name, 0.01).unwrap();
        let cfg = config(algorithm, 40, 1401);
        let run = simulate(&drive, &cfg).unwrap();
        let form = Formulation::new(&cfg.tuning, algorithm, 40);
        let refs = split::references(&drive, drive.default_scale, &cfg.tuning.filter);
        for i in picks {
            let row = &run.trace[i];
            let input = StepInput {
                x0: [row.plant[0].state(), row.plant[1].state()],
                preview: [refs[0].preview(i, 40), refs[1].preview(i, 40)],
            };
            let dense = form.condensed(&input);
            let sparse = form.sparse(&input);
            let sd = solve_qp(&dense, &cfg.tuning.reference_solver);
            let ss = solve_qp(&sparse, &cfg.tuning.reference_solver);
            assert!(
                sd.status.is_solved() && ss.status.is_solved(),
                "{name} step {i}"
            );
            // The sparse solution's inputs, put into the condensed problem.
            let u = &ss.z[..form.n_inputs()];
            let obj_from_sparse = dense.objective(u);
            assert!(
                (obj_from_sparse - ss.objective).abs() <= 1e-9 * ss.objective.abs().max(1e-3),
                "{name} step {i}: the two forms disagree on the same inputs"
            );
            let gap = (sd.objective - ss.objective).abs() / sd.objective.abs().max(1e-6);
            assert!(
                gap < 1e-5,
                "{name} step {i}: objective {} vs {} (gap {gap})",
                sd.objective,
                ss.objective
            );
            assert!(dense.max_violation(&sd.z) < 1e-6 && dense.max_violation(u) < 1e-6);
            assert!(sparse.max_violation(&ss.z) < 1e-6);
        }
    }
}
