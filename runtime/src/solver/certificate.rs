//! The duality-gap certificate: a lower bound on the step's optimal objective from a plan's
//! multipliers, so that a plan whose multipliers miss the KKT check's dual tolerance can still
//! be shown optimal to a stated accuracy.
//!
//! For any multipliers `λ` of the hard box rows (of the sign that holds at the optimum) and
//! `ν ≥ 0` of the disc, and any unit vectors `n_k`, weak duality gives
//!
//! ```text
//! f* ≥ min over all plans of  f + Σ λ (y − σ b) + Σ_k ν_k (n_k·s_brk,k − R)
//! ```
//!
//! (`n·s ≤ |s|`, so the half-plane's term is at most the disc's). Without limits the axes do
//! not couple, so the minimum is two unconstrained LQ problems, one per axis, with the
//! multipliers as linear terms on the states. With the plan's own multipliers (wrong-signed
//! ones set to zero) and `n_k` the direction of its braking points, the bound equals the
//! objective at the optimum, and `f(plan) − bound` bounds how far the plan is above it.
//!
//! Where this pays: a limit held along consecutive stages fixes each stage's input, so the
//! derivative that the limit does not bound flips its sign at every stage; the multipliers
//! then alternate about their trend, and near the ends of such an arc the refinement's
//! working-set steps trade wrong signs of multipliers whose rows cost next to nothing, round
//! after round (the objective moves by 1e-11 of itself). The certificate ends those rounds
//! as soon as the plan is optimal to the solver's promise.

use super::budget::{axis_resolve_cost, Budget};
use super::equality_lq::LqError;
use super::kkt::{signed_multiplier, Limit};
use super::plan::{held_box_rows, FactorCounts, Plan, PlanSolver};
use super::stage_problem::{StageProblem, DISC};
use super::working_set::WorkingSet;
use crate::problem::{AXES, NU, NX, ROWS};
use crate::real::Real;

/// The multipliers the bound uses: the plan's, zero where held with the wrong sign.
struct Multipliers<T, const N: usize> {
    /// Of the box rows (positive at an upper limit).
    rows: [[[T; ROWS]; N]; AXES],
    /// Of the disc, with the unit direction of the plan's braking point.
    disc: [(T, [T; AXES]); N],
}

impl<T: Real, const N: usize> Multipliers<T, N> {
    fn of(sp: &StageProblem<'_, '_, T, N>, ws: &WorkingSet<N>, plan: &Plan<T, N>) -> Self {
        let mut rows = [[[T::ZERO; ROWS]; N]; AXES];
        let mut disc = [(T::ZERO, [T::ZERO; AXES]); N];
        for k in 0..N {
            for ax in 0..AXES {
                for (r, _) in held_box_rows(sp, &ws.side[ax][k]) {
                    let side = ws.side[ax][k][r];
                    if signed_multiplier(sp, ws, plan, Limit::Row { ax, k, r, side }) > T::ZERO {
                        rows[ax][k][r] = plan.mu[ax][k][r];
                    }
                }
            }
            let s = plan.braking_point(k);
            let norm = plan.braking_radius(k);
            if ws.disc[k] && plan.nu[k] > T::ZERO && norm > T::ZERO {
                disc[k] = (plan.nu[k], [s[0] / norm, s[1] / norm]);
            }
        }
        Self { rows, disc }
    }

    /// The Lagrangian's linear term on axis `ax`'s state at stage k.
    fn linear(&self, sp: &StageProblem<'_, '_, T, N>, ax: usize, k: usize) -> [T; NX] {
        let mut g = [T::ZERO; NX];
        let mut add = |w: T, r: usize| {
            if w != T::ZERO {
                let c = sp.row_vector(r);
                for i in 0..NX {
                    g[i] += w * c[i];
                }
            }
        };
        for r in 0..ROWS {
            add(self.rows[ax][k][r], r);
        }
        let (nu, n) = self.disc[k];
        add(nu * n[ax], DISC);
        g
    }

    /// The Lagrangian's limit terms at the states `x`: `Σ λ (y − σ b) + Σ ν (n·s_brk − R)`.
    fn terms(
        &self,
        sp: &StageProblem<'_, '_, T, N>,
        ws: &WorkingSet<N>,
        x: &[[[T; NX]; N]; AXES],
    ) -> T {
        let mut sum = T::ZERO;
        for k in 0..N {
            let y: [[T; ROWS]; AXES] = core::array::from_fn(|ax| sp.rows_of(&x[ax][k]));
            for ax in 0..AXES {
                for (r, target) in held_box_rows(sp, &ws.side[ax][k]) {
                    sum += self.rows[ax][k][r] * (y[ax][r] - target);
                }
            }
            let (nu, n) = self.disc[k];
            if nu != T::ZERO {
                let s = n[0] * y[0][DISC] + n[1] * y[1][DISC];
                sum += nu * (s - sp.p.rows[DISC].bound);
            }
        }
        sum
    }
}

/// The lower bound on the optimal objective of the step from the multipliers of `plan` (the
/// plan of working set `ws`). Hard tilt-rate mode only (the soft penalty is not quadratic
/// over all plans). Each axis's unconstrained LQ problem is factored in the plan solver's
/// one-axis workspace once per step (charged to `budget` and counted in `counts` as one-axis
/// stages); later bounds of the step re-solve its vector part only.
pub fn dual_bound<T: Real, const N: usize>(
    solver: &mut PlanSolver<T, N>,
    sp: &StageProblem<'_, '_, T, N>,
    ws: &WorkingSet<N>,
    plan: &Plan<T, N>,
    budget: &mut Budget,
    counts: &mut FactorCounts,
) -> Result<T, LqError> {
    debug_assert!(!sp.soft);
    let m = Multipliers::of(sp, ws, plan);
    let r = sp.p.input_weight;
    let mut u = [[[T::ZERO; NU]; N]; AXES];
    let mut x = [[[T::ZERO; NX]; N]; AXES];
    for ax in 0..AXES {
        let (lq, chain, tol, factored) = solver.unconstrained_workspace(ax);
        let linear = |k: usize, l: &mut [T; NX]| {
            let g = m.linear(sp, ax, k);
            for i in 0..NX {
                l[i] += g[i];
            }
        };
        if *factored {
            // The Hessian is the step's: only the linear terms are new.
            if !budget.take(axis_resolve_cost(N)) {
                return Err(LqError::OutOfBudget);
            }
            lq.resolve(
                chain,
                |k, l| {
                    sp.add_stage_linear(ax, k, 0, 0, l);
                    linear(k, l);
                },
                |_, _| {},
            )?;
        } else {
            lq.factor_from(
                N - 1,
                chain,
                &r,
                tol,
                |k, q, l| {
                    sp.add_stage_cost(ax, k, 0, 0, q, l);
                    linear(k, l);
                },
                |_, _| true,
                |rows| counts.charge(budget, false, rows),
            )?;
            *factored = true;
        }
        lq.solve(chain, &sp.x0[ax], tol)?;
        u[ax] = lq.u;
        x[ax] = lq.x;
    }
    Ok(sp.objective(&u, &x) + m.terms(sp, ws, &x))
}
