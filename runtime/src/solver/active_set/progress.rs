//! Whether the primal-dual rounds still converge: a round makes progress when it lowers the
//! worst primal or the worst dual residual below the best of the step's earlier rounds (of
//! those beyond their tolerance). Rounds that converge lower one or the other nearly every
//! time, even where the set alternates between crossing limits and holding wrong-signed ones;
//! rounds that swing between sets of different sizes, each change spanning most of the
//! horizon, do not, and the dual steps (one limit at a time, the dual objective rising) are
//! then the cheaper way to the optimum.

use crate::real::Real;
use crate::solver::kkt::{Kkt, KktTolerances};

/// Primal-dual rounds in a row without progress after which the dual steps take over.
pub(super) const ROUNDS_WITHOUT_PROGRESS: u32 = 2;

/// The best residuals of a step's primal-dual rounds so far, and the rounds since the last
/// that improved on one.
pub(super) struct Progress<T> {
    best_primal: T,
    best_dual: T,
    without: u32,
}

impl<T: Real> Progress<T> {
    /// Before the step's first round.
    pub(super) fn start() -> Self {
        Self {
            best_primal: T::of(f64::INFINITY),
            best_dual: T::of(f64::INFINITY),
            without: 0,
        }
    }

    /// Takes a round's residuals; true once [`ROUNDS_WITHOUT_PROGRESS`] rounds in a row have
    /// lowered neither. A round within both tolerances (stationarity or the disc's
    /// linearisation left) counts as progress.
    pub(super) fn stalled(&mut self, kkt: &Kkt<T>, tol: &KktTolerances<T>) -> bool {
        let primal_off = kkt.primal > tol.primal;
        let dual_off = kkt.dual > tol.dual;
        let progress = (primal_off && kkt.primal < self.best_primal)
            || (dual_off && kkt.dual < self.best_dual)
            || (!primal_off && !dual_off);
        if primal_off {
            self.best_primal = self.best_primal.min(kkt.primal);
        }
        if dual_off {
            self.best_dual = self.best_dual.min(kkt.dual);
        }
        self.without = if progress { 0 } else { self.without + 1 };
        self.without >= ROUNDS_WITHOUT_PROGRESS
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kkt(primal: f64, dual: f64) -> Kkt<f64> {
        Kkt {
            primal,
            dual,
            ..Kkt::default()
        }
    }

    #[test]
    fn converging_rounds_never_stall_and_swinging_ones_do() {
        let tol = KktTolerances::<f64>::for_precision();
        // Alternating between a crossed limit and a wrong-signed one, each shrinking.
        let mut p = Progress::start();
        for (primal, dual) in [
            (0.0, 0.65),
            (9e-5, 0.0),
            (6e-6, 0.02),
            (4e-6, 0.0),
            (2e-6, 0.01),
        ] {
            assert!(!p.stalled(&kkt(primal, dual), &tol));
        }
        // Swinging: each round worse than the best so far in both residuals.
        let mut p = Progress::start();
        assert!(!p.stalled(&kkt(7e-6, 0.3), &tol));
        assert!(!p.stalled(&kkt(2e-4, 0.03), &tol));
        assert!(!p.stalled(&kkt(5e-5, 0.0), &tol));
        assert!(p.stalled(&kkt(0.0, 0.5), &tol));
        // Progress again resets the count.
        assert!(!p.stalled(&kkt(1e-6, 0.9), &tol));
    }
}
