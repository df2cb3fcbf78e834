//! Products with the condensed matrices by their structure, O(N) instead of O(N²).
//!
//! The condensed row matrix `A` maps the input sequence to the predicted quantities. Instead
//! of storing it densely, `A·u + b` is a forward simulation of the two triple integrators
//! from the measured state, and `Aᵀ·w` the adjoint (costate) recursion backwards over the
//! horizon. Both are exact, and cost a few dozen flops per stage.

use crate::problem::{Problem, NU, NX, ROWS};
use crate::real::Real;

/// Applies the chain's `A` and `B`: `x⁺ = A x + B u` (A upper triangular).
#[inline]
pub fn chain_step<T: Real>(a: &[[T; 3]; 3], b: &[T; 3], x: [T; 3], u: T) -> [T; 3] {
    [
        a[0][0] * x[0] + a[0][1] * x[1] + a[0][2] * x[2] + b[0] * u,
        a[1][1] * x[1] + a[1][2] * x[2] + b[1] * u,
        a[2][2] * x[2] + b[2] * u,
    ]
}

/// States `x_1..x_N` of one axis from `x0` under the inputs `u` (the exact triple integrator;
/// its A is upper triangular, which `chain_step` uses).
pub fn simulate<T: Real, const N: usize>(
    p: &Problem<'_, T>,
    x0: &[T; NX],
    u: &[[T; NU]; N],
    states: &mut [[T; NX]; N],
) {
    let mut t = [x0[0], x0[1], x0[2]];
    let mut r = [x0[3], x0[4], x0[5]];
    for (uk, xk) in u.iter().zip(states.iter_mut()) {
        t = chain_step(&p.chain_a, &p.chain_b, t, uk[0]);
        r = chain_step(&p.chain_a, &p.chain_b, r, uk[1]);
        *xk = [t[0], t[1], t[2], r[0], r[1], r[2]];
    }
}

/// The row values (constrained quantities) of the simulated states.
pub fn rows_of<T: Real, const N: usize>(
    p: &Problem<'_, T>,
    states: &[[T; NX]; N],
    rows: &mut [[T; ROWS]; N],
) {
    for (xk, yk) in states.iter().zip(rows.iter_mut()) {
        for (spec, y) in p.rows.iter().zip(yk.iter_mut()) {
            let o = 3 * spec.chain.index();
            *y = spec.c[0] * xk[o] + spec.c[1] * xk[o + 1] + spec.c[2] * xk[o + 2];
        }
    }
}

/// The adjoint: for state gradients `g_k = ∂φ/∂x_k` (k = 1..N, given by `grad(k−1)`),
/// writes `∂φ/∂u_k` for every input. `λ_N = g_N`, `λ_k = Aᵀλ_{k+1} + g_k`,
/// `∂φ/∂u_{k−1} = Bᵀλ_k`, per chain.
pub fn adjoint<T: Real, const N: usize>(
    p: &Problem<'_, T>,
    mut grad: impl FnMut(usize) -> [T; NX],
    out: &mut [[T; NU]; N],
) {
    let a = &p.chain_a;
    let b = &p.chain_b;
    let mut lt = [T::ZERO; 3];
    let mut lr = [T::ZERO; 3];
    for (k, ok) in out.iter_mut().enumerate().rev() {
        let g = grad(k);
        // λ ← Aᵀλ + g (A upper triangular).
        let at = |l: [T; 3], g0: T, g1: T, g2: T| {
            [
                a[0][0] * l[0] + g0,
                a[0][1] * l[0] + a[1][1] * l[1] + g1,
                a[0][2] * l[0] + a[1][2] * l[1] + a[2][2] * l[2] + g2,
            ]
        };
        lt = at(lt, g[0], g[1], g[2]);
        lr = at(lr, g[3], g[4], g[5]);
        ok[0] = b[0] * lt[0] + b[1] * lt[1] + b[2] * lt[2];
        ok[1] = b[0] * lr[0] + b[1] * lr[1] + b[2] * lr[2];
    }
}

/// Rows of the tilt chain (`[θ, ω, α]`) and of the translation chain, by position: the
/// layout [`Problem::check`](crate::problem::Problem::check) enforces, which lets the hot
/// loops below use fixed offsets.
pub const TILT_ROWS: core::ops::Range<usize> = 0..3;
/// Rows of the translation chain (`[s, v, a]`).
pub const TRANSLATION_ROWS: core::ops::Range<usize> = 3..ROWS;

/// `c·x` for three-vectors.
#[inline]
pub fn dot3<T: Real>(c: &[T; 3], x: &[T; 3]) -> T {
    c[0] * x[0] + c[1] * x[1] + c[2] * x[2]
}

/// `Aᵀ·w` for row weights `w`, plus the state gradient `extra(k)` (zero if not needed).
pub fn adjoint_rows<T: Real, const N: usize>(
    p: &Problem<'_, T>,
    w: impl Fn(usize, usize) -> T,
    out: &mut [[T; NU]; N],
) {
    let a = &p.chain_a;
    let b = &p.chain_b;
    let mut lt = [T::ZERO; 3];
    let mut lr = [T::ZERO; 3];
    for (k, ok) in out.iter_mut().enumerate().rev() {
        let mut gt = [T::ZERO; 3];
        let mut gr = [T::ZERO; 3];
        for i in TILT_ROWS {
            let wi = w(k, i);
            let c = &p.rows[i].c;
            gr[0] += c[0] * wi;
            gr[1] += c[1] * wi;
            gr[2] += c[2] * wi;
        }
        for i in TRANSLATION_ROWS {
            let wi = w(k, i);
            let c = &p.rows[i].c;
            gt[0] += c[0] * wi;
            gt[1] += c[1] * wi;
            gt[2] += c[2] * wi;
        }
        lt = [
            a[0][0] * lt[0] + gt[0],
            a[0][1] * lt[0] + a[1][1] * lt[1] + gt[1],
            a[0][2] * lt[0] + a[1][2] * lt[1] + a[2][2] * lt[2] + gt[2],
        ];
        lr = [
            a[0][0] * lr[0] + gr[0],
            a[0][1] * lr[0] + a[1][1] * lr[1] + gr[1],
            a[0][2] * lr[0] + a[1][2] * lr[1] + a[2][2] * lr[2] + gr[2],
        ];
        ok[0] = dot3(b, &lt);
        ok[1] = dot3(b, &lr);
    }
}
