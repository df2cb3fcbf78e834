//! Small dense kernels for the stage problems of the active-set solve: a Cholesky inverse of
//! an M×M block (M ≤ 4 inputs, or as many stage constraints), and the products with the
//! chains' block-diagonal transition matrix `A` and input matrix `B`.
//!
//! A block state is a stack of triple integrators ("chains"): chain m holds states
//! `3m..3m+3` and is driven by input m, so `A = diag(A_c, …)` with the chain's unit
//! upper-triangular `A_c` (the exact integrator: ones on the diagonal, which
//! [`Problem::check`](crate::problem::Problem::check) requires), and column m of `B` is the
//! chain's `b` in rows `3m..3m+3`. The products below use that structure instead of dense
//! matrices: no product with a diagonal one, which is exact, so skipping it changes no bit.

use crate::real::Real;

/// The chain's transition matrix `A_c` (unit upper triangular) and input vector `b`.
#[derive(Clone, Copy, Debug)]
pub struct ChainModel<T> {
    /// `A_c`, row major; the kernels read only its strictly upper part.
    pub a: [[T; 3]; 3],
    /// `b`.
    pub b: [T; 3],
}

impl<T: Real> ChainModel<T> {
    /// `A x` for a block state of `S / 3` chains.
    #[inline]
    pub fn a_x<const S: usize>(&self, x: &[T; S]) -> [T; S] {
        let a = &self.a;
        let mut out = [T::ZERO; S];
        for c in 0..S / 3 {
            let o = 3 * c;
            out[o] = x[o] + a[0][1] * x[o + 1] + a[0][2] * x[o + 2];
            out[o + 1] = x[o + 1] + a[1][2] * x[o + 2];
            out[o + 2] = x[o + 2];
        }
        out
    }

    /// `A x + B u`.
    #[inline]
    pub fn step<const S: usize, const M: usize>(&self, x: &[T; S], u: &[T; M]) -> [T; S] {
        let mut out = self.a_x(x);
        for (m, um) in u.iter().enumerate() {
            for l in 0..3 {
                out[3 * m + l] += self.b[l] * *um;
            }
        }
        out
    }

    /// `φ A`: a functional on the next state as a functional on this one.
    #[inline]
    pub fn phi_a<const S: usize>(&self, phi: &[T; S]) -> [T; S] {
        let a = &self.a;
        let mut out = [T::ZERO; S];
        for c in 0..S / 3 {
            let o = 3 * c;
            out[o] = phi[o];
            out[o + 1] = phi[o] * a[0][1] + phi[o + 1];
            out[o + 2] = phi[o] * a[0][2] + phi[o + 1] * a[1][2] + phi[o + 2];
        }
        out
    }

    /// `φ B`: how each input moves the functional.
    #[inline]
    pub fn phi_b<const S: usize, const M: usize>(&self, phi: &[T; S]) -> [T; M] {
        // Plain loops rather than `array::from_fn` in these kernels: the optimiser does not
        // always inline its closure calls.
        let b = &self.b;
        let mut out = [T::ZERO; M];
        for (m, o) in out.iter_mut().enumerate() {
            *o = b[0] * phi[3 * m] + b[1] * phi[3 * m + 1] + b[2] * phi[3 * m + 2];
        }
        out
    }

    /// `P B` (S×M) for a symmetric `P`.
    pub fn p_b<const S: usize, const M: usize>(&self, p: &[[T; S]; S]) -> [[T; M]; S] {
        let mut out = [[T::ZERO; M]; S];
        for (o, row) in out.iter_mut().zip(p) {
            *o = self.phi_b(row);
        }
        out
    }
}

impl<T: Real> ChainModel<T> {
    /// The upper triangle (j ≥ i) of `Aᵀ P A` into `out`, for a symmetric `P` of which only
    /// the upper triangle is read; the lower triangle of `out` is left as it was. The rows of
    /// `P A` are formed a chain (three rows) at a time, over the columns from that chain on
    /// (the only ones the upper triangle needs), so no S×S temporary is built and copied.
    #[inline]
    pub fn at_p_a_upper_into<const S: usize>(&self, p: &[[T; S]; S], out: &mut [[T; S]; S]) {
        let a = &self.a;
        for c in 0..S / 3 {
            let o = 3 * c;
            // The chain's own 3×3 block of P, its lower part read from the upper one.
            let d = [
                [p[o][o], p[o][o + 1], p[o][o + 2]],
                [p[o][o + 1], p[o + 1][o + 1], p[o + 1][o + 2]],
                [p[o][o + 2], p[o + 1][o + 2], p[o + 2][o + 2]],
            ];
            // Rows of that block times the chain's A (`φ A` on one chain).
            let x: [[T; 3]; 3] = core::array::from_fn(|l| {
                let r = &d[l];
                [
                    r[0],
                    r[0] * a[0][1] + r[1],
                    r[0] * a[0][2] + r[1] * a[1][2] + r[2],
                ]
            });
            out[o][o] = x[0][0];
            out[o][o + 1] = x[0][1];
            out[o + 1][o + 1] = a[0][1] * x[0][1] + x[1][1];
            out[o][o + 2] = x[0][2];
            out[o + 1][o + 2] = a[0][1] * x[0][2] + x[1][2];
            out[o + 2][o + 2] = a[0][2] * x[0][2] + a[1][2] * x[1][2] + x[2][2];
            // The three rows to the right, one later chain at a time.
            for c2 in c + 1..S / 3 {
                let o2 = 3 * c2;
                for (j, jj) in (o2..o2 + 3).zip(0..3) {
                    // (P A) on column j of a later chain: φ A of the row's block there.
                    let pa = |i: usize| match jj {
                        0 => p[i][o2],
                        1 => p[i][o2] * a[0][1] + p[i][o2 + 1],
                        _ => p[i][o2] * a[0][2] + p[i][o2 + 1] * a[1][2] + p[i][o2 + 2],
                    };
                    let (x0, x1, x2) = (pa(o), pa(o + 1), pa(o + 2));
                    out[o][j] = x0;
                    out[o + 1][j] = a[0][1] * x0 + x1;
                    out[o + 2][j] = a[0][2] * x0 + a[1][2] * x1 + x2;
                }
            }
        }
    }
}

/// A Cholesky factor `L Lᵀ = H` with the reciprocals of its pivots: each row of a
/// substitution multiplies by a kept `1 / L_ii` instead of dividing (a division costs several
/// multiplications; the result is the same bit for bit, the substitutions having always
/// multiplied by that reciprocal).
#[derive(Clone, Copy, Debug)]
pub struct Cholesky<T, const M: usize> {
    /// L, lower triangular (its entries past the factored block zero).
    pub l: [[T; M]; M],
    /// `1 / L_ii` for the factored block's rows.
    pub inv_diag: [T; M],
}

impl<T: Real, const M: usize> Default for Cholesky<T, M> {
    fn default() -> Self {
        Self {
            l: [[T::ZERO; M]; M],
            inv_diag: [T::ZERO; M],
        }
    }
}

/// The Cholesky factor L (lower triangular, `L Lᵀ = H`) of the leading `n×n` block of a
/// symmetric positive definite matrix, written into `f` (L's other entries zero) with its
/// pivots' reciprocals; false if that block is not positive definite, `f` then partly
/// written. Written in place: a returned factor is copied into its keeper, which on a
/// Cortex-M4 is a library `memcpy` call.
#[inline(always)]
pub fn cholesky_into<T: Real, const M: usize>(
    h: &[[T; M]; M],
    n: usize,
    f: &mut Cholesky<T, M>,
) -> bool {
    let l = &mut f.l;
    *l = [[T::ZERO; M]; M];
    for i in 0..n {
        for j in 0..=i {
            let mut s = h[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                if !(s > T::ZERO && s.is_finite()) {
                    return false;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    for i in 0..n {
        f.inv_diag[i] = T::ONE / l[i][i];
    }
    true
}

/// `X ← L⁻¹ X` for the leading `n` rows (forward substitution, L lower triangular).
#[inline(always)]
pub fn solve_lower<T: Real, const M: usize, const S: usize>(
    factor: &Cholesky<T, M>,
    n: usize,
    x: &mut [[T; S]; M],
) {
    let l = &factor.l;
    for i in 0..n {
        for k in 0..i {
            let f = l[i][k];
            let (head, tail) = x.split_at_mut(i);
            for (xi, xk) in tail[0].iter_mut().zip(head[k].iter()) {
                *xi -= f * *xk;
            }
        }
        let inv = factor.inv_diag[i];
        for v in x[i].iter_mut() {
            *v *= inv;
        }
    }
}

/// `X ← L⁻ᵀ X` for the leading `n` rows (back substitution with Lᵀ).
#[inline(always)]
pub fn solve_upper_t<T: Real, const M: usize, const S: usize>(
    factor: &Cholesky<T, M>,
    n: usize,
    x: &mut [[T; S]; M],
) {
    let l = &factor.l;
    for i in (0..n).rev() {
        for k in i + 1..n {
            let f = l[k][i];
            let (head, tail) = x.split_at_mut(k);
            for (xi, xk) in head[i].iter_mut().zip(tail[0].iter()) {
                *xi -= f * *xk;
            }
        }
        let inv = factor.inv_diag[i];
        for v in x[i].iter_mut() {
            *v *= inv;
        }
    }
}

/// `X = L⁻¹ B` for the leading `n` rows, B left as it is: [`solve_lower`] on a copy of B,
/// with the same operations in the same order, but without the copy.
#[inline(always)]
pub fn solve_lower_from<T: Real, const M: usize, const S: usize>(
    factor: &Cholesky<T, M>,
    n: usize,
    b: &[[T; S]; M],
    x: &mut [[T; S]; M],
) {
    let l = &factor.l;
    // Row by row, each earlier row subtracted whole: the inner loops then run over the S
    // columns, a constant length, instead of over the `i` earlier rows inside every entry.
    for i in 0..n {
        let (done, rest) = x.split_at_mut(i);
        let xi = &mut rest[0];
        for (v, bij) in xi.iter_mut().zip(&b[i]) {
            *v = *bij;
        }
        for (xk, &f) in done.iter().zip(&l[i]) {
            for (v, xkj) in xi.iter_mut().zip(xk) {
                *v -= f * *xkj;
            }
        }
        let inv = factor.inv_diag[i];
        for v in xi.iter_mut() {
            *v *= inv;
        }
    }
}

/// `X = L⁻ᵀ B` for the leading `n` rows, B left as it is: [`solve_upper_t`] on a copy of B,
/// with the same operations in the same order, but without the copy.
#[inline(always)]
pub fn solve_upper_t_from<T: Real, const M: usize, const S: usize>(
    factor: &Cholesky<T, M>,
    n: usize,
    b: &[[T; S]; M],
    x: &mut [[T; S]; M],
) {
    let l = &factor.l;
    for i in (0..n).rev() {
        let (head, later) = x.split_at_mut(i + 1);
        let xi = &mut head[i];
        for (v, bij) in xi.iter_mut().zip(&b[i]) {
            *v = *bij;
        }
        for (xk, lk) in later.iter().zip(&l[i + 1..]).take(n - i - 1) {
            let f = lk[i];
            for (v, xkj) in xi.iter_mut().zip(xk) {
                *v -= f * *xkj;
            }
        }
        let inv = factor.inv_diag[i];
        for v in xi.iter_mut() {
            *v *= inv;
        }
    }
}

/// `a·b`.
#[inline]
pub fn dot<T: Real, const S: usize>(a: &[T; S], b: &[T; S]) -> T {
    let mut s = T::ZERO;
    for i in 0..S {
        s += a[i] * b[i];
    }
    s
}

/// The inverse of the leading `n×n` block of a symmetric positive definite matrix, by
/// Cholesky; `None` if that block is not positive definite (or not finite).
pub fn spd_inverse<T: Real, const M: usize>(h: &[[T; M]; M], n: usize) -> Option<[[T; M]; M]> {
    let mut factor = Cholesky::default();
    if !cholesky_into(h, n, &mut factor) {
        return None;
    }
    let l = &factor.l;
    let mut inv = [[T::ZERO; M]; M];
    for col in 0..n {
        // L y = e_col, then Lᵀ x = y.
        let mut y = [T::ZERO; M];
        for i in 0..n {
            let mut s = if i == col { T::ONE } else { T::ZERO };
            for k in 0..i {
                s -= l[i][k] * y[k];
            }
            y[i] = s / l[i][i];
        }
        for i in (0..n).rev() {
            let mut s = y[i];
            for k in i + 1..n {
                s -= l[k][i] * inv[k][col];
            }
            inv[i][col] = s / l[i][i];
        }
    }
    Some(inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spd_inverse_inverts() {
        let h = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        let inv = spd_inverse(&h, 3).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                let v: f64 = (0..3).map(|k| h[i][k] * inv[k][j]).sum();
                assert!((v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
        // Leading block only; the rest stays zero.
        let inv2 = spd_inverse(&h, 2).unwrap();
        assert!((inv2[0][0] - 3.0 / 11.0).abs() < 1e-15 && inv2[2][2] == 0.0);
        assert!(spd_inverse(&[[1.0, 2.0], [2.0, 1.0]], 2).is_none());
    }

    #[test]
    fn structured_products_match_dense() {
        let dt = 0.01f64;
        let m = ChainModel {
            a: [[1.0, dt, dt * dt / 2.0], [0.0, 1.0, dt], [0.0, 0.0, 1.0]],
            b: [dt * dt * dt / 6.0, dt * dt / 2.0, dt],
        };
        let mut a = [[0.0; 6]; 6];
        let mut b = [[0.0; 2]; 6];
        for c in 0..2 {
            for i in 0..3 {
                for j in 0..3 {
                    a[3 * c + i][3 * c + j] = m.a[i][j];
                }
                b[3 * c + i][c] = m.b[i];
            }
        }
        let p: [[f64; 6]; 6] =
            core::array::from_fn(|i| core::array::from_fn(|j| 1.0 / (1.0 + i as f64 + j as f64)));
        let mut upper = [[f64::NAN; 6]; 6];
        m.at_p_a_upper_into(&p, &mut upper);
        for i in 0..6 {
            for j in i..6 {
                let mut v = 0.0;
                for k in 0..6 {
                    for l in 0..6 {
                        v += a[k][i] * p[k][l] * a[l][j];
                    }
                }
                assert!((upper[i][j] - v).abs() < 1e-12, "AᵀPA upper ({i}, {j})");
            }
            for j in 0..i {
                assert!(upper[i][j].is_nan(), "lower ({i}, {j}) written");
            }
        }
        let phi = [0.3, -1.0, 2.0, 0.5, 0.1, -0.7];
        let pa = m.phi_a(&phi);
        let pb: [f64; 2] = m.phi_b(&phi);
        for j in 0..6 {
            let v: f64 = (0..6).map(|k| phi[k] * a[k][j]).sum();
            assert!((pa[j] - v).abs() < 1e-15);
        }
        for c in 0..2 {
            let v: f64 = (0..6).map(|k| phi[k] * b[k][c]).sum();
            assert!((pb[c] - v).abs() < 1e-15);
        }
    }

    #[test]
    fn cholesky_and_substitutions_from_match_in_place() {
        let h = [
            [4.0, 1.0, 0.5, 0.1],
            [1.0, 3.0, 0.2, 0.3],
            [0.5, 0.2, 2.0, -0.4],
            [0.1, 0.3, -0.4, 1.5],
        ];
        let mut factor = Cholesky {
            l: [[f64::NAN; 4]; 4],
            inv_diag: [f64::NAN; 4],
        };
        assert!(cholesky_into(&h, 4, &mut factor));
        let l = &factor.l;
        for i in 0..4 {
            assert_eq!(factor.inv_diag[i], 1.0 / l[i][i]);
            for j in 0..4 {
                let llt: f64 = (0..4).map(|k| l[i][k] * l[j][k]).sum();
                assert!((llt - h[i][j]).abs() < 1e-14, "L Lᵀ ({i}, {j})");
                if j > i {
                    assert_eq!(l[i][j], 0.0);
                }
            }
        }
        let mut not_pd = h;
        not_pd[2][2] = -1.0;
        assert!(!cholesky_into(&not_pd, 4, &mut factor.clone()));
        let b: [[f64; 5]; 4] = core::array::from_fn(|i| {
            core::array::from_fn(|j| (i as f64 - 1.5) * (j as f64 + 0.25))
        });
        for n in 0..=4 {
            let (mut lower, mut upper) = (b, b);
            solve_lower(&factor, n, &mut lower);
            solve_upper_t(&factor, n, &mut upper);
            let (mut lower_from, mut upper_from) = (b, b);
            solve_lower_from(&factor, n, &b, &mut lower_from);
            solve_upper_t_from(&factor, n, &b, &mut upper_from);
            assert_eq!(lower_from, lower, "L⁻¹B, n = {n}");
            assert_eq!(upper_from, upper, "L⁻ᵀB, n = {n}");
        }
    }
}
