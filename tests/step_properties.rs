//! Properties of the runtime's step (the generated N = 40 solvers, f64, the application's
//! settings: hybrid mode and the tuning's work budget) over random platform states across
//! the workspace (box limits, braking disc, θ_brk), its boundary included, and random
//! reference windows far beyond the platform (steps of up to 20 m/s², 50 Hz content). Whatever they are: no panic, a finite
//! command, the step's work within its budget, and unless the status says the next state
//! cannot be held (`infeasible`), every hard limit and the braking disc at the next state.

use mca::simulate::{self, SimConfig, SolverKind};
use mca_codegen::{braking, Algorithm, Tuning};
use mca_runtime::solver::{References, Solver};
use mca_runtime::StepStatus;
use mca_runtime::{Chain, ChainState};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use std::cell::Cell;

const N: usize = 40;

/// A value in `[-limit, limit]`, the two ends half as often as the inside.
fn within(limit: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        2 => -limit..=limit,
        1 => Just(limit),
        1 => Just(-limit),
    ]
}

/// The largest tilt acceleration of a generated state, rad/s².
const ALPHA: f64 = 1.0;

/// The largest translational speed of a generated state, m/s: with |s| ≤ 0.5 m and the
/// braking point in the disc, a faster platform would need more than the acceleration limit
/// (s_brk = s + 2.5 v + 1.41 a), so the velocity limit (7.2 m/s) lies outside the workspace.
const SPEED: f64 = 2.0;

/// A platform state per axis `[s, v, a, θ, ω, α]` anywhere in the workspace: every box
/// limit, the braking disc and θ_brk held, their boundaries as often as the inside. Built
/// from the braking point: s_brk on or inside the disc, s and v free within their limits,
/// a what puts the braking point there (likewise θ from θ_brk, ω and α); states whose a or
/// θ falls outside its limit are not in the workspace and are left out.
fn workspace(t: &Tuning) -> impl Strategy<Value = [[f64; 6]; 2]> {
    let l = t.limits.clone();
    let c = braking::s_brk(&t.braking);
    let tb = braking::theta_brk(&t.braking);
    let radius = t.braking.radius;
    let theta_brk = t.braking.theta_deg.to_radians();
    let (s, omega) = (l.s, l.omega());
    // The tilt acceleration has no limit of its own; within ±ALPHA one sample can still
    // keep ω at its threshold (a state beyond that is not one the platform reaches).
    let axis = move || {
        (
            within(s),
            within(SPEED),
            within(theta_brk),
            within(omega),
            within(ALPHA),
        )
    };
    (
        prop_oneof![2 => 0.0..=radius, 1 => Just(radius)],
        0.0..std::f64::consts::TAU,
        axis(),
        axis(),
    )
        .prop_map(move |(r, phi, long, lat)| {
            let brk = [r * phi.cos(), r * phi.sin()];
            let mut x = [[0.0; 6]; 2];
            for (ax, (s, v, thb, w, alpha)) in [long, lat].into_iter().enumerate() {
                let a = (brk[ax] - c[0] * s - c[1] * v) / c[2];
                let th = (thb - tb[1] * w - tb[2] * alpha) / tb[0];
                x[ax] = [s, v, a, th, w, alpha];
            }
            x
        })
        .prop_filter("a and θ within their limits", move |x| {
            x.iter()
                .all(|ax| ax[2].abs() <= l.a && ax[3].abs() <= l.theta())
        })
}

/// A reference window per axis: a step of up to ±20 m/s² at a random stage, on 50 Hz
/// content of up to ±5 m/s²; Ĝ a slow part of it, â the rest.
fn window() -> impl Strategy<Value = [[f64; N]; 3]> {
    (-20.0f64..20.0, 0..N, -5.0f64..5.0, 0.0f64..1.0).prop_map(|(step, at, wave, share)| {
        let mut w = [[0.0; N]; 3];
        for k in 0..N {
            let t = k as f64 * 0.01;
            let f = if k >= at { step } else { 0.0 }
                + wave * (std::f64::consts::TAU * 50.0 * t + 0.3).sin();
            let g = share * if k >= at { step } else { 0.0 };
            w[0][k] = f;
            w[1][k] = f - g;
            w[2][k] = g;
        }
        w
    })
}

/// One step's properties; whether the next state was checked (not `infeasible`).
fn check(algorithm: Algorithm, soft: bool, x0: [[f64; 6]; 2], win: [[[f64; N]; 3]; 2]) -> bool {
    let tuning = Tuning::default();
    let cfg = SimConfig {
        solver: SolverKind::Generated,
        ..SimConfig::reference(algorithm, N)
    };
    let mut settings = simulate::online_settings(&cfg);
    settings.soft_tilt_rate = soft;
    let problem = mca::generated::problem(algorithm.as_str(), N).unwrap();
    let mut solver = Box::new(Solver::<f64, N>::new(problem, settings.clone()).unwrap());
    let mut refs = References::<f64, N>::default();
    for ax in 0..2 {
        refs.f[ax] = win[ax][0];
        refs.a[ax] = win[ax][1];
        refs.g[ax] = win[ax][2];
    }
    let out = solver.step(&x0, &refs);
    let what = format!("{algorithm:?} soft={soft} {:?}: {x0:?}", out.status);
    assert!(
        out.command.iter().flatten().all(|u| u.is_finite()),
        "{what}"
    );
    assert!(out.stats.work <= settings.work_budget, "{what}");
    assert_ne!(out.status, StepStatus::NumericalTrouble, "{what}");
    if out.status == StepStatus::Infeasible {
        return false;
    }
    let chain = Chain::new(tuning.dt);
    let l = &tuning.limits;
    let c = braking::s_brk(&tuning.braking);
    let tb = braking::theta_brk(&tuning.braking);
    let tol = 1e-9;
    let mut s_brk = [0.0; 2];
    for ax in 0..2 {
        let x = &x0[ax];
        let tr = chain.step(
            ChainState::from_array([x[0], x[1], x[2]]),
            out.command[ax][0],
        );
        let ti = chain.step(
            ChainState::from_array([x[3], x[4], x[5]]),
            out.command[ax][1],
        );
        assert!(tr.p.abs() <= l.s + tol, "{what}: s {}", tr.p);
        assert!(tr.v.abs() <= l.v + tol, "{what}: v {}", tr.v);
        assert!(tr.a.abs() <= l.a + tol, "{what}: a {}", tr.a);
        assert!(ti.p.abs() <= l.theta() + tol, "{what}: θ {}", ti.p);
        if !soft {
            assert!(ti.v.abs() <= l.omega() + tol, "{what}: ω {}", ti.v);
        }
        let theta_brk = tb[0] * ti.p + tb[1] * ti.v + tb[2] * ti.a;
        assert!(
            theta_brk.abs() <= tuning.braking.theta_deg.to_radians() + tol,
            "{what}: θ_brk {theta_brk}"
        );
        s_brk[ax] = c[0] * tr.p + c[1] * tr.v + c[2] * tr.a;
    }
    let r = s_brk[0].hypot(s_brk[1]);
    assert!(r <= tuning.braking.radius + tol, "{what}: disc {r}");
    true
}

/// Random cases per run.
const CASES: u32 = 96;

#[test]
fn any_state_and_window_gives_a_step_within_its_budget_and_the_limits() {
    let mut runner = TestRunner::new(Config::with_cases(CASES));
    let checked = Cell::new(0u32);
    let algorithm = prop_oneof![
        Just(Algorithm::FrequencySplitting),
        Just(Algorithm::Benchmark),
    ];
    let cases = (
        workspace(&Tuning::default()),
        window(),
        window(),
        algorithm,
        any::<bool>(),
    );
    runner
        .run(&cases, |(x0, w_long, w_lat, algorithm, soft)| {
            if check(algorithm, soft, x0, [w_long, w_lat]) {
                checked.set(checked.get() + 1);
            }
            Ok(())
        })
        .unwrap();
    // A state at the edge moving outward may be beyond one sample's correction (the status
    // says so); most are not, and those are the ones whose next state is checked.
    assert!(
        checked.get() >= CASES / 3,
        "only {} of {CASES} steps could hold the limits",
        checked.get()
    );
}
