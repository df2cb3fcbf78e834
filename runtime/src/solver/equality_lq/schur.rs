//! A small change of the working set solved on kept factors: the Schur complement of the
//! changed rows, as in the range-space updates of QPSchur and of qpOASES' hot starts.
//!
//! The factors hold a working set W₀, and their solution z₀ on it. The solution is affine in
//! the linear terms and the targets, so a change of a few rows is a few unknowns on top of
//! z₀, each with its response on the kept factors ([`EqualityLq::respond`]):
//!
//! ```text
//! a row φ·x_{k+1} = d added:    linear term λ φ at stage k,        condition  φ·x_{k+1} = d
//! a held row dropped:           its target moved by δ,             condition  μ = 0
//! ½ κ (v·x_{k+1})² added:       linear term β v at stage k,        condition  β = κ v·x_{k+1}
//! z = z₀ + Σ_j α_j r_j,         Σ_j (c_i·r_j) α_j = t_i − c_i·z₀  (G α = h, |changes|²)
//! ```
//!
//! with λ the added row's multiplier (`L = f + λ(φx − d)`); a curvature taken away is one
//! with κ < 0 (the disc's, where its stage is freed or its half-plane turned). A response
//! costs the backward pass's vector part and a forward pass, against a backward pass from
//! the highest changed stage down for a new factorization: the change near the horizon's
//! end that the refinement often makes is the dearest to refactor and no dearer to respond
//! to. Responses are kept for the step's later solves on the same factors.

use super::{EqualityLq, LqError, Solution, Tolerances};
use crate::real::Real;
use crate::solver::dense::{dot, ChainModel};

/// What changed at one stage relative to the kept factors' working set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Change<T, const S: usize> {
    /// `φ·x_{k+1} = d` is held, not held by the factors.
    Added {
        /// The functional φ.
        phi: [T; S],
        /// The target d.
        d: T,
    },
    /// The factors' own equality `slot` of the stage (in the order they were given) is free.
    Dropped {
        /// Its place in the stage's own equalities.
        slot: usize,
    },
    /// The stage cost of x_{k+1} has `½ κ (v·x_{k+1})²` added (κ < 0: taken away).
    Curvature {
        /// The direction v.
        v: [T; S],
        /// The weight κ.
        kappa: T,
    },
}

impl<T: Real, const S: usize> Change<T, S> {
    /// Whether the same response serves both (a response does not depend on a target).
    fn same_response(&self, other: &Self) -> bool {
        match (self, other) {
            (Self::Added { phi: a, .. }, Self::Added { phi: b, .. }) => a == b,
            (Self::Dropped { slot: a }, Self::Dropped { slot: b }) => a == b,
            (Self::Curvature { v: a, .. }, Self::Curvature { v: b, .. }) => a == b,
            _ => false,
        }
    }
}

/// The responses of up to C changes on the kept factors of one working set.
#[derive(Clone, Debug)]
pub struct Responses<
    T,
    const N: usize,
    const S: usize,
    const M: usize,
    const P: usize,
    const C: usize,
> {
    /// The change each response answers, with its stage; `None` where the slot is free.
    of: [Option<(usize, Change<T, S>)>; C],
    responses: [Solution<T, N, S, M, P>; C],
}

impl<T: Real, const N: usize, const S: usize, const M: usize, const P: usize, const C: usize>
    Default for Responses<T, N, S, M, P, C>
{
    fn default() -> Self {
        Self {
            of: [None; C],
            responses: [Solution::default(); C],
        }
    }
}

impl<T: Real, const N: usize, const S: usize, const M: usize, const P: usize, const C: usize>
    Responses<T, N, S, M, P, C>
{
    /// Forgets every response (the factors changed).
    pub fn clear(&mut self) {
        self.of = [None; C];
    }

    /// Responses that `changes` would have to compute (the others are kept), or `None` if
    /// more than C changes, or more than there is room for, are asked.
    pub fn missing(&self, changes: &[(usize, Change<T, S>)]) -> Option<usize> {
        if changes.len() > C {
            return None;
        }
        let missing = changes.iter().filter(|c| self.find(c).is_none()).count();
        Some(missing)
    }

    fn find(&self, (k, change): &(usize, Change<T, S>)) -> Option<usize> {
        self.of.iter().position(|o| {
            o.as_ref()
                .is_some_and(|(j, kept)| j == k && kept.same_response(change))
        })
    }

    /// The solution on the factors of `lq` (which must still hold their own solution, z₀) with
    /// `changes` made, into `out`, and each change's unknown into `alpha` (an added row's
    /// multiplier, a dropped row's target shift, a curvature's β). `charge()` is called before
    /// each response is computed; false stops with [`LqError::OutOfBudget`].
    /// [`LqError::Inconsistent`] if the changes' Schur complement is singular to the tolerance
    /// `tol.rank` (a row dependent on the others, or one whose change only x_0 could follow): a
    /// new factorization decides those (and a change at a stage past the horizon, or of a slot
    /// past P).
    // The negated comparisons refuse NaN.
    #[allow(clippy::too_many_arguments, clippy::neg_cmp_op_on_partial_ord)]
    pub fn solve(
        &mut self,
        lq: &mut EqualityLq<T, N, S, M, P>,
        chain: &ChainModel<T>,
        tol: &Tolerances<T>,
        changes: &[(usize, Change<T, S>)],
        mut charge: impl FnMut() -> bool,
        out: &mut Solution<T, N, S, M, P>,
        alpha: &mut [T; C],
    ) -> Result<(), LqError> {
        let m = changes.len();
        if m > C {
            return Err(LqError::TooManyConstraints);
        }
        let in_range = |&(k, c): &(usize, Change<T, S>)| {
            k < N && !matches!(c, Change::Dropped { slot } if slot >= P)
        };
        if !changes.iter().all(in_range) {
            return Err(LqError::Inconsistent);
        }
        // Which response answers each change: kept, or computed into a slot no change uses.
        let mut slot_of = [0usize; C];
        let mut used = [false; C];
        for (i, c) in changes.iter().enumerate() {
            if let Some(j) = self.find(c) {
                slot_of[i] = j;
                used[j] = true;
            } else {
                slot_of[i] = usize::MAX;
            }
        }
        for (i, &(k, change)) in changes.iter().enumerate() {
            if slot_of[i] != usize::MAX {
                continue;
            }
            let Some(j) = used.iter().position(|u| !u) else {
                return Err(LqError::TooManyConstraints);
            };
            if !charge() {
                return Err(LqError::OutOfBudget);
            }
            self.of[j] = None;
            lq.respond(
                chain,
                tol,
                |s, l| {
                    let linear = match change {
                        Change::Added { phi, .. } => Some(phi),
                        Change::Curvature { v, .. } => Some(v),
                        Change::Dropped { .. } => None,
                    };
                    if let (true, Some(g)) = (s == k, linear) {
                        for (l, p) in l.iter_mut().zip(g) {
                            *l += p;
                        }
                    }
                },
                |s, d| {
                    if let (true, Change::Dropped { slot }) = (s == k, change) {
                        d[slot.min(P - 1)] = T::ONE;
                    }
                },
                &mut self.responses[j],
            )?;
            self.of[j] = Some((k, change));
            slot_of[i] = j;
            used[j] = true;
        }
        // G α = h: each change's condition on the responses and on z₀.
        // A curvature's unknown β is the weight of its response, β = κ v·x_{k+1}:
        // `β − κ v·x = 0`, the β itself entering on the diagonal.
        let condition =
            |(k, change): &(usize, Change<T, S>), x: &[[T; S]; N], mu: &[[T; P]; N]| match change {
                Change::Added { phi, .. } => dot(phi, &x[*k]),
                Change::Dropped { slot } => mu[*k][(*slot).min(P - 1)],
                Change::Curvature { v, kappa } => -*kappa * dot(v, &x[*k]),
            };
        let mut g = [[T::ZERO; C]; C];
        let mut h = [T::ZERO; C];
        for (i, c) in changes.iter().enumerate() {
            for j in 0..m {
                let r = &self.responses[slot_of[j]];
                g[i][j] = condition(c, &r.x, &r.mu);
            }
            if let Change::Curvature { .. } = c.1 {
                g[i][i] += T::ONE;
            }
            let target = match c.1 {
                Change::Added { d, .. } => d,
                Change::Dropped { .. } | Change::Curvature { .. } => T::ZERO,
            };
            h[i] = target - condition(c, &lq.x, &lq.mu);
        }
        // An added row dependent on the kept ones: its multiplier is taken up by theirs, and
        // its response has no primal part (to rounding).
        for (i, c) in changes.iter().enumerate() {
            if let Change::Added { .. } = c.1 {
                let r = &self.responses[slot_of[i]];
                let size = |v: &[T]| v.iter().fold(T::ZERO, |a, v| a.max(v.abs()));
                let (primal, dual) = (
                    size(r.x.as_flattened()),
                    size(r.mu.as_flattened()).max(T::ONE),
                );
                if !(primal > tol.rank * dual) {
                    return Err(LqError::Inconsistent);
                }
            }
        }
        if !solve_dense(&mut g, &mut h, m, tol.rank) {
            return Err(LqError::Inconsistent);
        }
        *alpha = [T::ZERO; C];
        alpha[..m].copy_from_slice(&h[..m]);
        out.u = lq.u;
        out.x = lq.x;
        out.mu = lq.mu;
        for (j, &a) in alpha.iter().enumerate().take(m) {
            let r = &self.responses[slot_of[j]];
            for k in 0..N {
                for (o, v) in out.u[k].iter_mut().zip(&r.u[k]) {
                    *o += a * *v;
                }
                for (o, v) in out.x[k].iter_mut().zip(&r.x[k]) {
                    *o += a * *v;
                }
                for (o, v) in out.mu[k].iter_mut().zip(&r.mu[k]) {
                    *o += a * *v;
                }
            }
        }
        let finite = |s: &Solution<T, N, S, M, P>| {
            s.u.iter()
                .flatten()
                .chain(s.x.iter().flatten())
                .chain(s.mu.iter().flatten())
                .all(|v| v.is_finite())
        };
        if !finite(out) {
            return Err(LqError::NonFinite);
        }
        Ok(())
    }
}

/// Solves the leading m×m block of `g` in place, `h ← g⁻¹h`, by Gaussian elimination with
/// partial pivoting; false if a pivot falls to `rel` of the largest entry of its column's
/// original size (singular to that tolerance), or is not finite.
// The negated comparisons refuse NaN; the substitutions follow the subscripts.
#[allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]
fn solve_dense<T: Real, const C: usize>(
    g: &mut [[T; C]; C],
    h: &mut [T; C],
    m: usize,
    rel: T,
) -> bool {
    let mut scale = T::ZERO;
    for row in g.iter().take(m) {
        for v in row.iter().take(m) {
            scale = scale.max(v.abs());
        }
    }
    if !(scale > T::ZERO && scale.is_finite()) {
        return m == 0;
    }
    for c in 0..m {
        let mut p = c;
        for r in c + 1..m {
            if g[r][c].abs() > g[p][c].abs() {
                p = r;
            }
        }
        if !(g[p][c].abs() > rel * scale) {
            return false;
        }
        g.swap(c, p);
        h.swap(c, p);
        for r in c + 1..m {
            let f = g[r][c] / g[c][c];
            for j in c..m {
                let v = g[c][j];
                g[r][j] -= f * v;
            }
            let v = h[c];
            h[r] -= f * v;
        }
    }
    for c in (0..m).rev() {
        let mut v = h[c];
        for j in c + 1..m {
            v -= g[c][j] * h[j];
        }
        h[c] = v / g[c][c];
    }
    h.iter().take(m).all(|v| v.is_finite())
}
