//! Plans solved on kept factors (`PlanSolver::resolve_turned`, a chord step) against new
//! factorizations of the same working set, with the disc (two-axis factors) and without it
//! (one-axis factors): factors of the last step, which hold its washout weights (and
//! half-planes), give the new step's exact plan when started at it, and move most of the way
//! to it from the last step's plan shifted by a sample.

use mca_codegen::{Algorithm, Formulation, Tuning};
use mca_runtime::problem::{Problem, Row, AXES, NU, NX};
use mca_runtime::solver::budget::Budget;
use mca_runtime::solver::dense::ChainModel;
use mca_runtime::solver::disc_linearization::DiscLinearization;
use mca_runtime::solver::equality_lq::Tolerances;
use mca_runtime::solver::plan::{FactorCounts, Plan, PlanSolver};
use mca_runtime::solver::stage_problem::{washout_weights, StageProblem, TrackingTerms};
use mca_runtime::solver::working_set::WorkingSet;
use mca_runtime::solver::References;

const N: usize = 40;

/// The problem at N = 40, frequency splitting, hard tilt rate.
fn problem() -> Problem<'static, f64> {
    let form = Formulation::new(&Tuning::default(), Algorithm::FrequencySplitting, N);
    mca::online::hand_built(&form).expect("problem data")
}

/// A sustained specific force on both axes, as the low-pass part the tilt follows.
fn references() -> References<f64, N> {
    let mut r = References::default();
    for ax in 0..AXES {
        for k in 0..N {
            r.f[ax][k] = 0.8;
            r.g[ax][k] = 0.8;
        }
    }
    r
}

/// Half-planes at the angle `phi` (rad) from the longitudinal axis, with curvature `kappa`,
/// at every stage.
fn half_planes(phi: f64, kappa: f64) -> DiscLinearization<f64, N> {
    DiscLinearization {
        normal: [[phi.cos(), phi.sin()]; N],
        kappa: [kappa; N],
    }
}

/// The largest difference of two plans' inputs, states and disc multipliers, relative to
/// the largest magnitude of `b`'s.
fn distance(a: &Plan<f64, N>, b: &Plan<f64, N>) -> f64 {
    let (mut diff, mut scale) = (0.0f64, 0.0f64);
    let mut visit = |x: f64, y: f64| {
        diff = diff.max((x - y).abs());
        scale = scale.max(y.abs());
    };
    for k in 0..N {
        for ax in 0..AXES {
            for i in 0..NU {
                visit(a.u[ax][k][i], b.u[ax][k][i]);
            }
            for i in 0..NX {
                visit(a.x[ax][k][i], b.x[ax][k][i]);
            }
        }
        visit(a.nu[k], b.nu[k]);
    }
    diff / scale
}

/// The last step's factors of `ws` against a new factorization: started at the new plan they
/// return it; from the last plan shifted they move most of the way to it; without the
/// washout weights' term they go elsewhere.
fn factors_of_the_last_step_resolve_the_new_steps_plan(ws: WorkingSet<N>) {
    let p = problem();
    let chain = ChainModel {
        a: p.chain_a,
        b: p.chain_b,
    };
    let tracking = TrackingTerms::of(&p);
    let refs = references();
    // The platform moved between the steps, so the washout weights of s and θ differ (by
    // 11 % and 2 % on the longitudinal axis).
    let x_last = [
        [0.30, 0.05, 0.0, 0.05, 0.0, 0.0],
        [0.20, -0.05, 0.0, 0.03, 0.0, 0.0],
    ];
    let x_now = [
        [0.31, 0.05, 0.0, 0.052, 0.0, 0.0],
        [0.199, -0.05, 0.0, 0.03, 0.0, 0.0],
    ];
    let stage_problem = |x0| StageProblem {
        p: &p,
        x0,
        refs: &refs,
        washout: washout_weights(&p, x0),
        soft: false,
        tracking: &tracking,
    };
    let (sp_last, sp_now) = (stage_problem(&x_last), stage_problem(&x_now));
    assert!(sp_now.washout[0].0 > 1.05 * sp_last.washout[0].0);
    let (lin_last, lin_now) = (half_planes(0.6, 0.2), half_planes(0.62, 0.21));
    let unlimited = || Budget::new(u32::MAX);

    let mut kept = PlanSolver::new(chain, Tolerances::for_precision());
    let mut last = Plan::default();
    kept.solve(
        &sp_last,
        &ws,
        &lin_last,
        &mut last,
        &mut unlimited(),
        &mut FactorCounts::default(),
    )
    .unwrap();
    kept.start_step();
    assert!(kept.can_resolve(&ws, &lin_now));

    let mut exact = Plan::default();
    PlanSolver::new(chain, Tolerances::for_precision())
        .solve(
            &sp_now,
            &ws,
            &lin_now,
            &mut exact,
            &mut unlimited(),
            &mut FactorCounts::default(),
        )
        .unwrap();

    // Started at the new step's plan, the chord step on the old factors returns it: the
    // weights' change and the turn enter as terms that vanish there.
    let mut out = Plan::default();
    kept.resolve_turned(&sp_now, &ws, &lin_now, &exact, &mut out, &mut unlimited())
        .unwrap();
    let at_optimum = distance(&out, &exact);
    assert!(at_optimum < 1e-9, "{at_optimum:e}");

    // From the last plan one sample on, most of the way there: the chord's error is the
    // Hessians' change times the distance from its starting point.
    let mut from = Plan::default();
    from.shift_from(&last);
    kept.resolve_turned(&sp_now, &ws, &lin_now, &from, &mut out, &mut unlimited())
        .unwrap();
    let (before, after) = (distance(&from, &exact), distance(&out, &exact));
    assert!(after < 0.1 * before, "{before:e} → {after:e}");
    // Without the weights' term the fixed point is another plan: the same factors, started
    // at the optimum, with the weights they hold.
    let mut held = Plan::default();
    let sp_held = StageProblem {
        washout: sp_last.washout,
        ..sp_now
    };
    kept.resolve_turned(&sp_held, &ws, &lin_now, &exact, &mut held, &mut unlimited())
        .unwrap();
    let off = distance(&held, &exact);
    eprintln!("at optimum {at_optimum:e}, {before:e} → {after:e}, held weights {off:e}");
    assert!(off > 100.0 * at_optimum.max(1e-12), "{off:e}");
}

#[test]
fn two_axis_factors_of_the_last_step_resolve_the_new_steps_plan() {
    // The disc held at every stage (its half-planes turned by 0.02 rad since the factors).
    let mut ws = WorkingSet::<N>::empty();
    ws.disc = [true; N];
    factors_of_the_last_step_resolve_the_new_steps_plan(ws);
}

#[test]
fn one_axis_factors_of_the_last_step_resolve_the_new_steps_plan() {
    // The disc free: each axis on its own factors; the longitudinal displacement held at its
    // upper limit at one stage.
    let mut ws = WorkingSet::<N>::empty();
    ws.side[0][12][Row::S as usize] = 1;
    factors_of_the_last_step_resolve_the_new_steps_plan(ws);
}
