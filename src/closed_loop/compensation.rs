//! The state the MPC starts from on a platform with a known transport delay and lag: as
//! measured, or through a Smith predictor.
//!
//! The MPC's jerks act on the commanded chain (the setpoint generator, the MPC's own model).
//! The platform reaches that command a delay τ later and through its position loop
//! (ω_n, ζ), so its measured position and rate lag the command; fed to the MPC as the state,
//! they make it plan from where the platform was rather than from where its command is, and
//! the command then overshoots the tilt-rate threshold and the braking disc by the lag.
//!
//! The controller runs its model of both ([`PlatformModel`]): the commanded chain `x_c`,
//! driven by the jerks applied, and the platform's response to it, `ŷ` (the same delay and
//! second-order loop, per axis coordinate). A platform does not measure its accelerations,
//! so in either mode the MPC's acceleration is the commanded `a_c`.
//!
//! - [`Compensation::None`]: `x̂ = (y_p, y_v, a_c)`, the measurement as it is.
//! - [`Compensation::Smith`]: `x̂ = x_c + (y − ŷ)` in position and rate. With an exact
//!   platform model the correction `y − ŷ` is zero and the MPC plans from its command,
//!   whose limits it holds exactly; whatever the model misses (the kinematics'
//!   non-linearity, saturation, a disturbance) comes back through the measurement, as in a
//!   Smith predictor. The measured tilt rate is then the command's seen through the position
//!   loop: within the threshold times the loop's peak gain ([`PlatformLag::peak_gain`],
//!   1.031 at ζ = 0.8) plus what the model misses. The braking point would be so too; the
//!   MPC plans with the disc shrunk by that gain instead ([`Observed::disc_margin`]), so
//!   that the platform's braking point stays within the disc itself.

use super::config::Compensation;
use crate::actuator::ActuatorParams;
use crate::emulator::{EmulatorParams, EmulatorPlant};
use crate::plant::{AxisOutput, Plant};
use mca_runtime::{Chain, ChainState};
use std::collections::VecDeque;

/// What the controller knows of the platform's response to its command, per axis coordinate.
#[derive(Clone, Debug, PartialEq)]
pub struct PlatformLag {
    /// Transport delay τ, s.
    pub delay_s: f64,
    /// Natural frequency of the position loop, Hz.
    pub bandwidth_hz: f64,
    /// Damping ratio ζ of the position loop.
    pub damping: f64,
    /// Integration steps of the model per MPC sample (the platform's servo rate × dt).
    pub substeps: usize,
}

impl PlatformLag {
    /// The most the position loop can amplify a bounded command, `‖h‖₁` of its impulse
    /// response: `(1 + e)/(1 − e)` with the step overshoot `e = exp(−πζ/√(1 − ζ²))` for
    /// ζ < 1, 1 when it does not overshoot. A command held within a limit L reaches the
    /// platform within `‖h‖₁ L` (where the kinematics are linear).
    pub fn peak_gain(&self) -> f64 {
        if self.damping >= 1.0 {
            return 1.0;
        }
        let z = self.damping;
        let e = (-std::f64::consts::PI * z / (1.0 - z * z).sqrt()).exp();
        (1.0 + e) / (1.0 - e)
    }

    /// The response's delay at low frequency, s: the transport delay plus the position
    /// loop's group delay at DC, `τ + 2ζ/ω_n`.
    pub fn group_delay_s(&self) -> f64 {
        self.delay_s + 2.0 * self.damping / (2.0 * std::f64::consts::PI * self.bandwidth_hz)
    }

    /// The lag of actuators with parameters `p`, integrated `substeps` times per sample.
    pub fn of(p: &ActuatorParams, substeps: usize) -> Self {
        Self {
            delay_s: p.delay_s,
            bandwidth_hz: p.bandwidth_hz,
            damping: p.damping,
            substeps: substeps.max(1),
        }
    }
}

/// One coordinate (a translation or a tilt) of the controller's platform model.
#[derive(Clone, Debug)]
struct Coordinate {
    /// The command: the MPC model's chain.
    command: ChainState,
    /// Commanded positions in flight (the transport delay), oldest first.
    in_flight: VecDeque<f64>,
    /// The modelled platform position and rate.
    p: f64,
    v: f64,
}

impl Coordinate {
    fn at_rest(delay_steps: usize) -> Self {
        Self {
            command: ChainState::default(),
            in_flight: std::iter::repeat_n(0.0, delay_steps).collect(),
            p: 0.0,
            v: 0.0,
        }
    }

    /// One inner step of `h` s under jerk `j`: the command moves, and the platform follows
    /// the command of τ ago through its position loop (semi-implicit Euler, as a servo does).
    fn step(&mut self, inner: &Chain, j: f64, h: f64, w: f64, zeta: f64) {
        self.command = inner.step(self.command, j);
        self.in_flight.push_back(self.command.p);
        let target = self.in_flight.pop_front().unwrap_or(self.command.p);
        let acc = w * w * (target - self.p) - 2.0 * zeta * w * self.v;
        self.v += acc * h;
        self.p += self.v * h;
    }

    /// The MPC's state of this coordinate from its measured position and rate.
    fn state(&self, measured: &ChainState, compensation: Compensation) -> ChainState {
        match compensation {
            Compensation::None => ChainState {
                a: self.command.a,
                ..*measured
            },
            Compensation::Smith => ChainState {
                p: self.command.p + (measured.p - self.p),
                v: self.command.v + (measured.v - self.v),
                a: self.command.a,
            },
        }
    }
}

/// The controller's model of its command and of the platform's response to it.
#[derive(Clone, Debug)]
pub struct PlatformModel {
    inner: Chain,
    h: f64,
    w: f64,
    zeta: f64,
    substeps: usize,
    /// Per axis (longitudinal, lateral): translation, tilt.
    axes: [[Coordinate; 2]; 2],
}

impl PlatformModel {
    /// At rest at neutral, as the platform starts; `dt` is the MPC's sample time, s.
    pub fn new(lag: &PlatformLag, dt: f64) -> Self {
        let substeps = lag.substeps.max(1);
        let h = dt / substeps as f64;
        let delay_steps = (lag.delay_s / h).round().max(0.0) as usize;
        let c = || Coordinate::at_rest(delay_steps);
        Self {
            inner: Chain::new(h),
            h,
            w: 2.0 * std::f64::consts::PI * lag.bandwidth_hz,
            zeta: lag.damping,
            substeps,
            axes: [[c(), c()], [c(), c()]],
        }
    }

    /// The state the MPC plans from, `[s, v, a, θ, ω, α]` per axis, given the plant's
    /// measurement (its positions and rates; its accelerations are not used).
    pub fn state(&self, measured: &[AxisOutput; 2], compensation: Compensation) -> [[f64; 6]; 2] {
        std::array::from_fn(|ax| {
            let [trans, tilt] = &self.axes[ax];
            let t = trans.state(&measured[ax].trans, compensation);
            let r = tilt.state(&measured[ax].tilt, compensation);
            [t.p, t.v, t.a, r.p, r.v, r.a]
        })
    }

    /// Applies the jerks `[j, j_ang]` per axis for one sample, as the plant does.
    pub fn step(&mut self, u: [[f64; 2]; 2]) {
        for _ in 0..self.substeps {
            for (coords, jerks) in self.axes.iter_mut().zip(u) {
                for (c, j) in coords.iter_mut().zip(jerks) {
                    c.step(&self.inner, j, self.h, self.w, self.zeta);
                }
            }
        }
    }
}

/// A plant as its controller sees it: the plant's output (the achieved state, on which the
/// limits are judged), and the state the MPC is given, through the controller's model of the
/// plant where it lags.
#[derive(Clone, Debug)]
pub struct Observed<P> {
    /// The plant.
    pub plant: P,
    model: Option<PlatformModel>,
    compensation: Compensation,
    /// Samples by which the previewed references are led (the lag the Smith predictor
    /// leaves: the platform feels the command that much later).
    lead: usize,
    /// What the controller divides the braking disc's radius by to plan (see
    /// [`Self::disc_margin`]).
    disc_margin: f64,
}

impl<P: Plant> Observed<P> {
    /// A plant without lag (the model plant): its measurement is the MPC's state.
    pub fn as_measured(plant: P) -> Self {
        Self {
            plant,
            model: None,
            compensation: Compensation::None,
            lead: 0,
            disc_margin: 1.0,
        }
    }

    /// A plant that responds to its command with `lag`, seen through `compensation`; `dt`
    /// is the MPC's sample time, s.
    pub fn lagging(plant: P, lag: &PlatformLag, dt: f64, compensation: Compensation) -> Self {
        let (lead, disc_margin) = match compensation {
            Compensation::Smith => (
                (lag.group_delay_s() / dt).round().max(0.0) as usize,
                lag.peak_gain(),
            ),
            Compensation::None => (0, 1.0),
        };
        Self {
            plant,
            model: Some(PlatformModel::new(lag, dt)),
            compensation,
            lead,
            disc_margin,
        }
    }

    /// Samples by which a known preview is led so that what the plant feels, the command
    /// a group delay later, meets the reference: 0 unless the lag is compensated.
    pub fn lead_samples(&self) -> usize {
        self.lead
    }

    /// What the controller divides the braking disc's radius by to plan, ≥ 1. With the Smith
    /// predictor the MPC holds its limits on its command, and the platform follows the
    /// command through its position loop, which can amplify a bounded signal by its peak
    /// gain ‖h‖₁ ([`PlatformLag::peak_gain`]); the braking point is linear in the state, so
    /// a command whose braking point stays within R/‖h‖₁ gives a platform whose braking point
    /// stays within R (where the kinematics are linear). 1 without lag or compensation.
    pub fn disc_margin(&self) -> f64 {
        self.disc_margin
    }

    /// The plant's present output.
    pub fn output(&self) -> [AxisOutput; 2] {
        self.plant.output()
    }

    /// The state the MPC plans from, given the plant's output `out`.
    pub fn state(&self, out: &[AxisOutput; 2]) -> [[f64; 6]; 2] {
        match &self.model {
            Some(m) => m.state(out, self.compensation),
            None => [out[0].state(), out[1].state()],
        }
    }

    /// Applies the jerks `[j, j_ang]` per axis for one sample, to the plant and its model.
    pub fn step(&mut self, u: [[f64; 2]; 2]) {
        self.plant.step(u);
        if let Some(m) = self.model.as_mut() {
            m.step(u);
        }
    }
}

impl Observed<EmulatorPlant> {
    /// The hexapod emulator at rest, its delay and lag known to the controller (the
    /// actuators' data sheet), seen through `compensation`.
    pub fn emulator(params: EmulatorParams, dt: f64, compensation: Compensation) -> Self {
        let lag = PlatformLag::of(&params.actuator, params.substeps);
        Self::lagging(EmulatorPlant::new(params, dt), &lag, dt, compensation)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On the emulator, the controller's model of the platform matches what the platform
    /// does to within the kinematics' non-linearity, so the Smith correction is under 0.5 %
    /// of the lag it removes (in rate): the MPC sees its command, not the lagging measurement.
    #[test]
    fn the_prediction_is_the_command_to_within_what_the_model_misses() {
        let params = EmulatorParams::default();
        let dt = 0.01;
        let mut plant = EmulatorPlant::new(params.clone(), dt);
        let mut model = PlatformModel::new(&PlatformLag::of(&params.actuator, params.substeps), dt);
        let (mut worst_lag, mut worst_error) = ([0.0f64; 2], [0.0f64; 2]);
        for i in 0..300 {
            // A tilt and a translation driven by jerk pulses of both signs.
            let t = i as f64 * dt;
            let j = if (t % 1.0) < 0.5 { 0.4 } else { -0.4 };
            let u = [[j, 0.05 * j], [-j, -0.05 * j]];
            let out = plant.output();
            let x = model.state(&out, Compensation::Smith);
            for ax in 0..2 {
                let c = &model.axes[ax];
                for (k, (coord, meas)) in [(0, (&c[0], out[ax].trans)), (1, (&c[1], out[ax].tilt))]
                {
                    worst_lag[k] = worst_lag[k].max((coord.command.v - meas.v).abs());
                    worst_error[k] = worst_error[k].max((x[ax][3 * k + 1] - coord.command.v).abs());
                }
            }
            plant.step(u);
            model.step(u);
        }
        for k in 0..2 {
            assert!(worst_lag[k] > 0.0, "the platform lags its command");
            assert!(
                worst_error[k] < 5e-3 * worst_lag[k],
                "chain {k}: prediction off its command by {} against a lag of {}",
                worst_error[k],
                worst_lag[k]
            );
        }
    }
}
