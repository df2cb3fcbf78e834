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
//! factored online: a Riccati recursion per axis, O(N·6³), about the cost of ten ADMM
//! iterations. The equalities are imposed by the method of multipliers on the penalty ρ_P
//! (a few backward/forward sweeps on the same factor), so the result is exact, not a penalty
//! approximation. The polished point is accepted only if it is optimal for the true problem:
//! every dropped row within its limit (and the braking disc), every multiplier of the right
//! sign. Then it is the KKT point of the convex problem, hence its optimum. Otherwise ADMM
//! goes on from where it was.
//!
//! Not polished: steps where the braking disc is active (it couples the axes, and a
//! supporting half-plane would need a joint recursion) and the soft tilt-rate mode.

use crate::predict::{chain_step, dot3};
use crate::problem::{Problem, Row, AXES, NU, NX, RICCATI_STAGE, ROWS};
use crate::real::Real;
use crate::riccati::costate_step;

/// Row values or multipliers per axis, stage and row.
pub type RowValues<T, const N: usize> = [[[T; ROWS]; N]; AXES];
/// Inputs per axis and stage.
pub type Inputs<T, const N: usize> = [[[T; NU]; N]; AXES];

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
    /// Feasibility tolerance of the dropped rows, in their units.
    pub eps_prim: T,
}

/// Workspace of the polish for horizon N: a Riccati factor per axis, the active set, and the
/// polished inputs, row values and multipliers.
#[derive(Clone, Debug)]
pub struct Polish<T, const N: usize> {
    factor: [[[T; RICCATI_STAGE]; N]; AXES],
    /// −1 lower limit active, +1 upper, 0 dropped.
    active: [[[i8; ROWS]; N]; AXES],
    /// Polished inputs.
    pub u: Inputs<T, N>,
    /// Row values of the polished inputs.
    pub rows: RowValues<T, N>,
    /// Multipliers of the active rows (0 elsewhere): positive at an upper limit.
    pub mu: RowValues<T, N>,
    d: [[T; NU]; N],
    /// Why the last attempt was rejected (for diagnostics).
    pub rejected: Rejection,
}

/// Why a polish attempt was rejected.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Rejection {
    /// Not rejected (or not tried).
    #[default]
    None,
    /// The braking disc is active.
    Disc,
    /// The factorization failed.
    Factor,
    /// The multipliers did not converge (the active rows cannot all hold).
    Multipliers,
    /// A dropped row is beyond its limit.
    Primal,
    /// An active row's multiplier has the wrong sign.
    Sign,
}

/// Method-of-multipliers rounds at most.
const ROUNDS: usize = 8;

impl<T: Real, const N: usize> Default for Polish<T, N> {
    fn default() -> Self {
        Self {
            factor: [[[T::ZERO; RICCATI_STAGE]; N]; AXES],
            active: [[[0; ROWS]; N]; AXES],
            u: [[[T::ZERO; NU]; N]; AXES],
            rows: [[[T::ZERO; ROWS]; N]; AXES],
            mu: [[[T::ZERO; ROWS]; N]; AXES],
            d: [[T::ZERO; NU]; N],
            rejected: Rejection::None,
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

impl<T: Real, const N: usize> Polish<T, N> {
    /// Polishes the iterate; true if the result is optimal for the step's problem (then
    /// `u`, `rows` and `mu` hold it).
    pub fn solve(&mut self, p: &Problem<'_, T>, it: &Iterate<'_, T, N>) -> bool {
        if N == 0 || it.penalty.len() < N {
            return false;
        }
        self.rejected = Rejection::None;
        if !self.guess(p, it) {
            self.rejected = Rejection::Disc;
            return false;
        }
        for ax in 0..AXES {
            if !self.factor_axis(p, it, ax) {
                self.rejected = Rejection::Factor;
                return false;
            }
            if !self.multipliers(p, it, ax) {
                self.rejected = Rejection::Multipliers;
                return false;
            }
        }
        match self.verify(p, it) {
            Rejection::None => true,
            why => {
                self.rejected = why;
                false
            }
        }
    }

    /// The active set from ADMM's iterate: rows its projection clamped to a limit whose box
    /// multiplier has that limit's sign. False when the braking disc is active.
    fn guess(&mut self, p: &Problem<'_, T>, it: &Iterate<'_, T, N>) -> bool {
        let id = Row::SBrk as usize;
        let radius = p.rows[id].bound;
        for k in 0..N {
            let (z0, z1) = (it.z[0][k][id], it.z[1][k][id]);
            if (z0 * z0 + z1 * z1).sqrt() >= radius * T::of(1.0 - 1e-9) {
                return false;
            }
        }
        for ax in 0..AXES {
            for k in 0..N {
                for r in 0..ROWS {
                    let bound = p.rows[r].bound;
                    let z = it.z[ax][k][r];
                    // ADMM's λ of a washout row also carries the washout gradient w·z.
                    let nu = it.lam[ax][k][r] - washout_of(r, it.washout[ax]) * z;
                    self.active[ax][k][r] = if r == id {
                        0
                    } else if z >= bound && nu > T::ZERO {
                        1
                    } else if z <= -bound && nu < T::ZERO {
                        -1
                    } else {
                        0
                    };
                    self.mu[ax][k][r] = if self.active[ax][k][r] != 0 {
                        nu
                    } else {
                        T::ZERO
                    };
                }
            }
        }
        true
    }

    /// The Riccati factor of axis `ax` for its active set.
    fn factor_axis(&mut self, p: &Problem<'_, T>, it: &Iterate<'_, T, N>, ax: usize) -> bool {
        let (a, b) = (&p.chain_a, &p.chain_b);
        // Q of the state x_{k+1} (index k).
        let q_of = |k: usize| -> [[T; NX]; NX] {
            let mut q = [[T::ZERO; NX]; NX];
            for o in &p.outputs {
                for i in 0..NX {
                    for j in 0..NX {
                        q[i][j] += o.weight * o.c[i] * o.c[j];
                    }
                }
            }
            let (w_s, w_t) = it.washout[ax];
            q[0][0] += w_s;
            q[3][3] += w_t;
            for r in 0..ROWS {
                if self.active[ax][k][r] != 0 {
                    let c = row_vector(p, r);
                    let rho = it.penalty[k][r];
                    for i in 0..NX {
                        for j in 0..NX {
                            q[i][j] += rho * c[i] * c[j];
                        }
                    }
                }
            }
            q
        };
        // A (block-diagonal chains) applied to a column, and Bᵀ applied to a vector.
        let a_col = |m: &[[T; NX]; NX], j: usize| -> [T; NX] {
            // (M A)_{:, j}: A's column j has entries in its own chain block.
            let (blk, jj) = (j / 3, j % 3);
            let mut out = [T::ZERO; NX];
            for (i, o) in out.iter_mut().enumerate() {
                for l in 0..3 {
                    *o += m[i][3 * blk + l] * a[l][jj];
                }
            }
            out
        };
        let mut pm = q_of(N - 1);
        for k in (0..N).rev() {
            // PB (6×2): B's column c is chain_b in block c.
            let pb: [[T; NU]; NX] = core::array::from_fn(|i| {
                [
                    b[0] * pm[i][0] + b[1] * pm[i][1] + b[2] * pm[i][2],
                    b[0] * pm[i][3] + b[1] * pm[i][4] + b[2] * pm[i][5],
                ]
            });
            // H = R + BᵀPB.
            let btpb = |c: usize, e: usize| {
                let o = 3 * c;
                b[0] * pb[o][e] + b[1] * pb[o + 1][e] + b[2] * pb[o + 2][e]
            };
            let h = [
                [p.input_weight[0] + btpb(0, 0), btpb(0, 1)],
                [btpb(1, 0), p.input_weight[1] + btpb(1, 1)],
            ];
            let det = h[0][0] * h[1][1] - h[0][1] * h[1][0];
            if !(h[0][0] > T::ZERO && det > T::ZERO && det.is_finite()) {
                return false;
            }
            let hinv = [
                [h[1][1] / det, -h[0][1] / det],
                [-h[1][0] / det, h[0][0] / det],
            ];
            // BᵀPA (2×6) = (PB)ᵀA.
            let mut bpa = [[T::ZERO; NX]; NU];
            for j in 0..NX {
                let (blk, jj) = (j / 3, j % 3);
                for (e, row) in bpa.iter_mut().enumerate() {
                    for l in 0..3 {
                        row[j] += pb[3 * blk + l][e] * a[l][jj];
                    }
                }
            }
            let gain: [[T; NX]; NU] = core::array::from_fn(|e| {
                core::array::from_fn(|j| -(hinv[e][0] * bpa[0][j] + hinv[e][1] * bpa[1][j]))
            });
            let st = &mut self.factor[ax][k];
            for e in 0..NU {
                st[e * NX..(e + 1) * NX].copy_from_slice(&gain[e]);
            }
            st[2 * NX] = hinv[0][0];
            st[2 * NX + 1] = hinv[0][1];
            st[2 * NX + 2] = hinv[1][0];
            st[2 * NX + 3] = hinv[1][1];
            if k >= 1 {
                // P ← Q + Aᵀ P (A + B K) = Q + AᵀPA + (BᵀPA)ᵀ K.
                let q = q_of(k - 1);
                let mut pa = [[T::ZERO; NX]; NX];
                for j in 0..NX {
                    let col = a_col(&pm, j);
                    for i in 0..NX {
                        pa[i][j] = col[i];
                    }
                }
                let mut next = [[T::ZERO; NX]; NX];
                for i in 0..NX {
                    let (blk, ii) = (i / 3, i % 3);
                    for j in 0..NX {
                        let mut v = q[i][j];
                        for l in 0..3 {
                            v += a[l][ii] * pa[3 * blk + l][j];
                        }
                        v += bpa[0][i] * gain[0][j] + bpa[1][i] * gain[1][j];
                        next[i][j] = v;
                    }
                }
                for i in 0..NX {
                    for j in 0..i {
                        let s = (next[i][j] + next[j][i]) * T::of(0.5);
                        next[i][j] = s;
                        next[j][i] = s;
                    }
                }
                pm = next;
            }
        }
        true
    }

    /// The method of multipliers on axis `ax`: solves with the current multipliers, moves
    /// them by ρ_P times the equality residual, until the active rows sit on their limits.
    fn multipliers(&mut self, p: &Problem<'_, T>, it: &Iterate<'_, T, N>, ax: usize) -> bool {
        let (a, b) = (&p.chain_a, &p.chain_b);
        let cs: [[T; NX]; ROWS] = core::array::from_fn(|r| row_vector(p, r));
        let tol = it.eps_prim * T::of(1e-3);
        for _ in 0..ROUNDS {
            // Backward sweep for the linear terms: ℓ_k = h_k + Σ_r c_r (w_r b_r + active part).
            let ell = |k: usize| -> [T; NX] {
                let mut g = it.h[ax][k];
                for r in 0..ROWS {
                    let br = it.b[ax][k][r];
                    let mut coef = washout_of(r, it.washout[ax]) * br;
                    let side = self.active[ax][k][r];
                    if side != 0 {
                        coef += it.penalty[k][r] * (br - limit_of(p, r, side)) + self.mu[ax][k][r];
                    }
                    for (gi, ci) in g.iter_mut().zip(&cs[r]) {
                        *gi += coef * *ci;
                    }
                }
                g
            };
            let mut pv = ell(N - 1);
            for k in (0..N).rev() {
                let st = &self.factor[ax][k];
                let (gain, hinv) = st.split_at(NU * NX);
                let t = [
                    b[0] * pv[0] + b[1] * pv[1] + b[2] * pv[2],
                    b[0] * pv[3] + b[1] * pv[4] + b[2] * pv[5],
                ];
                self.d[k] = [
                    -(hinv[0] * t[0] + hinv[1] * t[1]),
                    -(hinv[2] * t[0] + hinv[3] * t[1]),
                ];
                if k >= 1 {
                    pv = costate_step(a, &pv, &ell(k - 1), gain, &t);
                }
            }
            // Forward sweep: inputs, states (from x_0 = 0; b holds the free response), rows.
            let (mut tr, mut ti) = ([T::ZERO; 3], [T::ZERO; 3]);
            let mut worst = T::ZERO;
            for k in 0..N {
                let st = &self.factor[ax][k];
                let mut u = self.d[k];
                u[0] += dot3(&[st[0], st[1], st[2]], &tr) + dot3(&[st[3], st[4], st[5]], &ti);
                u[1] += dot3(&[st[6], st[7], st[8]], &tr) + dot3(&[st[9], st[10], st[11]], &ti);
                tr = chain_step(a, b, tr, u[0]);
                ti = chain_step(a, b, ti, u[1]);
                self.u[ax][k] = u;
                for r in 0..ROWS {
                    let x = if p.rows[r].chain.index() == 0 {
                        &tr
                    } else {
                        &ti
                    };
                    let y = dot3(&p.rows[r].c, x) + it.b[ax][k][r];
                    self.rows[ax][k][r] = y;
                    let side = self.active[ax][k][r];
                    if side != 0 {
                        let e = y - limit_of(p, r, side);
                        self.mu[ax][k][r] += it.penalty[k][r] * e;
                        worst = worst.max(e.abs());
                    }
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

    /// Optimality for the true problem: dropped rows and the disc within their limits, every
    /// active multiplier of its limit's sign.
    fn verify(&self, p: &Problem<'_, T>, it: &Iterate<'_, T, N>) -> Rejection {
        let id = Row::SBrk as usize;
        let radius = p.rows[id].bound;
        for k in 0..N {
            let (s0, s1) = (self.rows[0][k][id], self.rows[1][k][id]);
            if (s0 * s0 + s1 * s1).sqrt() > radius + it.eps_prim {
                return Rejection::Primal;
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
                        0 if y.abs() > bound + it.eps_prim => return Rejection::Primal,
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
