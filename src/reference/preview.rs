//! Operation without a known drive (`--preview none`), the paper's "future work": what a
//! simulator driven by a live car model must do, since the drive is not known in advance.
//!
//! - **Causal split**: the low-pass is run causally whatever the tuning's `zero_phase` says.
//! - **Hold predictor**: over the horizon the references are predicted to stay at their
//!   present values, f̂_{i+k} = f̂_i, â_{i+k} = â_i, Ĝ_{i+k} = Ĝ_i (k = 1..N): the simplest
//!   predictor, with no model of the driver.
//! - **Running scale**: the paper's recommendation (crate::scale) evaluated on the drive so
//!   far, k_i = min(g sin θ_max / M_f(i), ω_th g cos θ_max / M_ḟ(i)), where
//!   M_f(i) = max(floor_f, max_{j ≤ i} |a_veh,j|) over both axes, and M_ḟ(i) likewise of the
//!   rate of the low-pass part LP(a_veh) with floor_df (`[scaling]` running_floor_f and
//!   running_floor_df). The rate is of the low-pass part because that is what tilt must
//!   follow; the raw finite difference of a recorded or stepped signal is dominated by noise
//!   and edges and would collapse the scale. k only decreases, so a cue is never scaled up.
//!
//! Everything at step i uses samples up to i only; computing the references for the whole
//! drive up front is therefore the same as computing them online.

use crate::filter::{FilterState, LowPass};
use crate::scenario::Drive;
use crate::split::{self, AxisReference};
use mca_codegen::{AxisPreview, Tuning};
use mca_runtime::GRAVITY;

/// How the MPC sees the references over its horizon.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Preview {
    /// The drive is known in advance: the true future references (the paper's setting).
    #[default]
    Known,
    /// Not known: causal split, hold predictor, and (unless a scale is given) running scale.
    None,
}

impl Preview {
    /// CLI name.
    pub const fn as_str(self) -> &'static str {
        match self {
            Preview::Known => "known",
            Preview::None => "none",
        }
    }
}

/// The running scale k_i of a drive (see the module documentation).
pub fn running_scale(drive: &Drive, tuning: &Tuning) -> Vec<f64> {
    let mut scale = RunningScale::new(tuning, drive.dt);
    (0..drive.len())
        .map(|i| scale.push([drive.a_long[i], drive.a_lat[i]]))
        .collect()
}

/// The running scale sample by sample (see the module documentation): what a live controller
/// runs, and [`running_scale`] over a whole drive.
#[derive(Clone, Debug)]
pub struct RunningScale {
    /// Per axis: the low-pass of a_veh and its last output (`None` before the first sample).
    slow: [Option<(FilterState, f64)>; 2],
    lp: LowPass,
    dt: f64,
    m_f: f64,
    m_df: f64,
    k_theta_num: f64,
    k_omega_num: f64,
}

impl RunningScale {
    /// Before the first sample, with the tuning's floors, filter and limits; `dt` is the
    /// sample time, s.
    pub fn new(tuning: &Tuning, dt: f64) -> Self {
        let limits = &tuning.limits;
        let theta = limits.theta();
        Self {
            slow: [None, None],
            lp: LowPass::butterworth(tuning.filter.order, tuning.filter.cutoff_hz, dt),
            dt,
            m_f: tuning.scaling.running_floor_f,
            m_df: tuning.scaling.running_floor_df,
            k_theta_num: GRAVITY * theta.sin(),
            k_omega_num: limits.omega() * GRAVITY * theta.cos(),
        }
    }

    /// Takes the next vehicle acceleration `[a_long, a_lat]` (m/s²) and returns k_i.
    pub fn push(&mut self, a: [f64; 2]) -> f64 {
        for (ax, a) in a.into_iter().enumerate() {
            self.m_f = self.m_f.max(a.abs());
            match &mut self.slow[ax] {
                Some((state, last)) => {
                    let y = state.push(a);
                    self.m_df = self.m_df.max(((y - *last) / self.dt).abs());
                    *last = y;
                }
                None => {
                    let mut state = self.lp.start(a);
                    let y = state.push(a);
                    self.slow[ax] = Some((state, y));
                }
            }
        }
        self.scale()
    }

    /// The present k.
    pub fn scale(&self) -> f64 {
        (self.k_theta_num / self.m_f).min(self.k_omega_num / self.m_df)
    }
}

/// The references of both axes without a known drive, with the scale per step: `fixed`, or
/// the running scale when `None`.
pub fn causal_references(
    drive: &Drive,
    fixed: Option<f64>,
    tuning: &Tuning,
) -> ([AxisReference; 2], Vec<f64>) {
    let k = match fixed {
        Some(k) => vec![k; drive.len()],
        None => running_scale(drive, tuning),
    };
    let mut filter = tuning.filter.clone();
    filter.zero_phase = false;
    let axis = |a: &[f64]| {
        let f: Vec<f64> = a.iter().zip(&k).map(|(a, k)| k * a).collect();
        let (ah, g) = split::split(&f, &filter, drive.dt);
        AxisReference { f, a: ah, g }
    };
    ([axis(&drive.a_long), axis(&drive.a_lat)], k)
}

/// The hold prediction seen at step `i`: the present sample repeated over the horizon.
pub fn hold(r: &AxisReference, i: usize, n: usize) -> AxisPreview {
    let at = |v: &[f64]| vec![v.get(i).or(v.last()).copied().unwrap_or(0.0); n];
    AxisPreview {
        f: at(&r.f),
        a: at(&r.a),
        g: at(&r.g),
    }
}
