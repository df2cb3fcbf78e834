//! The motion-platform emulator: a plant that is not the MPC's own model.
//!
//! Per MPC sample the commanded jerks drive a setpoint generator (the triple integrators of
//! the MPC's model, integrated exactly at the inner rate), whose pose (head point at
//! `(s_long, s_lat, 0)`, roll `θ_lat`, pitch `−θ_long`, no yaw) becomes six leg-length
//! commands through the inverse kinematics. The actuators ([`crate::actuator`]) follow them
//! with delay, lag and saturation; forward kinematics turns the achieved leg lengths back into
//! the achieved pose. The plant reports the achieved state of each axis (s, v, a, θ, ω, α:
//! finite differences of the achieved pose at the inner rate), on which the limits are
//! judged; the controller forms the MPC's state from its position and rate only
//! (a platform does not measure its accelerations, and double
//! differences through the servo make the state feedback unstable). The specific force felt
//! at the head comes from the achieved pose, `f = Rᵀ (p̈_head + g e_z)` in the platform frame
//! (its gravity part `Rᵀ g e_z` is the exact tilt component, cross-axis coupling included).
//! Pitch is negated so that a positive θ_long gives a positive longitudinal specific force,
//! as in the MPC's model.

use crate::actuator::{Actuator, ActuatorParams, Saturation};
use crate::hexapod::{rotation, Geometry, Hexapod, Pose};
use crate::plant::{AxisOutput, Plant};
use mca_runtime::{Chain, ChainState, GRAVITY};
use nalgebra::{Vector3, Vector6};
use std::collections::VecDeque;

/// Emulator settings.
#[derive(Clone, Debug, PartialEq)]
pub struct EmulatorParams {
    /// Mechanism.
    pub geometry: Geometry,
    /// Actuators.
    pub actuator: ActuatorParams,
    /// Inner integration steps per MPC sample. Default 10 (1 kHz at dt = 0.01 s).
    pub substeps: usize,
}

impl Default for EmulatorParams {
    fn default() -> Self {
        Self {
            geometry: Geometry::default(),
            actuator: ActuatorParams::default(),
            substeps: 10,
        }
    }
}

/// Largest use of each actuator limit over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ActuatorUse {
    /// max |l − l_neutral| / (stroke/2).
    pub stroke_fraction: f64,
    /// max |l̇|, m/s.
    pub max_velocity: f64,
    /// max |l̈|, m/s².
    pub max_acceleration: f64,
    /// Inner steps in which a limit engaged (clipping or an end stop).
    pub saturated_steps: usize,
    /// Forward-kinematics failures (the previous pose was kept).
    pub fk_failures: usize,
}

/// The emulator plant.
#[derive(Clone, Debug)]
pub struct EmulatorPlant {
    params: EmulatorParams,
    hexapod: Hexapod,
    h: f64,
    inner: Chain,
    /// Setpoint generators: per axis (translation, tilt).
    setpoint: [(ChainState, ChainState); 2],
    legs: [Actuator; 6],
    /// Leg commands in flight (transport delay).
    delay_line: VecDeque<Vector6<f64>>,
    /// Last three achieved poses (newest last), for velocities and accelerations.
    poses: [Pose; 3],
    usage: ActuatorUse,
}

impl EmulatorPlant {
    /// At rest in the neutral pose; `dt` is the MPC's sample time, s.
    pub fn new(params: EmulatorParams, dt: f64) -> Self {
        let hexapod = Hexapod::new(params.geometry.clone());
        let substeps = params.substeps.max(1);
        let h = dt / substeps as f64;
        let delay = (params.actuator.delay_s / h).round() as usize;
        let l0 = hexapod.neutral_length;
        let neutral = Vector6::repeat(l0);
        Self {
            hexapod,
            h,
            inner: Chain::new(h),
            setpoint: Default::default(),
            legs: [Actuator {
                l: l0,
                v: 0.0,
                a: 0.0,
            }; 6],
            delay_line: std::iter::repeat_n(neutral, delay).collect(),
            poses: [Pose::zeros(); 3],
            usage: ActuatorUse::default(),
            params: EmulatorParams { substeps, ..params },
        }
    }

    /// The mechanism.
    pub fn hexapod(&self) -> &Hexapod {
        &self.hexapod
    }

    /// How much of each actuator limit the run has used so far.
    pub fn usage(&self) -> ActuatorUse {
        self.usage
    }

    fn setpoint_pose(&self) -> Pose {
        let [(tl, rl), (tt, rt)] = self.setpoint;
        Pose::new(tl.p, tt.p, 0.0, rt.p, -rl.p, 0.0)
    }
}

impl Plant for EmulatorPlant {
    fn output(&self) -> [AxisOutput; 2] {
        let h = self.h;
        let [q2, q1, q0] = self.poses; // oldest .. newest
        let vel = (q0 - q1) / h;
        let acc = (q0 - 2.0 * q1 + q2) / (h * h);
        let r = rotation(q0[3], q0[4], q0[5]);
        let head_acc = Vector3::new(acc[0], acc[1], acc[2]);
        let gravity = r.transpose() * Vector3::new(0.0, 0.0, GRAVITY);
        let f = r.transpose() * head_acc + gravity;
        // Axis tilt: longitudinal = −pitch, lateral = roll.
        let coordinate = |i: usize, sign: f64| ChainState {
            p: sign * q0[i],
            v: sign * vel[i],
            a: sign * acc[i],
        };
        [
            AxisOutput {
                trans: coordinate(0, 1.0),
                tilt: coordinate(4, -1.0),
                f: f[0],
                g: gravity[0],
            },
            AxisOutput {
                trans: coordinate(1, 1.0),
                tilt: coordinate(3, 1.0),
                f: f[1],
                g: gravity[1],
            },
        ]
    }

    fn step(&mut self, u: [[f64; 2]; 2]) {
        let (l_min, l_max) = (self.hexapod.min_length(), self.hexapod.max_length());
        let half_stroke = 0.5 * self.params.geometry.stroke;
        for _ in 0..self.params.substeps {
            for ((trans, tilt), [j, j_ang]) in self.setpoint.iter_mut().zip(u) {
                *trans = self.inner.step(*trans, j);
                *tilt = self.inner.step(*tilt, j_ang);
            }
            self.delay_line
                .push_back(self.hexapod.leg_lengths(&self.setpoint_pose()));
            let cmd = self
                .delay_line
                .pop_front()
                .unwrap_or_else(|| Vector6::repeat(self.hexapod.neutral_length));
            let mut saturated = false;
            for (i, leg) in self.legs.iter_mut().enumerate() {
                let s: Saturation = leg.step(cmd[i], self.h, &self.params.actuator, l_min, l_max);
                saturated |= s.acceleration || s.velocity || s.stroke;
                let u = &mut self.usage;
                u.stroke_fraction = u
                    .stroke_fraction
                    .max((leg.l - self.hexapod.neutral_length).abs() / half_stroke);
                u.max_velocity = u.max_velocity.max(leg.v.abs());
                u.max_acceleration = u.max_acceleration.max(leg.a.abs());
            }
            self.usage.saturated_steps += saturated as usize;
            let lengths = Vector6::from_fn(|i, _| self.legs[i].l);
            let pose = match self.hexapod.pose(&lengths, &self.poses[2]) {
                Ok(p) => p,
                Err(_) => {
                    self.usage.fk_failures += 1;
                    self.poses[2]
                }
            };
            self.poses = [self.poses[1], self.poses[2], pose];
        }
    }
}
