//! The closed loop: what a run is asked to do (`config`), the step along a drive on a plant
//! (`simulate`), the state the MPC is given on a lagging plant (`compensation`), the record
//! of each step (`step_record`), written as `trace.csv` (`trace`), and what is measured from
//! it (`metrics`). Data flows one way: config and
//! step records into the metrics, all of them into the loop.

pub mod compensation;
pub mod config;
pub mod metrics;
pub mod simulate;
pub mod step_record;
pub mod trace;
