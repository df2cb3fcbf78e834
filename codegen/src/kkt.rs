//! The generated solver's data: the step problem split for ADMM, and the KKT factorizations
//! that do not change online.
//!
//! Per axis the condensed QP is `½uᵀP₀u + qᵀu + Σ g(Au + b)` (see `mca_runtime::problem`).
//! P₀ holds the output-tracking and input-weight terms, which are fixed for a tuning,
//! algorithm and horizon; the washout quadratic and the soft tilt-rate penalty act on rows of A
//! and move into ADMM's proximal step. So `K = P₀ + σI + Aᵀ diag(ρ) A` is fixed per ρ level and
//! factored here once. K is the Hessian of an LQ problem over the horizon, so its factorization
//! is a Riccati recursion: per stage a gain and a 2×2 inverse, O(N) numbers, and a solve is
//! one backward and one forward sweep. Both axes have the same P₀ and A, hence one
//! factorization per level.

use crate::formulation::{Algorithm, Formulation};
use crate::model::{Quantity, NU, NX};
use mca_runtime::problem::{
    ChainId, OutputSpec, Problem, RowSpec, Target, WashoutSpec, OUTPUTS, RICCATI_STAGE, ROWS,
};
use mca_runtime::{Chain, GRAVITY};
use nalgebra::DMatrix;

/// How the generator sets the ADMM parameters. Plain data, with documented defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct KktSettings {
    /// Number of ρ levels, spaced by [`Self::level_ratio`] and centred on the balancing
    /// estimate `tr P₀ / tr(Aᵀ D A)`, D = diag(1/bound²). Default 9.
    pub levels: usize,
    /// Ratio between neighbouring ρ levels. Default √10.
    pub level_ratio: f64,
    /// σ relative to the mean diagonal of P₀. Default 1e-6.
    pub sigma_rel: f64,
    /// Row r's ρ scale is `bound_r^(−power)`. Default 2 (every row measured against its
    /// limit).
    pub rho_bound_power: f64,
}

impl Default for KktSettings {
    fn default() -> Self {
        Self {
            levels: 9,
            level_ratio: 10f64.sqrt(),
            sigma_rel: 1e-6,
            rho_bound_power: 2.0,
        }
    }
}

/// The quantities of the rows, in the runtime's row order.
pub const ROW_QUANTITIES: [Quantity; ROWS] = [
    Quantity::Omega,
    Quantity::Theta,
    Quantity::ThetaBrk,
    Quantity::V,
    Quantity::A,
    Quantity::S,
    Quantity::SBrk,
];

/// The data of one generated problem, owned (the runtime's [`Problem`] borrows it).
#[derive(Clone, Debug, PartialEq)]
pub struct ProblemData {
    /// Horizon N.
    pub n: usize,
    /// Sample time, s.
    pub dt: f64,
    /// The rows (bounds, functionals, ρ scaling).
    pub rows: [RowSpec<f64>; ROWS],
    /// The tracked outputs.
    pub outputs: [OutputSpec<f64>; OUTPUTS],
    /// `2 w_j / N`, `2 w_αj / N`.
    pub input_weight: [f64; NU],
    /// Washout parameters (θ_0 in rad).
    pub washout: WashoutSpec<f64>,
    /// `2 / N`.
    pub stage_scale: f64,
    /// w_δ.
    pub w_delta: f64,
    /// σ.
    pub sigma: f64,
    /// ρ levels, ascending.
    pub rho_levels: Vec<f64>,
    /// Relative ρ per stage and row.
    pub rho_scale: Vec<[f64; ROWS]>,
    /// Riccati factorization per level: per stage `K_k` (2×6, row major) then `H_k⁻¹` (2×2).
    pub factors: Vec<f64>,
}

/// Why the data could not be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum KktError {
    /// K was not positive definite at a level (cannot happen for a valid tuning).
    #[error("KKT matrix not positive definite at rho level {0}")]
    NotPositiveDefinite(usize),
    /// A value is NaN or infinite.
    #[error("non-finite value in the generated data ({0})")]
    NonFinite(&'static str),
}

fn split3(c: &[f64; NX]) -> (ChainId, [f64; 3]) {
    if c[3..].iter().all(|&v| v == 0.0) {
        (ChainId::Translation, [c[0], c[1], c[2]])
    } else {
        (ChainId::Tilt, [c[3], c[4], c[5]])
    }
}

/// The constrained rows of `formulation`, in the runtime's row order: each quantity's
/// functional on its chain and its limit (the disc's radius for the braking point).
fn row_specs(formulation: &Formulation) -> [RowSpec<f64>; ROWS] {
    let t = &formulation.tuning;
    let limits = formulation.box_limits();
    let bound_of = |q: Quantity| {
        if q == Quantity::SBrk {
            t.braking.radius
        } else {
            limits
                .iter()
                .find(|(l, _)| *l == q)
                .map(|(_, b)| *b)
                .unwrap_or(f64::INFINITY)
        }
    };
    ROW_QUANTITIES.map(|q| {
        let (chain, c) = split3(&q.functional(t));
        let bound = bound_of(q);
        RowSpec { chain, c, bound }
    })
}

impl ProblemData {
    /// Builds the data of `formulation` (its soft tilt-rate flag is a runtime setting and
    /// does not enter the data).
    pub fn build(formulation: &Formulation, settings: &KktSettings) -> Result<Self, KktError> {
        let t = &formulation.tuning;
        let n = formulation.n;
        let stage_scale = 2.0 / n as f64;
        let rows = row_specs(formulation);
        let fs = formulation.algorithm == Algorithm::FrequencySplitting;
        let w = &t.weights;
        let g = GRAVITY;
        let outputs = [
            OutputSpec {
                c: [0.0, 0.0, 1.0, g, 0.0, 0.0],
                weight: stage_scale * w.w_f,
                target: Target::F,
            },
            OutputSpec {
                c: [0.0, 0.0, 0.0, g, 0.0, 0.0],
                weight: if fs { stage_scale * w.w_g } else { 0.0 },
                target: Target::G,
            },
            OutputSpec {
                c: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
                weight: if fs { stage_scale * w.w_a } else { 0.0 },
                target: Target::A,
            },
        ];
        let input_weight = [stage_scale * w.w_j, stage_scale * w.w_alpha_j];

        // P₀ and AᵀDA (D = diag(1/bound²)) from the prediction maps.
        let dim = NU * n;
        let mut p0 = DMatrix::<f64>::zeros(dim, dim);
        for (o, q) in outputs.iter().zip([Quantity::F, Quantity::G, Quantity::A]) {
            if o.weight != 0.0 {
                let m = &formulation.map(q).m;
                p0 += (m.transpose() * m) * o.weight;
            }
        }
        for k in 0..n {
            for i in 0..NU {
                p0[(NU * k + i, NU * k + i)] += input_weight[i];
            }
        }
        let sigma = settings.sigma_rel * p0.trace() / dim as f64;
        // Rows are measured against their limits: ρ scale 1/bound² (every stage alike),
        // centred on ρ̄ = tr P₀ / tr(Aᵀ D A), which balances the two parts of K.
        let rho_scale = vec![rows.map(|r| r.bound.powf(-settings.rho_bound_power)); n];
        let mut ata = DMatrix::<f64>::zeros(dim, dim);
        for (r, q) in ROW_QUANTITIES.iter().enumerate() {
            let m = &formulation.map(*q).m;
            ata += (m.transpose() * m) * rho_scale[0][r];
        }
        let rho_mid = p0.trace() / ata.trace();
        let half = (settings.levels.max(1) - 1) as f64 / 2.0;
        let rho_levels: Vec<f64> = (0..settings.levels.max(1))
            .map(|i| rho_mid * settings.level_ratio.powf(i as f64 - half))
            .collect();
        // K is the Hessian of an LQ problem (states from x₀ = 0, stage cost Q_k on x_k, R on
        // u_k), so its factorization is the Riccati recursion: per stage the gain K_k and
        // H_k⁻¹ = (R + BᵀP_{k+1}B)⁻¹. O(N) values instead of (2N)²/2, solves in O(N).
        let lq = AdmmLq::new(t.dt, &outputs, input_weight, sigma);
        let mut factors = Vec::with_capacity(rho_levels.len() * n * RICCATI_STAGE);
        for (li, &rho) in rho_levels.iter().enumerate() {
            let stages = lq
                .factor(&rows, rho, &rho_scale)
                .ok_or(KktError::NotPositiveDefinite(li))?;
            factors.extend(stages.into_iter().flatten());
        }
        let wo = &t.washout;
        let data = Self {
            n,
            dt: t.dt,
            rows,
            outputs,
            input_weight,
            washout: WashoutSpec {
                k1: wo.k1,
                k2: wo.k2,
                k3: wo.k3,
                delta: wo.delta,
                s_0: wo.s_0,
                theta_0: wo.theta_0_deg.to_radians(),
            },
            stage_scale,
            w_delta: t.soft_tilt_rate.w_delta,
            sigma,
            rho_levels,
            rho_scale,
            factors,
        };
        if !data
            .factors
            .iter()
            .chain(&data.rho_levels)
            .all(|v| v.is_finite())
        {
            return Err(KktError::NonFinite("factors"));
        }
        Ok(data)
    }

    /// The chain matrices of the runtime model at this sample time.
    pub fn chain(&self) -> Chain {
        Chain::new(self.dt)
    }

    /// The runtime's view of the data.
    pub fn problem(&self) -> Problem<'_, f64> {
        let chain = self.chain();
        Problem {
            n: self.n,
            dt: self.dt,
            chain_a: chain.a,
            chain_b: chain.b,
            rows: self.rows,
            outputs: self.outputs,
            input_weight: self.input_weight,
            washout: self.washout,
            stage_scale: self.stage_scale,
            w_delta: self.w_delta,
            sigma: self.sigma,
            rho_levels: &self.rho_levels,
            rho_scale: &self.rho_scale,
            factors: &self.factors,
        }
    }
}

/// The LQ problem whose Hessian is ADMM's matrix `K = P₀ + σI + Aᵀ diag(ρ) A` (one axis: the
/// chains' A and B, the tracking outputs' state cost, R = input weights + σ).
struct AdmmLq {
    a6: nalgebra::SMatrix<f64, NX, NX>,
    b6: nalgebra::SMatrix<f64, NX, NU>,
    r_mat: nalgebra::SMatrix<f64, NU, NU>,
    q_out: nalgebra::SMatrix<f64, NX, NX>,
}

impl AdmmLq {
    fn new(
        dt: f64,
        outputs: &[OutputSpec<f64>; OUTPUTS],
        input_weight: [f64; NU],
        sigma: f64,
    ) -> Self {
        let chain = Chain::new(dt);
        let mut a6 = nalgebra::SMatrix::<f64, NX, NX>::zeros();
        let mut b6 = nalgebra::SMatrix::<f64, NX, NU>::zeros();
        for c in 0..2 {
            for i in 0..3 {
                for j in 0..3 {
                    a6[(3 * c + i, 3 * c + j)] = chain.a[i][j];
                }
                b6[(3 * c + i, c)] = chain.b[i];
            }
        }
        let r_mat = nalgebra::SMatrix::<f64, NU, NU>::from_diagonal(&nalgebra::Vector2::new(
            input_weight[0] + sigma,
            input_weight[1] + sigma,
        ));
        let mut q_out = nalgebra::SMatrix::<f64, NX, NX>::zeros();
        for o in outputs {
            let c = nalgebra::SVector::<f64, NX>::from_column_slice(&o.c);
            q_out += c * c.transpose() * o.weight;
        }
        Self {
            a6,
            b6,
            r_mat,
            q_out,
        }
    }

    /// The Riccati factorization at penalty level `rho` (row r at stage k weighs
    /// `rho · rho_scale[k][r]`): per stage k = 0..N−1 the gain `K_k` (row major) then
    /// `H_k⁻¹`; none if an `H_k` is not positive definite.
    fn factor(
        &self,
        rows: &[RowSpec<f64>; ROWS],
        rho: f64,
        rho_scale: &[[f64; ROWS]],
    ) -> Option<Vec<[f64; RICCATI_STAGE]>> {
        let (a6, b6) = (&self.a6, &self.b6);
        let n = rho_scale.len();
        // Q of the state x_k (k = 1..N), whose rows sit at index k − 1.
        let q_of = |k: usize| {
            let mut q = self.q_out;
            for (r, spec) in rows.iter().enumerate() {
                let mut c = nalgebra::SVector::<f64, NX>::zeros();
                let o = 3 * spec.chain.index();
                for i in 0..3 {
                    c[o + i] = spec.c[i];
                }
                q += c * c.transpose() * (rho * rho_scale[k - 1][r]);
            }
            q
        };
        let mut stages = vec![[0.0; RICCATI_STAGE]; n];
        let mut pm = q_of(n);
        for k in (0..n).rev() {
            let h = self.r_mat + b6.transpose() * pm * b6;
            let h_inv = h
                .try_inverse()
                .filter(|_| h[(0, 0)] > 0.0 && h.determinant() > 0.0)?;
            let gain = -(h_inv * b6.transpose() * pm * a6);
            let st = &mut stages[k];
            for i in 0..NU {
                for j in 0..NX {
                    st[i * NX + j] = gain[(i, j)];
                }
            }
            st[2 * NX] = h_inv[(0, 0)];
            st[2 * NX + 1] = h_inv[(0, 1)];
            st[2 * NX + 2] = h_inv[(1, 0)];
            st[2 * NX + 3] = h_inv[(1, 1)];
            if k >= 1 {
                let next = q_of(k) + a6.transpose() * pm * (a6 + b6 * gain);
                pm = (next + next.transpose()) * 0.5;
            }
        }
        Some(stages)
    }
}

/// [`ProblemData`] rounded to `f32` (what the emitter writes for a single-precision target),
/// for host runs of the f32 solver.
#[derive(Clone, Debug)]
pub struct ProblemDataF32 {
    base: Problem<'static, f32>,
    rho_levels: Vec<f32>,
    rho_scale: Vec<[f32; ROWS]>,
    factors: Vec<f32>,
}

impl ProblemData {
    /// The data rounded to nearest `f32`.
    pub fn to_f32(&self) -> ProblemDataF32 {
        let p = self.problem();
        let c = |x: f64| x as f32;
        let base = Problem::<'static, f32> {
            n: p.n,
            dt: c(p.dt),
            chain_a: p.chain_a.map(|r| r.map(c)),
            chain_b: p.chain_b.map(c),
            rows: p.rows.map(|r| RowSpec {
                chain: r.chain,
                c: r.c.map(c),
                bound: c(r.bound),
            }),
            outputs: p.outputs.map(|o| OutputSpec {
                c: o.c.map(c),
                weight: c(o.weight),
                target: o.target,
            }),
            input_weight: p.input_weight.map(c),
            washout: WashoutSpec {
                k1: c(p.washout.k1),
                k2: c(p.washout.k2),
                k3: c(p.washout.k3),
                delta: c(p.washout.delta),
                s_0: c(p.washout.s_0),
                theta_0: c(p.washout.theta_0),
            },
            stage_scale: c(p.stage_scale),
            w_delta: c(p.w_delta),
            sigma: c(p.sigma),
            rho_levels: &[],
            rho_scale: &[],
            factors: &[],
        };
        ProblemDataF32 {
            base,
            rho_levels: self.rho_levels.iter().map(|&x| c(x)).collect(),
            rho_scale: self.rho_scale.iter().map(|r| r.map(c)).collect(),
            factors: self.factors.iter().map(|&x| c(x)).collect(),
        }
    }
}

impl ProblemDataF32 {
    /// The runtime's view of the f32 data.
    pub fn problem(&self) -> Problem<'_, f32> {
        Problem {
            rho_levels: &self.rho_levels,
            rho_scale: &self.rho_scale,
            factors: &self.factors,
            ..self.base
        }
    }
}
