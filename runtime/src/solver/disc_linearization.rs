//! Where the braking disc's supporting half-planes are taken for a plan solve ([`super::plan`]):
//! the outward normal and the curvature weight per stage, shifted and extrapolated along the
//! circle from one step to the next.

use crate::problem::AXES;
use crate::real::Real;

/// Where the disc's half-planes are taken: the outward normal and the curvature weight per
/// stage.
#[derive(Clone, Copy, Debug)]
pub struct DiscLinearization<T, const N: usize> {
    /// Unit outward normal `n_k`.
    pub normal: [[T; AXES]; N],
    /// `κ_k = ν_k / |s̄_k|` (0 until a multiplier is known).
    pub kappa: [T; N],
}

impl<T: Real, const N: usize> Default for DiscLinearization<T, N> {
    fn default() -> Self {
        Self {
            normal: [[T::ONE, T::ZERO]; N],
            kappa: [T::ZERO; N],
        }
    }
}

impl<T: Real, const N: usize> DiscLinearization<T, N> {
    /// Takes stage k's half-plane at the point `s` with multiplier `nu`; false if `s` is
    /// the centre (no direction).
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // a NaN norm is refused too
    pub fn take_at(&mut self, k: usize, s: [T; AXES], nu: T) -> bool {
        let norm = (s[0] * s[0] + s[1] * s[1]).sqrt();
        if !(norm > T::ZERO) {
            return false;
        }
        self.normal[k] = [s[0] / norm, s[1] / norm];
        self.kappa[k] = nu.max(T::ZERO) / norm;
        true
    }

    /// The linearisation one sample later (as [`WorkingSet::shifted`](super::working_set::WorkingSet::shifted)).
    pub fn shifted(&self) -> Self {
        let mut out = *self;
        out.normal.rotate_left(1);
        out.kappa.rotate_left(1);
        if N >= 2 {
            out.normal[N - 1] = out.normal[N - 2];
            out.kappa[N - 1] = out.kappa[N - 2];
        }
        out
    }

    /// The linearisation one sample later, each half-plane turned on by the angle its braking
    /// point turned over the last sample: braking points that slide along the circle keep
    /// sliding, so the first solve of a step starts nearer the circle's new points than
    /// [`Self::shifted`] does. `held` are this linearisation's held stages, `before` and
    /// `held_before` the previous sample's; a stage turns only where both samples held it
    /// (elsewhere its normal is [`Self::shifted`]'s), and the stages past the last such one
    /// turn by its angle. A turn whose sine is at most `noise` (what the KKT check cannot
    /// resolve: its stationarity tolerance) is rounding, which extrapolation would only
    /// amplify, and is not taken.
    pub fn extrapolated(
        &self,
        held: &[bool; N],
        before: &Self,
        held_before: &[bool; N],
        noise: T,
    ) -> Self {
        let mut out = self.shifted();
        // The last turn seen, as (cos, sin); none yet.
        let mut turn: Option<(T, T)> = None;
        for k in 0..N.saturating_sub(1) {
            // Stage k of the next sample is stage k + 1 of this one and k + 2 of the one before.
            if k + 2 < N && held[k + 1] && held_before[k + 2] {
                let (a, b) = (before.normal[k + 2], self.normal[k + 1]);
                let (c, s) = (a[0] * b[0] + a[1] * b[1], a[0] * b[1] - a[1] * b[0]);
                turn = (s.abs() > noise).then_some((c, s));
            } else if k + 2 < N {
                turn = None;
            }
            if let (Some((c, s)), true) = (turn, held[k + 1]) {
                let b = self.normal[k + 1];
                let n = [c * b[0] - s * b[1], s * b[0] + c * b[1]];
                let norm = (n[0] * n[0] + n[1] * n[1]).sqrt();
                if norm > T::ZERO {
                    out.normal[k] = [n[0] / norm, n[1] / norm];
                }
            }
        }
        if N >= 3 && held[N - 1] && held[N - 2] {
            // The new last stage: on along the circle as the last two stages turned.
            let (a, b) = (out.normal[N - 3], out.normal[N - 2]);
            let (c, s) = (a[0] * b[0] + a[1] * b[1], a[0] * b[1] - a[1] * b[0]);
            if s.abs() <= noise {
                return out;
            }
            let n = [c * b[0] - s * b[1], s * b[0] + c * b[1]];
            let norm = (n[0] * n[0] + n[1] * n[1]).sqrt();
            if norm > T::ZERO {
                out.normal[N - 1] = [n[0] / norm, n[1] / norm];
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Half-planes at points on a circle whose angle is `a + b·k + c·t` at stage k, sample t.
    fn sliding(t: f64, held: &[bool; 6]) -> DiscLinearization<f64, 6> {
        let mut lin = DiscLinearization::default();
        for (k, _) in held.iter().enumerate().filter(|(_, h)| **h) {
            let phi = 0.3 + 0.02 * k as f64 + 0.005 * t;
            assert!(lin.take_at(k, [0.5 * phi.cos(), 0.5 * phi.sin()], 1.0));
        }
        lin
    }

    #[test]
    fn extrapolated_half_planes_keep_sliding_along_the_circle() {
        let held = [true; 6];
        let (before, now) = (sliding(0.0, &held), sliding(1.0, &held));
        let next = sliding(2.0, &held);
        let predicted = now.extrapolated(&held, &before, &held, 1e-8);
        for k in 0..6 {
            for i in 0..2 {
                assert!(
                    (predicted.normal[k][i] - next.normal[k][i]).abs() < 1e-12,
                    "stage {k}: {:?} vs {:?}",
                    predicted.normal[k],
                    next.normal[k]
                );
            }
        }
        // Shifting alone misses by the turn of one sample.
        let shifted = now.shifted();
        assert!((shifted.normal[2][1] - next.normal[2][1]).abs() > 1e-3);
        // Where the stage was not held one sample before, nothing is extrapolated there.
        let mut held_before = held;
        held_before[3] = false;
        let partial = now.extrapolated(&held, &before, &held_before, 1e-8);
        // A turn below the noise level is not taken.
        assert_eq!(
            now.extrapolated(&held, &before, &held, 0.1).normal,
            shifted.normal
        );
        assert_eq!(partial.normal[1], shifted.normal[1]);
        assert!((partial.normal[0][1] - next.normal[0][1]).abs() < 1e-12);
    }
}
