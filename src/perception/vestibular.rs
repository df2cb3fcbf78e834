//! Perceived motion: a model of the vestibular organs, and the perceived-motion metrics of a
//! run.
//!
//! The model is the one of Telban and Cardullo, *Motion Cueing Algorithm Development:
//! Human-Centered Linear and Nonlinear Approaches* (NASA CR-2005-213747, 2005), section 3,
//! widely used to judge motion cueing:
//!
//! - **otolith** (specific force f → perceived specific force f̃), per axis:
//!   `H_oto(s) = K (τ_a s + 1) / ((τ_L s + 1)(τ_s s + 1))` with K = 0.4, τ_a = 13.2 s,
//!   τ_L = 5.33 s, τ_s = 0.66 s;
//! - **semicircular canal** (angular velocity ω → perceived angular velocity ω̃), per axis:
//!   `H_scc(s) = τ_a τ_L s² / ((τ_a s + 1)(τ_L s + 1)(τ_s s + 1))` with τ_L = 5.73 s,
//!   τ_s = 0.005 s and the adaptation τ_a = 80 s.
//!
//! Both are discretised with the bilinear (Tustin) transform at the run's sample time and start
//! from rest (an adapted observer). The thresholds of the false-cue measures are the paper's
//! 3 °/s for rotation and 0.17 m/s² for specific force (Reid and Nahon, UTIAS report 296, 1985).
//!
//! What the metrics compare: the vehicle side is the scaled reference f̂ = k·a_veh (what the
//! MCA is asked to render; comparing with the unscaled a_veh only adds the factor k), and the
//! vehicle does not pitch or roll (the drives carry no rotation), so every rotation the
//! simulator's driver perceives is a false cue.

use serde::Serialize;

/// A continuous-time transfer function `num(s) / den(s)`, coefficients from the highest power
/// down (both of the same length; pad `num` with leading zeros).
#[derive(Clone, Debug, PartialEq)]
pub struct TransferFunction {
    /// Numerator coefficients.
    pub num: Vec<f64>,
    /// Denominator coefficients (the leading one non-zero).
    pub den: Vec<f64>,
}

/// Otolith parameters (Telban and Cardullo 2005).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Otolith {
    /// Gain K (perceived per actual specific force at mid frequencies).
    pub k: f64,
    /// Lead time constant τ_a, s.
    pub tau_a: f64,
    /// Long time constant τ_L, s.
    pub tau_l: f64,
    /// Short time constant τ_s, s.
    pub tau_s: f64,
}

impl Default for Otolith {
    fn default() -> Self {
        Self {
            k: 0.4,
            tau_a: 13.2,
            tau_l: 5.33,
            tau_s: 0.66,
        }
    }
}

impl Otolith {
    /// `K (τ_a s + 1) / ((τ_L s + 1)(τ_s s + 1))`.
    pub fn transfer_function(&self) -> TransferFunction {
        TransferFunction {
            num: vec![0.0, self.k * self.tau_a, self.k],
            den: vec![self.tau_l * self.tau_s, self.tau_l + self.tau_s, 1.0],
        }
    }
}

/// Semicircular-canal parameters (Telban and Cardullo 2005).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SemicircularCanal {
    /// Long time constant τ_L, s.
    pub tau_l: f64,
    /// Short time constant τ_s, s.
    pub tau_s: f64,
    /// Adaptation time constant τ_a, s.
    pub tau_a: f64,
}

impl Default for SemicircularCanal {
    fn default() -> Self {
        Self {
            tau_l: 5.73,
            tau_s: 0.005,
            tau_a: 80.0,
        }
    }
}

impl SemicircularCanal {
    /// `τ_a τ_L s² / ((τ_a s + 1)(τ_L s + 1)(τ_s s + 1))`.
    pub fn transfer_function(&self) -> TransferFunction {
        let (a, l, s) = (self.tau_a, self.tau_l, self.tau_s);
        TransferFunction {
            num: vec![0.0, a * l, 0.0, 0.0],
            den: vec![a * l * s, a * l + a * s + l * s, a + l + s, 1.0],
        }
    }
}

/// A discrete filter `y[k] = Σ b_i x[k−i] − Σ_{i≥1} a_i y[k−i]`, a₀ = 1.
#[derive(Clone, Debug, PartialEq)]
pub struct Discrete {
    /// Numerator in z⁻¹.
    pub b: Vec<f64>,
    /// Denominator in z⁻¹ (`a[0] = 1`).
    pub a: Vec<f64>,
}

/// Polynomial product (coefficients in ascending powers of z⁻¹).
fn poly_mul(p: &[f64], q: &[f64]) -> Vec<f64> {
    let mut r = vec![0.0; p.len() + q.len() - 1];
    for (i, x) in p.iter().enumerate() {
        for (j, y) in q.iter().enumerate() {
            r[i + j] += x * y;
        }
    }
    r
}

impl TransferFunction {
    /// The bilinear (Tustin) discretisation at sample time `dt`:
    /// `s = (2/dt)(1 − z⁻¹)/(1 + z⁻¹)`, both polynomials multiplied by `(1 + z⁻¹)ⁿ`.
    pub fn tustin(&self, dt: f64) -> Discrete {
        let n = self.den.len() - 1;
        let c = 2.0 / dt;
        let map = |coeffs: &[f64]| {
            let mut out = vec![0.0; n + 1];
            for (idx, &coef) in coeffs.iter().enumerate() {
                let power = n - idx; // of s
                let mut term = vec![coef * c.powi(power as i32)];
                for _ in 0..power {
                    term = poly_mul(&term, &[1.0, -1.0]);
                }
                for _ in 0..n - power {
                    term = poly_mul(&term, &[1.0, 1.0]);
                }
                for (o, t) in out.iter_mut().zip(&term) {
                    *o += t;
                }
            }
            out
        };
        let (b, a) = (map(&self.num), map(&self.den));
        let a0 = a[0];
        Discrete {
            b: b.iter().map(|v| v / a0).collect(),
            a: a.iter().map(|v| v / a0).collect(),
        }
    }

    /// The gain at s = 0.
    pub fn dc_gain(&self) -> f64 {
        self.num[self.num.len() - 1] / self.den[self.den.len() - 1]
    }
}

impl Discrete {
    /// Filters `x` from rest.
    pub fn apply(&self, x: &[f64]) -> Vec<f64> {
        let mut y = Vec::with_capacity(x.len());
        for k in 0..x.len() {
            let mut acc = 0.0;
            for (i, b) in self.b.iter().enumerate() {
                if let Some(xi) = k.checked_sub(i).map(|j| x[j]) {
                    acc += b * xi;
                }
            }
            for (i, a) in self.a.iter().enumerate().skip(1) {
                if let Some(yi) = k.checked_sub(i).map(|j| y[j]) {
                    acc -= a * yi;
                }
            }
            y.push(acc);
        }
        y
    }
}

/// Perceived-motion metrics of a run, per axis `[long, lat]` where two.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Perceived {
    /// RMSE of perceived specific force, simulator vs vehicle, per axis, m/s².
    pub rmse_f: [f64; 2],
    /// √(long² + lat²) of `rmse_f`, m/s².
    pub rmse_f_total: f64,
    /// Time the perceived rotation (pitch, roll) exceeds the 3 °/s threshold, per axis, s.
    pub false_rotation_s: [f64; 2],
    /// Time the simulator's specific force exceeds 0.17 m/s² with the sign opposite to the
    /// reference's, per axis, s.
    pub wrong_sign_s: [f64; 2],
    /// Largest perceived rotation, per axis, °/s.
    pub max_perceived_rotation_deg_s: [f64; 2],
}

/// Rotation perception threshold, rad/s (3 °/s, the paper's tilt-rate limit).
pub const ROTATION_THRESHOLD: f64 = 3.0 * std::f64::consts::PI / 180.0;
/// Specific-force perception threshold, m/s² (Reid and Nahon 1985).
pub const SPECIFIC_FORCE_THRESHOLD: f64 = 0.17;

/// One axis of a run as the perception models read it, one value per sample.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AxisMotion {
    /// The platform's specific force, m/s².
    pub f_platform: Vec<f64>,
    /// The vehicle's (the reference f̂), m/s².
    pub f_vehicle: Vec<f64>,
    /// The platform's tilt rate, rad/s.
    pub omega: Vec<f64>,
}

/// The perceived-motion metrics of a run's two axes at sample time `dt`.
pub fn perceived(axes: &[AxisMotion; 2], dt: f64) -> Perceived {
    let oto = Otolith::default().transfer_function().tustin(dt);
    let scc = SemicircularCanal::default().transfer_function().tustin(dt);
    let mut out = Perceived::default();
    let samples = axes[0].f_platform.len();
    if samples == 0 {
        return out;
    }
    for (ax, motion) in axes.iter().enumerate() {
        let (f_sim, f_veh, omega) = (&motion.f_platform, &motion.f_vehicle, &motion.omega);
        let (p_sim, p_veh, p_rot) = (oto.apply(f_sim), oto.apply(f_veh), scc.apply(omega));
        let sq: f64 = p_sim.iter().zip(&p_veh).map(|(a, b)| (a - b).powi(2)).sum();
        out.rmse_f[ax] = (sq / samples as f64).sqrt();
        let count = |pred: &dyn Fn(usize) -> bool| (0..samples).filter(|&k| pred(k)).count();
        out.false_rotation_s[ax] = dt * count(&|k| p_rot[k].abs() > ROTATION_THRESHOLD) as f64;
        out.wrong_sign_s[ax] = dt
            * count(&|k| f_sim[k].abs() > SPECIFIC_FORCE_THRESHOLD && f_sim[k] * f_veh[k] < 0.0)
                as f64;
        out.max_perceived_rotation_deg_s[ax] = p_rot
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()))
            .to_degrees();
    }
    out.rmse_f_total = out.rmse_f[0].hypot(out.rmse_f[1]);
    out
}
