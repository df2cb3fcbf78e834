//! Online side of `mca`: what runs on the motion platform's real-time computer.
//!
//! `#![no_std]`, no heap, generic over the float type ([`Real`]: `f64` on a host, `f32` on a
//! Cortex-M). It holds the platform model every other part shares (the exact zero-order-hold
//! discretisation of the paper's triple integrator), the data layout of a generated problem
//! ([`problem::Problem`], filled in by `mca-codegen` and emitted as a `static`), and the online
//! solver ([`admm::Admm`]) with its status.
//!
//! The solver is one mode behind [`admm::Admm::step`]: ADMM, with a [`polish`] that solves the
//! problem exactly on the limits ADMM finds binding (f64). A warm start from an explicit table
//! is a further mode that reads the same [`problem::Problem`].
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

#[cfg(test)]
extern crate std;

pub mod admm;
pub mod demo;
pub mod model;
#[cfg(feature = "polish")]
pub mod polish;
pub mod predict;
pub mod problem;
pub mod real;
pub mod riccati;
pub mod solver;
pub mod status;

pub use admm::{Admm, References, Settings, StepOutput};
pub use model::{Chain, ChainState, GRAVITY};
pub use problem::Problem;
pub use real::Real;
pub use status::StepStatus;
