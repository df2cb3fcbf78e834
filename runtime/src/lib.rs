//! Online side of `mca`: what runs on the motion platform's real-time computer.
//!
//! `#![no_std]`, no heap. This crate holds the platform model every other part shares
//! (the exact zero-order-hold discretisation of the paper's triple integrator) and the
//! status every solver step reports. The generated solvers build on it.
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod model;
pub mod status;

pub use model::{Chain, ChainState, GRAVITY};
pub use status::StepStatus;
