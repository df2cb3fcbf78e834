//! C ABI of `mca`'s generated solvers.
//!
//! Every solver the build generated (each horizon of the tuning file, both algorithms; f64,
//! or f32 with the `f32` feature) is reached through one set of functions that take its
//! (algorithm, horizon) at run time. The solver lives in memory the caller provides
//! (`mca_workspace_size` bytes, aligned to `mca_workspace_align`): nothing allocates, before
//! or during a step. Every pointer is checked for NULL and every enumeration value for its
//! range; a bad call returns an `McaResult`, never crashes, and `mca_step` then still writes
//! a zero command with `MCA_STEP_STATUS_NUMERICAL_TROUBLE` where it can. A non-finite state
//! or reference is not a bad call: the runtime answers it with a status and a command within
//! the next state's limits, and starts the next step cold.
//!
//! The header `include/mca.h` is generated from this crate by cbindgen (`build.rs`).
//!
//! What the caller must hold to: a workspace is used by one call at a time, and the memory
//! behind every pointer is valid for what its documentation says (the API cannot check a
//! dangling pointer). `mca_init` builds the solver on the stack before it moves it into the
//! workspace: it needs about twice the workspace size of stack (`mca_step` far less).
// `no_std` on a microcontroller; on a host the library links std (a staticlib or cdylib
// needs its panic runtime there), which the API never calls into.
#![cfg_attr(target_os = "none", no_std)]
#![warn(missing_docs)]

#[cfg(all(feature = "panic-handler", target_os = "none"))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    // The runtime's step path does not panic; a C firmware still needs a handler to link.
    loop {}
}

pub mod types;
pub mod workspace;

/// The generated solvers (from the tuning file at build time) and their dispatch.
#[allow(missing_docs, clippy::all)]
pub mod generated {
    include!(concat!(env!("OUT_DIR"), "/solvers.rs"));
    include!(concat!(env!("OUT_DIR"), "/settings.rs"));
}

use core::ffi::{c_char, c_void};
use mca_runtime::solver::{Mode, Path, Settings, StepStats, TableUse};
use mca_runtime::{StepOutput, StepStatus};
use types::*;
use workspace::{Header, Init, Layout, Reset, Step, MAGIC};

/// The float type of every value in this API: `double` on a host, `float` when the library
/// is built with the `f32` feature (define `MCA_F32` before including the header then).
#[cfg(not(feature = "f32"))]
pub type McaReal = f64;
/// The float type of every value in this API: `double` on a host, `float` when the library
/// is built with the `f32` feature (define `MCA_F32` before including the header then).
#[cfg(feature = "f32")]
pub type McaReal = f32;

/// Bytes of the workspace of the solver (`algorithm`: one of `McaAlgorithm`, `horizon`: N
/// steps); 0 when this build has no such solver.
#[no_mangle]
pub extern "C" fn mca_workspace_size(algorithm: u32, horizon: usize) -> usize {
    workspace::with_solver(algorithm, horizon, Layout).map_or(0, |(size, _, _)| size)
}

/// Alignment in bytes the workspace of the solver needs; 0 when this build has no such
/// solver.
#[no_mangle]
pub extern "C" fn mca_workspace_align(algorithm: u32, horizon: usize) -> usize {
    workspace::with_solver(algorithm, horizon, Layout).map_or(0, |(_, align, _)| align)
}

/// Number of solvers in this build (for `mca_solver_at`).
#[no_mangle]
pub extern "C" fn mca_solver_count() -> usize {
    generated::GENERATED.len()
}

/// The `index`-th solver of this build (0 ≤ index < `mca_solver_count()`).
///
/// # Safety
/// `out` is NULL or points to writable memory for one `McaSolverInfo`.
#[no_mangle]
pub unsafe extern "C" fn mca_solver_at(index: usize, out: *mut McaSolverInfo) -> McaResult {
    let Some(&(name, horizon)) = generated::GENERATED.get(index) else {
        return McaResult::OutOfRange;
    };
    let Some(algorithm) = workspace::algorithm_code(name) else {
        return McaResult::UnknownSolver;
    };
    // SAFETY: forwarded from the caller.
    unsafe { mca_solver_info(algorithm, horizon, out) }
}

/// What the solver (`algorithm`, `horizon`) is: its sample time and workspace layout.
///
/// # Safety
/// `out` is NULL or points to writable memory for one `McaSolverInfo`.
#[no_mangle]
pub unsafe extern "C" fn mca_solver_info(
    algorithm: u32,
    horizon: usize,
    out: *mut McaSolverInfo,
) -> McaResult {
    if out.is_null() {
        return McaResult::NullPointer;
    }
    let Some((size, align, dt)) = workspace::with_solver(algorithm, horizon, Layout) else {
        return McaResult::UnknownSolver;
    };
    let info = McaSolverInfo {
        algorithm,
        horizon,
        dt,
        workspace_size: size,
        workspace_align: align,
    };
    // SAFETY: `out` is non-null and, by the contract, writable.
    unsafe { out.write(info) };
    McaResult::Ok
}

/// The settings of the tuning file this library was built with.
fn tuned() -> McaSettings {
    let s = generated::tuned_settings();
    McaSettings {
        mode: match s.mode {
            Mode::Hybrid => McaMode::Hybrid,
            Mode::Admm => McaMode::Admm,
        } as u32,
        table: match s.table {
            TableUse::Never => McaTableUse::Never,
            TableUse::ColdSteps => McaTableUse::Cold,
            TableUse::Always => McaTableUse::Always,
        } as u32,
        rounds: s.rounds,
        work_budget: s.work_budget,
        admm_max_iter: s.admm.max_iter,
        soft_tilt_rate: s.soft_tilt_rate,
        refine_admm: s.refine_admm,
    }
}

/// The runtime settings of `c`, or `None` when a field is out of range.
fn runtime_settings(c: &McaSettings) -> Option<Settings<McaReal>> {
    let base = generated::tuned_settings();
    let mode = match c.mode {
        m if m == McaMode::Hybrid as u32 => Mode::Hybrid,
        m if m == McaMode::Admm as u32 => Mode::Admm,
        _ => return None,
    };
    let table = match c.table {
        t if t == McaTableUse::Never as u32 => TableUse::Never,
        t if t == McaTableUse::Cold as u32 => TableUse::ColdSteps,
        t if t == McaTableUse::Always as u32 => TableUse::Always,
        _ => return None,
    };
    if c.rounds == 0 || c.admm_max_iter == 0 {
        return None;
    }
    Some(Settings {
        mode,
        table,
        rounds: c.rounds,
        work_budget: c.work_budget,
        soft_tilt_rate: c.soft_tilt_rate,
        refine_admm: c.refine_admm,
        admm: mca_runtime::solver::admm::AdmmSettings {
            max_iter: c.admm_max_iter,
            ..base.admm
        },
        ..base
    })
}

/// Fills `out` with the settings of the tuning file this library was built with.
///
/// # Safety
/// `out` is NULL or points to writable memory for one `McaSettings`.
#[no_mangle]
pub unsafe extern "C" fn mca_default_settings(out: *mut McaSettings) -> McaResult {
    if out.is_null() {
        return McaResult::NullPointer;
    }
    // SAFETY: `out` is non-null and, by the contract, writable.
    unsafe { out.write(tuned()) };
    McaResult::Ok
}

/// Builds the solver (`algorithm`: one of `McaAlgorithm`, `horizon`: N) in `workspace`,
/// `bytes` long, with `settings` (NULL: `mca_default_settings`). The first step then
/// starts cold.
///
/// # Safety
/// `workspace` is NULL or points to `bytes` writable bytes that nothing else uses during
/// the call; `settings` is NULL or points to one readable `McaSettings`.
#[no_mangle]
pub unsafe extern "C" fn mca_init(
    workspace: *mut c_void,
    bytes: usize,
    algorithm: u32,
    horizon: usize,
    settings: *const McaSettings,
) -> McaResult {
    if workspace.is_null() {
        return McaResult::NullPointer;
    }
    let Some((size, align, _)) = workspace::with_solver(algorithm, horizon, Layout) else {
        return McaResult::UnknownSolver;
    };
    if bytes < size {
        return McaResult::WorkspaceTooSmall;
    }
    if workspace as usize % align != 0 {
        return McaResult::WorkspaceMisaligned;
    }
    // SAFETY: `settings` is non-null and, by the contract, readable.
    let settings = if settings.is_null() {
        tuned()
    } else {
        unsafe { *settings }
    };
    let Some(settings) = runtime_settings(&settings) else {
        return McaResult::InvalidSettings;
    };
    let init = Init {
        memory: workspace.cast(),
        algorithm,
        settings,
    };
    workspace::with_solver(algorithm, horizon, init).unwrap_or(McaResult::UnknownSolver)
}

/// The header of an initialised workspace, or why it is not one.
///
/// # Safety
/// `workspace` is NULL or points to at least `size_of::<Header>()` readable bytes.
unsafe fn header(workspace: *const c_void) -> Result<(u32, usize), McaResult> {
    if workspace.is_null() {
        return Err(McaResult::NullPointer);
    }
    if workspace as usize % core::mem::align_of::<Header>() != 0 {
        return Err(McaResult::WorkspaceMisaligned);
    }
    // SAFETY: non-null, aligned and, by the contract, readable.
    let h = unsafe { &*workspace.cast::<Header>() };
    if h.magic != MAGIC {
        return Err(McaResult::NotInitialized);
    }
    Ok((h.algorithm, h.horizon as usize))
}

/// The C form of a step's output.
fn output(o: &StepOutput<McaReal>) -> McaStepOutput {
    let StepStats {
        path,
        refine,
        admm_iterations,
        work,
        table_tried,
        table_hit,
        shifted_hit,
        budget_exhausted,
    } = o.stats;
    McaStepOutput {
        command: o.command,
        status: McaStepStatus::from(o.status),
        stats: McaStepStats {
            path: match path {
                Path::Shifted => McaPath::Shifted,
                Path::Table => McaPath::Table,
                Path::Refined => McaPath::Refined,
                Path::AdmmRefined => McaPath::AdmmRefined,
                Path::Admm => McaPath::Admm,
                Path::Unfinished => McaPath::Unfinished,
                Path::ShiftedPlan => McaPath::ShiftedPlan,
                Path::Fault => McaPath::Fault,
            },
            solves: refine.solves,
            joint_solves: refine.joint_solves,
            working_set_steps: refine.working_set_steps,
            resolves: refine.resolves,
            admm_iterations,
            work,
            table_tried,
            table_hit,
            shifted_hit,
            budget_exhausted,
        },
    }
}

/// What `mca_step` writes when the call itself is invalid.
const INVALID_CALL: McaStepOutput = McaStepOutput {
    command: [[0.0; MCA_INPUTS_PER_AXIS]; MCA_AXES],
    status: McaStepStatus::NumericalTrouble,
    stats: McaStepStats {
        path: McaPath::Fault,
        solves: 0,
        joint_solves: 0,
        working_set_steps: 0,
        resolves: 0,
        admm_iterations: 0,
        work: 0,
        table_tried: false,
        table_hit: false,
        shifted_hit: false,
        budget_exhausted: false,
    },
};

/// One MPC step: the command for the next sample from the measured `state` and the
/// previewed `refs`, with its status and statistics in `out`. On a result other than
/// `MCA_RESULT_OK`, `out` (if not NULL) holds zero jerk and
/// `MCA_STEP_STATUS_NUMERICAL_TROUBLE`.
///
/// # Safety
/// `workspace` is NULL or was given to `mca_init` (or holds other readable memory of at
/// least 16 bytes) and is used by this call alone; `state` and `refs` are NULL or readable;
/// each of `refs`' arrays is NULL or holds `2 * refs->horizon` readable values; `out` is
/// NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn mca_step(
    workspace: *mut c_void,
    state: *const McaState,
    refs: *const McaReferences,
    out: *mut McaStepOutput,
) -> McaResult {
    if out.is_null() {
        return McaResult::NullPointer;
    }
    // SAFETY: forwarded from the caller.
    let result = unsafe { step(workspace, state, refs) };
    let written = match &result {
        Ok(o) => output(o),
        Err(_) => INVALID_CALL,
    };
    // SAFETY: `out` is non-null and, by the contract, writable.
    unsafe { out.write(written) };
    result.map_or_else(|e| e, |_| McaResult::Ok)
}

/// The checks of `mca_step` and the step itself.
///
/// # Safety
/// As `mca_step`.
unsafe fn step(
    workspace: *mut c_void,
    state: *const McaState,
    refs: *const McaReferences,
) -> Result<StepOutput<McaReal>, McaResult> {
    // SAFETY: forwarded from the caller.
    let (algorithm, horizon) = unsafe { header(workspace) }?;
    if state.is_null() || refs.is_null() {
        return Err(McaResult::NullPointer);
    }
    // SAFETY: non-null and, by the contract, readable.
    let (state, refs) = unsafe { (&*state, &*refs) };
    if refs.f.is_null() || refs.a.is_null() || refs.g.is_null() {
        return Err(McaResult::NullPointer);
    }
    if refs.horizon != horizon {
        return Err(McaResult::HorizonMismatch);
    }
    let step = Step {
        memory: workspace.cast(),
        state,
        refs,
    };
    workspace::with_solver(algorithm, horizon, step).ok_or(McaResult::NotInitialized)
}

/// Forgets the previous plan: the next step starts cold (after a jump of the state, a pause
/// or a fault the caller noticed).
///
/// # Safety
/// `workspace` is NULL or was given to `mca_init` (or holds other readable memory of at
/// least 16 bytes) and is used by this call alone.
#[no_mangle]
pub unsafe extern "C" fn mca_reset(workspace: *mut c_void) -> McaResult {
    // SAFETY: forwarded from the caller.
    let (algorithm, horizon) = match unsafe { header(workspace) } {
        Ok(h) => h,
        Err(e) => return e,
    };
    let reset = Reset {
        memory: workspace.cast(),
    };
    workspace::with_solver(algorithm, horizon, reset)
        .map_or(McaResult::NotInitialized, |_| McaResult::Ok)
}

/// A NUL-terminated static string.
fn c_str(s: &'static [u8]) -> *const c_char {
    s.as_ptr().cast()
}

/// The lower-case name of a result (`"ok"`, `"null_pointer"`, …; `"unknown"` for a value
/// out of range). The string is static.
#[no_mangle]
pub extern "C" fn mca_result_name(result: u32) -> *const c_char {
    c_str(match result {
        0 => b"ok\0",
        1 => b"null_pointer\0",
        2 => b"unknown_solver\0",
        3 => b"workspace_too_small\0",
        4 => b"workspace_misaligned\0",
        5 => b"not_initialized\0",
        6 => b"horizon_mismatch\0",
        7 => b"invalid_settings\0",
        8 => b"invalid_problem\0",
        9 => b"out_of_range\0",
        _ => b"unknown\0",
    })
}

/// The name of a step status as `summary.json` writes it (`"solved"`, `"suboptimal"`, …;
/// `"unknown"` for a value out of range). The string is static.
#[no_mangle]
pub extern "C" fn mca_status_name(status: u32) -> *const c_char {
    status_of_code(status)
        .map_or(c"unknown", StepStatus::as_c_str)
        .as_ptr()
}

/// The runtime's status of a C status code ([`McaStepStatus`]'s values, the inverse of its
/// `From<StepStatus>`).
fn status_of_code(code: u32) -> Option<StepStatus> {
    Some(match code {
        0 => StepStatus::Solved,
        1 => StepStatus::SolvedInaccurate,
        2 => StepStatus::Relaxed,
        3 => StepStatus::Suboptimal,
        4 => StepStatus::IterationCap,
        5 => StepStatus::Infeasible,
        6 => StepStatus::NumericalTrouble,
        _ => return None,
    })
}
