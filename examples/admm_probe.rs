//! Experiment: ADMM vs Clarabel along a closed loop.
use mca::online;
use mca::plant::{ModelPlant, Plant};
use mca::reference_solver;
use mca::scenario;
use mca::split;
use mca_codegen::{Algorithm, Formulation, StepInput, Tuning};
use mca_runtime::admm::Settings;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(|s| s.as_str()).unwrap_or("step");
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(40);
    let alg = Algorithm::parse(args.get(3).map(|s| s.as_str()).unwrap_or("fs")).unwrap();
    let every: usize = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(50);
    let tuning = Tuning::default();
    let drive = scenario::builtin(name, tuning.dt).unwrap();
    let refs = split::references(&drive, drive.default_scale, &tuning.filter);
    let form = Formulation::new(&tuning, alg, n);
    let envf = |k: &str, d: f64| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let ks = mca_codegen::kkt::KktSettings {
        levels: envf("LEVELS", 9.0) as usize,
        level_ratio: envf("RATIO", 10f64.sqrt()),
        sigma_rel: envf("SIGMA", 1e-6),
        rho_bound_power: envf("RPOW", 2.0),
    };
    let data: &'static _ = Box::leak(Box::new(
        mca_codegen::kkt::ProblemData::build(&form, &ks).unwrap(),
    ));
    let problem = data.problem();
    let env = |k: &str, d: f64| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let settings = Settings {
        eps_prim: env("EPS_P", 5e-6),
        eps_dual_abs: env("EPS_DA", 1e-8),
        eps_dual_rel: env("EPS_DR", 3e-5),
        alpha: env("ALPHA", 1.6),
        check_every: env("CHECK", 5.0) as u32,
        polish: env("POLISH", 1.0) > 0.5,
        ..Settings::default()
    };
    // Each step's time is the least over REPEAT closed loops (the iterates are deterministic),
    // which takes out most of a shared machine's noise.
    let repeat = env("REPEAT", 1.0).max(1.0) as usize;
    let mut best: Vec<f64> = vec![f64::INFINITY; drive.len()];
    let mut iters = vec![];
    let mut worst_gap: f64 = 0.0;
    let mut worst_viol: f64 = 0.0;
    let t0 = std::time::Instant::now();
    let mut time_admm = 0.0;
    let mut polished = 0usize;
    for rep in 0..repeat {
        let mut solver = online::for_problem(problem, settings).unwrap();
        let mut plant = ModelPlant::new(tuning.dt);
        for i in 0..drive.len() {
            let out = plant.output();
            let input = StepInput {
                x0: [out[0].state(), out[1].state()],
                preview: [refs[0].preview(i, n), refs[1].preview(i, n)],
            };
            let s = std::time::Instant::now();
            let step = solver.step(&input);
            let el = s.elapsed().as_secs_f64();
            best[i] = best[i].min(el * 1e6);
            if rep > 0 {
                plant.step(step.command);
                continue;
            }
            time_admm += el;
            polished += step.polished as usize;
            iters.push(step.iterations);
            if i % every == 0 {
                let qp = form.condensed(&input);
                let r = reference_solver::solve_qp(&qp, &tuning.reference_solver);
                let obj = qp.objective(&step.plan);
                let gap = (obj - r.objective) / r.objective.abs().max(1e-12);
                let viol = qp.max_violation(&step.plan);
                worst_gap = worst_gap.max(gap.abs());
                worst_viol = worst_viol.max(viol);
                if gap.abs() > 1e-4 || viol > 1e-5 {
                    println!(
                        "step {i}: gap {gap:.2e} viol {viol:.2e} iters {} {:?} ref {:?}",
                        step.iterations, step.status, r.status
                    );
                }
            }
            plant.step(step.command);
        }
    }
    let mut times = best;
    let mean = iters.iter().map(|&v| v as f64).sum::<f64>() / iters.len() as f64;
    println!(
        "mean iters {mean:.1}, us/iter {:.2}",
        time_admm / iters.iter().map(|&v| v as f64).sum::<f64>() * 1e6
    );
    iters.sort();
    times.sort_by(f64::total_cmp);
    println!(
        "polished {polished} of {}; time median {:.1} us p25 {:.1} p75 {:.1} mean {:.1} p99 {:.1} max {:.1}",
        iters.len(),
        times[times.len() / 2],
        times[times.len() / 4],
        times[times.len() * 3 / 4],
        times.iter().sum::<f64>() / times.len() as f64,
        times[times.len() * 99 / 100],
        times[times.len() - 1]
    );
    println!(
        "{name} N={n} {}: iters median {} p99 {} max {}; worst gap {worst_gap:.2e} viol {worst_viol:.2e}; admm {:.1} us/step; total {:.1}s",
        alg.as_str(),
        iters[iters.len() / 2],
        iters[iters.len() * 99 / 100],
        iters[iters.len() - 1],
        time_admm / drive.len() as f64 * 1e6,
        t0.elapsed().as_secs_f64()
    );
}
#[allow(dead_code)]
fn dbg_data(d: &mca_codegen::kkt::ProblemData) {
    for r in 0..7 {
        let v: Vec<f64> = d.rho_scale.iter().map(|x| x[r]).collect();
        println!("row {r}: first {:.3e} last {:.3e}", v[0], v[v.len() - 1]);
    }
}
