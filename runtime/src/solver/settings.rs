//! The step's settings: how a step is solved, when the explicit table is consulted, the
//! tolerances, caps and work budget, each with its documented default.

use super::admm::AdmmSettings;
use super::equality_lq::Tolerances;
use super::kkt::KktTolerances;
use crate::real::Real;

/// How a step is solved.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Mode {
    /// Candidates (shifted, table), exact refinement, ADMM as the fallback.
    #[default]
    Hybrid,
    /// ADMM from its own shifted iterate (no candidates); its working set refined exactly at
    /// iterations 1, 2, 4, …, 32 and at convergence where [`Settings::refine_admm`].
    Admm,
}

impl Mode {
    /// A short lower-case name.
    pub const fn as_str(self) -> &'static str {
        match self {
            Mode::Hybrid => "hybrid",
            Mode::Admm => "admm",
        }
    }
}

/// When the hybrid consults the explicit table for a candidate.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TableUse {
    /// Never. The default: on the paper's scenarios and the held-out drives the table's
    /// candidate costs more solves than it saves, on cold steps as on warm ones (README).
    #[default]
    Never,
    /// On cold steps (no previous plan: the first step, after a reset or a fault).
    ColdSteps,
    /// On cold steps and on warm ones whose shifted working set is not optimal.
    Always,
}

impl TableUse {
    /// A short lower-case name.
    pub const fn as_str(self) -> &'static str {
        match self {
            TableUse::Never => "never",
            TableUse::ColdSteps => "cold",
            TableUse::Always => "always",
        }
    }
}

/// Settings of the step, with documented defaults ([`Settings::default`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings<T> {
    /// How a step is solved. Default [`Mode::Hybrid`].
    pub mode: Mode,
    /// Tolerances of the KKT check. Default [`KktTolerances::for_precision`].
    pub kkt: KktTolerances<T>,
    /// Tolerances of the stage-wise elimination. Default [`Tolerances::for_precision`].
    pub elimination: Tolerances<T>,
    /// Plan solves of one refinement at most (primal-dual, then dual steps). Default 40.
    pub rounds: u32,
    /// Work budget per step, in units of [`budget`](super::budget). Default `u32::MAX` (none).
    pub work_budget: u32,
    /// Tilt-rate bound soft (`w_δ` penalty on the excess) instead of hard. Default false.
    pub soft_tilt_rate: bool,
    /// ADMM's settings (fallback and modes). Default [`AdmmSettings::default`].
    pub admm: AdmmSettings<T>,
    /// Refine ADMM's working set exactly (at its iterations 1, 2, 4, …, 32 and at its
    /// convergence): in the hybrid's fallback and in [`Mode::Admm`]. Default true; with false
    /// and [`Mode::Admm`], ADMM alone.
    pub refine_admm: bool,
    /// When the explicit table (if given) is consulted. Default [`TableUse::Never`].
    pub table: TableUse,
}

impl<T: Real> Default for Settings<T> {
    fn default() -> Self {
        Self {
            mode: Mode::Hybrid,
            kkt: KktTolerances::for_precision(),
            elimination: Tolerances::for_precision(),
            rounds: 40,
            work_budget: u32::MAX,
            soft_tilt_rate: false,
            admm: AdmmSettings::default(),
            refine_admm: true,
            table: TableUse::Never,
        }
    }
}
