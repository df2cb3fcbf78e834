//! The work budget of one step, so that a step ends on time whatever it meets.
//!
//! Work is counted in units of one stage of a one-axis Riccati factorization (the
//! 6-state, 2-input backward step of [`super::equality_lq`]); the other kernels are charged
//! by their flop counts relative to it. A step that runs out returns the best safe command it
//! has, with a status saying so. The application derives the limit from the deadline of the
//! tuning file and the target's measured speed in these units.

/// Units of one plan solve whose backward passes run over `axis_stages` one-axis stages
/// and `joint_stages` stages of both axes (12 states: (12/6)³ = 8 times a one-axis stage),
/// plus the forward sweeps and the KKT check over all `n` stages (about a third of a stage
/// each).
pub const fn plan_solve_units(n: usize, axis_stages: usize, joint_stages: usize) -> u32 {
    (axis_stages as u32) + 8 * (joint_stages as u32) + (n as u32)
}

/// Units of one ADMM iteration (both axes: the two sweeps with the offline factors and the
/// proximal step, about a quarter of a factorization stage per axis).
pub const fn admm_iteration_units(n: usize) -> u32 {
    (n as u32).div_ceil(2)
}

/// Work spent against a limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Budget {
    limit: u32,
    used: u32,
}

impl Budget {
    /// A budget of `limit` units.
    pub const fn new(limit: u32) -> Self {
        Self { limit, used: 0 }
    }

    /// Charges `units` if they fit; false (nothing charged) if they do not.
    pub fn take(&mut self, units: u32) -> bool {
        match self.used.checked_add(units) {
            Some(total) if total <= self.limit => {
                self.used = total;
                true
            }
            _ => false,
        }
    }

    /// Units spent.
    pub const fn used(&self) -> u32 {
        self.used
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn take_stops_at_the_limit() {
        let mut b = Budget::new(10);
        assert!(b.take(6));
        assert!(!b.take(5));
        assert!(b.take(4));
        assert_eq!(b.used(), 10);
        assert!(!b.take(1));
        let mut big = Budget::new(u32::MAX);
        assert!(big.take(u32::MAX) && !big.take(1));
    }
}
