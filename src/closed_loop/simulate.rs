//! Closed-loop simulation: at every sample the MPC sees the measured plant state and the
//! previewed references, its first move is applied to the plant for one sample.
//!
//! If a step does not solve, the loop goes on with the solver's fallback (one policy for
//! both solvers, see `crate::solver`: the last solved plan shifted, every command limited to
//! the next state's limits); the step's status records it and the summary counts it as a
//! solver failure.

use super::compensation::Observed;
use crate::emulator::{ActuatorUse, EmulatorParams};
use crate::metrics::{self, Summary};
use crate::plant::{ModelPlant, Plant};
use crate::preview::{self, Preview};
use crate::scenario::Drive;
use crate::solver::reference_solver::ClarabelReference;
use crate::solver::timing::least_time;
use crate::solver::{SolverStep, StepSolver};
use crate::split::{self, AxisReference};
use mca_codegen::{Formulation, StepInput, Tuning};
use mca_runtime::solver::Settings;

pub use super::config::{Compensation, Cueing, PlantKind, SimConfig, SolverKind};
pub use super::step_record::{StepOutcome, TraceRow};

/// A feature the requested configuration needs is not in this build.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct NotAvailable(pub String);

/// Result of a run.
#[derive(Clone, Debug)]
pub struct SimResult {
    /// Per-step trace.
    pub trace: Vec<TraceRow>,
    /// The summary (DESIGN.md's `summary.json`; actuator use included on the emulator).
    pub summary: Summary,
}

/// The scaling factor a run uses.
pub fn scale_for(drive: &Drive, cfg: &SimConfig) -> f64 {
    cfg.scale
        .or(cfg.tuning.scaling.k)
        .unwrap_or(drive.default_scale)
}

/// What a step observer sees: the step's problem input, the plan the solver returned (the
/// condensed inputs), its solve time (µs) and iterations.
pub type StepObserver<'a> = &'a mut dyn FnMut(&Formulation, &StepInput, &[f64], f64, u32);

/// Runs the closed loop over `drive`.
pub fn simulate(drive: &Drive, cfg: &SimConfig) -> Result<SimResult, NotAvailable> {
    simulate_observed(drive, cfg, &mut |_, _, _, _, _| {})
}

/// [`simulate`], calling `observer` after every step.
pub fn simulate_observed(
    drive: &Drive,
    cfg: &SimConfig,
    observer: StepObserver,
) -> Result<SimResult, NotAvailable> {
    match cfg.plant {
        PlantKind::Model => {
            let plant = Observed::as_measured(ModelPlant::new(cfg.tuning.dt));
            let solver = run_solver(cfg, &plant)?;
            Ok(run(drive, cfg, plant, solver, observer, |_| None))
        }
        PlantKind::Emulator => {
            let plant =
                Observed::emulator(EmulatorParams::default(), cfg.tuning.dt, cfg.compensation);
            let solver = run_solver(cfg, &plant)?;
            Ok(run(drive, cfg, plant, solver, observer, |p| {
                Some(p.usage())
            }))
        }
    }
}

/// The generated solver of a run that asks for it, planning with the disc its plant leaves
/// ([`Observed::disc_margin`]); none for the reference path and the classical washout.
fn run_solver<P: Plant>(
    cfg: &SimConfig,
    plant: &Observed<P>,
) -> Result<Option<Box<dyn StepSolver>>, NotAvailable> {
    match (cfg.cueing, cfg.solver) {
        (Cueing::Mpc, SolverKind::Generated) => {
            let radius = cfg.tuning.braking.radius / plant.disc_margin();
            generated_solver_planning(cfg, online_settings(cfg), radius).map(Some)
        }
        _ => Ok(None),
    }
}

/// The online settings of a run: the tuning's `generated_solver` table (the work budget from
/// the step deadline) and the run's soft tilt-rate choice.
pub fn online_settings(cfg: &SimConfig) -> Settings<f64> {
    Settings {
        soft_tilt_rate: cfg.soft_tilt_rate(),
        ..cfg
            .tuning
            .generated_solver
            .settings(cfg.tuning.deadline_us())
    }
}

/// The generated solver of a run with explicit settings (for comparisons of modes).
pub fn generated_solver_with(
    cfg: &SimConfig,
    settings: Settings<f64>,
) -> Result<Box<dyn StepSolver>, NotAvailable> {
    generated_solver_planning(cfg, settings, cfg.tuning.braking.radius)
}

/// [`generated_solver_with`], planning with the braking disc's radius `disc_radius`, m.
fn generated_solver_planning(
    cfg: &SimConfig,
    settings: Settings<f64>,
    disc_radius: f64,
) -> Result<Box<dyn StepSolver>, NotAvailable> {
    let alg = cfg.algorithm.as_str();
    if !crate::generated::GENERATED.contains(&(alg, cfg.horizon)) {
        let horizons: Vec<String> = crate::generated::HORIZONS
            .iter()
            .map(|n| n.to_string())
            .collect();
        return Err(NotAvailable(format!(
            "--solver generated: horizon {} is not generated (this build has {}); add it to \
             `horizons` in mca.toml and rebuild, or use --solver reference",
            cfg.horizon,
            horizons.join(", ")
        )));
    }
    if !same_problem(&cfg.tuning, &build_tuning()) {
        return Err(NotAvailable(
            "--solver generated: the tuning file differs from the one the solvers were \
             generated from (mca.toml at build time) in the problem itself; edit mca.toml and \
             rebuild, or use --solver reference"
                .into(),
        ));
    }
    crate::online::generated_planning(alg, cfg.horizon, settings, Some(disc_radius))
        .ok_or_else(|| NotAvailable("--solver generated: the generated data is unreadable".into()))
}

/// The generated solver for a run's algorithm and horizon. The solvers are generated from
/// `mca.toml` at build time; a run whose tuning differs from it in anything but the online
/// settings and the scale would solve a different problem, so that is refused.
pub fn generated_solver(cfg: &SimConfig) -> Result<Box<dyn StepSolver>, NotAvailable> {
    generated_solver_with(cfg, online_settings(cfg))
}

/// The tuning the solvers were generated from.
fn build_tuning() -> Tuning {
    let text = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/mca.toml"));
    Tuning::from_toml(text, std::path::Path::new("mca.toml")).unwrap_or_default()
}

/// Whether two tunings pose the same QP (what the generated data depends on).
fn same_problem(a: &Tuning, b: &Tuning) -> bool {
    a.dt == b.dt
        && a.weights == b.weights
        && a.washout == b.washout
        && a.limits == b.limits
        && a.braking == b.braking
        && a.soft_tilt_rate.w_delta == b.soft_tilt_rate.w_delta
}

/// Runs every `(drive, config)` pair, spread over the machine's cores; the results come back
/// in the order given.
pub fn simulate_all(runs: &[(Drive, SimConfig)]) -> Vec<Result<SimResult, NotAvailable>> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    simulate_all_with(runs, threads, &|| {})
}

/// Stack of each run's thread, bytes: the generated solver's workspace is built on the stack
/// before it is boxed (680 kB in f64 at N = 150, moved through a few frames), more than a
/// spawned thread's default 2 MB holds.
pub const RUN_THREAD_STACK: usize = 16 << 20;

/// [`simulate_all`] on at most `threads` threads (1 keeps the runs' solve times free of each
/// other's load), calling `done` after each run.
pub fn simulate_all_with(
    runs: &[(Drive, SimConfig)],
    threads: usize,
    done: &(dyn Fn() + Sync),
) -> Vec<Result<SimResult, NotAvailable>> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;
    let next = AtomicUsize::new(0);
    type Slot = Mutex<Option<Result<SimResult, NotAvailable>>>;
    let slots: Vec<Slot> = runs.iter().map(|_| Mutex::new(None)).collect();
    let threads = threads.clamp(1, runs.len().max(1));
    std::thread::scope(|s| {
        for _ in 0..threads {
            let worker = || loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some((drive, cfg)) = runs.get(i) else {
                    break;
                };
                let result = simulate(drive, cfg);
                if let Ok(mut slot) = slots[i].lock() {
                    *slot = Some(result);
                }
                done();
            };
            // A thread that cannot be spawned leaves its runs to the others (or, if none
            // starts, every slot empty: "the run did not finish").
            let _ = std::thread::Builder::new()
                .stack_size(RUN_THREAD_STACK)
                .spawn_scoped(s, worker);
        }
    });
    slots
        .into_iter()
        .map(|m| {
            // A slot is empty only if its run panicked (the scope re-raises that panic first).
            m.into_inner()
                .ok()
                .flatten()
                .unwrap_or_else(|| Err(NotAvailable("the run did not finish".into())))
        })
        .collect()
}

/// The closed loop on `plant`, the MPC given the state its controller sees.
fn run<P: Plant>(
    drive: &Drive,
    cfg: &SimConfig,
    mut plant: Observed<P>,
    online: Option<Box<dyn StepSolver>>,
    observer: StepObserver,
    usage: impl Fn(&P) -> Option<ActuatorUse>,
) -> SimResult {
    let tuning = &cfg.tuning;
    let (refs, k) = match cfg.preview {
        Preview::Known => {
            let k = scale_for(drive, cfg);
            (split::references(drive, k, &tuning.filter), k)
        }
        Preview::None => {
            let fixed = cfg.scale.or(tuning.scaling.k);
            let (refs, ks) = preview::causal_references(drive, fixed, tuning);
            // The summary reports the scale reached at the end (the smallest, when running).
            let last = ks.last().copied().unwrap_or(drive.default_scale);
            (refs, last)
        }
    };
    // The MPC plans with the disc its plant leaves; the limits are judged on the tuning's.
    let mut planning = tuning.clone();
    planning.braking.radius /= plant.disc_margin();
    let form = Formulation::new(&planning, cfg.algorithm, cfg.horizon)
        .with_soft_tilt_rate(cfg.soft_tilt_rate());
    let steps = cfg.max_steps.map_or(drive.len(), |m| m.min(drive.len()));
    let mut trace = Vec::with_capacity(steps);
    let mut classical = (cfg.cueing == Cueing::Classical).then(|| classical_washout(cfg));
    let mut mpc: Box<dyn StepSolver> = match online {
        Some(solver) => solver,
        None => Box::new(ClarabelReference::new(
            form.clone(),
            tuning.reference_solver.clone(),
        )),
    };
    let mut limited_steps = 0usize;

    for i in 0..steps {
        let out = plant.output();
        let input = StepInput {
            x0: plant.state(&out),
            preview: match cfg.preview {
                Preview::Known => {
                    let i = i + plant.lead_samples();
                    [refs[0].preview(i, form.n), refs[1].preview(i, form.n)]
                }
                Preview::None => [
                    preview::hold(&refs[0], i, form.n),
                    preview::hold(&refs[1], i, form.n),
                ],
            },
        };
        let repeats = cfg.timing_repeats.max(1);
        let step = if let Some(washout) = classical.as_mut() {
            // Causal: the present sample of the scaled reference.
            let (step, limited) =
                classical_step(washout, [refs[0].f[i], refs[1].f[i]], &input.x0, repeats);
            limited_steps += limited as usize;
            step
        } else {
            mpc_step(mpc.as_mut(), &form, &input, repeats, observer)
        };
        let t = drive.t0 + i as f64 * drive.dt;
        trace.push(step.row(t, [at(&refs[0], i), at(&refs[1], i)], out));
        plant.step(step.command);
    }
    let mut summary = metrics::summarize(drive, cfg, k, &trace, usage(&plant.plant));
    if classical.is_some() {
        summary.limited_steps = Some(limited_steps);
    } else if planning.braking.radius != tuning.braking.radius {
        summary.planning_disc_radius_m = Some(planning.braking.radius);
    }
    SimResult { trace, summary }
}

/// One step of the classical washout on the present cue `f_hat`; also whether the limiter
/// changed its command. Repeats run on copies of the filter's state before the step.
fn classical_step(
    washout: &mut crate::classical::ClassicalWashout,
    f_hat: [f64; 2],
    x0: &[[f64; 6]; 2],
    repeats: usize,
) -> (StepOutcome, bool) {
    let before = (repeats > 1).then(|| washout.clone());
    let (step, mut best) = least_time(1, || washout.step(f_hat, x0));
    if let Some(before) = before {
        for _ in 1..repeats {
            // The copy is made outside the timed region.
            let mut again = before.clone();
            best = best.min(least_time(1, || again.step(f_hat, x0)).1);
        }
    }
    let outcome = StepOutcome::classical(step.command, step.feasible, best);
    (outcome, step.limited)
}

/// One step of the MPC's solver; the observer sees the plan it returned.
fn mpc_step(
    solver: &mut dyn StepSolver,
    form: &Formulation,
    input: &StepInput,
    repeats: usize,
    observer: StepObserver,
) -> StepOutcome {
    let step: SolverStep = solver.step_repeated(input, repeats);
    let max_slack = solver.planned_slack(form, input);
    observer(
        form,
        input,
        solver.plan(),
        step.solve_time_us,
        step.iterations,
    );
    StepOutcome::mpc(step, max_slack)
}

/// The classical washout of a run, limited to the hard limits of the run's tuning (the
/// limiter reads the problem data's rows, which do not depend on the horizon: a horizon of
/// 2 is built).
pub fn classical_washout(cfg: &SimConfig) -> crate::classical::ClassicalWashout {
    let limiter = crate::solver::held_plan::limits_problem(&cfg.tuning);
    crate::classical::ClassicalWashout::new(&cfg.tuning, limiter, cfg.soft_tilt_rate())
}

fn at(r: &AxisReference, i: usize) -> (f64, f64, f64) {
    (r.f[i], r.a[i], r.g[i])
}
