//! ADMM on the condensed step problem, with the KKT factorization computed offline: the
//! hybrid's fallback when its candidates do not lead to the optimum within a few rounds, and a
//! mode of its own.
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
//! level switches the factorization, never refactors. Termination: primal residual (in the
//! rows' own units) and dual residual against [`AdmmSettings`], checked every `check_every`
//! iterations. The caller ([`super::Solver`]) runs the loop, warm-starts it (the previous
//! step's iterate shifted, or a plan of the active-set solve) and reads the working set it
//! suggests ([`Admm::guess`]).

mod prox;

use super::disc_linearization::DiscLinearization;
use super::plan::Plan;
use super::stage_problem::dot6;
use super::working_set::WorkingSet;
use super::References;
use crate::predict::{adjoint, adjoint_rows, dot3, rows_of, simulate, TILT_ROWS, TRANSLATION_ROWS};
use crate::problem::{Problem, Row, Target, AXES, NU, NX, ROWS};
use crate::real::Real;
use crate::riccati;
use prox::Prox;

/// ADMM's settings, with documented defaults ([`AdmmSettings::default`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdmmSettings<T> {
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
}

impl<T: Real> Default for AdmmSettings<T> {
    fn default() -> Self {
        Self {
            eps_prim: T::of(5e-6),
            eps_dual_abs: T::of(1e-8),
            eps_dual_rel: T::of(3e-5),
            max_iter: 2000,
            check_every: 5,
            alpha: T::of(1.6),
            adapt_rho: true,
        }
    }
}

/// ADMM's residuals at a check.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Residuals<T> {
    /// Primal residual `max |A u + b − z|`, in the rows' units.
    pub prim: T,
    /// Dual residual `‖P₀u + q + Aᵀλ‖∞`.
    pub dual: T,
    /// The dual residual's scale, `max(‖P₀u‖∞, ‖Aᵀλ‖∞, ‖q‖∞)`.
    pub dual_scale: T,
    /// The primal residual's scale.
    pub prim_scale: T,
}

type Inputs<T, const N: usize> = [[[T; NU]; N]; AXES];
type RowValues<T, const N: usize> = [[[T; ROWS]; N]; AXES];

/// ADMM's workspace for horizon `N`: fixed size, no heap.
#[derive(Clone, Debug)]
pub struct Admm<'a, T, const N: usize> {
    p: Problem<'a, T>,
    settings: AdmmSettings<T>,
    soft: bool,
    level: usize,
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
}

impl<'a, T: Real, const N: usize> Admm<'a, T, N> {
    /// A workspace for `problem` (checked by the caller to have horizon N).
    pub fn new(problem: Problem<'a, T>, settings: AdmmSettings<T>, soft: bool) -> Self {
        let z3 = [[[T::ZERO; ROWS]; N]; AXES];
        let u3 = [[[T::ZERO; NU]; N]; AXES];
        // Start at the level nearest the middle: the generator centres the levels on its
        // estimate of a good ρ.
        let level = problem.rho_levels.len() / 2;
        let mut admm = Self {
            p: problem,
            settings,
            soft,
            level,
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
        };
        admm.set_rho();
        admm
    }

    /// The settings in use.
    pub fn settings(&self) -> &AdmmSettings<T> {
        &self.settings
    }

    /// The inputs of the current iterate `[j_k, j_ang,k]`, per axis.
    pub fn inputs(&self) -> &Inputs<T, N> {
        &self.u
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

    /// Sets up a step: the measured state, this step's washout weights, the free response b
    /// and the linear cost q.
    pub fn prepare(
        &mut self,
        x0: &[[T; NX]; AXES],
        washout: [(T, T); AXES],
        refs: &References<T, N>,
    ) {
        self.x0 = *x0;
        self.washout = washout;
        self.prepare_costs(refs);
    }

    /// Starts from zero inputs (the rows at their free response, projected; λ = 0).
    pub fn start_cold(&mut self) {
        self.u = [[[T::ZERO; NU]; N]; AXES];
        self.lam = [[[T::ZERO; ROWS]; N]; AXES];
        self.yt = self.b;
        self.z = self.b;
        self.project();
        // The projection's dual step is not wanted here: start from λ = 0.
        self.lam = [[[T::ZERO; ROWS]; N]; AXES];
        self.refresh_w();
    }

    /// Starts from the previous step's iterate shifted one stage forward (the last stage held).
    pub fn start_shifted(&mut self) {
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
        self.refresh_w();
    }

    /// Starts from a plan of the active-set solve: its inputs, its rows limited to their
    /// bounds (the disc projected), and its multipliers (the washout gradient added, as ADMM's
    /// λ of a washout row carries it).
    pub fn start_from(&mut self, plan: &Plan<T, N>) {
        self.u = plan.u;
        let p = &self.p;
        let (id, radius) = (Row::SBrk as usize, p.rows[Row::SBrk as usize].bound);
        for k in 0..N {
            let s = plan.braking_point(k);
            let norm = (s[0] * s[0] + s[1] * s[1]).sqrt();
            let scale = if norm > radius { radius / norm } else { T::ONE };
            let normal = if norm > T::ZERO {
                [s[0] / norm, s[1] / norm]
            } else {
                [T::ZERO; AXES]
            };
            for ax in 0..AXES {
                let (w_s, w_t) = self.washout[ax];
                for r in 0..ROWS {
                    let y = plan.y[ax][k][r];
                    let (z, mu) = if r == id {
                        (y * scale, plan.nu[k] * normal[ax])
                    } else {
                        let b = p.rows[r].bound;
                        (y.clamp_to(-b, b), plan.mu[ax][k][r])
                    };
                    self.z[ax][k][r] = z;
                    let wash = if r == Row::S as usize {
                        w_s
                    } else if r == Row::Theta as usize {
                        w_t
                    } else {
                        T::ZERO
                    };
                    self.lam[ax][k][r] = mu + wash * z;
                }
            }
        }
        self.refresh_w();
    }

    /// The working set ADMM's iterate suggests: rows its projection holds at a limit whose
    /// multiplier has that limit's sign, stages where it holds the disc with a positive
    /// multiplier (the half-plane taken at its point), and, in the soft mode, the tilt-rate
    /// penalty where its rows exceed the threshold.
    pub fn guess(&self, ws: &mut WorkingSet<N>, lin: &mut DiscLinearization<T, N>) {
        let p = &self.p;
        let id = Row::SBrk as usize;
        let radius = p.rows[id].bound;
        for k in 0..N {
            let s = [self.z[0][k][id], self.z[1][k][id]];
            let norm = (s[0] * s[0] + s[1] * s[1]).sqrt();
            ws.disc[k] = false;
            if norm >= radius * T::of(1.0 - 1e-9) && norm > T::ZERO {
                let nu = (self.lam[0][k][id] * s[0] + self.lam[1][k][id] * s[1]) / norm;
                if nu > T::ZERO {
                    ws.disc[k] = true;
                    lin.take_at(k, s, nu);
                }
            }
            for ax in 0..AXES {
                let (w_s, w_t) = self.washout[ax];
                for r in 0..ROWS {
                    let (bound, z) = (p.rows[r].bound, self.z[ax][k][r]);
                    let wash = if r == Row::S as usize {
                        w_s
                    } else if r == Row::Theta as usize {
                        w_t
                    } else {
                        T::ZERO
                    };
                    // ADMM's λ of a washout row also carries the washout gradient w·z.
                    let nu = self.lam[ax][k][r] - wash * z;
                    ws.side[ax][k][r] = if r == id {
                        0
                    } else if self.soft && r == Row::Omega as usize {
                        // The soft penalty is on where the row value exceeds the threshold.
                        let y = self.yt[ax][k][r];
                        if y > bound {
                            1
                        } else if y < -bound {
                            -1
                        } else {
                            0
                        }
                    } else if z >= bound && nu > T::ZERO {
                        1
                    } else if z <= -bound && nu < T::ZERO {
                        -1
                    } else {
                        0
                    };
                }
            }
        }
    }

    /// Whether residuals `r` meet the tolerances.
    pub fn converged(&self, r: &Residuals<T>) -> bool {
        let s = &self.settings;
        r.prim <= s.eps_prim && r.dual <= s.eps_dual_abs + s.eps_dual_rel * r.dual_scale
    }

    /// Adapts ρ to residuals `r` (if the settings allow).
    pub fn adapt(&mut self, r: &Residuals<T>) {
        if self.settings.adapt_rho {
            self.adapt_rho(r);
        }
    }

    /// Washout weights, free response b and linear cost q of this step.
    fn prepare_costs(&mut self, refs: &References<T, N>) {
        let p = &self.p;
        let zero_u = [[T::ZERO; NU]; N];
        for ax in 0..AXES {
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

    /// One ADMM iteration over both axes. False on a factorization that cannot be used.
    ///
    /// The x-update `ũ = K⁻¹(σu − q + Aᵀw)`, `w = ρ∘(z − b) − λ`, is the LQ problem whose
    /// Hessian is K, with the state costs `ℓ_k = h_k − Σ_r c_r w_{r,k}` (h: the tracking
    /// residual of the free response) and input costs `−σu_k`: a backward sweep of the
    /// precomputed Riccati gains for the linear terms, and a forward sweep that yields ũ and
    /// its states, hence `A ũ + b`, at once. The forward sweep also over-relaxes; the proximal
    /// step then updates z, the duals and the next w in one more pass.
    pub fn iterate(&mut self) -> bool {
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
            soft: self.soft,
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

    /// The residuals of the current iterate.
    pub fn residuals(&mut self) -> Residuals<T> {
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
}
