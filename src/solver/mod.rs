//! The step solvers behind one trait ([`StepSolver`]): the Clarabel reference
//! (`reference_solver`) and the generated solver (`online`).
//!
//! Both follow one fallback policy, the runtime's: every command is the plan's first move
//! limited to the next state's limits (`mca_runtime::solver::safe_command`), and a step that
//! does not solve applies the last solved plan shifted by the samples since. The runtime does
//! this inside its step (checking the shifted plan over the horizon first); the reference,
//! which has no such policy of its own, through [`held_plan`].

pub mod held_plan;
pub mod online;
pub mod reference_solver;
pub mod slack;
pub mod timing;

use mca_codegen::{Formulation, StepInput};
use mca_runtime::{StepStats, StepStatus};

/// One step of a solver, in the application's terms.
#[derive(Clone, Debug, PartialEq)]
pub struct SolverStep {
    /// The command per axis `[j, j_ang]`, within the next state's limits where they can be met.
    pub command: [[f64; 2]; 2],
    /// Status.
    pub status: StepStatus,
    /// Units of work: the generated solver's plan solves (factorizations) plus ADMM
    /// iterations, the reference's interior-point iterations.
    pub iterations: u32,
    /// What the generated solver did (`None` for the reference).
    pub stats: Option<StepStats>,
    /// Time of the solve alone (inputs copied in, plan copied out, both outside), µs: the
    /// least over the repeats.
    pub solve_time_us: f64,
}

/// A step solver of a run's algorithm and horizon, fed the measured state and the preview.
pub trait StepSolver: Send {
    /// Solves one step.
    fn step(&mut self, input: &StepInput) -> SolverStep {
        self.step_repeated(input, 1)
    }
    /// Solves one step `repeats` times from the same state (DESIGN.md's timing repeats):
    /// the first solve's result is kept, the least time is the step's.
    fn step_repeated(&mut self, input: &StepInput, repeats: usize) -> SolverStep;
    /// The last step's plan (inputs only) in the condensed variable order of [`Formulation`].
    fn plan(&self) -> &[f64];
    /// The largest tilt-rate slack δ the last step's plan uses, rad/s (0 with the bound
    /// hard): by default read off the plan from `input`'s state.
    fn planned_slack(&self, form: &Formulation, input: &StepInput) -> f64 {
        slack::planned_slack(form, input, self.plan())
    }
    /// Forgets the warm start and the plan held for a fallback.
    fn reset(&mut self);
}
