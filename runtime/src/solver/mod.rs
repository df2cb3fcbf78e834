//! The online solver.
pub mod dense;
pub mod equality_lq;
