//! Section 5 of the report: the cut-off chosen by power spectrum against 0.5 Hz.

use super::*;

pub(super) fn cutoff_section(
    md: &mut String,
    out: &Path,
    drives: &[Drive],
    find: &Find,
) -> Result<(), ReportError> {
    let _ = writeln!(md, "## 5. Cut-off chosen by power spectrum\n");
    let _ = writeln!(
        md,
        "`--cutoff auto`: the frequency below which half of the scaled reference's power lies \
         (Hann-windowed periodogram, both axes, DC counted as tilt; `mca::spectrum`), against \
         the paper's 0.5 Hz, frequency splitting at N = {MAIN_HORIZON}. Table: \
         `tables/cutoff.csv`.\n"
    );
    let mut rows = vec![[
        "scenario",
        "auto cut-off Hz",
        "RMSE total, tuning's cut-off",
        "RMSE total at auto",
        "change",
        "perceived RMSE tuning's / auto",
    ]
    .map(String::from)
    .to_vec()];
    for d in drives {
        let (Some(fixed), Some(auto)) = (
            find("paper", &format!("{}_fs", d.name)),
            find("cutoff", &format!("{}_fs_auto", d.name)),
        ) else {
            continue;
        };
        let (x, y) = (&fixed.summary, &auto.summary);
        rows.push(vec![
            d.name.clone(),
            format!("{:.3}", y.cutoff_hz),
            f4(x.rmse_total),
            f4(y.rmse_total),
            format!(
                "{:+.0} %",
                100.0 * (y.rmse_total - x.rmse_total) / x.rmse_total
            ),
            format!(
                "{} / {}",
                f4(x.perceived.rmse_f_total),
                f4(y.perceived.rmse_f_total)
            ),
        ]);
    }
    write_csv(&out.join("tables/cutoff.csv"), &rows)?;
    md.push_str(&markdown(&rows));
    let changes: Vec<(f64, f64)> = rows[1..]
        .iter()
        .filter_map(|r| {
            Some((
                r[1].parse().ok()?,
                r[3].parse::<f64>().ok()? / r[2].parse::<f64>().ok()?,
            ))
        })
        .collect();
    if !changes.is_empty() {
        let (lo_f, hi_f) = changes
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), c| (l.min(c.0), h.max(c.0)));
        let (lo_c, hi_c) = changes
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), c| (l.min(c.1), h.max(c.1)));
        let _ = writeln!(
            md,
            "\nThe equal-power frequencies of these drives are {lo_f:.3} to {hi_f:.3} Hz. A lower \
             cut-off gives the tilt channel less of the signal and translation more; the total \
             RMSE changes by {:+.0} % to {:+.0} % against the fixed cut-off.\n",
            100.0 * (lo_c - 1.0),
            100.0 * (hi_c - 1.0)
        );
    }
    Ok(())
}
