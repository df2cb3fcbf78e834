//! Condensed prediction: every predicted quantity as an affine map of the initial state and
//! the input sequence.
//!
//! For one axis with inputs `U = [u_0, u_1, …, u_{N−1}]`, `u_i = [j_i, j_ang,i]`, the state
//! after k samples is `x_k = A^k x_0 + Σ_{i<k} A^{k−1−i} B u_i`. A quantity `c·x_k` over
//! k = 1..N is therefore `M·U + F·x_0`, with M (N × 2N, lower block triangular) and F (N × 6).
//! Because the axis is two independent triple integrators, `c·A^m·B` splits into a
//! translational and a tilt part and the maps are built from the 3×3 chain alone.

use crate::model::{NU, NX};
use mca_runtime::Chain;
use nalgebra::DMatrix;

/// The affine prediction `q = M·U + F·x_0` of one quantity over the horizon (k = 1..N).
#[derive(Clone, Debug, PartialEq)]
pub struct PredictionMap {
    /// M, N × (2N): effect of the inputs.
    pub m: DMatrix<f64>,
    /// F, N × 6: effect of the initial state.
    pub f: DMatrix<f64>,
}

impl PredictionMap {
    /// Builds the map of the functional `c` (over `[s, v, a, θ, ω, α]`) for horizon `n` at
    /// sample time `dt`.
    pub fn new(c: &[f64; NX], n: usize, dt: f64) -> Self {
        let chain = Chain::new(dt);
        // Row vectors c_t·A^m and c_r·A^m for m = 0..=N, per chain.
        let powers = |c3: [f64; 3]| {
            let mut rows = Vec::with_capacity(n + 1);
            let mut r = c3;
            for _ in 0..=n {
                rows.push(r);
                let a = &chain.a;
                r = [
                    r[0] * a[0][0] + r[1] * a[1][0] + r[2] * a[2][0],
                    r[0] * a[0][1] + r[1] * a[1][1] + r[2] * a[2][1],
                    r[0] * a[0][2] + r[1] * a[1][2] + r[2] * a[2][2],
                ];
            }
            rows
        };
        let rt = powers([c[0], c[1], c[2]]);
        let rr = powers([c[3], c[4], c[5]]);
        let dot_b = |r: &[f64; 3]| r[0] * chain.b[0] + r[1] * chain.b[1] + r[2] * chain.b[2];
        let gt: Vec<f64> = rt.iter().map(dot_b).collect();
        let gr: Vec<f64> = rr.iter().map(dot_b).collect();

        let mut m = DMatrix::zeros(n, NU * n);
        let mut f = DMatrix::zeros(n, NX);
        for k in 1..=n {
            for i in 0..k {
                m[(k - 1, NU * i)] = gt[k - 1 - i];
                m[(k - 1, NU * i + 1)] = gr[k - 1 - i];
            }
            for j in 0..3 {
                f[(k - 1, j)] = rt[k][j];
                f[(k - 1, 3 + j)] = rr[k][j];
            }
        }
        Self { m, f }
    }
}

/// Forward simulation of one axis, for checking the maps: the states x_1..x_N.
pub fn simulate_axis(x0: &[f64; NX], inputs: &[f64], dt: f64) -> Vec<[f64; NX]> {
    let chain = Chain::new(dt);
    let mut t = mca_runtime::ChainState::from_array([x0[0], x0[1], x0[2]]);
    let mut r = mca_runtime::ChainState::from_array([x0[3], x0[4], x0[5]]);
    inputs
        .chunks_exact(NU)
        .map(|u| {
            t = chain.step(t, u[0]);
            r = chain.step(r, u[1]);
            [t.p, t.v, t.a, r.p, r.v, r.a]
        })
        .collect()
}
