//! The polish: where it accepts a step, the step's solution is the exact optimum (Clarabel's
//! objective to within its own tolerance, every limit held); it engages on a good share of the
//! steps; and it can be turned off.

use mca::plant::{ModelPlant, Plant};
use mca::{reference_solver, scenario, split};
use mca_codegen::{Algorithm, Formulation, StepInput, Tuning};
use mca_runtime::admm::Settings;

fn run(name: &str, alg: Algorithm, polish: bool, check_every: usize) -> (usize, usize, usize) {
    let t = Tuning::default();
    let n = 40;
    let drive = scenario::builtin(name, t.dt).unwrap();
    let refs = split::references(&drive, drive.default_scale, &t.filter);
    let form = Formulation::new(&t, alg, n);
    let settings = Settings {
        polish,
        ..Settings::default()
    };
    let mut solver = mca::generated::solver(alg.as_str(), n, settings).unwrap();
    let mut plant = ModelPlant::new(t.dt);
    let (mut polished, mut checked) = (0, 0);
    for i in 0..drive.len() {
        let out = plant.output();
        let input = StepInput {
            x0: [out[0].state(), out[1].state()],
            preview: [refs[0].preview(i, n), refs[1].preview(i, n)],
        };
        let step = solver.step(&input);
        if step.polished {
            assert!(step.status.is_solved());
            polished += 1;
            if polished % check_every == 1 {
                let qp = form.condensed(&input);
                // The condensed QP, the very variables the polish solves for: Clarabel's
                // sparse form ends about 1e-6 short of it in objective on some steps.
                let r = reference_solver::solve_qp(&qp, &t.reference_solver);
                assert!(r.status.is_solved(), "{name} step {i}: {:?}", r.status);
                let diff = qp.objective(&step.plan) - r.objective;
                // Clarabel's optimum is itself exact only to its absolute gap tolerance
                // (1e-8, which is 3e-6 of the smallest objectives here); ADMM alone is held
                // to 1e-4.
                let allowed = 1e-6 * r.objective.abs() + t.reference_solver.eps;
                assert!(
                    diff.abs() <= allowed,
                    "{name} {} step {i}: objective {diff:e} off Clarabel's (allowed {allowed:e})",
                    alg.as_str()
                );
                // The polish accepts a point only within 1 % of the primal tolerance.
                let viol = qp.max_violation(&step.plan);
                assert!(viol <= 1e-7, "{name} step {i}: violation {viol:e}");
                checked += 1;
            }
        }
        plant.step(step.command);
    }
    (drive.len(), polished, checked)
}

#[test]
fn polished_steps_are_exact_optima() {
    for (name, alg, share) in [
        ("step", Algorithm::FrequencySplitting, 0.1),
        ("multisine", Algorithm::FrequencySplitting, 0.3),
        ("multisine", Algorithm::Benchmark, 0.1),
        // The braking disc is active on most slalom steps: the joint two-axis polish.
        ("slalom", Algorithm::FrequencySplitting, 0.5),
        ("slalom", Algorithm::Benchmark, 0.3),
    ] {
        let (steps, polished, checked) = run(name, alg, true, 25);
        assert!(
            polished as f64 >= share * steps as f64,
            "{name} {}: {polished} of {steps} polished",
            alg.as_str()
        );
        assert!(checked >= 4, "{name}: {checked} checked");
    }
}

#[test]
fn polish_can_be_turned_off_and_is_off_in_f32() {
    let (_, polished, _) = run("step", Algorithm::FrequencySplitting, false, 1000);
    assert_eq!(polished, 0);
    assert!(Settings::<f64>::default().polish);
    assert!(!Settings::<f32>::default().polish);
}
