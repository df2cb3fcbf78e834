//! The paper's MPC problem for one step, in two equivalent forms.
//!
//! Cost (paper eq. "minimise"), per axis, averaged over the horizon:
//!
//! ```text
//! (1/N) Σ_{k=1..N} [ w_f (f_k − f̂_k)² + w_G (G_k − Ĝ_k)² + w_a (a_k − â_k)²
//!                   + w_s s_k² + w_θ θ_k² + w_j j_{k−1}² + w_αj j_ang,k−1² ]
//! ```
//!
//! The benchmark algorithm keeps only the w_f output term. Constraints at every predicted
//! step k = 1..N: |ω| ≤ ω_th, |θ| ≤ θ_max, |v| ≤ v_max, |a| ≤ a_max, |s| ≤ s_max,
//! |θ_brk| ≤ θ_brk,max per axis, and the disc √(s_brk,long² + s_brk,lat²) ≤ r over both axes.
//!
//! - **condensed**: the variables are the inputs only (4N: per axis `[j_0, j_ang,0, j_1, …]`,
//!   longitudinal first); states are eliminated through [`PredictionMap`]s. Dense.
//! - **sparse**: inputs and states are variables (the inputs first, in the same order, then
//!   `x_1..x_N` per axis), the dynamics are equality rows. Same optimum, sparse KKT system,
//!   much faster for an interior-point method.
//!
//! With the soft tilt-rate bound ([`Formulation::with_soft_tilt_rate`]) both forms append N
//! slack variables δ per axis (longitudinal first): `|ω_k| ≤ ω_th + δ_k`, `δ_k ≥ 0`, and
//! `(1/N) w_δ δ_k²` in the cost.

use crate::condense::PredictionMap;
use crate::model::{Quantity, AXES, NU, NX};
use crate::qp::{BoxRow, ConeQp, DiscRow, Row, INFINITE_BOUND};
use crate::tuning::Tuning;
use crate::washout::{self, WashoutWeights};
use mca_runtime::Chain;
use nalgebra::DMatrix;
use std::collections::HashMap;

/// Which of the paper's two algorithms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Algorithm {
    /// Frequency splitting: tracks f̂, and the high-pass â and low-pass Ĝ parts.
    FrequencySplitting,
    /// The benchmark (state of the art): tracks f̂ only.
    Benchmark,
}

impl Algorithm {
    /// The CLI name: `fs` or `benchmark`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Algorithm::FrequencySplitting => "fs",
            Algorithm::Benchmark => "benchmark",
        }
    }

    /// Parses a CLI name.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "fs" | "frequency-splitting" => Some(Algorithm::FrequencySplitting),
            "benchmark" => Some(Algorithm::Benchmark),
            _ => None,
        }
    }
}

/// References of one axis over the horizon, samples k = 1..N (m/s²).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AxisPreview {
    /// Scaled specific force f̂.
    pub f: Vec<f64>,
    /// High-pass part â (translation).
    pub a: Vec<f64>,
    /// Low-pass part Ĝ (tilt coordination).
    pub g: Vec<f64>,
}

/// What changes from step to step: the measured state and the previewed references.
#[derive(Clone, Debug, PartialEq)]
pub struct StepInput {
    /// Measured state per axis `[s, v, a, θ, ω, α]`, longitudinal first.
    pub x0: [[f64; NX]; AXES],
    /// References per axis.
    pub preview: [AxisPreview; AXES],
}

/// Which reference a tracked output follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Target {
    F,
    A,
    G,
    Zero,
}

/// A weighted squared error term `w (c·x_k − r_k)²`.
#[derive(Clone, Copy, Debug)]
struct Term {
    quantity: Quantity,
    weight: f64,
    target: Target,
}

/// The formulation for one tuning, algorithm and horizon: everything that does not depend
/// on the measured state, built once.
#[derive(Clone, Debug)]
pub struct Formulation {
    /// The tuning it was built from.
    pub tuning: Tuning,
    /// The algorithm.
    pub algorithm: Algorithm,
    /// Horizon N, steps.
    pub n: usize,
    maps: HashMap<Quantity, PredictionMap>,
    /// `M_cᵀ M_c` for every quantity that carries a cost.
    gram: HashMap<Quantity, DMatrix<f64>>,
    /// Whether |ω| ≤ ω_th is soft (slack variables δ after the other variables).
    pub soft_tilt_rate: bool,
}

impl Formulation {
    /// Builds the formulation. `n` must be at least 1.
    pub fn new(tuning: &Tuning, algorithm: Algorithm, n: usize) -> Self {
        let n = n.max(1);
        let quantities = [
            Quantity::S,
            Quantity::V,
            Quantity::A,
            Quantity::Theta,
            Quantity::Omega,
            Quantity::F,
            Quantity::G,
            Quantity::SBrk,
            Quantity::ThetaBrk,
        ];
        let maps: HashMap<_, _> = quantities
            .iter()
            .map(|&q| (q, PredictionMap::new(&q.functional(tuning), n, tuning.dt)))
            .collect();
        let gram = [
            Quantity::F,
            Quantity::G,
            Quantity::A,
            Quantity::S,
            Quantity::Theta,
        ]
        .iter()
        .map(|q| (*q, maps[q].m.transpose() * &maps[q].m))
        .collect();
        Self {
            tuning: tuning.clone(),
            algorithm,
            n,
            maps,
            gram,
            soft_tilt_rate: false,
        }
    }

    /// The same formulation with the tilt-rate bound soft (`true`) or hard.
    pub fn with_soft_tilt_rate(mut self, soft: bool) -> Self {
        self.soft_tilt_rate = soft;
        self
    }

    /// Number of slack variables (N per axis when the tilt-rate bound is soft, else 0).
    pub fn n_slack(&self) -> usize {
        if self.soft_tilt_rate {
            AXES * self.n
        } else {
            0
        }
    }

    /// Index of the first slack variable: after the inputs (condensed form) or after the
    /// inputs and states (sparse form).
    fn slack_base(&self, sparse: bool) -> usize {
        if sparse {
            self.n_inputs() + AXES * NX * self.n
        } else {
            self.n_inputs()
        }
    }

    /// Adds the slack variables δ of axis `ax` (the form's, see [`Self::slack_base`]), their
    /// cost and `δ ≥ 0`, and turns its tilt-rate rows (`rows`, one per k) soft:
    /// `ω_k − δ_k ≤ ω_th`, `ω_k + δ_k ≥ −ω_th`.
    fn soften(&self, qp: &mut ConeQp, sparse: bool, ax: usize, rows: std::ops::Range<usize>) {
        let base = self.slack_base(sparse);
        let inf = INFINITE_BOUND;
        let w = 2.0 * self.tuning.soft_tilt_rate.w_delta / self.n as f64;
        let mut extra = Vec::new();
        for (k, r) in rows.enumerate() {
            let d = base + ax * self.n + k;
            let row = qp.boxes[r].clone();
            let mut upper = row.row.clone();
            upper.push((d, -1.0));
            let mut lower = row.row;
            lower.push((d, 1.0));
            qp.boxes[r] = BoxRow {
                row: upper,
                lo: -inf,
                hi: row.hi,
            };
            extra.push(BoxRow {
                row: lower,
                lo: row.lo,
                hi: inf,
            });
            extra.push(BoxRow {
                row: vec![(d, 1.0)],
                lo: 0.0,
                hi: inf,
            });
            qp.p_upper.push((d, d, w));
        }
        qp.boxes.extend(extra);
    }

    /// Number of decision variables of the condensed form (the inputs of both axes).
    pub fn n_inputs(&self) -> usize {
        AXES * NU * self.n
    }

    /// The prediction map of a quantity (k = 1..N).
    pub fn map(&self, q: Quantity) -> &PredictionMap {
        &self.maps[&q]
    }

    /// The washout weights used at this step for each axis, from the measured state.
    pub fn washout(&self, input: &StepInput) -> [WashoutWeights; AXES] {
        input
            .x0
            .map(|x| washout::weights(x[0], x[3], &self.tuning.washout))
    }

    /// Symmetric box limits per axis: `(quantity, bound)` with `|quantity| ≤ bound`.
    pub fn box_limits(&self) -> [(Quantity, f64); 6] {
        let l = &self.tuning.limits;
        [
            (Quantity::Omega, l.omega()),
            (Quantity::Theta, l.theta()),
            (Quantity::V, l.v),
            (Quantity::A, l.a),
            (Quantity::S, l.s),
            (
                Quantity::ThetaBrk,
                self.tuning.braking.theta_deg.to_radians(),
            ),
        ]
    }

    fn terms(&self, w: WashoutWeights) -> Vec<Term> {
        let tw = &self.tuning.weights;
        let mut terms = vec![Term {
            quantity: Quantity::F,
            weight: tw.w_f,
            target: Target::F,
        }];
        if self.algorithm == Algorithm::FrequencySplitting {
            terms.push(Term {
                quantity: Quantity::G,
                weight: tw.w_g,
                target: Target::G,
            });
            terms.push(Term {
                quantity: Quantity::A,
                weight: tw.w_a,
                target: Target::A,
            });
        }
        terms.push(Term {
            quantity: Quantity::S,
            weight: w.w_s,
            target: Target::Zero,
        });
        terms.push(Term {
            quantity: Quantity::Theta,
            weight: w.w_theta,
            target: Target::Zero,
        });
        terms
    }

    fn reference(&self, p: &AxisPreview, t: Target, k: usize) -> f64 {
        // k is 0-based here (sample k+1); a short preview holds its last value.
        let pick = |v: &Vec<f64>| v.get(k).or(v.last()).copied().unwrap_or(0.0);
        match t {
            Target::F => pick(&p.f),
            Target::A => pick(&p.a),
            Target::G => pick(&p.g),
            Target::Zero => 0.0,
        }
    }

    /// The condensed QP of this step (inputs only).
    pub fn condensed(&self, input: &StepInput) -> ConeQp {
        let n = self.n;
        let nu = NU * n;
        let scale = 1.0 / n as f64;
        let washout = self.washout(input);
        let tw = &self.tuning.weights;
        let nvar = self.slack_base(false) + self.n_slack();
        let mut qp = ConeQp {
            n: nvar,
            q: vec![0.0; nvar],
            ..Default::default()
        };

        for (ax, (x0, prev)) in input.x0.iter().zip(&input.preview).enumerate() {
            let off = ax * nu;
            let x0v = nalgebra::DVector::from_column_slice(x0);
            let mut p = DMatrix::<f64>::zeros(nu, nu);
            for i in 0..n {
                p[(NU * i, NU * i)] += tw.w_j;
                p[(NU * i + 1, NU * i + 1)] += tw.w_alpha_j;
            }
            for term in self.terms(washout[ax]) {
                let map = &self.maps[&term.quantity];
                p += &self.gram[&term.quantity] * term.weight;
                // Residual at U = 0: F x0 − r.
                let mut res = &map.f * &x0v;
                for k in 0..n {
                    res[k] -= self.reference(prev, term.target, k);
                }
                let g = map.m.transpose() * &res;
                for j in 0..nu {
                    qp.q[off + j] += 2.0 * scale * term.weight * g[j];
                }
                qp.constant += scale * term.weight * res.norm_squared();
            }
            for i in 0..nu {
                for j in i..nu {
                    let v = 2.0 * scale * p[(i, j)];
                    if v != 0.0 {
                        qp.p_upper.push((off + i, off + j, v));
                    }
                }
            }
            for (quantity, bound) in self.box_limits() {
                let map = &self.maps[&quantity];
                let free = &map.f * &x0v;
                let first = qp.boxes.len();
                for k in 0..n {
                    qp.boxes.push(BoxRow {
                        row: dense_row(&map.m, k, off),
                        lo: -bound - free[k],
                        hi: bound - free[k],
                    });
                }
                if quantity == Quantity::Omega && self.soft_tilt_rate {
                    self.soften(&mut qp, false, ax, first..first + n);
                }
            }
        }
        let map = &self.maps[&Quantity::SBrk];
        let free: Vec<_> = input
            .x0
            .iter()
            .map(|x0| &map.f * nalgebra::DVector::from_column_slice(x0))
            .collect();
        for k in 0..n {
            qp.discs.push(DiscRow {
                rows: [dense_row(&map.m, k, 0), dense_row(&map.m, k, nu)],
                offset: [free[0][k], free[1][k]],
                radius: self.tuning.braking.radius,
            });
        }
        qp
    }

    /// Index of input `i` (0: j, 1: j_ang) at sample `k` (0-based) of axis `ax`.
    pub fn input_index(&self, ax: usize, k: usize, i: usize) -> usize {
        ax * NU * self.n + NU * k + i
    }

    /// Index in the sparse form of state component `j` of x_{k+1} (k 0-based) of axis `ax`.
    pub fn sparse_state_index(&self, ax: usize, k: usize, j: usize) -> usize {
        self.n_inputs() + ax * NX * self.n + NX * k + j
    }

    /// The sparse QP of this step (inputs and states). Its first [`Self::n_inputs`]
    /// variables are the condensed form's variables, in the same order.
    pub fn sparse(&self, input: &StepInput) -> ConeQp {
        let n = self.n;
        let scale = 1.0 / n as f64;
        let washout = self.washout(input);
        let tw = &self.tuning.weights;
        let chain = Chain::new(self.tuning.dt);
        let nvar = self.slack_base(true) + self.n_slack();
        let mut qp = ConeQp {
            n: nvar,
            q: vec![0.0; nvar],
            ..Default::default()
        };

        for (ax, (x0, prev)) in input.x0.iter().zip(&input.preview).enumerate() {
            for k in 0..n {
                let ju = self.input_index(ax, k, 0);
                qp.p_upper.push((ju, ju, 2.0 * scale * tw.w_j));
                qp.p_upper
                    .push((ju + 1, ju + 1, 2.0 * scale * tw.w_alpha_j));
            }
            // Dynamics: x_{k+1} − A x_k − B u_k = 0, per chain (translation 0..3, tilt 3..6).
            for k in 0..n {
                for (chain_off, input_i) in [(0, 0), (3, 1)] {
                    for r in 0..3 {
                        let mut row: Row =
                            vec![(self.sparse_state_index(ax, k, chain_off + r), 1.0)];
                        row.push((self.input_index(ax, k, input_i), -chain.b[r]));
                        let mut rhs = 0.0;
                        for c in 0..3 {
                            let a = chain.a[r][c];
                            if a == 0.0 {
                                continue;
                            }
                            if k == 0 {
                                rhs += a * x0[chain_off + c];
                            } else {
                                row.push((self.sparse_state_index(ax, k - 1, chain_off + c), -a));
                            }
                        }
                        qp.eq.push((row, rhs));
                    }
                }
            }
            // Stage costs on the predicted states.
            for term in self.terms(washout[ax]) {
                let c = term.quantity.functional(&self.tuning);
                for k in 0..n {
                    let r = self.reference(prev, term.target, k);
                    for i in 0..NX {
                        if c[i] == 0.0 {
                            continue;
                        }
                        let zi = self.sparse_state_index(ax, k, i);
                        qp.q[zi] -= 2.0 * scale * term.weight * r * c[i];
                        for j in i..NX {
                            if c[j] != 0.0 {
                                let zj = self.sparse_state_index(ax, k, j);
                                qp.p_upper
                                    .push((zi, zj, 2.0 * scale * term.weight * c[i] * c[j]));
                            }
                        }
                    }
                    qp.constant += scale * term.weight * r * r;
                }
            }
            for (quantity, bound) in self.box_limits() {
                let c = quantity.functional(&self.tuning);
                let first = qp.boxes.len();
                for k in 0..n {
                    qp.boxes.push(BoxRow {
                        row: self.state_row(&c, ax, k),
                        lo: -bound,
                        hi: bound,
                    });
                }
                if quantity == Quantity::Omega && self.soft_tilt_rate {
                    self.soften(&mut qp, true, ax, first..first + n);
                }
            }
        }
        let c = Quantity::SBrk.functional(&self.tuning);
        for k in 0..n {
            qp.discs.push(DiscRow {
                rows: [self.state_row(&c, 0, k), self.state_row(&c, 1, k)],
                offset: [0.0, 0.0],
                radius: self.tuning.braking.radius,
            });
        }
        qp
    }

    fn state_row(&self, c: &[f64; NX], ax: usize, k: usize) -> Row {
        (0..NX)
            .filter(|&j| c[j] != 0.0)
            .map(|j| (self.sparse_state_index(ax, k, j), c[j]))
            .collect()
    }

    /// The largest slack δ (rad/s) in a solution `z` of the given form (0 when hard).
    pub fn max_slack(&self, z: &[f64], sparse: bool) -> f64 {
        z.iter()
            .skip(self.slack_base(sparse))
            .take(self.n_slack())
            .fold(0.0, |m: f64, v| m.max(*v))
    }

    /// The first move `[j, j_ang]` of each axis from a solution of either form.
    pub fn first_move(&self, z: &[f64]) -> [[f64; NU]; AXES] {
        self.move_at(z, 0)
    }

    /// The move `[j, j_ang]` of each axis at sample `k` (0-based) of a solution's plan; zero
    /// jerk past the horizon.
    pub fn move_at(&self, z: &[f64], k: usize) -> [[f64; NU]; AXES] {
        if k >= self.n {
            return [[0.0; NU]; AXES];
        }
        let at = |ax, i| z.get(self.input_index(ax, k, i)).copied().unwrap_or(0.0);
        [[at(0, 0), at(0, 1)], [at(1, 0), at(1, 1)]]
    }
}

/// Row `k` of `m` as a sparse row with its columns shifted by `off`.
fn dense_row(m: &DMatrix<f64>, k: usize, off: usize) -> Row {
    (0..m.ncols())
        .filter_map(|j| {
            let v = m[(k, j)];
            (v != 0.0).then_some((off + j, v))
        })
        .collect()
}
