//! The exact solution on a working set: an LQ problem with equality constraints on the
//! states, solved by a Riccati recursion that eliminates them stage by stage.
//!
//! The problem of one block of chains (one axis: S = 6, M = 2; both axes: S = 12, M = 4) is
//!
//! ```text
//! minimise   Σ_k  ½ x_{k+1}ᵀ Q_k x_{k+1} + q_kᵀ x_{k+1} + ½ u_kᵀ R u_k
//! subject to x_{k+1} = A x_k + B u_k,   x_0 given,   Φ_k x_{k+1} = d_k   (the working set)
//! ```
//!
//! Going backward with the cost-to-go `W_{k+1}(x) = ½xᵀPx + pᵀx` (stage cost of x_{k+1}
//! included), stage k minimises `½uᵀRu + W_{k+1}(Ax + Bu)` subject to its equalities on
//! x_{k+1}: the working set's rows at stage k and the *constraint-to-go* Γ_{k+1} that later
//! stages could not meet with their own inputs (Laine and Tomlin 2019). Their input parts
//! `E = Φ B` are orthonormalised with pivoting: the rows with an independent input part
//! (the pivots, at most M) fix inputs at this stage; the rest have no input part left and
//! are constraints on x_k, `Γ_k = Ψ A`, passed on to stage k − 1. With
//! `H = R + BᵀPB`, `G = BᵀPA`, `h = Bᵀp` and the pivots `E u = e − F x` (F = ΠA):
//!
//! ```text
//! ν   = S_E⁻¹ (D x + δ),             S_E = E H⁻¹ Eᵀ,   D = F − E H⁻¹ G,   δ = −E H⁻¹ h − e
//! u   = K x + κ,                     K = −H⁻¹ (G + Eᵀ N_ν),   κ = −H⁻¹ (h + Eᵀ n_ν)
//! P'  = AᵀPA + GᵀK + FᵀN_ν,          p' = Aᵀp + Gᵀκ + Fᵀn_ν
//! ```
//!
//! with `ν = N_ν x + n_ν` the multipliers of the pivots. Every operation is a small dense
//! product, a Cholesky of H (M×M) or of S_E (at most M×M) and no penalty, so it holds in
//! f32 as in f64. Γ_0 must hold at the measured state, or the working set is infeasible.
//!
//! Multipliers of the working set's own rows follow from the pivots' ν by the same
//! elimination run forward: each stage's rows and carried constraints are combinations of
//! its pivots and remainders (the remainders' multipliers being those of Γ_k, found at
//! stage k − 1), so `(μ, η_{k+1}) = Cᵀ (ν_k, η_k)` with C the stage's elimination
//! coefficients and η_0 = 0.

use super::dense::{
    cholesky_into, dot, solve_lower, solve_lower_from, solve_upper_t, solve_upper_t_from,
    ChainModel,
};
use crate::real::Real;

/// One equality of a stage, `φ·x_{k+1} = d`, on the block's next state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Equality<T, const S: usize> {
    /// The functional φ.
    pub phi: [T; S],
    /// The target d.
    pub d: T,
}

/// At most P equalities of one stage.
#[derive(Clone, Copy, Debug)]
pub struct Equalities<T, const S: usize, const P: usize> {
    list: [Equality<T, S>; P],
    len: usize,
}

impl<T: Real, const S: usize, const P: usize> Default for Equalities<T, S, P> {
    fn default() -> Self {
        Self {
            list: [Equality {
                phi: [T::ZERO; S],
                d: T::ZERO,
            }; P],
            len: 0,
        }
    }
}

impl<T: Real, const S: usize, const P: usize> Equalities<T, S, P> {
    /// Appends an equality; false if P are already held.
    pub fn push(&mut self, e: Equality<T, S>) -> bool {
        if self.len == P {
            return false;
        }
        self.list[self.len] = e;
        self.len += 1;
        true
    }

    /// Empties the list.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// The equalities held.
    pub fn as_slice(&self) -> &[Equality<T, S>] {
        &self.list[..self.len]
    }

    /// How many are held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether none are held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// Why a working set could not be solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LqError {
    /// `R + BᵀPB` or the pivots' `E H⁻¹ Eᵀ` lost positive definiteness (numerical).
    NotPositiveDefinite,
    /// More equalities meet at one stage than the workspace holds.
    TooManyConstraints,
    /// The equalities contradict each other, or the measured state.
    Inconsistent,
    /// The meter of [`EqualityLq::factor_from`] stopped the pass (the work budget ran out).
    OutOfBudget,
    /// A value became NaN or infinite.
    NonFinite,
}

/// Relative tolerances of the elimination (documented defaults in
/// [`Tolerances::for_precision`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances<T> {
    /// A row whose input part cancels below this fraction of its own is a remainder.
    pub rank: T,
    /// A row that cancels below this fraction of its own norm is dependent (dropped if its
    /// target cancels too, else the set is inconsistent).
    pub dependent: T,
    /// A dependent row's target, or Γ_0 at the measured state, must vanish to this fraction
    /// of the values that made it.
    pub consistent: T,
}

impl<T: Real> Tolerances<T> {
    /// 1e-9 / 1e-9 / 1e-8 where `T` resolves 1 + 1e-10 (f64); 1e-4 / 1e-4 / 1e-3 in f32.
    pub fn for_precision() -> Self {
        if T::ONE + T::of(1e-10) != T::ONE {
            Self {
                rank: T::of(1e-9),
                dependent: T::of(1e-9),
                consistent: T::of(1e-8),
            }
        } else {
            Self {
                rank: T::of(1e-4),
                dependent: T::of(1e-4),
                consistent: T::of(1e-3),
            }
        }
    }
}

/// What the backward pass keeps of one stage.
#[derive(Clone, Copy, Debug)]
struct Stage<T, const S: usize, const M: usize, const P: usize> {
    /// Feedback `K` (M×S) and feed-forward `κ`.
    gain: [[T; S]; M],
    ff: [T; M],
    /// The pivots' multipliers `ν = N_ν x + n_ν` (first `pivots` rows).
    nu_gain: [[T; S]; M],
    nu_ff: [T; M],
    pivots: usize,
    remainders: usize,
    originals: usize,
    carried: usize,
    /// The final rows (pivots, then remainders), as indices into `coef`.
    order: [usize; P],
    /// Per combined row index: the final row it became, as a combination of the combined
    /// rows (the stage's own, then the carried ones).
    coef: [[T; P]; P],
    /// What [`EqualityLq::resolve`] reads: the Cholesky factor L of H, `Z = L⁻¹Eᵀ`, the
    /// factor L_E of S_E, `G = BᵀPA` and `F = ΠA` (first `pivots` rows).
    l: [[T; M]; M],
    z: [[T; M]; M],
    le: [[T; M]; M],
    g: [[T; S]; M],
    f: [[T; S]; M],
}

impl<T: Real, const S: usize, const M: usize, const P: usize> Default for Stage<T, S, M, P> {
    fn default() -> Self {
        Self {
            gain: [[T::ZERO; S]; M],
            ff: [T::ZERO; M],
            nu_gain: [[T::ZERO; S]; M],
            nu_ff: [T::ZERO; M],
            pivots: 0,
            remainders: 0,
            originals: 0,
            carried: 0,
            order: [0; P],
            coef: [[T::ZERO; P]; P],
            l: [[T::ZERO; M]; M],
            z: [[T::ZERO; M]; M],
            le: [[T::ZERO; M]; M],
            g: [[T::ZERO; S]; M],
            f: [[T::ZERO; S]; M],
        }
    }
}

/// The stage's input block after [`Stage::factor_inputs`]: `W = L⁻¹G` and `w = L⁻¹h`, so
/// that `GᵀH⁻¹G = WᵀW`.
struct InputBlock<T, const S: usize, const M: usize> {
    w: [[T; S]; M],
    wv: [[T; 1]; M],
}

impl<T: Real, const S: usize, const M: usize, const P: usize> Stage<T, S, M, P> {
    /// The stage problem in the inputs: `H = R + BᵀPB = L Lᵀ`, `G = BᵀPA` (kept), `h = Bᵀp`.
    /// Row m of `BᵀP` combines three rows of P (symmetric), so it is built row-wise.
    #[inline(always)]
    fn factor_inputs(
        &mut self,
        chain: &ChainModel<T>,
        r: &[T; M],
        pm: &[[T; S]; S],
        pv: &[T; S],
        inputs: &mut InputBlock<T, S, M>,
    ) -> Result<(), LqError> {
        let b = &chain.b;
        let mut h = [[T::ZERO; M]; M];
        for m in 0..M {
            let (r0, r1, r2) = (&pm[3 * m], &pm[3 * m + 1], &pm[3 * m + 2]);
            let mut btp = [T::ZERO; S];
            for j in 0..S {
                btp[j] = b[0] * r0[j] + b[1] * r1[j] + b[2] * r2[j];
            }
            h[m] = chain.phi_b(&btp);
            h[m][m] += r[m];
            self.g[m] = chain.phi_a(&btp);
        }
        let hv: [T; M] = chain.phi_b(pv);
        if !cholesky_into(&h, M, &mut self.l) {
            return Err(LqError::NotPositiveDefinite);
        }
        solve_lower_from(&self.l, M, &self.g, &mut inputs.w);
        // w = L⁻¹h, as a one-column system.
        for m in 0..M {
            inputs.wv[m][0] = hv[m];
        }
        solve_lower(&self.l, M, &mut inputs.wv);
        Ok(())
    }

    /// The pivots `E u = e − F x` (orthonormal E rows, from [`eliminate`]): `Z = L⁻¹Eᵀ`,
    /// `S_E = ZᵀZ = L_E L_Eᵀ`, `D = F − ZᵀW`, `δ = −Zᵀw − e`, `Y = L_E⁻¹D`, `y = L_E⁻¹δ`, and
    /// the multipliers' law `N_ν = L_E⁻ᵀY`, `n_ν = L_E⁻ᵀy` (kept). Writes Y into `y` (its rows past
    /// the pivots are not written, and not read). Only the first `pivots` rows of F, N_ν, n_ν and columns of Z are
    /// read later.
    #[inline(always)]
    fn factor_pivots(
        &mut self,
        chain: &ChainModel<T>,
        inputs: &InputBlock<T, S, M>,
        e: &[[T; M]; P],
        phi: &[[T; S]; P],
        d: &[T; P],
        y: &mut [[T; S]; M],
    ) -> Result<(), LqError> {
        let (q, ord) = (self.pivots, self.order);
        let (w, wv) = (&inputs.w, &inputs.wv);
        if q == 0 {
            return Ok(());
        }
        let z = &mut self.z; // Z (M×q), column i = L⁻¹ e_i
        *z = [[T::ZERO; M]; M];
        for i in 0..q {
            for m in 0..M {
                z[m][i] = e[ord[i]][m];
            }
        }
        solve_lower(&self.l, M, z);
        let z = &self.z;
        let mut se = [[T::ZERO; M]; M];
        for i in 0..q {
            for j in 0..=i {
                let mut v = T::ZERO;
                for zm in z {
                    v += zm[i] * zm[j];
                }
                se[i][j] = v;
                se[j][i] = v;
            }
        }
        if !cholesky_into(&se, q, &mut self.le) {
            return Err(LqError::NotPositiveDefinite);
        }
        let mut yv = [[T::ZERO; 1]; M];
        for i in 0..q {
            let oi = ord[i];
            self.f[i] = chain.phi_a(&phi[oi]);
            let mut zw = T::ZERO;
            for m in 0..M {
                zw += z[m][i] * wv[m][0];
            }
            for c in 0..S {
                let mut v = T::ZERO;
                for m in 0..M {
                    v += z[m][i] * w[m][c];
                }
                y[i][c] = self.f[i][c] - v;
            }
            yv[i][0] = -zw - d[oi];
        }
        solve_lower(&self.le, q, y);
        solve_lower(&self.le, q, &mut yv);
        solve_upper_t_from(&self.le, q, y, &mut self.nu_gain);
        solve_upper_t(&self.le, q, &mut yv);
        for i in 0..q {
            self.nu_ff[i] = yv[i][0];
        }
        Ok(())
    }

    /// The input law `u = K x + κ`: `K = −L⁻ᵀ(W + Z N_ν)`, `κ = −L⁻ᵀ(w + Z n_ν)`, negated
    /// first (exactly: the substitution is odd in its right-hand side).
    #[inline(always)]
    fn set_gains(&mut self, inputs: &InputBlock<T, S, M>) {
        let q = self.pivots;
        let mut ffc = [[T::ZERO; 1]; M];
        for m in 0..M {
            for c in 0..S {
                self.gain[m][c] = -inputs.w[m][c];
            }
            ffc[m][0] = -inputs.wv[m][0];
            for i in 0..q {
                let zi = self.z[m][i];
                for c in 0..S {
                    self.gain[m][c] -= zi * self.nu_gain[i][c];
                }
                ffc[m][0] -= zi * self.nu_ff[i];
            }
        }
        solve_upper_t(&self.l, M, &mut self.gain);
        solve_upper_t(&self.l, M, &mut ffc);
        for m in 0..M {
            self.ff[m] = ffc[m][0];
        }
    }

    /// The cost-to-go of x_k into `out`: `P' = AᵀPA − WᵀW + YᵀY` (upper triangle, then
    /// mirrored), and its linear part ([`Stage::linear_to_go`]). `P'` is also written over
    /// `pm` (the next stage's P, read first), where the stage before starts from it.
    #[inline(always)]
    fn cost_to_go(
        &self,
        chain: &ChainModel<T>,
        pm: &mut [[T; S]; S],
        pv: &[T; S],
        inputs: &InputBlock<T, S, M>,
        y: &[[T; S]; M],
        out: &mut CostToGo<T, S>,
    ) -> Result<(), LqError> {
        let (q, w) = (self.pivots, &inputs.w);
        chain.at_p_a_upper_into(pm, &mut out.p);
        match q {
            0 => downdate_upper::<T, S, M, 0>(&mut out.p, w, y, pm),
            1 => downdate_upper::<T, S, M, 1>(&mut out.p, w, y, pm),
            2 => downdate_upper::<T, S, M, 2>(&mut out.p, w, y, pm),
            3 => downdate_upper::<T, S, M, 3>(&mut out.p, w, y, pm),
            _ => downdate_upper::<T, S, M, 4>(&mut out.p, w, y, pm),
        }
        out.pv = self.linear_to_go(chain, pv)?;
        Ok(())
    }

    /// The linear part of the cost-to-go of x_k, `p' = Aᵀp + Gᵀκ + Fᵀn_ν`, from the next
    /// stage's `p` and this stage's kept factors (a full pass and [`EqualityLq::resolve`]).
    #[inline(always)]
    fn linear_to_go(&self, chain: &ChainModel<T>, pv: &[T; S]) -> Result<[T; S], LqError> {
        let mut pnext = chain.phi_a(pv);
        for a in 0..S {
            for m in 0..M {
                pnext[a] += self.g[m][a] * self.ff[m];
            }
            for i in 0..self.pivots {
                pnext[a] += self.f[i][a] * self.nu_ff[i];
            }
        }
        if !pnext.iter().all(|v| v.is_finite()) {
            return Err(LqError::NonFinite);
        }
        Ok(pnext)
    }
}

/// The cost-to-go of x_k that stage k hands to stage k − 1, kept so that a backward pass can
/// resume at stage k − 1 when only the stages before k changed.
#[derive(Clone, Copy, Debug)]
struct CostToGo<T, const S: usize> {
    /// `P` of `W_k(x) = ½xᵀPx + pᵀx`.
    p: [[T; S]; S],
    /// `p`.
    pv: [T; S],
    /// No constraint-to-go is handed down with it (only then can a pass resume there: the
    /// carried rows are not kept).
    unconstrained: bool,
}

impl<T: Real, const S: usize> Default for CostToGo<T, S> {
    fn default() -> Self {
        Self {
            p: [[T::ZERO; S]; S],
            pv: [T::ZERO; S],
            unconstrained: false,
        }
    }
}

/// The solver's workspace for horizon N and a block of S states, M inputs and at most P
/// equalities per stage; the solution after [`EqualityLq::solve`].
#[derive(Clone, Debug)]
pub struct EqualityLq<T, const N: usize, const S: usize, const M: usize, const P: usize> {
    stages: [Stage<T, S, M, P>; N],
    to_go: [CostToGo<T, S>; N],
    gamma0: Equalities<T, S, P>,
    pivot_nu: [[T; M]; N],
    /// Inputs u_k.
    pub u: [[T; M]; N],
    /// States x_{k+1}.
    pub x: [[T; S]; N],
    /// Multipliers of each stage's own equalities, in the order given (`L = f + μ(φx − d)`).
    pub mu: [[T; P]; N],
}

impl<T: Real, const N: usize, const S: usize, const M: usize, const P: usize> Default
    for EqualityLq<T, N, S, M, P>
{
    fn default() -> Self {
        Self {
            stages: [Stage::default(); N],
            to_go: [CostToGo::default(); N],
            gamma0: Equalities::default(),
            pivot_nu: [[T::ZERO; M]; N],
            u: [[T::ZERO; M]; N],
            x: [[T::ZERO; S]; N],
            mu: [[T::ZERO; P]; N],
        }
    }
}

fn norm<T: Real, const K: usize>(v: &[T; K]) -> T {
    dot(v, v).sqrt()
}

impl<T: Real, const N: usize, const S: usize, const M: usize, const P: usize>
    EqualityLq<T, N, S, M, P>
{
    /// The backward pass. `cost(k, Q, q)` adds the stage cost of x_{k+1} to `Q`, `q`;
    /// `equalities(k, list)` fills stage k's equalities; `r` is the diagonal of R.
    pub fn factor(
        &mut self,
        chain: &ChainModel<T>,
        r: &[T; M],
        tol: &Tolerances<T>,
        cost: impl FnMut(usize, &mut [[T; S]; S], &mut [T; S]),
        equalities: impl FnMut(usize, &mut Equalities<T, S, P>) -> bool,
    ) -> Result<(), LqError> {
        self.factor_from(N - 1, chain, r, tol, cost, equalities, |_| true)
    }

    /// The stage a backward pass restarts at when stages `top + 1..N` are unchanged since the
    /// last successful [`Self::factor`]: `top`, or the first stage above it that hands no
    /// constraint-to-go down.
    pub fn restart_stage(&self, top: usize) -> usize {
        let mut k = top.min(N - 1);
        while k + 1 < N && !self.to_go[k + 1].unconstrained {
            k += 1;
        }
        k
    }

    /// The backward pass over stages [`Self::restart_stage`]`(top)` down to 0 only, the
    /// later stages' factors kept from the last successful pass. Valid only when the cost
    /// and equalities of stages above `top` are those of that pass; bit for bit the full
    /// pass then. `meter(p)` is called as each stage starts, with the equalities it holds
    /// (its own and the carried ones); false stops the pass with [`LqError::OutOfBudget`]
    /// (the factors then hold a mix of two passes, and the next pass must be full).
    pub fn factor_from(
        &mut self,
        top: usize,
        chain: &ChainModel<T>,
        r: &[T; M],
        tol: &Tolerances<T>,
        mut cost: impl FnMut(usize, &mut [[T; S]; S], &mut [T; S]),
        mut equalities: impl FnMut(usize, &mut Equalities<T, S, P>) -> bool,
        mut meter: impl FnMut(usize) -> bool,
    ) -> Result<(), LqError> {
        let top = self.restart_stage(top);
        let (mut pm, mut pv) = match self.to_go.get(top + 1) {
            Some(c) => (c.p, c.pv),
            None => ([[T::ZERO; S]; S], [T::ZERO; S]),
        };
        let mut carried: Equalities<T, S, P> = Equalities::default();
        let mut own: Equalities<T, S, P> = Equalities::default();
        // The stage blocks, written in place by each stage (whole, or the rows it reads):
        // returned by value they were copied on every stage, which on a Cortex-M4 is a
        // library `memcpy` call each.
        let mut inputs = InputBlock {
            w: [[T::ZERO; S]; M],
            wv: [[T::ZERO; 1]; M],
        };
        let mut y = [[T::ZERO; S]; M];
        let mut phi = [[T::ZERO; S]; P];
        let mut d = [T::ZERO; P];
        let mut e = [[T::ZERO; M]; P];
        for k in (0..=top).rev() {
            cost(k, &mut pm, &mut pv);
            own.clear();
            if !equalities(k, &mut own) {
                return Err(LqError::TooManyConstraints);
            }
            let originals = own.len();
            let p = originals + carried.len();
            if p > P {
                return Err(LqError::TooManyConstraints);
            }
            if !meter(p) {
                return Err(LqError::OutOfBudget);
            }
            // The combined rows: the stage's own, then the carried constraint-to-go (rows
            // past `p` are left from earlier stages and not read).
            for (i, e) in own.as_slice().iter().chain(carried.as_slice()).enumerate() {
                phi[i] = e.phi;
                d[i] = e.d;
            }
            let st = &mut self.stages[k];
            eliminate::<T, S, M, P>(chain, &mut phi, &mut d, &mut e, st, p, tol)?;
            st.originals = originals;
            st.carried = carried.len();
            st.factor_inputs(chain, r, &pm, &pv, &mut inputs)?;
            st.factor_pivots(chain, &inputs, &e, &phi, &d, &mut y)?;
            st.set_gains(&inputs);
            let to_go = &mut self.to_go[k];
            st.cost_to_go(chain, &mut pm, &pv, &inputs, &y, to_go)?;
            // The remainders, as constraints on x_k.
            carried.clear();
            for &i in &st.order[st.pivots..st.pivots + st.remainders] {
                carried.push(Equality {
                    phi: chain.phi_a(&phi[i]),
                    d: d[i],
                });
            }
            to_go.unconstrained = carried.is_empty();
            pv = to_go.pv;
        }
        self.gamma0 = carried;
        Ok(())
    }

    /// The backward pass's vector part alone, on the factors of the last successful full
    /// pass: the same Hessians and equality functionals, new linear terms and targets.
    /// `linear(k, q)` adds the linear stage cost of x_{k+1} to `q`; `targets(k, d)` writes
    /// stage k's own equalities' targets, in the order [`Self::factor_from`] was given them.
    /// [`Self::solve`] then runs the forward pass as after a full one. A dependent row whose
    /// new target no longer cancels is not noticed here (the KKT check of the plan is).
    pub fn resolve(
        &mut self,
        chain: &ChainModel<T>,
        mut linear: impl FnMut(usize, &mut [T; S]),
        mut targets: impl FnMut(usize, &mut [T; P]),
    ) -> Result<(), LqError> {
        let mut pv = [T::ZERO; S];
        let mut carried = [T::ZERO; P];
        for k in (0..N).rev() {
            linear(k, &mut pv);
            let st = &mut self.stages[k];
            // The combined rows' targets (own, then carried), and the final rows' from them.
            let mut comb = [T::ZERO; P];
            targets(k, &mut comb);
            let rows = st.originals + st.carried;
            comb[st.originals..rows].copy_from_slice(&carried[..st.carried]);
            let target = |j: usize| {
                let mut v = T::ZERO;
                for (c, t) in st.coef[j].iter().zip(&comb).take(rows) {
                    v += *c * *t;
                }
                v
            };
            let q = st.pivots;
            // w = L⁻¹h, h = Bᵀp; y = L_E⁻¹δ, δ = −Zᵀw − e; n_ν = L_E⁻ᵀy.
            let hv: [T; M] = chain.phi_b(&pv);
            let mut wv = [[T::ZERO; 1]; M];
            for m in 0..M {
                wv[m][0] = hv[m];
            }
            solve_lower(&st.l, M, &mut wv);
            let mut nu_ff = [[T::ZERO; 1]; M];
            for i in 0..q {
                let mut zw = T::ZERO;
                for m in 0..M {
                    zw += st.z[m][i] * wv[m][0];
                }
                nu_ff[i][0] = -zw - target(st.order[i]);
            }
            if q > 0 {
                solve_lower(&st.le, q, &mut nu_ff);
                solve_upper_t(&st.le, q, &mut nu_ff);
            }
            // κ = −L⁻ᵀ(w + Z n_ν).
            let mut ffc = wv;
            for m in 0..M {
                for i in 0..q {
                    ffc[m][0] += st.z[m][i] * nu_ff[i][0];
                }
            }
            solve_upper_t(&st.l, M, &mut ffc);
            for m in 0..M {
                st.ff[m] = -ffc[m][0];
            }
            for i in 0..M {
                st.nu_ff[i] = if i < q { nu_ff[i][0] } else { T::ZERO };
            }
            // p' = Aᵀp + Gᵀκ + Fᵀn_ν, and the remainders' targets for stage k − 1.
            let pnext = st.linear_to_go(chain, &pv)?;
            let mut next = [T::ZERO; P];
            for (r, &i) in st.order[q..q + st.remainders].iter().enumerate() {
                next[r] = target(i);
            }
            carried = next;
            pv = pnext;
        }
        for (e, d) in self
            .gamma0
            .list
            .iter_mut()
            .zip(carried)
            .take(self.gamma0.len)
        {
            e.d = d;
        }
        Ok(())
    }

    /// The forward pass from `x0`: inputs, states and the multipliers of every equality.
    pub fn solve(
        &mut self,
        chain: &ChainModel<T>,
        x0: &[T; S],
        tol: &Tolerances<T>,
    ) -> Result<(), LqError> {
        for e in self.gamma0.as_slice() {
            let mut scale = e.d.abs();
            for (p, x) in e.phi.iter().zip(x0) {
                scale += (*p * *x).abs();
            }
            if (dot(&e.phi, x0) - e.d).abs() > tol.consistent * scale {
                return Err(LqError::Inconsistent);
            }
        }
        let mut x = *x0;
        for k in 0..N {
            let st = &self.stages[k];
            let mut u = [T::ZERO; M];
            for (m, um) in u.iter_mut().enumerate() {
                *um = dot(&st.gain[m], &x) + st.ff[m];
            }
            for i in 0..st.pivots {
                self.pivot_nu[k][i] = dot(&st.nu_gain[i], &x) + st.nu_ff[i];
            }
            x = chain.step(&x, &u);
            self.u[k] = u;
            self.x[k] = x;
        }
        if !self.x.iter().flatten().all(|v| v.is_finite()) {
            return Err(LqError::NonFinite);
        }
        // Multipliers forward: (μ, η_{k+1}) = Cᵀ (ν_k, η_k), η_0 = 0.
        let mut eta = [T::ZERO; P];
        for k in 0..N {
            let st = &self.stages[k];
            let mut fin = [T::ZERO; P];
            fin[..st.pivots].copy_from_slice(&self.pivot_nu[k][..st.pivots]);
            fin[st.pivots..st.pivots + st.remainders].copy_from_slice(&eta[..st.remainders]);
            let mut comb = [T::ZERO; P];
            for (j, fj) in fin.iter().enumerate().take(st.pivots + st.remainders) {
                let row = &st.coef[st.order[j]];
                for (i, ci) in comb.iter_mut().enumerate().take(st.originals + st.carried) {
                    *ci += row[i] * *fj;
                }
            }
            self.mu[k] = [T::ZERO; P];
            self.mu[k][..st.originals].copy_from_slice(&comb[..st.originals]);
            eta = [T::ZERO; P];
            eta[..st.carried].copy_from_slice(&comb[st.originals..st.originals + st.carried]);
        }
        if !self.mu.iter().flatten().all(|v| v.is_finite()) {
            return Err(LqError::NonFinite);
        }
        Ok(())
    }
}

/// `P ← P − WᵀW + YᵀY` on the upper triangle of `P` (`AᵀPA` there), mirrored into the
/// lower one, and the result written over `copy` too (four stores per entry cost less than
/// copying the matrix afterwards, a `memcpy` call on a Cortex-M4); Y's first `Q` rows (Q =
/// the stage's pivots, at most M). A constant `Q`, so every
/// entry's sums are unrolled: a loop over the pivots inside every entry costs more than its
/// arithmetic at these sizes.
#[inline(always)]
fn downdate_upper<T: Real, const S: usize, const M: usize, const Q: usize>(
    p: &mut [[T; S]; S],
    w: &[[T; S]; M],
    y: &[[T; S]; M],
    copy: &mut [[T; S]; S],
) {
    let y = &y[..Q.min(M)];
    for a in 0..S {
        for b in a..S {
            let mut v = p[a][b];
            for wm in w {
                v -= wm[a] * wm[b];
            }
            for yi in y {
                v += yi[a] * yi[b];
            }
            p[a][b] = v;
            p[b][a] = v;
            copy[a][b] = v;
            copy[b][a] = v;
        }
    }
}

/// Orthonormalises the input parts of the `p` combined rows with pivoting (modified
/// Gram–Schmidt), in place; dependent rows are dropped (or the set is inconsistent). The
/// outcome is written into the stage: `order[..pivots]` are the pivots (their orthonormal
/// input parts in `e`), `order[pivots..pivots + remainders]` constraints on the stage's
/// state; `coef` (indexed by original row) maps each back to the combined rows.
fn eliminate<T: Real, const S: usize, const M: usize, const P: usize>(
    chain: &ChainModel<T>,
    phi: &mut [[T; S]; P],
    d: &mut [T; P],
    e: &mut [[T; M]; P],
    stage: &mut Stage<T, S, M, P>,
    p: usize,
    tol: &Tolerances<T>,
) -> Result<(), LqError> {
    let coef = &mut stage.coef;
    // Norms are compared squared (with squared tolerances): no square root but the one that
    // normalises each pivot.
    let (rank2, dependent2) = (tol.rank * tol.rank, tol.dependent * tol.dependent);
    let mut e_ref2 = [T::ZERO; P];
    let mut phi_ref2 = [T::ZERO; P];
    let mut d_ref = [T::ZERO; P];
    for i in 0..p {
        e[i] = chain.phi_b(&phi[i]);
        e_ref2[i] = dot(&e[i], &e[i]);
        phi_ref2[i] = dot(&phi[i], &phi[i]);
        d_ref[i] = d[i].abs();
        coef[i] = [T::ZERO; P];
        coef[i][i] = T::ONE;
    }
    let mut is_pivot = [false; P];
    let order = &mut stage.order;
    *order = [0usize; P];
    let mut pivots = 0;
    while pivots < M {
        let mut best = None;
        let mut best_score = T::ZERO;
        for i in 0..p {
            if is_pivot[i] {
                continue;
            }
            let en2 = dot(&e[i], &e[i]);
            let pn2 = dot(&phi[i], &phi[i]);
            if !(en2 > rank2 * e_ref2[i]) || !(pn2 > T::ZERO) {
                continue;
            }
            // The squared ratio of input part to row: the same argmax as the ratio.
            let score = en2 / pn2;
            if score > best_score {
                best_score = score;
                best = Some(i);
            }
        }
        let Some(i) = best else {
            break;
        };
        let s = T::ONE / norm(&e[i]);
        for v in phi[i].iter_mut() {
            *v *= s;
        }
        d[i] *= s;
        d_ref[i] *= s;
        for v in e[i].iter_mut() {
            *v *= s;
        }
        for v in coef[i].iter_mut().take(p) {
            *v *= s;
        }
        let (pi, di, ei, ci, dri) = (phi[i], d[i], e[i], coef[i], d_ref[i]);
        for j in 0..p {
            if j == i || is_pivot[j] {
                continue;
            }
            let f = dot(&e[j], &ei);
            if f == T::ZERO {
                continue;
            }
            for c in 0..S {
                phi[j][c] -= f * pi[c];
            }
            d[j] -= f * di;
            d_ref[j] += f.abs() * dri;
            for m in 0..M {
                e[j][m] -= f * ei[m];
            }
            for c in 0..p {
                coef[j][c] -= f * ci[c];
            }
        }
        is_pivot[i] = true;
        order[pivots] = i;
        pivots += 1;
    }
    let mut remainders = 0;
    for i in 0..p {
        if is_pivot[i] {
            continue;
        }
        if dot(&phi[i], &phi[i]) <= dependent2 * phi_ref2[i] {
            // Dependent on the others: harmless if its target is too.
            if d[i].abs() > tol.consistent * d_ref[i].max(T::of(1e-30)) {
                return Err(LqError::Inconsistent);
            }
            continue;
        }
        order[pivots + remainders] = i;
        remainders += 1;
    }
    stage.pivots = pivots;
    stage.remainders = remainders;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec;
    use std::vec::Vec;

    const N: usize = 6;
    const S: usize = 6;
    const M: usize = 2;

    fn chain() -> ChainModel<f64> {
        let dt = 0.1;
        ChainModel {
            a: [[1.0, dt, dt * dt / 2.0], [0.0, 1.0, dt], [0.0, 0.0, 1.0]],
            b: [dt * dt * dt / 6.0, dt * dt / 2.0, dt],
        }
    }

    fn q_mat(k: usize) -> ([[f64; S]; S], [f64; S]) {
        let mut q = [[0.0; S]; S];
        let mut l = [0.0; S];
        for i in 0..S {
            q[i][i] = 1.0 + 0.1 * i as f64;
            l[i] = 0.3 * (k as f64 - 2.0) + 0.05 * i as f64;
        }
        q[2][3] = 0.4;
        q[3][2] = 0.4;
        (q, l)
    }

    /// Gaussian elimination with partial pivoting (test only).
    fn dense_solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
        let n = b.len();
        for c in 0..n {
            let p = (c..n)
                .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
                .unwrap();
            a.swap(c, p);
            b.swap(c, p);
            for r in c + 1..n {
                let f = a[r][c] / a[c][c];
                for j in c..n {
                    a[r][j] -= f * a[c][j];
                }
                b[r] -= f * b[c];
            }
        }
        let mut x = vec![0.0; n];
        for r in (0..n).rev() {
            let s: f64 = (r + 1..n).map(|j| a[r][j] * x[j]).sum();
            x[r] = (b[r] - s) / a[r][r];
        }
        x
    }

    /// States x_1..x_N of the inputs, as affine maps: x_{k+1} = F_k x0 + Σ G_kj u_j.
    fn simulate(c: &ChainModel<f64>, x0: &[f64; S], u: &[f64]) -> Vec<[f64; S]> {
        let mut x = *x0;
        (0..N)
            .map(|k| {
                x = c.step(&x, &[u[2 * k], u[2 * k + 1]]);
                x
            })
            .collect()
    }

    fn check(cons: &[(usize, [f64; S], f64)]) {
        let c = chain();
        let r = [0.02, 0.05];
        let x0 = [0.1, -0.2, 0.3, 0.05, 0.01, -0.02];
        let mut lq = EqualityLq::<f64, N, S, M, 6>::default();
        factor_solve(&mut lq, N - 1, cons, 0.0);

        // The dense KKT system over U = (u_0, …, u_{N−1}).
        let nu = M * N;
        let base = simulate(&c, &x0, &vec![0.0; nu]);
        let cols: Vec<Vec<[f64; S]>> = (0..nu)
            .map(|j| {
                let mut e = vec![0.0; nu];
                e[j] = 1.0;
                let xs = simulate(&c, &[0.0; S], &e);
                xs
            })
            .collect();
        let nc = cons.len();
        let dim = nu + nc;
        let mut kkt = vec![vec![0.0; dim]; dim];
        let mut rhs = vec![0.0; dim];
        for k in 0..N {
            let (q, l) = q_mat(k);
            for a in 0..nu {
                for b in 0..nu {
                    let mut v = 0.0;
                    for i in 0..S {
                        for j in 0..S {
                            v += cols[a][k][i] * q[i][j] * cols[b][k][j];
                        }
                    }
                    kkt[a][b] += v;
                }
                let mut g = 0.0;
                for i in 0..S {
                    let qx: f64 = (0..S).map(|j| q[i][j] * base[k][j]).sum();
                    g += cols[a][k][i] * (qx + l[i]);
                }
                rhs[a] -= g;
            }
        }
        for a in 0..nu {
            kkt[a][a] += r[a % M];
        }
        for (ci, (k, phi, d)) in cons.iter().enumerate() {
            for a in 0..nu {
                let v = dot(phi, &cols[a][*k]);
                kkt[nu + ci][a] = v;
                kkt[a][nu + ci] = v;
            }
            rhs[nu + ci] = d - dot(phi, &base[*k]);
        }
        let sol = dense_solve(kkt, rhs);
        for k in 0..N {
            for m in 0..M {
                let (a, b) = (lq.u[k][m], sol[M * k + m]);
                assert!(
                    (a - b).abs() < 1e-7 * (1.0 + b.abs()),
                    "u[{k}][{m}] {a} vs {b}"
                );
            }
        }
        let mut seen = [0usize; N];
        for (ci, (k, _, _)) in cons.iter().enumerate() {
            let (a, b) = (lq.mu[*k][seen[*k]], sol[nu + ci]);
            seen[*k] += 1;
            assert!(
                (a - b).abs() < 1e-6 * (1.0 + b.abs()),
                "mu {ci}: {a} vs {b}"
            );
        }
    }

    fn row(chain: usize, c: [f64; 3]) -> [f64; S] {
        let mut phi = [0.0; S];
        phi[3 * chain..3 * chain + 3].copy_from_slice(&c);
        phi
    }

    #[test]
    fn matches_dense_kkt_unconstrained_and_one_row_per_chain() {
        check(&[]);
        check(&[
            (1, row(1, [0.0, 1.0, 0.0]), 0.05),
            (2, row(1, [0.0, 1.0, 0.0]), 0.05),
            (3, row(0, [1.0, 2.5, 1.4]), 0.4),
        ]);
    }

    #[test]
    fn matches_dense_kkt_with_constraint_to_go() {
        // Two rows of one chain at one stage (θ and θ_brk), and three at the last stage:
        // the inputs of one stage cannot meet them, so they are carried backward.
        check(&[
            (3, row(1, [1.0, 0.0, 0.0]), 0.02),
            (3, row(1, [1.0, 0.5, 0.05]), 0.03),
            (5, row(0, [1.0, 0.0, 0.0]), 0.1),
            (5, row(0, [0.0, 1.0, 0.0]), 0.0),
            (5, row(0, [0.0, 0.0, 1.0]), 0.0),
        ]);
    }

    #[test]
    fn coupled_functional_and_dependent_rows() {
        // A functional over both chains, and a row repeated (dependent, consistent).
        let mut both = row(0, [1.0, 0.3, 0.0]);
        both[3] = 0.5;
        check(&[(2, both, 0.1), (4, row(1, [0.0, 1.0, 0.0]), -0.01)]);
        let c = chain();
        let mut lq = EqualityLq::<f64, N, S, M, 6>::default();
        let tol = Tolerances::for_precision();
        let rows = [row(1, [0.0, 1.0, 0.0]), row(1, [0.0, 1.0, 0.0])];
        let ok = lq.factor(
            &c,
            &[0.02, 0.05],
            &tol,
            |_, qm, _| (0..S).for_each(|i| qm[i][i] += 1.0),
            |k, list| {
                k != 2
                    || rows
                        .iter()
                        .all(|phi| list.push(Equality { phi: *phi, d: 0.01 }))
            },
        );
        assert!(ok.is_ok());
        let bad = lq.factor(
            &c,
            &[0.02, 0.05],
            &tol,
            |_, qm, _| (0..S).for_each(|i| qm[i][i] += 1.0),
            |k, list| {
                k != 2
                    || rows
                        .iter()
                        .zip([0.01, 0.02])
                        .all(|(phi, d)| list.push(Equality { phi: *phi, d }))
            },
        );
        assert_eq!(bad, Err(LqError::Inconsistent));
    }

    /// Factors `cons` from stage `top` down (the rest kept from the last pass) and solves,
    /// with the linear cost terms of `q_mat` plus `shift`·k at stage k.
    fn factor_solve(
        lq: &mut EqualityLq<f64, N, S, M, 6>,
        top: usize,
        cons: &[(usize, [f64; S], f64)],
        shift: f64,
    ) {
        let tol = Tolerances::for_precision();
        lq.factor_from(
            top,
            &chain(),
            &[0.02, 0.05],
            &tol,
            |k, qm, qv| {
                let (q, l) = q_mat(k);
                for i in 0..S {
                    for j in 0..S {
                        qm[i][j] += q[i][j];
                    }
                    qv[i] += l[i] + shift * k as f64;
                }
            },
            |k, list| {
                cons.iter()
                    .filter(|(s, _, _)| *s == k)
                    .all(|(_, phi, d)| list.push(Equality { phi: *phi, d: *d }))
            },
            |_| true,
        )
        .unwrap();
        lq.solve(&chain(), &[0.1, -0.2, 0.3, 0.05, 0.01, -0.02], &tol)
            .unwrap();
    }

    #[test]
    fn resumed_backward_pass_equals_the_full_pass_bit_for_bit() {
        // Stage 5 carries a constraint-to-go down to stage 4 (three rows on one chain).
        let base = [
            (3, row(1, [1.0, 0.0, 0.0]), 0.02),
            (5, row(0, [1.0, 0.0, 0.0]), 0.1),
            (5, row(0, [0.0, 1.0, 0.0]), 0.0),
            (5, row(0, [0.0, 0.0, 1.0]), 0.0),
        ];
        let mut lq = EqualityLq::<f64, N, S, M, 6>::default();
        factor_solve(&mut lq, N - 1, &base, 0.0);
        // A pass cannot resume below a stage that hands a constraint-to-go down.
        assert_eq!(lq.restart_stage(4), 5);
        assert_eq!(lq.restart_stage(2), 2);
        // A row added at stage 1 and one at stage 4: resumed from there, equal to a fresh
        // full pass in every value.
        for (top, extra) in [
            (1, (1, row(1, [0.0, 1.0, 0.0]), 0.01)),
            (4, (4, row(1, [0.0, 1.0, 0.0]), 0.01)),
        ] {
            let mut changed = base.to_vec();
            changed.push(extra);
            let mut resumed = lq.clone();
            factor_solve(&mut resumed, top, &changed, 0.0);
            let mut fresh = EqualityLq::<f64, N, S, M, 6>::default();
            factor_solve(&mut fresh, N - 1, &changed, 0.0);
            assert_eq!(resumed.u, fresh.u, "top {top}");
            assert_eq!(resumed.x, fresh.x, "top {top}");
            assert_eq!(resumed.mu, fresh.mu, "top {top}");
            // And not what the old factors give: the change was seen.
            assert_ne!(resumed.u, lq.u, "top {top}");
        }
    }

    #[test]
    fn resolve_on_kept_factors_equals_a_full_pass_with_the_new_linear_terms_and_targets() {
        // Dependent-free rows at three stages, one carrying a constraint-to-go down.
        let cons = |shift: f64| {
            [
                (1, row(0, [0.0, 1.0, 0.0]), 0.01 + shift),
                (3, row(1, [1.0, 0.0, 0.0]), 0.02 - shift),
                (5, row(0, [1.0, 0.0, 0.0]), 0.1 + 2.0 * shift),
                (5, row(0, [0.0, 1.0, 0.0]), shift),
                (5, row(0, [0.0, 0.0, 1.0]), 0.0),
            ]
        };
        let mut lq = EqualityLq::<f64, N, S, M, 6>::default();
        factor_solve(&mut lq, N - 1, &cons(0.0), 0.0);
        // The linear terms of q_mat(k) + 0.07 k, and the targets shifted by 0.03.
        let new = cons(0.03);
        let tol = Tolerances::for_precision();
        lq.resolve(
            &chain(),
            |k, qv| {
                let (_, l) = q_mat(k);
                for i in 0..S {
                    qv[i] += l[i] + 0.07 * k as f64;
                }
            },
            |k, d| {
                for (j, (_, _, t)) in new.iter().filter(|(s, _, _)| *s == k).enumerate() {
                    d[j] = *t;
                }
            },
        )
        .unwrap();
        lq.solve(&chain(), &[0.1, -0.2, 0.3, 0.05, 0.01, -0.02], &tol)
            .unwrap();
        let mut fresh = EqualityLq::<f64, N, S, M, 6>::default();
        factor_solve(&mut fresh, N - 1, &new, 0.07);
        let close = |a: &[f64], b: &[f64]| {
            let scale = b.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-12 * scale)
        };
        assert!(
            close(lq.u.as_flattened(), fresh.u.as_flattened()),
            "{:?}\n{:?}",
            lq.u,
            fresh.u
        );
        assert!(close(lq.x.as_flattened(), fresh.x.as_flattened()));
        assert!(
            close(lq.mu.as_flattened(), fresh.mu.as_flattened()),
            "{:?}\n{:?}",
            lq.mu,
            fresh.mu
        );
        // The targets held: each row meets its new target.
        for (k, phi, d) in new {
            assert!((dot(&phi, &lq.x[k]) - d).abs() < 1e-12, "stage {k}");
        }
    }
}
