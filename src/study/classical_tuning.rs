//! The documented procedure that sets the classical washout's parameters (`mca.toml`'s
//! `[classical]`; see `crate::classical`): for each ω_hp of a grid the largest gain that keeps
//! the paper's three scenarios inside every hard limit with no help from the limiter, the
//! ω_hp with the least sum of their RMSEs, then the largest tracking pole of a grid with which
//! they stay inside the workspace on the emulator too. It runs closed loops, so it sits above
//! them, beside the study that reports it.

use crate::classical::*;
use crate::closed_loop::compensation::Observed;
use crate::emulator::EmulatorParams;
use crate::metrics;
use crate::plant::{ModelPlant, Plant};
use crate::scenario::{self, Drive};
use crate::split;
use mca_codegen::tuning::Classical as Params;
use mca_codegen::Tuning;

/// The outcome of [`tune`]: the parameters and, per scenario (step, multisine, slalom), the
/// specific-force RMSE they give on the model plant.
#[derive(Clone, Debug, PartialEq)]
pub struct Tuned {
    /// The chosen parameters.
    pub params: Params,
    /// RMSE total per scenario, m/s².
    pub rmse: [f64; 3],
}

/// The grid of ω_hp the procedure searches, rad/s.
pub const HP_OMEGA_GRID: [f64; 10] = [0.5, 0.75, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0];

/// The grid of ω_track the procedure searches, rad/s.
pub const TRACK_OMEGA_GRID: [f64; 6] = [1.0, 2.0, 3.0, 4.0, 6.0, 10.0];

/// How a run of the classical washout without the limiter went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnlimitedRun {
    /// RMSE of the total specific force over both axes, m/s².
    pub rmse_total: f64,
    /// Whether every workspace limit (s, v, a, θ, θ_brk, the braking disc) held at every step.
    pub within_workspace: bool,
    /// Whether the tilt rate stayed within the threshold at every step.
    pub within_tilt_rate: bool,
}

/// Runs `params` on `drive` at scale `k` on `plant` without the limiter.
pub fn unlimited_run<P: Plant>(
    tuning: &Tuning,
    params: &Params,
    drive: &Drive,
    k: f64,
    plant: &mut Observed<P>,
) -> UnlimitedRun {
    let tuning = Tuning {
        classical: params.clone(),
        ..tuning.clone()
    };
    let refs = split::references(drive, k, &tuning.filter);
    let mut washout = ClassicalWashout::new(&tuning, None, false);
    let mut sum = [0.0; 2];
    let mut run = UnlimitedRun {
        rmse_total: 0.0,
        within_workspace: true,
        within_tilt_rate: true,
    };
    for i in 0..drive.len() {
        let out = plant.output();
        run.within_workspace &= !metrics::exceeds_workspace(&tuning, &out);
        run.within_tilt_rate &= !metrics::exceeds_tilt_rate(&tuning, &out);
        for ax in 0..2 {
            sum[ax] += (out[ax].f - refs[ax].f[i]).powi(2);
        }
        let step = washout.step([refs[0].f[i], refs[1].f[i]], &plant.state(&out));
        plant.step(step.command);
    }
    let n = drive.len().max(1) as f64;
    run.rmse_total = (sum[0] / n).sqrt().hypot((sum[1] / n).sqrt());
    run
}

/// The documented procedure (module documentation) for the tuning's limits, filter and dt.
pub fn tune(tuning: &Tuning) -> Tuned {
    let drives: Vec<Drive> = scenario::BUILTIN
        .iter()
        .filter_map(|name| scenario::builtin(name, tuning.dt))
        .collect();
    let base = Params {
        hp_zeta: 1.0,
        lp_omega: 2.0 * std::f64::consts::PI * tuning.filter.cutoff_hz,
        lp_zeta: 1.0,
        ..tuning.classical.clone()
    };
    let on_model = |p: &Params, d: &Drive| {
        unlimited_run(
            tuning,
            p,
            d,
            d.default_scale,
            &mut Observed::as_measured(ModelPlant::new(tuning.dt)),
        )
    };
    // Every hard limit, the tilt rate included: on the model plant it is a limit.
    let fits = |p: &Params| {
        drives.iter().all(|d| {
            let run = on_model(p, d);
            run.within_workspace && run.within_tilt_rate
        })
    };
    let mut best: Option<Tuned> = None;
    for &w in &HP_OMEGA_GRID {
        let with = |gain: f64| Params {
            gain,
            hp_omega: w,
            hp_omega_b: w / 4.0,
            ..base.clone()
        };
        // The largest gain that fits, to 1 %, by bisection on (0, 1].
        let (mut lo, mut hi) = (0.0, 1.0);
        if fits(&with(hi)) {
            lo = hi;
        } else {
            while hi - lo > 0.01 {
                let mid = 0.5 * (lo + hi);
                if fits(&with(mid)) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
        }
        if lo == 0.0 {
            continue;
        }
        // Two decimals, rounded down, as the file holds it.
        let params = with((lo * 100.0).floor() / 100.0);
        let mut rmse = [0.0; 3];
        for (r, d) in rmse.iter_mut().zip(&drives) {
            *r = on_model(&params, d).rmse_total;
        }
        let better = best
            .as_ref()
            .is_none_or(|b| rmse.iter().sum::<f64>() < b.rmse.iter().sum::<f64>());
        if better {
            best = Some(Tuned { params, rmse });
        }
    }
    let Some(mut best) = best else {
        return Tuned {
            params: base,
            rmse: [f64::NAN; 3],
        };
    };
    // The tracking pole matters only where the plant is not the model: the largest that
    // keeps the scenarios inside the workspace on the emulator (its lag turns a stiff
    // tracker's corrections into overshoot).
    let on_emulator = |p: &Params| {
        drives.iter().all(|d| {
            let mut plant =
                Observed::emulator(EmulatorParams::default(), tuning.dt, Default::default());
            unlimited_run(tuning, p, d, d.default_scale, &mut plant).within_workspace
        })
    };
    if let Some(&w) = TRACK_OMEGA_GRID.iter().rev().find(|&&w| {
        on_emulator(&Params {
            track_omega: w,
            ..best.params.clone()
        })
    }) {
        best.params.track_omega = w;
    }
    best
}
