//! A plan over the horizon and how it is obtained from a working set: the inputs, the
//! predicted states and rows, and the multipliers of the held limits.
//!
//! Without the disc in the working set the axes are separate problems (6 states, 2 inputs
//! each); with it, one problem of both axes (12 states, 4 inputs), the disc at each held
//! stage replaced by its supporting half-plane `n_k·s_brk,k = R`. The stage cost then also
//! carries the circle's curvature in the Lagrangian, `½ κ_k (t_k·s_brk,k)²` with the tangent
//! `t_k` and `κ_k = ν_k/|s̄_k|` at the point s̄_k the half-plane was taken at, so that
//! turning the half-planes to the new point is a Newton (SQP) step on `|s_brk| = R`.

use super::budget::{factor_stage_cost, Budget};
use super::dense::ChainModel;
use super::equality_lq::{Equalities, Equality, EqualityLq, LqError, Tolerances};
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
/// Inputs of the two-axis problem.
const JOINT_U: usize = AXES * NU;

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
                    mix(&mut self.mu[ax][k][r], other.mu[ax][k][r]);
                }
            }
        }
        for k in 0..N {
            mix(&mut self.nu[k], other.nu[k]);
        }
    }

    /// The braking point `(s_brk,long, s_brk,lat)` of stage k.
    pub fn braking_point(&self, k: usize) -> [T; AXES] {
        [self.y[0][k][DISC], self.y[1][k][DISC]]
    }
}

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
    pub fn take_at(&mut self, k: usize, s: [T; AXES], nu: T) -> bool {
        let norm = (s[0] * s[0] + s[1] * s[1]).sqrt();
        if !(norm > T::ZERO) {
            return false;
        }
        self.normal[k] = [s[0] / norm, s[1] / norm];
        self.kappa[k] = nu.max(T::ZERO) / norm;
        true
    }

    /// The linearisation one sample later (as [`WorkingSet::shifted`]).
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
}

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
}

impl FactorCounts {
    /// Takes the price of one backward-pass stage holding `rows` equalities (of both axes if
    /// `joint`) from `budget` and counts the stage; false, nothing taken or counted, if it
    /// does not fit.
    fn charge(&mut self, budget: &mut Budget, joint: bool, rows: usize) -> bool {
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
}

/// The workspace that turns a working set into its plan.
///
/// Within a step, a solve refactors only the stages up to the highest one whose working set
/// (or half-plane) changed since the last solve of the same kind: per axis when the disc is
/// free, for both axes together when it is held (a working-set step often changes one limit
/// of one axis). The later stages' factors and cost-to-go are kept
/// ([`EqualityLq::factor_from`]).
#[derive(Clone, Debug)]
pub struct PlanSolver<T, const N: usize> {
    axes: [EqualityLq<T, N, NX, NU, AXIS_EQUALITIES>; AXES],
    /// The rows' sides each axis's factors hold, if factored this step.
    axis_factored: [Option<[[i8; ROWS]; N]>; AXES],
    joint: EqualityLq<T, N, JOINT_X, JOINT_U, JOINT_EQUALITIES>,
    /// The working set and linearisation the two-axis factors hold, if factored this step.
    joint_factored: Option<(WorkingSet<N>, DiscLinearization<T, N>)>,
    chain: ChainModel<T>,
    tol: Tolerances<T>,
}

impl<T: Real, const N: usize> PlanSolver<T, N> {
    /// A workspace for the chain model `chain` (the problem's A and B).
    pub fn new(chain: ChainModel<T>, tol: Tolerances<T>) -> Self {
        Self {
            axes: [EqualityLq::default(), EqualityLq::default()],
            axis_factored: [None; AXES],
            joint: EqualityLq::default(),
            joint_factored: None,
            chain,
            tol,
        }
    }

    /// Starts a step: its stage costs are new, so nothing factored before is reused.
    pub fn start_step(&mut self) {
        self.axis_factored = [None; AXES];
        self.joint_factored = None;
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
        }
        // Else the factors and the forward sweep are this working set's already.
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
        Ok(())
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
        // Until this pass succeeds the factors hold a mix of two working sets.
        self.joint_factored = None;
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
                        // τ is nonzero on the translational chains only.
                        for i in (0..JOINT_X).filter(|&i| tau[i] != T::ZERO) {
                            let kt = kappa * tau[i];
                            for j in (0..JOINT_X).filter(|&j| tau[j] != T::ZERO) {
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

/// Pushes the held hard box rows of one axis and stage (functionals at state offset `o`);
/// false if the list is full.
fn push_rows<T: Real, const N: usize, const S: usize, const P: usize>(
    sp: &StageProblem<'_, '_, T, N>,
    side: &[i8; ROWS],
    o: usize,
    list: &mut Equalities<T, S, P>,
) -> bool {
    for (r, &sd) in side.iter().enumerate() {
        if sd == 0 || !sp.is_hard_box(r) {
            continue;
        }
        let c = sp.row_vector(r);
        let mut phi = [T::ZERO; S];
        phi[o..o + NX].copy_from_slice(&c);
        let b = sp.p.rows[r].bound;
        let d = if sd > 0 { b } else { -b };
        if !list.push(Equality { phi, d }) {
            return false;
        }
    }
    true
}
