//! The step's fallback: ADMM on the condensed problem, from the refinement's best plan, with
//! exact refinements of its working set along the way (the hybrid's last resort, and the
//! ADMM modes' whole step).

use super::*;

impl<T: Real, const N: usize> Solver<'_, T, N> {
    /// ADMM, from the refinement's best plan (hybrid) or its own shifted iterate (ADMM modes),
    /// with refinements of its working set unless the mode is ADMM alone.
    pub(super) fn admm_path(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        budget: &mut Budget,
        stats: &mut StepStats,
    ) -> Option<StepStatus> {
        if stats.budget_exhausted {
            return None;
        }
        let refine = self.settings.refine_admm;
        self.admm.prepare(sp.x0, sp.washout, sp.refs);
        match (self.settings.mode, self.planned) {
            (Mode::Hybrid, _) if stats.refine.solves > 0 => {
                let plan = self.refinement.best().unwrap_or(self.refinement.last());
                let plan = *plan;
                self.admm.start_from(&plan);
            }
            (Mode::Hybrid, _) | (_, false) => self.admm.start_cold(),
            (_, true) => self.admm.start_shifted(),
        }
        let units = admm_iteration_cost(N);
        let max_iter = self.settings.admm.max_iter;
        let check_every = self.settings.admm.check_every.max(1);
        let mut next_refine = ADMM_REFINE_FIRST;
        let mut iterations = 0;
        let result = loop {
            if iterations >= max_iter {
                break None;
            }
            if !budget.take(units) {
                stats.budget_exhausted = true;
                break None;
            }
            iterations += 1;
            if !self.admm.iterate() {
                break None;
            }
            if refine && iterations == next_refine {
                next_refine = if next_refine >= ADMM_REFINE_LAST {
                    u32::MAX
                } else {
                    next_refine.saturating_mul(2)
                };
                match self.refine_admm_guess(sp, budget, stats) {
                    Some(Outcome::Optimal) => {
                        stats.path = Path::AdmmRefined;
                        break Some(StepStatus::Solved);
                    }
                    Some(Outcome::Budget) => {
                        stats.budget_exhausted = true;
                        break None;
                    }
                    _ => {}
                }
            }
            if iterations % check_every == 0 {
                let r = self.admm.residuals();
                if !(r.prim.is_finite() && r.dual.is_finite()) {
                    break None;
                }
                if self.admm.converged(&r) {
                    // ADMM's working set is at its best now: one more exact refinement.
                    if refine && iterations != next_refine / 2 {
                        if let Some(Outcome::Optimal) = self.refine_admm_guess(sp, budget, stats) {
                            stats.path = Path::AdmmRefined;
                            break Some(StepStatus::Solved);
                        }
                    }
                    stats.path = Path::Admm;
                    self.source = Source::Admm;
                    // At its tolerances, ADMM alone is solved by its own measure; where the
                    // exact check was tried and did not pass, the plan is less than exact.
                    break Some(if refine {
                        StepStatus::SolvedInaccurate
                    } else {
                        StepStatus::Solved
                    });
                }
                self.admm.adapt(&r);
            }
        };
        stats.admm_iterations = iterations;
        if result.is_none() {
            self.source = Source::Admm;
        }
        result
    }

    /// Refines the working set of ADMM's iterate; on success the step is solved (and ADMM
    /// restarts from the exact plan next step, in the ADMM modes).
    fn refine_admm_guess(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        budget: &mut Budget,
        stats: &mut StepStats,
    ) -> Option<Outcome> {
        let (mut ws, mut lin) = (WorkingSet::empty(), self.lin);
        self.admm.guess(&mut ws, &mut lin);
        let outcome = self.refinement.refine(
            sp,
            &self.chain,
            &mut ws,
            &mut lin,
            &self.settings.kkt,
            budget,
            ADMM_REFINE_ROUNDS,
            &mut stats.refine,
        );
        if outcome == Outcome::Optimal {
            self.accept(ws, lin);
            if self.settings.mode != Mode::Hybrid {
                let plan = *self.refinement.last();
                self.admm.start_from(&plan);
            }
        }
        Some(outcome)
    }
}
