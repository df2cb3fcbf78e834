//! Online side of `mca`: what runs on the motion platform's real-time computer.
//!
//! `#![no_std]`, no heap, generic over the float type ([`Real`]: `f64` on a host, `f32` on a
//! Cortex-M). It holds the platform model every other part shares (the exact zero-order-hold
//! discretisation of the paper's triple integrator), the data layout of a generated problem
//! ([`Problem`], filled in by `mca-codegen` and emitted as a `static`), the explicit
//! table of optimal working sets ([`Table`], likewise), and the online solver
//! ([`Solver`]): candidates from the shifted previous step and the table, an exact
//! active-set refinement on the Riccati structure in f32 or f64, ADMM as the fallback, a work
//! budget, and a status on every step.
//!
//! # What an embedding uses
//!
//! The crate root re-exports it: [`Solver`] with its [`Settings`] ([`Mode`], [`TableUse`],
//! [`AdmmSettings`], [`KktTolerances`]), the step's [`References`] and [`StepOutput`]
//! ([`StepStatus`], [`StepStats`], [`Path`]), the generated data's [`Problem`] and
//! [`Table`] (and [`WithHorizon`], to pick a generated horizon at run time), and the state's
//! layout ([`AXES`], [`NX`], [`NU`]). The modules below hold the solver's parts for the
//! tests and the study tools; they are not needed to embed it.
//!
//! # Example
//!
//! A solver for a problem the generator builds (here at run time, N = 10, frequency
//! splitting; a build script emits the same data as `static`s), stepped once at rest:
//!
//! ```
//! use mca_codegen::{kkt::KktSettings, ProblemData};
//! use mca_codegen::{Algorithm, Formulation, Tuning};
//! use mca_runtime::{References, Settings, Solver, StepStatus, AXES, NX};
//!
//! let form = Formulation::new(&Tuning::default(), Algorithm::FrequencySplitting, 10);
//! let data = ProblemData::build(&form, &KktSettings::default()).expect("problem data");
//! let mut solver = Solver::<f64, 10>::new(data.problem(), Settings::default())?;
//! // The platform at rest and no cue over the horizon: the optimum is to stay.
//! let state = [[0.0; NX]; AXES];
//! let refs = References::<f64, 10>::default();
//! let out = solver.step(&state, &refs);
//! assert_eq!(out.status, StepStatus::Solved);
//! assert_eq!(out.command, [[0.0; 2]; AXES]);
//! // A sustained 1 m/s² on the longitudinal axis: the plan starts to move and tilt.
//! let refs = References {
//!     f: [[1.0; 10], [0.0; 10]],
//!     ..References::default()
//! };
//! let out = solver.step(&state, &refs);
//! assert_eq!(out.status, StepStatus::Solved);
//! assert!(out.command[0][0] != 0.0 || out.command[0][1] != 0.0);
//! # Ok::<(), mca_runtime::problem::ProblemError>(())
//! ```
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

#[cfg(test)]
extern crate std;

pub mod demo;
pub mod model;
pub mod predict;
pub mod problem;
pub mod real;
pub mod riccati;
pub mod solver;
pub mod status;
pub mod table;

pub use model::{Chain, ChainState, GRAVITY};
pub use problem::{Problem, ProblemError, WithHorizon, AXES, NU, NX};
pub use real::Real;
pub use solver::admm::AdmmSettings;
pub use solver::kkt::KktTolerances;
pub use solver::{Mode, Path, References, Settings, Solver, StepOutput, StepStats, TableUse};
pub use status::StepStatus;
pub use table::Table;
