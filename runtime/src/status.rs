//! The status every solver step reports alongside its command.

/// Outcome of one MPC step.
///
/// A step always returns a command; the status says how much to trust it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StepStatus {
    /// The optimum's first move: the plan passed the complete KKT check or was certified
    /// within the solver's promise (hybrid: `KktTolerances`), or met the solver's own
    /// tolerances (ADMM alone, Clarabel).
    Solved,
    /// The solver met relaxed tolerances only: Clarabel's `AlmostSolved`, or the hybrid's
    /// ADMM fallback at its own tolerances (primal 5e-6 in the rows' units by default) when
    /// the exact check did not pass.
    SolvedInaccurate,
    /// Solved only after relaxing the tilt-rate bound (the hard problem was infeasible from
    /// the measured state).
    Relaxed,
    /// The work budget (or an iteration cap) ran out before the optimum was verified, but a
    /// plan that holds every limit over the horizon had been found, or the last step's plan
    /// shifted by a sample holds them from the measured state (hybrid: the step's path says
    /// which): the command is its first move (feasible, not proven optimal).
    Suboptimal,
    /// The work budget or the iteration cap ran out without a plan that holds every limit
    /// (the shifted one included): the command is the best iterate's first move, limited to
    /// the next state's limits.
    IterationCap,
    /// Even the next state cannot be kept within every limit from the measured state: the
    /// command is the one that comes closest (each input at the middle of what its limits
    /// allow where they cannot all hold).
    Infeasible,
    /// The input (state or references) was not finite: the command returns to neutral, the
    /// step's plan on the cue of a return to rest at the centre, from the measured state or,
    /// where the measurement is not finite, from the state the last command led to by the
    /// model, so it holds every limit as a solved step does (zero jerk with no state at all:
    /// a cold solver); the first step with good input starts cold.
    NumericalTrouble,
}

impl StepStatus {
    /// True when the command came from a converged solve (exact, inaccurate or relaxed).
    pub const fn is_solved(self) -> bool {
        matches!(
            self,
            StepStatus::Solved | StepStatus::SolvedInaccurate | StepStatus::Relaxed
        )
    }

    /// A short lower-case name, as written to traces and summaries.
    pub const fn as_str(self) -> &'static str {
        match self.as_c_str().to_str() {
            Ok(name) => name,
            Err(_) => "",
        }
    }

    /// [`StepStatus::as_str`]'s name as a NUL-terminated string, for C callers.
    pub const fn as_c_str(self) -> &'static core::ffi::CStr {
        match self {
            StepStatus::Solved => c"solved",
            StepStatus::SolvedInaccurate => c"solved_inaccurate",
            StepStatus::Relaxed => c"relaxed",
            StepStatus::Suboptimal => c"suboptimal",
            StepStatus::IterationCap => c"iteration_cap",
            StepStatus::Infeasible => c"infeasible",
            StepStatus::NumericalTrouble => c"numerical_trouble",
        }
    }
}
