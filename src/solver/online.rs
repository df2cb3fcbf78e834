//! The generated solver as the application drives it: one object per (algorithm, horizon),
//! a [`StepSolver`] like the reference.
//!
//! The runtime solver is sized at compile time (`Solver<f64, N>`); this module hides N behind
//! a trait object so the simulation loop can pick a horizon at run time.

use super::{SolverStep, StepSolver};
use mca_codegen::{kkt::KktSettings, ProblemData};
use mca_codegen::{Formulation, StepInput};
use mca_runtime::problem::{Problem, Row, WithHorizon};
use mca_runtime::solver::{References, Settings, Solver};
use mca_runtime::table::Table;
use std::time::Instant;

/// The runtime solver of one horizon, with its reference buffer and plan buffer (both
/// allocated once, so a step allocates nothing).
struct FixedHorizon<const N: usize> {
    solver: Solver<'static, f64, N>,
    refs: Box<References<f64, N>>,
    plan: Vec<f64>,
}

impl<const N: usize> StepSolver for FixedHorizon<N> {
    fn step_repeated(&mut self, input: &StepInput, repeats: usize) -> SolverStep {
        for ax in 0..2 {
            let p = &input.preview[ax];
            let pick = |v: &Vec<f64>, k: usize| v.get(k).or(v.last()).copied().unwrap_or(0.0);
            for k in 0..N {
                self.refs.f[ax][k] = pick(&p.f, k);
                self.refs.a[ax][k] = pick(&p.a, k);
                self.refs.g[ax][k] = pick(&p.g, k);
            }
        }
        // Repeats run on copies of the state before the step (copied outside the timed region).
        let before = (repeats > 1).then(|| Box::new(self.solver.clone()));
        let started = Instant::now();
        let out = self.solver.step(&input.x0, &self.refs);
        let mut best = started.elapsed().as_secs_f64() * 1e6;
        if let Some(before) = before {
            for _ in 1..repeats {
                let mut again = before.clone();
                let started = Instant::now();
                let _ = again.step(&input.x0, &self.refs);
                best = best.min(started.elapsed().as_secs_f64() * 1e6);
            }
        }
        for (slot, v) in self.plan.iter_mut().zip(
            self.solver
                .inputs()
                .iter()
                .flat_map(|ax| ax.iter().flatten()),
        ) {
            *slot = *v;
        }
        SolverStep {
            command: out.command,
            status: out.status,
            iterations: out.stats.refine.solves + out.stats.admm_iterations,
            stats: Some(out.stats),
            solve_time_us: best,
        }
    }

    fn plan(&self) -> &[f64] {
        &self.plan
    }

    fn reset(&mut self) {
        self.solver.reset();
    }
}

/// A boxed solver of horizon `N` for `problem` and, if given, its explicit table (`None` if
/// the problem or the table does not fit horizon N). Never inlined: the workspace of one
/// horizon is built in this frame (hundreds of kB at N = 150), not in a caller's that
/// dispatches over many.
#[inline(never)]
pub fn boxed<const N: usize>(
    problem: Problem<'static, f64>,
    table: Option<Table<'static, f64>>,
    settings: Settings<f64>,
) -> Option<Box<dyn StepSolver>> {
    let mut solver = Solver::<f64, N>::new(problem, settings).ok()?;
    if let Some(table) = table {
        solver = solver.with_table(table).ok()?;
    }
    Some(Box::new(FixedHorizon {
        solver,
        refs: Box::default(),
        plan: vec![0.0; 2 * 2 * N],
    }))
}

/// The generated solver of `algorithm` at horizon `n` (with its table, if one is built), if
/// generated.
pub fn generated(
    algorithm: &str,
    n: usize,
    settings: Settings<f64>,
) -> Option<Box<dyn StepSolver>> {
    generated_planning(algorithm, n, settings, None)
}

/// [`generated`], planning with the braking disc's radius `disc_radius` (m) instead of the
/// generated one where given: the same QP with a tighter disc, as a controller plans that
/// must leave the platform room to overshoot its command.
pub fn generated_planning(
    algorithm: &str,
    n: usize,
    settings: Settings<f64>,
    disc_radius: Option<f64>,
) -> Option<Box<dyn StepSolver>> {
    let build = Build {
        settings,
        disc_radius,
    };
    crate::generated::with_horizon(algorithm, n, build).flatten()
}

/// The visitor that builds a boxed solver of a generated module's horizon.
struct Build {
    settings: Settings<f64>,
    disc_radius: Option<f64>,
}

impl WithHorizon<f64> for Build {
    type Output = Option<Box<dyn StepSolver>>;
    fn visit<const N: usize>(
        self,
        mut problem: Problem<'static, f64>,
        table: Option<Table<'static, f64>>,
    ) -> Self::Output {
        if let Some(r) = self.disc_radius {
            problem.rows[Row::SBrk as usize].bound = r;
        }
        boxed::<N>(problem, table, self.settings)
    }
}

/// Builds a solver for `problem` (horizon taken from it) and, if given, its explicit table,
/// if the horizon is one this build generates (the generated modules' horizons are the ones
/// instantiated, so any module of that horizon serves to name N).
pub fn for_problem(
    problem: Problem<'static, f64>,
    table: Option<Table<'static, f64>>,
    settings: Settings<f64>,
) -> Option<Box<dyn StepSolver>> {
    let (algorithm, n) = crate::generated::GENERATED
        .iter()
        .find(|(_, n)| *n == problem.n)?;
    let given = BuildGiven {
        problem,
        table,
        settings,
    };
    crate::generated::with_horizon(algorithm, *n, given).flatten()
}

/// The visitor that builds a boxed solver of a generated module's horizon for a problem of
/// the caller's (the module's own problem and table are not used).
struct BuildGiven {
    problem: Problem<'static, f64>,
    table: Option<Table<'static, f64>>,
    settings: Settings<f64>,
}

impl WithHorizon<f64> for BuildGiven {
    type Output = Option<Box<dyn StepSolver>>;
    fn visit<const N: usize>(
        self,
        _generated: Problem<'static, f64>,
        _table: Option<Table<'static, f64>>,
    ) -> Self::Output {
        boxed::<N>(self.problem, self.table, self.settings)
    }
}

/// Builds the problem data of `form` at run time, as the generator would, and leaks it to
/// `'static` (host-side tests and tools only; the application uses the generated statics).
pub fn hand_built(form: &Formulation) -> Option<Problem<'static, f64>> {
    let data: &'static ProblemData = Box::leak(Box::new(
        ProblemData::build(form, &KktSettings::default()).ok()?,
    ));
    Some(data.problem())
}
