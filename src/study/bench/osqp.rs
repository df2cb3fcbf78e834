//! OSQP 0.6 on the benchmark's steps (the `osqp` feature): the sparse QP with the braking
//! disc as its circumscribed 16-gon, set up once, then P values, q and bounds updated and
//! warm-started per step.

use mca_codegen::qp::{ConeQp, INFINITE_BOUND};
use mca_codegen::{Formulation, StepInput};
use std::collections::BTreeMap;
use std::time::Instant;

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
    /// The last solve's primal and dual iterate (the next solve's warm start).
    last: Option<(Vec<f64>, Vec<f64>)>,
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
            last: None,
        }
    }

    /// Solves one step `repeats` times from the same warm start; the first solve's result,
    /// the least time.
    pub fn solve_repeated(&mut self, input: &StepInput, repeats: usize) -> Option<OsqpStep> {
        let before = self.last.clone();
        let first = self.solve(input)?;
        let after = self.last.clone();
        let mut best = first.time_us;
        for _ in 1..repeats {
            if let (Some(p), Some((x, y))) = (self.problem.as_mut(), before.as_ref()) {
                if !x.is_empty() && !y.is_empty() {
                    p.warm_start(x, y);
                }
            }
            if let Some(again) = self.solve(input) {
                best = best.min(again.time_us);
            }
        }
        // The next step warm-starts from the first solve, as without repeats.
        if let (Some(p), Some((x, y))) = (self.problem.as_mut(), after.as_ref()) {
            if !x.is_empty() && !y.is_empty() {
                p.warm_start(x, y);
            }
        }
        self.last = after;
        Some(OsqpStep {
            time_us: best,
            ..first
        })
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
        // Scored on what OSQP returned: its iterate also when it stopped short.
        let (x, y) = match &status {
            osqp::Status::Solved(s)
            | osqp::Status::SolvedInaccurate(s)
            | osqp::Status::MaxIterationsReached(s)
            | osqp::Status::TimeLimitReached(s) => (s.x().to_vec(), s.y().to_vec()),
            _ => (Vec::new(), Vec::new()),
        };
        self.last = Some((x.clone(), y));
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
