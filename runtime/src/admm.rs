//! ADMM on the condensed step problem, with the KKT factorization computed offline.
//!
//! The splitting is OSQP's (Stellato et al. 2020) on `y = A u + b`:
//!
//! ```text
//! ũ      = K⁻¹ (σ u − q + Aᵀ(ρ∘(z − b) − λ))        K = P₀ + σI + Aᵀ diag(ρ) A, factored offline
//! ỹ      = A ũ + b                                    (comes out of the same sweep)
//! u      ← α ũ + (1 − α) u                            over-relaxation
//! z      ← prox_{g/ρ}(α ỹ + (1 − α) z + λ/ρ)          per row, closed form
//! λ      ← λ + ρ∘(α ỹ + (1 − α) z_old − z)
//! ```
//!
//! K is the Hessian of an LQ problem over the horizon, so `K⁻¹·` is a backward and a forward
//! Riccati sweep with gains the generator computed ([`crate::riccati`]), O(N) per iteration,
//! and the forward sweep produces the predicted states, hence `A ũ + b`, at no extra cost.
//!
//! What changes every step stays out of K, so nothing is factored online:
//!
//! - the references and the measured state enter q and b only (a simulation and an adjoint
//!   sweep, O(N), once per step);
//! - the **adaptive washout** weights w_s, w_θ multiply s² and θ², which are rows of A. Their
//!   quadratic lives in the row functions g, whose proximal step is still closed form
//!   (`y = clamp(ρv / (ρ + w))`), so K, which holds P₀ without them, never changes;
//! - the **soft tilt-rate bound** `w_δ max(0, |ω| − ω_th)²` (the slack eliminated) is a row
//!   function too;
//! - the **braking disc** is the exact Euclidean projection of `(s_brk,long, s_brk,lat)` at each
//!   stage (both rows carry the same ρ), so the solver handles the true cone, not a polygon.
//!
//! ρ adapts between the precomputed levels by OSQP's residual-balancing rule; switching a
//! level switches the factorization, never refactors. Warm start: the previous step's inputs,
//! row values and duals shifted by one stage. Termination: primal residual (in the rows' own
//! units) and dual residual against [`Settings`], checked every `check_every` iterations.
//!
//! Polish (module `polish`, cargo feature `polish`; on by default in f64): the problem is
//! solved exactly on the limits the iterate holds, the braking disc as its supporting
//! half-plane where it is held, with working-set steps when a multiplier has the wrong sign
//! or a dropped limit is crossed; the step ends there if that point verifies as optimal.
//! At ADMM iterations 1, 2, 4, …, 32 and at ADMM's convergence: warm-started, one iteration
//! puts the iterate on the right active set on most steps. Not with the soft tilt-rate bound.

#[cfg(feature = "polish")]
use crate::polish::{Iterate, Polish};
use crate::predict::{adjoint, adjoint_rows, dot3, rows_of, simulate, TILT_ROWS, TRANSLATION_ROWS};
use crate::problem::{Problem, ProblemError, Row, Target, AXES, NU, NX, ROWS};
use crate::real::Real;
use crate::riccati;
use crate::status::StepStatus;

/// First polish attempt at this iteration; then at twice as many each time. Measured on the
/// three scenarios at N = 40, 1 and 2 give the lowest median times; 5 costs 20–60 % more.
const POLISH_FIRST: u32 = 1;
/// Last polish attempt at this iteration (failed attempts cost a factorization each).
const POLISH_LAST: u32 = 32;
/// ρ_P of the polish over the middle ρ level (row scaling as ADMM's).
#[cfg(feature = "polish")]
const POLISH_PENALTY: f64 = 1e6;

/// Solver settings, with documented defaults ([`Settings::default`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings<T> {
    /// Primal tolerance on `max_i |(A u + b)_i − z_i|`, in each row's unit (rad/s, rad, m/s,
    /// m/s², m): how far a predicted quantity may sit outside its limit. Default 5e-6.
    pub eps_prim: T,
    /// Absolute dual tolerance on `‖P₀u + q + Aᵀλ‖∞` (cost units per input unit). Default 1e-8.
    pub eps_dual_abs: T,
    /// Relative dual tolerance, against `max(‖P₀u‖∞, ‖Aᵀλ‖∞, ‖q‖∞)`. Default 3e-5.
    pub eps_dual_rel: T,
    /// Hard iteration cap per step. Default 2000.
    pub max_iter: u32,
    /// Residuals are checked (and ρ adapted) every this many iterations. Default 5.
    pub check_every: u32,
    /// Over-relaxation α in (0, 2). Default 1.6.
    pub alpha: T,
    /// Whether ρ moves between the precomputed levels. Default true.
    pub adapt_rho: bool,
    /// Tilt-rate bound soft (`w_δ` penalty on the excess) instead of hard. Default false.
    pub soft_tilt_rate: bool,
    /// Polish (module `polish`, cargo feature `polish`, on by default): at iterations 1, 2,
    /// 4, …, 32 and at convergence, solve the problem exactly on the limits found binding
    /// and stop if that is optimal. Default true where `T` resolves 1 + 1e-10 (f64); false
    /// in f32, whose 7 digits the penalty would swamp.
    pub polish: bool,
}

impl<T: Real> Default for Settings<T> {
    fn default() -> Self {
        Self {
            eps_prim: T::of(5e-6),
            eps_dual_abs: T::of(1e-8),
            eps_dual_rel: T::of(3e-5),
            max_iter: 2000,
            check_every: 5,
            alpha: T::of(1.6),
            adapt_rho: true,
            soft_tilt_rate: false,
            polish: cfg!(feature = "polish") && T::ONE + T::of(1e-10) != T::ONE,
        }
    }
}

/// The references over the horizon (samples k = 1..N), per axis, m/s².
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct References<T, const N: usize> {
    /// Scaled specific force f̂.
    pub f: [[T; N]; AXES],
    /// High-pass part â.
    pub a: [[T; N]; AXES],
    /// Low-pass part Ĝ.
    pub g: [[T; N]; AXES],
}

impl<T: Real, const N: usize> Default for References<T, N> {
    fn default() -> Self {
        Self {
            f: [[T::ZERO; N]; AXES],
            a: [[T::ZERO; N]; AXES],
            g: [[T::ZERO; N]; AXES],
        }
    }
}

/// What one step returns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutput<T> {
    /// The command: `[j, j_ang]` per axis (m/s³, rad/s³), longitudinal first. Its next state
    /// is within the platform limits whenever that is possible from the measured state.
    pub command: [[T; NU]; AXES],
    /// How the command was obtained.
    pub status: StepStatus,
    /// ADMM iterations used.
    pub iterations: u32,
    /// Final primal residual (relative to the row limits).
    pub prim_res: T,
    /// Final dual residual.
    pub dual_res: T,
    /// Whether the solution is the polished one (exact on its active set).
    pub polished: bool,
}

type Inputs<T, const N: usize> = [[[T; NU]; N]; AXES];
type RowValues<T, const N: usize> = [[[T; ROWS]; N]; AXES];

/// The online solver for horizon `N`: a fixed-size workspace, no heap.
#[derive(Clone, Debug)]
pub struct Admm<'a, T, const N: usize> {
    p: Problem<'a, T>,
    settings: Settings<T>,
    level: usize,
    planned: bool,
    u: Inputs<T, N>,
    z: RowValues<T, N>,
    lam: RowValues<T, N>,
    /// Row weights of the next right-hand side, `ρ∘(z − b) − λ`.
    w: RowValues<T, N>,
    q: Inputs<T, N>,
    b: RowValues<T, N>,
    /// Feed-forward terms of the Riccati backward sweep.
    d: Inputs<T, N>,
    /// Tracking residual gradient of the free response per state, `Σ_o W_o c_o (c_o·x_k − r_k)`.
    h: [[[T; NX]; N]; AXES],
    yt: RowValues<T, N>,
    states: [[T; NX]; N],
    rows: [[T; ROWS]; N],
    grad: [[T; NU]; N],
    grad2: [[T; NU]; N],
    /// `2/N · w_s` and `2/N · w_θ` of this step, per axis.
    washout: [(T, T); AXES],
    /// ρ of every stage and row at the current level, and its inverse.
    rho: [[T; ROWS]; N],
    rho_inv: [[T; ROWS]; N],
    x0: [[T; NX]; AXES],
    /// ρ_P of the polish per stage and row.
    #[cfg(feature = "polish")]
    penalty: [[T; ROWS]; N],
    #[cfg(feature = "polish")]
    polisher: Polish<T, N>,
}

impl<'a, T: Real, const N: usize> Admm<'a, T, N> {
    /// A solver for `problem`, which must have horizon `N`.
    pub fn new(problem: Problem<'a, T>, settings: Settings<T>) -> Result<Self, ProblemError> {
        problem.check(N)?;
        let z3 = [[[T::ZERO; ROWS]; N]; AXES];
        let u3 = [[[T::ZERO; NU]; N]; AXES];
        // Start at the level nearest the middle: the generator centres the levels on its
        // estimate of a good ρ.
        let level = problem.rho_levels.len() / 2;
        let mut solver = Self {
            p: problem,
            settings,
            level,
            planned: false,
            u: u3,
            z: z3,
            lam: z3,
            w: z3,
            q: u3,
            b: z3,
            d: u3,
            h: [[[T::ZERO; NX]; N]; AXES],
            yt: z3,
            states: [[T::ZERO; NX]; N],
            rows: [[T::ZERO; ROWS]; N],
            grad: [[T::ZERO; NU]; N],
            grad2: [[T::ZERO; NU]; N],
            washout: [(T::ZERO, T::ZERO); AXES],
            rho: [[T::ONE; ROWS]; N],
            rho_inv: [[T::ONE; ROWS]; N],
            x0: [[T::ZERO; NX]; AXES],
            #[cfg(feature = "polish")]
            penalty: [[T::ZERO; ROWS]; N],
            #[cfg(feature = "polish")]
            polisher: Polish::default(),
        };
        // The polish penalty: POLISH_PENALTY times the middle ρ level, with the rows' scaling.
        #[cfg(feature = "polish")]
        {
            let mid = problem.rho_levels[problem.rho_levels.len() / 2];
            for (pk, sk) in solver.penalty.iter_mut().zip(problem.rho_scale) {
                for r in 0..ROWS {
                    pk[r] = T::of(POLISH_PENALTY) * mid * sk[r];
                }
            }
        }
        solver.set_rho();
        Ok(solver)
    }

    /// The settings in use.
    pub fn settings(&self) -> &Settings<T> {
        &self.settings
    }

    /// Changes the settings (takes effect at the next step).
    pub fn set_settings(&mut self, settings: Settings<T>) {
        self.settings = settings;
    }

    /// Forgets the warm start: the next step starts cold.
    pub fn reset(&mut self) {
        self.planned = false;
    }

    /// The last step's planned inputs `[j_k, j_ang,k]`, k = 0..N−1, per axis.
    pub fn plan(&self) -> &[[[T; NU]; N]; AXES] {
        &self.u
    }

    /// Why the last polish attempt was rejected (diagnostics).
    #[cfg(feature = "polish")]
    pub fn polish_rejection(&self) -> crate::polish::Rejection {
        self.polisher.rejected
    }

    /// Method-of-multipliers rounds, half-plane turns and working-set steps of the last
    /// polish attempt, and whether it held the braking disc (diagnostics).
    #[cfg(feature = "polish")]
    pub fn polish_rounds(&self) -> (u32, u32, u32, bool) {
        let p = &self.polisher;
        (p.rounds, p.turns, p.working_set_steps, p.joint)
    }

    /// The ρ level in use (index into the problem's levels).
    pub fn rho_level(&self) -> usize {
        self.level
    }

    /// Recomputes the per-row penalties for the current level.
    fn set_rho(&mut self) {
        let base = self.p.rho_levels.get(self.level).copied().unwrap_or(T::ONE);
        for ((r, ri), s) in self
            .rho
            .iter_mut()
            .zip(self.rho_inv.iter_mut())
            .zip(self.p.rho_scale)
        {
            for i in 0..ROWS {
                r[i] = base * s[i];
                ri[i] = T::ONE / r[i];
            }
        }
    }

    /// Solves one step from the measured state `x0` (per axis `[s, v, a, θ, ω, α]`) and the
    /// references over the horizon. Never panics, never allocates.
    pub fn step(&mut self, x0: &[[T; NX]; AXES], refs: &References<T, N>) -> StepOutput<T> {
        let finite = x0.iter().flatten().all(|v| v.is_finite())
            && [&refs.f, &refs.a, &refs.g]
                .iter()
                .all(|r| r.iter().flatten().all(|v| v.is_finite()));
        if !finite {
            return self.fallback(x0, StepStatus::NumericalTrouble);
        }
        self.x0 = *x0;
        self.prepare(refs);
        if self.planned {
            self.shift();
        } else {
            self.cold_start();
        }
        self.refresh_w();

        let s = self.settings;
        let mut status = StepStatus::IterationCap;
        let mut iterations = 0;
        let (mut prim, mut dual) = (T::ZERO, T::ZERO);
        let mut next_polish = POLISH_FIRST;
        let mut polished = false;
        while iterations < s.max_iter {
            iterations += 1;
            if !self.iterate() {
                return self.fallback(x0, StepStatus::NumericalTrouble);
            }
            // A due polish goes first: when it verifies, the step is solved exactly and
            // ADMM's own residuals need not be checked.
            let polish_due = s.polish && !s.soft_tilt_rate && iterations == next_polish;
            if polish_due {
                next_polish = if next_polish >= POLISH_LAST {
                    u32::MAX
                } else {
                    next_polish.saturating_mul(2)
                };
                if self.try_polish() {
                    let r = self.residuals();
                    prim = r.prim;
                    dual = r.dual;
                    status = StepStatus::Solved;
                    polished = true;
                    break;
                }
            }
            if iterations % s.check_every.max(1) == 0 || iterations == s.max_iter {
                let r = self.residuals();
                prim = r.prim;
                dual = r.dual;
                if !(prim.is_finite() && dual.is_finite()) {
                    return self.fallback(x0, StepStatus::NumericalTrouble);
                }
                if prim <= s.eps_prim && dual <= s.eps_dual_abs + s.eps_dual_rel * r.dual_scale {
                    status = StepStatus::Solved;
                    // ADMM's active set is now at its best: one more polish makes the point
                    // exact (at tolerance, a small objective can move by 1e-4 relative),
                    // unless this very iterate was just polished and failed.
                    if s.polish && !s.soft_tilt_rate && !polish_due && self.try_polish() {
                        let r = self.residuals();
                        prim = r.prim;
                        dual = r.dual;
                        polished = true;
                    }
                    break;
                }
                if s.adapt_rho {
                    self.adapt_rho(&r);
                }
            }
        }
        self.planned = true;
        let first = [self.u[0][0], self.u[1][0]];
        let (command, feasible) = self.safe_command(first);
        if !feasible {
            status = StepStatus::Infeasible;
        }
        StepOutput {
            command,
            status,
            iterations,
            prim_res: prim,
            dual_res: dual,
            polished,
        }
    }

    /// Without the `polish` feature there is nothing to polish with.
    #[cfg(not(feature = "polish"))]
    fn try_polish(&mut self) -> bool {
        false
    }

    /// Polishes the current iterate; on success adopts the exact solution as the iterate
    /// (inputs, row values, duals), so the next step warm-starts from it.
    #[cfg(feature = "polish")]
    fn try_polish(&mut self) -> bool {
        let it = Iterate {
            h: &self.h,
            b: &self.b,
            washout: self.washout,
            z: &self.z,
            lam: &self.lam,
            penalty: &self.penalty,
            eps_prim: self.settings.eps_prim,
        };
        if !self.polisher.solve(&self.p, &it) {
            return false;
        }
        self.u = self.polisher.u;
        let p = &self.p;
        for ax in 0..AXES {
            let (w_s, w_t) = self.washout[ax];
            for k in 0..N {
                for r in 0..ROWS {
                    let bound = p.rows[r].bound;
                    let y = self.polisher.rows[ax][k][r];
                    let z = if r == Row::SBrk as usize {
                        y
                    } else {
                        y.clamp_to(-bound, bound)
                    };
                    self.z[ax][k][r] = z;
                    let wash = if r == Row::S as usize {
                        w_s
                    } else if r == Row::Theta as usize {
                        w_t
                    } else {
                        T::ZERO
                    };
                    self.lam[ax][k][r] = self.polisher.mu[ax][k][r] + wash * z;
                }
            }
        }
        // The disc rows onto the disc (the polished point may sit up to 1 % of eps_prim
        // outside).
        let (id, radius) = (Row::SBrk as usize, p.rows[Row::SBrk as usize].bound);
        for k in 0..N {
            let (s0, s1) = (self.z[0][k][id], self.z[1][k][id]);
            let norm = (s0 * s0 + s1 * s1).sqrt();
            if norm > radius {
                self.z[0][k][id] = s0 * (radius / norm);
                self.z[1][k][id] = s1 * (radius / norm);
            }
        }
        self.refresh_w();
        true
    }

    /// Washout weights, free response b and linear cost q of this step.
    fn prepare(&mut self, refs: &References<T, N>) {
        let p = &self.p;
        let zero_u = [[T::ZERO; NU]; N];
        for ax in 0..AXES {
            let (w_s, w_t) = p.washout.weights(self.x0[ax][0], self.x0[ax][3]);
            self.washout[ax] = (p.stage_scale * w_s, p.stage_scale * w_t);
            simulate(p, &self.x0[ax], &zero_u, &mut self.states);
            rows_of(p, &self.states, &mut self.b[ax]);
            // q = Σ_o W_o M_oᵀ (F_o x0 − r_o): the adjoint of the weighted free residuals.
            let states = &self.states;
            let reference = |t: Target, k: usize| match t {
                Target::F => refs.f[ax][k],
                Target::A => refs.a[ax][k],
                Target::G => refs.g[ax][k],
            };
            for (k, hk) in self.h[ax].iter_mut().enumerate() {
                let mut g = [T::ZERO; NX];
                for o in &p.outputs {
                    let e = dot6(&o.c, &states[k]) - reference(o.target, k);
                    for (gi, ci) in g.iter_mut().zip(&o.c) {
                        *gi += o.weight * e * *ci;
                    }
                }
                *hk = g;
            }
            let h = &self.h[ax];
            adjoint(p, |k| h[k], &mut self.q[ax]);
        }
    }

    fn cold_start(&mut self) {
        self.u = [[[T::ZERO; NU]; N]; AXES];
        self.lam = [[[T::ZERO; ROWS]; N]; AXES];
        self.yt = self.b;
        self.z = self.b;
        self.project();
        // The projection's dual step is not wanted here: start from λ = 0.
        self.lam = [[[T::ZERO; ROWS]; N]; AXES];
    }

    /// Shifts the previous plan one stage forward, holding the last stage.
    fn shift(&mut self) {
        fn shift_one<A: Copy, const N: usize>(x: &mut [A; N]) {
            x.rotate_left(1);
            if N >= 2 {
                x[N - 1] = x[N - 2];
            }
        }
        for ax in 0..AXES {
            shift_one(&mut self.u[ax]);
            shift_one(&mut self.z[ax]);
            shift_one(&mut self.lam[ax]);
        }
    }

    /// One ADMM iteration over both axes. False on a factorization that cannot be used.
    ///
    /// The x-update `ũ = K⁻¹(σu − q + Aᵀw)`, `w = ρ∘(z − b) − λ`, is the LQ problem whose
    /// Hessian is K, with the state costs `ℓ_k = h_k − Σ_r c_r w_{r,k}` (h: the tracking
    /// residual of the free response) and input costs `−σu_k`: a backward sweep of the
    /// precomputed Riccati gains for the linear terms, and a forward sweep that yields ũ and
    /// its states, hence `A ũ + b`, at once. The forward sweep also over-relaxes; the proximal
    /// step then updates z, the duals and the next w in one more pass.
    fn iterate(&mut self) -> bool {
        let p = &self.p;
        let alpha = self.settings.alpha;
        let beta = T::ONE - alpha;
        let Some(factor) = p.factor(self.level) else {
            return false;
        };
        let sigma = p.sigma;
        // ℓ of the state x_{k+1} (index k): h − Σ_r c_r w_r.
        let (h, w, u) = (&self.h, &self.w, &self.u);
        let ell = |ax: usize, k: usize| -> [T; NX] {
            let (mut g, w) = (h[ax][k], &w[ax][k]);
            for i in TILT_ROWS {
                let c = &p.rows[i].c;
                g[3] -= c[0] * w[i];
                g[4] -= c[1] * w[i];
                g[5] -= c[2] * w[i];
            }
            for i in TRANSLATION_ROWS {
                let c = &p.rows[i].c;
                g[0] -= c[0] * w[i];
                g[1] -= c[1] * w[i];
                g[2] -= c[2] * w[i];
            }
            g
        };
        let s = |ax: usize, k: usize| -> [T; NU] {
            let uk = u[ax][k];
            [-sigma * uk[0], -sigma * uk[1]]
        };
        if !riccati::backward(p, factor, ell, s, &mut self.d) {
            return false;
        }
        // Forward: ũ and its states; relax u and ỹ = A ũ + b on the way.
        let (u, yt, z, b) = (&mut self.u, &mut self.yt, &self.z, &self.b);
        let ok = riccati::forward(p, factor, &self.d, |ax, k, ut, t, r| {
            let uk = &mut u[ax][k];
            uk[0] = alpha * ut[0] + beta * uk[0];
            uk[1] = alpha * ut[1] + beta * uk[1];
            let (y, zk, bk) = (&mut yt[ax][k], &z[ax][k], &b[ax][k]);
            for i in TILT_ROWS {
                y[i] = alpha * (dot3(&p.rows[i].c, r) + bk[i]) + beta * zk[i];
            }
            for i in TRANSLATION_ROWS {
                y[i] = alpha * (dot3(&p.rows[i].c, t) + bk[i]) + beta * zk[i];
            }
        });
        if !ok {
            return false;
        }
        self.project();
        true
    }

    /// `z = prox_{g/ρ}(ỹ + λ/ρ)` for every row of both axes, then `λ ← λ + ρ(ỹ − z)` and the
    /// next row weights `w = ρ(z − b) − λ`.
    fn project(&mut self) {
        let prox = Prox {
            p: &self.p,
            rho: &self.rho,
            rho_inv: &self.rho_inv,
            soft: self.settings.soft_tilt_rate,
            washout: self.washout,
        };
        prox.apply(&mut self.z, &self.yt, &mut self.lam, &mut self.w, &self.b);
    }

    /// Recomputes `w = ρ(z − b) − λ` (after a warm start or a change of ρ).
    fn refresh_w(&mut self) {
        for ax in 0..AXES {
            for ((((w, z), b), l), rho) in self.w[ax]
                .iter_mut()
                .zip(&self.z[ax])
                .zip(&self.b[ax])
                .zip(&self.lam[ax])
                .zip(&self.rho)
            {
                for r in 0..ROWS {
                    w[r] = rho[r] * (z[r] - b[r]) - l[r];
                }
            }
        }
    }

    fn residuals(&mut self) -> Residuals<T> {
        let p = &self.p;
        let mut out = Residuals {
            prim: T::ZERO,
            dual: T::ZERO,
            dual_scale: T::ZERO,
            prim_scale: T::ZERO,
        };
        let zero = [T::ZERO; NX];
        for ax in 0..AXES {
            // Primal: A u + b − z, each row against its limit.
            simulate(p, &zero, &self.u[ax], &mut self.states);
            rows_of(p, &self.states, &mut self.rows);
            for ((a, b), z) in self.rows.iter().zip(&self.b[ax]).zip(&self.z[ax]) {
                for r in 0..ROWS {
                    out.prim = out.prim.max(((a[r] + b[r]) - z[r]).abs());
                    out.prim_scale = out.prim_scale.max((a[r] + b[r]).abs()).max(z[r].abs());
                }
            }
            // Dual: P₀u + q + Aᵀλ, with P₀u = Σ_o W_o M_oᵀ M_o u + R u.
            let states = &self.states;
            adjoint(
                p,
                |k| {
                    let mut g = [T::ZERO; NX];
                    for o in &p.outputs {
                        let e = dot6(&o.c, &states[k]);
                        for (gi, ci) in g.iter_mut().zip(&o.c) {
                            *gi += o.weight * e * *ci;
                        }
                    }
                    g
                },
                &mut self.grad,
            );
            let lam = &self.lam[ax];
            adjoint_rows(p, |k, r| lam[k][r], &mut self.grad2);
            for (k, (pu, aty)) in self.grad.iter().zip(&self.grad2).enumerate() {
                for i in 0..NU {
                    let pu_i = pu[i] + p.input_weight[i] * self.u[ax][k][i];
                    let q = self.q[ax][k][i];
                    out.dual = out.dual.max((pu_i + q + aty[i]).abs());
                    out.dual_scale = out
                        .dual_scale
                        .max(pu_i.abs())
                        .max(q.abs())
                        .max(aty[i].abs());
                }
            }
        }
        out
    }

    /// OSQP's rule: ρ ← ρ·√(relative primal / relative dual residual), to the nearest level.
    fn adapt_rho(&mut self, r: &Residuals<T>) {
        let tiny = T::of(1e-30);
        let prim = r.prim / r.prim_scale.max(tiny);
        let dual = r.dual / r.dual_scale.max(tiny);
        if !(prim > tiny && dual > tiny) {
            return;
        }
        let levels = self.p.rho_levels;
        let Some(&current) = levels.get(self.level) else {
            return;
        };
        let target = current * (prim / dual).sqrt();
        // Nearest level in log scale: compare ratios.
        let mut best = self.level;
        let mut best_ratio = T::of(f64::MAX);
        for (i, &l) in levels.iter().enumerate() {
            let ratio = if l > target { l / target } else { target / l };
            if ratio < best_ratio {
                best_ratio = ratio;
                best = i;
            }
        }
        // Hysteresis: move only when the target is well away from the current level.
        let cur_ratio = if current > target {
            current / target
        } else {
            target / current
        };
        if best != self.level && cur_ratio > T::of(5.0) {
            self.level = best;
            self.set_rho();
            self.refresh_w();
        }
    }

    /// The command limited so that the next state respects every bound it can, and whether
    /// that was possible. Each stage-1 row is affine in one input of one chain, so the box
    /// rows give an interval per input; the disc is an exact projection in the two jerks.
    fn safe_command(&self, u: [[T; NU]; AXES]) -> ([[T; NU]; AXES], bool) {
        let p = &self.p;
        let a = &p.chain_a;
        let b = &p.chain_b;
        let soft = self.settings.soft_tilt_rate;
        let mut out = u;
        let mut feasible = true;
        let free = |x: [T; 3]| -> [T; 3] {
            [
                a[0][0] * x[0] + a[0][1] * x[1] + a[0][2] * x[2],
                a[1][1] * x[1] + a[1][2] * x[2],
                a[2][2] * x[2],
            ]
        };
        // Disc first (the boxes below are then exact, the disc up to their clamp).
        let r = Row::SBrk as usize;
        let spec = p.rows[r];
        let gain = spec.c[0] * b[0] + spec.c[1] * b[1] + spec.c[2] * b[2];
        let mut f = [T::ZERO; AXES];
        for ax in 0..AXES {
            let x = free([self.x0[ax][0], self.x0[ax][1], self.x0[ax][2]]);
            f[ax] = spec.c[0] * x[0] + spec.c[1] * x[1] + spec.c[2] * x[2];
        }
        let s0 = f[0] + gain * out[0][0];
        let s1 = f[1] + gain * out[1][0];
        let norm = (s0 * s0 + s1 * s1).sqrt();
        if norm > spec.bound && gain.abs() > T::ZERO {
            let k = spec.bound / norm;
            out[0][0] = (s0 * k - f[0]) / gain;
            out[1][0] = (s1 * k - f[1]) / gain;
        }
        for ax in 0..AXES {
            for chain in 0..NU {
                let o = 3 * chain;
                let x = free([self.x0[ax][o], self.x0[ax][o + 1], self.x0[ax][o + 2]]);
                let (mut lo, mut hi) = (T::of(-f64::MAX), T::of(f64::MAX));
                for (ri, spec) in p.rows.iter().enumerate() {
                    if spec.chain.index() != chain
                        || ri == Row::SBrk as usize
                        || (soft && ri == Row::Omega as usize)
                    {
                        continue;
                    }
                    let g = spec.c[0] * b[0] + spec.c[1] * b[1] + spec.c[2] * b[2];
                    let fr = spec.c[0] * x[0] + spec.c[1] * x[1] + spec.c[2] * x[2];
                    if g.abs() > T::ZERO {
                        let (l, h) = ((-spec.bound - fr) / g, (spec.bound - fr) / g);
                        let (l, h) = if g > T::ZERO { (l, h) } else { (h, l) };
                        lo = lo.max(l);
                        hi = hi.min(h);
                    } else if fr.abs() > spec.bound {
                        feasible = false;
                    }
                }
                if lo > hi {
                    feasible = false;
                    out[ax][chain] = T::of(0.5) * (lo + hi);
                } else {
                    out[ax][chain] = out[ax][chain].clamp_to(lo, hi);
                }
            }
        }
        (out, feasible)
    }

    /// A command when the solve cannot be used: the previous plan's next move (zero jerk on
    /// a cold start), limited like any other.
    fn fallback(&mut self, x0: &[[T; NX]; AXES], status: StepStatus) -> StepOutput<T> {
        let finite_state = x0.iter().flatten().all(|v| v.is_finite());
        if finite_state {
            self.x0 = *x0;
        }
        let mut u = [[T::ZERO; NU]; AXES];
        if self.planned && N >= 2 {
            for (ax, uax) in u.iter_mut().enumerate() {
                let next = self.u[ax][1];
                if next.iter().all(|v| v.is_finite()) {
                    *uax = next;
                }
            }
        }
        self.planned = false;
        let command = if finite_state {
            self.safe_command(u).0
        } else {
            u
        };
        StepOutput {
            command,
            status,
            iterations: 0,
            prim_res: T::ZERO,
            dual_res: T::ZERO,
            polished: false,
        }
    }
}

/// The row functions' proximal operators at one ρ.
struct Prox<'a, T, const N: usize> {
    p: &'a Problem<'a, T>,
    rho: &'a [[T; ROWS]; N],
    rho_inv: &'a [[T; ROWS]; N],
    soft: bool,
    /// `2/N · w_s` and `2/N · w_θ` per axis.
    washout: [(T, T); AXES],
}

impl<T: Real, const N: usize> Prox<'_, T, N> {
    /// The proximal step, stage by stage over both axes (the disc couples them), fused with
    /// the dual update and the next row weights.
    fn apply(
        &self,
        z: &mut RowValues<T, N>,
        yt: &RowValues<T, N>,
        lam: &mut RowValues<T, N>,
        w: &mut RowValues<T, N>,
        b_free: &RowValues<T, N>,
    ) {
        let p = self.p;
        let w_delta = p.stage_scale * p.w_delta;
        let b = |r: Row| p.rows[r as usize].bound;
        let (b_omega, b_theta, b_tbrk, b_v, b_a, b_s) = (
            b(Row::Omega),
            b(Row::Theta),
            b(Row::ThetaBrk),
            b(Row::V),
            b(Row::A),
            b(Row::S),
        );
        let radius = b(Row::SBrk);
        let (io, it, is, id) = (
            Row::Omega as usize,
            Row::Theta as usize,
            Row::S as usize,
            Row::SBrk as usize,
        );
        for k in 0..N {
            let rho = &self.rho[k];
            let inv = &self.rho_inv[k];
            let ko = rho[io] / (rho[io] + w_delta);
            let mut disc = [T::ZERO; AXES];
            for ax in 0..AXES {
                let (w_s, w_t) = self.washout[ax];
                let (kt, ks) = (rho[it] / (rho[it] + w_t), rho[is] / (rho[is] + w_s));
                let (yk, lk) = (&yt[ax][k], &lam[ax][k]);
                let v: [T; ROWS] = core::array::from_fn(|r| yk[r] + lk[r] * inv[r]);
                let zk = &mut z[ax][k];
                let vo = v[io];
                zk[io] = if self.soft {
                    // Penalty w_δ·max(0, |ω| − ω_th)²: shrink the excess only.
                    let excess = vo.abs() - b_omega;
                    if excess <= T::ZERO {
                        vo
                    } else if vo < T::ZERO {
                        -(b_omega + ko * excess)
                    } else {
                        b_omega + ko * excess
                    }
                } else {
                    vo.clamp_to(-b_omega, b_omega)
                };
                // Washout: ½w·y² plus the box, minimised with ½ρ(y − v)²: shrink, then clamp.
                zk[it] = (kt * v[it]).clamp_to(-b_theta, b_theta);
                zk[Row::ThetaBrk as usize] = v[Row::ThetaBrk as usize].clamp_to(-b_tbrk, b_tbrk);
                zk[Row::V as usize] = v[Row::V as usize].clamp_to(-b_v, b_v);
                zk[Row::A as usize] = v[Row::A as usize].clamp_to(-b_a, b_a);
                zk[is] = (ks * v[is]).clamp_to(-b_s, b_s);
                disc[ax] = v[id];
            }
            // Braking disc over both axes: the exact Euclidean projection (both rows carry
            // the same ρ, so it is the exact proximal step).
            let norm = (disc[0] * disc[0] + disc[1] * disc[1]).sqrt();
            let scale = if norm > radius { radius / norm } else { T::ONE };
            for ax in 0..AXES {
                z[ax][k][id] = disc[ax] * scale;
                let (zk, yk, lk, wk, bk) = (
                    &z[ax][k],
                    &yt[ax][k],
                    &mut lam[ax][k],
                    &mut w[ax][k],
                    &b_free[ax][k],
                );
                for r in 0..ROWS {
                    lk[r] += rho[r] * (yk[r] - zk[r]);
                    wk[r] = rho[r] * (zk[r] - bk[r]) - lk[r];
                }
            }
        }
    }
}

struct Residuals<T> {
    prim: T,
    dual: T,
    dual_scale: T,
    prim_scale: T,
}

#[inline]
fn dot6<T: Real>(a: &[T; NX], b: &[T; NX]) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]
}
