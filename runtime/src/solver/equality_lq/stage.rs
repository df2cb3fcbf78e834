//! One stage of the backward pass ([`super::EqualityLq::factor_from`]): the elimination of
//! its equalities' input parts, then the stage algebra of the module's recursion, each block
//! written where it is kept.

use super::{CostToGo, LqError, Tolerances};
use crate::real::Real;
use crate::solver::dense::{
    cholesky_into, dot, solve_lower, solve_lower_from, solve_upper_t, solve_upper_t_from,
    ChainModel, Cholesky,
};

/// What the backward pass keeps of one stage.
///
/// The input law `u = K x + κ` is kept as its parts, `K x = −L⁻ᵀ(W x + Z N_ν x)`: forming K
/// (M×S) would cost a product and a substitution per column at every stage of every pass,
/// applying the parts costs the forward pass a few products per stage.
#[derive(Clone, Copy, Debug)]
pub(super) struct Stage<T, const S: usize, const M: usize, const P: usize> {
    /// `W = L⁻¹G` (M×S) and `w = L⁻¹h` (as one column), so that `GᵀH⁻¹G = WᵀW`.
    pub(super) w: [[T; S]; M],
    pub(super) wv: [[T; 1]; M],
    /// The feed-forward `κ`.
    pub(super) ff: [T; M],
    /// The pivots' multipliers `ν = N_ν x + n_ν` (first `pivots` rows).
    pub(super) nu_gain: [[T; S]; M],
    pub(super) nu_ff: [T; M],
    pub(super) pivots: usize,
    pub(super) remainders: usize,
    pub(super) originals: usize,
    pub(super) carried: usize,
    /// The final rows (pivots, then remainders), as indices into `coef`.
    pub(super) order: [usize; P],
    /// Per combined row index: the final row it became, as a combination of the combined
    /// rows (the stage's own, then the carried ones).
    pub(super) coef: [[T; P]; P],
    /// What [`EqualityLq::resolve`] reads: the Cholesky factor L of H, `Z = L⁻¹Eᵀ`, the
    /// factor L_E of S_E, `G = BᵀPA` and `F = ΠA` (first `pivots` rows).
    pub(super) l: Cholesky<T, M>,
    pub(super) z: [[T; M]; M],
    pub(super) le: Cholesky<T, M>,
    pub(super) g: [[T; S]; M],
    pub(super) f: [[T; S]; M],
}

impl<T: Real, const S: usize, const M: usize, const P: usize> Default for Stage<T, S, M, P> {
    fn default() -> Self {
        Self {
            w: [[T::ZERO; S]; M],
            wv: [[T::ZERO; 1]; M],
            ff: [T::ZERO; M],
            nu_gain: [[T::ZERO; S]; M],
            nu_ff: [T::ZERO; M],
            pivots: 0,
            remainders: 0,
            originals: 0,
            carried: 0,
            order: [0; P],
            coef: [[T::ZERO; P]; P],
            l: Cholesky::default(),
            z: [[T::ZERO; M]; M],
            le: Cholesky::default(),
            g: [[T::ZERO; S]; M],
            f: [[T::ZERO; S]; M],
        }
    }
}

impl<T: Real, const S: usize, const M: usize, const P: usize> Stage<T, S, M, P> {
    /// The stage problem in the inputs: `H = R + BᵀPB = L Lᵀ`, `G = BᵀPA`, `h = Bᵀp`, and
    /// `W = L⁻¹G`, `w = L⁻¹h` (all kept). Row m of `BᵀP` combines rows 3m..3m+3 of P, read
    /// from its upper triangle (the only part kept).
    #[inline(always)]
    pub(super) fn factor_inputs(
        &mut self,
        chain: &ChainModel<T>,
        r: &[T; M],
        pm: &[[T; S]; S],
        pv: &[T; S],
    ) -> Result<(), LqError> {
        let b = &chain.b;
        let mut h = [[T::ZERO; M]; M];
        for m in 0..M {
            // Rows 3m..3m+3 of P from its upper triangle (the loops unroll, so each entry's
            // side is known when compiled).
            let mut rows = [[T::ZERO; S]; 3];
            for (l, row) in rows.iter_mut().enumerate() {
                let i = 3 * m + l;
                for (j, v) in row.iter_mut().enumerate() {
                    *v = if i <= j { pm[i][j] } else { pm[j][i] };
                }
            }
            let [r0, r1, r2] = &rows;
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
        solve_lower_from(&self.l, M, &self.g, &mut self.w);
        // w = L⁻¹h, as a one-column system.
        for m in 0..M {
            self.wv[m][0] = hv[m];
        }
        solve_lower(&self.l, M, &mut self.wv);
        Ok(())
    }

    /// The pivots `E u = e − F x` (orthonormal E rows, from [`eliminate`]): `Z = L⁻¹Eᵀ`,
    /// `S_E = ZᵀZ = L_E L_Eᵀ`, `D = F − ZᵀW`, `δ = −Zᵀw − e`, `Y = L_E⁻¹D`, `y = L_E⁻¹δ`, and
    /// the multipliers' law `N_ν = L_E⁻ᵀY`, `n_ν = L_E⁻ᵀy` (kept). Writes Y into `y` (its rows past
    /// the pivots are not written, and not read). Only the first `pivots` rows of F, N_ν, n_ν and columns of Z are
    /// read later.
    #[inline(always)]
    pub(super) fn factor_pivots(
        &mut self,
        chain: &ChainModel<T>,
        e: &[[T; M]; P],
        phi: &[[T; S]; P],
        d: &[T; P],
        y: &mut [[T; S]; M],
    ) -> Result<(), LqError> {
        let (q, ord) = (self.pivots, self.order);
        let (w, wv) = (&self.w, &self.wv);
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

    /// The feed-forward of the input law, `κ = −L⁻ᵀ(w + Z n_ν)`, negated first (exactly: the
    /// substitution is odd in its right-hand side).
    #[inline(always)]
    pub(super) fn set_feed_forward(&mut self) {
        let q = self.pivots;
        let mut ffc = [[T::ZERO; 1]; M];
        for m in 0..M {
            ffc[m][0] = -self.wv[m][0];
            for i in 0..q {
                ffc[m][0] -= self.z[m][i] * self.nu_ff[i];
            }
        }
        solve_upper_t(&self.l, M, &mut ffc);
        for m in 0..M {
            self.ff[m] = ffc[m][0];
        }
    }

    /// The input at state `x` with the pivots' multipliers `nu` there (`ν = N_ν x + n_ν`):
    /// `u = −L⁻ᵀ(W x + w + Z ν)`, which is `K x + κ`.
    #[inline(always)]
    pub(super) fn input_at(&self, x: &[T; S], nu: &[T; M]) -> [T; M] {
        let mut v = [[T::ZERO; 1]; M];
        for m in 0..M {
            let mut s = -(dot(&self.w[m], x) + self.wv[m][0]);
            for i in 0..self.pivots {
                s -= self.z[m][i] * nu[i];
            }
            v[m][0] = s;
        }
        solve_upper_t(&self.l, M, &mut v);
        core::array::from_fn(|m| v[m][0])
    }

    /// The cost-to-go of x_k into `out`: `P' = AᵀPA − WᵀW + YᵀY` (its upper triangle), and
    /// its linear part ([`Stage::linear_to_go`]). The upper triangle of `P'` is also written
    /// over `pm`'s (the next stage's P, read first), where the stage before starts from it.
    #[inline(always)]
    pub(super) fn cost_to_go(
        &self,
        chain: &ChainModel<T>,
        pm: &mut [[T; S]; S],
        pv: &[T; S],
        y: &[[T; S]; M],
        out: &mut CostToGo<T, S>,
    ) -> Result<(), LqError> {
        let (q, w) = (self.pivots, &self.w);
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
    pub(super) fn linear_to_go(
        &self,
        chain: &ChainModel<T>,
        pv: &[T; S],
    ) -> Result<[T; S], LqError> {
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

fn norm<T: Real, const K: usize>(v: &[T; K]) -> T {
    dot(v, v).sqrt()
}

/// `P ← P − WᵀW + YᵀY` on the upper triangle of `P` (`AᵀPA` there), and the result written
/// over `copy`'s upper triangle too (two stores per entry cost less than copying the matrix
/// afterwards, a `memcpy` call on a Cortex-M4); Y's first `Q` rows (Q =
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
    if T::PAIRS {
        return downdate_upper_pairs::<T, S, M, Q>(p, w, y, copy);
    }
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
            copy[a][b] = v;
        }
    }
}

/// [`downdate_upper`] in pairs of entries: row a from column `a & !1` on, so that the pairs
/// sit on even columns and the vectoriser makes one two-lane operation of each pair's. Each
/// entry's sums are the scalar kernel's, in its order, so the upper triangle is the same bit
/// for bit; the one entry left of the diagonal on odd rows lands in the lower triangle, which
/// nothing reads.
#[inline(always)]
fn downdate_upper_pairs<T: Real, const S: usize, const M: usize, const Q: usize>(
    p: &mut [[T; S]; S],
    w: &[[T; S]; M],
    y: &[[T; S]],
    copy: &mut [[T; S]; S],
) {
    for a in 0..S {
        let a0 = a & !1;
        let wa: [T; M] = core::array::from_fn(|m| w[m][a]);
        let ya: [T; M] = core::array::from_fn(|i| if i < Q { y[i][a] } else { T::ZERO });
        let rows = p[a][a0..]
            .chunks_exact_mut(2)
            .zip(copy[a][a0..].chunks_exact_mut(2));
        for (j, (pv, cv)) in rows.enumerate() {
            let b = a0 + 2 * j;
            let mut v = [pv[0], pv[1]];
            for m in 0..M {
                v[0] -= wa[m] * w[m][b];
                v[1] -= wa[m] * w[m][b + 1];
            }
            for i in 0..Q.min(M) {
                v[0] += ya[i] * y[i][b];
                v[1] += ya[i] * y[i][b + 1];
            }
            (pv[0], pv[1]) = (v[0], v[1]);
            (cv[0], cv[1]) = (v[0], v[1]);
        }
    }
}

/// The next pivot among the first `p` rows: the one whose input part is largest relative to
/// the row, of those whose input part is still above `rank2` (squared, relative) of its own
/// at the start; none if no row has one left.
#[inline(always)]
#[allow(clippy::neg_cmp_op_on_partial_ord)] // a NaN norm is no pivot either
fn best_pivot<T: Real, const S: usize, const M: usize, const P: usize>(
    phi: &[[T; S]; P],
    e: &[[T; M]; P],
    e_ref2: &[T; P],
    is_pivot: &[bool; P],
    p: usize,
    rank2: T,
) -> Option<usize> {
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
    best
}

/// Orthonormalises the input parts of the `p` combined rows with pivoting (modified
/// Gram–Schmidt), in place; dependent rows are dropped (or the set is inconsistent). The
/// outcome is written into the stage: `order[..pivots]` are the pivots (their orthonormal
/// input parts in `e`), `order[pivots..pivots + remainders]` constraints on the stage's
/// state; `coef` (indexed by original row) maps each back to the combined rows.
pub(super) fn eliminate<T: Real, const S: usize, const M: usize, const P: usize>(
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
        let Some(i) = best_pivot(phi, e, &e_ref2, &is_pivot, p, rank2) else {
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
