//! Section 7 of the report, second part: the scale recommendation of each scenario.

use super::*;

pub(super) fn scale_section(
    md: &mut String,
    out: &Path,
    drives: &[Drive],
    tuning: &Tuning,
) -> Result<(), ReportError> {
    let _ = writeln!(md, "## 8. Scale recommendation\n");
    let _ = writeln!(
        md,
        "The paper's formula on the whole drive: `k_θ = g sin 30° / max|f|`, `k_ω = (π/60) g \
         cos 30° / max|ḟ|` (ḟ by finite difference at 0.01 s), the smaller suggested. Table: \
         `tables/scale.csv`.\n"
    );
    let mut rows = vec![[
        "scenario",
        "peak abs(a_veh) m/s²",
        "peak abs(ȧ_veh) m/s³",
        "k_θ",
        "k_ω",
        "suggested",
        "used (paper)",
    ]
    .map(String::from)
    .to_vec()];
    for d in drives {
        let [_, _, both] = scale::recommend_drive(d, &tuning.limits);
        rows.push(vec![
            d.name.clone(),
            format!("{:.3}", both.max_f),
            format!("{:.3}", both.max_df),
            format!("{:.3}", both.k_theta),
            format!("{:.3}", both.k_omega),
            format!("{:.3}", both.suggested),
            format!("{}", d.default_scale),
        ]);
    }
    write_csv(&out.join("tables/scale.csv"), &rows)?;
    md.push_str(&markdown(&rows));
    let _ = writeln!(
        md,
        "\nA finite difference sees every edge of a drive: the step's jump of 0.8 m/s² in one \
         sample is what makes its k_ω tiny; the paper uses k = 1 there regardless, and \
         `--preview none` takes the rate of the low-pass part instead.\n"
    );
    Ok(())
}
