//! The work budget of one step, so that a step ends on time whatever it meets.
//!
//! Work is counted in units of one stage of a one-axis Riccati factorization holding no
//! equality (the 6-state, 2-input backward step of [`super::equality_lq`]). Every kernel is
//! priced in sixteenths of that unit ([`Cost`]), from its instruction count relative to it
//! (fitted over whole closed loops, the README's "work budget" section), so that a unit takes
//! about the same time whatever mix of kernels a step runs. Each cost is taken before the work
//! it pays for starts; a step that runs out returns the best safe command it has, with a
//! status saying so. The application derives the limit from the deadline of the tuning file
//! and the target's measured speed in these units.

/// Sixteenths of a work unit in one unit.
pub const PARTS_PER_UNIT: u32 = 16;

/// A price in sixteenths of a work unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Cost(pub u32);

/// The step's own work over `n` stages, whatever path it takes: the stage problem, the
/// shifted candidate, the command and its limits (3/16 of a unit per stage).
pub const fn step_cost(n: usize) -> Cost {
    Cost(3 * n as u32)
}

/// One backward-pass stage holding `rows` equalities (its own and the carried ones), of both
/// axes together (`joint`: 12 states, 4 units and 19/16 per row) or of one axis (1 unit and
/// 7/16 per row).
pub const fn factor_stage_cost(joint: bool, rows: usize) -> Cost {
    if joint {
        Cost(64 + 19 * rows as u32)
    } else {
        Cost(16 + 7 * rows as u32)
    }
}

/// The backward pass's vector part alone over `n` stages of both axes together, on factors
/// kept from a full pass ([`super::equality_lq::EqualityLq::resolve`]: a turn of the disc's
/// half-planes; 14/16 of a unit per stage).
pub const fn resolve_cost(n: usize) -> Cost {
    Cost(14 * n as u32)
}

/// One response of the two-axis factors to a changed row over `n` stages
/// ([`super::equality_lq::EqualityLq::respond`]: the backward pass's vector part, a forward
/// pass and the copies that keep the factors' own solution): 24/16 of a unit per stage.
pub const fn response_cost(n: usize) -> Cost {
    Cost(24 * n as u32)
}

/// The plan of `changes` changed rows from their responses on kept factors over `n` stages
/// ([`super::equality_lq::schur`]: the kept solution plus each response times its unknown):
/// 2/16 of a unit per stage and change.
pub const fn combine_cost(n: usize, changes: usize) -> Cost {
    Cost(2 * (n * changes) as u32)
}

/// The backward pass's vector part alone over `n` stages of one axis (the certificate's
/// bound, [`super::certificate`], without equalities; the chord across steps of
/// [`super::plan::PlanSolver::resolve_turned`] without the disc, with the held rows' targets):
/// 6/16 of a unit per stage, priced from the two-axis pass's 14/16 for half the state, not
/// fitted.
pub const fn axis_resolve_cost(n: usize) -> Cost {
    Cost(6 * n as u32)
}

/// The KKT check's stationarity sweep alone over `n` stages of both axes (where a plan that
/// crossed a limit is certified, [`super::active_set`]): 8/16 of a unit per stage, about a
/// third of a plan's tail, priced from its share of the check's instructions, not fitted.
pub const fn stationarity_cost(n: usize) -> Cost {
    Cost(8 * n as u32)
}

/// The rest of one plan solve over `n` stages: the forward sweeps, the plan's rows and the
/// complete KKT check, of both axes together (`joint`, 30/16 of a unit per stage) or axis by
/// axis (23/16).
pub const fn plan_tail_cost(n: usize, joint: bool) -> Cost {
    Cost(if joint { 30 } else { 23 } * n as u32)
}

/// The last step's plan shifted and checked over `n` stages ([`super::shifted_plan`]: the
/// forward simulation of both axes, their rows, the limits, the blend toward the last plan
/// and the objective): 9/16 of a unit per stage (measured at 8.2/16 by instruction count,
/// not fitted with the others). Held back from every step's budget, so that a step that
/// runs out can still afford it.
pub const fn shifted_plan_cost(n: usize) -> Cost {
    Cost(9 * n as u32)
}

/// One ADMM iteration over `n` stages (both axes: the two sweeps with the offline factors
/// and the proximal step, 12/16 of a unit per stage).
pub const fn admm_iteration_cost(n: usize) -> Cost {
    Cost(12 * n as u32)
}

/// Work spent against a limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Budget {
    /// Limit, sixteenths.
    limit: u64,
    /// Spent, sixteenths.
    used: u64,
}

impl Budget {
    /// A budget of `limit` units.
    pub const fn new(limit: u32) -> Self {
        Self {
            limit: limit as u64 * PARTS_PER_UNIT as u64,
            used: 0,
        }
    }

    /// Charges `cost` if it fits; false (nothing charged) if it does not.
    pub fn take(&mut self, cost: Cost) -> bool {
        let total = self.used + cost.0 as u64;
        if total <= self.limit {
            self.used = total;
            true
        } else {
            false
        }
    }

    /// Whether `cost` fits in what is left (nothing charged).
    pub const fn affords(&self, cost: Cost) -> bool {
        self.used + cost.0 as u64 <= self.limit
    }

    /// Lowers the limit by `cost`, or to what is spent if less is left: work held back for
    /// the end of the step. Returns what was held back.
    pub fn hold_back(&mut self, cost: Cost) -> Cost {
        let held = (cost.0 as u64).min(self.limit - self.used);
        self.limit -= held;
        Cost(held as u32)
    }

    /// Gives back what [`Self::hold_back`] held.
    pub fn release(&mut self, held: Cost) {
        self.limit += held.0 as u64;
    }

    /// Spent so far, exactly.
    pub const fn spent(&self) -> Cost {
        Cost(if self.used > u32::MAX as u64 {
            u32::MAX
        } else {
            self.used as u32
        })
    }

    /// Units spent, rounded up.
    pub const fn used(&self) -> u32 {
        let units = self.used.div_ceil(PARTS_PER_UNIT as u64);
        if units > u32::MAX as u64 {
            u32::MAX
        } else {
            units as u32
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn take_stops_at_the_limit() {
        let unit = Cost(PARTS_PER_UNIT);
        let mut b = Budget::new(10);
        for _ in 0..6 {
            assert!(b.take(unit));
        }
        assert!(!b.take(Cost(5 * PARTS_PER_UNIT)));
        assert!(b.take(Cost(4 * PARTS_PER_UNIT)));
        assert_eq!(b.used(), 10);
        assert!(!b.take(Cost(1)));
        let mut big = Budget::new(u32::MAX);
        assert!(big.take(Cost(u32::MAX)) && big.used() == u32::MAX.div_ceil(PARTS_PER_UNIT));
    }

    #[test]
    fn work_held_back_is_out_of_reach_until_released() {
        let unit = Cost(PARTS_PER_UNIT);
        let mut b = Budget::new(3);
        let held = b.hold_back(Cost(2 * PARTS_PER_UNIT));
        assert!(b.affords(unit) && !b.affords(Cost(2 * PARTS_PER_UNIT)));
        assert!(b.take(unit));
        assert!(!b.take(unit));
        b.release(held);
        assert!(b.take(Cost(2 * PARTS_PER_UNIT)) && b.used() == 3);
        // Holding back more than is left holds back what is left, and gives back as much.
        let mut c = Budget::new(2);
        assert!(c.take(unit));
        let held = c.hold_back(Cost(5 * PARTS_PER_UNIT));
        assert!(held == unit && !c.take(Cost(1)) && c.used() == 1);
        c.release(held);
        assert!(c.take(unit) && !c.take(Cost(1)));
    }

    #[test]
    fn fractions_add_up_and_round_up() {
        let mut b = Budget::new(1);
        assert!(b.take(Cost(3)) && b.used() == 1 && b.spent() == Cost(3));
        assert!(b.take(Cost(13)) && b.used() == 1);
        assert!(!b.take(Cost(1)));
    }
}
