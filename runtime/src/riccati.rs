//! Solves with the Riccati factorization of the KKT matrix, computed offline.
//!
//! `K = P₀ + σI + Aᵀ diag(ρ) A` is the Hessian of an LQ problem over the horizon: states
//! `x_{k+1} = A x_k + B u_k` from `x_0 = 0`, stage costs `½x_kᵀQ_k x_k + ℓ_kᵀx_k` and
//! `½u_kᵀR u_k + s_kᵀu_k`. Its minimiser solves `K u = −s − Σ_k (∂x_k/∂u)ᵀ ℓ_k`. The generator
//! stores the gains `K_k` and `H_k⁻¹ = (R + BᵀP_{k+1}B)⁻¹`; online only the linear terms run:
//!
//! ```text
//! backward   p_N = ℓ_N;  t_k = Bᵀp_{k+1} + s_k;  d_k = −H_k⁻¹ t_k;  p_k = ℓ_k + Aᵀp_{k+1} + K_kᵀ t_k
//! forward    u_k = K_k x_k + d_k;  x_{k+1} = A x_k + B u_k
//! ```
//!
//! O(N) per solve for both axes together (they share the gains), and the forward sweep yields
//! the predicted states, so the products with the condensed matrices come free.

use crate::predict::chain_step;
use crate::problem::{Problem, AXES, NU, NX, RICCATI_STAGE};
use crate::real::Real;

/// The backward sweep: the feed-forward terms `d` of both axes for the state costs
/// `ell(ax, k)` (of the state `x_{k+1}`) and input costs `s(ax, k)`. False if `factor` is too
/// short for N stages.
pub fn backward<T: Real, const N: usize>(
    p: &Problem<'_, T>,
    factor: &[T],
    ell: impl Fn(usize, usize) -> [T; NX],
    s: impl Fn(usize, usize) -> [T; NU],
    d: &mut [[[T; NU]; N]; AXES],
) -> bool {
    if factor.len() < N * RICCATI_STAGE || N == 0 {
        return false;
    }
    let (a, b) = (&p.chain_a, &p.chain_b);
    let mut pv: [[T; NX]; AXES] = core::array::from_fn(|ax| ell(ax, N - 1));
    let mut stages = factor.chunks_exact(RICCATI_STAGE).take(N).rev();
    for k in (0..N).rev() {
        let Some(st) = stages.next() else {
            return false;
        };
        let (gain, hinv) = st.split_at(NU * NX);
        for ax in 0..AXES {
            let pa = pv[ax];
            let sk = s(ax, k);
            let t = [
                b[0] * pa[0] + b[1] * pa[1] + b[2] * pa[2] + sk[0],
                b[0] * pa[3] + b[1] * pa[4] + b[2] * pa[5] + sk[1],
            ];
            d[ax][k] = [
                -(hinv[0] * t[0] + hinv[1] * t[1]),
                -(hinv[2] * t[0] + hinv[3] * t[1]),
            ];
            if k >= 1 {
                pv[ax] = costate_step(a, &pa, &ell(ax, k - 1), gain, &t);
            }
        }
    }
    true
}

/// One step of the backward costate recursion, `p_k = ℓ_k + Aᵀp_{k+1} + K_kᵀ t_k`, with `A`
/// the two chains' block-diagonal (upper-triangular) matrix and `gain` the stage's `K_k`
/// (2×6, row major).
#[inline]
fn costate_step<T: Real>(
    a: &[[T; 3]; 3],
    p_next: &[T; NX],
    ell: &[T; NX],
    gain: &[T],
    t: &[T; NU],
) -> [T; NX] {
    let at = |o: usize| {
        [
            a[0][0] * p_next[o],
            a[0][1] * p_next[o] + a[1][1] * p_next[o + 1],
            a[0][2] * p_next[o] + a[1][2] * p_next[o + 1] + a[2][2] * p_next[o + 2],
        ]
    };
    let (tr, ti) = (at(0), at(3));
    let mut next = [tr[0], tr[1], tr[2], ti[0], ti[1], ti[2]];
    for (j, nj) in next.iter_mut().enumerate() {
        *nj += ell[j] + gain[j] * t[0] + gain[NX + j] * t[1];
    }
    next
}

/// The forward sweep of both axes from `x_0 = 0` (interleaved: two independent dependency
/// chains): calls `visit(ax, k, u_k, x_{k+1})` for every stage, with the translation and tilt
/// parts of the state. False if `factor` is too short.
pub fn forward<T: Real, const N: usize>(
    p: &Problem<'_, T>,
    factor: &[T],
    d: &[[[T; NU]; N]; AXES],
    mut visit: impl FnMut(usize, usize, [T; NU], &[T; 3], &[T; 3]),
) -> bool {
    if factor.len() < N * RICCATI_STAGE {
        return false;
    }
    let (a, b) = (&p.chain_a, &p.chain_b);
    let mut t = [[T::ZERO; 3]; AXES];
    let mut r = [[T::ZERO; 3]; AXES];
    for (k, st) in factor.chunks_exact(RICCATI_STAGE).take(N).enumerate() {
        for ax in 0..AXES {
            let (ta, ra) = (&t[ax], &r[ax]);
            let mut u = d[ax][k];
            u[0] += (st[0] * ta[0] + st[1] * ta[1] + st[2] * ta[2])
                + (st[3] * ra[0] + st[4] * ra[1] + st[5] * ra[2]);
            u[1] += (st[NX] * ta[0] + st[NX + 1] * ta[1] + st[NX + 2] * ta[2])
                + (st[NX + 3] * ra[0] + st[NX + 4] * ra[1] + st[NX + 5] * ra[2]);
            t[ax] = chain_step(a, b, t[ax], u[0]);
            r[ax] = chain_step(a, b, r[ax], u[1]);
            visit(ax, k, u, &t[ax], &r[ax]);
        }
    }
    true
}
