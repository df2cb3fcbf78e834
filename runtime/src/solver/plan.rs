//! A plan over the horizon and how it is obtained from a working set: the inputs, the
//! predicted states and rows, and the multipliers of the held limits.
//!
//! Without the disc in the working set the axes are separate problems (6 states, 2 inputs
//! each); with it, one problem of both axes (12 states, 4 inputs), the disc at each held
//! stage replaced by its supporting half-plane `n_k·s_brk,k = R`. The stage cost then also
//! carries the circle's curvature in the Lagrangian, `½ κ_k (t_k·s_brk,k)²` with the tangent
//! `t_k` and `κ_k = ν_k/|s̄_k|` at the point s̄_k the half-plane was taken at, so that
//! turning the half-planes to the new point is a Newton (SQP) step on `|s_brk| = R`. A turn
//! alone (the same working set) can be re-solved on the kept two-axis factors
//! ([`PlanSolver::resolve_turned`]: a chord step, the backward pass's vector part only), and
//! a new step starts from half-planes extrapolated along the circle
//! ([`DiscLinearization::extrapolated`], in [`super::disc_linearization`]).
//!
//! The factors depend on the step only through the working set, the half-planes and the
//! washout weights (the model, the tracking weights and the limits are the same at every
//! stage and step; the references enter the vector part alone). So a step whose shifted
//! working set is the one the last step's two-axis factors hold can take its first plan as
//! a chord step on those factors too: the washout weights' change enters as a linear term
//! at the last plan, as a turn does, and the KKT check decides as for any plan. The same
//! holds for the one-axis factors of a step without the disc.

use super::budget::{
    axis_resolve_cost, combine_cost, factor_stage_cost, resolve_cost, response_cost, Budget,
};
use super::dense::ChainModel;
use super::disc_linearization::DiscLinearization;
use super::equality_lq::schur::{Change, Responses};
use super::equality_lq::{Equalities, Equality, EqualityLq, LqError, Solution, Tolerances};
use super::stage_problem::{StageProblem, DISC, OMEGA};
use super::working_set::WorkingSet;
use crate::problem::{AXES, NU, NX, ROWS};
use crate::real::Real;

/// Equalities per stage the one-axis solve holds (at most one per state).
const AXIS_EQUALITIES: usize = NX;
/// Equalities per stage the two-axis solve holds.
const JOINT_EQUALITIES: usize = 8;
/// States of the two-axis problem.
const JOINT_X: usize = AXES * NX;
/// Changes a two-axis solve may make on kept factors ([`Responses`]: a box row, the disc's
/// half-plane or its curvature at a stage); more are refactored.
const UPDATES: usize = 6;
/// Inputs of the two-axis problem.
const JOINT_U: usize = AXES * NU;

/// What one axis's factors hold, kept across steps for [`PlanSolver::resolve_turned`]: the
/// rows' sides and the washout weights `(2/N·w_s, 2/N·w_θ)` of the pass that built them.
#[derive(Clone, Copy, Debug, PartialEq)]
struct AxisFactors<T, const N: usize> {
    side: [[i8; ROWS]; N],
    washout: (T, T),
}

/// A plan: inputs, states x_{k+1}, rows and multipliers, per axis and stage.
#[derive(Clone, Copy, Debug)]
pub struct Plan<T, const N: usize> {
    /// Inputs `[j, j_ang]`.
    pub u: [[[T; NU]; N]; AXES],
    /// States after each input.
    pub x: [[[T; NX]; N]; AXES],
    /// Row values of those states.
    pub y: [[[T; ROWS]; N]; AXES],
    /// Multipliers of the held box rows, positive at an upper limit (0 for free rows).
    pub mu: [[[T; ROWS]; N]; AXES],
    /// Multipliers of the held disc stages (≥ 0 at the optimum; 0 where free).
    pub nu: [T; N],
}

impl<T: Real, const N: usize> Default for Plan<T, N> {
    fn default() -> Self {
        Self {
            u: [[[T::ZERO; NU]; N]; AXES],
            x: [[[T::ZERO; NX]; N]; AXES],
            y: [[[T::ZERO; ROWS]; N]; AXES],
            mu: [[[T::ZERO; ROWS]; N]; AXES],
            nu: [T::ZERO; N],
        }
    }
}

impl<T: Real, const N: usize> Plan<T, N> {
    /// `self ← (1 − t) self + t other`: exact between two plans of one working set whose
    /// targets differ (each is affine in the targets).
    pub fn blend(&mut self, other: &Self, t: T) {
        self.blend_trajectory(other, t);
        let s = T::ONE - t;
        for ax in 0..AXES {
            for k in 0..N {
                for r in 0..ROWS {
                    self.mu[ax][k][r] = s * self.mu[ax][k][r] + t * other.mu[ax][k][r];
                }
            }
        }
        for k in 0..N {
            self.nu[k] = s * self.nu[k] + t * other.nu[k];
        }
    }

    /// The inputs, states and rows alone of [`Self::blend`] (the multipliers left as they
    /// are): a plan between two plans from the same state, whatever their working sets.
    pub fn blend_trajectory(&mut self, other: &Self, t: T) {
        let s = T::ONE - t;
        let mix = |a: &mut T, b: T| *a = s * *a + t * b;
        for ax in 0..AXES {
            for k in 0..N {
                for i in 0..NU {
                    mix(&mut self.u[ax][k][i], other.u[ax][k][i]);
                }
                for i in 0..NX {
                    mix(&mut self.x[ax][k][i], other.x[ax][k][i]);
                }
                for r in 0..ROWS {
                    mix(&mut self.y[ax][k][r], other.y[ax][k][r]);
                }
            }
        }
    }

    /// `last` one sample on, as a guess in the next step's stages: stage k takes stage
    /// k + 1's values, the last stage keeps its own.
    pub fn shift_from(&mut self, last: &Self) {
        for k in 0..N {
            let j = (k + 1).min(N - 1);
            for ax in 0..AXES {
                self.u[ax][k] = last.u[ax][j];
                self.x[ax][k] = last.x[ax][j];
                self.y[ax][k] = last.y[ax][j];
                self.mu[ax][k] = last.mu[ax][j];
            }
            self.nu[k] = last.nu[j];
        }
    }

    /// The braking point `(s_brk,long, s_brk,lat)` of stage k.
    pub fn braking_point(&self, k: usize) -> [T; AXES] {
        [self.y[0][k][DISC], self.y[1][k][DISC]]
    }

    /// The braking point's distance from the disc's centre, `|s_brk|`, at stage k.
    pub fn braking_radius(&self, k: usize) -> T {
        let s = self.braking_point(k);
        (s[0] * s[0] + s[1] * s[1]).sqrt()
    }
}

/// How far a held stage's curvature weight may be from the one the two-axis factors hold for
/// [`PlanSolver::resolve_turned`], as a fraction of the new one.
const RESOLVE_KAPPA: f64 = 0.9;

/// The backward-pass stages that plan solves ran, and the equalities those stages held (their
/// own and the carried ones): what the budget was charged for them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FactorCounts {
    /// One-axis stages.
    pub axis_stages: u32,
    /// Equalities summed over the one-axis stages.
    pub axis_rows: u32,
    /// Two-axis stages.
    pub joint_stages: u32,
    /// Equalities summed over the two-axis stages.
    pub joint_rows: u32,
    /// Responses of kept two-axis factors to a changed row or curvature
    /// ([`response_cost`]).
    pub responses: u32,
    /// Two-axis plans solved on kept factors from those responses (no backward pass).
    pub updates: u32,
}

impl FactorCounts {
    /// Takes the price of one backward-pass stage holding `rows` equalities (of both axes if
    /// `joint`) from `budget` and counts the stage; false, nothing taken or counted, if it
    /// does not fit.
    pub(super) fn charge(&mut self, budget: &mut Budget, joint: bool, rows: usize) -> bool {
        if !budget.take(factor_stage_cost(joint, rows)) {
            return false;
        }
        if joint {
            self.joint_stages += 1;
            self.joint_rows += rows as u32;
        } else {
            self.axis_stages += 1;
            self.axis_rows += rows as u32;
        }
        true
    }

    /// Takes the price of one response over `n` stages from `budget` and counts it; false,
    /// nothing taken or counted, if it does not fit.
    fn charge_response(&mut self, budget: &mut Budget, n: usize) -> bool {
        if !budget.take(response_cost(n)) {
            return false;
        }
        self.responses += 1;
        true
    }
}

/// The workspace that turns a working set into its plan.
///
/// Within a step, a solve refactors only the stages up to the highest one whose working set
/// (or half-plane) changed since the last solve of the same kind: per axis when the disc is
/// free, for both axes together when it is held (a working-set step often changes one limit
/// of one axis). The later stages' factors and cost-to-go are kept
/// ([`EqualityLq::factor_from`]). A two-axis working set that differs from the factors' own
/// in a few rows (box rows, or the disc's half-plane and curvature at a stage) is solved on
/// the kept factors instead, from one response per changed row ([`Responses`]), where that
/// is priced below the backward pass it replaces: a change near the horizon's end, which a
/// new pass would refactor nearly whole, costs a response. The two-axis factors outlive
/// their step for [`Self::resolve_turned`] alone (the next step's washout weights differ).
#[derive(Clone, Debug)]
pub struct PlanSolver<T, const N: usize> {
    axes: [EqualityLq<T, N, NX, NU, AXIS_EQUALITIES>; AXES],
    /// The rows' sides each axis's factors hold, if factored this step.
    axis_factored: [Option<[[i8; ROWS]; N]>; AXES],
    /// What each axis's factors hold, whatever step factored them (none while a pass or
    /// the certificate's unconstrained problem has them).
    axis_held: [Option<AxisFactors<T, N>>; AXES],
    /// Whether each axis's factors are this step's unconstrained problem (the certificate's).
    axis_unconstrained: [bool; AXES],
    joint: EqualityLq<T, N, JOINT_X, JOINT_U, JOINT_EQUALITIES>,
    /// The working set and linearisation the two-axis factors hold, whatever step factored
    /// them (`joint_resumable` says whether it was this one).
    joint_factored: Option<(WorkingSet<N>, DiscLinearization<T, N>)>,
    /// Whether the two-axis factors' feed-forward terms are still those of their own pass
    /// (not of a [`PlanSolver::resolve_turned`]) and of this step, so that a pass may resume
    /// on them.
    joint_resumable: bool,
    /// The washout weights `(2/N·w_s, 2/N·w_θ)` per axis the two-axis factors hold (those of
    /// the step that factored them).
    joint_washout: [(T, T); AXES],
    /// Responses of the two-axis factors to changed rows and curvatures
    /// ([`equality_lq::schur`](super::equality_lq::schur)).
    responses: Responses<T, N, JOINT_X, JOINT_U, JOINT_EQUALITIES, UPDATES>,
    /// The last plan solved from those responses.
    updated: Solution<T, N, JOINT_X, JOINT_U, JOINT_EQUALITIES>,
    chain: ChainModel<T>,
    tol: Tolerances<T>,
}

impl<T: Real, const N: usize> PlanSolver<T, N> {
    /// A workspace for the chain model `chain` (the problem's A and B).
    pub fn new(chain: ChainModel<T>, tol: Tolerances<T>) -> Self {
        Self {
            axes: [EqualityLq::default(), EqualityLq::default()],
            axis_factored: [None; AXES],
            axis_held: [None; AXES],
            axis_unconstrained: [false; AXES],
            joint: EqualityLq::default(),
            joint_factored: None,
            joint_resumable: false,
            joint_washout: [(T::ZERO, T::ZERO); AXES],
            responses: Responses::default(),
            updated: Solution::default(),
            chain,
            tol,
        }
    }

    /// Starts a step: its washout weights are new, so no factorization resumes on factors of
    /// an earlier step; the factors stay for [`Self::resolve_turned`].
    pub fn start_step(&mut self) {
        self.axis_factored = [None; AXES];
        self.axis_unconstrained = [false; AXES];
        self.joint_resumable = false;
    }

    /// Axis `ax`'s one-axis workspace for the step's unconstrained problem (the
    /// certificate's), with the chain model, the elimination's tolerances and whether it
    /// holds that problem's factors (the caller sets it once it does); the next plan of that
    /// axis is then factored in full.
    pub(super) fn unconstrained_workspace(
        &mut self,
        ax: usize,
    ) -> (
        &mut EqualityLq<T, N, NX, NU, AXIS_EQUALITIES>,
        &ChainModel<T>,
        &Tolerances<T>,
        &mut bool,
    ) {
        self.axis_factored[ax] = None;
        self.axis_held[ax] = None;
        (
            &mut self.axes[ax],
            &self.chain,
            &self.tol,
            &mut self.axis_unconstrained[ax],
        )
    }

    /// Stages the next one-axis pass of axis `ax` runs over.
    fn axis_stages(&self, ws: &WorkingSet<N>, ax: usize) -> usize {
        let Some(done) = &self.axis_factored[ax] else {
            return N;
        };
        match (0..N).rev().find(|&k| ws.side[ax][k] != done[k]) {
            Some(top) => self.axes[ax].restart_stage(top) + 1,
            None => 0,
        }
    }

    /// Stages the next two-axis pass runs over.
    fn joint_stages(&self, ws: &WorkingSet<N>, lin: &DiscLinearization<T, N>) -> usize {
        let Some((done, done_lin)) = &self.joint_factored else {
            return N;
        };
        if !self.joint_resumable {
            return N;
        }
        let same = |k: usize| {
            ws.side[0][k] == done.side[0][k]
                && ws.side[1][k] == done.side[1][k]
                && ws.disc[k] == done.disc[k]
                && (!ws.disc[k]
                    || (lin.normal[k] == done_lin.normal[k] && lin.kappa[k] == done_lin.kappa[k]))
        };
        match (0..N).rev().find(|&k| !same(k)) {
            Some(top) => self.joint.restart_stage(top) + 1,
            None => 0,
        }
    }

    /// The plan of `ws` (the disc linearised by `lin`) into `plan`. Each backward-pass stage
    /// is charged to `budget` as it starts ([`factor_stage_cost`]) and counted in `counts`;
    /// [`LqError::OutOfBudget`] if the budget runs out first.
    pub fn solve(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        ws: &WorkingSet<N>,
        lin: &DiscLinearization<T, N>,
        plan: &mut Plan<T, N>,
        budget: &mut Budget,
        counts: &mut FactorCounts,
    ) -> Result<(), LqError> {
        if ws.holds_disc() {
            self.solve_joint(sp, ws, lin, plan, budget, counts)
        } else {
            for ax in 0..AXES {
                self.solve_axis(sp, ws, ax, plan, budget, counts)?;
            }
            plan.nu = [T::ZERO; N];
            Ok(())
        }
    }

    fn solve_axis(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        ws: &WorkingSet<N>,
        ax: usize,
        plan: &mut Plan<T, N>,
        budget: &mut Budget,
        counts: &mut FactorCounts,
    ) -> Result<(), LqError> {
        let side = &ws.side[ax];
        let r = sp.p.input_weight;
        let stages = self.axis_stages(ws, ax);
        let lq = &mut self.axes[ax];
        if stages > 0 {
            // Until this pass and its forward sweep succeed, the factors hold a mix of two
            // working sets.
            self.axis_factored[ax] = None;
            self.axis_held[ax] = None;
            self.axis_unconstrained[ax] = false;
            lq.factor_from(
                stages - 1,
                &self.chain,
                &r,
                &self.tol,
                |k, q, l| sp.add_stage_cost(ax, k, side[k][OMEGA], 0, q, l),
                |k, list| push_rows(sp, &side[k], 0, list),
                |rows| counts.charge(budget, false, rows),
            )?;
            lq.solve(&self.chain, &sp.x0[ax], &self.tol)?;
            self.axis_factored[ax] = Some(*side);
            self.axis_held[ax] = Some(AxisFactors {
                side: *side,
                washout: sp.washout[ax],
            });
        }
        // Else the factors and the forward sweep are this working set's already.
        self.read_axis(sp, side, ax, plan);
        Ok(())
    }

    /// Axis `ax`'s last forward pass, with the rows' sides `side`, read into `plan`.
    fn read_axis(
        &self,
        sp: &StageProblem<'_, '_, T, N>,
        side: &[[i8; ROWS]; N],
        ax: usize,
        plan: &mut Plan<T, N>,
    ) {
        let lq = &self.axes[ax];
        for k in 0..N {
            plan.u[ax][k] = lq.u[k];
            plan.x[ax][k] = lq.x[k];
            plan.y[ax][k] = sp.rows_of(&lq.x[k]);
            let mut next = 0;
            for r in 0..ROWS {
                plan.mu[ax][k][r] = if sp.is_hard_box(r) && side[k][r] != 0 {
                    next += 1;
                    lq.mu[k][next - 1]
                } else {
                    T::ZERO
                };
            }
        }
    }

    fn solve_joint(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        ws: &WorkingSet<N>,
        lin: &DiscLinearization<T, N>,
        plan: &mut Plan<T, N>,
        budget: &mut Budget,
        counts: &mut FactorCounts,
    ) -> Result<(), LqError> {
        let iw = sp.p.input_weight;
        let r = [iw[0], iw[1], iw[0], iw[1]];
        let c = sp.row_vector(DISC);
        let radius = sp.p.rows[DISC].bound;
        // The functional n₀ s_brk,long + n₁ s_brk,lat on the joint state.
        let both = |n: [T; AXES]| -> [T; JOINT_X] {
            let mut g = [T::ZERO; JOINT_X];
            for ax in 0..AXES {
                for i in 0..NX {
                    g[NX * ax + i] = n[ax] * c[i];
                }
            }
            g
        };
        let stages = self.joint_stages(ws, lin);
        if stages > 0 && self.solve_on_kept_factors(sp, ws, lin, stages, plan, budget, counts)? {
            return Ok(());
        }
        // Until this pass succeeds the factors hold a mix of two working sets.
        self.joint_factored = None;
        self.responses.clear();
        let lq = &mut self.joint;
        if stages > 0 {
            lq.factor_from(
                stages - 1,
                &self.chain,
                &r,
                &self.tol,
                |k, q, l| {
                    for ax in 0..AXES {
                        sp.add_stage_cost(ax, k, ws.side[ax][k][OMEGA], NX * ax, q, l);
                    }
                    if ws.disc[k] && lin.kappa[k] > T::ZERO {
                        let n = lin.normal[k];
                        let tau = both([-n[1], n[0]]);
                        let kappa = lin.kappa[k];
                        // τ is nonzero on the translational chains only (the upper
                        // triangle, as the backward pass reads it).
                        for i in (0..JOINT_X).filter(|&i| tau[i] != T::ZERO) {
                            let kt = kappa * tau[i];
                            for j in (i..JOINT_X).filter(|&j| tau[j] != T::ZERO) {
                                q[i][j] += kt * tau[j];
                            }
                        }
                    }
                },
                |k, list| {
                    (0..AXES).all(|ax| push_rows(sp, &ws.side[ax][k], NX * ax, list))
                        && (!ws.disc[k]
                            || list.push(Equality {
                                phi: both(lin.normal[k]),
                                d: radius,
                            }))
                },
                |rows| counts.charge(budget, true, rows),
            )?;
        }
        self.joint_factored = Some((*ws, *lin));
        self.joint_resumable = true;
        self.joint_washout = sp.washout;
        self.read_joint(sp, ws, plan)
    }

    /// The plan of `ws` on the two-axis factors of another working set, where the two differ
    /// in a few hard box rows, disc stages or half-planes (the same soft rows; no row moved
    /// from one bound to the other) and responding to them ([`Responses`]) is priced
    /// below refactoring the `stages` stages a new pass would run: `Ok(true)` if solved so,
    /// `Ok(false)` if a factorization must decide (also where the changes' Schur complement
    /// is singular). Each response is charged to `budget` ([`response_cost`]) as it starts.
    #[allow(clippy::too_many_arguments)]
    fn solve_on_kept_factors(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        ws: &WorkingSet<N>,
        lin: &DiscLinearization<T, N>,
        stages: usize,
        plan: &mut Plan<T, N>,
        budget: &mut Budget,
        counts: &mut FactorCounts,
    ) -> Result<bool, LqError> {
        let Some((done, done_lin)) = &self.joint_factored else {
            return Ok(false);
        };
        if !self.joint_resumable {
            return Ok(false);
        }
        // The changes, with the row each one is (axis, row; the disc as axis `AXES`).
        let mut changes = [(0, Change::Dropped { slot: 0 }); UPDATES];
        let mut rows = [(0, 0); UPDATES];
        let mut m = 0;
        let mut push = |k: usize, change: Change<T, JOINT_X>, row: (usize, usize)| {
            if m == UPDATES {
                return false;
            }
            (changes[m], rows[m]) = ((k, change), row);
            m += 1;
            true
        };
        let c = sp.row_vector(DISC);
        let both =
            |n: [T; AXES]| -> [T; JOINT_X] { core::array::from_fn(|i| n[i / NX] * c[i % NX]) };
        let tangent = |n: [T; AXES]| both([-n[1], n[0]]);
        let radius = sp.p.rows[DISC].bound;
        for k in 0..N {
            let mut slot = 0;
            for ax in 0..AXES {
                for r in 0..ROWS {
                    let (now, was) = (ws.side[ax][k][r], done.side[ax][k][r]);
                    if now != was {
                        let change = if !sp.is_hard_box(r) || (now != 0 && was != 0) {
                            return Ok(false);
                        } else if was == 0 {
                            let b = sp.p.rows[r].bound;
                            let mut phi = [T::ZERO; JOINT_X];
                            phi[NX * ax..NX * (ax + 1)].copy_from_slice(&sp.row_vector(r));
                            Change::Added {
                                phi,
                                d: if now > 0 { b } else { -b },
                            }
                        } else {
                            Change::Dropped { slot }
                        };
                        if !push(k, change, (ax, r)) {
                            return Ok(false);
                        }
                    }
                    slot += (was != 0 && sp.is_hard_box(r)) as usize;
                }
            }
            // The disc: its half-plane and curvature taken away where the factors hold it
            // and `ws` does not, or holds it turned; added where `ws` holds it so.
            let turned = ws.disc[k]
                && done.disc[k]
                && (lin.normal[k] != done_lin.normal[k] || lin.kappa[k] != done_lin.kappa[k]);
            if done.disc[k] && (!ws.disc[k] || turned) {
                let kappa = done_lin.kappa[k];
                let v = tangent(done_lin.normal[k]);
                if !push(k, Change::Dropped { slot }, (AXES, DISC))
                    || (kappa > T::ZERO
                        && !push(k, Change::Curvature { v, kappa: -kappa }, (AXES, DISC)))
                {
                    return Ok(false);
                }
            }
            if ws.disc[k] && (!done.disc[k] || turned) {
                let (n, kappa) = (lin.normal[k], lin.kappa[k]);
                let added = Change::Added {
                    phi: both(n),
                    d: radius,
                };
                if !push(k, added, (AXES, DISC))
                    || (kappa > T::ZERO
                        && !push(
                            k,
                            Change::Curvature {
                                v: tangent(n),
                                kappa,
                            },
                            (AXES, DISC),
                        ))
                {
                    return Ok(false);
                }
            }
        }
        let changes = &changes[..m];
        let Some(missing) = self.responses.missing(changes) else {
            return Ok(false);
        };
        let respond = missing as u32 * response_cost(N).0 + combine_cost(N, m).0;
        if respond >= stages as u32 * factor_stage_cost(true, 0).0 {
            return Ok(false);
        }
        if !budget.take(combine_cost(N, m)) {
            return Err(LqError::OutOfBudget);
        }
        let done = *done;
        let mut alpha = [T::ZERO; UPDATES];
        let solved = self.responses.solve(
            &mut self.joint,
            &self.chain,
            &self.tol,
            changes,
            || counts.charge_response(budget, N),
            &mut self.updated,
            &mut alpha,
        );
        match solved {
            Ok(()) => {}
            Err(LqError::OutOfBudget) => return Err(LqError::OutOfBudget),
            Err(_) => return Ok(false),
        }
        counts.updates += 1;
        let z = &self.updated;
        for k in 0..N {
            // The kept factors' own equalities at stage k, in the order they were given.
            let mut slot = 0;
            for ax in 0..AXES {
                plan.u[ax][k] = [z.u[k][NU * ax], z.u[k][NU * ax + 1]];
                plan.x[ax][k].copy_from_slice(&z.x[k][NX * ax..NX * (ax + 1)]);
                plan.y[ax][k] = sp.rows_of(&plan.x[ax][k]);
                for r in 0..ROWS {
                    let hard = sp.is_hard_box(r);
                    let (now, was) = (
                        hard && ws.side[ax][k][r] != 0,
                        hard && done.side[ax][k][r] != 0,
                    );
                    plan.mu[ax][k][r] = match (now, was) {
                        (true, true) => z.mu[k].get(slot).copied().unwrap_or(T::ZERO),
                        (true, false) => (0..m)
                            .find(|&j| changes[j].0 == k && rows[j] == (ax, r))
                            .map_or(T::ZERO, |j| alpha[j]),
                        _ => T::ZERO,
                    };
                    slot += was as usize;
                }
            }
            // The disc's multiplier: the kept one, or the added half-plane's unknown.
            let added = (0..m).find(|&j| {
                changes[j].0 == k
                    && rows[j] == (AXES, DISC)
                    && matches!(changes[j].1, Change::Added { .. })
            });
            plan.nu[k] = match (ws.disc[k], added) {
                (false, _) => T::ZERO,
                (true, Some(j)) => alpha[j],
                (true, None) => z.mu[k].get(slot).copied().unwrap_or(T::ZERO),
            };
        }
        Ok(true)
    }

    /// Whether [`Self::resolve_turned`] can solve `ws` on kept factors. With the disc: the
    /// two-axis factors hold `ws`, and each held stage's curvature weight is within
    /// `RESOLVE_KAPPA` of `lin`'s (the chord steps converge at the rate of the change
    /// of the Hessian, which a new curvature weight, as on a newly held stage, makes slow).
    /// Without it: each axis's factors hold its rows' sides (a chord across steps only,
    /// there being no half-plane to turn).
    pub fn can_resolve(&self, ws: &WorkingSet<N>, lin: &DiscLinearization<T, N>) -> bool {
        if !ws.holds_disc() {
            return (0..AXES).all(|ax| {
                self.axis_held[ax]
                    .as_ref()
                    .is_some_and(|h| h.side == ws.side[ax])
            });
        }
        let Some((done, held)) = &self.joint_factored else {
            return false;
        };
        let near = T::of(RESOLVE_KAPPA);
        done == ws
            && (0..N)
                .all(|k| !ws.disc[k] || (held.kappa[k] - lin.kappa[k]).abs() <= near * lin.kappa[k])
    }

    /// The plan of `ws` with the disc's half-planes turned to `lin`, on the two-axis factors
    /// of the half-planes `n_k`, `κ_k` they hold ([`Self::can_resolve`]): a chord step on
    /// the circle. What the turn changes enters at the last plan `from` (its braking points σ_k
    /// and multipliers ν_k) as targets `n_k·σ = R − (n'_k − n_k)·σ_k` and linear terms
    /// `ν_k (n'_k − n_k) + κ'_k t'_k (t'_k·σ_k) − κ_k t_k (t_k·σ_k)` on σ, so that a plan
    /// equal to `from` is the solution on `lin` exactly; repeated with turns, the steps
    /// converge to the circle's solution at a rate of the turn since the factors' half-planes.
    /// Factors of an earlier step hold its washout weights; the change enters the same way,
    /// `(w'_s − w_s) s_k` and `(w'_θ − w_θ) θ_k` on s and θ at `from`'s states
    /// ([`StageProblem::add_washout_change`]). Without the disc, each axis's factors take
    /// that term alone ([`Self::can_resolve`]). The whole pass is charged to `budget` first
    /// ([`resolve_cost`]; per axis, [`axis_resolve_cost`]).
    #[allow(clippy::too_many_arguments)]
    pub fn resolve_turned(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        ws: &WorkingSet<N>,
        lin: &DiscLinearization<T, N>,
        from: &Plan<T, N>,
        plan: &mut Plan<T, N>,
        budget: &mut Budget,
    ) -> Result<(), LqError> {
        if !ws.holds_disc() {
            return self.resolve_axes(sp, ws, from, plan, budget);
        }
        let Some((_, held)) = self.joint_factored.filter(|(done, _)| done == ws) else {
            return Err(LqError::Inconsistent);
        };
        if !budget.take(resolve_cost(N)) {
            return Err(LqError::OutOfBudget);
        }
        self.joint_resumable = false;
        let c = sp.row_vector(DISC);
        let radius = sp.p.rows[DISC].bound;
        let tangent = |n: [T; AXES]| [-n[1], n[0]];
        let dot2 = |a: [T; AXES], b: [T; AXES]| a[0] * b[0] + a[1] * b[1];
        let held_w = self.joint_washout;
        self.joint.resolve(
            &self.chain,
            |k, l| {
                for (ax, &held) in held_w.iter().enumerate() {
                    sp.add_stage_linear(ax, k, ws.side[ax][k][OMEGA], NX * ax, l);
                    sp.add_washout_change(ax, held, NX * ax, &from.x[ax][k], l);
                }
                if ws.disc[k] {
                    let (n, n1) = (held.normal[k], lin.normal[k]);
                    let (t, t1) = (tangent(n), tangent(n1));
                    let s = from.braking_point(k);
                    let (a, a1) = (held.kappa[k] * dot2(t, s), lin.kappa[k] * dot2(t1, s));
                    let nu = from.nu[k];
                    for ax in 0..AXES {
                        let g = nu * (n1[ax] - n[ax]) + a1 * t1[ax] - a * t[ax];
                        for i in 0..NX {
                            l[NX * ax + i] += g * c[i];
                        }
                    }
                }
            },
            |k, d| {
                let mut j = 0;
                for ax in 0..AXES {
                    for (_, target) in held_box_rows(sp, &ws.side[ax][k]) {
                        d[j] = target;
                        j += 1;
                    }
                }
                if ws.disc[k] {
                    let (n, n1) = (held.normal[k], lin.normal[k]);
                    let turn = [n1[0] - n[0], n1[1] - n[1]];
                    d[j] = radius - dot2(turn, from.braking_point(k));
                }
            },
        )?;
        self.read_joint(sp, ws, plan)
    }

    /// [`Self::resolve_turned`] without the disc: each axis on its kept factors, with the
    /// washout weights' change at `from`'s states.
    fn resolve_axes(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        ws: &WorkingSet<N>,
        from: &Plan<T, N>,
        plan: &mut Plan<T, N>,
        budget: &mut Budget,
    ) -> Result<(), LqError> {
        for ax in 0..AXES {
            let Some(held) = self.axis_held[ax].filter(|h| h.side == ws.side[ax]) else {
                return Err(LqError::Inconsistent);
            };
            if !budget.take(axis_resolve_cost(N)) {
                return Err(LqError::OutOfBudget);
            }
            // The feed-forward terms become this chord's: no pass resumes on them.
            self.axis_factored[ax] = None;
            let side = &ws.side[ax];
            let lq = &mut self.axes[ax];
            lq.resolve(
                &self.chain,
                |k, l| {
                    sp.add_stage_linear(ax, k, side[k][OMEGA], 0, l);
                    sp.add_washout_change(ax, held.washout, 0, &from.x[ax][k], l);
                },
                |k, d| {
                    for (j, (_, target)) in held_box_rows(sp, &side[k]).enumerate() {
                        d[j] = target;
                    }
                },
            )?;
            lq.solve(&self.chain, &sp.x0[ax], &self.tol)?;
            self.read_axis(sp, side, ax, plan);
        }
        plan.nu = [T::ZERO; N];
        Ok(())
    }

    /// The forward pass of the two-axis factors, read into `plan`.
    fn read_joint(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        ws: &WorkingSet<N>,
        plan: &mut Plan<T, N>,
    ) -> Result<(), LqError> {
        let lq = &mut self.joint;
        let x0: [T; JOINT_X] = core::array::from_fn(|i| sp.x0[i / NX][i % NX]);
        lq.solve(&self.chain, &x0, &self.tol)?;
        for k in 0..N {
            let mut next = 0;
            for ax in 0..AXES {
                plan.u[ax][k] = [lq.u[k][NU * ax], lq.u[k][NU * ax + 1]];
                plan.x[ax][k].copy_from_slice(&lq.x[k][NX * ax..NX * (ax + 1)]);
                plan.y[ax][k] = sp.rows_of(&plan.x[ax][k]);
                for r in 0..ROWS {
                    plan.mu[ax][k][r] = if sp.is_hard_box(r) && ws.side[ax][k][r] != 0 {
                        next += 1;
                        lq.mu[k][next - 1]
                    } else {
                        T::ZERO
                    };
                }
            }
            plan.nu[k] = if ws.disc[k] { lq.mu[k][next] } else { T::ZERO };
        }
        Ok(())
    }
}

/// The held hard box rows of one axis and stage, in the order the solves hold them, with
/// their targets (the bound on the side held).
pub(super) fn held_box_rows<'a, T: Real, const N: usize>(
    sp: &'a StageProblem<'_, '_, T, N>,
    side: &'a [i8; ROWS],
) -> impl Iterator<Item = (usize, T)> + 'a {
    side.iter()
        .enumerate()
        .filter(|&(r, &sd)| sd != 0 && sp.is_hard_box(r))
        .map(|(r, &sd)| {
            let b = sp.p.rows[r].bound;
            (r, if sd > 0 { b } else { -b })
        })
}

/// Pushes the held hard box rows of one axis and stage (functionals at state offset `o`);
/// false if the list is full.
fn push_rows<T: Real, const N: usize, const S: usize, const P: usize>(
    sp: &StageProblem<'_, '_, T, N>,
    side: &[i8; ROWS],
    o: usize,
    list: &mut Equalities<T, S, P>,
) -> bool {
    held_box_rows(sp, side).all(|(r, d)| {
        let mut phi = [T::ZERO; S];
        phi[o..o + NX].copy_from_slice(&sp.row_vector(r));
        list.push(Equality { phi, d })
    })
}
