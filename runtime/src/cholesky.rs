//! Solves with a Cholesky factor computed offline.
//!
//! `K = L Lᵀ` with L lower triangular, packed by columns (column j holds `L[j..n, j]`), so
//! both sweeps run over contiguous memory: the forward sweep as column updates (axpy), the
//! backward sweep as column dot products.

use crate::real::Real;

/// Solves `L Lᵀ x = x` in place. Returns `false` (x unspecified) when the factor is shorter
/// than `x` needs or a pivot is not positive; never panics.
pub fn solve_in_place<T: Real>(factor: &[T], x: &mut [T]) -> bool {
    let n = x.len();
    if factor.len() < n * (n + 1) / 2 {
        return false;
    }
    // Forward: L w = x.
    let mut rest = factor;
    for j in 0..n {
        let (col, tail) = rest.split_at(n - j);
        rest = tail;
        let Some((&d, below)) = col.split_first() else {
            return false;
        };
        if !(d > T::ZERO) {
            return false;
        }
        let (head, after) = x.split_at_mut(j + 1);
        let Some(xj) = head.last_mut() else {
            return false;
        };
        *xj = *xj / d;
        let v = *xj;
        for (xi, &l) in after.iter_mut().zip(below) {
            *xi -= l * v;
        }
    }
    // Backward: Lᵀ x = w, columns from the last.
    let mut end = factor.len().min(n * (n + 1) / 2);
    for j in (0..n).rev() {
        let start = end.saturating_sub(n - j);
        let Some(col) = factor.get(start..end) else {
            return false;
        };
        end = start;
        let Some((&d, below)) = col.split_first() else {
            return false;
        };
        let (head, after) = x.split_at_mut(j + 1);
        let Some(xj) = head.last_mut() else {
            return false;
        };
        // Four partial sums: the dot product vectorises and rounds no worse.
        let mut s = [T::ZERO; 4];
        let mut bc = below.chunks_exact(4);
        let mut ac = after.chunks_exact(4);
        for (l4, x4) in (&mut bc).zip(&mut ac) {
            for i in 0..4 {
                s[i] += l4[i] * x4[i];
            }
        }
        let mut tail = T::ZERO;
        for (&l, &xi) in bc.remainder().iter().zip(ac.remainder()) {
            tail += l * xi;
        }
        *xj = (*xj - ((s[0] + s[1]) + (s[2] + s[3]) + tail)) / d;
    }
    true
}

/// Solves `L Lᵀ x = x` in place for several right-hand sides at once, stored interleaved
/// (`x[i][r]` is entry i of right-hand side r). Columns are taken in pairs, so every load
/// and store of `x` in the inner loops serves two factor entries and all right-hand sides.
/// Same contract as [`solve_in_place`].
pub fn solve_many_in_place<T: Real, const R: usize>(factor: &[T], x: &mut [[T; R]]) -> bool {
    let n = x.len();
    let len = n * (n + 1) / 2;
    let Some(factor) = factor.get(..len) else {
        return false;
    };
    // Start of column j in the packed factor.
    let col_start = |j: usize| j * n - j * j.saturating_sub(1) / 2;
    let column = |j: usize| factor.get(col_start(j)..col_start(j) + (n - j));
    let pivot = |c: &[T]| match c.first() {
        Some(&d) if d > T::ZERO => Some(T::ONE / d),
        _ => None,
    };
    // Forward sweep, L w = x.
    let mut j = 0;
    while j < n {
        let Some(c0) = column(j) else { return false };
        let Some(i0) = pivot(c0) else { return false };
        if j + 1 < n {
            let Some(c1) = column(j + 1) else {
                return false;
            };
            let Some(i1) = pivot(c1) else { return false };
            let (head, after) = x.split_at_mut(j + 2);
            let (Some(x0), Some(x1)) = (head.get(j).copied(), head.get(j + 1).copied()) else {
                return false;
            };
            let l10 = c0.get(1).copied().unwrap_or(T::ZERO);
            let v0: [T; R] = core::array::from_fn(|r| x0[r] * i0);
            let v1: [T; R] = core::array::from_fn(|r| (x1[r] - l10 * v0[r]) * i1);
            if let Some(h) = head.get_mut(j..j + 2) {
                h[0] = v0;
                h[1] = v1;
            }
            let below0 = c0.get(2..).unwrap_or(&[]);
            let below1 = c1.get(1..).unwrap_or(&[]);
            for ((xi, &a), &b) in after.iter_mut().zip(below0).zip(below1) {
                for r in 0..R {
                    xi[r] -= a * v0[r] + b * v1[r];
                }
            }
            j += 2;
        } else {
            if let Some(xj) = x.get_mut(j) {
                for v in xj.iter_mut() {
                    *v *= i0;
                }
            }
            j += 1;
        }
    }
    // Backward sweep, Lᵀ x = w, from the last column, in pairs (j − 1, j).
    let mut j = n;
    while j > 0 {
        if j >= 2 {
            let (a, b) = (j - 2, j - 1);
            let (Some(ca), Some(cb)) = (column(a), column(b)) else {
                return false;
            };
            let (Some(ia), Some(ib)) = (pivot(ca), pivot(cb)) else {
                return false;
            };
            let (head, after) = x.split_at_mut(j);
            let mut sa = [T::ZERO; R];
            let mut sb = [T::ZERO; R];
            let below_a = ca.get(2..).unwrap_or(&[]);
            let below_b = cb.get(1..).unwrap_or(&[]);
            for ((xi, &la), &lb) in after.iter().zip(below_a).zip(below_b) {
                for r in 0..R {
                    sa[r] += la * xi[r];
                    sb[r] += lb * xi[r];
                }
            }
            let lba = ca.get(1).copied().unwrap_or(T::ZERO);
            let Some(h) = head.get_mut(a..j) else {
                return false;
            };
            let xb: [T; R] = core::array::from_fn(|r| (h[1][r] - sb[r]) * ib);
            let xa: [T; R] = core::array::from_fn(|r| (h[0][r] - sa[r] - lba * xb[r]) * ia);
            h[0] = xa;
            h[1] = xb;
            j -= 2;
        } else {
            let Some(c0) = column(0) else { return false };
            let Some(i0) = pivot(c0) else { return false };
            let (head, after) = x.split_at_mut(1);
            let mut s = [T::ZERO; R];
            for (xi, &l) in after.iter().zip(c0.get(1..).unwrap_or(&[])) {
                for r in 0..R {
                    s[r] += l * xi[r];
                }
            }
            if let Some(x0) = head.first_mut() {
                for r in 0..R {
                    x0[r] = (x0[r] - s[r]) * i0;
                }
            }
            j -= 1;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_small_system() {
        // K = [[4, 2, 0], [2, 5, 1], [0, 1, 3]], L by hand.
        let l00 = 2.0f64;
        let l10 = 1.0;
        let l11 = 2.0;
        let l21 = 0.5;
        let l22 = (3.0f64 - 0.25).sqrt();
        let packed = [l00, l10, 0.0, l11, l21, l22];
        let x_true = [1.0, -2.0, 0.5];
        let mut b = [
            4.0 * x_true[0] + 2.0 * x_true[1],
            2.0 * x_true[0] + 5.0 * x_true[1] + x_true[2],
            x_true[1] + 3.0 * x_true[2],
        ];
        assert!(solve_in_place(&packed, &mut b));
        for (a, e) in b.iter().zip(x_true) {
            assert!((a - e).abs() < 1e-14);
        }
        assert!(!solve_in_place(&packed[..5], &mut b));
        let mut many = [[b[0], 2.0 * b[0]], [b[1], 2.0 * b[1]], [b[2], 2.0 * b[2]]];
        let mut rhs = [
            4.0 * x_true[0] + 2.0 * x_true[1],
            2.0 * x_true[0] + 5.0 * x_true[1] + x_true[2],
            x_true[1] + 3.0 * x_true[2],
        ];
        for (m, r) in many.iter_mut().zip(rhs) {
            *m = [r, 2.0 * r];
        }
        assert!(solve_many_in_place(&packed, &mut many));
        for (m, e) in many.iter().zip(x_true) {
            assert!((m[0] - e).abs() < 1e-14 && (m[1] - 2.0 * e).abs() < 1e-14);
        }
        rhs[0] = 0.0;
        let _ = rhs;
    }

    #[test]
    fn many_matches_single_on_random_spd() {
        // K = M Mᵀ + I for a fixed pseudo-random M, sizes odd and even.
        for n in [1usize, 2, 5, 8, 13] {
            let mut seed = 12345u64;
            let mut rnd = || {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((seed >> 33) as f64 / (1u64 << 31) as f64) - 0.5
            };
            let m: std::vec::Vec<f64> = (0..n * n).map(|_| rnd()).collect();
            let mut k = std::vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    let mut v = if i == j { 1.0 } else { 0.0 };
                    for l in 0..n {
                        v += m[i * n + l] * m[j * n + l];
                    }
                    k[i * n + j] = v;
                }
            }
            // Cholesky by hand, packed by columns.
            let mut l = std::vec![0.0; n * n];
            for j in 0..n {
                let mut d = k[j * n + j];
                for p in 0..j {
                    d -= l[j * n + p] * l[j * n + p];
                }
                let d = d.sqrt();
                l[j * n + j] = d;
                for i in j + 1..n {
                    let mut v = k[i * n + j];
                    for p in 0..j {
                        v -= l[i * n + p] * l[j * n + p];
                    }
                    l[i * n + j] = v / d;
                }
            }
            let mut packed = std::vec::Vec::new();
            for j in 0..n {
                for i in j..n {
                    packed.push(l[i * n + j]);
                }
            }
            let b: std::vec::Vec<f64> = (0..n).map(|_| rnd()).collect();
            let mut single = b.clone();
            assert!(solve_in_place(&packed, &mut single));
            let mut many: std::vec::Vec<[f64; 2]> = b.iter().map(|&v| [v, -v]).collect();
            assert!(solve_many_in_place(&packed, &mut many));
            for i in 0..n {
                let kx: f64 = (0..n).map(|j| k[i * n + j] * single[j]).sum();
                assert!((kx - b[i]).abs() < 1e-10, "n = {n}");
                assert!((many[i][0] - single[i]).abs() < 1e-12);
                assert!((many[i][1] + single[i]).abs() < 1e-12);
            }
        }
    }
}
