//! Experiment: the hybrid step along a closed loop, against Clarabel on every `EVERY`-th step.
//!
//! `cargo run --release --example hybrid_probe -- SCENARIO N ALG [EVERY] [soft]`
//!
//! Environment: `SCALE`, `BUDGET`, `MODE` (admm | admm_only), `TOL_P`/`TOL_D`/`TOL_S` (KKT
//! tolerances), `REF_EPS` (Clarabel's tolerance for the comparison), `SHOW=n` (print the
//! rounds of some steps that took n solves or more), `REPEAT=r` (each step's time is the
//! least of r runs from the same state), `CSV=path` (one row per step: time, work units and
//! what they were charged for); with `F32=1` the f32 solver; `SHOW_AT=i` prints the rounds of step i (each with its residuals, the backward-pass
//! stages its solve ran and the stages the working-set step from it changed).
use mca::plant::{ModelPlant, Plant};
use mca::{reference_solver, scenario, split};
use mca_codegen::{Algorithm, Formulation, StepInput, Tuning};
use mca_runtime::solver::{References, Settings, Solver};

/// The environment variable `key` as a number, if set and valid.
fn env_num<V: std::str::FromStr>(key: &str) -> Option<V> {
    std::env::var(key).ok().and_then(|v| v.parse().ok())
}

/// The probe's settings: the defaults, with the tolerances, budget and mode from the
/// environment (TOL_P, TOL_D, TOL_S, BUDGET, MODE=admm|admm_only).
fn probe_settings(soft: bool) -> Settings<f64> {
    let mut settings = Settings {
        soft_tilt_rate: soft,
        ..Settings::default()
    };
    if let Some(v) = env_num::<f64>("TOL_P") {
        settings.kkt.primal = v;
    }
    if let Some(v) = env_num::<f64>("TOL_D") {
        settings.kkt.dual = v;
    }
    if let Some(v) = env_num::<f64>("TOL_S") {
        settings.kkt.stationarity = v;
    }
    if let Some(v) = env_num("BUDGET") {
        settings.work_budget = v;
    }
    if std::env::var("MODE").is_ok_and(|m| m == "admm") {
        settings.mode = mca_runtime::Mode::Admm;
    }
    if std::env::var("MODE").is_ok_and(|m| m == "admm_only") {
        settings.mode = mca_runtime::Mode::Admm;
        settings.refine_admm = false;
    }
    settings
}

/// The per-step CSV's row of step `i` (its header is [`CSV_HEADER`]).
fn csv_row(csv: &mut impl std::io::Write, i: usize, us: f64, stats: &mca_runtime::StepStats) {
    let c = stats.refine;
    writeln!(
        csv,
        "{i},{us:.2},{},{},{},{},{},{},{},{},{:?},{},{},{},{},{}",
        stats.work,
        c.solves,
        c.joint_solves,
        c.factored.axis_stages,
        c.factored.axis_rows,
        c.factored.joint_stages,
        c.factored.joint_rows,
        stats.admm_iterations,
        stats.path,
        c.resolves,
        c.stationarity_sweeps,
        c.certificates,
        c.factored.responses,
        c.factored.updates
    )
    .unwrap();
}

/// The per-step CSV's header.
const CSV_HEADER: &str = "step,us,work,solves,joint_solves,axis_stages,axis_rows,joint_stages,joint_rows,admm_iterations,path,resolves,stationarity_sweeps,certificates,responses,updates";

/// Prints the rounds of the step that just ran.
fn print_rounds<const N: usize>(
    i: usize,
    step: &mca_runtime::StepOutput<f64>,
    solver: &Solver<f64, N>,
) {
    println!("step {i}: {:?} {:?}", step.status, step.stats);
    for r in solver.rounds() {
        println!("{}", round_line(r));
    }
}

/// One refinement round: its kind, set, residuals, the backward-pass stages its solve ran and
/// the stages the working-set step from it changed.
fn round_line<T: std::fmt::LowerExp>(r: &mca_runtime::solver::active_set::Round<T>) -> String {
    format!(
        "   {} held {} disc {} failed {}: primal {:.1e} dual {:.1e} stat {:.1e} circle {:.1e}; factored {} stages, step changed {}",
        if r.dual { "D" } else { "P" },
        r.held,
        r.disc,
        r.failed,
        r.kkt.primal,
        r.kkt.dual,
        r.kkt.stationarity,
        r.kkt.off_circle,
        r.factored,
        r.changed
            .map_or("nothing".to_string(), |(low, high)| format!("stages {low}..={high}"))
    )
}

/// What the probe counts over a run.
#[derive(Default)]
struct Tally {
    solves: Vec<u32>,
    hits: usize,
    fails: usize,
    worst_gap: f64,
    worst_viol: f64,
    times: Vec<f64>,
    /// (µs, step, work units, status and path): the slowest steps and their price per unit.
    slowest: Vec<(f64, usize, u32, String)>,
    joint: usize,
    certificates: usize,
    certified: usize,
    admm_iters: usize,
    work: Vec<u32>,
    last_disc: [usize; 10],
    disc_count: std::collections::BTreeMap<usize, usize>,
    paths: std::collections::BTreeMap<String, usize>,
}

impl Tally {
    fn record<const N: usize>(
        &mut self,
        i: usize,
        us: f64,
        step: &mca_runtime::StepOutput<f64>,
        solver: &Solver<f64, N>,
    ) {
        self.times.push(us);
        self.slowest.push((
            us,
            i,
            step.stats.work,
            format!("{:?} {:?}", step.status, step.stats),
        ));
        self.solves.push(step.stats.refine.solves);
        self.work.push(step.stats.work);
        self.admm_iters += step.stats.admm_iterations as usize;
        let ws = solver.working_set();
        let held = ws.disc.iter().filter(|d| **d).count();
        *self.disc_count.entry(held).or_insert(0usize) += 1;
        if let Some(last) = (0..N).rev().find(|&k| ws.disc[k]) {
            self.last_disc[last * 10 / N] += 1;
        }
        *self
            .paths
            .entry(format!("{:?}", step.stats.path))
            .or_insert(0usize) += 1;
        self.joint += step.stats.refine.joint_solves as usize;
        self.certificates += step.stats.refine.certificates as usize;
        self.certified += step.stats.refine.certified as usize;
        self.hits += step.stats.shifted_hit as usize;
    }

    fn print(mut self, title: &str) {
        self.slowest.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (us, i, w, what) in self.slowest.iter().take(5) {
            println!(
                "slow step {i}: {us:.0} us, {w} units ({:.2} units/us), {what}",
                *w as f64 / us
            );
        }
        let work = &mut self.work;
        work.sort();
        println!(
            "work units: total {} median {} p99 {} max {}",
            work.iter().map(|&w| w as u64).sum::<u64>(),
            work[work.len() / 2],
            work[(work.len() - 1) * 99 / 100],
            work[work.len() - 1]
        );
        println!("disc stages held at the optimum: {:?}", self.disc_count);
        println!(
            "paths {:?}; admm iterations {}; last held disc stage by tenth of the horizon {:?}",
            self.paths, self.admm_iters, self.last_disc
        );
        self.solves.sort();
        self.times.sort_by(f64::total_cmp);
        let q = |v: &Vec<u32>, p: f64| v[((v.len() - 1) as f64 * p) as usize];
        let qt = |p: f64| self.times[((self.times.len() - 1) as f64 * p) as usize];
        println!(
            "{title}: steps {} shifted hits {} fails {}; solves median {} p99 {} max {}; joint {}; certificates {} certified {}; time median {:.1} p99 {:.1} max {:.1} us; worst gap {:.2e} viol {:.2e}",
            self.times.len(),
            self.hits,
            self.fails,
            q(&self.solves, 0.5),
            q(&self.solves, 0.99),
            q(&self.solves, 1.0),
            self.joint,
            self.certificates,
            self.certified,
            qt(0.5),
            qt(0.99),
            qt(1.0),
            self.worst_gap,
            self.worst_viol
        );
    }
}

fn run<const N: usize>(name: &str, alg: Algorithm, every: usize, soft: bool) {
    let tuning = Tuning::default();
    let drive = scenario::load(name, tuning.dt).unwrap();
    let scale: f64 = env_num("SCALE").unwrap_or(drive.default_scale);
    let refs = split::references(&drive, scale, &tuning.filter);
    let form = Formulation::new(&tuning, alg, N).with_soft_tilt_rate(soft);
    let problem = mca::online::hand_built(&form).unwrap();
    let settings = probe_settings(soft);
    let show: u32 = env_num("SHOW").unwrap_or(u32::MAX);
    let repeat: u32 = env_num("REPEAT").unwrap_or(1);
    let mut csv = std::env::var("CSV").ok().map(|p| {
        let mut f = std::io::BufWriter::new(std::fs::File::create(p).unwrap());
        use std::io::Write;
        writeln!(f, "{CSV_HEADER}").unwrap();
        f
    });
    let mut solver = Box::new(Solver::<f64, N>::new(problem, settings).unwrap());
    let mut r = Box::new(References::<f64, N>::default());
    let mut plant = ModelPlant::new(tuning.dt);
    let mut tally = Tally::default();
    for i in 0..drive.len() {
        let out = plant.output();
        let input = StepInput {
            x0: [out[0].state(), out[1].state()],
            preview: [refs[0].preview(i, N), refs[1].preview(i, N)],
        };
        for ax in 0..2 {
            for k in 0..N {
                r.f[ax][k] = input.preview[ax].f[k];
                r.a[ax][k] = input.preview[ax].a[k];
                r.g[ax][k] = input.preview[ax].g[k];
            }
        }
        // REPEAT=r: the least of r timings of this step, each from the same solver state.
        let mut least = f64::INFINITY;
        for _ in 1..repeat {
            let mut copy = solver.clone();
            let t = std::time::Instant::now();
            let _ = copy.step(&input.x0, &r);
            least = least.min(t.elapsed().as_secs_f64() * 1e6);
        }
        let t = std::time::Instant::now();
        let step = solver.step(&input.x0, &r);
        let us = least.min(t.elapsed().as_secs_f64() * 1e6);
        if let Some(csv) = csv.as_mut() {
            csv_row(csv, i, us, &step.stats);
        }
        tally.record(i, us, &step, &solver);
        if !step.status.is_solved() || step.stats.refine.solves >= show {
            tally.fails += !step.status.is_solved() as usize;
            if tally.fails < 10 && (step.stats.refine.solves < show || i % 7 == 0) {
                print_rounds(i, &step, &solver);
            }
        }
        if std::env::var("SHOW_AT").is_ok_and(|v| v.parse() == Ok(i)) {
            print_rounds(i, &step, &solver);
        }
        if every > 0 && i % every == 0 && step.status.is_solved() {
            let plan: Vec<f64> = solver
                .inputs()
                .iter()
                .flat_map(|ax| ax.iter().flatten().copied())
                .collect();
            let qp = form.condensed(&input);
            let z = mca::export::full_solution(&form, &input, &plan);
            let mut reference = tuning.reference_solver.clone();
            if let Some(eps) = env_num::<f64>("REF_EPS") {
                reference.eps = eps;
            }
            let rs = reference_solver::solve_qp(&qp, &reference);
            let obj = qp.objective(&z);
            // The measure: relative beyond Clarabel's 1e-9 absolute.
            let gap = ((obj - rs.objective).abs() - 1e-9).max(0.0) / rs.objective.abs().max(1e-12);
            let viol = qp.max_violation(&z);
            tally.worst_gap = tally.worst_gap.max(gap.abs());
            tally.worst_viol = tally.worst_viol.max(viol);
            if gap > 1e-6 || viol > 1e-7 {
                println!(
                    "step {i}: gap {gap:.2e} viol {viol:.2e} ref {:?} obj {obj:.6e} ref {:.6e} ref viol {:.2e} path {:?}",
                    rs.status,
                    rs.objective,
                    qp.max_violation(&rs.z),
                    step.stats.path
                );
            }
        }
        plant.step(step.command);
    }
    tally.print(&format!("{name} N={N} {} soft={soft}", alg.as_str()));
}

/// The f32 solver on the same loop (plant in f64): paths, solves, RMSE.
fn run32<const N: usize>(name: &str, alg: Algorithm, soft: bool) {
    let tuning = Tuning::default();
    let drive = scenario::load(name, tuning.dt).unwrap();
    let refs = split::references(&drive, drive.default_scale, &tuning.filter);
    let form = Formulation::new(&tuning, alg, N).with_soft_tilt_rate(soft);
    let data = mca_codegen::ProblemData::build(&form, &Default::default()).unwrap();
    let d32: &'static _ = Box::leak(Box::new(data.to_f32()));
    let mut settings = Settings::<f32> {
        soft_tilt_rate: soft,
        ..Settings::default()
    };
    if let Some(v) = env_num("BUDGET") {
        settings.work_budget = v;
    }
    let mut work = vec![];
    let mut solver = Box::new(Solver::<f32, N>::new(d32.problem(), settings).unwrap());
    let mut r = Box::new(References::<f32, N>::default());
    let mut plant = ModelPlant::new(tuning.dt);
    let mut paths = std::collections::BTreeMap::new();
    let mut solves = vec![];
    let mut se = 0.0;
    let mut csv = std::env::var("CSV").ok().map(|p| {
        let mut f = std::io::BufWriter::new(std::fs::File::create(p).unwrap());
        use std::io::Write;
        writeln!(f, "{CSV_HEADER}").unwrap();
        f
    });
    for i in 0..drive.len() {
        let out = plant.output();
        let x0 = [out[0].state(), out[1].state()].map(|x| x.map(|v| v as f32));
        for ax in 0..2 {
            let p = refs[ax].preview(i, N);
            for k in 0..N {
                r.f[ax][k] = p.f[k] as f32;
                r.a[ax][k] = p.a[k] as f32;
                r.g[ax][k] = p.g[k] as f32;
            }
            se += (out[ax].f - refs[ax].f[i]).powi(2);
        }
        let step = solver.step(&x0, &r);
        *paths
            .entry(format!("{:?}/{:?}", step.stats.path, step.status))
            .or_insert(0usize) += 1;
        if step.stats.path == mca_runtime::solver::Path::Admm
            && paths.get("Admm/SolvedInaccurate").copied().unwrap_or(0) <= 3
        {
            println!("step {i}: {:?}", step.stats);
            for r in solver.rounds() {
                println!("{}", round_line(r));
            }
        }
        if std::env::var("SHOW_AT").is_ok_and(|v| v.parse() == Ok(i)) {
            println!("step {i}: {:?}", step.stats);
            for r in solver.rounds() {
                println!("{}", round_line(r));
            }
        }
        solves.push(step.stats.refine.solves + step.stats.admm_iterations);
        work.push(step.stats.work);
        if let Some(f) = csv.as_mut() {
            csv_row(f, i, 0.0, &step.stats);
        }
        if std::env::var("DISC_TOP").is_ok() {
            let ws = solver.working_set();
            let top = (0..N).rev().find(|&k| ws.disc[k]).map_or(-1, |k| k as i64);
            let low = (0..N).find(|&k| ws.disc[k]).map_or(-1, |k| k as i64);
            println!(
                "disc_top {i} {low} {top} {}",
                ws.disc.iter().filter(|&&d| d).count()
            );
        }
        plant.step(step.command.map(|u| u.map(|v| v as f64)));
    }
    if let Some((i, w)) = work.iter().enumerate().max_by_key(|(_, w)| **w) {
        println!(
            "f32 dearest step {i}: {w} units; total {}",
            work.iter().map(|&w| w as u64).sum::<u64>()
        );
    }
    solves.sort();
    work.sort();
    println!(
        "f32 work units: median {} p99 {} max {}",
        work[work.len() / 2],
        work[(work.len() - 1) * 99 / 100],
        work[work.len() - 1]
    );
    println!(
        "f32 {name} N={N} {} soft={soft}: rmse {:.5}; work median {} p99 {} max {}; {paths:?}",
        alg.as_str(),
        (se / (2.0 * drive.len() as f64)).sqrt(),
        solves[solves.len() / 2],
        solves[solves.len() * 99 / 100],
        solves[solves.len() - 1]
    );
}

fn main() {
    if std::env::var("F32").is_ok() {
        let args: Vec<String> = std::env::args().collect();
        let name = args.get(1).map(|s| s.as_str()).unwrap_or("step");
        let alg = Algorithm::parse(args.get(3).map(|s| s.as_str()).unwrap_or("fs")).unwrap();
        let soft = args.get(5).is_some_and(|s| s == "soft");
        match args.get(2).map(|s| s.as_str()) {
            Some("25") => run32::<25>(name, alg, soft),
            _ => run32::<40>(name, alg, soft),
        }
        return;
    }
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(|s| s.as_str()).unwrap_or("step");
    let n: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(40);
    let alg = Algorithm::parse(args.get(3).map(|s| s.as_str()).unwrap_or("fs")).unwrap();
    let every: usize = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(50);
    let soft = args.get(5).is_some_and(|s| s == "soft");
    match n {
        25 => run::<25>(name, alg, every, soft),
        40 => run::<40>(name, alg, every, soft),
        100 => run::<100>(name, alg, every, soft),
        150 => run::<150>(name, alg, every, soft),
        _ => panic!("N"),
    }
}
#[allow(dead_code)]
fn disc_stats() {}
