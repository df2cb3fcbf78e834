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
//! all, on what each returned: the signed objective gap against Clarabel's optimum (on the
//! condensed QP, the variables the generated solvers have, and on the sparse SOCP; the lower
//! objective of the two whose point is within 1e-7 of every limit, see `reference`; every
//! step up to N = 50, every tenth beyond, where the condensed QP's dense form is slow), the
//! largest violation of the true (disc) constraints, and the count of steps exact to the
//! claim (gap ≤ 1e-6 relative + 1e-9, violation ≤ 1e-7).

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
    /// Steps scored against Clarabel's condensed optimum.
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

/// One (scenario, horizon) of the benchmark.
#[derive(Clone, Debug, serde::Serialize)]
pub struct BenchRow {
    /// Scenario.
    pub scenario: String,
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

/// Whether Clarabel's condensed optimum is computed for step `i` at horizon `n` (every step
/// up to N = 50, every tenth beyond).
fn scored_step(n: usize, i: usize) -> bool {
    n <= 50 || i % 10 == 0
}

/// Benchmarks one sequence. `soft` selects the soft tilt-rate bound for every solver.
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
    // The accuracy reference (not timed): Clarabel's optimum of the step's problem.
    let best: Vec<Option<(ConeQp, f64)>> = inputs
        .iter()
        .enumerate()
        .map(|(i, input)| scored_step(n, i).then(|| reference(tuning, &form, input)))
        .collect();
    let mut out = generated_stats(&form, inputs, &best, repeats);
    out.push(clarabel_stats(tuning, &form, inputs, &best, repeats));

    // OSQP on the sparse QP (disc as 16-gon), set up once, updated and warm-started per step
    // (with the `osqp` feature: its C sources need a C compiler and CMake).
    #[cfg(feature = "osqp")]
    out.push(osqp_stats(&form, inputs, &best, repeats));
    out
}

/// A step's condensed QP and the objective every solver is scored against: Clarabel's, on
/// the condensed QP and on the sparse SOCP (the same problem, the disc as a true cone), each
/// evaluated on the condensed QP at the point Clarabel returned; the lower of those whose
/// point is within the claimed violation ([`CLAIM_VIOLATION`]), since an objective below the
/// optimum is reachable only by crossing a limit. If neither is, the condensed one, as
/// before (Clarabel's reported objective: the step is then scored against a point that
/// crosses a limit).
fn reference(tuning: &Tuning, form: &Formulation, input: &StepInput) -> (ConeQp, f64) {
    let qp = form.condensed(input);
    let r = reference_solver::solve_qp(&qp, &tuning.reference_solver);
    let condensed = r.z;
    let sparse = condensed_point(
        form,
        &reference_solver::solve_qp(&form.sparse(input), &tuning.reference_solver).z,
    );
    let feasible = [&condensed, &sparse]
        .into_iter()
        .filter(|z| z.len() == qp.n && qp.max_violation(z) <= CLAIM_VIOLATION)
        .map(|z| qp.objective(z))
        .min_by(f64::total_cmp);
    let best = feasible.unwrap_or(r.objective);
    (qp, best)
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

/// The generated solver's rows of the comparison, in its three modes.
fn generated_stats(
    form: &Formulation,
    inputs: &[StepInput],
    best: &[Option<(ConeQp, f64)>],
    repeats: usize,
) -> Vec<SolverStats> {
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
        for (input, best) in inputs.iter().zip(best) {
            let s = solver.step_repeated(input, repeats);
            t.add(
                s.solve_time_us,
                s.iterations as f64,
                s.status.as_str(),
                s.status.is_solved(),
            );
            t.work.extend(s.stats);
            if let Some((qp, b)) = best {
                let z = crate::export::full_solution(form, input, solver.plan());
                t.score(qp, &z, *b);
            }
        }
        out.push(t.finish(name));
    }
    out
}

/// Clarabel's row of the comparison: the sparse SOCP, cold, as on the reference path (its
/// objective there is scored like everyone's, against the condensed optimum).
fn clarabel_stats(
    tuning: &Tuning,
    form: &Formulation,
    inputs: &[StepInput],
    best: &[Option<(ConeQp, f64)>],
    repeats: usize,
) -> SolverStats {
    let mut t = Tally::default();
    for (input, best) in inputs.iter().zip(best) {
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
        if let Some((cqp, b)) = best {
            t.score(cqp, &condensed_point(form, &r.z), *b);
        }
    }
    t.finish("clarabel")
}

/// OSQP's row of the comparison.
#[cfg(feature = "osqp")]
fn osqp_stats(
    form: &Formulation,
    inputs: &[StepInput],
    best: &[Option<(ConeQp, f64)>],
    repeats: usize,
) -> SolverStats {
    let mut runner = OsqpRunner::new(form.clone());
    let mut t = Tally::default();
    for (input, best) in inputs.iter().zip(best) {
        let Some(step) = runner.solve_repeated(input, repeats) else {
            break;
        };
        let status = if step.solved { "solved" } else { "unsolved" };
        t.add(step.time_us, step.iterations as f64, status, step.solved);
        if let Some((qp, b)) = best {
            t.score(qp, &step.z, *b);
        }
    }
    t.finish("osqp")
}

/// What one benchmark run covers.
#[derive(Clone, Debug)]
pub struct BenchSettings {
    /// Algorithm.
    pub algorithm: Algorithm,
    /// Horizons.
    pub horizons: Vec<usize>,
    /// Only the first K steps of every drive.
    pub max_steps: Option<usize>,
    /// Timing repeats per step.
    pub repeats: usize,
    /// Tilt-rate bound modes to run: `false` hard, `true` soft.
    pub soft: Vec<bool>,
}

/// Runs the benchmark over scenarios × horizons × tilt-rate modes.
pub fn run(
    tuning: &Tuning,
    drives: &[Drive],
    settings: &BenchSettings,
    mut progress: impl FnMut(&str),
) -> Vec<BenchRow> {
    let mut rows = Vec::new();
    for drive in drives {
        for &n in &settings.horizons {
            for &soft in &settings.soft {
                let mode = if soft { "soft" } else { "hard" };
                progress(&format!("{} N={n} {mode}", drive.name));
                let inputs = sequence(
                    drive,
                    tuning,
                    settings.algorithm,
                    n,
                    settings.max_steps,
                    soft,
                );
                let solvers = bench_sequence(
                    tuning,
                    settings.algorithm,
                    n,
                    &inputs,
                    soft,
                    settings.repeats,
                );
                rows.push(BenchRow {
                    scenario: drive.name.clone(),
                    horizon: n,
                    steps: inputs.len(),
                    repeats: settings.repeats.max(1),
                    soft,
                    solvers,
                });
            }
        }
    }
    rows
}

/// The table `mca bench` prints (Markdown): per row and solver the times, the ratio of each
/// peer's median to the hybrid's, accuracy, and for the generated modes their work.
pub fn table(rows: &[BenchRow]) -> String {
    let mut s = String::from(
        "| scenario | N | mode | steps | solver | median µs | p99 µs | max µs | ratio (median) | exact / scored | failures | worst gap | lowest gap | worst violation | shifted / table hits | factorizations median / p99 / max | ADMM it. median / p99 / max | budget out | least units/µs |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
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
                "| {} | {} | {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1}× | {} / {} | {} | {:.1e} | {:.1e} | {:.1e} | {} | {} | {} | {} | {} |\n",
                r.scenario,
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
