//! Section 1 and 3 of the report: the paper's scenarios at N = 40 with its RMSEs, one
//! figure per scenario and axis, and what the vestibular model perceives of them.

use super::*;

/// The (t, value) points of a trace quantity.
/// `(t, pick(row))` over a run's trace.
pub(super) fn series_of(
    r: &SimResult,
    pick: impl Fn(&simulate::TraceRow) -> f64,
) -> Vec<(f64, f64)> {
    r.trace.iter().map(|row| (row.t, pick(row))).collect()
}

/// `(t, perceived)`: `pick` over a run's trace through the otolith model `oto`.
pub(super) fn perceived_series(
    oto: &crate::vestibular::Discrete,
    r: &SimResult,
    pick: &dyn Fn(&simulate::TraceRow) -> f64,
) -> Vec<(f64, f64)> {
    let x: Vec<f64> = r.trace.iter().map(pick).collect();
    r.trace
        .iter()
        .zip(oto.apply(&x))
        .map(|(row, v)| (row.t, v))
        .collect()
}

/// The two MPCs' labels in the figures' legends.
pub(super) const MPCS: [&str; 2] = ["benchmark", "frequency splitting"];

/// The specific force on axis `ax` and its two parts, each against its reference: the
/// benchmark's run `b` and frequency splitting's `f`.
pub(super) fn force_panels(ax: usize, b: &SimResult, f: &SimResult) -> Vec<Panel> {
    let (tilt, trans) = if ax == 0 {
        ("pitch", "surge")
    } else {
        ("roll", "sway")
    };
    let of = |pick: &dyn Fn(&simulate::TraceRow) -> f64| [series_of(b, pick), series_of(f, pick)];
    let reference = |label: &str, pick: &dyn Fn(&simulate::TraceRow) -> f64| {
        Some(Series::dashed(label, colors::REFERENCE, series_of(f, pick)))
    };
    let t = "t [s]";
    vec![
        Panel::new(
            "Specific force f",
            t,
            "m/s²",
            both(
                reference("reference f_ref = k·a_veh", &|r| r.reference[ax].0),
                MPCS,
                of(&|r| r.plant[ax].f),
            ),
        ),
        Panel::new(
            &format!("Tilt part G = g·sin θ ({tilt})"),
            t,
            "m/s²",
            both(
                reference("Ĝ (low-pass)", &|r| r.reference[ax].2),
                MPCS,
                of(&|r| r.plant[ax].g),
            ),
        ),
        Panel::new(
            &format!("Translational part a ({trans})"),
            t,
            "m/s²",
            both(
                reference("â (high-pass)", &|r| r.reference[ax].1),
                MPCS,
                of(&|r| r.plant[ax].trans.a),
            ),
        ),
    ]
}

/// The benchmark's and frequency splitting's series of one quantity (`labels`, in their
/// colours), behind the dashed `reference` where it has one.
pub(super) fn both(
    reference: Option<Series>,
    labels: [&str; 2],
    [b, f]: [Vec<(f64, f64)>; 2],
) -> Vec<Series> {
    reference
        .into_iter()
        .chain([
            Series::line(labels[0], colors::BENCHMARK, b),
            Series::line(labels[1], colors::FS, f),
        ])
        .collect()
}

/// A scenario's figure on one axis: the benchmark and frequency splitting against the
/// references, the tilt and its rate against the threshold, the translation, and what the
/// otolith perceives.
pub(super) fn scenario_figure(
    path: &Path,
    name: &str,
    ax: usize,
    b: &SimResult,
    f: &SimResult,
    tuning: &Tuning,
) -> Result<(), PlotError> {
    let dt = tuning.dt;
    let axis = ["longitudinal", "lateral"][ax];
    // The tuning's tilt-rate threshold, °/s (the paper's 3 by default).
    let omega_lim = tuning.limits.omega_deg_s;
    let omega_title = format!("Tilt rate ω and its {omega_lim} °/s limit");
    let omega_band = format!("±{omega_lim} °/s");
    let limit = |r: &SimResult, v: f64| vec![(r.trace[0].t, v), (r.trace[r.trace.len() - 1].t, v)];
    let oto = Otolith::default().transfer_function().tustin(dt);
    let perceived =
        |r: &SimResult, pick: &dyn Fn(&simulate::TraceRow) -> f64| perceived_series(&oto, r, pick);
    let t = "t [s]";
    let of = |pick: &dyn Fn(&simulate::TraceRow) -> f64| [series_of(b, pick), series_of(f, pick)];
    let mut omega = both(
        None,
        ["ω_b", "ω_f-s"],
        of(&|r| r.plant[ax].tilt.v.to_degrees()),
    );
    omega.push(Series::dashed(
        &omega_band,
        colors::LIMIT,
        limit(f, omega_lim),
    ));
    omega.push(Series::dashed("", colors::LIMIT, limit(f, -omega_lim)));
    let mut panels = force_panels(ax, b, f);
    panels.extend([
        Panel::new(
            "Tilt θ",
            t,
            "°",
            both(
                None,
                ["θ_b", "θ_f-s"],
                of(&|r| r.plant[ax].tilt.p.to_degrees()),
            ),
        ),
        Panel::new(&omega_title, t, "°/s", omega),
        Panel::new(
            "Displacement s",
            t,
            "m",
            both(None, ["s_b", "s_f-s"], of(&|r| r.plant[ax].trans.p)),
        ),
        Panel::new(
            "Velocity v",
            t,
            "m/s",
            both(None, ["v_b", "v_f-s"], of(&|r| r.plant[ax].trans.v)),
        ),
        Panel::new(
            "Perceived specific force (otolith model)",
            t,
            "m/s²",
            both(
                Some(Series::dashed(
                    "vehicle (f_ref)",
                    colors::REFERENCE,
                    perceived(f, &|r| r.reference[ax].0),
                )),
                MPCS,
                [
                    perceived(b, &|r| r.plant[ax].f),
                    perceived(f, &|r| r.plant[ax].f),
                ],
            ),
        ),
    ]);
    plot::figure(
        path,
        &format!(
            "{name}, {axis} axis, N = {MAIN_HORIZON}, k = {}",
            f.summary.scale
        ),
        &panels,
        2,
        1400,
    )
}

pub(super) fn paper_section(
    md: &mut String,
    out: &Path,
    drives: &[Drive],
    find: &Find,
    figures: &mut Vec<PathBuf>,
    tuning: &Tuning,
) -> Result<(), ReportError> {
    let _ = writeln!(md, "## 1. The three scenarios at N = {MAIN_HORIZON}\n");
    let _ = writeln!(
        md,
        "RMSE of specific force against the scaled reference f̂, model plant. The paper gives \
         one number per scenario: per axis for the step and the multisine (both axes carry the \
         same signal), the total for the real drive. Table: `tables/rmse.csv`.\n"
    );
    let mut rows = vec![[
        "scenario",
        "k",
        "axis compared",
        "benchmark",
        "fs",
        "fs vs benchmark",
        "benchmark (paper)",
        "fs (paper)",
        "fs vs benchmark (paper)",
        "RMSE total b / fs",
        "violations",
        "failures",
        "median solve µs b / fs",
    ]
    .map(String::from)
    .to_vec()];
    for (name, pb, pf) in PAPER_RMSE {
        let (Some(b), Some(f)) = (
            find("paper", &format!("{name}_benchmark")),
            find("paper", &format!("{name}_fs")),
        ) else {
            continue;
        };
        let (b, f) = (&b.summary, &f.summary);
        let (ob, of, which) = if name == "slalom" {
            (b.rmse_total, f.rmse_total, "total")
        } else {
            (b.rmse_long, f.rmse_long, "long")
        };
        rows.push(vec![
            name.into(),
            format!("{}", f.scale),
            which.into(),
            f4(ob),
            f4(of),
            format!("{:+.0} %", 100.0 * (of - ob) / ob),
            format!("{pb}"),
            format!("{pf}"),
            format!("{:+.0} %", 100.0 * (pf - pb) / pb),
            format!("{} / {}", f4(b.rmse_total), f4(f.rmse_total)),
            format!("{}", b.constraint_violations + f.constraint_violations),
            format!("{}", b.solver_failures + f.solver_failures),
            format!(
                "{:.0} / {:.0}",
                b.solve_time_median_us, f.solve_time_median_us
            ),
        ]);
    }
    write_csv(&out.join("tables/rmse.csv"), &rows)?;
    md.push_str(&markdown(&rows));
    md.push('\n');
    let _ = writeln!(
        md,
        "Why the numbers differ from the paper's (the README has the detail): the multisine as \
         the paper gives it needs about 6 °/s of tilt rate at k = 0.3, twice the limit, so the \
         tilt-rate bound is active on long stretches; the step on both axes shares the braking \
         disc between them; the slalom is synthetic.\n"
    );
    for d in drives {
        let (Some(b), Some(f)) = (
            find("paper", &format!("{}_benchmark", d.name)),
            find("paper", &format!("{}_fs", d.name)),
        ) else {
            continue;
        };
        for (ax, axis) in ["long", "lat"].iter().enumerate() {
            let path = out.join(format!("figures/{}_{axis}.png", d.name));
            scenario_figure(&path, &d.name, ax, b, f, tuning)?;
            let _ = writeln!(md, "![{} {axis}](figures/{}_{axis}.png)\n", d.name, d.name);
            figures.push(path);
        }
    }
    Ok(())
}

pub(super) fn perceived_section(
    md: &mut String,
    out: &Path,
    drives: &[Drive],
    find: &Find,
) -> Result<(), ReportError> {
    let _ = writeln!(md, "## 2. Perceived motion\n");
    let _ = writeln!(
        md,
        "The vestibular model of Telban and Cardullo (NASA CR-2005-213747, 2005): otolith \
         `0.4 (13.2 s + 1) / ((5.33 s + 1)(0.66 s + 1))` on specific force, semicircular canal \
         `80·5.73 s² / ((80 s + 1)(5.73 s + 1)(0.005 s + 1))` on tilt rate, Tustin at 0.01 s, \
         from rest (`mca::vestibular`). The vehicle side is f̂ and no rotation. False cues: time \
         with perceived rotation above 3 °/s, and time with |f| > 0.17 m/s² (Reid and Nahon \
         1985) against the sign of f̂. The canal perceives *changes* of ω, so a tilt rate that \
         reverses at its ±3 °/s limit is perceived above 3 °/s for a moment. Table: \
         `tables/perceived.csv`.\n"
    );
    let mut rows = vec![[
        "scenario",
        "algorithm",
        "RMSE f total (raw)",
        "perceived RMSE f total",
        "false rotation s (long / lat)",
        "max perceived rotation °/s",
        "wrong-sign f s (long / lat)",
    ]
    .map(String::from)
    .to_vec()];
    for d in drives {
        for a in ALGORITHMS {
            let Some(r) = find("paper", &format!("{}_{}", d.name, alg_name(a))) else {
                continue;
            };
            let (s, p) = (&r.summary, &r.summary.perceived);
            rows.push(vec![
                d.name.clone(),
                alg_name(a).into(),
                f4(s.rmse_total),
                f4(p.rmse_f_total),
                format!(
                    "{:.2} / {:.2}",
                    p.false_rotation_s[0], p.false_rotation_s[1]
                ),
                format!(
                    "{:.2}",
                    p.max_perceived_rotation_deg_s[0].max(p.max_perceived_rotation_deg_s[1])
                ),
                format!("{:.2} / {:.2}", p.wrong_sign_s[0], p.wrong_sign_s[1]),
            ]);
        }
    }
    write_csv(&out.join("tables/perceived.csv"), &rows)?;
    md.push_str(&markdown(&rows));
    md.push('\n');
    Ok(())
}
