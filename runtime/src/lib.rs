//! Online side of `mca`: what runs on the motion platform's real-time computer.
//!
//! `#![no_std]`, no heap, generic over the float type ([`Real`]: `f64` on a host, `f32` on a
//! Cortex-M). It holds the platform model every other part shares (the exact zero-order-hold
//! discretisation of the paper's triple integrator), the data layout of a generated problem
//! ([`problem::Problem`], filled in by `mca-codegen` and emitted as a `static`), the explicit
//! table of optimal working sets ([`table::Table`], likewise), and the online solver
//! ([`solver::Solver`]): candidates from the shifted previous step and the table, an exact
//! active-set refinement on the Riccati structure in f32 or f64, ADMM as the fallback, a work
//! budget, and a status on every step.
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
pub use problem::Problem;
pub use real::Real;
pub use solver::{Mode, References, Settings, Solver, StepOutput, StepStats, TableUse};
pub use status::StepStatus;
