//! Offline side of `mca`: the motion cueing MPC of Jain et al. (arXiv 2309.01689),
//! formulated once for a tuning, algorithm and horizon.
//!
//! - [`tuning`]: the tuning file, every parameter with the paper's default.
//! - [`model`]: the per-axis triple-integrator model and its quantities.
//! - [`condense`]: prediction matrices (quantities as affine maps of x₀ and the inputs).
//! - [`washout`]: the adaptive washout weights.
//! - [`filter`]: the Butterworth low-pass and the complementary split of the references.
//! - [`braking`]: the braking constraints.
//! - [`formulation`]: the step's QP/SOCP in condensed and sparse form.
//! - [`qp`]: the solver-neutral QP type.
//! - [`emit`]: the generated solver modules as formatted Rust source.
//! - [`device`]: f32 source for a device crate at chosen horizons.
//! - [`data`]: the data of one generated problem (what the emitter writes).
//! - [`kkt`]: ADMM's parameters and its offline KKT factorizations.
//! - [`table`]: explicit tables as files, their header and staleness; their construction.
//! - [`training`]: the generated drives the tables are trained on, solved exactly.
#![warn(missing_docs)]

pub mod braking;
pub mod condense;
pub mod data;
pub mod device;
pub mod emit;
pub mod filter;
pub mod formulation;
pub mod kkt;
pub mod model;
pub mod qp;
pub mod table;
pub mod training;
pub mod tuning;
pub mod washout;

pub use data::ProblemData;
pub use formulation::{Algorithm, AxisPreview, Formulation, StepInput};
pub use qp::ConeQp;
pub use tuning::{Tuning, TuningError};
