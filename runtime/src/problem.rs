//! The data of one generated problem: everything about a step's QP that does not depend on
//! the measured state or the references, for one tuning, algorithm and horizon N.
//!
//! The generator (`mca-codegen`) fills this in offline and emits it as a `static`; the
//! solvers only read it. Per axis the QP is, in the inputs `u_k = [j_k, j_ang,k]`,
//!
//! ```text
//! minimise   ½ uᵀP₀u + qᵀu  +  Σ_rows g_r(y_r)          y = (row values) = A u + b
//! ```
//!
//! where P₀ holds the output-tracking and input-weight terms (fixed), q the references and
//! the free response (per step), and every row function g_r is cheap to minimise alone: a box
//! indicator, the washout quadratic on s and θ (weights change every step, so they live here
//! and not in P₀), the soft tilt-rate penalty, or the braking disc shared by both axes.

use crate::real::Real;

/// Number of states per axis: `[s, v, a, θ, ω, α]`.
pub const NX: usize = 6;
/// Number of inputs per axis: `[j, j_ang]`.
pub const NU: usize = 2;
/// Number of axes (longitudinal, lateral).
pub const AXES: usize = 2;
/// Number of constrained quantities per axis and stage (the rows, in [`Row`] order).
pub const ROWS: usize = 7;
/// Number of tracked outputs per axis (f, G, a).
pub const OUTPUTS: usize = 3;

/// The constrained quantities of one axis at one stage, in the order of the row arrays.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(usize)]
pub enum Row {
    /// Tilt rate ω, rad/s (hard, or soft with the slack weight w_δ).
    Omega = 0,
    /// Tilt θ, rad (box and the washout weight w_θ).
    Theta = 1,
    /// Braking tilt θ_brk, rad (box).
    ThetaBrk = 2,
    /// Velocity v, m/s (box).
    V = 3,
    /// Acceleration a, m/s² (box).
    A = 4,
    /// Displacement s, m (box and the washout weight w_s).
    S = 5,
    /// Braking displacement s_brk, m (the disc over both axes).
    SBrk = 6,
}

/// Which triple integrator of an axis a row reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChainId {
    /// Translation `[s, v, a]`, driven by j.
    Translation,
    /// Tilt `[θ, ω, α]`, driven by j_ang.
    Tilt,
}

impl ChainId {
    /// Offset of the chain in the axis state and index of its input.
    pub const fn index(self) -> usize {
        match self {
            ChainId::Translation => 0,
            ChainId::Tilt => 1,
        }
    }
}

/// One constrained quantity: `c·x_chain`, bounded by `±bound`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RowSpec<T> {
    /// The chain it reads.
    pub chain: ChainId,
    /// Functional over the chain's `[position, velocity, acceleration]`.
    pub c: [T; 3],
    /// Symmetric bound (for [`Row::SBrk`]: the disc radius), in the row's unit.
    pub bound: T,
}

/// Which reference an output follows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// The scaled specific force f̂.
    F,
    /// The high-pass part â.
    A,
    /// The low-pass part Ĝ.
    G,
}

/// A tracked output `w (c·x_k − r_k)²` with its weight already multiplied by 2/N.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputSpec<T> {
    /// Functional over the axis state `[s, v, a, θ, ω, α]`.
    pub c: [T; NX],
    /// `2 w / N` (0 for terms the algorithm leaves out).
    pub weight: T,
    /// The reference followed.
    pub target: Target,
}

/// Washout parameters (paper, "Washout"): `w_s = k1 / (k2 (|s| − s_0)² + Δ)`,
/// `w_θ = k3 / (k2 (|θ| − θ_0)² + Δ)`, evaluated from the measured state once per step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WashoutSpec<T> {
    /// k1, per m².
    pub k1: T,
    /// k2, per m² (or per rad²).
    pub k2: T,
    /// k3, per rad².
    pub k3: T,
    /// Δ, dimensionless.
    pub delta: T,
    /// s_0, m.
    pub s_0: T,
    /// θ_0, rad.
    pub theta_0: T,
}

impl<T: Real> WashoutSpec<T> {
    /// `(w_s, w_θ)` for displacement `s` (m) and tilt `theta` (rad).
    pub fn weights(&self, s: T, theta: T) -> (T, T) {
        let ds = s.abs() - self.s_0;
        let dt = theta.abs() - self.theta_0;
        (
            self.k1 / (self.k2 * ds * ds + self.delta),
            self.k3 / (self.k2 * dt * dt + self.delta),
        )
    }
}

/// One generated problem. All slices are `'static` in generated code.
#[derive(Clone, Copy, Debug)]
pub struct Problem<'a, T> {
    /// Horizon N, steps.
    pub n: usize,
    /// Sample time, s.
    pub dt: T,
    /// Chain transition matrix A (row major), the exact zero-order-hold triple integrator:
    /// unit upper triangular, which the solver's kernels rely on.
    pub chain_a: [[T; 3]; 3],
    /// Chain input vector B.
    pub chain_b: [T; 3],
    /// The constrained quantities, in [`Row`] order.
    pub rows: [RowSpec<T>; ROWS],
    /// The tracked outputs f, G, a.
    pub outputs: [OutputSpec<T>; OUTPUTS],
    /// `2 w_j / N` and `2 w_αj / N`: the input weights.
    pub input_weight: [T; NU],
    /// Washout parameters.
    pub washout: WashoutSpec<T>,
    /// `2 / N`: the factor of every per-stage cost term in ½-form.
    pub stage_scale: T,
    /// Slack weight w_δ of the soft tilt-rate bound (the tuning's value).
    pub w_delta: T,
    /// ADMM proximal weight σ on the inputs.
    pub sigma: T,
    /// The ADMM penalty levels ρ̄ (ascending); row r at stage k uses `ρ̄ · rho_scale[k][r]`.
    pub rho_levels: &'a [T],
    /// Relative penalty of every row and stage (N entries). The generator uses `1/bound²`,
    /// which measures every row against its limit (so one ρ̄ suits rows of every unit);
    /// the layout allows stage-dependent scaling.
    pub rho_scale: &'a [[T; ROWS]],
    /// Per level, the Riccati factorization of `K = P₀ + σI + Aᵀ diag(ρ) A` (the same for both
    /// axes): for every stage k = 0..N−1, [`RICCATI_STAGE`] values, the feedback gain
    /// `K_k` (2×6, row major) then `H_k⁻¹ = (R + BᵀP_{k+1}B)⁻¹` (2×2, row major).
    pub factors: &'a [T],
}

/// Why a problem's data cannot be used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProblemError {
    /// The problem's horizon differs from the solver's.
    Horizon {
        /// The problem's N.
        problem: usize,
        /// The solver's N.
        solver: usize,
    },
    /// No ρ level.
    NoRhoLevel,
    /// `rho_scale` does not hold N positive rows.
    RhoScale,
    /// Row `i` reads the other chain than the layout of [`Row`] says.
    RowLayout(usize),
    /// `factors` has the wrong length for the levels and horizon.
    FactorLength {
        /// Expected number of values.
        expected: usize,
        /// Found.
        found: usize,
    },
    /// An explicit table's slices do not fit each other or the horizon.
    Table,
    /// `chain_a` is not unit upper triangular (ones on the diagonal, zeros below).
    ChainShape,
}

impl core::fmt::Display for ProblemError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ProblemError::Horizon { problem, solver } => {
                write!(f, "problem has horizon {problem}, solver {solver}")
            }
            ProblemError::NoRhoLevel => write!(f, "problem has no rho level"),
            ProblemError::RhoScale => write!(f, "rho_scale must hold N positive rows"),
            ProblemError::RowLayout(i) => write!(f, "row {i} reads the wrong chain"),
            ProblemError::FactorLength { expected, found } => {
                write!(f, "factors hold {found} values, expected {expected}")
            }
            ProblemError::Table => write!(f, "the explicit table does not fit the problem"),
            ProblemError::ChainShape => {
                write!(
                    f,
                    "chain_a is not unit upper triangular (a triple integrator)"
                )
            }
        }
    }
}

impl core::error::Error for ProblemError {}

/// Values per stage of the Riccati factorization: `K_k` (2×6) and `H_k⁻¹` (2×2).
pub const RICCATI_STAGE: usize = NU * NX + NU * NU;

impl<T: Real> Problem<'_, T> {
    /// Checks the slices against horizon `n`.
    pub fn check(&self, n: usize) -> Result<(), ProblemError> {
        if self.n != n {
            return Err(ProblemError::Horizon {
                problem: self.n,
                solver: n,
            });
        }
        let a = &self.chain_a;
        let unit = (0..3).all(|i| a[i][i] == T::ONE && (0..i).all(|j| a[i][j] == T::ZERO));
        if !unit {
            return Err(ProblemError::ChainShape);
        }
        let tilt = [Row::Omega, Row::Theta, Row::ThetaBrk];
        for (i, spec) in self.rows.iter().enumerate() {
            let expected = if tilt.iter().any(|r| *r as usize == i) {
                ChainId::Tilt
            } else {
                ChainId::Translation
            };
            if spec.chain != expected {
                return Err(ProblemError::RowLayout(i));
            }
        }
        if self.rho_levels.is_empty() {
            return Err(ProblemError::NoRhoLevel);
        }
        if self.rho_scale.len() != n || !self.rho_scale.iter().flatten().all(|&v| v > T::ZERO) {
            return Err(ProblemError::RhoScale);
        }
        let expected = self.rho_levels.len() * n * RICCATI_STAGE;
        if self.factors.len() != expected {
            return Err(ProblemError::FactorLength {
                expected,
                found: self.factors.len(),
            });
        }
        Ok(())
    }

    /// The factorization of level `level`, if it exists.
    pub fn factor(&self, level: usize) -> Option<&[T]> {
        let len = self.n * RICCATI_STAGE;
        self.factors.get(level * len..(level + 1) * len)
    }
}

/// What to do with a generated problem of horizon N: the generated code's `with_horizon`
/// calls it with the module's N, its problem and its explicit table, so that a caller can
/// build a solver of a horizon chosen at run time without the generated code naming it.
pub trait WithHorizon<T> {
    /// What the visit returns.
    type Output;
    /// Called with the generated module's horizon, problem and table (if any).
    fn visit<const N: usize>(
        self,
        problem: Problem<'static, T>,
        table: Option<crate::table::Table<'static, T>>,
    ) -> Self::Output;
}
