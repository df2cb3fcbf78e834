//! `mca bench`: the generated solver's modes against Clarabel and OSQP on the same QP
//! sequences.
//!
//! For each scenario and horizon the sequence is the closed loop of the generated hybrid on
//! the model plant (its measured states and previews). Every solver then solves every step of
//! that sequence in order, on this machine, in one run:
//!
//! - **hybrid**: the generated solver's default (shifted and table candidates, exact
//!   active-set refinement, ADMM fallback), warm-started from its own previous step;
//! - **admm+refine**: ADMM from its own shifted iterate with the exact refinement of its
//!   working set at iterations 1, 2, 4, …, 32 and at convergence (the earlier ADMM + polish);
//! - **admm**: ADMM alone, to its tolerances;
//! - **Clarabel**: the sparse SOCP (disc as a true cone), cold, its setup inside the time, as
//!   on the reference path;
//! - **OSQP** 0.6: the same sparse QP with the disc as its circumscribed 16-gon (OSQP has no
//!   cones), set up once; per step the washout's P values, q and the bounds are updated and
//!   OSQP warm-starts from its previous solution (the updates inside the time). Tolerances
//!   eps_abs = 5e-6 (ADMM's primal tolerance) and eps_rel = 1e-6. Only with the `osqp`
//!   feature ([`osqp`]), whose C sources need a C compiler and CMake; without it the table
//!   has no OSQP rows.
//!
//! Timing: each step is solved `repeats` times from the same state (the generated solvers
//! from a copy of their state, OSQP from the same warm start, Clarabel cold anyway), the least
//! time is the step's, and only the first solve's result is scored. Scoring is the same for
//! all, on what each returned, at every step: the signed objective gap against Clarabel's
//! optimum (its timed sparse SOCP solve, and its solve of the condensed QP, the variables
//! the generated solvers have, at every step up to N = 50 and every tenth beyond, where the
//! condensed QP's dense form is slow; the lower objective of those whose point is within
//! 1e-7 of every limit, see `reference`), the largest violation of the true (disc)
//! constraints, and the count of steps exact to the claim (gap ≤ 1e-6 relative + 1e-9,
//! violation ≤ 1e-7).

use crate::plant::{ModelPlant, Plant};
use crate::reference_solver;
use crate::scenario::Drive;
use crate::simulate::{self, SimConfig, SolverKind};
use crate::solver::timing::least_time;
use crate::split;
use mca_codegen::qp::ConeQp;
use mca_codegen::{Algorithm, Formulation, StepInput, Tuning};
use mca_runtime::solver::{Mode, Settings};
use std::collections::BTreeMap;

#[cfg(feature = "osqp")]
pub mod osqp;
#[cfg(feature = "osqp")]
pub use osqp::{OsqpRunner, OsqpStep};

/// Per-solver statistics over one sequence.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct SolverStats {
    /// Solver name.
    pub solver: String,
    /// Median solve time per step, µs (each step's least over the repeats).
    pub median_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// Maximum, µs.
    pub max_us: f64,
    /// Median iterations (generated: plan solves plus ADMM iterations).
    pub iterations_median: f64,
    /// Steps whose status was not a solve.
    pub failures: usize,
    /// Largest relative objective gap above Clarabel's optimum (0 if never above).
    pub worst_gap: f64,
    /// Most negative relative gap (below Clarabel's optimum: Clarabel's own inaccuracy, or
    /// an infeasible point; read with the violation).
    pub lowest_gap: f64,
    /// Largest violation of the true constraints.
    pub worst_violation: f64,
    /// Steps scored against Clarabel's optimum (every step the solver returned).
    pub scored: usize,
    /// Of those, steps exact to the claim (gap ≤ 1e-6 rel. + 1e-9, violation ≤ 1e-7).
    pub exact: usize,
    /// Steps per status.
    pub status_counts: BTreeMap<String, usize>,
    /// The generated solver's work (candidates, factorizations, ADMM, budget).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub work: Option<crate::metrics::GeneratedWork>,
    /// The generated solver's slowest price of work: the least work units per µs over the
    /// steps that used at least [`PRICED_STEP_UNITS`] (each at its least time over the
    /// repeats). The tuning's `generated_solver.units_per_us` should stay below it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub least_units_per_us: Option<f64>,
}

/// Steps with less work than this many units are not priced in
/// [`SolverStats::least_units_per_us`]: their fixed costs (the call, the timer) dominate, and
/// they are far from any budget.
pub const PRICED_STEP_UNITS: u32 = 1_000;

/// One (scenario, algorithm, horizon, tilt-rate mode) of the benchmark.
#[derive(Clone, Debug, serde::Serialize)]
pub struct BenchRow {
    /// Scenario.
    pub scenario: String,
    /// Algorithm (`fs` or `benchmark`).
    pub algorithm: String,
    /// Horizon N.
    pub horizon: usize,
    /// Steps in the sequence.
    pub steps: usize,
    /// Timing repeats per step.
    pub repeats: usize,
    /// Whether the tilt-rate bound was soft.
    pub soft: bool,
    /// Hybrid, ADMM with refinement, ADMM, Clarabel, OSQP.
    pub solvers: Vec<SolverStats>,
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let i = ((v.len() - 1) as f64 * p).round() as usize;
    v[i.min(v.len() - 1)]
}

/// Accumulates one solver's per-step results.
#[derive(Default)]
struct Tally {
    times: Vec<f64>,
    iters: Vec<f64>,
    failures: usize,
    worst_gap: f64,
    lowest_gap: f64,
    viol: f64,
    scored: usize,
    exact: usize,
    status: BTreeMap<String, usize>,
    work: Vec<mca_runtime::StepStats>,
    /// Per step, the point returned, as one of the condensed QP.
    points: Vec<Vec<f64>>,
}

impl Tally {
    fn add(&mut self, time_us: f64, iterations: f64, status: &str, solved: bool) {
        self.times.push(time_us);
        self.iters.push(iterations);
        self.failures += (!solved) as usize;
        *self.status.entry(status.to_string()).or_insert(0) += 1;
    }

    /// Scores a solution `z` of the condensed QP against Clarabel's optimum `best`.
    fn score(&mut self, qp: &ConeQp, z: &[f64], best: f64) {
        let obj = qp.objective(z);
        let gap = (obj - best) / best.abs().max(1e-9);
        let viol = qp.max_violation(z);
        self.worst_gap = self.worst_gap.max(gap);
        self.lowest_gap = self.lowest_gap.min(gap);
        self.viol = self.viol.max(viol);
        self.scored += 1;
        let exact = obj - best <= 1e-6 * best.abs() + 1e-9 && viol <= CLAIM_VIOLATION;
        self.exact += exact as usize;
    }

    fn finish(mut self, name: &str) -> SolverStats {
        let least_units_per_us = self
            .work
            .iter()
            .zip(&self.times)
            .filter(|(w, _)| w.work >= PRICED_STEP_UNITS)
            .map(|(w, &t)| w.work as f64 / t)
            .min_by(f64::total_cmp);
        SolverStats {
            least_units_per_us,
            solver: name.into(),
            median_us: percentile(&mut self.times, 0.5),
            p99_us: percentile(&mut self.times, 0.99),
            max_us: percentile(&mut self.times, 1.0),
            iterations_median: percentile(&mut self.iters, 0.5),
            failures: self.failures,
            worst_gap: self.worst_gap,
            lowest_gap: self.lowest_gap,
            worst_violation: self.viol,
            scored: self.scored,
            exact: self.exact,
            status_counts: self.status,
            work: (!self.work.is_empty()).then(|| crate::metrics::GeneratedWork::of(&self.work)),
        }
    }
}

/// The sequence of step inputs of the generated solver's closed loop.
pub fn sequence(
    drive: &Drive,
    tuning: &Tuning,
    algorithm: Algorithm,
    n: usize,
    max_steps: Option<usize>,
    soft: bool,
) -> Vec<StepInput> {
    let refs = split::references(drive, drive.default_scale, &tuning.filter);
    let cfg = SimConfig {
        tuning: tuning.clone(),
        solver: SolverKind::Generated,
        max_steps,
        soft_tilt_rate: Some(soft),
        ..SimConfig::reference(algorithm, n)
    };
    let Ok(mut solver) = simulate::generated_solver(&cfg) else {
        return Vec::new();
    };
    let mut plant = ModelPlant::new(tuning.dt);
    let steps = max_steps.map_or(drive.len(), |m| m.min(drive.len()));
    let mut out = Vec::with_capacity(steps);
    for i in 0..steps {
        let o = plant.output();
        let input = StepInput {
            x0: [o[0].state(), o[1].state()],
            preview: [refs[0].preview(i, n), refs[1].preview(i, n)],
        };
        let step = solver.step(&input);
        plant.step(step.command);
        out.push(input);
    }
    out
}

/// Whether Clarabel also solves step `i`'s condensed QP at horizon `n` for the reference
/// (every step up to N = 50, every tenth beyond, where the condensed QP's dense form is
/// slow; and any step whose sparse SOCP point crosses a limit, see [`reference`]).
fn condensed_reference_step(n: usize, i: usize) -> bool {
    n <= 50 || i % 10 == 0
}

/// Benchmarks one sequence. `soft` selects the soft tilt-rate bound for every solver.
///
/// Every solver first runs the whole sequence alone (timed, keeping the point it returned
/// at each step); then each step's condensed QP is built once and every solver's point is
/// scored on it against [`reference`], whose sparse SOCP point is Clarabel's timed solve.
pub fn bench_sequence(
    tuning: &Tuning,
    algorithm: Algorithm,
    n: usize,
    inputs: &[StepInput],
    soft: bool,
    repeats: usize,
) -> Vec<SolverStats> {
    let repeats = repeats.max(1);
    let form = Formulation::new(tuning, algorithm, n).with_soft_tilt_rate(soft);
    let mut runs = generated_runs(&form, inputs, repeats);
    let clarabel = runs.len();
    runs.push(clarabel_run(tuning, &form, inputs, repeats));
    // OSQP on the sparse QP (disc as 16-gon), set up once, updated and warm-started per step
    // (with the `osqp` feature: its C sources need a C compiler and CMake).
    #[cfg(feature = "osqp")]
    runs.push(osqp_run(&form, inputs, repeats));

    for (i, input) in inputs.iter().enumerate() {
        let qp = form.condensed(input);
        let sparse = runs[clarabel].tally.points.get(i);
        let sparse = sparse.map_or(&[][..], Vec::as_slice);
        let best = reference(tuning, &qp, sparse, condensed_reference_step(n, i));
        for run in &mut runs {
            let t = &mut run.tally;
            if let Some(z) = t.points.get_mut(i).map(std::mem::take) {
                t.score(&qp, &z, best);
            }
        }
    }
    runs.into_iter()
        .map(|run| run.tally.finish(run.solver))
        .collect()
}

/// The objective a step is scored against: Clarabel's optimum, from its point on the sparse
/// SOCP (`sparse`, the disc as a true cone, as a point of the condensed QP `qp`) and, where
/// `solve_condensed` or where that point crosses a limit, from its solve of the condensed QP
/// itself; each point's objective is evaluated on `qp`. The lower of those within the
/// claimed violation ([`CLAIM_VIOLATION`]) is the reference, since an objective below the
/// optimum is reachable only by crossing a limit. If neither is, Clarabel's reported
/// condensed objective (the step is then scored against a point that crosses a limit).
fn reference(tuning: &Tuning, qp: &ConeQp, sparse: &[f64], solve_condensed: bool) -> f64 {
    let within = |z: &[f64]| z.len() == qp.n && qp.max_violation(z) <= CLAIM_VIOLATION;
    let from_sparse = within(sparse).then(|| qp.objective(sparse));
    if let (false, Some(objective)) = (solve_condensed, from_sparse) {
        return objective;
    }
    let r = reference_solver::solve_qp(qp, &tuning.reference_solver);
    let from_condensed = within(&r.z).then(|| qp.objective(&r.z));
    match (from_sparse, from_condensed) {
        (Some(a), Some(b)) => a.min(b),
        (a, b) => a.or(b).unwrap_or(r.objective),
    }
}

/// The violation the exactness claim allows, in each limit's own unit.
const CLAIM_VIOLATION: f64 = 1e-7;

/// A point of the sparse SOCP (inputs, states, slacks) as one of the condensed QP (inputs,
/// slacks).
fn condensed_point(form: &Formulation, z: &[f64]) -> Vec<f64> {
    let (ni, ns) = (form.n_inputs(), form.n_slack());
    let mut out: Vec<f64> = z.iter().take(ni).copied().collect();
    out.extend(z.iter().skip(ni + 2 * 6 * form.n).take(ns));
    out.resize(ni + ns, 0.0);
    out
}

/// One solver's run over a sequence, not yet scored.
struct Run {
    /// The solver's name in the table.
    solver: &'static str,
    /// Its times, statuses, work and points.
    tally: Tally,
}

/// The generated solver's runs, in its three modes.
fn generated_runs(form: &Formulation, inputs: &[StepInput], repeats: usize) -> Vec<Run> {
    let mut out = Vec::new();
    let cfg = SimConfig {
        tuning: form.tuning.clone(),
        solver: SolverKind::Generated,
        soft_tilt_rate: Some(form.soft_tilt_rate),
        ..SimConfig::reference(form.algorithm, form.n)
    };
    let hybrid = simulate::online_settings(&cfg);
    let admm_refined = Settings {
        mode: Mode::Admm,
        refine_admm: true,
        ..hybrid
    };
    let admm = Settings {
        mode: Mode::Admm,
        refine_admm: false,
        ..hybrid
    };
    for (name, settings) in [
        ("hybrid", hybrid),
        ("admm+refine", admm_refined),
        ("admm", admm),
    ] {
        let Ok(mut solver) = simulate::generated_solver_with(&cfg, settings) else {
            continue;
        };
        let mut t = Tally::default();
        for input in inputs {
            let s = solver.step_repeated(input, repeats);
            t.add(
                s.solve_time_us,
                s.iterations as f64,
                s.status.as_str(),
                s.status.is_solved(),
            );
            t.work.extend(s.stats);
            t.points
                .push(crate::export::full_solution(form, input, solver.plan()));
        }
        out.push(Run {
            solver: name,
            tally: t,
        });
    }
    out
}

/// Clarabel's run: the sparse SOCP, cold, as on the reference path (its point is scored
/// like everyone's, on the condensed QP, and is the reference's sparse point).
fn clarabel_run(tuning: &Tuning, form: &Formulation, inputs: &[StepInput], repeats: usize) -> Run {
    let mut t = Tally::default();
    for input in inputs {
        let qp = form.sparse(input);
        let (r, time) = least_time(repeats, || {
            reference_solver::solve_qp(&qp, &tuning.reference_solver)
        });
        t.add(
            time,
            r.iterations as f64,
            r.status.as_str(),
            r.status.is_solved(),
        );
        t.points.push(condensed_point(form, &r.z));
    }
    Run {
        solver: "clarabel",
        tally: t,
    }
}

/// OSQP's run (it stops at a step OSQP cannot set up; the later steps are not scored).
#[cfg(feature = "osqp")]
fn osqp_run(form: &Formulation, inputs: &[StepInput], repeats: usize) -> Run {
    let mut runner = OsqpRunner::new(form.clone());
    let mut t = Tally::default();
    for input in inputs {
        let Some(step) = runner.solve_repeated(input, repeats) else {
            break;
        };
        let status = if step.solved { "solved" } else { "unsolved" };
        t.add(step.time_us, step.iterations as f64, status, step.solved);
        t.points.push(step.z);
    }
    Run {
        solver: "osqp",
        tally: t,
    }
}

/// What one benchmark run covers.
#[derive(Clone, Debug)]
pub struct BenchSettings {
    /// Algorithms.
    pub algorithms: Vec<Algorithm>,
    /// Horizons.
    pub horizons: Vec<usize>,
    /// Only the first K steps of every drive.
    pub max_steps: Option<usize>,
    /// Timing repeats per step.
    pub repeats: usize,
    /// Tilt-rate bound modes to run: `false` hard, `true` soft.
    pub soft: Vec<bool>,
}

/// Runs the benchmark over scenarios × algorithms × horizons × tilt-rate modes.
pub fn run(
    tuning: &Tuning,
    drives: &[Drive],
    settings: &BenchSettings,
    mut progress: impl FnMut(&str),
) -> Vec<BenchRow> {
    let mut rows = Vec::new();
    for drive in drives {
        for &algorithm in &settings.algorithms {
            for &n in &settings.horizons {
                for &soft in &settings.soft {
                    let mode = if soft { "soft" } else { "hard" };
                    progress(&format!(
                        "{} {} N={n} {mode}",
                        drive.name,
                        algorithm.as_str()
                    ));
                    let inputs = sequence(drive, tuning, algorithm, n, settings.max_steps, soft);
                    let solvers =
                        bench_sequence(tuning, algorithm, n, &inputs, soft, settings.repeats);
                    rows.push(BenchRow {
                        scenario: drive.name.clone(),
                        algorithm: algorithm.as_str().into(),
                        horizon: n,
                        steps: inputs.len(),
                        repeats: settings.repeats.max(1),
                        soft,
                        solvers,
                    });
                }
            }
        }
    }
    rows
}

/// The table `mca bench` prints (Markdown): per row and solver the times, the ratio of each
/// peer's median to the hybrid's, accuracy, and for the generated modes their work.
pub fn table(rows: &[BenchRow]) -> String {
    let mut s = String::from(
        "| scenario | algorithm | N | mode | steps | solver | median µs | p99 µs | max µs | ratio (median) | exact / scored | failures | worst gap | lowest gap | worst violation | shifted / table hits | factorizations median / p99 / max | ADMM it. median / p99 / max | budget out | least units/µs |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for r in rows {
        let base = r
            .solvers
            .iter()
            .find(|s| s.solver == "hybrid")
            .map_or(f64::NAN, |s| s.median_us);
        for st in &r.solvers {
            let (hits, fact, admm, budget) = match &st.work {
                Some(w) => (
                    format!("{} / {}", w.shifted_hits, w.table_hits),
                    format!(
                        "{:.0} / {:.0} / {}",
                        w.factorizations_median, w.factorizations_p99, w.factorizations_max
                    ),
                    format!(
                        "{:.0} / {:.0} / {}",
                        w.admm_iterations_median, w.admm_iterations_p99, w.admm_iterations_max
                    ),
                    w.budget_exhausted.to_string(),
                ),
                None => ("".into(), "".into(), "".into(), "".into()),
            };
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1}× | {} / {} | {} | {:.1e} | {:.1e} | {:.1e} | {} | {} | {} | {} | {} |\n",
                r.scenario,
                r.algorithm,
                r.horizon,
                if r.soft { "soft" } else { "hard" },
                r.steps,
                st.solver,
                st.median_us,
                st.p99_us,
                st.max_us,
                st.median_us / base,
                st.exact,
                st.scored,
                st.failures,
                st.worst_gap,
                st.lowest_gap,
                st.worst_violation,
                hits,
                fact,
                admm,
                budget,
                st.least_units_per_us
                    .map_or_else(String::new, |u| format!("{u:.2}")),
            ));
        }
    }
    s
}
