//! The emulator's lag with and without the Smith predictor (`--compensation none|smith`): the
//! paper's three scenarios, frequency splitting at N = 40 on the generated solver, soft
//! tilt-rate bound (the emulator's default), and the model plant's RMSE beside them.
//!
//! `cargo run --release --example compensation_table` prints the README's Markdown table.

use mca::scenario;
use mca::simulate::{simulate_all, Compensation, PlantKind, SimConfig, SolverKind};
use mca_codegen::Algorithm;

fn main() {
    let mut runs = vec![];
    for name in scenario::BUILTIN {
        let drive = scenario::builtin(name, 0.01).expect("built-in scenario");
        let base = SimConfig {
            solver: SolverKind::Generated,
            ..SimConfig::reference(Algorithm::FrequencySplitting, 40)
        };
        runs.push((drive.clone(), base.clone()));
        for compensation in [Compensation::None, Compensation::Smith] {
            runs.push((
                drive.clone(),
                SimConfig {
                    plant: PlantKind::Emulator,
                    compensation,
                    ..base.clone()
                },
            ));
        }
    }
    let results: Vec<_> = simulate_all(&runs)
        .into_iter()
        .map(|r| {
            r.expect("the generated solver of fs at N = 40 is built")
                .summary
        })
        .collect();
    println!(
        "| scenario | compensation | RMSE total (model plant) | max tilt-rate excess | \
         exceedance steps | max planned slack | braking disc excess | hard-limit steps | failures |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for group in results.chunks(3) {
        let model = &group[0];
        for s in &group[1..] {
            println!(
                "| {} | {} | {:.4} ({:.4}) | {:.3} °/s | {} | {:.3} °/s | {:.2} mm | {} | {} |",
                s.scenario,
                s.compensation,
                s.rmse_total,
                model.rmse_total,
                s.max_tilt_rate_excess_deg_s,
                s.tilt_rate_exceedance_steps,
                s.max_slack_deg_s,
                (-s.margins.s_brk_radius).max(0.0) * 1e3,
                s.constraint_violations,
                s.solver_failures,
            );
        }
    }
}
