//! Metrics of a closed-loop run and the `summary.json` it writes.
//!
//! RMSE is of the plant's specific force against the scaled reference f̂, over every step
//! (DESIGN.md); the total is `√(rmse_long² + rmse_lat²)`, which reproduces the paper's
//! horizon table (e.g. 0.0295 and 0.1037 give 0.1078).

use super::config::SimConfig;
use super::step_record::TraceRow;
use crate::drive::faults::{self, FaultChecks, InputFaults};
use crate::plant::AxisOutput;
use crate::scenario::Drive;
use mca_codegen::{braking, Tuning};
use serde::Serialize;
use std::collections::BTreeMap;

pub use crate::plant::VIOLATION_TOL;

/// How close the run came to each limit: limit minus the largest value reached
/// (negative = exceeded). Angles in degrees.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Margins {
    /// Tilt rate, °/s.
    pub omega_deg_s: f64,
    /// Tilt, °.
    pub theta_deg: f64,
    /// Velocity, m/s.
    pub v: f64,
    /// Acceleration, m/s².
    pub a: f64,
    /// Displacement, m.
    pub s: f64,
    /// Braking tilt θ_brk, °.
    pub theta_brk_deg: f64,
    /// Braking displacement disc √(s_brk,long² + s_brk,lat²), m.
    pub s_brk_radius: f64,
}

/// `summary.json` (DESIGN.md's keys first; the rest extend it).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Scenario name or drive file.
    pub scenario: String,
    /// `fs` or `benchmark`.
    pub algorithm: String,
    /// Horizon N.
    pub horizon: usize,
    /// `reference` or `generated`.
    pub solver: String,
    /// `model` or `emulator`.
    pub plant: String,
    /// What the MPC's state was formed by: `smith` (the Smith predictor over the emulator's
    /// known lag) or `none` (as measured; always on the model plant).
    pub compensation: String,
    /// Steps simulated.
    pub steps: usize,
    /// Specific-force RMSE, longitudinal, m/s².
    pub rmse_long: f64,
    /// Specific-force RMSE, lateral, m/s².
    pub rmse_lat: f64,
    /// √(rmse_long² + rmse_lat²), m/s².
    pub rmse_total: f64,
    /// max |s| over both axes, m.
    pub max_abs_s: f64,
    /// max |θ| over both axes, °.
    pub max_abs_theta_deg: f64,
    /// max |ω| over both axes, °/s.
    pub max_abs_omega_deg_s: f64,
    /// max √(s_long² + s_lat²), m.
    pub max_disp_radius: f64,
    /// Steps with a hard limit of the platform (s, v, a, θ, θ_brk, the braking disc)
    /// exceeded by more than 1e-6 (the tilt-rate threshold is counted apart).
    pub constraint_violations: usize,
    /// Total solve time, s.
    pub solve_time_total_s: f64,
    /// Median solve time per step, µs.
    pub solve_time_median_us: f64,
    /// 99th percentile of the solve time, µs.
    pub solve_time_p99_us: f64,
    /// Longest solve, µs.
    pub solve_time_max_us: f64,
    /// Median iterations per step.
    pub iterations_median: f64,
    /// Most iterations in a step.
    pub iterations_max: u32,
    /// Steps whose explicit table's working set was already optimal (0 on the reference path;
    /// the table is consulted on cold steps, see the README).
    pub table_hits: usize,
    /// Steps that did not end solved (the fallback command was applied).
    pub solver_failures: usize,
    /// Scaling factor k used (with `--preview none` and no fixed scale: the running scale at
    /// the end of the drive, its smallest value).
    pub scale: f64,
    /// `known` (the drive is previewed over the horizon) or `none` (hold prediction).
    pub preview: String,
    /// Cut-off frequency of the split, Hz.
    pub cutoff_hz: f64,
    /// Sample time, s.
    pub dt: f64,
    /// Distance to every limit.
    pub margins: Margins,
    /// Steps per status.
    pub status_counts: BTreeMap<String, usize>,
    /// Whether the tilt-rate bound was soft.
    pub soft_tilt_rate: bool,
    /// Steps whose solution used tilt-rate slack (δ > 1e-6 rad/s anywhere on the horizon; below
    /// that is interior-point residue).
    pub slack_steps: usize,
    /// Largest slack δ in any step's solution, °/s.
    pub max_slack_deg_s: f64,
    /// Perceived motion (vestibular model): perceived specific-force RMSE and false cues.
    pub perceived: crate::vestibular::Perceived,
    /// Actuator use (emulator plant only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub actuator: Option<crate::emulator::ActuatorUse>,
    /// The step deadline, µs (the tuning's `deadline_us`).
    pub deadline_us: f64,
    /// Steps whose solve time exceeded the deadline.
    pub deadline_misses: usize,
    /// Steps with the tilt rate on the plant above the perception threshold by more than
    /// 1e-6 rad/s.
    pub tilt_rate_exceedance_steps: usize,
    /// The largest excess of the plant's tilt rate over the threshold, °/s (0 if none).
    pub max_tilt_rate_excess_deg_s: f64,
    /// Solves per step each step's time is the least of.
    pub timing_repeats: usize,
    /// The classical washout only: steps on which its limiter changed the command to keep
    /// the next state within the hard limits.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limited_steps: Option<usize>,
    /// The MPC only, on a lagging platform with the Smith predictor: the braking disc's radius
    /// it planned with, m, the tuning's divided by the position loop's peak gain ‖h‖₁ (the
    /// limits are judged on the tuning's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub planning_disc_radius_m: Option<f64>,
    /// The generated solver's work (absent on the reference path).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub generated: Option<GeneratedWork>,
    /// Signs of a faulty input in the drive (held samples, spikes, an end mid-manoeuvre,
    /// irregular sample times), with the defaults of [`FaultChecks`].
    pub input_faults: InputFaults,
}

/// What the generated solver did over a run: candidates, factorizations, ADMM, budget.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct GeneratedWork {
    /// Steps whose shifted working set was optimal as it was.
    pub shifted_hits: usize,
    /// Steps on which the explicit table was consulted.
    pub table_tried: usize,
    /// Steps whose table working set was optimal as it was.
    pub table_hits: usize,
    /// Plan solves (factorizations) per step: median, 99th percentile, maximum.
    pub factorizations_median: f64,
    /// 99th percentile of the factorizations per step.
    pub factorizations_p99: f64,
    /// Most factorizations in a step.
    pub factorizations_max: u32,
    /// ADMM iterations per step: median, 99th percentile, maximum.
    pub admm_iterations_median: f64,
    /// 99th percentile of the ADMM iterations per step.
    pub admm_iterations_p99: f64,
    /// Most ADMM iterations in a step.
    pub admm_iterations_max: u32,
    /// Steps on which the work budget ran out.
    pub budget_exhausted: usize,
    /// Solved steps whose plan was certified (within the certified tolerances of
    /// `mca_runtime::solver::kkt::KktTolerances`: a small violation, and the objective shown
    /// near the optimum) rather than passing the complete KKT check at its tighter ones.
    pub certified: usize,
    /// Steps per path that ended them (`shifted`, `table`, `refined`, `admm_refined`, `admm`,
    /// `unfinished`, `fault`).
    pub paths: BTreeMap<String, usize>,
}

impl GeneratedWork {
    /// Sums up the stats of a run's steps.
    pub fn of(stats: &[mca_runtime::StepStats]) -> Self {
        use mca_runtime::solver::Path;
        let fact: Vec<f64> = stats.iter().map(|s| s.refine.solves as f64).collect();
        let admm: Vec<f64> = stats.iter().map(|s| s.admm_iterations as f64).collect();
        let mut paths = BTreeMap::new();
        for s in stats {
            let name = match s.path {
                Path::Shifted => "shifted",
                Path::Table => "table",
                Path::Refined => "refined",
                Path::AdmmRefined => "admm_refined",
                Path::Admm => "admm",
                Path::Unfinished => "unfinished",
                Path::ShiftedPlan => "shifted_plan",
                Path::Fault => "fault",
            };
            *paths.entry(name.to_string()).or_insert(0) += 1;
        }
        Self {
            shifted_hits: stats.iter().filter(|s| s.shifted_hit).count(),
            table_tried: stats.iter().filter(|s| s.table_tried).count(),
            table_hits: stats.iter().filter(|s| s.table_hit).count(),
            factorizations_median: quantile(&fact, 0.5),
            factorizations_p99: quantile(&fact, 0.99),
            factorizations_max: stats.iter().map(|s| s.refine.solves).max().unwrap_or(0),
            admm_iterations_median: quantile(&admm, 0.5),
            admm_iterations_p99: quantile(&admm, 0.99),
            admm_iterations_max: stats.iter().map(|s| s.admm_iterations).max().unwrap_or(0),
            budget_exhausted: stats.iter().filter(|s| s.budget_exhausted).count(),
            certified: stats.iter().filter(|s| s.refine.certified).count(),
            paths,
        }
    }
}

/// Root mean square of the values (of errors: their RMSE); 0 for none.
pub fn rms(it: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = it.fold((0.0, 0usize), |(s, n), e| (s + e * e, n + 1));
    if n == 0 {
        0.0
    } else {
        (sum / n as f64).sqrt()
    }
}

/// Quantile `q` ∈ [0, 1] of `v` (nearest rank on the sorted values).
pub fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let idx = ((q * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1;
    s[idx]
}

/// Per-limit excess of one plant state: `value − limit` for each limit (positive = exceeded).
fn excesses(tuning: &Tuning, p: &[AxisOutput; 2]) -> Margins {
    let l = &tuning.limits;
    let sb = braking::s_brk(&tuning.braking);
    let tb = braking::theta_brk(&tuning.braking);
    let max_over = |f: &dyn Fn(&AxisOutput) -> f64| p.iter().map(f).fold(f64::MIN, f64::max);
    let s_brk = |o: &AxisOutput| sb[0] * o.trans.p + sb[1] * o.trans.v + sb[2] * o.trans.a;
    Margins {
        omega_deg_s: max_over(&|o| o.tilt.v.abs()).to_degrees() - l.omega_deg_s,
        theta_deg: max_over(&|o| o.tilt.p.abs()).to_degrees() - l.theta_deg,
        v: max_over(&|o| o.trans.v.abs()) - l.v,
        a: max_over(&|o| o.trans.a.abs()) - l.a,
        s: max_over(&|o| o.trans.p.abs()) - l.s,
        theta_brk_deg: max_over(&|o| {
            (tb[0] * o.tilt.p + tb[1] * o.tilt.v + tb[2] * o.tilt.a).abs()
        })
        .to_degrees()
            - tuning.braking.theta_deg,
        s_brk_radius: s_brk(&p[0]).hypot(s_brk(&p[1])) - tuning.braking.radius,
    }
}

impl Margins {
    /// Every field `v`.
    fn splat(v: f64) -> Self {
        Self {
            omega_deg_s: v,
            theta_deg: v,
            v,
            a: v,
            s: v,
            theta_brk_deg: v,
            s_brk_radius: v,
        }
    }

    /// Every field mapped by `f`.
    fn map(&self, f: impl Fn(f64) -> f64) -> Self {
        self.zip(self, |a, _| f(a))
    }

    /// Every field combined with the other's by `f`.
    fn zip(&self, o: &Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self {
            omega_deg_s: f(self.omega_deg_s, o.omega_deg_s),
            theta_deg: f(self.theta_deg, o.theta_deg),
            v: f(self.v, o.v),
            a: f(self.a, o.a),
            s: f(self.s, o.s),
            theta_brk_deg: f(self.theta_brk_deg, o.theta_brk_deg),
            s_brk_radius: f(self.s_brk_radius, o.s_brk_radius),
        }
    }

    /// True when a hard limit's excess (all but the tilt rate's) is beyond [`VIOLATION_TOL`].
    fn exceeds_workspace(&self) -> bool {
        Margins {
            omega_deg_s: f64::NEG_INFINITY,
            ..self.clone()
        }
        .exceeds_tolerance()
    }

    /// True when any of these excesses is beyond [`VIOLATION_TOL`] (angles compared in rad).
    fn exceeds_tolerance(&self) -> bool {
        let tol_deg = VIOLATION_TOL.to_degrees();
        self.omega_deg_s > tol_deg
            || self.theta_deg > tol_deg
            || self.theta_brk_deg > tol_deg
            || self.v > VIOLATION_TOL
            || self.a > VIOLATION_TOL
            || self.s > VIOLATION_TOL
            || self.s_brk_radius > VIOLATION_TOL
    }
}

/// True when the tilt rate is above the threshold by more than [`VIOLATION_TOL`] rad/s.
pub fn exceeds_tilt_rate(tuning: &Tuning, p: &[AxisOutput; 2]) -> bool {
    excesses(tuning, p).omega_deg_s > VIOLATION_TOL.to_degrees()
}

/// True when any limit, the tilt-rate threshold included, is exceeded by more than
/// [`VIOLATION_TOL`] (angles compared in rad).
pub fn violates(tuning: &Tuning, p: &[AxisOutput; 2]) -> bool {
    excesses(tuning, p).exceeds_tolerance()
}

/// True when a hard limit of the platform (s, v, a, θ, θ_brk, the braking disc: all but the
/// tilt-rate threshold) is exceeded by more than [`VIOLATION_TOL`].
pub fn exceeds_workspace(tuning: &Tuning, p: &[AxisOutput; 2]) -> bool {
    excesses(tuning, p).exceeds_workspace()
}

/// Builds the summary of a run; `actuator` is the emulator's actuator use, if any.
pub fn summarize(
    drive: &Drive,
    cfg: &SimConfig,
    scale: f64,
    trace: &[TraceRow],
    actuator: Option<crate::emulator::ActuatorUse>,
) -> Summary {
    let rmse_axis = |ax: usize| rms(trace.iter().map(|r| r.plant[ax].f - r.reference[ax].0));
    let (rmse_long, rmse_lat) = (rmse_axis(0), rmse_axis(1));
    let max_of = |f: &dyn Fn(&AxisOutput) -> f64| {
        trace
            .iter()
            .flat_map(|r| r.plant.iter().map(f))
            .fold(0.0, f64::max)
    };
    // Excess per limit at every step; the margin is the negative of the worst.
    let excess: Vec<Margins> = trace
        .iter()
        .map(|r| excesses(&cfg.tuning, &r.plant))
        .collect();
    let worst = excess
        .iter()
        .fold(Margins::splat(f64::MIN), |w, e| w.zip(e, f64::max));
    let margins = worst.map(|v| -v);
    let times: Vec<f64> = trace.iter().map(|r| r.solve_time_us).collect();
    let iters: Vec<f64> = trace.iter().map(|r| r.iterations as f64).collect();
    let mut status_counts = BTreeMap::new();
    for r in trace {
        *status_counts
            .entry(r.status.as_str().to_string())
            .or_insert(0) += 1;
    }
    Summary {
        scenario: drive.name.clone(),
        algorithm: cfg.algorithm_name().into(),
        horizon: cfg.horizon,
        solver: cfg.solver_name().into(),
        plant: cfg.plant.as_str().into(),
        compensation: cfg.compensation_name().into(),
        steps: trace.len(),
        rmse_long,
        rmse_lat,
        rmse_total: rmse_long.hypot(rmse_lat),
        max_abs_s: max_of(&|o| o.trans.p.abs()),
        max_abs_theta_deg: max_of(&|o| o.tilt.p.abs()).to_degrees(),
        max_abs_omega_deg_s: max_of(&|o| o.tilt.v.abs()).to_degrees(),
        max_disp_radius: trace
            .iter()
            .map(|r| r.plant[0].trans.p.hypot(r.plant[1].trans.p))
            .fold(0.0, f64::max),
        constraint_violations: excess.iter().filter(|e| e.exceeds_workspace()).count(),
        tilt_rate_exceedance_steps: excess
            .iter()
            .filter(|e| e.omega_deg_s > VIOLATION_TOL.to_degrees())
            .count(),
        max_tilt_rate_excess_deg_s: excess.iter().map(|e| e.omega_deg_s).fold(0.0, f64::max),
        solve_time_total_s: times.iter().sum::<f64>() * 1e-6,
        solve_time_median_us: quantile(&times, 0.5),
        solve_time_p99_us: quantile(&times, 0.99),
        solve_time_max_us: times.iter().copied().fold(0.0, f64::max),
        iterations_median: quantile(&iters, 0.5),
        iterations_max: trace.iter().map(|r| r.iterations).max().unwrap_or(0),
        table_hits: trace
            .iter()
            .filter(|r| r.stats.is_some_and(|s| s.table_hit))
            .count(),
        solver_failures: trace.iter().filter(|r| !r.status.is_solved()).count(),
        scale,
        preview: cfg.preview.as_str().into(),
        cutoff_hz: cfg.tuning.filter.cutoff_hz,
        dt: drive.dt,
        margins,
        status_counts,
        soft_tilt_rate: cfg.soft_tilt_rate(),
        slack_steps: trace.iter().filter(|r| r.max_slack > 1e-6).count(),
        max_slack_deg_s: trace
            .iter()
            .map(|r| r.max_slack)
            .fold(0.0, f64::max)
            .to_degrees(),
        perceived: crate::vestibular::perceived(&motion_of(trace), drive.dt),
        actuator,
        deadline_us: cfg.tuning.deadline_us(),
        deadline_misses: times
            .iter()
            .filter(|t| **t > cfg.tuning.deadline_us())
            .count(),
        timing_repeats: cfg.timing_repeats.max(1),
        limited_steps: None,
        planning_disc_radius_m: None,
        generated: {
            let stats: Vec<_> = trace.iter().filter_map(|r| r.stats).collect();
            (!stats.is_empty()).then(|| GeneratedWork::of(&stats))
        },
        input_faults: faults::check(drive, &FaultChecks::default()),
    }
}

/// The trace's two axes as the perception models read them.
fn motion_of(trace: &[TraceRow]) -> [crate::vestibular::AxisMotion; 2] {
    [0, 1].map(|ax| crate::vestibular::AxisMotion {
        f_platform: trace.iter().map(|r| r.plant[ax].f).collect(),
        f_vehicle: trace.iter().map(|r| r.reference[ax].0).collect(),
        omega: trace.iter().map(|r| r.plant[ax].tilt.v).collect(),
    })
}
