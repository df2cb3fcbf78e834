//! One step of the closed loop as it is recorded ([`TraceRow`]): what `trace.csv` holds and
//! what the metrics and the perception models read.

use crate::plant::AxisOutput;
use crate::solver::SolverStep;
use mca_runtime::StepStatus;

/// One step of the loop, as written to `trace.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct TraceRow {
    /// Time, s.
    pub t: f64,
    /// References per axis `(f̂, â, Ĝ)`, m/s².
    pub reference: [(f64, f64, f64); 2],
    /// Plant output per axis at `t` (before this step's input acts).
    pub plant: [AxisOutput; 2],
    /// Applied input per axis `[j (m/s³), j_ang (rad/s³)]` over [t, t + dt).
    pub input: [[f64; 2]; 2],
    /// Wall-clock time of the solve, µs.
    pub solve_time_us: f64,
    /// Solver iterations.
    pub iterations: u32,
    /// Step status.
    pub status: StepStatus,
    /// Largest tilt-rate slack δ in the step's solution, rad/s.
    pub max_slack: f64,
    /// What the generated solver did (`None` on the reference path).
    pub stats: Option<mca_runtime::StepStats>,
}

/// What one step of a controller gave: the command applied and how it was reached (the
/// step's part of a [`TraceRow`]).
#[derive(Clone, Debug, PartialEq)]
pub struct StepOutcome {
    /// Jerks `[j, j_ang]` per axis.
    pub command: [[f64; 2]; 2],
    /// Step status.
    pub status: StepStatus,
    /// Solver iterations.
    pub iterations: u32,
    /// The largest tilt-rate slack of the plan, rad/s (0 without the soft bound).
    pub max_slack: f64,
    /// Time of the step, µs.
    pub solve_time_us: f64,
    /// The generated solver's statistics.
    pub stats: Option<mca_runtime::StepStats>,
}

impl StepOutcome {
    /// A step of an MPC solver whose plan used `max_slack` of tilt-rate slack.
    pub fn mpc(step: SolverStep, max_slack: f64) -> Self {
        Self {
            command: step.command,
            status: step.status,
            iterations: step.iterations,
            max_slack,
            solve_time_us: step.solve_time_us,
            stats: step.stats,
        }
    }

    /// A step of the classical washout: solved, or infeasible when its limiter could not
    /// keep the next state within every limit.
    pub fn classical(command: [[f64; 2]; 2], feasible: bool, solve_time_us: f64) -> Self {
        Self {
            command,
            status: if feasible {
                StepStatus::Solved
            } else {
                StepStatus::Infeasible
            },
            iterations: 0,
            max_slack: 0.0,
            solve_time_us,
            stats: None,
        }
    }

    /// The trace row of this step at `t`, from the references and the plant output before it.
    pub fn row(&self, t: f64, reference: [(f64, f64, f64); 2], plant: [AxisOutput; 2]) -> TraceRow {
        TraceRow {
            t,
            reference,
            plant,
            input: self.command,
            solve_time_us: self.solve_time_us,
            iterations: self.iterations,
            status: self.status,
            max_slack: self.max_slack,
            stats: self.stats,
        }
    }
}
