//! The closed loop: the step along a drive on a plant (`simulate`), its per-step record
//! (`trace`) and what is measured from it (`metrics`).

pub mod metrics;
pub mod simulate;
pub mod trace;
