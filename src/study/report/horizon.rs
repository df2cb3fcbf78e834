//! Section 2 of the report: the prediction-horizon study, RMSE and computation time against
//! the paper's ACADO figures.

use super::*;

pub(super) fn horizon_section(
    md: &mut String,
    out: &Path,
    find: &Find,
    figures: &mut Vec<PathBuf>,
    quick: bool,
) -> Result<(), ReportError> {
    let _ = writeln!(
        md,
        "## 3. Prediction horizon (real-drive stand-in, k = {HORIZON_SCALE})\n"
    );
    let _ = writeln!(
        md,
        "Each run alone on one core, so its computation time (the sum of its per-step solve \
         times over the {} drive) is its own. The paper's times are ACADO's on its machine; \
         ours are this run's solver's on this one. Steps not solved ended without a solved \
         status (each run's `summary.json` has the counts by status). Table: \
         `tables/horizon.csv`.\n",
        if quick { "cut" } else { "50 s" }
    );
    let mut rows = vec![[
        "N",
        "b long",
        "b lat",
        "b total",
        "b time s",
        "fs long",
        "fs lat",
        "fs total",
        "fs time s",
        "b total (paper)",
        "b time s (paper)",
        "fs total (paper)",
        "fs time s (paper)",
        "speed-up vs paper b / fs",
        "steps not solved b / fs",
    ]
    .map(String::from)
    .to_vec()];
    let mut pts: [Vec<(f64, f64)>; 8] = Default::default();
    for p in PAPER_HORIZON {
        let (Some(b), Some(f)) = (
            find("horizon", &format!("slalom_benchmark_n{}", p.n)),
            find("horizon", &format!("slalom_fs_n{}", p.n)),
        ) else {
            continue;
        };
        let (b, f) = (&b.summary, &f.summary);
        let x = p.n as f64;
        pts[0].push((x, b.rmse_total));
        pts[1].push((x, f.rmse_total));
        pts[2].push((x, p.benchmark[2]));
        pts[3].push((x, p.fs[2]));
        pts[4].push((x, b.solve_time_total_s));
        pts[5].push((x, f.solve_time_total_s));
        pts[6].push((x, p.benchmark[3]));
        pts[7].push((x, p.fs[3]));
        rows.push(vec![
            p.n.to_string(),
            f4(b.rmse_long),
            f4(b.rmse_lat),
            f4(b.rmse_total),
            format!("{:.2}", b.solve_time_total_s),
            f4(f.rmse_long),
            f4(f.rmse_lat),
            f4(f.rmse_total),
            format!("{:.2}", f.solve_time_total_s),
            format!("{}", p.benchmark[2]),
            format!("{}", p.benchmark[3]),
            format!("{}", p.fs[2]),
            format!("{}", p.fs[3]),
            format!(
                "{:.0}× / {:.0}×",
                p.benchmark[3] / b.solve_time_total_s.max(1e-9),
                p.fs[3] / f.solve_time_total_s.max(1e-9)
            ),
            format!("{} / {}", b.solver_failures, f.solver_failures),
        ]);
    }
    write_csv(&out.join("tables/horizon.csv"), &rows)?;
    md.push_str(&markdown(&rows));
    md.push('\n');
    figures.push(horizon_figure(out, pts)?);
    let _ = writeln!(md, "![horizon study](figures/horizon.png)\n");
    Ok(())
}

/// `figures/horizon.png` from the study's points per N: RMSE and computation time of the
/// benchmark and of frequency splitting, ours then the paper's.
fn horizon_figure(out: &Path, pts: [Vec<(f64, f64)>; 8]) -> Result<PathBuf, ReportError> {
    let [b, f, pb, pf, tb, tf, ptb, ptf] = pts;
    let n_span = vec![(25.0, 50.0), (150.0, 50.0)];
    let panels = vec![
        Panel::new(
            "Total specific-force RMSE",
            "horizon N [steps]",
            "m/s²",
            vec![
                Series::line("benchmark", colors::BENCHMARK, b),
                Series::line("frequency splitting", colors::FS, f),
                Series::dashed("benchmark (paper, its recording)", colors::BENCHMARK, pb),
                Series::dashed("frequency splitting (paper)", colors::FS, pf),
            ],
        ),
        Panel {
            log_y: true,
            ..Panel::new(
                "Computation time of the 50 s drive",
                "horizon N [steps]",
                "s (log)",
                vec![
                    Series::line("benchmark (generated)", colors::BENCHMARK, tb),
                    Series::line("frequency splitting (generated)", colors::FS, tf),
                    Series::dashed("benchmark (paper, ACADO)", colors::BENCHMARK, ptb),
                    Series::dashed("frequency splitting (paper, ACADO)", colors::FS, ptf),
                    Series::dashed("real time (50 s)", colors::LIMIT, n_span),
                ],
            )
        },
    ];
    let path = out.join("figures/horizon.png");
    plot::figure(
        &path,
        "Prediction-horizon study, slalom stand-in, k = 0.15",
        &panels,
        2,
        1400,
    )?;
    Ok(path)
}
