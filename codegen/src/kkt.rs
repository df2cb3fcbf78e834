//! The generated solver's KKT factorizations: ADMM's parameters and the factors of its matrix,
//! which do not change online.
//!
//! Per axis the condensed QP is `½uᵀP₀u + qᵀu + Σ g(Au + b)` (see `mca_runtime::problem`).
//! P₀ holds the output-tracking and input-weight terms, which are fixed for a tuning,
//! algorithm and horizon; the washout quadratic and the soft tilt-rate penalty act on rows of A
//! and move into ADMM's proximal step. So `K = P₀ + σI + Aᵀ diag(ρ) A` is fixed per ρ level and
//! factored here once. K is the Hessian of an LQ problem over the horizon, so its factorization
//! is a Riccati recursion: per stage a gain and a 2×2 inverse, O(N) numbers, and a solve is
//! one backward and one forward sweep. Both axes have the same P₀ and A, hence one
//! factorization per level.

use crate::formulation::Formulation;
use crate::model::{Quantity, NU, NX, ROW_QUANTITIES};
use mca_runtime::problem::{Problem, RowSpec, RICCATI_STAGE, ROWS};
use nalgebra::{DMatrix, SMatrix, SVector};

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

/// ADMM's parameters for one problem and the factorization of its matrix at every ρ level:
/// the slices of the runtime's [`Problem`], and σ.
#[derive(Clone, Debug, PartialEq)]
pub struct KktFactors {
    /// ADMM's proximal weight σ on the inputs.
    pub sigma: f64,
    /// ρ levels, ascending.
    pub rho_levels: Vec<f64>,
    /// Relative ρ per stage and row.
    pub rho_scale: Vec<[f64; ROWS]>,
    /// Riccati factorization per level: per stage `K_k` (2×6, row major) then `H_k⁻¹` (2×2).
    pub factors: Vec<f64>,
}

impl KktFactors {
    /// σ, the ρ levels and the factorizations for `problem`, whose rows, outputs and input
    /// weights are those of `formulation` (its slices and σ are not read).
    pub fn build(
        formulation: &Formulation,
        problem: &Problem<'_, f64>,
        settings: &KktSettings,
    ) -> Result<Self, KktError> {
        let n = formulation.n;
        // P₀ and AᵀDA (D = diag(1/bound²)) from the prediction maps.
        let dim = NU * n;
        let mut p0 = DMatrix::<f64>::zeros(dim, dim);
        for (o, q) in problem
            .outputs
            .iter()
            .zip([Quantity::F, Quantity::G, Quantity::A])
        {
            if o.weight != 0.0 {
                let m = &formulation.map(q).m;
                p0 += (m.transpose() * m) * o.weight;
            }
        }
        for k in 0..n {
            for i in 0..NU {
                p0[(NU * k + i, NU * k + i)] += problem.input_weight[i];
            }
        }
        let sigma = settings.sigma_rel * p0.trace() / dim as f64;
        // Rows are measured against their limits: ρ scale 1/bound² (every stage alike),
        // centred on ρ̄ = tr P₀ / tr(Aᵀ D A), which balances the two parts of K.
        let rho_scale = vec![
            problem
                .rows
                .map(|r| r.bound.powf(-settings.rho_bound_power));
            n
        ];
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
        let lq = AdmmLq::new(problem, sigma);
        let mut factors = Vec::with_capacity(rho_levels.len() * n * RICCATI_STAGE);
        for (li, &rho) in rho_levels.iter().enumerate() {
            let stages = lq
                .factor(&problem.rows, rho, &rho_scale)
                .ok_or(KktError::NotPositiveDefinite(li))?;
            factors.extend(stages.into_iter().flatten());
        }
        if !factors.iter().chain(&rho_levels).all(|v| v.is_finite()) {
            return Err(KktError::NonFinite("factors"));
        }
        Ok(Self {
            sigma,
            rho_levels,
            rho_scale,
            factors,
        })
    }
}

/// The LQ problem whose Hessian is ADMM's matrix `K = P₀ + σI + Aᵀ diag(ρ) A` (one axis: the
/// chains' A and B, the tracking outputs' state cost, R = input weights + σ).
struct AdmmLq {
    a6: SMatrix<f64, NX, NX>,
    b6: SMatrix<f64, NX, NU>,
    r_mat: SMatrix<f64, NU, NU>,
    q_out: SMatrix<f64, NX, NX>,
}

impl AdmmLq {
    fn new(problem: &Problem<'_, f64>, sigma: f64) -> Self {
        let input_weight = problem.input_weight;
        let mut a6 = SMatrix::<f64, NX, NX>::zeros();
        let mut b6 = SMatrix::<f64, NX, NU>::zeros();
        for c in 0..2 {
            for i in 0..3 {
                for j in 0..3 {
                    a6[(3 * c + i, 3 * c + j)] = problem.chain_a[i][j];
                }
                b6[(3 * c + i, c)] = problem.chain_b[i];
            }
        }
        let r_mat = SMatrix::<f64, NU, NU>::from_diagonal(&nalgebra::Vector2::new(
            input_weight[0] + sigma,
            input_weight[1] + sigma,
        ));
        let mut q_out = SMatrix::<f64, NX, NX>::zeros();
        for o in &problem.outputs {
            let c = SVector::<f64, NX>::from_column_slice(&o.c);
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
                let mut c = SVector::<f64, NX>::zeros();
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
