//! Geometry and kinematics of a 6-DoF Stewart platform (hexapod), the emulator's mechanism.
//!
//! Frames: inertial x forward, y left, z up; the base joints lie in the plane z = 0. The pose
//! is that of the **head point** (the motion reference point, where the driver's vestibular
//! system sits), given relative to its neutral position: `q = [x, y, z, φ, β, ψ]` (m, rad),
//! with `R = R_z(ψ) R_y(β) R_x(φ)` (roll φ, pitch β, yaw ψ). Tilting about the head point
//! leaves the head where it is, which is how the MPC's decoupled axes see the platform.
//!
//! Leg i runs from base joint `B_i` to platform joint `p_head + R (P_i − r_head)`; its length is
//! the inverse kinematics. Forward kinematics inverts that by Newton iteration.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// Geometry of the hexapod.
///
/// Defaults describe a typical large driving-simulator hexapod: base joints on a 1.8 m circle
/// in pairs centred at 0°, 120°, 240° (±10°), platform joints on a 1.3 m circle in pairs at
/// ±50° around the same centres (so each leg crosses to the neighbouring pair), the platform
/// joint plane 1.5 m above the base at neutral, the head 1.2 m above the platform joints,
/// and actuators of 1.2 m stroke centred on the neutral length (1.896 m).
#[derive(Clone, Debug, PartialEq)]
pub struct Geometry {
    /// Radius of the base joint circle, m. Default 1.8.
    pub base_radius: f64,
    /// Half angle between the two base joints of a pair, degrees. Default 10.
    pub base_half_angle_deg: f64,
    /// Radius of the platform joint circle, m. Default 1.3.
    pub platform_radius: f64,
    /// Half angle between the two platform joints of a pair, degrees. Default 50.
    pub platform_half_angle_deg: f64,
    /// Height of the platform joint plane above the base at neutral, m. Default 1.5.
    pub neutral_height: f64,
    /// Head point above the platform joint plane, m. Default 1.2.
    pub head_height: f64,
    /// Total actuator stroke, m, centred on the neutral length. Default 1.2.
    pub stroke: f64,
}

impl Default for Geometry {
    fn default() -> Self {
        Self {
            base_radius: 1.8,
            base_half_angle_deg: 10.0,
            platform_radius: 1.3,
            platform_half_angle_deg: 50.0,
            neutral_height: 1.5,
            head_height: 1.2,
            stroke: 1.2,
        }
    }
}

/// A pose of the head point relative to neutral: `[x, y, z, φ, β, ψ]` (m, rad).
pub type Pose = Vector6<f64>;

/// The hexapod with its joints resolved.
#[derive(Clone, Debug)]
pub struct Hexapod {
    /// The geometry.
    pub geometry: Geometry,
    /// Base joints in the inertial frame.
    pub base: [Vector3<f64>; 6],
    /// Platform joints relative to the head point, in the platform frame.
    pub platform: [Vector3<f64>; 6],
    /// Head point at neutral, inertial frame.
    pub head_neutral: Vector3<f64>,
    /// Leg length at neutral (mid-stroke), m.
    pub neutral_length: f64,
}

/// Rotation `R_z(ψ) R_y(β) R_x(φ)`.
pub fn rotation(phi: f64, beta: f64, psi: f64) -> Matrix3<f64> {
    let (sf, cf) = phi.sin_cos();
    let (sb, cb) = beta.sin_cos();
    let (sp, cp) = psi.sin_cos();
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cf, -sf, 0.0, sf, cf);
    let ry = Matrix3::new(cb, 0.0, sb, 0.0, 1.0, 0.0, -sb, 0.0, cb);
    let rz = Matrix3::new(cp, -sp, 0.0, sp, cp, 0.0, 0.0, 0.0, 1.0);
    rz * ry * rx
}

/// Forward kinematics did not converge (the leg lengths are not reachable).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("forward kinematics did not converge (residual {residual:e} m)")]
pub struct FkError {
    /// Largest leg-length residual at the last iterate, m.
    pub residual: f64,
}

impl Hexapod {
    /// Resolves the joints of `geometry`.
    pub fn new(geometry: Geometry) -> Self {
        let g = &geometry;
        let joint = |r: f64, centre: f64, off: f64| {
            let a = (centre + off).to_radians();
            Vector3::new(r * a.cos(), r * a.sin(), 0.0)
        };
        let mut base = [Vector3::zeros(); 6];
        let mut platform = [Vector3::zeros(); 6];
        let head_rel = Vector3::new(0.0, 0.0, g.head_height);
        for i in 0..6 {
            let centre = 120.0 * (i / 2) as f64;
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            base[i] = joint(g.base_radius, centre, sign * g.base_half_angle_deg);
            platform[i] =
                joint(g.platform_radius, centre, sign * g.platform_half_angle_deg) - head_rel;
        }
        let head_neutral = Vector3::new(0.0, 0.0, g.neutral_height + g.head_height);
        let neutral_length = (head_neutral + platform[0] - base[0]).norm();
        Self {
            geometry,
            base,
            platform,
            head_neutral,
            neutral_length,
        }
    }

    /// Shortest leg length allowed by the stroke, m.
    pub fn min_length(&self) -> f64 {
        self.neutral_length - 0.5 * self.geometry.stroke
    }

    /// Longest leg length allowed by the stroke, m.
    pub fn max_length(&self) -> f64 {
        self.neutral_length + 0.5 * self.geometry.stroke
    }

    /// Inverse kinematics: the six leg lengths of `pose`, m.
    pub fn leg_lengths(&self, pose: &Pose) -> Vector6<f64> {
        let r = rotation(pose[3], pose[4], pose[5]);
        let head = self.head_neutral + Vector3::new(pose[0], pose[1], pose[2]);
        Vector6::from_fn(|i, _| (head + r * self.platform[i] - self.base[i]).norm())
    }

    /// Forward kinematics: the pose with leg lengths `l`, by Newton iteration from `guess`.
    /// Converges to machine precision in a few iterations from a nearby guess (the previous
    /// pose, in a simulation).
    pub fn pose(&self, l: &Vector6<f64>, guess: &Pose) -> Result<Pose, FkError> {
        let mut q = *guess;
        let mut residual = f64::INFINITY;
        for _ in 0..30 {
            let f = self.leg_lengths(&q) - l;
            residual = f.amax();
            if residual < 1e-13 {
                return Ok(q);
            }
            let j = self.jacobian(&q);
            let Some(step) = j.lu().solve(&f) else { break };
            q -= step;
        }
        let f = self.leg_lengths(&q) - l;
        residual = residual.min(f.amax());
        if residual < 1e-11 {
            Ok(q)
        } else {
            Err(FkError { residual })
        }
    }

    /// Jacobian ∂l/∂q at `q`: unit leg vectors (exact) times the derivatives of the joint
    /// positions, the rotation differentiated by central differences (error ~1e-12).
    pub fn jacobian(&self, q: &Pose) -> Matrix6<f64> {
        let (phi, beta, psi) = (q[3], q[4], q[5]);
        let r = rotation(phi, beta, psi);
        let h = 1e-6;
        // Derivatives of R by central differences of the closed form (exact to ~1e-12).
        let dr = [
            (rotation(phi + h, beta, psi) - rotation(phi - h, beta, psi)) / (2.0 * h),
            (rotation(phi, beta + h, psi) - rotation(phi, beta - h, psi)) / (2.0 * h),
            (rotation(phi, beta, psi + h) - rotation(phi, beta, psi - h)) / (2.0 * h),
        ];
        let head = self.head_neutral + Vector3::new(q[0], q[1], q[2]);
        let mut j = Matrix6::zeros();
        for i in 0..6 {
            let leg = head + r * self.platform[i] - self.base[i];
            let n = leg / leg.norm();
            for k in 0..3 {
                j[(i, k)] = n[k];
                j[(i, 3 + k)] = n.dot(&(dr[k] * self.platform[i]));
            }
        }
        j
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neutral_is_mid_stroke_and_symmetric() {
        let h = Hexapod::new(Geometry::default());
        let l = h.leg_lengths(&Pose::zeros());
        for i in 0..6 {
            assert!((l[i] - h.neutral_length).abs() < 1e-12);
        }
        assert!(
            (h.neutral_length - 1.896).abs() < 1e-3,
            "{}",
            h.neutral_length
        );
    }
}
