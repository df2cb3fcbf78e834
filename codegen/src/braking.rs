//! Braking constraints (Fang 2012, as used in the paper's "Workspace management").
//!
//! They bound where the platform would come to rest if it braked now, not where it is:
//! `s_brk = s + c_v·v·T_s + ½·c_u·a·T_s²` and `θ_brk = θ + c_ω·ω·T_θ + ½·c_u·α·T_θ²`.
//! As the workspace edge approaches they limit velocity and tilt rate, so the platform
//! slows down early instead of hitting the limit. `s_brk` of both axes shares one disc,
//! `√(s_brk,long² + s_brk,lat²) ≤ r`: the second-order cone of the formulation.

use crate::tuning::Braking;

/// Coefficients `[c_s, c_v, c_a]` of s_brk over the translational chain `[s, v, a]`.
pub fn s_brk(b: &Braking) -> [f64; 3] {
    [1.0, b.c_v * b.t_s, 0.5 * b.c_u * b.t_s * b.t_s]
}

/// Coefficients `[c_θ, c_ω, c_α]` of θ_brk over the tilt chain `[θ, ω, α]`.
pub fn theta_brk(b: &Braking) -> [f64; 3] {
    [
        1.0,
        b.c_omega * b.t_theta,
        0.5 * b.c_u * b.t_theta * b.t_theta,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn papers_coefficients() {
        let b = Braking::default();
        assert_eq!(s_brk(&b), [1.0, 2.5, 0.5 * 0.45 * 6.25]);
        assert_eq!(theta_brk(&b), [1.0, 0.5, 0.5 * 0.45 * 0.25]);
    }
}
