//! The shifted plan (`mca_runtime::solver::shifted_plan`): what a step applies when its work
//! budget runs out before the refinement finds a plan that holds every limit. Checked by
//! forward simulation of the plans' inputs, independently of the solver's own rows.

use mca::plant::{ModelPlant, Plant};
use mca::{scenario, split};
use mca_codegen::{Algorithm, Formulation, StepInput, Tuning};
use mca_runtime::problem::{Problem, Row, AXES, NU, NX};
use mca_runtime::solver::dense::ChainModel;
use mca_runtime::solver::plan::Plan;
use mca_runtime::solver::shifted_plan::LastInputs;
use mca_runtime::solver::stage_problem::{washout_weights, StageProblem, TrackingTerms};
use mca_runtime::solver::{Path, References, Settings, Solver};
use mca_runtime::{KktTolerances, StepStatus};

const N: usize = 40;
/// The disc's row.
const DISC: usize = Row::SBrk as usize;

/// The slalom's problem at N = 40, frequency splitting, hard tilt rate.
fn problem() -> Problem<'static, f64> {
    let form = Formulation::new(&Tuning::default(), Algorithm::FrequencySplitting, N);
    mca::online::hand_built(&form).expect("problem data")
}

/// The worst violation, relative to each limit (or to `floor` where the limit is smaller), of
/// the plan that `u` makes from `x0`: every box row and the braking disc at every stage, by
/// forward simulation of the chains.
fn worst_violation(
    p: &Problem<'_, f64>,
    x0: &[[f64; NX]; AXES],
    u: &[[[f64; NU]; N]; AXES],
    floor: f64,
) -> f64 {
    let (a, b) = (p.chain_a, p.chain_b);
    let mut x = *x0;
    let mut worst = f64::NEG_INFINITY;
    for k in 0..N {
        let mut brk = [0.0; AXES];
        for ax in 0..AXES {
            for chain in 0..NU {
                let o = 3 * chain;
                let old = [x[ax][o], x[ax][o + 1], x[ax][o + 2]];
                for i in 0..3 {
                    x[ax][o + i] =
                        (0..3).map(|j| a[i][j] * old[j]).sum::<f64>() + b[i] * u[ax][k][chain];
                }
            }
            for (r, spec) in p.rows.iter().enumerate() {
                let o = 3 * spec.chain.index();
                let y: f64 = (0..3).map(|i| spec.c[i] * x[ax][o + i]).sum();
                if r == DISC {
                    brk[ax] = y;
                } else {
                    worst = worst.max((y.abs() - spec.bound) / spec.bound.max(floor));
                }
            }
        }
        let radius = p.rows[DISC].bound;
        worst = worst.max((brk[0].hypot(brk[1]) - radius) / radius.max(floor));
    }
    worst
}

/// The slalom in closed loop on the model plant with `budget` work units per step: every
/// step's status, path, state and plan inputs.
fn closed_loop(
    budget: u32,
    steps: usize,
) -> Vec<(StepStatus, Path, [[f64; NX]; AXES], [[[f64; NU]; N]; AXES])> {
    let tuning = Tuning::default();
    let drive = scenario::load("slalom", tuning.dt).unwrap();
    let refs = split::references(&drive, drive.default_scale, &tuning.filter);
    let settings = Settings {
        work_budget: budget,
        ..Settings::default()
    };
    let mut solver = Box::new(Solver::<f64, N>::new(problem(), settings).unwrap());
    let mut r = Box::new(References::<f64, N>::default());
    let mut plant = ModelPlant::new(tuning.dt);
    let mut out = vec![];
    for i in 0..steps.min(drive.len()) {
        let o = plant.output();
        let input = StepInput {
            x0: [o[0].state(), o[1].state()],
            preview: [refs[0].preview(i, N), refs[1].preview(i, N)],
        };
        for ax in 0..AXES {
            for k in 0..N {
                r.f[ax][k] = input.preview[ax].f[k];
                r.a[ax][k] = input.preview[ax].a[k];
                r.g[ax][k] = input.preview[ax].g[k];
            }
        }
        let step = solver.step(&input.x0, &r);
        out.push((step.status, step.stats.path, input.x0, solver.plan().u));
        plant.step(step.command);
    }
    out
}

#[test]
fn a_step_out_of_budget_applies_a_plan_that_holds_every_limit_over_the_horizon() {
    // 600 units: about half the slalom's 99th percentile, so about a quarter of the steps
    // run out.
    let p = problem();
    let run = closed_loop(600, usize::MAX);
    let unfinished = run
        .iter()
        .filter(|(s, ..)| *s != StepStatus::Solved)
        .count();
    let shifted = run
        .iter()
        .filter(|(_, path, ..)| *path == Path::ShiftedPlan)
        .count();
    let capped = run
        .iter()
        .filter(|(s, ..)| *s == StepStatus::IterationCap)
        .count();
    eprintln!(
        "{unfinished} of {} steps unfinished: {shifted} shifted plans, {capped} capped",
        run.len()
    );
    for (i, (status, path, x0, u)) in run.iter().enumerate() {
        assert!(*status != StepStatus::Infeasible, "step {i}");
        if *status == StepStatus::Suboptimal {
            // What a solved plan may cross a limit by, and so its shifted plan: the relative
            // primal tolerance or the certified violation, whichever is larger.
            let tol = KktTolerances::<f64>::for_precision();
            let v = worst_violation(&p, x0, u, tol.certified_violation / tol.primal);
            assert!(
                v <= tol.primal,
                "step {i} ({path:?}): the plan crosses a limit by {v:e} of it"
            );
        }
    }
    assert!(
        unfinished * 6 > run.len(),
        "the budget is not tight: {unfinished} steps unfinished"
    );
    assert!(
        shifted * 4 > unfinished,
        "{shifted} shifted plans of {unfinished} unfinished steps"
    );
    // At least four in five steps that run out still apply a plan over the horizon.
    assert!(
        capped * 5 <= unfinished,
        "{capped} of {unfinished} unfinished steps capped"
    );
}

#[test]
fn a_solved_plan_shifted_is_its_own_prediction_and_a_plan_that_crosses_a_limit_is_refused() {
    let p = problem();
    let chain = ChainModel {
        a: p.chain_a,
        b: p.chain_b,
    };
    let tracking = TrackingTerms::of(&p);
    // Step 700 of the slalom, mid-manoeuvre.
    let run = closed_loop(u32::MAX, 703);
    let (status, _, _, u) = run[700];
    assert_eq!(status, StepStatus::Solved);
    let x0 = run[701].2;
    let refs = References::<f64, N>::default();
    let sp = StageProblem {
        p: &p,
        x0: &x0,
        refs: &refs,
        washout: washout_weights(&p, &x0),
        soft: false,
        tracking: &tracking,
    };
    let mut kept = LastInputs::<f64, N>::default();
    let mut plan = Plan::default();
    // The limits to 1e-9 of each, with no absolute allowance: what `worst_violation` checks.
    let relative = KktTolerances {
        primal: 1e-9,
        certified_violation: 0.0,
        ..KktTolerances::for_precision()
    };
    assert!(
        !kept.shifted_into(&sp, &chain, &relative, &mut plan),
        "nothing kept yet"
    );
    kept.keep(&u, [u[0][0], u[1][0]], true);
    assert!(kept.shifted_into(&sp, &chain, &relative, &mut plan));
    for ax in 0..AXES {
        for k in 0..N - 1 {
            assert_eq!(plan.u[ax][k], u[ax][k + 1]);
        }
    }
    assert!(worst_violation(&p, &x0, &plan.u, 0.0) <= 1e-9);
    // The plan is simulated from the measured state: the state reached is the old plan's
    // prediction, so it is the old plan's stages 1..N−1, which held every limit.
    let x_before = run[700].2;
    assert!(worst_violation(&p, &x_before, &u, 0.0) <= 1e-9);
    // A plan that did not hold every limit is not kept: the one before it ages by a sample,
    // and the next step shifts it by two.
    kept.keep(&[[[0.0; NU]; N]; AXES], [[0.0; NU]; AXES], false);
    let x2 = run[702].2;
    let sp2 = StageProblem {
        x0: &x2,
        washout: washout_weights(&p, &x2),
        ..sp
    };
    let verdict = kept.shifted_into(&sp2, &chain, &relative, &mut plan);
    for ax in 0..AXES {
        for k in 0..N - 2 {
            assert_eq!(plan.u[ax][k], u[ax][k + 2]);
        }
    }
    assert_eq!(verdict, worst_violation(&p, &x2, &plan.u, 0.0) <= 1e-9);
    // A sustained jerk mid-horizon drives the platform out of its workspace.
    let mut pushed = u;
    for k in 3..N {
        pushed[0][k][0] = 40.0;
    }
    kept.keep(&pushed, [pushed[0][0], pushed[1][0]], true);
    assert!(!kept.shifted_into(&sp, &chain, &relative, &mut plan));
    assert!(worst_violation(&p, &x0, &plan.u, 0.0) > 1e-9);
    kept.keep(&u, [u[0][0], u[1][0]], true);
    kept.forget();
    assert!(
        !kept.shifted_into(&sp, &chain, &relative, &mut plan),
        "forgotten"
    );
}
