//! Criterion: one step of the generated solver, OSQP and Clarabel on the same slalom QPs at
//! N = 40 (a stretch with the tilt-rate bound active). Each sample replays the same 20-step
//! stretch, so the warm-started solvers see a realistic warm start; the time is per stretch.
//! `mca bench` gives the per-step distribution over whole drives.

use criterion::{criterion_group, criterion_main, Criterion};
use mca::bench::{sequence, OsqpRunner};
use mca_codegen::{Algorithm, Formulation, Tuning};
use mca_runtime::solver::Settings;
use std::hint::black_box;

fn solvers(c: &mut Criterion) {
    let tuning = Tuning::default();
    let n = 40;
    let alg = Algorithm::FrequencySplitting;
    let drive = mca::scenario::builtin("slalom", tuning.dt).expect("builtin");
    let all = sequence(&drive, &tuning, alg, n, Some(1020), false);
    let stretch = &all[1000..1020];
    let form = Formulation::new(&tuning, alg, n);
    let mut group = c.benchmark_group("slalom_n40_20_steps");
    group.sample_size(10);
    group.bench_function("generated", |b| {
        b.iter(|| {
            let mut s = mca::online::generated("fs", n, Settings::default()).expect("generated");
            for input in stretch {
                black_box(s.step(black_box(input)));
            }
        })
    });
    group.bench_function("osqp", |b| {
        b.iter(|| {
            let mut r = OsqpRunner::new(form.clone());
            for input in stretch {
                black_box(r.solve(black_box(input)));
            }
        })
    });
    let qps: Vec<_> = stretch.iter().map(|i| form.sparse(i)).collect();
    group.bench_function("clarabel", |b| {
        b.iter(|| {
            for qp in &qps {
                black_box(mca::reference_solver::solve_qp(
                    black_box(qp),
                    &tuning.reference_solver,
                ));
            }
        })
    });
    group.finish();
}

criterion_group!(benches, solvers);
criterion_main!(benches);
