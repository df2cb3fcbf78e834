//! The optimality check of a plan, and the working-set step it suggests.
//!
//! A plan is accepted only if it satisfies the complete KKT conditions of the step's problem
//! (the true disc, not its half-planes):
//!
//! - **primal**: every hard row within its limit, every held row on it, the braking point
//!   inside the disc and on the circle where the disc is held; in the soft tilt-rate mode,
//!   the excess penalty active exactly where |ω| exceeds its threshold;
//! - **dual**: every held limit's multiplier of its limit's sign (ν ≥ 0 on the disc);
//! - **stationarity**: `R u_k + Bᵀλ_{k+1} = 0` at every stage, with the costate
//!   `λ_{k+1} = ∇ℓ_k(x_{k+1}) + Σ μ_r c_r + ν_k s_k/|s_k| c_brk + Aᵀλ_{k+2}` built from the true
//!   cost gradient and the disc's true normal.
//!
//! Each is measured relative to its natural scale (the limit, the largest multiplier, the
//! largest term of the stationarity sum) and compared with [`KktTolerances`]. Convex problem,
//! so a plan that passes is the optimum to those tolerances.
//!
//! The working-set step (a primal-dual active-set step, Hintermüller, Ito and Kunisch 2002):
//! drop every held limit whose multiplier has the wrong sign, add every free limit the plan
//! crosses, and set the soft tilt-rate penalty where the excess is; many rows change at once.
//! Its guided form adds fewer: the peak of each run of crossed stages, and none while a
//! wrong-signed multiplier dominates the plan (fewer rounds, through plans that more often
//! cross a limit).

use super::dense::ChainModel;
use super::plan::Plan;
use super::stage_problem::{StageProblem, DISC, OMEGA};
use super::working_set::WorkingSet;
use crate::problem::{AXES, NU, NX, ROWS};
use crate::real::Real;

/// Tolerances of the KKT check (documented defaults in [`KktTolerances::for_precision`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KktTolerances<T> {
    /// Primal: how far a row may be outside its limit, or a held row off it, as a fraction of
    /// the limit (the disc: of its radius).
    pub primal: T,
    /// Dual: how far a held limit's multiplier may have the wrong sign, as a fraction of the
    /// largest multiplier of the plan.
    pub dual: T,
    /// Stationarity: the largest residual `|R u_k + Bᵀλ_{k+1}|` as a fraction of the sum of
    /// its terms' magnitudes (what rounding in that sum can explain).
    pub stationarity: T,
    /// Certified acceptance ([`super::certificate`]), for a plan that misses the dual or
    /// stationarity tolerance: its worst violation, in each limit's own unit (m, m/s, m/s²,
    /// rad, rad/s), at most this ...
    pub certified_violation: T,
    /// ... and its objective above the optimum by at most this fraction of it, as the
    /// duality-gap bound shows. Zero turns certified acceptance off.
    pub certified_gap: T,
}

impl<T: Real> KktTolerances<T> {
    /// f64 (where `T` resolves 1 + 1e-10): primal 1e-9, dual 1e-9, stationarity 1e-8,
    /// certified acceptance at a violation of 5e-8 and a gap of 1e-7 (half and a tenth of
    /// what the solver promises: violation 1e-7, objective within 1e-6 of the optimum);
    /// f32: primal 2e-5, dual 1e-4, stationarity 1e-3 (a few hundred rounding units of the
    /// recursion over the horizon), certified acceptance at a violation of 2e-5 (the primal
    /// tolerance's value at a unit limit, so no row may cross by more than it allows a limit
    /// of 1 or more; on the 0.052 rad/s tilt rate, where consecutive stages' rows are nearly
    /// dependent and the refinement otherwise alternates between sets crossing by a few 1e-5,
    /// 0.001 °/s) and a gap of 1e-5 (the bound is a difference of two objectives summed over
    /// the horizon, each good to a few 1e-6 in f32).
    pub fn for_precision() -> Self {
        if T::ONE + T::of(1e-10) != T::ONE {
            Self {
                primal: T::of(1e-9),
                dual: T::of(1e-9),
                stationarity: T::of(1e-8),
                certified_violation: T::of(5e-8),
                certified_gap: T::of(1e-7),
            }
        } else {
            Self {
                primal: T::of(2e-5),
                dual: T::of(1e-4),
                stationarity: T::of(1e-3),
                certified_violation: T::of(2e-5),
                certified_gap: T::of(1e-5),
            }
        }
    }
}

/// The measured KKT residuals of a plan, each relative to its scale.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Kkt<T> {
    /// Worst primal violation (fraction of the limit).
    pub primal: T,
    /// Worst wrong-signed multiplier (fraction of the largest multiplier).
    pub dual: T,
    /// Worst stationarity residual (fraction of its terms' magnitudes); infinite where
    /// [`check`] did not measure it (a free limit crossed or a multiplier wrong-signed).
    pub stationarity: T,
    /// The largest multiplier (the dual scale).
    pub mu_scale: T,
    /// Of the primal residual: the held disc stages' distance from the circle.
    pub off_circle: T,
    /// The worst primal violation in each limit's own unit (m for the disc).
    pub violation: T,
}

impl<T: Real> Kkt<T> {
    /// Whether every condition holds to `tol`.
    pub fn holds(&self, tol: &KktTolerances<T>) -> bool {
        self.primal <= tol.primal && self.dual <= tol.dual && self.stationarity <= tol.stationarity
    }

    /// Whether the plan is feasible (primal only).
    pub fn feasible(&self, tol: &KktTolerances<T>) -> bool {
        self.primal <= tol.primal
    }
}

fn ratio<T: Real>(x: T, scale: T) -> T {
    x / scale.max(T::of(1e-30))
}

/// The larger of two values (`m` when `v` is NaN; the plan solver rejects non-finite plans).
#[inline]
fn up<T: Real>(m: &mut T, v: T) {
    if v > *m {
        *m = v;
    }
}

/// Measures the KKT conditions of `plan` for working set `ws`.
///
/// Stationarity (the costly part: a costate sweep over the horizon) is measured only where it
/// can matter: not when a free limit is crossed or a held multiplier has the wrong sign beyond
/// `tol`, where the plan is rejected and the working-set step changes the set whatever its
/// value; it is then reported as infinite.
pub fn check<T: Real, const N: usize>(
    sp: &StageProblem<'_, '_, T, N>,
    chain: &ChainModel<T>,
    ws: &WorkingSet<N>,
    plan: &Plan<T, N>,
    tol: &KktTolerances<T>,
) -> Kkt<T> {
    let p = sp.p;
    let mut out = Kkt::default();
    let bound: [T; ROWS] = core::array::from_fn(|r| p.rows[r].bound);
    let inv: [T; ROWS] = core::array::from_fn(|r| T::ONE / bound[r]);
    let hard: [bool; ROWS] = core::array::from_fn(|r| sp.is_hard_box(r));
    let (radius, inv_radius) = (bound[DISC], inv[DISC]);
    // Worst values in each condition's own units, made relative at the end.
    let (mut mu_scale, mut wrong) = (T::ZERO, T::ZERO);
    // The worst crossing of a free hard limit (the disc or a box row), relative.
    let mut crossed = T::ZERO;
    for k in 0..N {
        let norm = plan.braking_radius(k);
        let outside = (norm - radius) * inv_radius;
        up(&mut out.primal, outside);
        up(&mut out.violation, norm - radius);
        if !ws.disc[k] {
            up(&mut crossed, outside);
        } else {
            let off = (norm - radius).abs() * inv_radius;
            up(&mut out.off_circle, off);
            up(&mut out.violation, (norm - radius).abs());
            up(&mut out.primal, off);
            up(&mut mu_scale, plan.nu[k].abs());
            up(&mut wrong, -plan.nu[k]);
        }
        for ax in 0..AXES {
            let (y, side, mu) = (&plan.y[ax][k], &ws.side[ax][k], &plan.mu[ax][k]);
            for r in 0..DISC {
                let (yr, b, sd) = (y[r], bound[r], side[r]);
                let v = if hard[r] {
                    if sd != 0 {
                        let (target, signed) = if sd > 0 { (b, mu[r]) } else { (-b, -mu[r]) };
                        up(&mut mu_scale, mu[r].abs());
                        up(&mut wrong, -signed);
                        (yr - target).abs()
                    } else {
                        let v = yr.abs() - b;
                        up(&mut crossed, v * inv[r]);
                        v
                    }
                } else if sd != 0 {
                    // Soft ω: the penalty is on where the excess is.
                    if sd > 0 {
                        b - yr
                    } else {
                        b + yr
                    }
                } else {
                    yr.abs() - b
                };
                up(&mut out.primal, v * inv[r]);
                up(&mut out.violation, v);
            }
        }
    }
    out.mu_scale = mu_scale;
    out.dual = ratio(wrong, mu_scale);
    out.stationarity = if crossed > tol.primal || out.dual > tol.dual {
        T::of(f64::INFINITY)
    } else {
        stationarity(sp, chain, ws, plan)
    };
    out
}

/// The largest stationarity residual `|R u_k + Bᵀλ_{k+1}|` relative to the largest sum of
/// the terms' magnitudes (`|R u_k| + |B|ᵀ λ̄_{k+1}`, with λ̄ the costate recursion run on
/// absolute values): a normwise backward error, which the cancellation between the cost and
/// constraint terms cannot inflate.
pub fn stationarity<T: Real, const N: usize>(
    sp: &StageProblem<'_, '_, T, N>,
    chain: &ChainModel<T>,
    ws: &WorkingSet<N>,
    plan: &Plan<T, N>,
) -> T {
    let p = sp.p;
    let rows: [[T; NX]; ROWS] = core::array::from_fn(|r| sp.row_vector(r));
    let abs_chain = ChainModel {
        a: chain.a.map(|r| r.map(|v| v.abs())),
        b: chain.b.map(|v| v.abs()),
    };
    let (mut worst, mut scale) = (T::ZERO, T::ZERO);
    for ax in 0..AXES {
        let mut lam = [T::ZERO; NX];
        let mut lam_abs = [T::ZERO; NX];
        for k in (0..N).rev() {
            let (g, g_abs) = sp.stage_gradient_and_magnitude(ax, k, &plan.x[ax][k]);
            let mut con = g;
            let mut con_abs = g_abs;
            for r in 0..ROWS {
                if r != DISC && ws.side[ax][k][r] != 0 && sp.is_hard_box(r) {
                    let mu = plan.mu[ax][k][r];
                    for i in 0..NX {
                        con[i] += mu * rows[r][i];
                        con_abs[i] += (mu * rows[r][i]).abs();
                    }
                }
            }
            if ws.disc[k] {
                let s = plan.braking_point(k);
                let norm = plan.braking_radius(k).max(T::of(1e-30));
                let w = plan.nu[k] * s[ax] / norm;
                for i in 0..NX {
                    con[i] += w * rows[DISC][i];
                    con_abs[i] += (w * rows[DISC][i]).abs();
                }
            }
            let at = chain.phi_a(&lam);
            let at_abs = abs_chain.phi_a(&lam_abs);
            for i in 0..NX {
                lam[i] = con[i] + at[i];
                lam_abs[i] = con_abs[i] + at_abs[i];
            }
            let bl: [T; NU] = chain.phi_b(&lam);
            let bl_abs: [T; NU] = abs_chain.phi_b(&lam_abs);
            for m in 0..NU {
                let ru = p.input_weight[m] * plan.u[ax][k][m];
                up(&mut scale, ru.abs() + bl_abs[m]);
                up(&mut worst, (ru + bl[m]).abs());
            }
        }
    }
    ratio(worst, scale)
}

/// What a working-set step changed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Changes {
    /// Limits (rows and disc stages) added.
    pub added: u32,
    /// Limits dropped.
    pub dropped: u32,
    /// Soft tilt-rate sides changed.
    pub soft: u32,
}

impl Changes {
    /// Whether anything changed.
    pub fn any(&self) -> bool {
        self.added + self.dropped + self.soft > 0
    }
}

/// How many limits a working-set step may change.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepSize {
    /// Every wrong-signed and every crossed limit at once (the primal-dual step).
    All,
    /// Every wrong-signed limit dropped; of the crossed ones, the peak of each run of
    /// crossed stages added ([`crossing_peaks`]), and none while a wrong-signed multiplier
    /// is at least [`DOMINANT_WRONG`] of the plan's largest. Where the set is far from the
    /// optimum it takes fewer rounds than [`StepSize::All`], but its plans cross limits more
    /// often: for a step with the budget for more rounds.
    Guided,
    /// Every wrong-signed limit dropped, soft ω sides whose penalty is on under the threshold
    /// included, none added (to reach dual feasibility).
    Drops,
}

/// One limit of the problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Limit {
    /// Box row `r` of axis `ax` at stage `k`, on side `side` (±1).
    Row {
        /// Axis.
        ax: usize,
        /// Stage.
        k: usize,
        /// Row.
        r: usize,
        /// Side.
        side: i8,
    },
    /// The braking disc at stage `k`.
    Disc {
        /// Stage.
        k: usize,
    },
}

/// The free limit the plan crosses most (relative to the limit), if any beyond `tol`: a hard
/// one, or a soft ω side whose penalty is off where |ω| exceeds the threshold.
pub fn worst_crossed<T: Real, const N: usize>(
    sp: &StageProblem<'_, '_, T, N>,
    ws: &WorkingSet<N>,
    plan: &Plan<T, N>,
    tol: &KktTolerances<T>,
) -> Option<Limit> {
    let p = sp.p;
    let radius = p.rows[DISC].bound;
    let mut worst: Option<(T, Limit)> = None;
    let mut consider = |bad: T, l: Limit| {
        if worst.is_none_or(|(b, _)| bad > b) {
            worst = Some((bad, l));
        }
    };
    for k in 0..N {
        if !ws.disc[k] {
            let norm = plan.braking_radius(k);
            if norm > radius * (T::ONE + tol.primal) {
                consider(ratio(norm - radius, radius), Limit::Disc { k });
            }
        }
        for ax in 0..AXES {
            for r in 0..ROWS {
                if r == DISC || ws.side[ax][k][r] != 0 {
                    continue;
                }
                let (y, b) = (plan.y[ax][k][r], p.rows[r].bound);
                if y.abs() > b * (T::ONE + tol.primal) {
                    let side = if y > T::ZERO { 1 } else { -1 };
                    consider(ratio(y.abs() - b, b), Limit::Row { ax, k, r, side });
                }
            }
        }
    }
    worst.map(|(_, l)| l)
}

/// A held limit's multiplier signed so that it is non-negative at the optimum. A soft ω side
/// is the limit `±ω − δ ≤ ω_th` on its excess δ (penalised by ½ w_δ δ²), so its multiplier is
/// `w_δ (±ω − ω_th)`: negative where the penalty is on but |ω| is under the threshold.
pub fn signed_multiplier<T: Real, const N: usize>(
    sp: &StageProblem<'_, '_, T, N>,
    ws: &WorkingSet<N>,
    plan: &Plan<T, N>,
    limit: Limit,
) -> T {
    match limit {
        Limit::Row { ax, k, r, .. } => {
            let side = ws.side[ax][k][r];
            let sign = if side > 0 { T::ONE } else { -T::ONE };
            if sp.is_hard_box(r) {
                sign * plan.mu[ax][k][r]
            } else {
                sp.w_delta() * (sign * plan.y[ax][k][r] - sp.p.rows[r].bound)
            }
        }
        Limit::Disc { k } => plan.nu[k],
    }
}

/// How large a wrong-signed multiplier, as a fraction of the plan's largest, makes the
/// guided step drop limits only: such a limit pulls the whole plan its way, and adding what
/// that plan crosses adds limits the optimum does not hold (which later rounds then drop
/// again, one stage at a time at the end of a held arc).
const DOMINANT_WRONG: f64 = 0.9;

/// Whether the crossing of a free limit at stage k, `value` (the braking radius or |row|),
/// is where its run of crossings peaks: at least the previous stage's and more than the
/// next stage's (`excess(j)`: the value at stage j, `None` where the limit is held there;
/// of a plateau, its last stage). Adding only the peak of each run lets the next solve show
/// whether its neighbours still cross: a row of higher relative degree (the tilt rate) is
/// held every other stage along a saturated arc, and a disc arc ends where the plan leaves
/// the circle, so holding a whole run of crossings at once overshoots both.
fn crossing_peaks<T: Real, const N: usize>(
    k: usize,
    value: T,
    excess: impl Fn(usize) -> Option<T>,
) -> bool {
    let before = k.checked_sub(1).and_then(&excess);
    let after = if k + 1 < N { excess(k + 1) } else { None };
    before.is_none_or(|v| value >= v) && after.is_none_or(|v| value > v)
}

/// The primal-dual working-set step from `plan`: drops held limits with wrong-signed
/// multipliers, adds crossed free limits (all of them with [`StepSize::All`], fewer with
/// [`StepSize::Guided`]), and moves the soft tilt-rate penalty to where the excess is.
pub fn update<T: Real, const N: usize>(
    sp: &StageProblem<'_, '_, T, N>,
    ws: &mut WorkingSet<N>,
    plan: &Plan<T, N>,
    kkt: &Kkt<T>,
    tol: &KktTolerances<T>,
    size: StepSize,
) -> Changes {
    let p = sp.p;
    let radius = p.rows[DISC].bound;
    let wrong = |mu: T| -mu > tol.dual * kkt.mu_scale;
    let mut changes = Changes::default();
    let guided = size == StepSize::Guided;
    let adds = size == StepSize::All || (guided && kkt.dual < T::of(DOMINANT_WRONG));
    // The set the plan was solved on (the edits below change `ws` as they go).
    let held = *ws;
    let disc_excess = |j: usize| (!held.disc[j]).then(|| plan.braking_radius(j));
    let row_excess =
        |ax: usize, j: usize, r: usize| (held.side[ax][j][r] == 0).then(|| plan.y[ax][j][r].abs());
    #[derive(Clone, Copy)]
    enum Edit {
        Row(usize, usize, usize, i8),
        Disc(usize, bool),
    }
    let apply = |edit: Edit, ws: &mut WorkingSet<N>, changes: &mut Changes| match edit {
        Edit::Row(ax, k, r, side) => {
            let old = ws.side[ax][k][r];
            ws.side[ax][k][r] = side;
            if !sp.is_hard_box(r) {
                changes.soft += 1;
            } else if side == 0 {
                changes.dropped += 1;
            } else if old == 0 {
                changes.added += 1;
            }
        }
        Edit::Disc(k, on) => {
            ws.disc[k] = on;
            if on {
                changes.added += 1;
            } else {
                changes.dropped += 1;
            }
        }
    };
    for k in 0..N {
        let norm = plan.braking_radius(k);
        let edit = if ws.disc[k] && wrong(plan.nu[k]) {
            Some(Edit::Disc(k, false))
        } else if adds
            && !held.disc[k]
            && norm > radius * (T::ONE + tol.primal)
            && (!guided || crossing_peaks::<T, N>(k, norm, disc_excess))
        {
            Some(Edit::Disc(k, true))
        } else {
            None
        };
        if let Some(e) = edit {
            apply(e, ws, &mut changes);
        }
        for ax in 0..AXES {
            for r in 0..ROWS {
                if r == DISC {
                    continue;
                }
                let (y, b, side) = (plan.y[ax][k][r], p.rows[r].bound, ws.side[ax][k][r]);
                let edit = if sp.is_hard_box(r) {
                    let mu = plan.mu[ax][k][r];
                    let signed = if side > 0 { mu } else { -mu };
                    if side != 0 && wrong(signed) {
                        Some(Edit::Row(ax, k, r, 0))
                    } else if adds
                        && side == 0
                        && y.abs() > b * (T::ONE + tol.primal)
                        && (!guided || crossing_peaks::<T, N>(k, y.abs(), |j| row_excess(ax, j, r)))
                    {
                        Some(Edit::Row(ax, k, r, if y > T::ZERO { 1 } else { -1 }))
                    } else {
                        None
                    }
                } else {
                    // Soft ω: on where the excess is (kept within the tolerance band).
                    debug_assert_eq!(r, OMEGA);
                    let band = sp.soft_band(r, tol.primal);
                    let want = if y > b + band {
                        1
                    } else if y < -b - band {
                        -1
                    } else if y.abs() < b - band {
                        0
                    } else {
                        side
                    };
                    // Dropping only: a side on the wrong one of the threshold is turned off.
                    let want = if size != StepSize::Drops || want == side {
                        want
                    } else {
                        0
                    };
                    (want != side).then_some(Edit::Row(ax, k, r, want))
                };
                if let Some(e) = edit {
                    apply(e, ws, &mut changes);
                }
            }
        }
    }
    changes
}

#[cfg(test)]
mod tests {
    use super::crossing_peaks;

    /// Which stages of `values` (None: held) the peak rule adds, among those above `bound`.
    fn added<const N: usize>(values: [Option<f64>; N], bound: f64) -> [bool; N] {
        core::array::from_fn(|k| {
            values[k].is_some_and(|v| v > bound && crossing_peaks::<f64, N>(k, v, |j| values[j]))
        })
    }

    #[test]
    fn a_run_of_crossings_adds_its_peak_alone() {
        let v = [0.9, 1.1, 1.3, 1.2, 1.05, 0.8].map(Some);
        assert_eq!(added(v, 1.0), [false, false, true, false, false, false]);
        // Two runs, two peaks; the ends of the horizon count as no neighbour.
        let v = [1.4, 1.2, 0.9, 1.1, 1.5].map(Some);
        assert_eq!(added(v, 1.0), [true, false, false, false, true]);
    }

    #[test]
    fn a_plateau_adds_its_last_stage_and_a_held_neighbour_is_no_rival() {
        let v = [0.5, 1.2, 1.2, 1.2, 0.5].map(Some);
        assert_eq!(added(v, 1.0), [false, false, false, true, false]);
        // Stage 1 is held: stage 2's crossing falls away from it and is a peak of its run.
        let v = [Some(0.9), None, Some(1.3), Some(1.1), Some(0.9)];
        assert_eq!(added(v, 1.0), [false, false, true, false, false]);
    }
}
