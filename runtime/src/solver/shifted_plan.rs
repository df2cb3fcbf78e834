//! The last step's plan, shifted by one sample and checked: what a step applies when its
//! budget runs out before the refinement has found any plan that holds every limit.
//!
//! The last plan's inputs of stages 1..N−1 become this step's inputs 0..N−2. The new last
//! input is the old last one, limited so that the new last state holds every box limit and
//! the disc ([`safe_command::limit`], exact one sample ahead). After a step that applied no
//! such plan, the plan kept is the one before, shifted by one sample more. The plan is simulated from the
//! measured state, not taken from the last prediction, and used only if every hard box row
//! and the disc hold at every stage to the KKT check's primal tolerance: then the status
//! `suboptimal` means what it says (a plan that holds every limit over the horizon, so the
//! braking constraints keep their meaning), where it would otherwise be `iteration_cap` (a
//! plan limited one sample ahead only).
//!
//! The shifted plan is then moved toward the refinement's last plan of the step as far as
//! every limit still holds ([`blend_toward`]): both start from the measured state and the
//! dynamics are linear, so every plan between them is a plan, and the limits are convex.

use super::dense::ChainModel;
use super::kkt::KktTolerances;
use super::plan::Plan;
use super::safe_command;
use super::stage_problem::{StageProblem, DISC};
use crate::problem::{AXES, NU, NX, ROWS};
use crate::real::Real;

/// The inputs of the last plan that held every limit, kept for the steps after it.
#[derive(Clone, Copy, Debug)]
pub struct LastInputs<T, const N: usize> {
    /// Inputs `[j, j_ang]` per axis and stage, the first as actually sent.
    u: [[[T; NU]; N]; AXES],
    /// Samples since that plan's step (at least 1 once a step has passed; none kept while
    /// 0 or at least N).
    age: usize,
}

impl<T: Real, const N: usize> Default for LastInputs<T, N> {
    fn default() -> Self {
        Self {
            u: [[[T::ZERO; NU]; N]; AXES],
            age: N,
        }
    }
}

impl<T: Real, const N: usize> LastInputs<T, N> {
    /// Keeps the inputs of the plan a step applied if it held every limit (`feasible`), with
    /// `command` (what was sent) as the first; else ages the plan kept, so that the next step
    /// shifts it by one sample more.
    pub fn keep(&mut self, u: &[[[T; NU]; N]; AXES], command: [[T; NU]; AXES], feasible: bool) {
        if !feasible {
            self.age = (self.age + 1).min(N);
            return;
        }
        self.u = *u;
        for (ax, c) in command.iter().enumerate() {
            self.u[ax][0] = *c;
        }
        self.age = 1;
    }

    /// Forgets them: the next step has no shifted plan.
    pub fn forget(&mut self) {
        self.age = N;
    }

    /// The shifted plan from this step's measured state into `plan` (inputs, states and
    /// rows; no multipliers); true if it holds every hard limit at every stage to what a
    /// solved plan may cross it by ([`holds_limits`]). The
    /// kept plan's inputs from its stage `age` on come first; each stage after them repeats
    /// the last input, limited to the next state's limits.
    pub fn shifted_into(
        &self,
        sp: &StageProblem<'_, '_, T, N>,
        chain: &ChainModel<T>,
        tol: &KktTolerances<T>,
        plan: &mut Plan<T, N>,
    ) -> bool {
        let age = self.age;
        if age == 0 || age >= N {
            return false;
        }
        let mut x = *sp.x0;
        for k in 0..N {
            let u: [[T; NU]; AXES] = if k + age < N {
                [self.u[0][k + age], self.u[1][k + age]]
            } else {
                let (limited, feasible) =
                    safe_command::limit(sp.p, &x, [plan.u[0][k - 1], plan.u[1][k - 1]], sp.soft);
                if !feasible {
                    return false;
                }
                limited
            };
            for ax in 0..AXES {
                x[ax] = chain.step::<NX, NU>(&x[ax], &u[ax]);
                plan.u[ax][k] = u[ax];
                plan.x[ax][k] = x[ax];
                plan.y[ax][k] = sp.rows_of(&x[ax]);
                plan.mu[ax][k] = [T::ZERO; ROWS];
            }
            plan.nu[k] = T::ZERO;
        }
        holds_limits(sp, plan, tol)
    }
}

/// Moves `plan`, which holds every hard limit, toward `toward`, a plan of the same step from
/// the same state that may cross some: to `(1 − t) plan + t toward` with the largest
/// `t ≤ 1` at which every hard box row and the disc still hold (a ratio test per row; the
/// disc's is the root of a quadratic). Inputs, states and rows are blended, the multipliers
/// left as they are (a shifted plan has none). Returns t.
pub fn blend_toward<T: Real, const N: usize>(
    sp: &StageProblem<'_, '_, T, N>,
    plan: &mut Plan<T, N>,
    toward: &Plan<T, N>,
) -> T {
    let rows = &sp.p.rows;
    let mut t = T::ONE;
    for k in 0..N {
        for ax in 0..AXES {
            for r in (0..DISC).filter(|&r| sp.is_hard_box(r)) {
                let (a, c, b) = (plan.y[ax][k][r], toward.y[ax][k][r], rows[r].bound);
                if c > b {
                    t = t.min((b - a) / (c - a));
                } else if c < -b {
                    t = t.min((a + b) / (a - c));
                }
            }
        }
        let radius = rows[DISC].bound;
        if toward.braking_radius(k) > radius {
            let (s, e) = (plan.braking_point(k), toward.braking_point(k));
            let d = [e[0] - s[0], e[1] - s[1]];
            let qa = d[0] * d[0] + d[1] * d[1];
            let qb = s[0] * d[0] + s[1] * d[1];
            let qc = s[0] * s[0] + s[1] * s[1] - radius * radius;
            // |s + t d| = R at the positive root (qc ≤ 0: s is inside; else no step).
            let root = if qc <= T::ZERO {
                (-qb + (qb * qb - qa * qc).sqrt()) / qa
            } else {
                T::ZERO
            };
            t = t.min(root);
        }
    }
    let t = t.max(T::ZERO);
    if t > T::ZERO {
        plan.blend_trajectory(toward, t);
    }
    t
}

/// Whether every hard box row and the disc of `plan` hold at every stage to what a solved
/// plan may cross a limit by: `tol.primal` of the limit or `tol.certified_violation` in its
/// unit, whichever is larger (so that the shifted plan of a solved step holds). In soft
/// tilt-rate mode the threshold is not a limit.
pub fn holds_limits<T: Real, const N: usize>(
    sp: &StageProblem<'_, '_, T, N>,
    plan: &Plan<T, N>,
    tol: &KktTolerances<T>,
) -> bool {
    let rows = &sp.p.rows;
    let within = |bound: T| bound + (bound * tol.primal).max(tol.certified_violation);
    let disc = within(rows[DISC].bound);
    let boxes: [T; DISC] = core::array::from_fn(|r| within(rows[r].bound));
    (0..N).all(|k| {
        plan.braking_radius(k) <= disc
            && (0..AXES).all(|ax| {
                (0..DISC).all(|r| !sp.is_hard_box(r) || plan.y[ax][k][r].abs() <= boxes[r])
            })
    })
}
