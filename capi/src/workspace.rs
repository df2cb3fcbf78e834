//! The workspace a caller's memory holds: a header that says which solver it is, the
//! runtime solver of that horizon, and room for the references of a step (so that a step
//! copies them there instead of onto the stack).
//!
//! The generated `with_horizon` dispatch turns a run-time (algorithm, horizon) into the
//! solver's compile-time N; each operation is a visitor of it.

use crate::generated;
use crate::types::{McaAlgorithm, McaReferences, McaResult, McaState};
use crate::McaReal;
use mca_runtime::problem::{Problem, WithHorizon};
use mca_runtime::table::Table;
use mca_runtime::{References, Settings, Solver, StepOutput};

/// Marks a workspace that `mca_init` wrote ("mca-ws" and a layout version).
pub const MAGIC: u64 = 0x6d63_612d_7773_0001;

/// The workspace of the solver of horizon N, as `mca_init` lays it out in caller memory.
#[repr(C)]
pub struct Workspace<const N: usize> {
    /// [`MAGIC`] once initialised.
    pub magic: u64,
    /// One of `McaAlgorithm`.
    pub algorithm: u32,
    /// The horizon, N.
    pub horizon: u32,
    /// The solver.
    pub solver: Solver<'static, McaReal, N>,
    /// The current step's references, copied from the caller's arrays.
    pub refs: References<McaReal, N>,
}

/// The header every workspace starts with, read before its horizon is known.
#[repr(C)]
pub struct Header {
    /// [`MAGIC`] once initialised.
    pub magic: u64,
    /// One of `McaAlgorithm`.
    pub algorithm: u32,
    /// The horizon, N.
    pub horizon: u32,
}

/// The generator's name of an algorithm code, if it is one.
pub fn algorithm_name(code: u32) -> Option<&'static str> {
    match code {
        c if c == McaAlgorithm::Fs as u32 => Some("fs"),
        c if c == McaAlgorithm::Benchmark as u32 => Some("benchmark"),
        _ => None,
    }
}

/// The algorithm code of a generator's name (the inverse of [`algorithm_name`]).
pub fn algorithm_code(name: &str) -> Option<u32> {
    match name {
        "fs" => Some(McaAlgorithm::Fs as u32),
        "benchmark" => Some(McaAlgorithm::Benchmark as u32),
        _ => None,
    }
}

/// Runs `visitor` on the generated solver of (`algorithm`, `horizon`), if this build has it.
pub fn with_solver<V: WithHorizon<McaReal>>(
    algorithm: u32,
    horizon: usize,
    visitor: V,
) -> Option<V::Output> {
    generated::with_horizon(algorithm_name(algorithm)?, horizon, visitor)
}

/// Size and alignment of a workspace, and the problem's sample time.
pub struct Layout;

impl WithHorizon<McaReal> for Layout {
    type Output = (usize, usize, McaReal);
    fn visit<const N: usize>(
        self,
        problem: Problem<'static, McaReal>,
        _: Option<Table<'static, McaReal>>,
    ) -> Self::Output {
        (
            core::mem::size_of::<Workspace<N>>(),
            core::mem::align_of::<Workspace<N>>(),
            problem.dt,
        )
    }
}

/// Writes a new workspace of the visited horizon into `memory` (checked for size and
/// alignment by the caller).
pub struct Init {
    /// The caller's memory.
    pub memory: *mut u8,
    /// The algorithm code.
    pub algorithm: u32,
    /// The solver's settings.
    pub settings: Settings<McaReal>,
}

impl WithHorizon<McaReal> for Init {
    type Output = McaResult;
    fn visit<const N: usize>(
        self,
        problem: Problem<'static, McaReal>,
        table: Option<Table<'static, McaReal>>,
    ) -> McaResult {
        let Ok(solver) = Solver::<McaReal, N>::new(problem, self.settings) else {
            return McaResult::InvalidProblem;
        };
        let solver = match table {
            Some(t) => match solver.with_table(t) {
                Ok(s) => s,
                Err(_) => return McaResult::InvalidProblem,
            },
            None => solver,
        };
        let workspace = Workspace::<N> {
            magic: MAGIC,
            algorithm: self.algorithm,
            horizon: N as u32,
            solver,
            refs: References::default(),
        };
        // SAFETY: the caller checked that `memory` is non-null, aligned for Workspace<N> and
        // holds size_of::<Workspace<N>>() bytes that nothing else uses during the call.
        unsafe { self.memory.cast::<Workspace<N>>().write(workspace) };
        McaResult::Ok
    }
}

/// One step on an initialised workspace of the visited horizon.
pub struct Step<'a> {
    /// The workspace (its header checked by the caller).
    pub memory: *mut u8,
    /// The state.
    pub state: &'a McaState,
    /// The references (their horizon checked by the caller, pointers not null).
    pub refs: &'a McaReferences,
}

impl WithHorizon<McaReal> for Step<'_> {
    type Output = StepOutput<McaReal>;
    fn visit<const N: usize>(
        self,
        _: Problem<'static, McaReal>,
        _: Option<Table<'static, McaReal>>,
    ) -> StepOutput<McaReal> {
        // SAFETY: the header says this memory holds a Workspace<N> that `mca_init` wrote,
        // and the caller gives it to this call alone.
        let ws = unsafe { &mut *self.memory.cast::<Workspace<N>>() };
        for (to, from) in [
            (&mut ws.refs.f, self.refs.f),
            (&mut ws.refs.a, self.refs.a),
            (&mut ws.refs.g, self.refs.g),
        ] {
            // SAFETY: the caller promised 2·N readable values behind each non-null pointer.
            let values = unsafe { core::slice::from_raw_parts(from, 2 * N) };
            for (axis, row) in to.iter_mut().enumerate() {
                row.copy_from_slice(&values[axis * N..(axis + 1) * N]);
            }
        }
        ws.solver.step(&self.state.x, &ws.refs)
    }
}

/// Resets an initialised workspace of the visited horizon (the next step starts cold).
pub struct Reset {
    /// The workspace (its header checked by the caller).
    pub memory: *mut u8,
}

impl WithHorizon<McaReal> for Reset {
    type Output = ();
    fn visit<const N: usize>(
        self,
        _: Problem<'static, McaReal>,
        _: Option<Table<'static, McaReal>>,
    ) {
        // SAFETY: as for `Step`.
        let ws = unsafe { &mut *self.memory.cast::<Workspace<N>>() };
        ws.solver.reset();
    }
}
