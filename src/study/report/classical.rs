//! The study's comparison with the classical washout filter: the fs and benchmark MPC
//! against it on every scenario, on the model plant (and the classical filter on the
//! emulator too).

use super::plot::{self, colors, Panel, Series};
use super::{
    alg_name, f4, markdown, perceived_series, series_of, write_csv, Find, ReportError, ALGORITHMS,
    MAIN_HORIZON,
};
use crate::metrics::Summary;
use crate::scenario::Drive;
use crate::simulate::SimResult;
use crate::vestibular::Otolith;
use mca_codegen::Tuning;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The axis a scenario exercises most (by the RMS of its reference).
fn main_axis(r: &SimResult) -> usize {
    let rms = |ax: usize| {
        r.trace
            .iter()
            .map(|t| t.reference[ax].0.powi(2))
            .sum::<f64>()
    };
    usize::from(rms(1) > rms(0))
}

/// The classical washout and the fs MPC on one scenario, on the model plant.
struct Comparison {
    scenario: String,
    classical: Summary,
    fs: Summary,
}

/// The paragraph on where each algorithm wins, from the runs' numbers.
fn findings(runs: &[Comparison]) -> String {
    let list = |f: &dyn Fn(&Comparison) -> String| {
        runs.iter()
            .map(|c| format!("{} {}", c.scenario, f(c)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let wrong_sign = |s: &Summary| s.perceived.wrong_sign_s[0] + s.perceived.wrong_sign_s[1];
    let false_rot = |s: &Summary| s.perceived.false_rotation_s[0] + s.perceived.false_rotation_s[1];
    let fewer_false_rotation: Vec<&str> = runs
        .iter()
        .filter(|c| false_rot(&c.classical) < false_rot(&c.fs))
        .map(|c| c.scenario.as_str())
        .collect();
    let cost = |s: &Summary| s.solve_time_median_us.max(1e-3);
    format!(
        "On the model plant, the classical filter's RMSE over the fs MPC's: {}; perceived: {}. \
         Its largest displacement against the MPC's: {}. Wrong-sign specific force (s, \
         classical / fs): {}. Perceived false rotation is lower with the filter on: {}. \
         Median cost per step, fs over classical: {}.\n\n\
         Where each wins, and why. The MPC sees the cue over its horizon and plans \
         translation and tilt together against the limits: it spends the workspace when a cue \
         needs it and has it back before the braking disc binds, so it tracks with more of \
         the platform. The filter is causal and linear with one gain for every cue: the gain \
         is set by the scenario whose limit binds first, so every other cue is rendered smaller than the workspace allows, and its high-pass passes only the onset. \
         Its washout, the return to the centre, is a specific force of the opposite sign, \
         which the MPC, weighing f against f̂ at every step, avoids; and its tilt lags the \
         low-pass, where the MPC starts tilting before the cue. The filter wins on cost \
         (a step is a few multiplications, no solve, so its time is fixed and tiny) and on \
         transparency: its response is a transfer function, which a motion engineer tunes by \
         ear.{} Figures: `figures/classical_*.png`.\n",
        list(&|c| format!("{:.1}×", c.classical.rmse_total / c.fs.rmse_total)),
        list(&|c| format!(
            "{:.1}×",
            c.classical.perceived.rmse_f_total / c.fs.perceived.rmse_f_total
        )),
        list(&|c| format!("{:.3} / {:.3} m", c.classical.max_abs_s, c.fs.max_abs_s)),
        list(&|c| format!("{:.2} / {:.2}", wrong_sign(&c.classical), wrong_sign(&c.fs))),
        if fewer_false_rotation.is_empty() {
            "none".to_string()
        } else {
            fewer_false_rotation.join(", ")
        },
        list(&|c| format!("{:.0}×", cost(&c.fs) / cost(&c.classical))),
        if fewer_false_rotation.is_empty() {
            ""
        } else {
            " Where the MPC's tilt follows a fast Ĝ to the rate bound and reverses there, the \
             filter's smoother tilt, behind its low-pass, is perceived as less rotation."
        },
    )
}

/// Writes the section: the table, a figure per scenario, and what they show.
pub fn section(
    md: &mut String,
    out: &Path,
    drives: &[Drive],
    find: &Find,
    figures: &mut Vec<PathBuf>,
    tuning: &Tuning,
) -> Result<(), ReportError> {
    let c = &tuning.classical;
    let _ = writeln!(md, "## 9. The classical washout against the MPC\n");
    let _ = writeln!(
        md,
        "The classical washout of Reid and Nahon (`--algorithm classical`, `mca::classical`): \
         translation `k_t s³/((s² + 2ζω s + ω²)(s + ω_b))` with k_t = {}, ω = {} rad/s, \
         ζ = {}, ω_b = {} rad/s; tilt coordination `asin(LP(f̂)/g)` through a second-order \
         low-pass at {:.3} rad/s (ζ = {}), limited to the tilt limit and the {} °/s rate; the \
         platform follows the filters' motion with a triple pole at −{} rad/s, and the \
         runtime's safe command keeps every move within the hard limits. The parameters are \
         the documented procedure's (`study::classical_tuning::tune`: the largest translational gain that \
         keeps the three scenarios inside every limit without the limiter's help, at the best \
         high-pass frequency of a grid; then the stiffest tracker that keeps them inside the \
         workspace on the emulator), so the filter uses the same workspace as the MPC. The MPC \
         at N = {MAIN_HORIZON} with the scenario's preview. Cost per step: the step's wall-clock \
         time (the filter with its limiter, or the solve), timed once per step, so a maximum \
         holds the machine's noise too (`mca bench --timing-repeats` measures the MPC's tail). \
         Hard-limit violations and tilt-rate exceedance are counted as in section 4; on the \
         emulator the threshold is soft for every algorithm. Table: `tables/classical.csv`.\n",
        c.gain,
        c.hp_omega,
        c.hp_zeta,
        c.hp_omega_b,
        c.lp_omega,
        c.lp_zeta,
        tuning.limits.omega_deg_s,
        c.track_omega
    );
    let mut rows = vec![HEADER.map(String::from).to_vec()];
    let mut ratios = Vec::new();
    for d in drives {
        for (plant, mpc_group) in [("model", "paper"), ("emulator", "emulator")] {
            let mut runs: Vec<(&str, &SimResult)> = ALGORITHMS
                .iter()
                .filter_map(|a| {
                    Some((
                        alg_name(*a),
                        find(mpc_group, &format!("{}_{}", d.name, alg_name(*a)))?,
                    ))
                })
                .collect();
            if let Some(r) = find("classical", &format!("{}_{plant}", d.name)) {
                runs.push(("classical", r));
            }
            for (name, r) in &runs {
                rows.push(row(&d.name, plant, name, r));
            }
            let by = |n: &str| runs.iter().find(|(m, _)| *m == n).map(|(_, r)| *r);
            if plant == "model" {
                if let (Some(cl), Some(fs)) = (by("classical"), by("fs")) {
                    ratios.push(Comparison {
                        scenario: d.name.clone(),
                        classical: cl.summary.clone(),
                        fs: fs.summary.clone(),
                    });
                }
                // The figure: the scenario's main axis, the three algorithms.
                if let (Some(b), Some(f), Some(cl)) = (by("benchmark"), by("fs"), by("classical")) {
                    let path = out.join(format!("figures/classical_{}.png", d.name));
                    figure(&path, &d.name, main_axis(f), b, f, cl, tuning.dt)?;
                    figures.push(path);
                }
            }
        }
    }
    write_csv(&out.join("tables/classical.csv"), &rows)?;
    md.push_str(&markdown(&rows));
    md.push('\n');
    let _ = writeln!(md, "{}", findings(&ratios));
    Ok(())
}

/// The columns of `tables/classical.csv`.
const HEADER: [&str; 14] = [
    "scenario",
    "plant",
    "algorithm",
    "RMSE f total",
    "perceived RMSE f total",
    "false rotation s",
    "wrong-sign f s",
    "max |s| m",
    "braking disc margin m",
    "max |θ| °",
    "max |ω| °/s",
    "cost per step median / max µs",
    "hard-limit violations",
    "tilt-rate exceedance steps",
];

/// One run's row of `tables/classical.csv`.
fn row(scenario: &str, plant: &str, algorithm: &str, r: &SimResult) -> Vec<String> {
    let (s, p) = (&r.summary, &r.summary.perceived);
    vec![
        scenario.to_string(),
        plant.to_string(),
        algorithm.to_string(),
        f4(s.rmse_total),
        f4(p.rmse_f_total),
        format!("{:.2}", p.false_rotation_s[0] + p.false_rotation_s[1]),
        format!("{:.2}", p.wrong_sign_s[0] + p.wrong_sign_s[1]),
        format!("{:.3}", s.max_abs_s),
        format!("{:.4}", s.margins.s_brk_radius),
        format!("{:.2}", s.max_abs_theta_deg),
        format!("{:.2}", s.max_abs_omega_deg_s),
        format!("{:.1} / {:.1}", s.solve_time_median_us, s.solve_time_max_us),
        s.constraint_violations.to_string(),
        s.tilt_rate_exceedance_steps.to_string(),
    ]
}

fn figure(
    path: &Path,
    name: &str,
    ax: usize,
    b: &SimResult,
    f: &SimResult,
    c: &SimResult,
    dt: f64,
) -> Result<(), ReportError> {
    let axis = ["longitudinal", "lateral"][ax];
    let oto = Otolith::default().transfer_function().tustin(dt);
    let perceived = |r: &SimResult, pick: &dyn Fn(&crate::simulate::TraceRow) -> f64| {
        perceived_series(&oto, r, pick)
    };
    let three = |pick: &dyn Fn(&crate::simulate::TraceRow) -> f64| {
        vec![
            Series::line("benchmark", colors::BENCHMARK, series_of(b, pick)),
            Series::line("frequency splitting", colors::FS, series_of(f, pick)),
            Series::line("classical", colors::EXTRA, series_of(c, pick)),
        ]
    };
    let t = "t [s]";
    let mut force = vec![Series::dashed(
        "reference f_ref = k·a_veh",
        colors::REFERENCE,
        series_of(f, |r| r.reference[ax].0),
    )];
    force.extend(three(&|r| r.plant[ax].f));
    let mut felt = vec![Series::dashed(
        "vehicle (f_ref)",
        colors::REFERENCE,
        perceived(f, &|r| r.reference[ax].0),
    )];
    felt.extend([
        Series::line(
            "benchmark",
            colors::BENCHMARK,
            perceived(b, &|r| r.plant[ax].f),
        ),
        Series::line(
            "frequency splitting",
            colors::FS,
            perceived(f, &|r| r.plant[ax].f),
        ),
        Series::line("classical", colors::EXTRA, perceived(c, &|r| r.plant[ax].f)),
    ]);
    let panels = vec![
        Panel::new("Specific force f", t, "m/s²", force),
        Panel::new("Perceived specific force (otolith model)", t, "m/s²", felt),
        Panel::new(
            "Tilt θ",
            t,
            "°",
            three(&|r| r.plant[ax].tilt.p.to_degrees()),
        ),
        Panel::new("Displacement s", t, "m", three(&|r| r.plant[ax].trans.p)),
    ];
    plot::figure(
        path,
        &format!("{name}, {axis} axis: the MPC (N = {MAIN_HORIZON}) and the classical washout"),
        &panels,
        2,
        1400,
    )?;
    Ok(())
}
