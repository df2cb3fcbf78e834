//! Actuator model of the emulator: one electric linear actuator per leg.
//!
//! Each leg's length follows its commanded length through a transport delay τ and a
//! second-order position loop of natural frequency ω_n and damping ζ,
//! `l̈ = ω_n² (l_cmd(t − τ) − l) − 2 ζ ω_n l̇`, whose acceleration, velocity and position are
//! saturated at the actuator's limits (the position at the stroke's end stops, where the
//! velocity is zeroed). Integrated by semi-implicit Euler at the emulator's inner rate.

/// Actuator parameters. Defaults: a 12 Hz, ζ = 0.8 position loop behind a 5 ms transport
/// delay, ±1 m/s and ±20 m/s² (typical of electric driving-simulator actuators).
#[derive(Clone, Debug, PartialEq)]
pub struct ActuatorParams {
    /// Bandwidth (natural frequency) of the position loop, Hz. Default 12.
    pub bandwidth_hz: f64,
    /// Damping ratio ζ. Default 0.8.
    pub damping: f64,
    /// Transport delay τ, s. Default 0.005.
    pub delay_s: f64,
    /// Velocity limit, m/s. Default 1.0.
    pub max_velocity: f64,
    /// Acceleration limit, m/s². Default 20.
    pub max_acceleration: f64,
}

impl Default for ActuatorParams {
    fn default() -> Self {
        Self {
            bandwidth_hz: 12.0,
            damping: 0.8,
            delay_s: 0.005,
            max_velocity: 1.0,
            max_acceleration: 20.0,
        }
    }
}

/// One actuator's state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Actuator {
    /// Length, m.
    pub l: f64,
    /// Velocity, m/s.
    pub v: f64,
    /// Acceleration over the last step, m/s².
    pub a: f64,
}

/// Which limits engaged in a step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Saturation {
    /// The acceleration was clipped.
    pub acceleration: bool,
    /// The velocity was clipped.
    pub velocity: bool,
    /// An end stop was hit.
    pub stroke: bool,
}

impl Actuator {
    /// Advances by `h` seconds towards `cmd` (already delayed); the length stays in
    /// `[l_min, l_max]`, the velocity and acceleration within the limits.
    pub fn step(
        &mut self,
        cmd: f64,
        h: f64,
        p: &ActuatorParams,
        l_min: f64,
        l_max: f64,
    ) -> Saturation {
        let w = 2.0 * std::f64::consts::PI * p.bandwidth_hz;
        let want = w * w * (cmd - self.l) - 2.0 * p.damping * w * self.v;
        let mut sat = Saturation::default();
        let acc = want.clamp(-p.max_acceleration, p.max_acceleration);
        sat.acceleration = acc != want;
        let v_free = self.v + acc * h;
        let mut v = v_free.clamp(-p.max_velocity, p.max_velocity);
        sat.velocity = v != v_free;
        let mut l = self.l + v * h;
        if l < l_min || l > l_max {
            l = l.clamp(l_min, l_max);
            v = 0.0;
            sat.stroke = true;
        }
        self.a = (v - self.v) / h;
        self.l = l;
        self.v = v;
        sat
    }
}
