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

pub mod schur;
mod stage;

use super::dense::{dot, solve_lower, solve_upper_t, ChainModel};
use crate::real::Real;
use stage::{eliminate, Stage};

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

/// The solution of a block's problem on one working set: inputs, states and the multipliers
/// of each stage's own equalities (as [`EqualityLq`]'s public fields).
#[derive(Clone, Copy, Debug)]
pub struct Solution<T, const N: usize, const S: usize, const M: usize, const P: usize> {
    /// Inputs u_k.
    pub u: [[T; M]; N],
    /// States x_{k+1}.
    pub x: [[T; S]; N],
    /// Multipliers of each stage's own equalities, in the order given.
    pub mu: [[T; P]; N],
}

impl<T: Real, const N: usize, const S: usize, const M: usize, const P: usize> Default
    for Solution<T, N, S, M, P>
{
    fn default() -> Self {
        Self {
            u: [[T::ZERO; M]; N],
            x: [[T::ZERO; S]; N],
            mu: [[T::ZERO; P]; N],
        }
    }
}

/// What a vector pass and a forward pass overwrite: the stages' feed-forward terms, Γ_0's
/// targets and the solution, kept by [`EqualityLq::respond`] to put back.
struct FeedForward<T, const N: usize, const S: usize, const M: usize, const P: usize> {
    wv: [[[T; 1]; M]; N],
    ff: [[T; M]; N],
    nu_ff: [[T; M]; N],
    gamma0: Equalities<T, S, P>,
    pivot_nu: [[T; M]; N],
    solution: Solution<T, N, S, M, P>,
}

impl<T: Real, const N: usize, const S: usize, const M: usize, const P: usize>
    FeedForward<T, N, S, M, P>
{
    fn of(lq: &EqualityLq<T, N, S, M, P>) -> Self {
        Self {
            wv: core::array::from_fn(|k| lq.stages[k].wv),
            ff: core::array::from_fn(|k| lq.stages[k].ff),
            nu_ff: core::array::from_fn(|k| lq.stages[k].nu_ff),
            gamma0: lq.gamma0,
            pivot_nu: lq.pivot_nu,
            solution: Solution {
                u: lq.u,
                x: lq.x,
                mu: lq.mu,
            },
        }
    }

    fn restore(&self, lq: &mut EqualityLq<T, N, S, M, P>) {
        for (k, st) in lq.stages.iter_mut().enumerate() {
            st.wv = self.wv[k];
            st.ff = self.ff[k];
            st.nu_ff = self.nu_ff[k];
        }
        lq.gamma0 = self.gamma0;
        lq.pivot_nu = self.pivot_nu;
        lq.u = self.solution.u;
        lq.x = self.solution.x;
        lq.mu = self.solution.mu;
    }
}

/// The cost-to-go of x_k that stage k hands to stage k − 1, kept so that a backward pass can
/// resume at stage k − 1 when only the stages before k changed.
#[derive(Clone, Copy, Debug)]
struct CostToGo<T, const S: usize> {
    /// `P` of `W_k(x) = ½xᵀPx + pᵀx`, its upper triangle (j ≥ i) only, as every kernel of the
    /// pass reads it.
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

impl<T: Real, const N: usize, const S: usize, const M: usize, const P: usize>
    EqualityLq<T, N, S, M, P>
{
    /// The backward pass. `cost(k, Q, q)` adds the stage cost of x_{k+1} to `Q` (its upper
    /// triangle, j ≥ i: the only part read; the cost-to-go is kept as that triangle), `q`;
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
    #[allow(clippy::too_many_arguments)]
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
            st.factor_inputs(chain, r, &pm, &pv)?;
            st.factor_pivots(chain, &e, &phi, &d, &mut y)?;
            st.set_feed_forward();
            let to_go = &mut self.to_go[k];
            st.cost_to_go(chain, &mut pm, &pv, &y, to_go)?;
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
            st.wv = wv;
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

    /// The solution's response to a perturbation of the problem the factors hold, into
    /// `out`: the solution from `x_0 = 0` with only the perturbation as linear terms
    /// (`linear(k, q)` adds to stage k's) and targets (`targets(k, d)` writes stage k's own,
    /// in the order the factors were given them). The solution is affine in the linear terms,
    /// the targets and x_0, so the solution with a multiple of the perturbation added is the
    /// kept one plus that multiple of the response. The factors' own feed-forward terms and
    /// solution are restored after, so the kept solution stays readable and a later pass may
    /// still resume on the factors. [`LqError::Inconsistent`] if the perturbation would have
    /// to move x_0 (it reaches Γ_0).
    pub fn respond(
        &mut self,
        chain: &ChainModel<T>,
        tol: &Tolerances<T>,
        linear: impl FnMut(usize, &mut [T; S]),
        targets: impl FnMut(usize, &mut [T; P]),
        out: &mut Solution<T, N, S, M, P>,
    ) -> Result<(), LqError> {
        let kept = FeedForward::of(self);
        let answered = self
            .resolve(chain, linear, targets)
            .and_then(|()| self.solve(chain, &[T::ZERO; S], tol));
        if answered.is_ok() {
            out.u = self.u;
            out.x = self.x;
            out.mu = self.mu;
        }
        kept.restore(self);
        answered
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
            let mut nu = [T::ZERO; M];
            for i in 0..st.pivots {
                nu[i] = dot(&st.nu_gain[i], &x) + st.nu_ff[i];
            }
            self.pivot_nu[k] = nu;
            let u = st.input_at(&x, &nu);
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
            let (q, r) = (st.pivots, st.remainders);
            // Element by element over the fixed length, not as copies of runtime length:
            // those are library `memcpy` calls on a Cortex-M4, dearer than the few entries.
            let mut fin = [T::ZERO; P];
            for (i, f) in fin.iter_mut().enumerate() {
                if i < q {
                    *f = self.pivot_nu[k][i.min(M - 1)];
                } else if i < q + r {
                    *f = eta[i - q];
                }
            }
            let mut comb = [T::ZERO; P];
            for (j, fj) in fin.iter().enumerate().take(st.pivots + st.remainders) {
                let row = &st.coef[st.order[j]];
                for (i, ci) in comb.iter_mut().enumerate().take(st.originals + st.carried) {
                    *ci += row[i] * *fj;
                }
            }
            let (originals, carried) = (st.originals, st.carried);
            for (i, (m, e)) in self.mu[k].iter_mut().zip(eta.iter_mut()).enumerate() {
                *m = if i < originals { comb[i] } else { T::ZERO };
                *e = if i < carried {
                    comb[(originals + i).min(P - 1)]
                } else {
                    T::ZERO
                };
            }
        }
        if !self.mu.iter().flatten().all(|v| v.is_finite()) {
            return Err(LqError::NonFinite);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
