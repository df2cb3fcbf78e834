//! The step solvers behind one trait (`online::OnlineSolver`): the Clarabel reference
//! (`reference_solver`) and the generated solver (`online`).

pub mod online;
pub mod reference_solver;
