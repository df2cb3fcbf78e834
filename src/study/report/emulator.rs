//! Section 4 of the report: the six runs on the hexapod emulator.

use super::*;

pub(super) fn emulator_section(
    md: &mut String,
    out: &Path,
    drives: &[Drive],
    find: &Find,
) -> Result<(), ReportError> {
    let _ = writeln!(md, "## 4. On the hexapod emulator\n");
    let _ = writeln!(
        md,
        "The same six runs with the emulator as plant (`mca::emulator`: a 6-6 hexapod with \
         servo-driven legs; tilt-rate bound soft with w_δ = 1e5, as the paper does there), \
         the MPC's state formed by the Smith predictor over the platform's known delay and \
         lag (`--compensation smith`). Table: `tables/emulator.csv`.\n"
    );
    let mut rows = vec![[
        "scenario",
        "algorithm",
        "RMSE total, model",
        "RMSE total, emulator",
        "max ω °/s",
        "hard-limit violations",
        "tilt-rate exceedance steps",
        "failures",
        "stroke used",
        "max leg speed m/s",
    ]
    .map(String::from)
    .to_vec()];
    for d in drives {
        for a in ALGORITHMS {
            let id = format!("{}_{}", d.name, alg_name(a));
            let (Some(m), Some(e)) = (find("paper", &id), find("emulator", &id)) else {
                continue;
            };
            let act = e.summary.actuator.unwrap_or_default();
            rows.push(vec![
                d.name.clone(),
                alg_name(a).into(),
                f4(m.summary.rmse_total),
                f4(e.summary.rmse_total),
                format!("{:.3}", e.summary.max_abs_omega_deg_s),
                e.summary.constraint_violations.to_string(),
                e.summary.tilt_rate_exceedance_steps.to_string(),
                e.summary.solver_failures.to_string(),
                format!("{:.0} %", 100.0 * act.stroke_fraction),
                format!("{:.3}", act.max_velocity),
            ]);
        }
    }
    write_csv(&out.join("tables/emulator.csv"), &rows)?;
    md.push_str(&markdown(&rows));
    let _ = writeln!(
        md,
        "\nHard-limit violations count the steps with a limit of the platform (s, v, a, θ, \
         θ_brk, the braking disc) exceeded on the plant by more than 1e-6; tilt-rate \
         exceedance the steps with the measured tilt rate above the perception threshold \
         (soft here: by the slack the plans chose, and the position loop's overshoot of the \
         command). Both are judged on the achieved state; the braking disc, held on the \
         command, is passed by the loop's overshoot. Failures are steps that did not end solved (the status says \
         which; `runs/emulator/*/summary.json` has the counts): the runtime then applies its \
         clamped command.\n"
    );
    Ok(())
}
