//! The generated solver against what it must equal: the hand-built data, the reference solver
//! (Clarabel) on the same QPs, and the runtime's own structural identities.
//!
//! The claim checked against Clarabel: on every sampled step of the paper's scenarios, and on
//! every step whose plan was certified rather than passing the complete KKT check (the
//! refinement's certified acceptance), the hybrid's status is `Solved`, its objective is at
//! most 1e-6 relative plus 1e-9 above Clarabel's and at most Clarabel's own absolute gap
//! (1e-8) below it, and its plan violates no constraint by more than 1e-7.

use mca::online;
use mca::plant::{ModelPlant, Plant};
use mca::reference_solver;
use mca::scenario;
use mca::split;
use mca_codegen::{kkt::KktSettings, ProblemData};
use mca_codegen::{Algorithm, Formulation, StepInput, Tuning};
use mca_runtime::problem::Problem;
use mca_runtime::solver::{References, Settings, Solver};
use mca_runtime::StepStatus;

fn tuning() -> Tuning {
    Tuning::from_file(std::path::Path::new("mca.toml")).unwrap()
}

fn assert_same(a: &Problem<'_, f64>, b: &Problem<'_, f64>) {
    assert_eq!(a.n, b.n);
    assert_eq!(a.dt, b.dt);
    assert_eq!(a.chain_a, b.chain_a);
    assert_eq!(a.chain_b, b.chain_b);
    assert_eq!(a.rows, b.rows);
    assert_eq!(a.outputs, b.outputs);
    assert_eq!(a.input_weight, b.input_weight);
    assert_eq!(a.washout, b.washout);
    assert_eq!(a.stage_scale, b.stage_scale);
    assert_eq!(a.w_delta, b.w_delta);
    assert_eq!(a.sigma, b.sigma);
    assert_eq!(a.rho_levels, b.rho_levels);
    assert_eq!(a.rho_scale, b.rho_scale);
    assert_eq!(a.factors, b.factors);
}

#[test]
fn generated_data_equals_hand_built_data_bit_for_bit() {
    // The shortest and the longest horizon, both algorithms at one of them.
    let t = tuning();
    for (alg, n) in [
        (Algorithm::FrequencySplitting, 25),
        (Algorithm::Benchmark, 25),
        (Algorithm::FrequencySplitting, 150),
    ] {
        let generated = mca::generated::problem(alg.as_str(), n).expect("generated");
        let data =
            ProblemData::build(&Formulation::new(&t, alg, n), &KktSettings::default()).unwrap();
        assert_same(&generated, &data.problem());
    }
    assert!(mca::generated::problem("fs", 7).is_none());
    for &n in mca::generated::HORIZONS {
        assert!(mca::generated::GENERATED.contains(&("fs", n)));
        assert!(mca::generated::GENERATED.contains(&("benchmark", n)));
    }
}

/// Drives the loop with the generated solver and checks a sample of its QPs, and every
/// certified one, with Clarabel; returns how many certified steps were checked.
fn check_against_reference(name: &str, alg: Algorithm, every: usize) -> usize {
    let t = tuning();
    let n = 40;
    let drive = scenario::builtin(name, t.dt).unwrap();
    let refs = split::references(&drive, drive.default_scale, &t.filter);
    let form = Formulation::new(&t, alg, n);
    let mut solver = online::generated(alg.as_str(), n, Settings::default()).unwrap();
    let mut plant = ModelPlant::new(t.dt);
    let (mut checked, mut certified) = (0, 0);
    for i in 0..drive.len() {
        let out = plant.output();
        let input = StepInput {
            x0: [out[0].state(), out[1].state()],
            preview: [refs[0].preview(i, n), refs[1].preview(i, n)],
        };
        let step = solver.step(&input);
        let stats = step.stats.expect("the generated solver reports its work");
        let sampled = i % every == 0;
        if sampled || stats.refine.certified {
            // Clarabel on the condensed form, the very variables the generated solver has (the
            // sparse form's optimum sits up to 2e-6 relative low on some slalom steps: its
            // dynamics rows hold only to its tolerance).
            let qp = form.condensed(&input);
            let r = reference_solver::solve_qp(&qp, &t.reference_solver);
            // Clarabel's "almost solved" (tolerances 1e-8 relaxed by its own rule) counts.
            assert!(
                r.status.is_solved(),
                "{name} step {i}: reference {:?}",
                r.status
            );
            let what = format!("{name} {} step {i}", alg.as_str());
            assert_eq!(step.status, StepStatus::Solved, "{what}: {stats:?}");
            assert_exact(&qp, solver.plan(), r.objective, &what);
            checked += sampled as usize;
            certified += stats.refine.certified as usize;
        }
        plant.step(step.command);
    }
    assert_eq!(checked, drive.len().div_ceil(every), "{name}");
    certified
}

/// The claim: objective within 1e-6 relative plus 1e-9 above Clarabel's (at most Clarabel's
/// own 1e-8 absolute gap below it), violation at most 1e-7.
fn assert_exact(qp: &mca_codegen::ConeQp, z: &[f64], best: f64, what: &str) {
    let obj = qp.objective(z);
    assert!(
        obj - best <= 1e-6 * best.abs() + 1e-9,
        "{what}: objective {obj:e} above Clarabel's {best:e}"
    );
    assert!(
        best - obj <= 1e-6 * best.abs() + 1e-8,
        "{what}: objective {obj:e} below Clarabel's {best:e}"
    );
    let viol = qp.max_violation(z);
    assert!(viol <= 1e-7, "{what}: violation {viol:e}");
}

#[test]
fn objective_and_feasibility_match_clarabel_on_the_step() {
    let certified = check_against_reference("step", Algorithm::FrequencySplitting, 25)
        + check_against_reference("step", Algorithm::Benchmark, 25);
    println!("step: {certified} certified steps checked");
    assert!(certified > 0, "no certified step on the step");
}

#[test]
fn objective_and_feasibility_match_clarabel_on_the_multisine() {
    let certified = check_against_reference("multisine", Algorithm::FrequencySplitting, 40)
        + check_against_reference("multisine", Algorithm::Benchmark, 40);
    println!("multisine: {certified} certified steps checked");
    assert!(certified > 0, "no certified step on the multisine");
}

#[test]
fn objective_and_feasibility_match_clarabel_on_the_slalom() {
    let certified = check_against_reference("slalom", Algorithm::FrequencySplitting, 50)
        + check_against_reference("slalom", Algorithm::Benchmark, 50);
    println!("slalom: {certified} certified steps checked");
    assert!(certified > 0, "no certified step on the slalom");
}

#[test]
fn soft_tilt_rate_matches_clarabel_from_a_state_beyond_the_bound() {
    // ω already 4 °/s: the hard problem is infeasible, the soft one is not.
    let t = tuning();
    let n = 30;
    let form = Formulation::new(&t, Algorithm::FrequencySplitting, n).with_soft_tilt_rate(true);
    let data = ProblemData::build(&form, &KktSettings::default()).unwrap();
    let problem = data.problem();
    let settings = Settings {
        soft_tilt_rate: true,
        ..Settings::default()
    };
    let mut solver = Box::new(Solver::<f64, 30>::new(problem, settings).unwrap());
    let x0 = [
        [0.05, 0.1, 0.2, 0.05, 4f64.to_radians(), 0.0],
        [-0.1, 0.0, 0.0, -0.02, -1f64.to_radians(), 0.0],
    ];
    let mut refs = References::<f64, 30>::default();
    refs.f[0] = [0.8; 30];
    refs.g[0] = [0.3; 30];
    refs.a[0] = [0.5; 30];
    let out = solver.step(&x0, &refs);
    assert_eq!(out.status, StepStatus::Solved);
    let plan: Vec<f64> = solver
        .inputs()
        .iter()
        .flatten()
        .flatten()
        .copied()
        .collect();
    let preview = |ax: usize| mca_codegen::AxisPreview {
        f: refs.f[ax].to_vec(),
        a: refs.a[ax].to_vec(),
        g: refs.g[ax].to_vec(),
    };
    let input = StepInput {
        x0,
        preview: [preview(0), preview(1)],
    };
    let qp = form.condensed(&input);
    let x = mca::export::full_solution(&form, &input, &plan);
    let r = reference_solver::solve_qp(&qp, &t.reference_solver);
    assert_exact(&qp, &x, r.objective, "soft from 4 °/s");
    // The slack is really used.
    assert!(form.max_slack(&x, false) > 1e-3);
}

#[test]
fn an_exhausted_budget_still_gives_a_command_within_the_limits() {
    let t = tuning();
    let problem = mca::generated::problem("fs", 40).unwrap();
    // Too little work for one plan solve: the step must end on the budget.
    let settings = Settings {
        work_budget: 10,
        ..Settings::default()
    };
    let mut solver = Box::new(Solver::<f64, 40>::new(problem, settings).unwrap());
    let mut refs = References::<f64, 40>::default();
    refs.f = [[3.0; 40], [-3.0; 40]];
    refs.a = [[3.0; 40], [-3.0; 40]];
    let chain = mca_runtime::Chain::new(t.dt);
    // States near the limits, moving towards them.
    let x0 = [
        [0.3, 0.2, 0.5, 0.4, 0.05, 0.1],
        [-0.3, -0.15, -0.4, -0.3, -0.045, -0.1],
    ];
    let out = solver.step(&x0, &refs);
    assert_eq!(out.status, StepStatus::IterationCap);
    assert!(out.stats.budget_exhausted && out.stats.work <= 10);
    for (ax, x) in x0.iter().enumerate() {
        let tr = chain.step(
            mca_runtime::ChainState::from_array([x[0], x[1], x[2]]),
            out.command[ax][0],
        );
        let ti = chain.step(
            mca_runtime::ChainState::from_array([x[3], x[4], x[5]]),
            out.command[ax][1],
        );
        let l = &t.limits;
        assert!(ti.v.abs() <= l.omega() + 1e-12, "omega {}", ti.v);
        assert!(ti.p.abs() <= l.theta() + 1e-12);
        assert!(tr.p.abs() <= l.s + 1e-12 && tr.v.abs() <= l.v && tr.a.abs() <= l.a + 1e-12);
    }
}

/// Whether the state `x` (both axes) holds every hard limit of `p` to `tol`: each box row
/// (displacement, velocity, acceleration, tilt, braking tilt, tilt rate) and the braking disc.
fn within_limits(p: &Problem<'_, f64>, x: &[[f64; 6]; 2], tol: f64) -> bool {
    use mca_runtime::problem::Row;
    let value = |x: &[f64; 6], r: usize| {
        let spec = &p.rows[r];
        let o = 3 * spec.chain.index();
        spec.c[0] * x[o] + spec.c[1] * x[o + 1] + spec.c[2] * x[o + 2]
    };
    let disc = Row::SBrk as usize;
    let mut boxes = (0..p.rows.len()).filter(|&r| r != disc);
    boxes.all(|r| x.iter().all(|x| value(x, r).abs() <= p.rows[r].bound + tol))
        && value(&x[0], disc).hypot(value(&x[1], disc)) <= p.rows[disc].bound + tol
}

#[test]
fn non_finite_input_returns_to_neutral_within_the_limits_and_recovers() {
    // The platform displaced, tilted and moving; then references that are not finite for
    // 10 s, and for the last second of them a measurement that is not finite either (the
    // solver then steps on its own model). Every step is `numerical_trouble` with a command
    // that keeps every limit, and the platform comes to rest at the centre (the return's τ
    // is 0.5 s); with good input again the step is solved.
    let t = tuning();
    let problem = mca::generated::problem("fs", 40).unwrap();
    let mut solver = Box::new(Solver::<f64, 40>::new(problem, Settings::default()).unwrap());
    let chain = mca_runtime::Chain::new(t.dt);
    let mut x = [
        [0.15, 0.04, 0.05, 0.05, 0.02, 0.0],
        [-0.1, -0.03, -0.04, -0.04, -0.01, 0.0],
    ];
    assert!(within_limits(&problem, &x, 0.0), "the start is inside");
    let mut bad = References::<f64, 40>::default();
    bad.f[0][7] = f64::NAN;
    for i in 0..1000 {
        let measured = if i >= 900 { [[f64::NAN; 6]; 2] } else { x };
        let out = solver.step(&measured, &bad);
        assert_eq!(out.status, StepStatus::NumericalTrouble, "step {i}");
        for ax in 0..2 {
            let c = |o: usize, u: f64| {
                let s = mca_runtime::ChainState::from_array([x[ax][o], x[ax][o + 1], x[ax][o + 2]]);
                chain.step(s, u)
            };
            let (tr, ti) = (c(0, out.command[ax][0]), c(3, out.command[ax][1]));
            x[ax] = [tr.p, tr.v, tr.a, ti.p, ti.v, ti.a];
        }
        assert!(within_limits(&problem, &x, 1e-9), "step {i}: {x:?}");
    }
    println!("after the fault: {x:?}");
    assert!(
        x.iter().flatten().all(|v| v.abs() < 1e-4),
        "at rest at the centre: {x:?}"
    );
    let out = solver.step(&x, &References::default());
    assert_eq!(out.status, StepStatus::Solved);
    // Without a state to start from (a cold solver), zero jerk.
    let mut cold = Box::new(Solver::<f64, 40>::new(problem, Settings::default()).unwrap());
    let out = cold.step(&[[f64::NAN; 6]; 2], &References::default());
    assert_eq!(out.status, StepStatus::NumericalTrouble);
    assert_eq!(out.command, [[0.0; 2]; 2]);
}

#[test]
fn hand_built_solver_runs_the_generated_way() {
    // The application's run-time path (hand_built) and the generated statics agree, step by
    // step (the same explicit table given to both).
    let t = tuning();
    let form = Formulation::new(&t, Algorithm::FrequencySplitting, 35);
    let table = mca::generated::n35_fs::table();
    assert!(table.is_some(), "n35_fs has a table");
    let mut a = online::for_problem(
        online::hand_built(&form).unwrap(),
        table,
        Settings::default(),
    )
    .unwrap();
    let mut b = online::generated("fs", 35, Settings::default()).unwrap();
    let drive = scenario::builtin("multisine", t.dt).unwrap();
    let refs = split::references(&drive, drive.default_scale, &t.filter);
    let mut plant = ModelPlant::new(t.dt);
    for i in 0..300 {
        let out = plant.output();
        let input = StepInput {
            x0: [out[0].state(), out[1].state()],
            preview: [refs[0].preview(i, 35), refs[1].preview(i, 35)],
        };
        let (sa, sb) = (a.step(&input), b.step(&input));
        assert_eq!(
            (sa.command, sa.status, sa.stats),
            (sb.command, sb.status, sb.stats),
            "step {i}"
        );
        assert_eq!(a.plan(), b.plan(), "step {i}");
        plant.step(sa.command);
    }
}

#[test]
fn a_state_the_disc_cannot_hold_next_step_is_infeasible_whatever_the_boxes() {
    // Moving at the velocity limit, the braking point is 18 m out: the disc's projection
    // asks for more jerk than the acceleration limit lets through, so the clamped command
    // cannot meet the disc, and the status must say so.
    let problem = mca::generated::problem("fs", 40).unwrap();
    let mut solver = Box::new(Solver::<f64, 40>::new(problem, Settings::default()).unwrap());
    let refs = References::<f64, 40>::default();
    let x0 = [
        [0.0, 7.2, 0.0, 0.0, 0.0, 0.0],
        [0.0, -7.2, 0.0, 0.0, 0.0, 0.0],
    ];
    let out = solver.step(&x0, &refs);
    assert_eq!(out.status, StepStatus::Infeasible);
    assert!(out.command.iter().flatten().all(|v| v.is_finite()));
}

#[test]
fn a_problem_that_does_not_fit_the_solver_is_refused_with_its_reason() {
    use mca_runtime::ProblemError;
    let form = Formulation::new(&tuning(), Algorithm::FrequencySplitting, 5);
    let data = ProblemData::build(&form, &KktSettings::default()).expect("problem data");
    let p = data.problem();
    assert_eq!(p.check(5), Ok(()));
    assert_eq!(
        p.check(6),
        Err(ProblemError::Horizon {
            problem: 5,
            solver: 6
        })
    );
    // The kernels skip the products with A's diagonal ones: any other chain is refused.
    for (i, j, v) in [(1, 1, 0.999), (2, 1, 1e-3), (0, 0, 2.0)] {
        let mut bent = p;
        bent.chain_a[i][j] = v;
        assert_eq!(bent.check(5), Err(ProblemError::ChainShape), "a[{i}][{j}]");
        assert!(Solver::<f64, 5>::new(bent, Settings::default()).is_err());
    }
}
