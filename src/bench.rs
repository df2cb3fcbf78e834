//! `mca bench`: the generated solver against Clarabel and OSQP on the same QP sequences.
//!
//! For each scenario and horizon the sequence is the closed loop of the generated solver on
//! the model plant (its measured states and previews). Every solver then solves every step of
//! that sequence in order, on this machine, in one run:
//!
//! - **generated**: the online ADMM, warm-started from its own previous step (shifted);
//! - **Clarabel**: the sparse SOCP (disc as a true cone), cold, as on the reference path;
//! - **OSQP** 0.6: the same sparse QP with the disc as its circumscribed 16-gon (OSQP has no
//!   cones), set up once; per step the washout's P values, q and the bounds are updated and
//!   OSQP warm-starts from its previous solution. Tolerances eps_abs = 5e-6 (the generated
//!   solver's primal tolerance) and eps_rel = 1e-6.
//!
//! Times are wall-clock per step (updates included). Accuracy is measured the same way for all:
//! the objective gap of the inputs against Clarabel's optimum, and the largest violation of
//! the true (disc) constraints.

use crate::plant::{ModelPlant, Plant};
use crate::reference_solver;
use crate::scenario::Drive;
use crate::simulate::{self, SimConfig, SolverKind};
use crate::split;
use mca_codegen::qp::{ConeQp, INFINITE_BOUND};
use mca_codegen::{Algorithm, Formulation, StepInput, Tuning};
use std::collections::BTreeMap;
use std::time::Instant;

/// Per-solver statistics over one sequence.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct SolverStats {
    /// Solver name.
    pub solver: String,
    /// Median solve time per step, µs.
    pub median_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// Maximum, µs.
    pub max_us: f64,
    /// Median iterations.
    pub iterations_median: f64,
    /// Steps whose solver status was not a solve.
    pub failures: usize,
    /// Largest relative objective gap against Clarabel (positive: worse).
    pub worst_gap: f64,
    /// Largest violation of the true constraints.
    pub worst_violation: f64,
}

/// One (scenario, horizon) of the benchmark.
#[derive(Clone, Debug, serde::Serialize)]
pub struct BenchRow {
    /// Scenario.
    pub scenario: String,
    /// Horizon N.
    pub horizon: usize,
    /// Steps in the sequence.
    pub steps: usize,
    /// Generated, Clarabel, OSQP.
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

fn stats(
    name: &str,
    mut times: Vec<f64>,
    mut iters: Vec<f64>,
    failures: usize,
    gap: f64,
    viol: f64,
) -> SolverStats {
    SolverStats {
        solver: name.into(),
        median_us: percentile(&mut times, 0.5),
        p99_us: percentile(&mut times, 0.99),
        max_us: percentile(&mut times, 1.0),
        iterations_median: percentile(&mut iters, 0.5),
        failures,
        worst_gap: gap,
        worst_violation: viol,
    }
}

/// The sequence of step inputs of the generated solver's closed loop.
pub fn sequence(
    drive: &Drive,
    tuning: &Tuning,
    algorithm: Algorithm,
    n: usize,
    max_steps: Option<usize>,
) -> Vec<StepInput> {
    let refs = split::references(drive, drive.default_scale, &tuning.filter);
    let cfg = SimConfig {
        tuning: tuning.clone(),
        solver: SolverKind::Generated,
        max_steps,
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

/// A ConeQp as OSQP data: P upper triangle, A with the equality rows (l = u), the boxes and
/// each disc as its circumscribed 16-gon. The sparsity does not depend on the step.
struct OsqpData {
    p: osqp::CscMatrix<'static>,
    q: Vec<f64>,
    a: osqp::CscMatrix<'static>,
    l: Vec<f64>,
    u: Vec<f64>,
}

fn csc(
    nrows: usize,
    ncols: usize,
    entries: &BTreeMap<(usize, usize), f64>,
) -> osqp::CscMatrix<'static> {
    // Keyed by (column, row): iteration order is CSC order.
    let mut indptr = vec![0usize; ncols + 1];
    let mut indices = Vec::with_capacity(entries.len());
    let mut data = Vec::with_capacity(entries.len());
    for (&(c, r), &v) in entries {
        indptr[c + 1] += 1;
        indices.push(r);
        data.push(v);
    }
    for c in 0..ncols {
        indptr[c + 1] += indptr[c];
    }
    osqp::CscMatrix {
        nrows,
        ncols,
        indptr: indptr.into(),
        indices: indices.into(),
        data: data.into(),
    }
}

fn osqp_data(qp: &ConeQp) -> OsqpData {
    let n = qp.n;
    let mut p = BTreeMap::new();
    for &(i, j, v) in &qp.p_upper {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        *p.entry((j, i)).or_insert(0.0) += v;
    }
    let mut a = BTreeMap::new();
    let (mut l, mut u) = (Vec::new(), Vec::new());
    let mut row = 0;
    let mut push =
        |coeffs: &[(usize, f64)], lo: f64, hi: f64, l: &mut Vec<f64>, u: &mut Vec<f64>| {
            for &(j, c) in coeffs {
                *a.entry((j, row)).or_insert(0.0) += c;
            }
            l.push(lo.max(-INFINITE_BOUND));
            u.push(hi.min(INFINITE_BOUND));
            row += 1;
        };
    for (r, e) in &qp.eq {
        push(r, *e, *e, &mut l, &mut u);
    }
    for b in &qp.boxes {
        push(&b.row, b.lo, b.hi, &mut l, &mut u);
    }
    for d in &qp.discs {
        for i in 0..crate::export::POLYGON_SIDES {
            let phi = 2.0 * std::f64::consts::PI * i as f64 / crate::export::POLYGON_SIDES as f64;
            let (c, s) = (phi.cos(), phi.sin());
            let mut coeffs: Vec<(usize, f64)> =
                d.rows[0].iter().map(|&(j, v)| (j, c * v)).collect();
            coeffs.extend(d.rows[1].iter().map(|&(j, v)| (j, s * v)));
            push(
                &coeffs,
                -INFINITE_BOUND,
                d.radius - c * d.offset[0] - s * d.offset[1],
                &mut l,
                &mut u,
            );
        }
    }
    OsqpData {
        p: csc(n, n, &p),
        q: qp.q.clone(),
        a: csc(row, n, &a),
        l,
        u,
    }
}

/// One OSQP step: the condensed variables (inputs, slacks) of its solution.
#[derive(Clone, Debug)]
pub struct OsqpStep {
    /// Inputs then slacks, in the condensed order.
    pub z: Vec<f64>,
    /// Whether OSQP reported `Solved`.
    pub solved: bool,
    /// ADMM iterations.
    pub iterations: u32,
    /// Wall-clock time of the updates and the solve, µs (building the QP data from the
    /// formulation is not OSQP's work and is left out, as for Clarabel).
    pub time_us: f64,
}

/// OSQP on a sequence of steps of one formulation: set up at the first step, then P values,
/// q and the bounds updated and the previous solution as warm start.
pub struct OsqpRunner {
    form: Formulation,
    settings: osqp::Settings,
    problem: Option<osqp::Problem>,
}

impl OsqpRunner {
    /// A runner with tolerances matched to the generated solver (eps_abs 5e-6, eps_rel 1e-6).
    pub fn new(form: Formulation) -> Self {
        let settings = osqp::Settings::default()
            .verbose(false)
            .eps_abs(5e-6)
            .eps_rel(1e-6)
            .max_iter(20_000)
            .polish(false)
            .warm_start(true);
        Self {
            form,
            settings,
            problem: None,
        }
    }

    /// Solves one step (`None` if OSQP rejects the setup).
    pub fn solve(&mut self, input: &StepInput) -> Option<OsqpStep> {
        let d = osqp_data(&self.form.sparse(input));
        let started = Instant::now();
        let prob = match self.problem.as_mut() {
            Some(p) => {
                p.update_P(&d.p);
                p.update_lin_cost(&d.q);
                p.update_bounds(&d.l, &d.u);
                p
            }
            None => self
                .problem
                .insert(osqp::Problem::new(&d.p, &d.q, &d.a, &d.l, &d.u, &self.settings).ok()?),
        };
        let status = prob.solve();
        let time_us = started.elapsed().as_secs_f64() * 1e6;
        let solved = matches!(status, osqp::Status::Solved(_));
        let x = status.x().map(|x| x.to_vec()).unwrap_or_default();
        let (ni, ns) = (self.form.n_inputs(), self.form.n_slack());
        let mut z: Vec<f64> = x.iter().take(ni).copied().collect();
        z.resize(ni, 0.0);
        z.extend(x.iter().skip(ni + 2 * 6 * self.form.n).take(ns));
        Some(OsqpStep {
            z,
            solved,
            iterations: status.iter(),
            time_us,
        })
    }
}

/// Benchmarks one sequence. `soft` selects the soft tilt-rate bound for every solver.
pub fn bench_sequence(
    tuning: &Tuning,
    algorithm: Algorithm,
    n: usize,
    inputs: &[StepInput],
    soft: bool,
) -> Vec<SolverStats> {
    let form = Formulation::new(tuning, algorithm, n).with_soft_tilt_rate(soft);
    let mut out = Vec::new();
    // Clarabel first: its objectives are the reference for every gap.
    let (mut times, mut iters, mut fails) = (vec![], vec![], 0);
    let mut best = Vec::with_capacity(inputs.len());
    let mut viol: f64 = 0.0;
    for input in inputs {
        let qp = form.sparse(input);
        let t = Instant::now();
        let r = reference_solver::solve_qp(&qp, &tuning.reference_solver);
        times.push(t.elapsed().as_secs_f64() * 1e6);
        iters.push(r.iterations as f64);
        if !r.status.is_solved() {
            fails += 1;
        }
        viol = viol.max(qp.max_violation(&r.z));
        best.push(r.objective);
    }
    let clarabel = stats("clarabel", times, iters, fails, 0.0, viol);

    let gap_of =
        |qp: &ConeQp, z: &[f64], best: f64| (qp.objective(z) - best) / best.abs().max(1e-9);

    // Generated.
    let cfg = SimConfig {
        tuning: tuning.clone(),
        solver: SolverKind::Generated,
        soft_tilt_rate: Some(soft),
        ..SimConfig::reference(algorithm, n)
    };
    if let Ok(mut solver) = simulate::generated_solver(&cfg) {
        let (mut times, mut iters, mut fails) = (vec![], vec![], 0);
        let (mut gap, mut viol): (f64, f64) = (0.0, 0.0);
        for (input, &b) in inputs.iter().zip(&best) {
            let t = Instant::now();
            let s = solver.step(input);
            times.push(t.elapsed().as_secs_f64() * 1e6);
            iters.push(s.iterations as f64);
            if !s.status.is_solved() {
                fails += 1;
            }
            let qp = form.condensed(input);
            let z = crate::export::full_solution(&form, input, solver.plan());
            gap = gap.max(gap_of(&qp, &z, b));
            viol = viol.max(qp.max_violation(&z));
        }
        out.push(stats("generated", times, iters, fails, gap, viol));
    }
    out.push(clarabel);

    // OSQP on the sparse QP (disc as 16-gon), set up once, updated and warm-started per step.
    let mut runner = OsqpRunner::new(form.clone());
    let (mut times, mut iters, mut fails) = (vec![], vec![], 0);
    let (mut gap, mut viol): (f64, f64) = (0.0, 0.0);
    for (input, &b) in inputs.iter().zip(&best) {
        let Some(step) = runner.solve(input) else {
            break;
        };
        times.push(step.time_us);
        iters.push(step.iterations as f64);
        if !step.solved {
            fails += 1;
        }
        let qp = form.condensed(input);
        gap = gap.max(gap_of(&qp, &step.z, b));
        viol = viol.max(qp.max_violation(&step.z));
    }
    out.push(stats("osqp", times, iters, fails, gap, viol));
    out
}

/// Runs the benchmark over scenarios × horizons.
pub fn run(
    tuning: &Tuning,
    algorithm: Algorithm,
    drives: &[Drive],
    horizons: &[usize],
    max_steps: Option<usize>,
    mut progress: impl FnMut(&str),
) -> Vec<BenchRow> {
    let mut rows = Vec::new();
    for drive in drives {
        for &n in horizons {
            progress(&format!("{} N={n}", drive.name));
            let inputs = sequence(drive, tuning, algorithm, n, max_steps);
            let solvers = bench_sequence(tuning, algorithm, n, &inputs, false);
            rows.push(BenchRow {
                scenario: drive.name.clone(),
                horizon: n,
                steps: inputs.len(),
                solvers,
            });
        }
    }
    rows
}

/// The table `mca bench` prints (Markdown), with the ratios of each peer's median to the
/// generated solver's.
pub fn table(rows: &[BenchRow]) -> String {
    let mut s = String::from(
        "| scenario | N | steps | solver | median µs | p99 µs | max µs | iter. median | failures | worst gap | worst violation | median ratio |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for r in rows {
        let gen = r
            .solvers
            .iter()
            .find(|s| s.solver == "generated")
            .map_or(f64::NAN, |s| s.median_us);
        for st in &r.solvers {
            s.push_str(&format!(
                "| {} | {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.0} | {} | {:.1e} | {:.1e} | {:.1}× |\n",
                r.scenario,
                r.horizon,
                r.steps,
                st.solver,
                st.median_us,
                st.p99_us,
                st.max_us,
                st.iterations_median,
                st.failures,
                st.worst_gap,
                st.worst_violation,
                st.median_us / gen
            ));
        }
    }
    s
}
