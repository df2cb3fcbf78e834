//! Reproduces the paper's RMSE comparison at N = 40 on the model plant, with the reference
//! solver, and measures the benchmark's oscillation after the step.
//!
//! `cargo run --release --example paper_table [-- --horizon N]` prints a Markdown table
//! (the README's). Runs on all cores.

use mca::scenario;
use mca::simulate::{simulate_all, SimConfig, SimResult};
use mca_codegen::Algorithm;

/// Paper's RMSE at N = 40 (benchmark, frequency splitting), m/s².
const PAPER: [(&str, f64, f64); 3] = [
    ("step", 0.0657, 0.0557),
    ("multisine", 0.0882, 0.0085),
    ("slalom", 0.2165, 0.2031),
];

/// Sign changes of θ_long and its peak-to-peak (°) over the rest after the step (t ≥ 15 s).
fn rest_oscillation(r: &SimResult) -> (usize, f64) {
    let th: Vec<f64> = r
        .trace
        .iter()
        .filter(|x| x.t >= 15.0)
        .map(|x| x.plant[0].tilt.p.to_degrees())
        .collect();
    let changes = th
        .windows(2)
        .filter(|w| (w[0] > 0.0) != (w[1] > 0.0))
        .count();
    let (lo, hi) = th
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(*v), h.max(*v)));
    (changes, hi - lo)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let horizon = args
        .iter()
        .position(|a| a == "--horizon")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(40);
    let jobs: Vec<(&str, Algorithm)> = PAPER
        .iter()
        .flat_map(|(s, _, _)| {
            [
                (*s, Algorithm::Benchmark),
                (*s, Algorithm::FrequencySplitting),
            ]
        })
        .collect();
    let runs: Vec<_> = jobs
        .iter()
        .map(|&(name, algorithm)| {
            let drive = scenario::builtin(name, 0.01).expect("built-in scenario");
            (drive, SimConfig::reference(algorithm, horizon))
        })
        .collect();
    let results: Vec<SimResult> = simulate_all(&runs)
        .into_iter()
        .map(|r| r.expect("reference path on the model plant"))
        .collect();

    println!("RMSE of specific force per axis (longitudinal = lateral for step and multisine), m/s², N = {horizon}, model plant, Clarabel on every step:\n");
    println!("| scenario | k | benchmark (ours) | fs (ours) | fs vs benchmark | benchmark (paper) | fs (paper) | paper's gain | violations | failures | median solve |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for (i, (name, pb, pf)) in PAPER.iter().enumerate() {
        let (b, f) = (&results[2 * i].summary, &results[2 * i + 1].summary);
        // The slalom is lateral-dominated; the paper's figure there is one number (total).
        let (ob, of) = if *name == "slalom" {
            (b.rmse_total, f.rmse_total)
        } else {
            (b.rmse_long, f.rmse_long)
        };
        println!(
            "| {name} | {} | {ob:.4} | {of:.4} | {:+.0} % | {pb} | {pf} | {:+.0} % | {} | {} | {:.1} / {:.1} ms |",
            f.scale,
            100.0 * (of - ob) / ob,
            100.0 * (pf - pb) / pb,
            b.constraint_violations + f.constraint_violations,
            b.solver_failures + f.solver_failures,
            b.solve_time_median_us / 1e3,
            f.solve_time_median_us / 1e3,
        );
    }
    println!("\nTotal RMSE √(long² + lat²): {}", {
        let v: Vec<String> = (0..3)
            .map(|i| {
                format!(
                    "{} {:.4} → {:.4}",
                    PAPER[i].0,
                    results[2 * i].summary.rmse_total,
                    results[2 * i + 1].summary.rmse_total
                )
            })
            .collect();
        v.join("; ")
    });
    println!("\nSmallest margins to the limits over all six runs:");
    let m = |f: fn(&mca::metrics::Margins) -> f64| {
        results
            .iter()
            .map(|r| f(&r.summary.margins))
            .fold(f64::MAX, f64::min)
    };
    println!(
        "ω {:.4} °/s, θ {:.3} °, v {:.3} m/s, a {:.3} m/s², s {:.4} m, θ_brk {:.3} °, s_brk disc {:.4} m",
        m(|x| x.omega_deg_s), m(|x| x.theta_deg), m(|x| x.v), m(|x| x.a), m(|x| x.s), m(|x| x.theta_brk_deg), m(|x| x.s_brk_radius)
    );
    let (cb, pb) = rest_oscillation(&results[0]);
    let (cf, pf) = rest_oscillation(&results[1]);
    println!("\nAfter the step (t ≥ 15 s, reference 0): θ_long changes sign {cb} times over {pb:.2}° peak-to-peak with the benchmark, {cf} times over {pf:.2}° with frequency splitting.");
}
