//! The generated solver as the application drives it: one object per (algorithm, horizon),
//! fed the same [`StepInput`] as the reference path.
//!
//! The runtime solver is sized at compile time (`Admm<f64, N>`); this module hides N behind a
//! trait object so the simulation loop can pick a horizon at run time.

use mca_codegen::kkt::{KktSettings, ProblemData};
use mca_codegen::{Formulation, StepInput};
use mca_runtime::admm::{Admm, References, Settings};
use mca_runtime::problem::Problem;
use mca_runtime::StepStatus;

/// One step of the online solver, in the application's terms.
#[derive(Clone, Debug, PartialEq)]
pub struct OnlineStep {
    /// The command per axis `[j, j_ang]`.
    pub command: [[f64; 2]; 2],
    /// The whole plan in the condensed variable order of [`Formulation`] (inputs only).
    pub plan: Vec<f64>,
    /// Status.
    pub status: StepStatus,
    /// Iterations.
    pub iterations: u32,
    /// Whether the step's solution is the polished one.
    pub polished: bool,
}

/// A horizon-erased online solver.
pub trait OnlineSolver: Send {
    /// Solves one step.
    fn step(&mut self, input: &StepInput) -> OnlineStep;
    /// Forgets the warm start.
    fn reset(&mut self);
}

struct Sized<const N: usize> {
    admm: Admm<'static, f64, N>,
    refs: Box<References<f64, N>>,
}

impl<const N: usize> OnlineSolver for Sized<N> {
    fn step(&mut self, input: &StepInput) -> OnlineStep {
        for ax in 0..2 {
            let p = &input.preview[ax];
            let pick = |v: &Vec<f64>, k: usize| v.get(k).or(v.last()).copied().unwrap_or(0.0);
            for k in 0..N {
                self.refs.f[ax][k] = pick(&p.f, k);
                self.refs.a[ax][k] = pick(&p.a, k);
                self.refs.g[ax][k] = pick(&p.g, k);
            }
        }
        let out = self.admm.step(&input.x0, &self.refs);
        let plan = self
            .admm
            .plan()
            .iter()
            .flat_map(|ax| ax.iter().flatten().copied())
            .collect();
        OnlineStep {
            command: out.command,
            plan,
            status: out.status,
            iterations: out.iterations,
            polished: out.polished,
        }
    }

    fn reset(&mut self) {
        self.admm.reset();
    }
}

/// A boxed solver of horizon `N` for `problem` (`None` if the problem is not of horizon N).
pub fn boxed<const N: usize>(
    problem: Problem<'static, f64>,
    settings: Settings<f64>,
) -> Option<Box<dyn OnlineSolver>> {
    let admm = Admm::<f64, N>::new(problem, settings).ok()?;
    Some(Box::new(Sized {
        admm,
        refs: Box::default(),
    }))
}

/// Builds a solver for `problem` (horizon taken from it), if the horizon is one this build
/// instantiates.
pub fn for_problem(
    problem: Problem<'static, f64>,
    settings: Settings<f64>,
) -> Option<Box<dyn OnlineSolver>> {
    macro_rules! horizons {
        ($($n:literal),*) => {
            match problem.n {
                $($n => boxed::<$n>(problem, settings),)*
                _ => None,
            }
        };
    }
    horizons!(5, 10, 20, 25, 30, 35, 40, 50, 60, 80, 100, 120, 150, 200)
}

/// Builds the problem data of `form` at run time, as the generator would, and leaks it to
/// `'static` (host-side tests and tools only; the application uses the generated statics).
pub fn hand_built(form: &Formulation) -> Option<Problem<'static, f64>> {
    let data: &'static ProblemData = Box::leak(Box::new(
        ProblemData::build(form, &KktSettings::default()).ok()?,
    ));
    Some(data.problem())
}
