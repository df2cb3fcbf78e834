//! A convex QP with disc (second-order cone) constraints, in a form any solver can take.
//!
//! minimise ½ zᵀP z + qᵀz + constant
//! subject to  E z = e,  l ≤ C z ≤ u,  ‖(G₁ z + h₁, G₂ z + h₂)‖ ≤ r for every disc.
//!
//! The constant makes the objective equal the paper's cost value, so two forms of the same
//! problem (condensed, sparse) can be compared by objective.

/// Bounds at or beyond this magnitude are infinite (DESIGN.md, `qps.jsonl`).
pub const INFINITE_BOUND: f64 = 1e20;

/// A sparse row: `(column, coefficient)` pairs.
pub type Row = Vec<(usize, f64)>;

/// `l ≤ row·z ≤ u`.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxRow {
    /// The row.
    pub row: Row,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

/// `‖(row₀·z + h₀, row₁·z + h₁)‖ ≤ radius`.
#[derive(Clone, Debug, PartialEq)]
pub struct DiscRow {
    /// The two rows (longitudinal, lateral).
    pub rows: [Row; 2],
    /// Their constant offsets.
    pub offset: [f64; 2],
    /// Radius of the disc.
    pub radius: f64,
}

/// The QP. P is stored as its upper triangle (i ≤ j), duplicates summed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ConeQp {
    /// Number of variables.
    pub n: usize,
    /// Upper-triangle entries `(i, j, value)` of P, i ≤ j.
    pub p_upper: Vec<(usize, usize, f64)>,
    /// Linear cost q.
    pub q: Vec<f64>,
    /// Constant cost term.
    pub constant: f64,
    /// Equality rows `E z = e`.
    pub eq: Vec<(Row, f64)>,
    /// Two-sided inequality rows.
    pub boxes: Vec<BoxRow>,
    /// Disc constraints.
    pub discs: Vec<DiscRow>,
}

fn dot(row: &Row, z: &[f64]) -> f64 {
    row.iter().map(|&(j, c)| c * z[j]).sum()
}

impl ConeQp {
    /// ½ zᵀP z + qᵀz + constant.
    pub fn objective(&self, z: &[f64]) -> f64 {
        let mut quad = 0.0;
        for &(i, j, v) in &self.p_upper {
            quad += if i == j {
                0.5 * v * z[i] * z[i]
            } else {
                v * z[i] * z[j]
            };
        }
        quad + self.q.iter().zip(z).map(|(a, b)| a * b).sum::<f64>() + self.constant
    }

    /// Largest violation of any constraint at `z` (0 when feasible).
    pub fn max_violation(&self, z: &[f64]) -> f64 {
        let mut worst: f64 = 0.0;
        for (row, e) in &self.eq {
            worst = worst.max((dot(row, z) - e).abs());
        }
        for b in &self.boxes {
            let v = dot(&b.row, z);
            worst = worst.max(b.lo - v).max(v - b.hi);
        }
        for d in &self.discs {
            let x = dot(&d.rows[0], z) + d.offset[0];
            let y = dot(&d.rows[1], z) + d.offset[1];
            worst = worst.max(x.hypot(y) - d.radius);
        }
        worst
    }

    /// True when every index is below `n` and `q` has length `n` (what a solver needs).
    pub fn is_well_formed(&self) -> bool {
        let n = self.n;
        let row_ok = |r: &Row| r.iter().all(|&(j, v)| j < n && v.is_finite());
        self.q.len() == n
            && self
                .p_upper
                .iter()
                .all(|&(i, j, v)| i < n && j < n && v.is_finite())
            && self.eq.iter().all(|(r, _)| row_ok(r))
            && self.boxes.iter().all(|b| row_ok(&b.row))
            && self
                .discs
                .iter()
                .all(|d| row_ok(&d.rows[0]) && row_ok(&d.rows[1]))
    }

    /// P as a dense symmetric matrix (row major), for exports and checks.
    pub fn p_dense(&self) -> Vec<Vec<f64>> {
        let mut p = vec![vec![0.0; self.n]; self.n];
        for &(i, j, v) in &self.p_upper {
            p[i][j] += v;
            if i != j {
                p[j][i] += v;
            }
        }
        p
    }
}
