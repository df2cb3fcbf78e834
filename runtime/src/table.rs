//! The explicit part of the hybrid: optimal working sets of training steps, looked up by a
//! feature of the step's parameter (partial enumeration in the sense of Pannocchia, Rawlings
//! and Wright 2007, with a nearest-neighbour index).
//!
//! The generator (`mca-codegen`) solves training drives exactly, records for every step the
//! [`feature`] of its parameter and its optimal working set, and stores them as a k-d tree
//! over the features (an implicit balanced tree: within a range of points the middle one is
//! the node, split along its stored dimension) with each point's working set run-length
//! encoded. Online, the nearest training point's working set is one candidate of the step
//! ([`crate::solver`]); it is accepted only by the same exact KKT check as any other.
//!
//! A run is packed in a `u32`: bits 0–7 the first stage, 8–15 the number of stages, 16–18
//! the row (7: the disc), 19 the axis, 20 the side (1: upper). Nothing is parsed online: the
//! generated module holds the arrays as `static`s.

use crate::problem::{ProblemError, Row, AXES, NX, ROWS};
use crate::real::Real;
use crate::solver::disc_linearization::DiscLinearization;
use crate::solver::plan::Plan;
use crate::solver::stage_problem::StageProblem;
use crate::solver::working_set::WorkingSet;

/// Dimension of the feature.
pub const FEATURES: usize = 16;
/// The row code of a disc run.
pub const DISC_RUN: u32 = 7;
/// Depth of the search stack (a balanced tree of up to 2³² points).
const STACK: usize = 33;

/// The feature of a step's parameter, per axis (8 values): the braking position
/// `s + c_v v T_s + ½ c_u a T_s²` over the disc's radius, the braking tilt and the tilt rate
/// over their limits, the change of the tilt reference Ĝ over each quarter of the horizon
/// over what the rate threshold allows in that time (`g ω_th N dt / 4`), and the mean of the
/// translation reference â over the horizon over 1 m/s². Dimensionless, order one where the
/// limits matter.
pub fn feature<T: Real, const N: usize>(sp: &StageProblem<'_, '_, T, N>) -> [T; FEATURES] {
    let p = sp.p;
    let row = |r: Row, x: &[T; NX]| {
        let spec = &p.rows[r as usize];
        let o = 3 * spec.chain.index();
        (spec.c[0] * x[o] + spec.c[1] * x[o + 1] + spec.c[2] * x[o + 2]) / spec.bound
    };
    let gravity = T::of(crate::GRAVITY);
    let omega = p.rows[Row::Omega as usize].bound;
    let quarter = gravity * omega * p.dt * T::of(N as f64 / 4.0);
    let mut f = [T::ZERO; FEATURES];
    if N == 0 {
        return f;
    }
    for ax in 0..AXES {
        let x = &sp.x0[ax];
        let o = 8 * ax;
        f[o] = row(Row::SBrk, x);
        f[o + 1] = row(Row::ThetaBrk, x);
        f[o + 2] = row(Row::Omega, x);
        let g = &sp.refs.g[ax];
        let at = |q: usize| g[(q * (N - 1)) / 4];
        for q in 0..4 {
            f[o + 3 + q] = (at(q + 1) - at(q)) / quarter;
        }
        let mut mean = T::ZERO;
        for v in &sp.refs.a[ax] {
            mean += *v;
        }
        f[o + 7] = mean / T::of(N as f64);
    }
    f
}

/// A table: the training points' features in k-d tree order, their working sets and the
/// problem they were computed for.
#[derive(Clone, Copy, Debug)]
pub struct Table<'a, T> {
    /// Horizon N the working sets are for.
    pub n: usize,
    /// Per-feature scale of the distance (1 / the feature's spread over the training points).
    pub scale: [T; FEATURES],
    /// The points, in tree order.
    pub points: &'a [[T; FEATURES]],
    /// The split dimension of each point as a tree node.
    pub split: &'a [u8],
    /// Each point's working set (index into `set_start`).
    pub set_of: &'a [u16],
    /// Working set i's runs are `runs[set_start[i]..set_start[i + 1]]`.
    pub set_start: &'a [u32],
    /// The runs of every working set.
    pub runs: &'a [u32],
}

/// Packs one run.
pub const fn pack_run(axis: u32, row: u32, side_upper: bool, start: u32, len: u32) -> u32 {
    (start & 0xff)
        | ((len & 0xff) << 8)
        | ((row & 7) << 16)
        | ((axis & 1) << 19)
        | ((side_upper as u32) << 20)
}

impl<'a, T: Real> Table<'a, T> {
    /// Checks the table's slices against each other and against horizon `n`.
    pub fn check(&self, n: usize) -> Result<(), ProblemError> {
        let sets = self.set_start.len().saturating_sub(1);
        let ok = self.n == n
            && n <= 256
            && self.points.len() == self.split.len()
            && self.points.len() == self.set_of.len()
            && !self.set_start.is_empty()
            && self.set_of.iter().all(|&s| (s as usize) < sets)
            && self.set_start.windows(2).all(|w| w[0] <= w[1])
            && self
                .set_start
                .last()
                .is_some_and(|&e| e as usize <= self.runs.len())
            && self.split.iter().all(|&d| (d as usize) < FEATURES)
            && self.runs.iter().all(|&r| {
                let (start, len) = ((r & 0xff) as usize, ((r >> 8) & 0xff) as usize);
                start + len <= n && ((r >> 16) & 7) as usize != Row::SBrk as usize
            });
        if ok {
            Ok(())
        } else {
            Err(ProblemError::Table)
        }
    }

    /// The index of the training point nearest `f` (scaled Euclidean distance), if any.
    pub fn nearest(&self, f: &[T; FEATURES]) -> Option<usize> {
        let dist = |i: usize| {
            let mut d = T::ZERO;
            for j in 0..FEATURES {
                let e = (self.points[i][j] - f[j]) * self.scale[j];
                d += e * e;
            }
            d
        };
        let mut best: Option<(usize, T)> = None;
        // Ranges still to visit, with the squared distance bound from their splitting plane.
        let mut stack = [(0usize, 0usize, T::ZERO); STACK];
        let mut top = 0;
        stack[top] = (0, self.points.len(), T::ZERO);
        top += 1;
        while top > 0 {
            top -= 1;
            let (lo, hi, bound) = stack[top];
            if lo >= hi || best.is_some_and(|(_, b)| bound >= b) {
                continue;
            }
            let mid = lo + (hi - lo) / 2;
            let d = dist(mid);
            if best.is_none_or(|(_, b)| d < b) {
                best = Some((mid, d));
            }
            let dim = self.split[mid] as usize;
            let diff = (f[dim] - self.points[mid][dim]) * self.scale[dim];
            let plane = diff * diff;
            let (near, far) = if diff < T::ZERO {
                ((lo, mid), (mid + 1, hi))
            } else {
                ((mid + 1, hi), (lo, mid))
            };
            // Far side first on the stack, so the near side is searched first.
            if top + 2 > STACK {
                // Deeper than any balanced tree of this size: search the near side only.
                stack[top] = (near.0, near.1, T::ZERO);
                top += 1;
                continue;
            }
            stack[top] = (far.0, far.1, plane);
            stack[top + 1] = (near.0, near.1, T::ZERO);
            top += 2;
        }
        best.map(|(i, _)| i)
    }

    /// Decodes working set `set` into `ws`; the disc's half-planes of its stages are taken at
    /// the braking points of `near` (a plan of this step), where they are not at the centre.
    pub fn decode<const N: usize>(
        &self,
        set: usize,
        ws: &mut WorkingSet<N>,
        lin: &mut DiscLinearization<T, N>,
        near: &Plan<T, N>,
    ) -> bool {
        let (Some(&start), Some(&end)) = (self.set_start.get(set), self.set_start.get(set + 1))
        else {
            return false;
        };
        let Some(runs) = self.runs.get(start as usize..end as usize) else {
            return false;
        };
        *ws = WorkingSet::empty();
        for &r in runs {
            let (first, len) = ((r & 0xff) as usize, ((r >> 8) & 0xff) as usize);
            let (row, axis) = (((r >> 16) & 7) as usize, ((r >> 19) & 1) as usize);
            let side = if (r >> 20) & 1 == 1 { 1 } else { -1 };
            for k in first..(first + len).min(N) {
                if row as u32 == DISC_RUN {
                    ws.disc[k] = true;
                    lin.take_at(k, near.braking_point(k), T::ZERO);
                } else if row < ROWS {
                    ws.side[axis][k][row] = side;
                }
            }
        }
        true
    }

    /// The table's candidate for the step `sp` into `ws` (false if the table is empty).
    pub fn candidate<const N: usize>(
        &self,
        sp: &StageProblem<'_, '_, T, N>,
        ws: &mut WorkingSet<N>,
        lin: &mut DiscLinearization<T, N>,
        near: &Plan<T, N>,
    ) -> bool {
        let f = feature(sp);
        match self.nearest(&f) {
            Some(i) => self.decode(self.set_of[i] as usize, ws, lin, near),
            None => false,
        }
    }
}

/// Run-length encodes a working set (the runs [`Table::decode`] reads).
pub fn encode<const N: usize>(ws: &WorkingSet<N>, mut push: impl FnMut(u32)) {
    for ax in 0..AXES {
        for r in 0..ROWS {
            if r == Row::SBrk as usize {
                continue;
            }
            let mut k = 0;
            while k < N {
                let side = ws.side[ax][k][r];
                if side == 0 {
                    k += 1;
                    continue;
                }
                let start = k;
                while k < N && ws.side[ax][k][r] == side && k - start < 255 {
                    k += 1;
                }
                push(pack_run(
                    ax as u32,
                    r as u32,
                    side > 0,
                    start as u32,
                    (k - start) as u32,
                ));
            }
        }
    }
    let mut k = 0;
    while k < N {
        if !ws.disc[k] {
            k += 1;
            continue;
        }
        let start = k;
        while k < N && ws.disc[k] && k - start < 255 {
            k += 1;
        }
        push(pack_run(
            0,
            DISC_RUN,
            true,
            start as u32,
            (k - start) as u32,
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec;
    use std::vec::Vec;

    #[test]
    fn encode_decode_round_trip() {
        let mut ws = WorkingSet::<10>::empty();
        ws.side[0][2][0] = 1;
        ws.side[0][3][0] = 1;
        ws.side[0][4][0] = -1;
        ws.side[1][9][5] = -1;
        ws.disc[0] = true;
        ws.disc[1] = true;
        let mut runs = Vec::new();
        encode(&ws, |r| runs.push(r));
        assert_eq!(runs.len(), 4);
        let points = [[0.0f64; FEATURES]];
        let table = Table {
            n: 10,
            scale: [1.0; FEATURES],
            points: &points,
            split: &[0],
            set_of: &[0],
            set_start: &[0, runs.len() as u32],
            runs: &runs,
        };
        assert!(table.check(10).is_ok());
        assert!(table.check(11).is_err());
        let (mut back, mut lin) = (WorkingSet::<10>::empty(), DiscLinearization::default());
        let mut near = Plan::<f64, 10>::default();
        near.y[1][0][Row::SBrk as usize] = 2.0;
        assert!(table.decode(0, &mut back, &mut lin, &near));
        assert_eq!(back, ws);
        assert_eq!(lin.normal[0], [0.0, 1.0]);
    }

    #[test]
    fn nearest_matches_brute_force() {
        // A tree built as the generator builds it: median split on the widest dimension.
        let mut pts: Vec<[f64; FEATURES]> = (0..200)
            .map(|i| {
                let x = i as f64;
                core::array::from_fn(|j| ((x * (j as f64 + 1.3)).sin() * 10.0).fract())
            })
            .collect();
        let mut split = vec![0u8; pts.len()];
        fn build(p: &mut [[f64; FEATURES]], s: &mut [u8]) {
            if p.is_empty() {
                return;
            }
            let spread = |j: usize| {
                let (lo, hi) = p
                    .iter()
                    .fold((f64::MAX, f64::MIN), |(l, h), q| (l.min(q[j]), h.max(q[j])));
                hi - lo
            };
            let dim = (0..FEATURES)
                .max_by(|&a, &b| spread(a).total_cmp(&spread(b)))
                .unwrap();
            p.sort_by(|a, b| a[dim].total_cmp(&b[dim]));
            let mid = p.len() / 2;
            s[mid] = dim as u8;
            let (l, r) = p.split_at_mut(mid);
            let (sl, sr) = s.split_at_mut(mid);
            build(l, sl);
            build(&mut r[1..], &mut sr[1..]);
        }
        build(&mut pts, &mut split);
        let set_of = vec![0u16; pts.len()];
        let table = Table {
            n: 1,
            scale: [1.0; FEATURES],
            points: &pts,
            split: &split,
            set_of: &set_of,
            set_start: &[0, 0],
            runs: &[],
        };
        for q in 0..50 {
            let f: [f64; FEATURES] =
                core::array::from_fn(|j| (((q * 7 + j) as f64) * 0.37).fract());
            let d = |i: usize| {
                (0..FEATURES)
                    .map(|j| (pts[i][j] - f[j]).powi(2))
                    .sum::<f64>()
            };
            let brute = (0..pts.len())
                .min_by(|&a, &b| d(a).total_cmp(&d(b)))
                .unwrap();
            assert_eq!(table.nearest(&f), Some(brute));
        }
    }
}
