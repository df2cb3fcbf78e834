//! One step of the closed loop as it is recorded ([`TraceRow`]): what `trace.csv` holds and
//! what the metrics and the perception models read.

use crate::plant::AxisOutput;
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
