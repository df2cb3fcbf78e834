//! When a step without the disc takes its first plan as a chord step on the last step's
//! one-axis factors (a back-off after misses).

/// Steps a chord across steps on one-axis factors waits after the misses in a row saturate:
/// `2^MISSES − 1`.
const MISSES: u32 = 4;

/// When a step without the disc takes its first plan as a chord step on the last step's
/// one-axis factors: a miss (the plan fails the KKT check) costs that chord and a plan's
/// tail on top of the solve that follows, so after `m` misses in a row the next
/// `2^m − 1` steps (`m` at most [`MISSES`]) solve anew; a hit resets the count. The factors'
/// washout weights age while chords hit, so where the weights move fast every chord misses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct AcrossSteps {
    /// Misses in a row.
    misses: u32,
    /// Steps still to wait.
    wait: u32,
}

impl AcrossSteps {
    /// A new step: one fewer to wait.
    pub(super) fn start_step(&mut self) {
        self.wait = self.wait.saturating_sub(1);
    }

    /// Whether this step may try the chord.
    pub(super) fn due(&self) -> bool {
        self.wait == 0
    }

    /// The chord's outcome: whether its plan passed the KKT check.
    pub(super) fn record(&mut self, hit: bool) {
        if hit {
            *self = Self::default();
        } else {
            self.misses = (self.misses + 1).min(MISSES);
            // One more than the steps to skip: the next step's `start_step` counts first.
            self.wait = 1 << self.misses;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Steps skipped after the misses recorded so far, by trying each following step.
    fn skipped(a: &mut AcrossSteps) -> u32 {
        let mut skipped = 0;
        loop {
            a.start_step();
            if a.due() {
                return skipped;
            }
            skipped += 1;
        }
    }

    #[test]
    fn each_miss_in_a_row_doubles_the_wait_until_a_hit() {
        let mut a = AcrossSteps::default();
        a.start_step();
        assert!(a.due());
        for expected in [1, 3, 7, 15, 15] {
            a.record(false);
            assert_eq!(skipped(&mut a), expected);
        }
        a.record(true);
        a.start_step();
        assert!(a.due());
        a.record(false);
        assert_eq!(skipped(&mut a), 1);
    }
}
