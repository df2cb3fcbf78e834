//! `qps.jsonl`: the step QPs a solver saw, in a form any QP solver reads (DESIGN.md).
//!
//! minimise ½xᵀPx + qᵀx subject to l ≤ Ax ≤ u, dense, with |bound| ≥ 1e20 meaning infinite.
//! P holds the step's whole cost, washout included (the generated solver keeps the washout
//! out of its factorization, but the problem is the same); the soft tilt-rate slacks are
//! variables after the inputs. The braking disc, which this form cannot hold, becomes rows that
//! contain it: its supporting half-plane at the solution where the solution lies on it (within
//! 1e-6 m), else the circumscribed 16-gon. A solution optimal for the true problem is then
//! optimal for the exported one too.

use mca_codegen::qp::INFINITE_BOUND;
use mca_codegen::{Formulation, StepInput};
use serde::Serialize;

/// One line of `qps.jsonl`.
#[derive(Clone, Debug, Serialize, PartialEq)]
#[allow(non_snake_case)]
pub struct QpRecord {
    /// Number of variables.
    pub n: usize,
    /// Number of rows.
    pub m: usize,
    /// P, n×n dense rows, symmetric.
    pub P: Vec<Vec<f64>>,
    /// q.
    pub q: Vec<f64>,
    /// A, m×n dense rows.
    pub A: Vec<Vec<f64>>,
    /// Lower bounds.
    pub l: Vec<f64>,
    /// Upper bounds.
    pub u: Vec<f64>,
    /// The solver's solution.
    pub x: Vec<f64>,
    /// ½xᵀPx + qᵀx at `x` (the QP's constant left out).
    pub objective: f64,
    /// Solve time of the step, µs.
    pub solve_time_us: f64,
    /// Solver iterations.
    pub iterations: u32,
}

/// Distance from the disc's edge within which the disc counts as active, m.
pub const DISC_ACTIVE_TOL: f64 = 1e-6;
/// Sides of the polygon that stands in for an inactive disc.
pub const POLYGON_SIDES: usize = 16;

/// The full variable vector (inputs, then the slacks `δ = max(0, |ω| − ω_th)` when the
/// tilt-rate bound is soft) of the condensed form for a plan of inputs.
pub fn full_solution(form: &Formulation, input: &StepInput, plan: &[f64]) -> Vec<f64> {
    let mut x: Vec<f64> = plan.iter().take(form.n_inputs()).copied().collect();
    x.resize(form.n_inputs(), 0.0);
    if form.soft_tilt_rate {
        let limit = form.tuning.limits.omega();
        let nu = form.n_inputs() / 2;
        for (ax, x0) in input.x0.iter().enumerate() {
            let u = &x[ax * nu..(ax + 1) * nu];
            let states = mca_codegen::condense::simulate_axis(x0, u, form.tuning.dt);
            let slacks: Vec<f64> = states
                .iter()
                .map(|s| (s[4].abs() - limit).max(0.0))
                .collect();
            x.extend(slacks);
        }
    }
    x
}

/// The step's QP with `plan` (inputs only) as its solution.
pub fn record(
    form: &Formulation,
    input: &StepInput,
    plan: &[f64],
    solve_time_us: f64,
    iterations: u32,
) -> QpRecord {
    let qp = form.condensed(input);
    let n = qp.n;
    let x = full_solution(form, input, plan);
    let dense = |row: &[(usize, f64)]| {
        let mut r = vec![0.0; n];
        for &(j, v) in row {
            if let Some(e) = r.get_mut(j) {
                *e += v;
            }
        }
        r
    };
    let dot = |r: &[f64]| r.iter().zip(&x).map(|(a, b)| a * b).sum::<f64>();
    let (mut a, mut l, mut u) = (Vec::new(), Vec::new(), Vec::new());
    let clip = |v: f64| v.clamp(-INFINITE_BOUND, INFINITE_BOUND);
    for (row, e) in &qp.eq {
        a.push(dense(row));
        l.push(*e);
        u.push(*e);
    }
    for b in &qp.boxes {
        a.push(dense(&b.row));
        l.push(clip(b.lo));
        u.push(clip(b.hi));
    }
    for d in &qp.discs {
        let r0 = dense(&d.rows[0]);
        let r1 = dense(&d.rows[1]);
        let p0 = dot(&r0) + d.offset[0];
        let p1 = dot(&r1) + d.offset[1];
        let norm = p0.hypot(p1);
        let mut half_plane = |c: f64, s: f64| {
            a.push(r0.iter().zip(&r1).map(|(x, y)| c * x + s * y).collect());
            l.push(-INFINITE_BOUND);
            u.push(d.radius - c * d.offset[0] - s * d.offset[1]);
        };
        if (norm - d.radius).abs() <= DISC_ACTIVE_TOL && norm > 0.0 {
            half_plane(p0 / norm, p1 / norm);
        } else {
            // Tangent lines at 16 points: the polygon's apothem is the radius, so it holds the disc.
            for i in 0..POLYGON_SIDES {
                let phi = 2.0 * std::f64::consts::PI * i as f64 / POLYGON_SIDES as f64;
                half_plane(phi.cos(), phi.sin());
            }
        }
    }
    let p = qp.p_dense();
    let quad: f64 = p
        .iter()
        .zip(&x)
        .map(|(row, xi)| xi * row.iter().zip(&x).map(|(a, b)| a * b).sum::<f64>())
        .sum();
    let objective = 0.5 * quad + qp.q.iter().zip(&x).map(|(a, b)| a * b).sum::<f64>();
    QpRecord {
        n,
        m: a.len(),
        P: p,
        q: qp.q,
        A: a,
        l,
        u,
        x,
        objective,
        solve_time_us,
        iterations,
    }
}
