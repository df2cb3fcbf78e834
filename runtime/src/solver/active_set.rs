//! The refinement: from a candidate working set to the optimum in few factorizations.
//!
//! Each round solves the candidate exactly ([`super::plan`]), checks the complete KKT
//! conditions ([`super::kkt`]) and, if they fail, takes a primal-dual working-set step
//! (every wrong-signed limit dropped, every crossed one added) while turning the disc's
//! half-planes to the new braking points (a Newton step on the circle). A step that asks
//! for an infeasible set is retried from the last set that solved, one change at a time; so
//! is a set seen before (a cycle). Every round is charged to the step's [`Budget`].

use super::budget::{plan_solve_units, Budget};
use super::dense::ChainModel;
use super::kkt::{self, Kkt, KktTolerances, StepSize};
use super::plan::{DiscLinearization, Plan, PlanSolver};
use super::stage_problem::StageProblem;
use super::working_set::WorkingSet;
use crate::real::Real;

/// How a refinement ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// The plan satisfies the KKT conditions: it is the optimum.
    Optimal,
    /// The budget ran out first.
    Budget,
    /// The round limit was reached, or a step changed nothing while the check still failed.
    Stalled,
}

/// Counts of one step's refinement work.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RefineCounts {
    /// Plans solved (factorizations of the working set).
    pub solves: u32,
    /// Of those, of both axes together (the disc held).
    pub joint_solves: u32,
    /// Working-set steps taken.
    pub working_set_steps: u32,
    /// Solves that failed (an infeasible or degenerate working set).
    pub failed_solves: u32,
}

/// Rounds of the last working sets remembered to notice a cycle.
const HISTORY: usize = 8;

/// The refinement's workspace: the plan solver and two plans, the last round's and the best
/// feasible one of this step (a round writes into the one that is not the best).
#[derive(Clone, Debug)]
pub struct Refinement<T, const N: usize> {
    /// Turns working sets into plans.
    pub solver: PlanSolver<T, N>,
    plans: [Plan<T, N>; 2],
    current: usize,
    best: Option<(usize, T)>,
    /// The KKT residuals of the last round.
    pub kkt: Kkt<T>,
    history: [u64; HISTORY],
}

impl<T: Real, const N: usize> Refinement<T, N> {
    /// A workspace around a plan solver.
    pub fn new(solver: PlanSolver<T, N>) -> Self {
        Self {
            solver,
            plans: [Plan::default(), Plan::default()],
            current: 0,
            best: None,
            kkt: Kkt::default(),
            history: [0; HISTORY],
        }
    }

    /// Forgets the best plan of the previous step.
    pub fn start_step(&mut self) {
        self.best = None;
    }

    /// The last round's plan.
    pub fn last(&self) -> &Plan<T, N> {
        &self.plans[self.current]
    }

    /// The best feasible plan of this step and its objective, if any.
    pub fn best(&self) -> Option<(&Plan<T, N>, T)> {
        self.best.map(|(i, j)| (&self.plans[i], j))
    }

    /// Refines `ws` (and the disc's linearisation `lin`) for at most `rounds` rounds.
    #[allow(clippy::too_many_arguments)]
    pub fn refine(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        chain: &ChainModel<T>,
        ws: &mut WorkingSet<N>,
        lin: &mut DiscLinearization<T, N>,
        tol: &KktTolerances<T>,
        budget: &mut Budget,
        rounds: u32,
        counts: &mut RefineCounts,
    ) -> Outcome {
        let mut size = StepSize::All;
        let mut last_good: Option<WorkingSet<N>> = None;
        self.history = [0; HISTORY];
        for round in 0..rounds {
            if !budget.take(plan_solve_units(N, ws.holds_disc())) {
                return Outcome::Budget;
            }
            counts.solves += 1;
            counts.joint_solves += ws.holds_disc() as u32;
            if self.best.is_some_and(|(i, _)| i == self.current) {
                self.current = 1 - self.current;
            }
            let plan = &mut self.plans[self.current];
            if self.solver.solve(sp, ws, lin, plan).is_err() {
                counts.failed_solves += 1;
                // Too much asked at once: back to the last set that solved, then one change.
                match last_good {
                    Some(good) if size == StepSize::All => {
                        *ws = good;
                        size = StepSize::One;
                        last_good = None;
                        continue;
                    }
                    _ => return Outcome::Stalled,
                }
            }
            let plan = &self.plans[self.current];
            self.kkt = kkt::check(sp, chain, ws, plan);
            if self.kkt.feasible(tol) {
                let j = sp.objective(&plan.u, &plan.x);
                if self.best.is_none_or(|(_, b)| j < b) {
                    self.best = Some((self.current, j));
                }
            }
            if self.kkt.holds(tol) {
                return Outcome::Optimal;
            }
            let turned = turn(ws, lin, plan, tol);
            let before = *ws;
            let changes = kkt::update(sp, ws, plan, &self.kkt, tol, size);
            if !changes.any() && !turned {
                return Outcome::Stalled;
            }
            // A newly held disc stage takes its half-plane at the plan's braking point.
            for k in 0..N {
                if ws.disc[k] && !before.disc[k] {
                    lin.take_at(k, plan.braking_point(k), T::ZERO);
                }
            }
            if changes.any() {
                counts.working_set_steps += 1;
                let fp = ws.fingerprint();
                if self.history.contains(&fp) && size == StepSize::All {
                    // A cycle: undo, and change one limit at a time from here.
                    *ws = before;
                    size = StepSize::One;
                    kkt::update(sp, ws, plan, &self.kkt, tol, size);
                }
                self.history[round as usize % HISTORY] = ws.fingerprint();
            }
            last_good = Some(before);
        }
        Outcome::Stalled
    }
}

/// Turns the half-planes of the held disc stages to the plan's braking points (and their
/// curvature weights to the new multipliers); true if a normal moved by more than the
/// stationarity tolerance (then another round is worth it).
fn turn<T: Real, const N: usize>(
    ws: &WorkingSet<N>,
    lin: &mut DiscLinearization<T, N>,
    plan: &Plan<T, N>,
    tol: &KktTolerances<T>,
) -> bool {
    let mut moved = false;
    for k in 0..N {
        if !ws.disc[k] {
            continue;
        }
        let old = lin.normal[k];
        if lin.take_at(k, plan.braking_point(k), plan.nu[k]) {
            let n = lin.normal[k];
            let (d0, d1) = (n[0] - old[0], n[1] - old[1]);
            moved |= (d0 * d0 + d1 * d1).sqrt() > tol.stationarity;
        }
    }
    moved
}
