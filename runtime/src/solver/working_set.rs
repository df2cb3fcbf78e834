//! The working set: which limits the plan holds as equalities.
//!
//! Per axis, stage and box row a side: +1 the row sits on its upper limit, −1 on its lower
//! one, 0 free. In the soft tilt-rate mode the ω row has no limit to sit on; its side says
//! on which side the excess penalty `w_δ (|ω| − ω_th)²` is active, which is the same
//! combinatorial choice. The braking disc is one flag per stage: held on the circle
//! (linearised by the solver as its supporting half-plane) or free.

use crate::problem::{Row, AXES, ROWS};

/// The disc's column in [`WorkingSet::side`] (always 0 there; the disc is [`WorkingSet::disc`]).
const DISC: usize = Row::SBrk as usize;

/// Which limits are held, per axis, stage and row, and where the braking disc is held.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WorkingSet<const N: usize> {
    /// −1 at the lower limit, +1 at the upper, 0 free (the disc column is unused).
    pub side: [[[i8; ROWS]; N]; AXES],
    /// Stages where the braking disc is held.
    pub disc: [bool; N],
}

impl<const N: usize> Default for WorkingSet<N> {
    fn default() -> Self {
        Self {
            side: [[[0; ROWS]; N]; AXES],
            disc: [false; N],
        }
    }
}

impl<const N: usize> WorkingSet<N> {
    /// No limit held.
    pub fn empty() -> Self {
        Self::default()
    }

    /// The set one sample later: stage k takes stage k + 1's choice, and each row of the new
    /// last stage continues its pattern over the last three: the choice of the stage before
    /// where the row alternated (held, free, held or free, held, free: the pattern a limit
    /// held every other stage shows, as an f32 solve holds the tilt rate along a saturated
    /// arc), else the last stage's own (the plan's tail is held, as the shifted plan is).
    /// [`Self::shifted_keeping`] keeps chosen rows held at the last stage alone.
    pub fn shifted(&self) -> Self {
        self.shifted_keeping(&[[false; ROWS]; AXES])
    }

    /// Per axis and row: held at the last stage alone (free at the two before it).
    pub fn held_at_end_alone(&self) -> [[bool; ROWS]; AXES] {
        core::array::from_fn(|ax| {
            core::array::from_fn(|r| {
                let s = &self.side[ax];
                N >= 3 && s[N - 1][r] != 0 && s[N - 2][r] == 0 && s[N - 3][r] == 0
            })
        })
    }

    /// [`Self::shifted`], but a row marked in `terminal` that this set holds at the last stage
    /// alone stays held there alone: a hold that the horizon's end makes (the last stage's
    /// row, step after step), not an arc entering the horizon, which the shift lengthens.
    pub fn shifted_keeping(&self, terminal: &[[bool; ROWS]; AXES]) -> Self {
        let mut out = *self;
        for ax in 0..AXES {
            out.side[ax].rotate_left(1);
            if N >= 2 {
                out.side[ax][N - 1] = out.side[ax][N - 2];
            }
            if N >= 3 {
                let s = &self.side[ax];
                for r in 0..ROWS {
                    let (a, b, c) = (s[N - 3][r], s[N - 2][r], s[N - 1][r]);
                    if a == c && b != c {
                        out.side[ax][N - 1][r] = b;
                    } else if terminal[ax][r] && c != 0 && a == 0 && b == 0 {
                        out.side[ax][N - 2][r] = 0;
                    }
                }
            }
        }
        out.disc.rotate_left(1);
        if N >= 2 {
            out.disc[N - 1] = out.disc[N - 2];
        }
        out
    }

    /// Whether the disc is held at any stage (then the axes are solved together).
    pub fn holds_disc(&self) -> bool {
        self.disc.iter().any(|d| *d)
    }

    /// Number of held limits (box rows and disc stages).
    pub fn len(&self) -> usize {
        // One count over the flattened sides (every column, as the nested count was).
        let rows = self.side.as_flattened().as_flattened();
        rows.iter().filter(|s| **s != 0).count() + self.disc.iter().filter(|d| **d).count()
    }

    /// Whether no limit is held.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The lowest and the highest stage at which two sets differ, if any.
    pub fn changed_stages(&self, other: &Self) -> Option<(usize, usize)> {
        let differs = |k: usize| {
            self.disc[k] != other.disc[k]
                || (0..AXES).any(|ax| self.side[ax][k] != other.side[ax][k])
        };
        let low = (0..N).find(|&k| differs(k))?;
        let high = (low..N).rev().find(|&k| differs(k)).unwrap_or(low);
        Some((low, high))
    }

    /// Number of (axis, stage, row) and disc entries in which two sets differ.
    pub fn distance(&self, other: &Self) -> usize {
        let mut n = 0;
        for ax in 0..AXES {
            for k in 0..N {
                for r in 0..ROWS {
                    n += (self.side[ax][k][r] != other.side[ax][k][r]) as usize;
                }
            }
        }
        n + self
            .disc
            .iter()
            .zip(&other.disc)
            .filter(|(a, b)| a != b)
            .count()
    }

    /// A 64-bit fingerprint (FNV-1a), to notice a set seen before.
    pub fn fingerprint(&self) -> u64 {
        self.fingerprint_with(core::iter::empty())
    }

    /// [`Self::fingerprint`] continued over the bytes of `words` (what else a caller's state
    /// holds beside the set).
    pub fn fingerprint_with(&self, words: impl IntoIterator<Item = u64>) -> u64 {
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        let mut eat = |b: u8| h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
        for ax in 0..AXES {
            for k in 0..N {
                for r in 0..ROWS {
                    if r != DISC {
                        eat(self.side[ax][k][r] as u8);
                    }
                }
            }
        }
        for d in &self.disc {
            eat(*d as u8);
        }
        for w in words {
            w.to_le_bytes().into_iter().for_each(&mut eat);
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shift_holds_the_tail() {
        let mut w = WorkingSet::<4>::empty();
        w.side[1][1][0] = 1;
        w.side[0][3][5] = -1;
        w.disc[2] = true;
        let s = w.shifted();
        assert_eq!(s.side[1][0][0], 1);
        assert_eq!(s.side[0][2][5], -1);
        assert_eq!(s.side[0][3][5], -1);
        assert!(s.disc[1] && !s.disc[3]);
        assert_eq!(w.len(), 3);
        assert_eq!(s.len(), 4);
        assert_ne!(w.fingerprint(), s.fingerprint());
        assert_eq!(w.distance(&s), 5);
        assert_eq!(w.changed_stages(&s), Some((0, 2)));
        assert_eq!(w.changed_stages(&w), None);
        let mut v = w;
        v.disc[2] = false;
        assert_eq!(w.changed_stages(&v), Some((2, 2)));
    }

    #[test]
    fn a_terminal_hold_stays_at_the_last_stage_alone() {
        // Row 5 of axis 0 held at the last stage alone, row 4 of axis 1 too, row 3 of axis 0
        // on the last two stages; rows 5 and 3 of axis 0 marked terminal.
        let mut w = WorkingSet::<6>::empty();
        w.side[0][5][5] = 1;
        w.side[1][5][4] = -1;
        w.side[0][4][3] = 1;
        w.side[0][5][3] = 1;
        let alone = w.held_at_end_alone();
        assert!(alone[0][5] && alone[1][4]);
        assert_eq!(alone.as_flattened().iter().filter(|a| **a).count(), 2);
        let mut terminal = [[false; ROWS]; AXES];
        terminal[0][5] = true;
        terminal[0][3] = true;
        let s = w.shifted_keeping(&terminal);
        // Kept at the end alone where marked; lengthened by the shift where not.
        assert_eq!(s.side[0].map(|st| st[5]), [0, 0, 0, 0, 0, 1]);
        assert_eq!(s.side[1].map(|st| st[4]), [0, 0, 0, 0, -1, -1]);
        // A run of two is no hold at the end alone: shifted as before.
        assert_eq!(s.side[0].map(|st| st[3]), [0, 0, 0, 1, 1, 1]);
        assert_eq!(w.shifted(), w.shifted_keeping(&[[false; ROWS]; AXES]));
    }

    #[test]
    fn shift_continues_an_alternating_tail() {
        // Row 0 held every other stage up to the end (…, held, free, held): the new last
        // stage is free; row 1 free, held, free: the new last stage holds it; row 2 held on
        // the last two stages: held again; row 3 held only at the last stage: held again.
        let mut w = WorkingSet::<6>::empty();
        for k in [1, 3, 5] {
            w.side[0][k][0] = 1;
        }
        w.side[1][4][1] = -1;
        w.side[0][4][2] = 1;
        w.side[0][5][2] = 1;
        w.side[1][5][3] = 1;
        let s = w.shifted();
        assert_eq!(s.side[0].map(|st| st[0]), [1, 0, 1, 0, 1, 0]);
        assert_eq!(s.side[1].map(|st| st[1]), [0, 0, 0, -1, 0, -1]);
        assert_eq!(s.side[0][5][2], 1);
        assert_eq!(s.side[1][5][3], 1);
    }
}
