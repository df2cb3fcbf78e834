//! Polish: the exact optimum on the active set that ADMM has found (OSQP's "solution
//! polishing", here with the problem's own structure).
//!
//! ADMM identifies which limits bind long before its iterates converge. Given that guess,
//! the step's problem with the binding rows as equalities and the others dropped is an LQ
//! problem with stage-wise equality constraints on the states, whose Hessian is
//!
//! ```text
//! Q_k = Σ_o W_o c_o c_oᵀ + diag(w_s at s, w_θ at θ) + Σ_{r active at k} ρ_P c_r c_rᵀ,   R = diag(w_j, w_αj)·2/N
//! ```
//!
//! The washout weights of this step are in Q_k, so this is the one place where something is
//! factored online: a Riccati recursion, O(N·n³). The equalities are imposed by the method of
//! multipliers on the penalty ρ_P (a few backward/forward sweeps on the same factor), so the
//! result is exact, not a penalty approximation.
//!
//! **The braking disc.** Where ADMM holds `(s_brk,long, s_brk,lat)` on the circle of radius
//! R, the disc is replaced by its supporting half-plane there, `n_k·s_brk,k = R` with `n_k`
//! the outward normal at ADMM's point. That row couples the two axes, so those steps are
//! polished as one 12-state, 4-input LQ problem (about twice the per-axis cost); the others
//! axis by axis (6 states, 2 inputs each). The half-plane contains the disc, so a point that
//! satisfies the disc and is optimal on the half-planes is optimal on the disc.
//!
//! A normal off by φ leaves the polished point `R(1 − cos φ)` outside the circle, so the
//! half-planes are turned to the polished point and the problem solved again. The
//! Lagrangian's curvature of the circle, `½ ν̄/|s̄| (t·s)²` with t the tangent at the last
//! point s̄ and ν̄ its multiplier, is in Q at those stages (it couples the axes the same
//! way), which makes each turn a Newton (SQP) step on `|s| = R`: one turn almost always
//! brings the point onto the circle to 1 % of the primal tolerance.
//!
//! The polished point is accepted only if it is optimal for the true problem: every dropped
//! row within its limit (to 1 % of the primal tolerance), the disc held, every multiplier of
//! its limit's sign. Then it is the KKT point of the convex problem, hence its optimum. If
//! not, up to three working-set steps follow, as in a primal-dual active-set method: rows
//! whose multiplier has the wrong sign are dropped, dropped rows (and disc stages) the point
//! crosses are added, and the problem is solved again. If that does not verify either, ADMM
//! goes on from where it was. The soft tilt-rate mode is not polished.
//!
//! The solver calls it at ADMM iterations 1, 2, 4, …, 32 and when ADMM converges. An attempt
//! on the warm start itself (the last step's active set shifted, before any iteration) was
//! measured and dropped: it fails often enough on the slalom that its failed factorizations
//! cost more (3.2 M against 1.8 M instructions per step) than the one iteration it saves.

use crate::predict::{chain_step, dot3};
use crate::problem::{Problem, Row, AXES, NU, NX, ROWS};
use crate::real::Real;

/// Row values or multipliers per axis, stage and row.
pub type RowValues<T, const N: usize> = [[[T; ROWS]; N]; AXES];
/// Inputs per axis and stage.
pub type Inputs<T, const N: usize> = [[[T; NU]; N]; AXES];

/// States of the joint (both axes) problem.
const JOINT_X: usize = AXES * NX;
/// Inputs of the joint problem.
const JOINT_U: usize = AXES * NU;
/// Values per stage of a factor: the gain (M×S, row major) then H⁻¹ (M×M), sized for the
/// joint problem; a one-axis factor uses the first 16.
const STAGE: usize = JOINT_U * JOINT_X + JOINT_U * JOINT_U;

/// What the polish reads of an ADMM iterate and of the step.
pub struct Iterate<'a, T, const N: usize> {
    /// Tracking gradient of the free response per state, `Σ_o W_o c_o (c_o·x_k − r_k)`.
    pub h: &'a [[[T; NX]; N]; AXES],
    /// Row values of the free response.
    pub b: &'a RowValues<T, N>,
    /// Washout weights of this step, `(2/N·w_s, 2/N·w_θ)` per axis.
    pub washout: [(T, T); AXES],
    /// ADMM's row variables (at a limit exactly when the projection clamped them).
    pub z: &'a RowValues<T, N>,
    /// ADMM's duals.
    pub lam: &'a RowValues<T, N>,
    /// ρ_P per stage and row.
    pub penalty: &'a [[T; ROWS]],
    /// ADMM's primal tolerance, in the rows' units; the polish holds its points to 1 % of it.
    pub eps_prim: T,
}

/// Workspace of the polish for horizon N: a Riccati factor, the active set, and the polished
/// inputs, row values and multipliers.
#[derive(Clone, Debug)]
pub struct Polish<T, const N: usize> {
    /// One axis's factor, or the joint one (the axes are factored one after the other).
    factor: [[T; STAGE]; N],
    /// −1 lower limit active, +1 upper, 0 dropped (box rows; the disc is `disc`).
    active: [[[i8; ROWS]; N]; AXES],
    /// Stages where the disc's half-plane is held.
    disc: [bool; N],
    /// The half-plane's outward normal `n_k` per stage.
    normal: [[T; AXES]; N],
    /// The half-plane's multiplier per stage (≥ 0 at the optimum).
    nu: [T; N],
    /// The circle's curvature in the Lagrangian, `ν̄_k / |s̄_k|`, at the point the
    /// half-plane was taken at.
    kappa: [T; N],
    /// Polished inputs.
    pub u: Inputs<T, N>,
    /// Row values of the polished inputs.
    pub rows: RowValues<T, N>,
    /// Multipliers of the active rows (0 elsewhere): positive at an upper limit. The disc
    /// rows carry `ν_k n_k`.
    pub mu: RowValues<T, N>,
    d: [[T; JOINT_U]; N],
    /// Why the last attempt was rejected (for diagnostics).
    pub rejected: Rejection,
    /// Whether the last attempt held the disc (solved the joint problem).
    pub joint: bool,
    /// Method-of-multipliers rounds of the last attempt (summed over the blocks).
    pub rounds: u32,
    /// Times the last attempt turned the half-planes.
    pub turns: u32,
    /// Working-set steps of the last attempt.
    pub working_set_steps: u32,
}

/// Why a polish attempt was rejected.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Rejection {
    /// Not rejected (or not tried).
    #[default]
    None,
    /// The factorization failed.
    Factor,
    /// The multipliers did not converge (the active rows cannot all hold).
    Multipliers,
    /// A dropped row is beyond its limit, or the disc is left.
    Primal,
    /// An active row's multiplier has the wrong sign.
    Sign,
}

/// Method-of-multipliers rounds at most.
const ROUNDS: usize = 8;
/// Solves of the joint problem at most, each with the half-planes turned to the last point.
const TURNS: usize = 3;
/// Working-set steps (wrong-sign limits dropped, crossed ones added, solved again) at most
/// per attempt.
const WORKING_SET_STEPS: usize = 3;

impl<T: Real, const N: usize> Default for Polish<T, N> {
    fn default() -> Self {
        Self {
            factor: [[T::ZERO; STAGE]; N],
            active: [[[0; ROWS]; N]; AXES],
            disc: [false; N],
            normal: [[T::ZERO; AXES]; N],
            nu: [T::ZERO; N],
            kappa: [T::ZERO; N],
            u: [[[T::ZERO; NU]; N]; AXES],
            rows: [[[T::ZERO; ROWS]; N]; AXES],
            mu: [[[T::ZERO; ROWS]; N]; AXES],
            d: [[T::ZERO; JOINT_U]; N],
            rejected: Rejection::None,
            joint: false,
            rounds: 0,
            turns: 0,
            working_set_steps: 0,
        }
    }
}

/// The 6-vector of a row on the axis state `[s, v, a, θ, ω, α]`.
fn row_vector<T: Real>(p: &Problem<'_, T>, r: usize) -> [T; NX] {
    let spec = &p.rows[r];
    let o = 3 * spec.chain.index();
    let mut c = [T::ZERO; NX];
    c[o..o + 3].copy_from_slice(&spec.c);
    c
}

/// The limit an active row sits on: `+bound` for `side > 0`, `−bound` otherwise.
fn limit_of<T: Real>(p: &Problem<'_, T>, r: usize, side: i8) -> T {
    if side > 0 {
        p.rows[r].bound
    } else {
        -p.rows[r].bound
    }
}

/// The washout weight on row `r` of axis weights `(w_s, w_θ)`, zero for other rows.
fn washout_of<T: Real>(r: usize, w: (T, T)) -> T {
    if r == Row::S as usize {
        w.0
    } else if r == Row::Theta as usize {
        w.1
    } else {
        T::ZERO
    }
}

/// The half-plane row on the joint state for the normal `n`: `g` with `g·x = n·s_brk`
/// (free response excluded).
fn disc_row<T: Real, const S: usize>(p: &Problem<'_, T>, n: [T; AXES]) -> [T; S] {
    let c = row_vector(p, Row::SBrk as usize);
    let mut g = [T::ZERO; S];
    for ax in 0..S / NX {
        for i in 0..NX {
            g[NX * ax + i] = n[ax] * c[i];
        }
    }
    g
}

/// The tangent of the circle at normal `n`, `t = (−n₁, n₀)`.
fn tangent<T: Real>(n: [T; AXES]) -> [T; AXES] {
    [-n[1], n[0]]
}

/// The inverse of a symmetric positive definite M×M matrix by Cholesky; None if it is not.
fn spd_inverse<T: Real, const M: usize>(h: &[[T; M]; M]) -> Option<[[T; M]; M]> {
    let mut l = [[T::ZERO; M]; M];
    for i in 0..M {
        for j in 0..=i {
            let mut s = h[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                if !(s > T::ZERO && s.is_finite()) {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut inv = [[T::ZERO; M]; M];
    for col in 0..M {
        // L y = e_col, then Lᵀ x = y.
        let mut y = [T::ZERO; M];
        for i in 0..M {
            let mut s = if i == col { T::ONE } else { T::ZERO };
            for k in 0..i {
                s -= l[i][k] * y[k];
            }
            y[i] = s / l[i][i];
        }
        for i in (0..M).rev() {
            let mut s = y[i];
            for k in i + 1..M {
                s -= l[k][i] * inv[k][col];
            }
            inv[i][col] = s / l[i][i];
        }
    }
    Some(inv)
}

impl<T: Real, const N: usize> Polish<T, N> {
    /// Polishes the iterate; true if the result is optimal for the step's problem (then
    /// `u`, `rows` and `mu` hold it).
    pub fn solve(&mut self, p: &Problem<'_, T>, it: &Iterate<'_, T, N>) -> bool {
        if N == 0 || it.penalty.len() < N {
            return false;
        }
        self.rejected = Rejection::None;
        self.rounds = 0;
        self.turns = 0;
        self.working_set_steps = 0;
        self.joint = self.guess(p, it);
        let tight = it.eps_prim * T::of(1e-2);
        let mut why = Rejection::None;
        for step in 0..=WORKING_SET_STEPS {
            why = if self.joint {
                self.solve_joint(p, it)
            } else {
                (0..AXES)
                    .map(|ax| self.solve_block::<NX, NU>(p, it, ax))
                    .find(|why| *why != Rejection::None)
                    .unwrap_or(Rejection::None)
            };
            if why != Rejection::None {
                break;
            }
            why = self.verify(p, tight);
            // A working-set step: a limit whose multiplier has the wrong sign is not binding,
            // a dropped one the point crosses is.
            if why == Rejection::None
                || step == WORKING_SET_STEPS
                || !self.update_working_set(p, tight)
            {
                break;
            }
            self.working_set_steps += 1;
            self.joint = self.disc.iter().any(|d| *d);
        }
        self.rejected = why;
        if why != Rejection::None {
            return false;
        }
        let id = Row::SBrk as usize;
        for k in 0..N {
            for ax in 0..AXES {
                self.mu[ax][k][id] = if self.disc[k] {
                    self.nu[k] * self.normal[k][ax]
                } else {
                    T::ZERO
                };
            }
        }
        true
    }

    /// The joint problem, with the half-planes turned to the polished point's direction
    /// until it is on the circle to 1 % of the primal tolerance. With the circle's curvature
    /// `ν/|s̄|` along the tangent in Q (module doc) each turn is a Newton (SQP) step on the
    /// disc, so one turn is almost always enough.
    fn solve_joint(&mut self, p: &Problem<'_, T>, it: &Iterate<'_, T, N>) -> Rejection {
        let id = Row::SBrk as usize;
        let radius = p.rows[id].bound;
        let tol = it.eps_prim * T::of(1e-2);
        let mut why = Rejection::None;
        for _ in 0..TURNS {
            why = self.solve_block::<JOINT_X, JOINT_U>(p, it, 0);
            if why != Rejection::None {
                return why;
            }
            let mut worst = T::ZERO;
            for k in 0..N {
                if !self.disc[k] {
                    continue;
                }
                let s = [self.rows[0][k][id], self.rows[1][k][id]];
                let norm = (s[0] * s[0] + s[1] * s[1]).sqrt();
                worst = worst.max(norm - radius);
                if norm > T::ZERO {
                    self.normal[k] = [s[0] / norm, s[1] / norm];
                    self.kappa[k] = self.nu[k].max(T::ZERO) / norm;
                }
            }
            if worst <= tol {
                return Rejection::None;
            }
            self.turns += 1;
            why = Rejection::Primal;
        }
        why
    }

    /// The working-set step: drops the active rows and half-planes whose multiplier has the
    /// wrong sign, adds the dropped rows (and disc stages) the point crosses by more than
    /// `tol`. False if nothing changed.
    fn update_working_set(&mut self, p: &Problem<'_, T>, tol: T) -> bool {
        let id = Row::SBrk as usize;
        let radius = p.rows[id].bound;
        let mut changed = false;
        for k in 0..N {
            let s = [self.rows[0][k][id], self.rows[1][k][id]];
            let norm = (s[0] * s[0] + s[1] * s[1]).sqrt();
            if self.disc[k] && self.nu[k] < T::ZERO {
                self.disc[k] = false;
                self.nu[k] = T::ZERO;
                self.kappa[k] = T::ZERO;
                changed = true;
            } else if !self.disc[k] && norm > radius + tol {
                self.disc[k] = true;
                self.normal[k] = [s[0] / norm, s[1] / norm];
                self.nu[k] = T::ZERO;
                self.kappa[k] = T::ZERO;
                changed = true;
            }
            for ax in 0..AXES {
                for r in 0..ROWS {
                    if r == id {
                        continue;
                    }
                    let side = self.active[ax][k][r];
                    let (mu, y, bound) = (self.mu[ax][k][r], self.rows[ax][k][r], p.rows[r].bound);
                    if (side > 0 && mu < T::ZERO) || (side < 0 && mu > T::ZERO) {
                        self.active[ax][k][r] = 0;
                        self.mu[ax][k][r] = T::ZERO;
                        changed = true;
                    } else if side == 0 && y.abs() > bound + tol {
                        self.active[ax][k][r] = if y > T::ZERO { 1 } else { -1 };
                        changed = true;
                    }
                }
            }
        }
        changed
    }

    /// Factors and solves the block of `S / 6` axes starting at axis `first`.
    fn solve_block<const S: usize, const M: usize>(
        &mut self,
        p: &Problem<'_, T>,
        it: &Iterate<'_, T, N>,
        first: usize,
    ) -> Rejection {
        if !self.factor::<S, M>(p, it, first) {
            Rejection::Factor
        } else if !self.multipliers::<S, M>(p, it, first) {
            Rejection::Multipliers
        } else {
            Rejection::None
        }
    }

    /// The active set from ADMM's iterate: rows its projection clamped to a limit whose
    /// multiplier has that limit's sign, and the stages where it holds the braking disc
    /// with a positive multiplier. True if the disc is held anywhere (a joint problem).
    fn guess(&mut self, p: &Problem<'_, T>, it: &Iterate<'_, T, N>) -> bool {
        let id = Row::SBrk as usize;
        let radius = p.rows[id].bound;
        let mut joint = false;
        for k in 0..N {
            let z = [it.z[0][k][id], it.z[1][k][id]];
            let norm = (z[0] * z[0] + z[1] * z[1]).sqrt();
            self.disc[k] = false;
            self.nu[k] = T::ZERO;
            self.normal[k] = [T::ZERO; AXES];
            self.kappa[k] = T::ZERO;
            if norm >= radius * T::of(1.0 - 1e-9) && norm > T::ZERO {
                let n = [z[0] / norm, z[1] / norm];
                let nu = it.lam[0][k][id] * n[0] + it.lam[1][k][id] * n[1];
                if nu > T::ZERO {
                    self.disc[k] = true;
                    self.normal[k] = n;
                    self.nu[k] = nu;
                    self.kappa[k] = nu / norm;
                    joint = true;
                }
            }
        }
        for ax in 0..AXES {
            for k in 0..N {
                for r in 0..ROWS {
                    let bound = p.rows[r].bound;
                    let z = it.z[ax][k][r];
                    // ADMM's λ of a washout row also carries the washout gradient w·z.
                    let nu = it.lam[ax][k][r] - washout_of(r, it.washout[ax]) * z;
                    let side = if r == id {
                        0
                    } else if z >= bound && nu > T::ZERO {
                        1
                    } else if z <= -bound && nu < T::ZERO {
                        -1
                    } else {
                        0
                    };
                    self.active[ax][k][r] = side;
                    self.mu[ax][k][r] = if side != 0 { nu } else { T::ZERO };
                }
            }
        }
        joint
    }

    /// The Riccati factor of the block of `S / 6` axes from `first` (S states, M inputs;
    /// input m drives chain m, whose states are 3m..3m+3), for its active set.
    fn factor<const S: usize, const M: usize>(
        &mut self,
        p: &Problem<'_, T>,
        it: &Iterate<'_, T, N>,
        first: usize,
    ) -> bool {
        let (a, b) = (&p.chain_a, &p.chain_b);
        let mut tracking = [[T::ZERO; NX]; NX];
        for o in &p.outputs {
            for i in 0..NX {
                for j in 0..NX {
                    tracking[i][j] += o.weight * o.c[i] * o.c[j];
                }
            }
        }
        let cs: [[T; NX]; ROWS] = core::array::from_fn(|r| row_vector(p, r));
        // Q of the state x_{k+1} (index k).
        let q_of = |k: usize| -> [[T; S]; S] {
            let mut q = [[T::ZERO; S]; S];
            for blk in 0..S / NX {
                let (ax, o) = (first + blk, NX * blk);
                let mut add = |c: &[T; NX], w: T| {
                    for i in 0..NX {
                        for j in 0..NX {
                            q[o + i][o + j] += w * c[i] * c[j];
                        }
                    }
                };
                for (r, c) in cs.iter().enumerate() {
                    if self.active[ax][k][r] != 0 {
                        add(c, it.penalty[k][r]);
                    }
                }
                for i in 0..NX {
                    for j in 0..NX {
                        q[o + i][o + j] += tracking[i][j];
                    }
                }
                let (w_s, w_t) = it.washout[ax];
                q[o][o] += w_s;
                q[o + 3][o + 3] += w_t;
            }
            if S == JOINT_X && self.disc[k] {
                let g = disc_row::<T, S>(p, self.normal[k]);
                let tau = disc_row::<T, S>(p, tangent(self.normal[k]));
                let (rho, kappa) = (it.penalty[k][Row::SBrk as usize], self.kappa[k]);
                for i in 0..S {
                    for j in 0..S {
                        q[i][j] += rho * g[i] * g[j] + kappa * tau[i] * tau[j];
                    }
                }
            }
            q
        };
        let mut pm = q_of(N - 1);
        for k in (0..N).rev() {
            // PB (S×M): B's column m is chain_b in chain m.
            let pb: [[T; M]; S] = core::array::from_fn(|i| {
                core::array::from_fn(|m| {
                    b[0] * pm[i][3 * m] + b[1] * pm[i][3 * m + 1] + b[2] * pm[i][3 * m + 2]
                })
            });
            // H = R + BᵀPB.
            let h: [[T; M]; M] = core::array::from_fn(|m| {
                core::array::from_fn(|e| {
                    let v = b[0] * pb[3 * m][e] + b[1] * pb[3 * m + 1][e] + b[2] * pb[3 * m + 2][e];
                    if m == e {
                        v + p.input_weight[m % NU]
                    } else {
                        v
                    }
                })
            });
            let Some(hinv) = spd_inverse(&h) else {
                return false;
            };
            // BᵀPA (M×S) = (PB)ᵀA, A block-diagonal in 3×3 chains.
            let bpa: [[T; S]; M] = core::array::from_fn(|m| {
                core::array::from_fn(|j| {
                    let (c, jj) = (j / 3, j % 3);
                    pb[3 * c][m] * a[0][jj]
                        + pb[3 * c + 1][m] * a[1][jj]
                        + pb[3 * c + 2][m] * a[2][jj]
                })
            });
            let gain: [[T; S]; M] = core::array::from_fn(|m| {
                core::array::from_fn(|j| {
                    let mut v = T::ZERO;
                    for e in 0..M {
                        v -= hinv[m][e] * bpa[e][j];
                    }
                    v
                })
            });
            let st = &mut self.factor[k];
            for m in 0..M {
                st[m * S..(m + 1) * S].copy_from_slice(&gain[m]);
                st[M * S + m * M..M * S + (m + 1) * M].copy_from_slice(&hinv[m]);
            }
            if k >= 1 {
                // P ← Q + Aᵀ P A + (BᵀPA)ᵀ K.
                let pa: [[T; S]; S] = core::array::from_fn(|i| {
                    core::array::from_fn(|j| {
                        let (c, jj) = (j / 3, j % 3);
                        pm[i][3 * c] * a[0][jj]
                            + pm[i][3 * c + 1] * a[1][jj]
                            + pm[i][3 * c + 2] * a[2][jj]
                    })
                });
                let q = q_of(k - 1);
                let mut next = [[T::ZERO; S]; S];
                for i in 0..S {
                    let (c, ii) = (i / 3, i % 3);
                    for j in i..S {
                        let mut v = q[i][j]
                            + a[0][ii] * pa[3 * c][j]
                            + a[1][ii] * pa[3 * c + 1][j]
                            + a[2][ii] * pa[3 * c + 2][j];
                        for m in 0..M {
                            v += bpa[m][i] * gain[m][j];
                        }
                        next[i][j] = v;
                        next[j][i] = v;
                    }
                }
                pm = next;
            }
        }
        true
    }

    /// The method of multipliers on the block of `S / 6` axes from `first`: solves with the
    /// current multipliers, moves them by ρ_P times the equality residual, until the active
    /// rows (and half-planes) sit on their limits.
    fn multipliers<const S: usize, const M: usize>(
        &mut self,
        p: &Problem<'_, T>,
        it: &Iterate<'_, T, N>,
        first: usize,
    ) -> bool {
        let (a, b) = (&p.chain_a, &p.chain_b);
        let cs: [[T; NX]; ROWS] = core::array::from_fn(|r| row_vector(p, r));
        let id = Row::SBrk as usize;
        let radius = p.rows[id].bound;
        let joint = S == JOINT_X;
        let tol = it.eps_prim * T::of(1e-3);
        for _ in 0..ROUNDS {
            self.rounds += 1;
            // Linear state costs: ℓ_k = h_k + Σ_r c_r (w_r b_r + active part) + half-plane.
            let ell = |k: usize| -> [T; S] {
                let mut g = [T::ZERO; S];
                for blk in 0..S / NX {
                    let (ax, o) = (first + blk, NX * blk);
                    g[o..o + NX].copy_from_slice(&it.h[ax][k]);
                    for (r, c) in cs.iter().enumerate() {
                        let br = it.b[ax][k][r];
                        let mut coef = washout_of(r, it.washout[ax]) * br;
                        let side = self.active[ax][k][r];
                        if side != 0 {
                            coef +=
                                it.penalty[k][r] * (br - limit_of(p, r, side)) + self.mu[ax][k][r];
                        }
                        for i in 0..NX {
                            g[o + i] += coef * c[i];
                        }
                    }
                }
                if joint && self.disc[k] {
                    let n = self.normal[k];
                    let nb = n[0] * it.b[0][k][id] + n[1] * it.b[1][k][id];
                    let coef = it.penalty[k][id] * (nb - radius) + self.nu[k];
                    let row = disc_row::<T, S>(p, n);
                    // Curvature ½κ(t·s)², s = c·x + b: its linear part in x.
                    let t = tangent(n);
                    let tb = t[0] * it.b[0][k][id] + t[1] * it.b[1][k][id];
                    let tau = disc_row::<T, S>(p, t);
                    for ((gi, ri), ti) in g.iter_mut().zip(&row).zip(&tau) {
                        *gi += coef * *ri + self.kappa[k] * tb * *ti;
                    }
                }
                g
            };
            // Backward sweep: p_k = ℓ_k + Aᵀp_{k+1} + K_kᵀ t_k, d_k = −H_k⁻¹ t_k.
            let mut pv = ell(N - 1);
            for k in (0..N).rev() {
                let st = &self.factor[k];
                let t: [T; M] = core::array::from_fn(|m| {
                    b[0] * pv[3 * m] + b[1] * pv[3 * m + 1] + b[2] * pv[3 * m + 2]
                });
                for m in 0..M {
                    let mut v = T::ZERO;
                    for e in 0..M {
                        v -= st[M * S + m * M + e] * t[e];
                    }
                    self.d[k][m] = v;
                }
                if k >= 1 {
                    let l = ell(k - 1);
                    pv = core::array::from_fn(|i| {
                        let (c, ii) = (i / 3, i % 3);
                        let mut v = l[i]
                            + a[0][ii] * pv[3 * c]
                            + a[1][ii] * pv[3 * c + 1]
                            + a[2][ii] * pv[3 * c + 2];
                        for m in 0..M {
                            v += st[m * S + i] * t[m];
                        }
                        v
                    });
                }
            }
            // Forward sweep: inputs, states (from x_0 = 0; b holds the free response), rows.
            let mut x = [T::ZERO; S];
            let mut worst = T::ZERO;
            for k in 0..N {
                let st = &self.factor[k];
                let u: [T; M] = core::array::from_fn(|m| {
                    let mut v = self.d[k][m];
                    for j in 0..S {
                        v += st[m * S + j] * x[j];
                    }
                    v
                });
                for (m, um) in u.iter().enumerate() {
                    let next = chain_step(a, b, [x[3 * m], x[3 * m + 1], x[3 * m + 2]], *um);
                    x[3 * m..3 * m + 3].copy_from_slice(&next);
                }
                for blk in 0..S / NX {
                    let (ax, o) = (first + blk, NX * blk);
                    self.u[ax][k] = [u[NU * blk], u[NU * blk + 1]];
                    for r in 0..ROWS {
                        let c0 = o + 3 * p.rows[r].chain.index();
                        let y = dot3(&p.rows[r].c, &[x[c0], x[c0 + 1], x[c0 + 2]]) + it.b[ax][k][r];
                        self.rows[ax][k][r] = y;
                        let side = self.active[ax][k][r];
                        if side != 0 {
                            let e = y - limit_of(p, r, side);
                            self.mu[ax][k][r] += it.penalty[k][r] * e;
                            worst = worst.max(e.abs());
                        }
                    }
                }
                if joint && self.disc[k] {
                    let n = self.normal[k];
                    let e = n[0] * self.rows[0][k][id] + n[1] * self.rows[1][k][id] - radius;
                    self.nu[k] += it.penalty[k][id] * e;
                    worst = worst.max(e.abs());
                }
            }
            if !worst.is_finite() {
                return false;
            }
            if worst <= tol {
                return true;
            }
        }
        false
    }

    /// Optimality for the true problem: dropped rows and the disc within their limits (to
    /// `tol`), every active multiplier of its limit's sign.
    fn verify(&self, p: &Problem<'_, T>, tol: T) -> Rejection {
        let id = Row::SBrk as usize;
        let radius = p.rows[id].bound;
        for k in 0..N {
            let (s0, s1) = (self.rows[0][k][id], self.rows[1][k][id]);
            if (s0 * s0 + s1 * s1).sqrt() > radius + tol {
                return Rejection::Primal;
            }
            if self.disc[k] && self.nu[k] < T::ZERO {
                return Rejection::Sign;
            }
            for ax in 0..AXES {
                if !self.u[ax][k].iter().all(|v| v.is_finite()) {
                    return Rejection::Factor;
                }
                for r in 0..ROWS {
                    if r == id {
                        continue;
                    }
                    let y = self.rows[ax][k][r];
                    let bound = p.rows[r].bound;
                    match self.active[ax][k][r] {
                        0 if y.abs() > bound + tol => return Rejection::Primal,
                        1 if self.mu[ax][k][r] < T::ZERO => return Rejection::Sign,
                        -1 if self.mu[ax][k][r] > T::ZERO => return Rejection::Sign,
                        _ => {}
                    }
                }
            }
        }
        Rejection::None
    }
}
