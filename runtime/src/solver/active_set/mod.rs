//! The refinement: from a candidate working set to the optimum in few factorizations.
//!
//! Each round solves the candidate exactly ([`super::plan`]), checks the complete KKT
//! conditions ([`super::kkt`]) and, if they fail, takes a primal-dual working-set step
//! (every wrong-signed limit dropped, every crossed one added; in its guided form, while the
//! budget affords the rounds after it, fewer added: [`kkt::update`]) while turning the disc's
//! half-planes to the new braking points (a Newton step on the circle; above the stages the
//! step changes, only those that turn by more than the stationarity tolerance, so that the
//! next solve keeps the factors there: `DEFER_TURN`). A step that asks
//! for an infeasible set is retried from the last set that solved, one change at a time; so
//! is a set seen before (a cycle). A round that only turns the half-planes is re-solved on
//! the kept factors while that converges (`CHORDS`, `CHORD_GAIN`). A step whose candidate is
//! the working set the last step's factors hold first re-solves it on them, from the last
//! plan one sample on (not counted as a round; a solve follows if its plan misses the
//! check). On one-axis factors a miss costs a plan's tail besides the chord, so after a miss
//! that chord waits a number of steps that doubles with each miss in a row ([`AcrossSteps`]).
//! Every round is charged to the step's [`Budget`].

mod across_steps;
mod dual;
mod progress;

use super::budget::{plan_tail_cost, stationarity_cost, Budget, Cost};
use super::certificate;
use super::dense::ChainModel;
use super::disc_linearization::DiscLinearization;
use super::equality_lq::LqError;
use super::kkt::{self, signed_multiplier, Kkt, KktTolerances, Limit, StepSize};
use super::plan::{FactorCounts, Plan, PlanSolver};
use super::shifted_plan::{blend_toward, holds_limits};
use super::stage_problem::StageProblem;
use super::working_set::WorkingSet;
use crate::problem::{AXES, ROWS};
use crate::real::Real;
use across_steps::AcrossSteps;
use progress::Progress;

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
    /// Plans re-solved on kept factors (no backward pass: [`PlanSolver::resolve_turned`]),
    /// on two-axis factors after a turn of the disc's half-planes alone, or on the last
    /// step's factors as the step's first plan; not counted in `solves`.
    pub resolves: u32,
    /// The backward-pass stages of all solves, and the equalities they held.
    pub factored: FactorCounts,
    /// KKT checks of solved plans that measured stationarity (the others skipped it: the plan
    /// crossed a free limit or held a wrong-signed one).
    pub stationarity_sweeps: u32,
    /// Duality-gap bounds computed ([`certificate`]).
    pub certificates: u32,
    /// Whether the refinement ended on a certified plan (one that missed the KKT check's dual
    /// or stationarity tolerance, shown optimal to the solver's promise by the bound).
    pub certified: bool,
}

/// Rounds of the last working sets remembered to notice a cycle.
const HISTORY: usize = 8;
/// Primal-dual rounds before the dual steps take over, unless they cycle, stall or stop
/// making progress ([`progress`]) first. The
/// primal-dual steps change many limits at once and usually converge in a few rounds; after a
/// large change of the references (a step without preview) they need more, and the dual steps,
/// one limit per solve, cost far more than the rounds they replace (README: measurements).
const PRIMAL_DUAL_ROUNDS: u32 = 20;
/// Plan solves like the round's own the budget must still afford for the round to take the
/// guided working-set step ([`StepSize::Guided`]): fewer rounds where it has them, but a
/// next plan that crosses a limit more often, which one more plain round repairs.
const GUIDED_SOLVES_LEFT: u32 = 2;
/// Turns in a row re-solved on kept factors ([`PlanSolver::resolve_turned`]) before a full
/// solve: each converges at the rate of the turn since the factors' half-planes, so a few are
/// worth it.
const CHORDS: u32 = 4;
/// A turn re-solved on kept factors must cut the KKT residual by this factor, or the next
/// round is a full solve (a chord step costs about a third of one).
const CHORD_GAIN: f64 = 4.0;
/// The step's plan solve from which a plan that misses the KKT check may be certified by the
/// duality-gap bound ([`certificate`]): a bound costs about half a two-axis solve, more than
/// the first rounds' turns and steps usually need to finish, and one that fails says that the
/// wrong-signed multipliers still matter. Each later bound waits for twice the solves of the
/// one before (the 3rd, 6th, 12th), so failed bounds cost at most a sixth of the solves; a
/// step whose rounds converge slowly onto plans that cross limits by less than the certified
/// violation ends on one of them.
const CERTIFY_FROM: u32 = 3;
/// Duality-gap bounds a step computes at most.
const CERTIFICATES: u32 = 3;
/// Rounds of a step kept in the diagnostic log.
pub const LOG: usize = 32;

/// One round of the refinement, for diagnostics.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Round<T> {
    /// Held limits.
    pub held: u16,
    /// Held disc stages.
    pub disc: u16,
    /// The round's KKT residuals (zero where the solve failed).
    pub kkt: Kkt<T>,
    /// Whether the solve failed (an infeasible or degenerate working set).
    pub failed: bool,
    /// Whether the round was a dual step (else a primal-dual one).
    pub dual: bool,
    /// Backward-pass stages its solve ran (both kinds; 0 for a re-solve on kept factors):
    /// a working-set change at stage j refactors stages j down to 0.
    pub factored: u16,
    /// The lowest and highest stage the primal-dual working-set step from its plan changed
    /// (none if it changed none, or the refinement ended on this round).
    pub changed: Option<(u16, u16)>,
}

/// The refinement's workspace: the plan solver and three plans (the current point, the one
/// being solved, and the best feasible plan of this step; a buffer may play two roles).
#[derive(Clone, Debug)]
pub struct Refinement<T, const N: usize> {
    /// Turns working sets into plans.
    pub solver: PlanSolver<T, N>,
    plans: [Plan<T, N>; 3],
    current: usize,
    /// The buffer of the best feasible plan of this step, and its objective once needed
    /// (only a second feasible plan needs it: most steps have one).
    best: Option<(usize, Option<T>)>,
    /// The KKT residuals of the current plan.
    pub kkt: Kkt<T>,
    history: [u64; HISTORY],
    log: [Round<T>; LOG],
    logged: usize,
    /// The plan whose turn alone the next round re-solves on kept factors, if so decided.
    chord_from: Option<usize>,
    /// Whether the current plan is the last step's: the step's first round may re-solve on
    /// the last step's factors from it, one sample on.
    from_last_step: bool,
    /// When the first plan of a step without the disc may be re-solved on the last step's
    /// one-axis factors.
    across_steps: AcrossSteps,
    /// Whether the current plan was solved in this step (from its state).
    fresh: bool,
    /// Backward-pass stages of the solve the next logged round records.
    solve_stages: u16,
}

impl<T: Real, const N: usize> Refinement<T, N> {
    /// A workspace around a plan solver.
    pub fn new(solver: PlanSolver<T, N>) -> Self {
        Self {
            solver,
            plans: [Plan::default(), Plan::default(), Plan::default()],
            current: 0,
            best: None,
            kkt: Kkt::default(),
            history: [0; HISTORY],
            log: [Round::default(); LOG],
            logged: 0,
            chord_from: None,
            from_last_step: false,
            across_steps: AcrossSteps::default(),
            fresh: false,
            solve_stages: 0,
        }
    }

    /// The rounds of this step so far (the first [`LOG`]).
    pub fn rounds(&self) -> &[Round<T>] {
        &self.log[..self.logged]
    }

    /// Logs a round (the first [`LOG`] of a step); true if it was logged.
    fn record(&mut self, ws: &WorkingSet<N>, failed: bool, dual: bool) -> bool {
        let logged = self.logged < LOG;
        if logged {
            self.log[self.logged] = Round {
                held: ws.len() as u16,
                disc: ws.disc.iter().filter(|d| **d).count() as u16,
                kkt: if failed { Kkt::default() } else { self.kkt },
                failed,
                dual,
                factored: self.solve_stages,
                changed: None,
            };
            self.logged += 1;
        }
        self.solve_stages = 0;
        logged
    }

    /// Logs the stages the working-set step from the last logged round changed.
    fn record_step(&mut self, before: &WorkingSet<N>, after: &WorkingSet<N>) {
        if let Some(round) = self.log[..self.logged].last_mut() {
            round.changed = before
                .changed_stages(after)
                .map(|(low, high)| (low as u16, high as u16));
        }
    }

    /// Forgets the best plan of the previous step.
    pub fn start_step(&mut self) {
        self.solver.start_step();
        self.best = None;
        self.logged = 0;
        self.chord_from = None;
        self.from_last_step = true;
        self.across_steps.start_step();
        self.fresh = false;
    }

    /// The current plan (after an optimal refinement, the optimum).
    pub fn last(&self) -> &Plan<T, N> {
        &self.plans[self.current]
    }

    /// The best feasible plan of this step, if any.
    pub fn best(&self) -> Option<&Plan<T, N>> {
        self.best.map(|(i, _)| &self.plans[i])
    }

    /// Makes the feasible plan in buffer `slot` the step's best if it is the first or costs
    /// less than the best so far; true if it does.
    fn offer_best(&mut self, sp: &StageProblem<'_, '_, T, N>, slot: usize) -> bool {
        let objective = |i: usize| sp.objective(&self.plans[i].u, &self.plans[i].x);
        let Some((b, jb)) = self.best else {
            self.best = Some((slot, None));
            return true;
        };
        let jb = jb.unwrap_or_else(|| objective(b));
        let j = objective(slot);
        let better = j < jb;
        self.best = Some(if better {
            (slot, Some(j))
        } else {
            (b, Some(jb))
        });
        better
    }

    /// Offers the plan `fill` writes into a free buffer (given the current plan if it is this
    /// step's; returning whether the plan written holds every limit) as the step's best
    /// feasible plan; true if it does and is now the best.
    pub fn offer_feasible(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        fill: impl FnOnce(&mut Plan<T, N>, Option<&Plan<T, N>>) -> bool,
    ) -> bool {
        let slot = self.free();
        let fresh = self.fresh;
        let (current, plan) = two_plans(&mut self.plans, self.current, slot);
        if !fill(plan, fresh.then_some(current)) {
            return false;
        }
        self.offer_best(sp, slot)
    }

    /// Moves a copy of the step's best feasible plan toward the current plan, where that is
    /// this step's and crosses a limit, as far as every limit holds ([`blend_toward`]), and
    /// makes the blend the best plan if it costs less (limits held to `tol` as
    /// [`holds_limits`] holds them). For a step cut short: the current plan is the
    /// refinement's latest guess at the optimum, and the best feasible plan may be rounds
    /// older.
    pub fn blend_best_toward_last(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        tol: &KktTolerances<T>,
    ) -> bool {
        let Some((b, _)) = self.best else {
            return false;
        };
        if !self.fresh || b == self.current {
            return false;
        }
        let slot = self.free();
        self.plans[slot] = self.plans[b];
        let (current, plan) = two_plans(&mut self.plans, self.current, slot);
        let t = blend_toward(sp, plan, current);
        // The blend holds the limits but for its rounding, which the check bounds.
        t > T::ZERO && holds_limits(sp, plan, tol) && self.offer_best(sp, slot)
    }

    /// A buffer that is neither the current plan nor the best one.
    fn free(&self) -> usize {
        let best = self.best.map(|(i, _)| i);
        (0..3)
            .find(|&i| i != self.current && Some(i) != best)
            .unwrap_or((self.current + 1) % 3)
    }

    /// The KKT residuals of the plan in buffer `slot` (of `ws`), which becomes the best plan
    /// of the step if it is feasible and the cheapest so far.
    fn check(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        chain: &ChainModel<T>,
        ws: &WorkingSet<N>,
        slot: usize,
        tol: &KktTolerances<T>,
        counts: &mut RefineCounts,
    ) -> Kkt<T> {
        let plan = &self.plans[slot];
        let kkt = kkt::check(sp, chain, ws, plan, tol);
        counts.stationarity_sweeps += kkt.stationarity.is_finite() as u32;
        // Every plan checked becomes the current one, or is blended into it.
        self.fresh = true;
        if kkt.feasible(tol) {
            self.offer_best(sp, slot);
        }
        kkt
    }

    /// Whether the current plan (of `ws`), which misses the KKT check, is optimal to the
    /// solver's promise. Its violation must be at most `tol.certified_violation`; then
    /// either every multiplier has its sign and stationarity holds to `tol` (the plan is the
    /// exact optimum of the problem with the limits it crosses moved out by at most that
    /// much), or, in hard tilt-rate mode at the step's [`CERTIFY_FROM`]-th plan solve and
    /// after (at most [`CERTIFICATES`] times), its objective is within `tol.certified_gap` of
    /// the duality-gap bound ([`certificate::dual_bound`], charged to the budget: `Err` when
    /// it does not fit).
    fn certifies(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        chain: &ChainModel<T>,
        ws: &WorkingSet<N>,
        tol: &KktTolerances<T>,
        budget: &mut Budget,
        counts: &mut RefineCounts,
    ) -> Result<bool, Outcome> {
        if tol.certified_gap <= T::ZERO || self.kkt.violation > tol.certified_violation {
            return Ok(false);
        }
        let plan = &self.plans[self.current];
        if self.kkt.dual <= tol.dual {
            // The check measured stationarity unless a free limit was crossed.
            let residual = if self.kkt.stationarity.is_finite() {
                self.kkt.stationarity
            } else {
                if !budget.take(stationarity_cost(N)) {
                    return Err(Outcome::Budget);
                }
                kkt::stationarity(sp, chain, ws, plan)
            };
            let stationary = residual <= tol.stationarity;
            counts.certified = stationary;
            return Ok(stationary);
        }
        let solves = counts.solves + counts.resolves;
        let due =
            counts.certificates < CERTIFICATES && solves >= CERTIFY_FROM << counts.certificates;
        if sp.soft || !due {
            return Ok(false);
        }
        if !budget.take(plan_tail_cost(N, false)) {
            return Err(Outcome::Budget);
        }
        counts.certificates += 1;
        let bound = match certificate::dual_bound(
            &mut self.solver,
            sp,
            ws,
            plan,
            budget,
            &mut counts.factored,
        ) {
            Ok(b) => b,
            Err(LqError::OutOfBudget) => return Err(Outcome::Budget),
            Err(_) => return Ok(false),
        };
        let f = sp.objective(&plan.u, &plan.x);
        let certified = f - bound <= tol.certified_gap * (f.abs() + T::of(1e-9));
        counts.certified = certified;
        Ok(certified)
    }

    /// Ends the refinement on a certified plan. The working set it leaves for the next
    /// step's candidate is the one the next round would have solved (the primal-dual step
    /// from this plan): a certified plan may still hold or free a limit that the exact
    /// optimum would not, and the shifted candidate inherits that.
    fn certified(
        &self,
        sp: &StageProblem<'_, '_, T, N>,
        ws: &mut WorkingSet<N>,
        lin: &mut DiscLinearization<T, N>,
        tol: &KktTolerances<T>,
    ) -> Outcome {
        let plan = &self.plans[self.current];
        let before = *ws;
        kkt::update(sp, ws, plan, &self.kkt, tol, StepSize::All);
        take_new_half_planes(ws, &before, lin, plan);
        Outcome::Optimal
    }

    /// Solves `ws` into a free buffer (charged to the budget) and checks it; `Ok(buffer)`,
    /// or why not.
    #[allow(clippy::too_many_arguments)]
    fn solve_into_free(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        chain: &ChainModel<T>,
        ws: &WorkingSet<N>,
        lin: &DiscLinearization<T, N>,
        tol: &KktTolerances<T>,
        budget: &mut Budget,
        counts: &mut RefineCounts,
    ) -> Result<(usize, Kkt<T>), Outcome> {
        if !budget.take(plan_tail_cost(N, ws.holds_disc())) {
            return Err(Outcome::Budget);
        }
        counts.solves += 1;
        counts.joint_solves += ws.holds_disc() as u32;
        let slot = self.free();
        let stages = |f: &FactorCounts| f.axis_stages + f.joint_stages;
        let stages_before = stages(&counts.factored);
        let solved = self.solver.solve(
            sp,
            ws,
            lin,
            &mut self.plans[slot],
            budget,
            &mut counts.factored,
        );
        self.solve_stages = (stages(&counts.factored) - stages_before).min(u16::MAX as u32) as u16;
        match solved {
            Ok(()) => {}
            Err(LqError::OutOfBudget) => return Err(Outcome::Budget),
            Err(_) => {
                counts.failed_solves += 1;
                self.record(ws, true, false);
                return Err(Outcome::Stalled);
            }
        }
        Ok((slot, self.check(sp, chain, ws, slot, tol, counts)))
    }

    /// Re-solves `ws` turned to `lin` on the kept two-axis factors from the current plan
    /// (charged to the budget) into a free buffer and checks it; a full solve where the kept
    /// factors fail it. With `last_step`, the current plan is the last step's and the factors
    /// too: the plan is first shifted by a sample into a free buffer, which becomes current.
    #[allow(clippy::too_many_arguments)]
    fn resolve_into_free(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        chain: &ChainModel<T>,
        ws: &WorkingSet<N>,
        lin: &DiscLinearization<T, N>,
        tol: &KktTolerances<T>,
        budget: &mut Budget,
        counts: &mut RefineCounts,
        last_step: bool,
    ) -> Result<(usize, Kkt<T>), Outcome> {
        if !budget.take(plan_tail_cost(N, ws.holds_disc())) {
            return Err(Outcome::Budget);
        }
        let last = self.current;
        if last_step {
            let shifted = self.free();
            let (from, to) = two_plans(&mut self.plans, last, shifted);
            to.shift_from(from);
            self.current = shifted;
        }
        let slot = self.free();
        // `free` never returns the current buffer: the last plan is read beside the new one.
        let (from, plan) = two_plans(&mut self.plans, self.current, slot);
        let resolved = self.solver.resolve_turned(sp, ws, lin, from, plan, budget);
        if resolved.is_err() {
            // The current plan stays the one the step started from.
            self.current = last;
        }
        match resolved {
            Ok(()) => {}
            Err(LqError::OutOfBudget) => return Err(Outcome::Budget),
            Err(_) => return self.solve_into_free(sp, chain, ws, lin, tol, budget, counts),
        }
        counts.resolves += 1;
        Ok((slot, self.check(sp, chain, ws, slot, tol, counts)))
    }

    /// Refines `ws` (and the disc's linearisation `lin`) for at most `rounds` solves:
    /// primal-dual working-set steps (at most `PRIMAL_DUAL_ROUNDS`), then dual steps if
    /// those cycle, stall, stop making progress or do not converge.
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
        let mut last_good: Option<WorkingSet<N>> = None;
        self.history = [0; HISTORY];
        let mut used = 0;
        // Whether this round re-solves a turn on kept factors (as the last round of a previous
        // call may have decided, or on the last step's factors: the step's first round).
        let last_step = core::mem::take(&mut self.from_last_step);
        let chord = self.chord_from.take() == Some(self.current);
        let can_resolve = self.solver.can_resolve(ws, lin);
        // On one-axis factors only while the back-off allows: a two-axis miss costs little,
        // its factorization follows as it would have.
        let axes_chord = last_step && !ws.holds_disc();
        let mut across_steps = last_step && can_resolve && (!axes_chord || self.across_steps.due());
        let mut chords = if across_steps {
            Chords::last_step()
        } else {
            Chords::start(chord && can_resolve)
        };
        // Where the dual steps take over, whether their first set must be solved first.
        let mut dual_from = None;
        let mut progress = Progress::start();
        while used < rounds {
            // A round on the last step's factors is not one of the `rounds`: a guess at the
            // step's first plan, cheaper than the solve it may spare.
            let shift = core::mem::take(&mut across_steps);
            used += !shift as u32;
            let before_solve = budget.spent().0;
            let solved = if chords.on {
                self.resolve_into_free(sp, chain, ws, lin, tol, budget, counts, shift)
            } else {
                chords.in_a_row = 0;
                self.solve_into_free(sp, chain, ws, lin, tol, budget, counts)
            };
            let (slot, kkt) = match solved {
                Ok(r) => r,
                Err(Outcome::Stalled) => {
                    // Too much asked at once: back to the last set that solved, and dual steps.
                    let Some(good) = last_good else {
                        return Outcome::Stalled;
                    };
                    *ws = good;
                    dual_from = Some(true);
                    break;
                }
                Err(e) => return e,
            };
            self.current = slot;
            self.kkt = kkt;
            let logged = self.record(ws, false, false);
            if shift && axes_chord {
                self.across_steps.record(self.kkt.holds(tol));
            }
            if self.kkt.holds(tol) {
                return Outcome::Optimal;
            }
            match self.certifies(sp, chain, ws, tol, budget, counts) {
                Ok(true) => return self.certified(sp, ws, lin, tol),
                Ok(false) => {}
                Err(e) => return e,
            }
            let stalled = progress.stalled(&self.kkt, tol);
            let plan = &self.plans[self.current];
            let before = *ws;
            // The guided step where the budget leaves room for the rounds it may take; else
            // the plain one, whose next plan more often holds every limit (a step cut short
            // applies the best such plan).
            let solve_cost = budget.spent().0.saturating_sub(before_solve);
            let size = if budget.affords(Cost(GUIDED_SOLVES_LEFT.saturating_mul(solve_cost))) {
                StepSize::Guided
            } else {
                StepSize::All
            };
            let mut next = before;
            let changes = kkt::update(sp, &mut next, plan, &self.kkt, tol, size);
            // Above the highest stage the step changes, a half-plane turns only by more than
            // the stationarity tolerance ([`DEFER_TURN`]), so that the next solve keeps those
            // stages' factors.
            let defer_from = before.changed_stages(&next).map_or(N, |(_, high)| high + 1);
            // Where the rounds hand over below, the dual steps start from this plan: its own
            // half-planes, not the turned ones.
            let lin_before = *lin;
            let turned = turn(ws, lin, plan, tol, defer_from);
            *ws = next;
            take_new_half_planes(ws, &before, lin, plan);
            if logged {
                self.record_step(&before, ws);
            }
            let cycled = changes.any() && self.history.contains(&ws.fingerprint());
            // A plan on the last step's factors that changes nothing is solved anew.
            if (!changes.any() && !turned && !shift) || cycled {
                // A stall or a cycle: dual steps from the current plan's set.
                (*ws, *lin) = (before, lin_before);
                dual_from = Some(false);
                break;
            }
            if changes.any() {
                counts.working_set_steps += 1;
                self.history[used as usize % HISTORY] = ws.fingerprint();
            }
            // A turn alone is re-solved on the kept factors while that converges.
            let residual =
                (self.kkt.primal / tol.primal).max(self.kkt.stationarity / tol.stationarity);
            let solver = &self.solver;
            let chord = chords.next(residual, !changes.any() && turned, || {
                solver.can_resolve(ws, lin)
            });
            self.chord_from = chord.then_some(self.current);
            if (used == PRIMAL_DUAL_ROUNDS || stalled) && used < rounds {
                (*ws, *lin) = (before, lin_before);
                dual_from = Some(false);
                break;
            }
            last_good = Some(before);
        }
        match dual_from {
            Some(resolve) => self.dual_steps(
                sp,
                chain,
                ws,
                lin,
                tol,
                budget,
                rounds - used,
                counts,
                resolve,
            ),
            None => Outcome::Stalled,
        }
    }
}

/// Whether the primal-dual rounds re-solve a turn alone on kept factors: while each such
/// round cuts the KKT residual by [`CHORD_GAIN`], [`CHORDS`] in a row at most.
struct Chords<T> {
    /// Whether the next round does.
    on: bool,
    /// Rounds in a row that did.
    in_a_row: u32,
    /// The last round's KKT residual in tolerances (none yet: any first turn converges).
    last_residual: T,
}

impl<T: Real> Chords<T> {
    fn start(on: bool) -> Self {
        Self {
            on,
            in_a_row: on as u32,
            last_residual: T::of(1e30),
        }
    }

    /// A first round on the last step's factors, and no chord after it: their half-planes
    /// and weights are a step old, so a turn after it converges faster on new factors.
    fn last_step() -> Self {
        Self {
            in_a_row: CHORDS,
            ..Self::start(true)
        }
    }

    /// Decides the next round from this round's residual, whether this round's step only
    /// turned the half-planes (`turn_alone`) and whether the kept factors can re-solve it.
    fn next(&mut self, residual: T, turn_alone: bool, can_resolve: impl FnOnce() -> bool) -> bool {
        let converging = !self.on || residual * T::of(CHORD_GAIN) <= self.last_residual;
        self.on = turn_alone && converging && self.in_a_row < CHORDS && can_resolve();
        self.in_a_row += self.on as u32;
        self.last_residual = residual;
        self.on
    }
}

/// Buffer `from` to read and buffer `to` to write, `from != to`.
fn two_plans<T, const N: usize>(
    plans: &mut [Plan<T, N>; 3],
    from: usize,
    to: usize,
) -> (&Plan<T, N>, &mut Plan<T, N>) {
    if from < to {
        let (low, high) = plans.split_at_mut(to);
        (&low[from], &mut high[0])
    } else {
        let (low, high) = plans.split_at_mut(from);
        (&high[0], &mut low[to])
    }
}

/// Calls `f` with every held limit of `ws` (soft ω sides included).
fn for_each_held<const N: usize>(ws: &WorkingSet<N>, mut f: impl FnMut(Limit)) {
    for k in 0..N {
        if ws.disc[k] {
            f(Limit::Disc { k });
        }
        for ax in 0..AXES {
            for r in 0..ROWS {
                let side = ws.side[ax][k][r];
                if side != 0 {
                    f(Limit::Row { ax, k, r, side });
                }
            }
        }
    }
}

/// A disc stage newly held takes its half-plane at the plan's braking point.
fn take_new_half_planes<T: Real, const N: usize>(
    ws: &WorkingSet<N>,
    before: &WorkingSet<N>,
    lin: &mut DiscLinearization<T, N>,
    plan: &Plan<T, N>,
) {
    for k in 0..N {
        if ws.disc[k] && !before.disc[k] {
            lin.take_at(k, plan.braking_point(k), T::ZERO);
        }
    }
}

/// A held half-plane is turned only if its normal moves by more than this fraction of the
/// stationarity tolerance. A smaller turn moves the KKT residuals by under 1 % of their
/// tolerances (stationarity by the turn, the circle by its square), so keeping the old one
/// loses nothing and lets the next solve keep the factors of the stages above it.
const KEEP_HALF_PLANE: f64 = 1e-2;

/// Above the highest stage a working-set step changes, a held half-plane is turned only if its
/// normal moves by more than this fraction of the stationarity tolerance. A turn there would
/// make the next solve refactor every stage below it (a disc held at the horizon's last stage
/// turns a little on every round); one this small can wait for a round that changes no limit,
/// which turns on the kept factors ([`PlanSolver::resolve_turned`]).
const DEFER_TURN: f64 = 1.0;

/// Turns the half-planes of the held disc stages to the plan's braking points (and their
/// curvature weights to the new multipliers), except where the turn is below
/// [`KEEP_HALF_PLANE`] (from stage `defer_from` on: below [`DEFER_TURN`]); true if a normal
/// moved by more than the stationarity tolerance (then another round is worth it).
fn turn<T: Real, const N: usize>(
    ws: &WorkingSet<N>,
    lin: &mut DiscLinearization<T, N>,
    plan: &Plan<T, N>,
    tol: &KktTolerances<T>,
    defer_from: usize,
) -> bool {
    let mut moved = false;
    let (keep_below, keep_deferred) = (
        tol.stationarity * T::of(KEEP_HALF_PLANE),
        tol.stationarity * T::of(DEFER_TURN),
    );
    for k in 0..N {
        let keep = if k >= defer_from {
            keep_deferred
        } else {
            keep_below
        };
        if !ws.disc[k] {
            continue;
        }
        let kept = (lin.normal[k], lin.kappa[k]);
        if lin.take_at(k, plan.braking_point(k), plan.nu[k]) {
            let n = lin.normal[k];
            let (d0, d1) = (n[0] - kept.0[0], n[1] - kept.0[1]);
            let turned_by = (d0 * d0 + d1 * d1).sqrt();
            if turned_by <= keep {
                // Bit for bit the old half-plane, so that the factors above it are kept.
                (lin.normal[k], lin.kappa[k]) = kept;
            }
            moved |= turned_by > tol.stationarity;
        }
    }
    moved
}
