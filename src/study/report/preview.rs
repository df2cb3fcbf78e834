//! Section 6 of the report: operation without a known drive, at the scenario's scale and
//! with the running scale.

use super::*;

/// RMSE total relative to the RMS of the run's own reference f̂ (both axes).
pub(super) fn relative_rmse(r: &SimResult) -> f64 {
    let ref_rms = crate::metrics::rms(
        r.trace
            .iter()
            .flat_map(|row| [row.reference[0].0, row.reference[1].0]),
    ) * std::f64::consts::SQRT_2;
    r.summary.rmse_total / ref_rms.max(1e-12)
}

pub(super) fn preview_section(
    md: &mut String,
    out: &Path,
    drives: &[Drive],
    find: &Find,
    figures: &mut Vec<PathBuf>,
) -> Result<(), ReportError> {
    let _ = writeln!(md, "## 6. Without a known drive\n");
    let _ = writeln!(
        md,
        "`--preview none` (`mca::preview`): causal split, references held at their present \
         value over the horizon, and the scale either the scenario's (*fixed*) or the \
         paper's recommendation on the drive so far (*running*, floors 1 m/s² and 1 m/s³ on \
         the running maxima of |a_veh| and of the rate of its low-pass part). Frequency \
         splitting, N = {MAIN_HORIZON}. RMSE is against each run's own f̂; the relative RMSE \
         divides by the RMS of that f̂, so runs at different scales compare. Table: \
         `tables/preview.csv`.\n"
    );
    let mut rows = vec![[
        "scenario",
        "preview",
        "k (end)",
        "RMSE total",
        "relative RMSE",
        "cost vs known",
        "perceived RMSE",
        "violations",
    ]
    .map(String::from)
    .to_vec()];
    for d in drives {
        let Some(known) = find("paper", &format!("{}_fs", d.name)) else {
            continue;
        };
        let base = known.summary.rmse_total;
        for (label, r) in [
            ("known", Some(known)),
            (
                "none, fixed k",
                find("preview", &format!("{}_fs_none_fixed", d.name)),
            ),
            (
                "none, running k",
                find("preview", &format!("{}_fs_none_running", d.name)),
            ),
        ] {
            let Some(r) = r else { continue };
            let s = &r.summary;
            rows.push(vec![
                d.name.clone(),
                label.into(),
                format!("{:.3}", s.scale),
                f4(s.rmse_total),
                format!("{:.3}", relative_rmse(r)),
                format!("{:+.0} %", 100.0 * (s.rmse_total - base) / base),
                f4(s.perceived.rmse_f_total),
                s.constraint_violations.to_string(),
            ]);
        }
    }
    write_csv(&out.join("tables/preview.csv"), &rows)?;
    md.push_str(&markdown(&rows));
    md.push('\n');
    if let (Some(k), Some(n)) = (
        find("paper", "slalom_fs"),
        find("preview", "slalom_fs_none_fixed"),
    ) {
        figures.push(preview_figure(out, k, n)?);
        let _ = writeln!(md, "![preview](figures/preview.png)\n");
    }
    Ok(())
}

/// `figures/preview.png`: the slalom's lateral specific force and roll rate with the drive
/// known (`k`) and with no preview (`n`).
fn preview_figure(out: &Path, k: &SimResult, n: &SimResult) -> Result<PathBuf, ReportError> {
    let panels = vec![
        Panel::new(
            "Lateral specific force, slalom, k = 0.2",
            "t [s]",
            "m/s²",
            vec![
                Series::dashed(
                    "reference f_ref = k·a_veh",
                    colors::REFERENCE,
                    series_of(k, |r| r.reference[1].0),
                ),
                Series::line(
                    "previewed drive",
                    colors::FS,
                    series_of(k, |r| r.plant[1].f),
                ),
                Series::line(
                    "no preview (hold)",
                    colors::EXTRA2,
                    series_of(n, |r| r.plant[1].f),
                ),
            ],
        ),
        Panel::new(
            "Roll rate ω",
            "t [s]",
            "°/s",
            vec![
                Series::line(
                    "previewed drive",
                    colors::FS,
                    series_of(k, |r| r.plant[1].tilt.v.to_degrees()),
                ),
                Series::line(
                    "no preview (hold)",
                    colors::EXTRA2,
                    series_of(n, |r| r.plant[1].tilt.v.to_degrees()),
                ),
            ],
        ),
    ];
    let path = out.join("figures/preview.png");
    plot::figure(
        &path,
        "Known drive vs no preview, frequency splitting, N = 40",
        &panels,
        1,
        1400,
    )?;
    Ok(path)
}
