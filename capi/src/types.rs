//! The C API's data: what a caller passes in and gets back, laid out for C (`#[repr(C)]`).
//!
//! Enumerations a caller passes in are plain `uint32_t` fields and arguments (an out-of-range
//! value is then an error result, not undefined behaviour); those it gets back are C enums.

use crate::McaReal;
use mca_runtime::StepStatus;

/// Degrees of freedom per axis of the platform state: s, v, a, θ, ω, α.
pub const MCA_STATE_PER_AXIS: usize = 6;
/// Axes: 0 longitudinal (surge with pitch), 1 lateral (sway with roll).
pub const MCA_AXES: usize = 2;
/// Inputs per axis: translational jerk, angular jerk.
pub const MCA_INPUTS_PER_AXIS: usize = 2;

/// Which MPC formulation a solver was generated for.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum McaAlgorithm {
    /// Frequency splitting (the paper's): tracks the high-pass â, the low-pass Ĝ and f̂.
    Fs = 0,
    /// The benchmark: tracks the total specific force f̂ alone.
    Benchmark = 1,
}

/// How a step is solved.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum McaMode {
    /// Candidate working sets, exact refinement on the Riccati structure, ADMM as fallback.
    Hybrid = 0,
    /// ADMM from its shifted iterate, its working set refined exactly where
    /// `McaSettings::refine_admm`.
    Admm = 1,
}

/// When the hybrid consults the explicit table of optimal working sets.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum McaTableUse {
    /// Never (the tuning's default: measured to cost more solves than it saves).
    Never = 0,
    /// On cold steps: the first, after a reset or after a fault.
    Cold = 1,
    /// On cold steps and on warm ones whose shifted working set is not optimal.
    Always = 2,
}

/// How far to trust a step's command (the runtime's `StepStatus`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum McaStepStatus {
    /// The optimum's first move: the plan passed the complete KKT check (or, in ADMM mode,
    /// met ADMM's tolerances).
    Solved = 0,
    /// ADMM's relaxed tolerances only: the exact check did not pass.
    SolvedInaccurate = 1,
    /// Solved after relaxing the tilt-rate bound.
    Relaxed = 2,
    /// The work budget ran out; the command is the first move of a plan that holds every
    /// limit over the horizon (feasible, not proven optimal).
    Suboptimal = 3,
    /// The budget ran out before any such plan: the best iterate's first move, limited to
    /// the next state's hard limits.
    IterationCap = 4,
    /// Even the next state cannot be kept within every limit: the closest command.
    Infeasible = 5,
    /// A non-finite state or reference: a return to neutral (the step's plan on the cue of a
    /// return to rest, within every limit; zero jerk with no state to start from); or an
    /// invalid call: zero jerk. The first step with good input starts cold.
    NumericalTrouble = 6,
}

impl From<StepStatus> for McaStepStatus {
    fn from(s: StepStatus) -> Self {
        match s {
            StepStatus::Solved => McaStepStatus::Solved,
            StepStatus::SolvedInaccurate => McaStepStatus::SolvedInaccurate,
            StepStatus::Relaxed => McaStepStatus::Relaxed,
            StepStatus::Suboptimal => McaStepStatus::Suboptimal,
            StepStatus::IterationCap => McaStepStatus::IterationCap,
            StepStatus::Infeasible => McaStepStatus::Infeasible,
            StepStatus::NumericalTrouble => McaStepStatus::NumericalTrouble,
        }
    }
}

/// Which path ended a step.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum McaPath {
    /// The shifted working set was optimal as it was.
    Shifted = 0,
    /// The table's working set was optimal as it was.
    Table = 1,
    /// A candidate refined by working-set steps.
    Refined = 2,
    /// ADMM's working set, refined.
    AdmmRefined = 3,
    /// ADMM's tolerances (its working set did not verify).
    Admm = 4,
    /// The budget or the caps ran out.
    Unfinished = 5,
    /// The input was not finite, or the call invalid.
    Fault = 6,
    /// The budget ran out before a plan that holds every limit was found; the last step's
    /// plan, shifted by one sample and checked from the measured state, holds them and is
    /// applied.
    ShiftedPlan = 7,
}

/// The result of a call: `MCA_RESULT_OK`, or why nothing (or only a safe command) was done.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum McaResult {
    /// Done.
    Ok = 0,
    /// A pointer argument was NULL.
    NullPointer = 1,
    /// No solver was generated for this (algorithm, horizon) in this build.
    UnknownSolver = 2,
    /// The workspace is smaller than `mca_workspace_size` says.
    WorkspaceTooSmall = 3,
    /// The workspace is not aligned to `mca_workspace_align`.
    WorkspaceMisaligned = 4,
    /// The workspace was not initialised by `mca_init` (or was overwritten).
    NotInitialized = 5,
    /// The references' horizon differs from the solver's.
    HorizonMismatch = 6,
    /// A settings field is out of range (an unknown mode or table use, zero rounds or
    /// iterations).
    InvalidSettings = 7,
    /// The generated problem data was rejected (a build fault; not expected).
    InvalidProblem = 8,
    /// An index is past the end of the list.
    OutOfRange = 9,
}

/// Settings of a solver; `mca_default_settings` fills them from the tuning file the library
/// was built with.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct McaSettings {
    /// One of `McaMode`. Default: the tuning's `generated_solver.mode` (hybrid).
    pub mode: u32,
    /// One of `McaTableUse`. Default: the tuning's `generated_solver.table` (never).
    pub table: u32,
    /// Plan solves of one exact refinement at most, ≥ 1. Default: the tuning's (40).
    pub rounds: u32,
    /// Work budget per step, in work units (one stage of a one-axis Riccati factorization;
    /// about 1.3 k instructions on x86-64 in f64, at most 1.5 k on a Cortex-M4F in f32);
    /// `UINT32_MAX` for none. Default: the tuning's deadline × `budget_share` ×
    /// `units_per_us` (20 000 at 10 ms).
    pub work_budget: u32,
    /// ADMM's iteration cap per step, ≥ 1. Default: the tuning's (2 000).
    pub admm_max_iter: u32,
    /// Tilt-rate bound soft (a penalty on the excess over the threshold) instead of hard.
    /// Default false.
    pub soft_tilt_rate: bool,
    /// Refine ADMM's working set exactly (fallback and ADMM mode). Default: the tuning's
    /// `generated_solver.polish` (true).
    pub refine_admm: bool,
}

/// What one generated solver is.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct McaSolverInfo {
    /// One of `McaAlgorithm`.
    pub algorithm: u32,
    /// Horizon N, steps.
    pub horizon: usize,
    /// Sample time of the model and of a step, s.
    pub dt: McaReal,
    /// Bytes of its workspace (`mca_workspace_size`).
    pub workspace_size: usize,
    /// Alignment of its workspace in bytes (`mca_workspace_align`).
    pub workspace_align: usize,
}

/// The measured (or estimated) platform state at the start of a step.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct McaState {
    /// Per axis (`[0]` longitudinal, `[1]` lateral): position s (m), velocity v (m/s),
    /// acceleration a (m/s²), tilt θ (rad, pitch for the longitudinal axis, roll for the
    /// lateral), tilt rate ω (rad/s), angular acceleration α (rad/s²).
    pub x: [[McaReal; MCA_STATE_PER_AXIS]; MCA_AXES],
}

/// The previewed references over the horizon. Each pointer holds `2 * horizon` values,
/// axis-major: `f[axis * horizon + k]` is the reference at sample k + 1 ahead
/// (k = 0 … horizon − 1), in m/s².
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct McaReferences {
    /// Horizon of the arrays; must equal the solver's.
    pub horizon: usize,
    /// Scaled specific force f̂ (m/s²).
    pub f: *const McaReal,
    /// Its high-frequency part â, tracked by translation (m/s²).
    pub a: *const McaReal,
    /// Its low-frequency part Ĝ, tracked by tilt (m/s²).
    pub g: *const McaReal,
}

/// What a step did.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct McaStepStats {
    /// Which path ended the step.
    pub path: McaPath,
    /// Plans solved (factorizations of a working set).
    pub solves: u32,
    /// Of those, of both axes together (the braking disc held).
    pub joint_solves: u32,
    /// Working-set steps taken.
    pub working_set_steps: u32,
    /// Plans re-solved on kept factors (turns of the disc's half-planes alone).
    pub resolves: u32,
    /// ADMM iterations.
    pub admm_iterations: u32,
    /// Work spent, in work units (see `McaSettings::work_budget`).
    pub work: u32,
    /// Whether the explicit table was consulted.
    pub table_tried: bool,
    /// Whether the table's candidate was optimal as it was.
    pub table_hit: bool,
    /// Whether the shifted working set was optimal as it was.
    pub shifted_hit: bool,
    /// Whether the work budget ran out.
    pub budget_exhausted: bool,
}

/// A step's command and how far to trust it.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct McaStepOutput {
    /// Per axis: translational jerk (m/s³) and angular jerk (rad/s³), to apply over the next
    /// sample; limited so that the next state holds every hard limit where it can.
    pub command: [[McaReal; MCA_INPUTS_PER_AXIS]; MCA_AXES],
    /// How far to trust the command.
    pub status: McaStepStatus,
    /// What the step did.
    pub stats: McaStepStats,
}
