//! The status every solver step reports alongside its command.

/// Outcome of one MPC step.
///
/// A step always returns a command; the status says how much to trust it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StepStatus {
    /// The solver met its tolerances: the command is the optimum's first move.
    Solved,
    /// The solver met relaxed tolerances only (e.g. Clarabel's `AlmostSolved`).
    SolvedInaccurate,
    /// Solved only after relaxing the tilt-rate bound (the hard problem was infeasible from
    /// the measured state).
    Relaxed,
    /// The iteration cap was hit; the command is the best iterate, clamped to the limits.
    IterationCap,
    /// The problem was infeasible from the measured state; the command is the fallback.
    Infeasible,
    /// The solver ran into numerical trouble; the command is the fallback.
    NumericalTrouble,
}

impl StepStatus {
    /// True when the command came from a converged solve (accurate, inaccurate or relaxed).
    pub const fn is_solved(self) -> bool {
        matches!(
            self,
            StepStatus::Solved | StepStatus::SolvedInaccurate | StepStatus::Relaxed
        )
    }

    /// A short lower-case name, as written to traces and summaries.
    pub const fn as_str(self) -> &'static str {
        match self {
            StepStatus::Solved => "solved",
            StepStatus::SolvedInaccurate => "solved_inaccurate",
            StepStatus::Relaxed => "relaxed",
            StepStatus::IterationCap => "iteration_cap",
            StepStatus::Infeasible => "infeasible",
            StepStatus::NumericalTrouble => "numerical_trouble",
        }
    }
}
