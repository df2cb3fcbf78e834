//! Plants the closed loop runs on.
//!
//! [`ModelPlant`] is the MPC's own model integrated exactly (jerk held over each sample), with
//! the exact tilt part of the specific force, G = g·sin θ (the MPC linearises it to g·θ).
//! The hexapod emulator (`emulator`) adds a six-leg platform (`hexapod`) with actuator
//! dynamics (`actuator`).

pub mod actuator;
pub mod emulator;
pub mod hexapod;

use mca_runtime::{Chain, ChainState, GRAVITY};

/// A hard limit counts as exceeded on the achieved state beyond this (SI units: m, m/s,
/// m/s², rad, rad/s).
pub const VIOLATION_TOL: f64 = 1e-6;

/// What the plant reports of one axis: its state and the specific force felt.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AxisOutput {
    /// Translational chain: s (m), v (m/s), a (m/s²).
    pub trans: ChainState,
    /// Tilt chain: θ (rad), ω (rad/s), α (rad/s²).
    pub tilt: ChainState,
    /// Specific force f = a + G, m/s².
    pub f: f64,
    /// Tilt part G, m/s².
    pub g: f64,
}

impl AxisOutput {
    /// The axis state `[s, v, a, θ, ω, α]` as the MPC takes it.
    pub fn state(&self) -> [f64; 6] {
        [
            self.trans.p,
            self.trans.v,
            self.trans.a,
            self.tilt.p,
            self.tilt.v,
            self.tilt.a,
        ]
    }
}

/// A plant: takes jerk commands, reports its state.
pub trait Plant {
    /// The present output of both axes (longitudinal, lateral).
    fn output(&self) -> [AxisOutput; 2];
    /// Applies `[j, j_ang]` per axis for one sample.
    fn step(&mut self, u: [[f64; 2]; 2]);
}

/// The triple-integrator plant.
#[derive(Clone, Debug)]
pub struct ModelPlant {
    chain: Chain,
    axes: [(ChainState, ChainState); 2],
}

impl ModelPlant {
    /// At rest in the neutral position, with sample time `dt` (s).
    pub fn new(dt: f64) -> Self {
        Self {
            chain: Chain::new(dt),
            axes: Default::default(),
        }
    }
}

impl Plant for ModelPlant {
    fn output(&self) -> [AxisOutput; 2] {
        self.axes.map(|(trans, tilt)| {
            let g = GRAVITY * tilt.p.sin();
            AxisOutput {
                trans,
                tilt,
                f: trans.a + g,
                g,
            }
        })
    }

    fn step(&mut self, u: [[f64; 2]; 2]) {
        for ((trans, tilt), [j, j_ang]) in self.axes.iter_mut().zip(u) {
            *trans = self.chain.step(*trans, j);
            *tilt = self.chain.step(*tilt, j_ang);
        }
    }
}
