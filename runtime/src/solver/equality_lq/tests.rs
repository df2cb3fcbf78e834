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

#[test]
fn rows_changed_on_kept_factors_equal_a_new_factorization() {
    use super::schur::{Change, Responses};
    // W₀: rows at three stages, stage 5's carried down to stage 4.
    let base = [
        (1, row(0, [0.0, 1.0, 0.0]), 0.01),
        (3, row(1, [1.0, 0.0, 0.0]), 0.02),
        (5, row(0, [1.0, 0.0, 0.0]), 0.1),
        (5, row(0, [0.0, 1.0, 0.0]), 0.0),
    ];
    let mut lq = EqualityLq::<f64, N, S, M, 6>::default();
    factor_solve(&mut lq, N - 1, &base, 0.0);
    let kept = (lq.u, lq.x, lq.mu);
    let tol = Tolerances::for_precision();
    let mut responses = Responses::<f64, N, S, M, 6, 4>::default();
    // Stage 3's row dropped (slot 0), one row added at stage 4 and one at stage 5.
    let added = [
        (4, row(1, [0.0, 1.0, 0.0]), -0.015),
        (5, row(1, [1.0, 0.2, 0.0]), 0.03),
    ];
    let changes: Vec<(usize, Change<f64, S>)> = [(3, Change::Dropped { slot: 0 })]
        .into_iter()
        .chain(
            added
                .iter()
                .map(|&(k, phi, d)| (k, Change::Added { phi, d })),
        )
        .collect();
    assert_eq!(responses.missing(&changes), Some(3));
    let mut out = Solution::default();
    let mut alpha = [0.0; 4];
    let mut charged = 0;
    responses
        .solve(
            &mut lq,
            &chain(),
            &tol,
            &changes,
            || {
                charged += 1;
                true
            },
            &mut out,
            &mut alpha,
        )
        .unwrap();
    assert_eq!(charged, 3);
    // The factors' own solution is as it was.
    assert_eq!((lq.u, lq.x, lq.mu), kept);
    // A new factorization of the changed set, its rows in each stage's order.
    let changed: Vec<_> = base
        .iter()
        .filter(|(k, _, _)| *k != 3)
        .chain(&added)
        .copied()
        .collect();
    let mut fresh = EqualityLq::<f64, N, S, M, 6>::default();
    factor_solve(&mut fresh, N - 1, &changed, 0.0);
    let close = |a: &[f64], b: &[f64]| {
        let scale = b.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-10 * scale)
    };
    assert!(
        close(out.u.as_flattened(), fresh.u.as_flattened()),
        "{:?}\n{:?}",
        out.u,
        fresh.u
    );
    assert!(close(out.x.as_flattened(), fresh.x.as_flattened()));
    // Multipliers: the kept rows' in the factors' order, the added rows' as their unknowns,
    // the dropped row's zero.
    let scale = fresh
        .mu
        .as_flattened()
        .iter()
        .fold(1.0f64, |m, v| m.max(v.abs()));
    let near = |a: f64, b: f64| (a - b).abs() <= 1e-10 * scale;
    assert!(near(out.mu[1][0], fresh.mu[1][0]));
    assert!(
        near(out.mu[3][0], 0.0),
        "dropped row's multiplier {}",
        out.mu[3][0]
    );
    assert!(
        near(alpha[1], fresh.mu[4][0]),
        "{} vs {}",
        alpha[1],
        fresh.mu[4][0]
    );
    assert!(near(out.mu[5][0], fresh.mu[5][0]) && near(out.mu[5][1], fresh.mu[5][1]));
    assert!(near(alpha[2], fresh.mu[5][2]));
    // The rows hold, and the change was not nothing.
    for (k, phi, d) in &changed {
        assert!((dot(phi, &out.x[*k]) - d).abs() < 1e-10, "stage {k}");
    }
    assert!(!close(out.u.as_flattened(), lq.u.as_flattened()));
    // Fewer changes later in the step reuse the responses: nothing charged.
    assert_eq!(responses.missing(&changes[1..]), Some(0));
    responses
        .solve(
            &mut lq,
            &chain(),
            &tol,
            &changes[1..],
            || false,
            &mut out,
            &mut alpha,
        )
        .unwrap();
    // A row dependent on the kept ones (stage 1's again) is left to a factorization.
    let dependent = [(
        1,
        Change::Added {
            phi: row(0, [0.0, 2.0, 0.0]),
            d: 0.02,
        },
    )];
    assert_eq!(
        responses.solve(
            &mut lq,
            &chain(),
            &tol,
            &dependent,
            || true,
            &mut out,
            &mut alpha
        ),
        Err(LqError::Inconsistent)
    );
}
