//! Section 7 of the report, first part: the adaptive washout weight curves.

use super::*;

pub(super) fn washout_section(
    md: &mut String,
    out: &Path,
    tuning: &Tuning,
    figures: &mut Vec<PathBuf>,
) -> Result<(), ReportError> {
    let _ = writeln!(md, "## 7. Adaptive washout\n");
    let w = &tuning.washout;
    let _ = writeln!(
        md,
        "`w_s = k1 / (k2 (|s| − {s0})² + Δ)`, `w_θ = k3 / (k2 (|θ| − {th0}°)² + Δ)` with k1 = \
         {}, k2 = {}, k3 = {}, Δ = {}: small near neutral, steep towards the limits. Evaluated \
         from the measured state each step and held over the horizon.\n",
        w.k1,
        w.k2,
        w.k3,
        w.delta,
        s0 = w.s_0,
        th0 = w.theta_0_deg
    );
    let s_lim = tuning.limits.s;
    let th_lim = tuning.limits.theta_deg;
    let ws: Vec<(f64, f64)> = (0..=200)
        .map(|i| {
            let s = -s_lim + 2.0 * s_lim * i as f64 / 200.0;
            (s, washout::weights(s, 0.0, w).w_s)
        })
        .collect();
    let wt: Vec<(f64, f64)> = (0..=200)
        .map(|i| {
            let th = -th_lim + 2.0 * th_lim * i as f64 / 200.0;
            (th, washout::weights(0.0, th.to_radians(), w).w_theta)
        })
        .collect();
    let panels = vec![
        Panel {
            log_y: true,
            ..Panel::new(
                "Displacement washout w_s",
                "s [m]",
                "w_s [1/m²] (log)",
                vec![Series::line("w_s", colors::FS, ws)],
            )
        },
        Panel {
            log_y: true,
            ..Panel::new(
                "Tilt washout w_θ",
                "θ [°]",
                "w_θ [1/rad²] (log)",
                vec![Series::line("w_θ", colors::EXTRA, wt)],
            )
        },
    ];
    let path = out.join("figures/washout.png");
    plot::figure(&path, "Adaptive washout weights", &panels, 2, 1200)?;
    let _ = writeln!(md, "![washout](figures/washout.png)\n");
    figures.push(path);
    Ok(())
}
