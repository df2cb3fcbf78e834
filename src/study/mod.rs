//! The study: the paper's report with its figures (`report`), the solver benchmark
//! (`bench`) and the QP export for outside solvers (`export`).

pub mod bench;
pub mod classical_tuning;
pub mod export;
pub mod report;
