//! The paper's three scenarios × two algorithms at N = 40 on both plants: the MPC's own model
//! and the hexapod emulator, with the deviation between them.
//!
//! `cargo run --release --example emulator_table` prints the README's Markdown table.

use mca::scenario;
use mca::simulate::{simulate_all, PlantKind, SimConfig, SimResult};
use mca_codegen::Algorithm;

fn main() {
    let names = ["step", "multisine", "slalom"];
    let mut jobs = vec![];
    for name in names {
        for algorithm in [Algorithm::Benchmark, Algorithm::FrequencySplitting] {
            for plant in [PlantKind::Model, PlantKind::Emulator] {
                jobs.push((name, algorithm, plant));
            }
        }
    }
    let runs: Vec<_> = jobs
        .iter()
        .map(|&(name, algorithm, plant)| {
            let drive = scenario::builtin(name, 0.01).expect("built-in scenario");
            (
                drive,
                SimConfig {
                    plant,
                    ..SimConfig::reference(algorithm, 40)
                },
            )
        })
        .collect();
    let r: Vec<SimResult> = simulate_all(&runs)
        .into_iter()
        .map(|x| x.expect("runs"))
        .collect();
    println!("| scenario | algorithm | RMSE total, model plant | RMSE total, emulator | RMS(f_emulator − f_model) long / lat | max ω on emulator | failures | relaxed steps | stroke used | max leg speed / accel |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for (i, &(name, algorithm, _)) in jobs.iter().enumerate().step_by(2) {
        let (m, e) = (&r[i], &r[i + 1]);
        let dev = |ax: usize| {
            let n = m.trace.len().min(e.trace.len());
            (m.trace
                .iter()
                .zip(&e.trace)
                .map(|(a, b)| (a.plant[ax].f - b.plant[ax].f).powi(2))
                .sum::<f64>()
                / n as f64)
                .sqrt()
        };
        let u = e.summary.actuator.unwrap_or_default();
        println!(
            "| {name} | {} | {:.4} | {:.4} | {:.1e} / {:.1e} | {:.2} °/s | {} | {} | {:.0} % | {:.2} m/s / {:.2} m/s² |",
            algorithm.as_str(),
            m.summary.rmse_total,
            e.summary.rmse_total,
            dev(0),
            dev(1),
            e.summary.max_abs_omega_deg_s,
            e.summary.solver_failures,
            e.summary.status_counts.get("relaxed").copied().unwrap_or(0),
            100.0 * u.stroke_fraction,
            u.max_velocity,
            u.max_acceleration,
        );
    }
}
