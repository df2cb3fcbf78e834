//! The online solver: the explicit/implicit hybrid.
//!
//! One step, from the measured state and the previewed references ([`Solver::step`]):
//!
//! 1. **candidates** for the optimal working set: the previous step's, shifted by one stage
//!    with its disc half-planes extrapolated along the circle (the empty set on a cold step),
//!    and the explicit table's ([`crate::table`]) when that
//!    one is not optimal and [`Settings::table`] says so; the refinement goes on from the
//!    nearer of the two;
//! 2. **the exact plan** of a candidate ([`plan`]: an equality-constrained LQ problem solved by
//!    a Riccati recursion with stage-wise elimination, [`equality_lq`]), accepted only on the
//!    complete KKT check ([`kkt`]);
//! 3. **refinement** of a wrong candidate by primal-dual working-set steps ([`active_set`]),
//!    a round that only turns the disc's half-planes re-solved on the kept factors, and the
//!    shifted set first re-solved on the last step's factors where they hold it;
//! 4. **fallback** (`fallback.rs`): ADMM ([`admm`]) from the best plan so far, its working
//!    set refined at iterations 1, 2, 4, …, 32 and at its convergence;
//! 5. a **work budget** ([`budget`]): when it runs out, the best feasible plan found is used,
//!    else the last step's plan shifted by a sample if it holds every limit from the measured
//!    state ([`shifted_plan`], its work held back from the budget), else the best iterate; the
//!    status says which, and the working set the refinement stopped at is the next step's
//!    candidate;
//! 6. the command is always limited to the next state's hard limits ([`safe_command`]).
//!
//! [`Mode::Admm`] skips the candidates: ADMM from its own shifted iterate, with the exact
//! refinement of its working set ([`Settings::refine_admm`]) or alone.

pub mod active_set;
pub mod admm;
pub mod budget;
pub mod certificate;
pub mod dense;
pub mod disc_linearization;
pub mod equality_lq;
mod fallback;
pub mod kkt;
pub mod neutral;
pub mod plan;
pub mod safe_command;
mod settings;
pub mod shifted_plan;
pub mod stage_problem;
pub mod working_set;

use crate::problem::{Problem, ProblemError, AXES, NU, NX, ROWS};
use crate::real::Real;
use crate::status::StepStatus;
use crate::table::Table;
use active_set::{Outcome, RefineCounts, Refinement};
use admm::Admm;
use budget::{admm_iteration_cost, shifted_plan_cost, step_cost, Budget};
use dense::ChainModel;
use disc_linearization::DiscLinearization;
use plan::{Plan, PlanSolver};
use shifted_plan::LastInputs;
use stage_problem::{washout_weights, StageProblem, TrackingTerms};
use working_set::WorkingSet;

pub use settings::{Mode, Settings, TableUse};

/// The references over the horizon (samples k = 1..N), per axis, m/s².
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct References<T, const N: usize> {
    /// Scaled specific force f̂.
    pub f: [[T; N]; AXES],
    /// High-pass part â.
    pub a: [[T; N]; AXES],
    /// Low-pass part Ĝ.
    pub g: [[T; N]; AXES],
}

impl<T: Real, const N: usize> Default for References<T, N> {
    fn default() -> Self {
        Self {
            f: [[T::ZERO; N]; AXES],
            a: [[T::ZERO; N]; AXES],
            g: [[T::ZERO; N]; AXES],
        }
    }
}

/// Which path ended a step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Path {
    /// The shifted working set was optimal as it was.
    #[default]
    Shifted,
    /// The table's working set was optimal as it was.
    Table,
    /// A candidate refined by working-set steps.
    Refined,
    /// ADMM's working set, refined.
    AdmmRefined,
    /// ADMM's tolerances (its working set did not verify).
    Admm,
    /// Neither: the budget or the caps ran out.
    Unfinished,
    /// The budget ran out before the refinement found a plan that holds every limit; the
    /// last step's plan, shifted by one sample and checked from the measured state
    /// ([`shifted_plan`]), does, and is applied.
    ShiftedPlan,
    /// The input was not finite: the step returned to neutral (the cue of a return to rest,
    /// solved from the measured or the model's state).
    Fault,
}

/// What one step did, by name.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StepStats {
    /// Which path ended the step.
    pub path: Path,
    /// The refinements' counts (solves, working-set steps), over every attempt.
    pub refine: RefineCounts,
    /// ADMM iterations.
    pub admm_iterations: u32,
    /// Work spent, in budget units.
    pub work: u32,
    /// Whether the table was consulted, and whether its candidate was optimal as it was.
    pub table_tried: bool,
    /// Whether the table's candidate was optimal as it was.
    pub table_hit: bool,
    /// Whether the shifted working set was optimal as it was.
    pub shifted_hit: bool,
    /// Whether the budget ran out.
    pub budget_exhausted: bool,
}

/// What one step returns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutput<T> {
    /// The command `[j, j_ang]` per axis (m/s³, rad/s³), longitudinal first, limited to the
    /// next state's hard limits.
    pub command: [[T; NU]; AXES],
    /// How far to trust it.
    pub status: StepStatus,
    /// What the step did.
    pub stats: StepStats,
}

/// First refinement of ADMM's working set at this iteration, then at twice as many each
/// time up to [`ADMM_REFINE_LAST`] (and once more at convergence).
const ADMM_REFINE_FIRST: u32 = 1;
/// Last refinement at this ADMM iteration before convergence.
const ADMM_REFINE_LAST: u32 = 32;
/// Rounds of a refinement from ADMM's working set (ADMM is near: a few primal-dual steps,
/// then dual steps).
const ADMM_REFINE_ROUNDS: u32 = 12;

/// Where the command of a step comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Source {
    /// The refinement's last plan (optimal).
    Last,
    /// The refinement's best feasible plan.
    Best,
    /// ADMM's iterate.
    Admm,
}

/// What trying the explicit table's candidate came to.
enum TableTry {
    /// It ended the step: optimal (the status) or out of budget (none).
    Ended(Option<StepStatus>),
    /// It did not: the refinement goes on.
    Continue,
}

/// The hybrid solver for horizon N: a fixed-size workspace, no heap.
#[derive(Clone, Debug)]
pub struct Solver<'a, T, const N: usize> {
    p: Problem<'a, T>,
    settings: Settings<T>,
    table: Option<Table<'a, T>>,
    chain: ChainModel<T>,
    tracking: TrackingTerms<T>,
    refinement: Refinement<T, N>,
    admm: Admm<'a, T, N>,
    /// The working set (and disc linearisation) the next step shifts: this step's optimal
    /// one, or, on a step that ended unfinished, the one its refinement stopped at.
    ws: WorkingSet<N>,
    lin: DiscLinearization<T, N>,
    /// The held disc stages and linearisation accepted one step before `ws` and `lin`, if
    /// that step came right before (what [`DiscLinearization::extrapolated`] turns from): an
    /// index into `prior`.
    before: Option<usize>,
    /// Two buffers for `before`: a step writes the one `before` does not name, so that the
    /// step's starting set is copied once, and only where the step before was accepted.
    prior: [([bool; N], DiscLinearization<T, N>); 2],
    /// The rows the working set accepted one step before `ws` held at the last stage alone
    /// ([`WorkingSet::held_at_end_alone`]; none if that step did not come right before).
    held_at_end_before: [[bool; ROWS]; AXES],
    /// The rows both `ws` and the set before it hold at the last stage alone, `ws` without
    /// the disc: held there alone by the shifted candidate ([`WorkingSet::shifted_keeping`]).
    terminal: [[bool; ROWS]; AXES],
    /// Whether this step accepted an optimal working set.
    accepted: bool,
    /// Whether this step left an unfinished refinement's working set in `ws`.
    kept_unfinished: bool,
    /// Whether `ws` is the last step's, so that the next step shifts it (else it starts
    /// cold).
    planned: bool,
    source: Source,
    last_command: [[T; NU]; AXES],
    /// The inputs of the plan the last step applied (for this step's shifted plan).
    last_inputs: LastInputs<T, N>,
    /// Where the last step's command takes the platform by the model (`A x₀ + B u`): the
    /// state a step whose measurement is not finite returns to neutral from.
    predicted: Option<[[T; NX]; AXES]>,
    /// Whether the last step's input was not finite (its working set is then the neutral
    /// cue's, and the next step with good input starts cold).
    in_fault: bool,
}

impl<'a, T: Real, const N: usize> Solver<'a, T, N> {
    /// A solver for `problem`, which must have horizon `N`.
    pub fn new(problem: Problem<'a, T>, settings: Settings<T>) -> Result<Self, ProblemError> {
        problem.check(N)?;
        let chain = ChainModel {
            a: problem.chain_a,
            b: problem.chain_b,
        };
        Ok(Self {
            p: problem,
            settings,
            table: None,
            chain,
            tracking: TrackingTerms::of(&problem),
            refinement: Refinement::new(PlanSolver::new(chain, settings.elimination)),
            admm: Admm::new(problem, settings.admm, settings.soft_tilt_rate),
            ws: WorkingSet::empty(),
            lin: DiscLinearization::default(),
            before: None,
            prior: [([false; N], DiscLinearization::default()); 2],
            held_at_end_before: [[false; ROWS]; AXES],
            terminal: [[false; ROWS]; AXES],
            accepted: false,
            kept_unfinished: false,
            planned: false,
            source: Source::Last,
            last_command: [[T::ZERO; NU]; AXES],
            last_inputs: LastInputs::default(),
            predicted: None,
            in_fault: false,
        })
    }

    /// The solver with an explicit table for its candidates (checked against the problem's
    /// horizon).
    pub fn with_table(mut self, table: Table<'a, T>) -> Result<Self, ProblemError> {
        table.check(N)?;
        self.table = Some(table);
        Ok(self)
    }

    /// The settings in use.
    pub fn settings(&self) -> &Settings<T> {
        &self.settings
    }

    /// The inputs of the last step's plan `[j_k, j_ang,k]`, k = 0..N−1, per axis.
    pub fn inputs(&self) -> &[[[T; NU]; N]; AXES] {
        match self.source {
            Source::Admm => self.admm.inputs(),
            Source::Best => &self.best_plan().u,
            Source::Last => &self.refinement.last().u,
        }
    }

    /// The last step's plan of the active-set solve (inputs, states, rows, multipliers); after
    /// a step that ended on ADMM's iterate this is the last plan the refinement computed.
    pub fn plan(&self) -> &Plan<T, N> {
        match self.source {
            Source::Best => self.best_plan(),
            _ => self.refinement.last(),
        }
    }

    fn best_plan(&self) -> &Plan<T, N> {
        self.refinement.best().unwrap_or(self.refinement.last())
    }

    /// The last step's working set (the optimal one where the step was solved exactly).
    pub fn working_set(&self) -> &WorkingSet<N> {
        &self.ws
    }

    /// The refinement rounds of the last step (diagnostics).
    pub fn rounds(&self) -> &[active_set::Round<T>] {
        self.refinement.rounds()
    }

    /// Forgets the warm start: the next step starts cold.
    pub fn reset(&mut self) {
        self.start_cold();
        self.predicted = None;
        self.in_fault = false;
    }

    /// Drops the working set and plan the next step would start from.
    fn start_cold(&mut self) {
        self.planned = false;
        self.accepted = false;
        self.before = None;
        self.last_inputs.forget();
    }

    /// One step. Never panics, never allocates.
    pub fn step(&mut self, x0: &[[T; NX]; AXES], refs: &References<T, N>) -> StepOutput<T> {
        let finite = x0.iter().flatten().all(|v| v.is_finite())
            && [&refs.f, &refs.a, &refs.g]
                .iter()
                .all(|r| r.iter().flatten().all(|v| v.is_finite()));
        if !finite {
            return self.fault(x0);
        }
        if core::mem::replace(&mut self.in_fault, false) {
            // The working set is the neutral cue's: start this cue cold.
            self.start_cold();
        }
        self.solve_step(x0, refs)
    }

    /// One step on finite input (the work of [`Self::step`]).
    fn solve_step(&mut self, x0: &[[T; NX]; AXES], refs: &References<T, N>) -> StepOutput<T> {
        let mut stats = StepStats::default();
        // The step's data lives on the stack so that the solver's workspace can be borrowed
        // mutably beside it.
        let (problem, tracking) = (self.p, self.tracking);
        let sp = StageProblem {
            p: &problem,
            x0,
            refs,
            washout: washout_weights(&problem, x0),
            soft: self.settings.soft_tilt_rate,
            tracking: &tracking,
        };
        let mut budget = Budget::new(self.settings.work_budget);
        // The step's own work is taken first; a budget too small for it leaves the safe
        // command only.
        if !budget.take(step_cost(N)) {
            stats.budget_exhausted = true;
        }
        let held_back = budget.hold_back(shifted_plan_cost(N));
        self.refinement.start_step();
        // What the next step extrapolates from, if this one accepts a working set.
        let consecutive = core::mem::replace(&mut self.accepted, false);
        self.kept_unfinished = false;
        let slot = self.before.map_or(0, |b| 1 - b);
        if consecutive {
            self.prior[slot] = (self.ws.disc, self.lin);
        }
        let held_at_end = if consecutive {
            self.ws.held_at_end_alone()
        } else {
            [[false; ROWS]; AXES]
        };
        // Without the disc only: with it, a row wrongly freed at the horizon's end can cost
        // many rounds (the two-axis factors answer the duplicate's drop by a response).
        let axes_apart = !self.ws.holds_disc();
        self.terminal = core::array::from_fn(|ax| {
            core::array::from_fn(|r| {
                axes_apart && held_at_end[ax][r] && self.held_at_end_before[ax][r]
            })
        });
        self.held_at_end_before = held_at_end;
        let mut solved = None;
        if self.settings.mode == Mode::Hybrid {
            solved = self.candidates(&sp, &mut budget, &mut stats);
        }
        if solved.is_none() {
            solved = self.admm_path(&sp, &mut budget, &mut stats);
        }
        self.before = (self.accepted && consecutive).then_some(slot);
        let status = match solved {
            Some(status) => status,
            None => {
                // Unfinished: the best feasible plan, else the shifted one, else ADMM's
                // iterate (or the last plan).
                stats.path = Path::Unfinished;
                budget.release(held_back);
                if self.refinement.best().is_some() {
                    // The best feasible plan, moved toward the refinement's last one where
                    // the work held back pays for it.
                    if budget.take(shifted_plan_cost(N)) {
                        self.refinement
                            .blend_best_toward_last(&sp, &self.settings.kkt);
                    }
                    self.source = Source::Best;
                    StepStatus::Suboptimal
                } else if self.shifted_plan(&sp, &mut budget) {
                    stats.path = Path::ShiftedPlan;
                    self.source = Source::Best;
                    StepStatus::Suboptimal
                } else {
                    if stats.admm_iterations > 0 {
                        self.source = Source::Admm;
                    } else {
                        self.source = Source::Last;
                    }
                    StepStatus::IterationCap
                }
            }
        };
        // The next step shifts this one's working set where it is trustworthy, and where
        // the refinement stopped short of the optimum: a step that starts from the working
        // set of two steps before (misplaced by a stage) or cold after running out of
        // budget runs out again, so one short step would lead to a run of them.
        self.planned = status != StepStatus::IterationCap || self.kept_unfinished;
        stats.work = budget.used();
        let u = *self.inputs();
        let first = [u[0][0], u[1][0]];
        let (command, feasible) =
            safe_command::limit(&self.p, x0, first, self.settings.soft_tilt_rate);
        self.last_command = command;
        self.predicted = Some(core::array::from_fn(|ax| {
            self.chain.step::<NX, NU>(&x0[ax], &command[ax])
        }));
        // A plan that holds every limit over the horizon: the optimum or a suboptimal one.
        let holds = matches!(status, StepStatus::Solved | StepStatus::Suboptimal) && feasible;
        self.last_inputs.keep(&u, command, holds);
        StepOutput {
            command,
            status: if feasible {
                status
            } else {
                StepStatus::Infeasible
            },
            stats,
        }
    }

    /// The hybrid's candidates: the shifted working set, then the table's. `Some(Solved)` if
    /// one of them led to the optimum.
    fn candidates(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        budget: &mut Budget,
        stats: &mut StepStats,
    ) -> Option<StepStatus> {
        let (mut ws, mut lin) = self.shifted_candidate();
        // The shifted set, one round: optimal as it is?
        let s = &self.settings;
        let shifted = ws;
        let steps_before = stats.refine.working_set_steps;
        let first = self.refinement.refine(
            sp,
            &self.chain,
            &mut ws,
            &mut lin,
            &s.kkt,
            budget,
            1,
            &mut stats.refine,
        );
        if first == Outcome::Optimal {
            // Optimal without a working-set step (the round may follow a re-solve on the
            // last step's factors that missed the check).
            stats.shifted_hit = stats.refine.working_set_steps == steps_before;
            stats.path = if stats.shifted_hit {
                Path::Shifted
            } else {
                Path::Refined
            };
            return Some(self.accept(ws, lin));
        }
        if first == Outcome::Budget {
            stats.budget_exhausted = true;
            self.keep_unfinished(ws, lin);
            return None;
        }
        if let TableTry::Ended(status) =
            self.table_candidate(sp, budget, stats, &shifted, &mut ws, &mut lin)
        {
            return status;
        }
        // Refine the last candidate tried (its working-set step is taken in the first round).
        let s = &self.settings;
        let outcome = self.refinement.refine(
            sp,
            &self.chain,
            &mut ws,
            &mut lin,
            &s.kkt,
            budget,
            s.rounds,
            &mut stats.refine,
        );
        match outcome {
            Outcome::Optimal => {
                stats.path = Path::Refined;
                Some(self.accept(ws, lin))
            }
            Outcome::Budget => {
                stats.budget_exhausted = true;
                self.keep_unfinished(ws, lin);
                None
            }
            Outcome::Stalled => {
                self.keep_unfinished(ws, lin);
                None
            }
        }
    }

    /// The step's first candidate: the last working set shifted by one stage, its half-planes
    /// extrapolated along the circle where the step before accepted one too (the empty set
    /// on a cold step).
    fn shifted_candidate(&self) -> (WorkingSet<N>, DiscLinearization<T, N>) {
        if !self.planned {
            return (WorkingSet::empty(), DiscLinearization::default());
        }
        let lin = match self.before.map(|b| &self.prior[b]) {
            Some((held_before, before)) => {
                let noise = self.settings.kkt.stationarity;
                self.lin
                    .extrapolated(&self.ws.disc, before, held_before, noise)
            }
            None => self.lin.shifted(),
        };
        (self.ws.shifted_keeping(&self.terminal), lin)
    }

    /// The table's candidate, where the settings ask for it and it differs from the shifted
    /// set (`shifted`, before its first round): tried once, and left in `ws` and `lin` for the
    /// refinement if its first working-set step is smaller than the shifted set's.
    fn table_candidate(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        budget: &mut Budget,
        stats: &mut StepStats,
        shifted: &WorkingSet<N>,
        ws: &mut WorkingSet<N>,
        lin: &mut DiscLinearization<T, N>,
    ) -> TableTry {
        let cold = !self.planned;
        let Some(table) = self.table.filter(|_| match self.settings.table {
            TableUse::Never => false,
            TableUse::ColdSteps => cold,
            TableUse::Always => true,
        }) else {
            return TableTry::Continue;
        };
        let shifted_step = ws.distance(shifted);
        let (mut tws, mut tlin) = (WorkingSet::empty(), *lin);
        if !table.candidate(sp, &mut tws, &mut tlin, self.refinement.last()) || tws == *shifted {
            return TableTry::Continue;
        }
        stats.table_tried = true;
        let before = tws;
        let outcome = self.refinement.refine(
            sp,
            &self.chain,
            &mut tws,
            &mut tlin,
            &self.settings.kkt,
            budget,
            1,
            &mut stats.refine,
        );
        if outcome == Outcome::Optimal {
            stats.table_hit = true;
            stats.path = Path::Table;
            return TableTry::Ended(Some(self.accept(tws, tlin)));
        }
        if outcome == Outcome::Budget {
            stats.budget_exhausted = true;
            self.keep_unfinished(tws, tlin);
            return TableTry::Ended(None);
        }
        if tws.distance(&before) < shifted_step {
            *ws = tws;
            *lin = tlin;
        }
        TableTry::Continue
    }

    /// The last step's plan shifted by one sample as the step's best feasible plan, if it
    /// holds every limit from the measured state and its price fits the budget; moved toward
    /// the refinement's last plan of this step as far as the limits allow.
    fn shifted_plan(&mut self, sp: &StageProblem<'_, '_, T, N>, budget: &mut Budget) -> bool {
        if !budget.take(shifted_plan_cost(N)) {
            return false;
        }
        let (last, chain, tol) = (&self.last_inputs, &self.chain, &self.settings.kkt);
        self.refinement.offer_feasible(sp, |plan, solved| {
            if !last.shifted_into(sp, chain, tol, plan) {
                return false;
            }
            // The blend holds the limits but for its rounding, which the check bounds.
            let t = solved.map_or(T::ZERO, |solved| {
                shifted_plan::blend_toward(sp, plan, solved)
            });
            t == T::ZERO || shifted_plan::holds_limits(sp, plan, tol)
        })
    }

    /// Keeps the working set an unfinished refinement stopped at as the next step's
    /// candidate (shifted then, and checked like any other).
    fn keep_unfinished(&mut self, ws: WorkingSet<N>, lin: DiscLinearization<T, N>) {
        self.ws = ws;
        self.lin = lin;
        self.kept_unfinished = true;
    }

    /// Adopts an optimal working set (the refinement's last plan is its plan).
    fn accept(&mut self, ws: WorkingSet<N>, lin: DiscLinearization<T, N>) -> StepStatus {
        self.ws = ws;
        self.lin = lin;
        self.accepted = true;
        self.source = Source::Last;
        StepStatus::Solved
    }
}
