//! `mca`: model predictive motion cueing for driving-simulator motion platforms.
//!
//! The application side: scenarios and drive files, the frequency split of the references,
//! scaling recommendation, plants, closed-loop simulation with the reference (Clarabel) solver,
//! metrics and the output files of DESIGN.md. The formulation lives in [`mca_codegen`], the
//! online model and step status in [`mca_runtime`].
#![warn(missing_docs)]

// The folders by role, in the order data flows: drive → references → step → plant →
// closed loop (trace, metrics) → perception → study; `live` runs the same step on a socket.
pub mod classical;
pub mod closed_loop;
pub mod drive;
pub mod live;
pub mod perception;
pub mod plant;
pub mod reference;
pub mod scenario;
pub mod solver;
pub mod study;

// The modules' paths from before the folders, kept for the tools and scripts that name them.
pub use closed_loop::{metrics, simulate, trace};
pub use perception::vestibular;
pub use plant::{actuator, emulator, hexapod};
pub use reference::{preview, scale, spectrum, split};
pub use solver::{online, reference_solver};
pub use study::{bench, export, report};

pub use mca_codegen::filter;
pub use mca_codegen::{Algorithm, Formulation, Tuning};

/// What `build.rs` generated from the tuning file: the horizon list and, per horizon and
/// algorithm, a solver module (`n40_fs`, …) with its data as statics.
pub mod generated {
    include!(concat!(env!("OUT_DIR"), "/horizons.rs"));
    include!(concat!(env!("OUT_DIR"), "/solvers.rs"));
}
