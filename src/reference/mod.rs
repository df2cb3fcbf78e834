//! The references the MPC tracks, from a drive: the complementary split into â and Ĝ
//! (`split`), the scale (`scale`), operation without a known drive (`preview`) and the
//! cut-off chosen by power spectrum (`spectrum`).

pub mod preview;
pub mod scale;
pub mod spectrum;
pub mod split;
