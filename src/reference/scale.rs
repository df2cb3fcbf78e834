//! Scaling-factor recommendation (paper, section "Scaling factor recommendation").
//!
//! Tilt must be able to hold the largest reference, `k_θ = g sin 30° / max|f_ref|`, and the
//! tilt rate must be able to follow its fastest change, `k_ω = ω_th g cos 30° / max|ḟ_ref|`
//! with ω_th = 3 °/s = π/60 rad/s; the smaller is suggested. `f_ref` is the unscaled vehicle
//! acceleration; `ḟ_ref` is its finite difference at the MPC's sample time.

use crate::scenario::Drive;
use mca_codegen::tuning::Limits;
use mca_runtime::GRAVITY;

/// The recommendation for one signal or a whole drive.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Recommendation {
    /// max |f_ref|, m/s².
    pub max_f: f64,
    /// max |ḟ_ref|, m/s³.
    pub max_df: f64,
    /// k_θ from the tilt limit.
    pub k_theta: f64,
    /// k_ω from the tilt-rate limit.
    pub k_omega: f64,
    /// The smaller of the two.
    pub suggested: f64,
}

/// Recommendation from the samples `f` at sample time `dt`, for the platform `limits`.
pub fn recommend(f: &[f64], dt: f64, limits: &Limits) -> Recommendation {
    let max_f = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let max_df = f
        .windows(2)
        .fold(0.0f64, |m, w| m.max(((w[1] - w[0]) / dt).abs()));
    let theta = limits.theta();
    let k_theta = GRAVITY * theta.sin() / max_f;
    let k_omega = limits.omega() * GRAVITY * theta.cos() / max_df;
    Recommendation {
        max_f,
        max_df,
        k_theta,
        k_omega,
        suggested: k_theta.min(k_omega),
    }
}

/// Recommendation per axis `[long, lat]` and for the drive (both axes together).
pub fn recommend_drive(drive: &Drive, limits: &Limits) -> [Recommendation; 3] {
    let long = recommend(&drive.a_long, drive.dt, limits);
    let lat = recommend(&drive.a_lat, drive.dt, limits);
    let both = Recommendation {
        max_f: long.max_f.max(lat.max_f),
        max_df: long.max_df.max(lat.max_df),
        k_theta: long.k_theta.min(lat.k_theta),
        k_omega: long.k_omega.min(lat.k_omega),
        suggested: long.suggested.min(lat.suggested),
    };
    [long, lat, both]
}
