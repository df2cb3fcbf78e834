//! The tuning file (`mca.toml`): every weight, limit and setting of the formulation.
//!
//! Each section is a plain struct whose `Default` is the paper's value, so an empty file is
//! the paper's tuning. Unknown keys and out-of-range values are errors that name the key.
//! Angles are given in degrees in the file (as an engineer reads them) and converted to
//! radians by the accessor methods the formulation uses.

mod read;
mod validate;

use serde::Deserialize;
use std::path::PathBuf;

/// Error reading or validating a tuning file.
#[derive(Debug, thiserror::Error)]
pub enum TuningError {
    /// The file could not be read.
    #[error("{path}: cannot read tuning file: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// TOML syntax error or a key/value the schema does not accept.
    #[error("{path}:{line}:{column}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line of the offending text.
        line: usize,
        /// 1-based column of the offending text.
        column: usize,
        /// What is wrong (names the key where TOML can tell).
        message: String,
    },
    /// A value parsed but lies outside its allowed range.
    #[error("{path}: key `{key}` = {value}: {requirement}")]
    OutOfRange {
        /// The file.
        path: PathBuf,
        /// Dotted key, e.g. `weights.w_f`.
        key: String,
        /// The value found.
        value: String,
        /// What the value must satisfy.
        requirement: String,
    },
}

/// The whole tuning: the paper's formulation with its parameters.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Tuning {
    /// Sample time of the MPC and of the simulated plant, s. Default 0.01 (the paper's).
    pub dt: f64,
    /// Deadline of one controller step, µs: a step whose solve takes longer is a deadline
    /// miss, and the generated solver's work budget is derived from it. Default: dt (10 000 µs
    /// at dt = 0.01 s).
    pub deadline_us: Option<f64>,
    /// Prediction horizons (steps) to generate solvers for at build time.
    /// Default `[25, 30, 35, 40, 50, 100, 150]` (the paper's horizon study).
    pub horizons: Vec<usize>,
    /// Cost weights.
    pub weights: Weights,
    /// Adaptive washout weights.
    pub washout: Washout,
    /// Platform limits (hard constraints at every predicted step).
    pub limits: Limits,
    /// Braking constraints (Fang 2012) and the displacement disc.
    pub braking: Braking,
    /// Frequency-splitting filter.
    pub filter: Filter,
    /// Motion scaling.
    pub scaling: Scaling,
    /// Soft tilt-rate constraint (slack on |ω| ≤ ω_th).
    pub soft_tilt_rate: SoftTiltRate,
    /// Settings of the reference (Clarabel) solver.
    pub reference_solver: ReferenceSolver,
    /// Settings of the generated (online ADMM) solver.
    pub generated_solver: GeneratedSolver,
    /// The classical washout filter (`--algorithm classical`), the MPC's comparison.
    pub classical: Classical,
}

impl Default for Tuning {
    fn default() -> Self {
        Self {
            dt: 0.01,
            deadline_us: None,
            horizons: vec![25, 30, 35, 40, 50, 100, 150],
            weights: Weights::default(),
            washout: Washout::default(),
            limits: Limits::default(),
            braking: Braking::default(),
            filter: Filter::default(),
            scaling: Scaling::default(),
            soft_tilt_rate: SoftTiltRate::default(),
            reference_solver: ReferenceSolver::default(),
            generated_solver: GeneratedSolver::default(),
            classical: Classical::default(),
        }
    }
}

/// Cost weights of the paper's objective (its table "Selected values of the simulation
/// parameters"). Each multiplies a squared error in SI units (m/s², m/s³, rad/s³).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Weights {
    /// w_f: total specific force tracking (f − f̂)². Default 5.
    pub w_f: f64,
    /// w_G: tilt-coordination tracking (G − Ĝ)². Default 1. Not used by the benchmark.
    #[serde(rename = "w_G")]
    pub w_g: f64,
    /// w_a: translational acceleration tracking (a − â)². Default 1. Not used by the benchmark.
    pub w_a: f64,
    /// w_j: translational jerk j². Default 1e-2.
    pub w_j: f64,
    /// w_αj: angular jerk j_ang². Default 1e-3.
    pub w_alpha_j: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Self {
            w_f: 5.0,
            w_g: 1.0,
            w_a: 1.0,
            w_j: 1e-2,
            w_alpha_j: 1e-3,
        }
    }
}

/// Adaptive washout (paper, section "Washout"):
/// `w_s = k1 / (k2 (|s| − s_0)² + Δ)`, `w_θ = k3 / (k2 (|θ| − θ_0)² + Δ)`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Washout {
    /// k1, numerator of w_s. Default 1.
    pub k1: f64,
    /// k2, shape of both weights (1/m² for s, 1/rad² for θ). Default 50.
    pub k2: f64,
    /// k3, numerator of w_θ. Default 0.1.
    pub k3: f64,
    /// Δ, keeps the weights finite at the limit. Default 0.01.
    pub delta: f64,
    /// s_0, displacement where w_s peaks, m. Default 0.5.
    pub s_0: f64,
    /// θ_0, tilt where w_θ peaks, degrees. Default 30.
    pub theta_0_deg: f64,
}

impl Default for Washout {
    fn default() -> Self {
        Self {
            k1: 1.0,
            k2: 50.0,
            k3: 0.1,
            delta: 0.01,
            s_0: 0.5,
            theta_0_deg: 30.0,
        }
    }
}

/// Platform limits, symmetric (±), applied to every predicted state.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Limits {
    /// Tilt rate ω_th, degrees/s (rotation perception threshold). Default 3.
    pub omega_deg_s: f64,
    /// Tilt θ, degrees. Default 30.
    pub theta_deg: f64,
    /// Velocity v, m/s. Default 7.2.
    pub v: f64,
    /// Acceleration a, m/s². Default 9.81.
    pub a: f64,
    /// Displacement s, m. Default 0.5.
    pub s: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            omega_deg_s: 3.0,
            theta_deg: 30.0,
            v: 7.2,
            a: 9.81,
            s: 0.5,
        }
    }
}

impl Limits {
    /// ω_th in rad/s.
    pub fn omega(&self) -> f64 {
        self.omega_deg_s.to_radians()
    }
    /// θ limit in rad.
    pub fn theta(&self) -> f64 {
        self.theta_deg.to_radians()
    }
}

/// Braking constraints: `s_brk = s + c_v v T_s + ½ c_u a T_s²` inside a disc over both axes,
/// `θ_brk = θ + c_ω ω T_θ + ½ c_u α T_θ²` within ±θ_brk.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Braking {
    /// c_v, velocity factor. Default 1.
    pub c_v: f64,
    /// c_ω, tilt-rate factor. Default 1.
    pub c_omega: f64,
    /// c_u, acceleration factor. Default 0.45.
    pub c_u: f64,
    /// T_s, translational braking time, s. Default 2.5.
    pub t_s: f64,
    /// T_θ, tilt braking time, s. Default 0.5.
    pub t_theta: f64,
    /// Radius of the disc √(s_brk,long² + s_brk,lat²) ≤ r, m. Default 0.5.
    pub radius: f64,
    /// Limit on |θ_brk|, degrees. Default 30.
    pub theta_deg: f64,
}

impl Default for Braking {
    fn default() -> Self {
        Self {
            c_v: 1.0,
            c_omega: 1.0,
            c_u: 0.45,
            t_s: 2.5,
            t_theta: 0.5,
            radius: 0.5,
            theta_deg: 30.0,
        }
    }
}

/// Complementary frequency-splitting filter.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Filter {
    /// Cut-off frequency f_c, Hz: the low-pass (tilt) part is −3 dB here. Default 0.5.
    pub cutoff_hz: f64,
    /// Order of the Butterworth low-pass (1 to 8). Default 1, the only order at which the
    /// exact complement (the high-pass part) is −3 dB at f_c as well.
    pub order: usize,
    /// Zero-phase (forward-backward) filtering instead of causal; allowed because the drive is
    /// known in advance. Default false.
    pub zero_phase: bool,
}

impl Default for Filter {
    fn default() -> Self {
        Self {
            cutoff_hz: 0.5,
            order: 1,
            zero_phase: false,
        }
    }
}

/// Motion scaling f̂ = k·a_veh.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Scaling {
    /// k, overriding each scenario's own default when set (the CLI's `--scale` overrides this).
    pub k: Option<f64>,
    /// Without a known drive (`--preview none`) the scale follows the running maxima of
    /// |a_veh| and |ȧ_veh|; this floor on the first keeps k finite before the car moves,
    /// m/s². Default 1 (k ≤ g sin 30° / 1 = 4.9).
    pub running_floor_f: f64,
    /// The floor on the running maximum of |ȧ_veh| (of its low-pass part, see the app's
    /// `preview` module), m/s³. Default 1 (k ≤ 0.44 at 3 °/s).
    pub running_floor_df: f64,
}

impl Default for Scaling {
    fn default() -> Self {
        Self {
            k: None,
            running_floor_f: 1.0,
            running_floor_df: 1.0,
        }
    }
}

/// When the tilt-rate bound is soft.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum SoftMode {
    /// Soft with the emulator plant, hard with the model plant (the paper's choice).
    #[default]
    Auto,
    /// Always soft.
    On,
    /// Always hard.
    Off,
}

/// Soft tilt-rate constraint (paper, section "Emulator simulation"): `|ω_k| ≤ ω_th + δ_k`,
/// `δ_k ≥ 0`, with `w_δ δ_k²` added to the averaged cost.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SoftTiltRate {
    /// `auto` (soft with the emulator only), `on` or `off`. Default `auto`.
    pub mode: SoftMode,
    /// w_δ, weight on δ², per (rad/s)². Default 1e5 (the paper's).
    pub w_delta: f64,
}

impl Default for SoftTiltRate {
    fn default() -> Self {
        Self {
            mode: SoftMode::Auto,
            w_delta: 1e5,
        }
    }
}

/// Settings of the reference solver (Clarabel's interior-point method).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ReferenceSolver {
    /// Absolute duality-gap and feasibility tolerance. Default 1e-8 (Clarabel's own).
    pub eps: f64,
    /// Iteration cap. Default 200 (Clarabel's own, and the paper's ACADO cap).
    pub max_iter: u32,
    /// Solve the sparse form (states as variables, dynamics as equalities) rather than the
    /// condensed one. Same optimum, about 10× faster for an interior-point method. Default true.
    pub sparse: bool,
}

impl Default for ReferenceSolver {
    fn default() -> Self {
        Self {
            eps: 1e-8,
            max_iter: 200,
            sparse: true,
        }
    }
}

/// How the generated solver solves a step (the runtime's `mca_runtime::Mode`).
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum SolverMode {
    /// Candidates (the shifted working set, the explicit table's), the exact active-set
    /// refinement, ADMM as the fallback.
    #[default]
    Hybrid,
    /// ADMM from its own shifted iterate, its working set refined exactly where `polish`.
    Admm,
}

/// When the hybrid consults the explicit table (the runtime's `mca_runtime::TableUse`).
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum TableMode {
    /// Never (the runtime's default: measured to cost more solves than it saves, README).
    #[default]
    Never,
    /// On cold steps: the first, after a reset or a fault.
    Cold,
    /// On cold steps and on warm ones whose shifted working set is not optimal.
    Always,
}

/// Settings of the generated (online) solver. The defaults are the runtime's
/// (`mca_runtime::Settings::default()` and its ADMM settings), read from there.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct GeneratedSolver {
    /// `hybrid` (candidates, exact refinement, ADMM fallback) or `admm`. Default `hybrid`.
    pub mode: SolverMode,
    /// Plan solves of one exact refinement at most (primal-dual, then dual steps). Default 40.
    pub rounds: u32,
    /// When the explicit table is consulted: `never`, `cold` or `always`. Default `never`.
    pub table: TableMode,
    /// ADMM's primal tolerance: how far a predicted quantity may lie outside its limit, in
    /// the quantity's unit (rad/s, rad, m/s, m/s², m). Default 5e-6.
    pub eps_prim: f64,
    /// ADMM's absolute dual tolerance. Default 1e-8.
    pub eps_dual_abs: f64,
    /// ADMM's relative dual tolerance. Default 3e-5.
    pub eps_dual_rel: f64,
    /// ADMM's hard iteration cap per step. Default 2000.
    pub max_iter: u32,
    /// ADMM's residual check (and ρ adaptation) interval, iterations. Default 5.
    pub check_every: u32,
    /// ADMM's over-relaxation α, in (0, 2). Default 1.6.
    pub alpha: f64,
    /// Refine ADMM's working set exactly (at ADMM iterations 1, 2, 4, …, 32 and at its
    /// convergence), in the hybrid's fallback and in mode `admm`. Default true.
    pub polish: bool,
    /// Share of the step deadline the solver's work budget may use. Default 0.8.
    pub budget_share: f64,
    /// The target's speed in work units per µs (a unit is one stage of a one-axis Riccati
    /// factorization, `mca_runtime::solver::budget`); set it at or below the least
    /// units/µs `mca bench` reports on the target. Default 2.5, below the least the project's
    /// 2-core x86-64 machine measures (README, "Speed and the worst case"), so that with the
    /// default share a step at the budget ends within the deadline there.
    pub units_per_us: f64,
}

impl Default for GeneratedSolver {
    fn default() -> Self {
        let s = mca_runtime::Settings::<f64>::default();
        Self {
            mode: SolverMode::Hybrid,
            rounds: s.rounds,
            table: match s.table {
                mca_runtime::TableUse::Never => TableMode::Never,
                mca_runtime::TableUse::ColdSteps => TableMode::Cold,
                mca_runtime::TableUse::Always => TableMode::Always,
            },
            eps_prim: s.admm.eps_prim,
            eps_dual_abs: s.admm.eps_dual_abs,
            eps_dual_rel: s.admm.eps_dual_rel,
            max_iter: s.admm.max_iter,
            check_every: s.admm.check_every,
            alpha: s.admm.alpha,
            polish: s.refine_admm,
            budget_share: 0.8,
            units_per_us: 2.5,
        }
    }
}

impl GeneratedSolver {
    /// The runtime's settings this table asks for: the work budget from a step deadline of
    /// `deadline_us`, the hard tilt-rate bound (a run sets `soft_tilt_rate` itself), the
    /// runtime's defaults for what the table does not hold (the KKT and elimination
    /// tolerances, which follow the float type).
    pub fn settings(&self, deadline_us: f64) -> mca_runtime::Settings<f64> {
        let defaults = mca_runtime::Settings::<f64>::default();
        mca_runtime::Settings {
            mode: match self.mode {
                SolverMode::Hybrid => mca_runtime::Mode::Hybrid,
                SolverMode::Admm => mca_runtime::Mode::Admm,
            },
            rounds: self.rounds,
            table: match self.table {
                TableMode::Never => mca_runtime::TableUse::Never,
                TableMode::Cold => mca_runtime::TableUse::ColdSteps,
                TableMode::Always => mca_runtime::TableUse::Always,
            },
            work_budget: self.work_budget(deadline_us),
            admm: mca_runtime::solver::admm::AdmmSettings {
                eps_prim: self.eps_prim,
                eps_dual_abs: self.eps_dual_abs,
                eps_dual_rel: self.eps_dual_rel,
                max_iter: self.max_iter,
                check_every: self.check_every,
                alpha: self.alpha,
                adapt_rho: true,
            },
            refine_admm: self.polish,
            ..defaults
        }
    }

    /// The work budget per step for a deadline of `deadline_us`, in work units.
    pub fn work_budget(&self, deadline_us: f64) -> u32 {
        let units = deadline_us * self.budget_share * self.units_per_us;
        if units >= u32::MAX as f64 {
            u32::MAX
        } else {
            units.max(0.0) as u32
        }
    }
}

/// The classical washout filter of Reid and Nahon, per axis (surge with pitch, sway with
/// roll): translation is the third-order high-pass
/// `k_t s³ / ((s² + 2ζ_hp ω_hp s + ω_hp²)(s + ω_b))` of the scaled reference f̂, tilt
/// coordination `θ = asin(LP(f̂)/g)` through `ω_lp² / (s² + 2ζ_lp ω_lp s + ω_lp²)`, limited to
/// the tilt and tilt-rate limits. The defaults were chosen by the procedure of the app's
/// `classical` module (README, "Classical washout") and keep the paper's three scenarios
/// inside the workspace.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Classical {
    /// k_t, gain of the translational channel on f̂. Default 0.3.
    pub gain: f64,
    /// ω_hp, natural frequency of the second-order high-pass, rad/s. Default 0.75.
    pub hp_omega: f64,
    /// ζ_hp, its damping ratio. Default 1.
    pub hp_zeta: f64,
    /// ω_b, break frequency of the first-order high-pass (the third order, which brings the
    /// position back), rad/s. Default 0.1875 (ω_hp/4).
    pub hp_omega_b: f64,
    /// ω_lp, natural frequency of the tilt-coordination low-pass, rad/s. Default π (0.5 Hz,
    /// the frequency split's cut-off).
    pub lp_omega: f64,
    /// ζ_lp, its damping ratio. Default 1.
    pub lp_zeta: f64,
    /// The pole of the state feedback by which the platform follows the filters' motion,
    /// rad/s (a triple pole at −ω_track per chain). Default 10.
    pub track_omega: f64,
}

impl Default for Classical {
    fn default() -> Self {
        Self {
            gain: 0.3,
            hp_omega: 0.75,
            hp_zeta: 1.0,
            hp_omega_b: 0.1875,
            lp_omega: std::f64::consts::PI,
            lp_zeta: 1.0,
            track_omega: 10.0,
        }
    }
}

impl Tuning {
    /// The step deadline in µs (`deadline_us`, else dt).
    pub fn deadline_us(&self) -> f64 {
        self.deadline_us.unwrap_or(self.dt * 1e6)
    }

    /// A stable 64-bit hash of what an explicit table depends on: the problem (dt, weights,
    /// washout, limits, braking, the slack weight) and the references of its training drives
    /// (the filter). Solver settings, scaling and the horizon list do not enter it.
    pub fn problem_hash(&self) -> u64 {
        let text = format!(
            "{:?}{:?}{:?}{:?}{:?}{:?}{:?}",
            self.dt,
            self.weights,
            self.washout,
            self.limits,
            self.braking,
            self.soft_tilt_rate.w_delta,
            self.filter
        );
        fnv1a(&text)
    }

    /// A stable 64-bit hash of every setting (FNV-1a over the settings' debug form): names the
    /// tuning in generated code and table files, so stale output can be recognised.
    pub fn hash(&self) -> u64 {
        fnv1a(&format!("{self:?}"))
    }
}

/// FNV-1a over the bytes of `text`.
fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[cfg(test)]
mod tests;
