//! What a closed-loop run is asked to do: the cueing algorithm, solver, plant, scale, preview
//! and timing repeats ([`SimConfig`]).

use crate::preview::Preview;
use mca_codegen::tuning::SoftMode;
use mca_codegen::{Algorithm, Tuning};

/// Which solver runs the steps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolverKind {
    /// The generated horizon-specific solver.
    Generated,
    /// Clarabel on every step.
    Reference,
}

impl SolverKind {
    /// CLI name.
    pub const fn as_str(self) -> &'static str {
        match self {
            SolverKind::Generated => "generated",
            SolverKind::Reference => "reference",
        }
    }
}

/// Which plant the loop runs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlantKind {
    /// The MPC's own triple-integrator model (with exact g·sin θ).
    Model,
    /// The hexapod emulator.
    Emulator,
}

impl PlantKind {
    /// CLI name.
    pub const fn as_str(self) -> &'static str {
        match self {
            PlantKind::Model => "model",
            PlantKind::Emulator => "emulator",
        }
    }
}

/// How the MPC's state is formed from the plant's measurement.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Compensation {
    /// A plant with a known delay and lag (the emulator) is seen through a Smith predictor
    /// (`compensation`): the MPC plans from its command corrected by what the platform
    /// model misses. The model plant has no lag and is seen as measured.
    #[default]
    Smith,
    /// The measured position and rate and the commanded acceleration, as they are.
    None,
}

impl Compensation {
    /// CLI and `summary.json` name.
    pub const fn as_str(self) -> &'static str {
        match self {
            Compensation::Smith => "smith",
            Compensation::None => "none",
        }
    }
}

/// Which motion cueing algorithm drives the platform.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Cueing {
    /// The MPC (`SimConfig::algorithm` says which formulation, `solver` which solver).
    #[default]
    Mpc,
    /// The classical washout filter (`crate::classical`), the tuning's `[classical]`.
    Classical,
}

/// Everything a closed-loop run needs besides the drive.
#[derive(Clone, Debug)]
pub struct SimConfig {
    /// Tuning.
    pub tuning: Tuning,
    /// The MPC, or the classical washout.
    pub cueing: Cueing,
    /// Algorithm.
    pub algorithm: Algorithm,
    /// Horizon N, steps.
    pub horizon: usize,
    /// Solver.
    pub solver: SolverKind,
    /// Plant.
    pub plant: PlantKind,
    /// Scaling factor k; `None` takes the tuning's, else the scenario's default.
    pub scale: Option<f64>,
    /// Stop after this many steps (the whole drive when `None`).
    pub max_steps: Option<usize>,
    /// Soft tilt-rate bound: `Some` overrides the tuning's `soft_tilt_rate.mode`.
    pub soft_tilt_rate: Option<bool>,
    /// Whether the drive is known in advance ([`Preview::Known`], the paper's setting) or
    /// not ([`Preview::None`]: causal split, hold predictor, and the running scale unless
    /// `scale` is given).
    pub preview: Preview,
    /// Each step solved this many times from the same state; its time is the least
    /// (DESIGN.md's timing repeats). 1 by default.
    pub timing_repeats: usize,
    /// The state the MPC is given on a lagging plant. [`Compensation::Smith`] by default.
    pub compensation: Compensation,
}

impl SimConfig {
    /// A run of `algorithm` at horizon N on the reference path and the model plant, with the
    /// paper's tuning and the scenario's scale, over the whole drive.
    pub fn reference(algorithm: Algorithm, horizon: usize) -> Self {
        Self {
            tuning: Tuning::default(),
            cueing: Cueing::Mpc,
            algorithm,
            horizon,
            solver: SolverKind::Reference,
            plant: PlantKind::Model,
            scale: None,
            max_steps: None,
            soft_tilt_rate: None,
            preview: Preview::Known,
            timing_repeats: 1,
            compensation: Compensation::default(),
        }
    }

    /// The compensation in `summary.json`: what this run's plant is seen through (`none` on
    /// the model plant, which has no lag).
    pub fn compensation_name(&self) -> &'static str {
        match self.plant {
            PlantKind::Model => Compensation::None.as_str(),
            PlantKind::Emulator => self.compensation.as_str(),
        }
    }

    /// The algorithm's name in `summary.json`: `fs`, `benchmark` or `classical`.
    pub fn algorithm_name(&self) -> &'static str {
        match self.cueing {
            Cueing::Mpc => self.algorithm.as_str(),
            Cueing::Classical => "classical",
        }
    }

    /// The solver's name in `summary.json` (`none` for the classical washout).
    pub fn solver_name(&self) -> &'static str {
        match self.cueing {
            Cueing::Mpc => self.solver.as_str(),
            Cueing::Classical => "none",
        }
    }

    /// Whether the tilt-rate bound is soft in this run: the override, else the tuning's mode
    /// (`auto`: soft exactly when the plant is the emulator).
    pub fn soft_tilt_rate(&self) -> bool {
        self.soft_tilt_rate
            .unwrap_or(match self.tuning.soft_tilt_rate.mode {
                SoftMode::On => true,
                SoftMode::Off => false,
                SoftMode::Auto => self.plant == PlantKind::Emulator,
            })
    }
}
