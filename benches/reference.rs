//! Per-step cost of the reference path: Clarabel on the sparse and on the condensed form of
//! the same step (a mid-slalom state, both axes, N = 40).
//!
//! `cargo bench --bench reference`

use criterion::{criterion_group, criterion_main, Criterion};
use mca::reference_solver::solve_qp;
use mca::scenario;
use mca::simulate::{simulate, SimConfig};
use mca::split;
use mca_codegen::{Algorithm, Formulation, StepInput, Tuning};
use std::hint::black_box;

fn step_problem(n: usize) -> (Formulation, StepInput) {
    let drive = scenario::builtin("slalom", 0.01).expect("built-in");
    let tuning = Tuning::default();
    let cfg = SimConfig {
        tuning: tuning.clone(),
        max_steps: Some(801),
        ..SimConfig::reference(Algorithm::FrequencySplitting, n)
    };
    let run = simulate(&drive, &cfg).expect("reference run");
    let refs = split::references(&drive, drive.default_scale, &tuning.filter);
    let row = &run.trace[800];
    let input = StepInput {
        x0: [row.plant[0].state(), row.plant[1].state()],
        preview: [refs[0].preview(800, n), refs[1].preview(800, n)],
    };
    (
        Formulation::new(&tuning, Algorithm::FrequencySplitting, n),
        input,
    )
}

fn bench(c: &mut Criterion) {
    let settings = Tuning::default().reference_solver;
    let (form, input) = step_problem(40);
    let mut g = c.benchmark_group("reference_step_n40");
    g.sample_size(10);
    g.bench_function("clarabel_sparse", |b| {
        b.iter(|| solve_qp(black_box(&form.sparse(&input)), &settings))
    });
    g.bench_function("clarabel_condensed", |b| {
        b.iter(|| solve_qp(black_box(&form.condensed(&input)), &settings))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
