//! The offline commands: simulate, export-qp, bench, tables, recommend-scale, reproduce.

use super::args::*;
use super::error::Error;
use mca::preview::Preview;
use mca::scenario;
use mca::simulate::{self, Compensation, Cueing, PlantKind, SimConfig, SolverKind};
use mca::{scale, trace, Tuning};
use std::io::Write;
use std::path::Path;

/// The tuning: the file given, else `mca.toml` if present, else the paper's.
pub(crate) fn load_tuning(path: Option<&Path>) -> Result<Tuning, Error> {
    match path {
        Some(p) => Ok(Tuning::from_file(p)?),
        None if Path::new("mca.toml").exists() => Ok(Tuning::from_file(Path::new("mca.toml"))?),
        None => Ok(Tuning::default()),
    }
}

/// The run a `simulate` or `export-qp` command asks for, and its drive.
fn config(a: &RunArgs, default_solver: SolverKind) -> Result<(SimConfig, scenario::Drive), Error> {
    let tuning = load_tuning(a.tuning.as_deref())?;
    if !(2..=1000).contains(&a.horizon) {
        return Err(Error::Usage(format!(
            "--horizon {}: must be between 2 and 1000 steps",
            a.horizon
        )));
    }
    if let Some(k) = a.scale {
        if !(k.is_finite() && k > 0.0) {
            return Err(Error::Usage(format!(
                "--scale {k}: must be a finite number > 0"
            )));
        }
    }
    if a.timing_repeats == 0 {
        return Err(Error::Usage(
            "--timing-repeats 0: must be at least 1".into(),
        ));
    }
    let drive = scenario::load(&a.scenario, tuning.dt)?;
    let preview = match a.preview {
        PreviewArg::Known => Preview::Known,
        PreviewArg::None => Preview::None,
    };
    let mut tuning = tuning;
    if let Some(c) = &a.cutoff {
        tuning.filter.cutoff_hz = cutoff(c, &drive, preview, &tuning)?;
    }
    let (cueing, algorithm) = a.algorithm.split();
    let cfg = SimConfig {
        tuning,
        cueing,
        algorithm,
        horizon: a.horizon,
        solver: match a.solver {
            Some(SolverArg::Generated) => SolverKind::Generated,
            Some(SolverArg::Reference) => SolverKind::Reference,
            None => default_solver,
        },
        plant: match a.plant {
            PlantArg::Model => PlantKind::Model,
            PlantArg::Emulator => PlantKind::Emulator,
        },
        compensation: match a.compensation {
            CompensationArg::Smith => Compensation::Smith,
            CompensationArg::None => Compensation::None,
        },
        scale: a.scale,
        max_steps: None,
        soft_tilt_rate: match a.soft_tilt_rate {
            SoftArg::Auto => None,
            SoftArg::On => Some(true),
            SoftArg::Off => Some(false),
        },
        preview,
        timing_repeats: a.timing_repeats,
    };
    Ok((cfg, drive))
}

/// The `--cutoff` value: a frequency below Nyquist, or `auto` (equal-power split of the drive).
fn cutoff(arg: &str, drive: &scenario::Drive, preview: Preview, t: &Tuning) -> Result<f64, Error> {
    let nyquist = 0.5 / t.dt;
    if arg == "auto" {
        if preview == Preview::None {
            return Err(Error::Usage(
                "--cutoff auto needs the whole drive's spectrum, which --preview none does not know; give a frequency in Hz"
                    .into(),
            ));
        }
        return mca::spectrum::drive_cutoff(drive)
            .filter(|f| *f < nyquist)
            .ok_or_else(|| {
                Error::Usage(format!(
                    "--cutoff auto: the drive `{}` has no power to split",
                    drive.name
                ))
            });
    }
    match arg.parse::<f64>() {
        Ok(f) if f.is_finite() && f > 0.0 && f < nyquist => Ok(f),
        _ => Err(Error::Usage(format!(
            "--cutoff {arg}: must be `auto` or a frequency in Hz in (0, {nyquist})"
        ))),
    }
}

/// Creates the output directory `dir` (and its parents).
pub(crate) fn create_out(dir: &Path) -> Result<(), Error> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Output {
        path: dir.to_path_buf(),
        source,
    })
}

/// `mca export-qp`: the first `steps` step QPs of the run with their solutions, as `qps.jsonl`.
pub(crate) fn export_cmd(a: &RunArgs, steps: usize) -> Result<(), Error> {
    if steps == 0 {
        return Err(Error::Usage("--steps 0: must be at least 1".into()));
    }
    let (mut cfg, drive) = config(a, SolverKind::Generated)?;
    if cfg.cueing == Cueing::Classical {
        return Err(Error::Usage(
            "--algorithm classical: the classical washout solves no QP to export".into(),
        ));
    }
    cfg.max_steps = Some(steps);
    create_out(&a.out)?;
    let path = a.out.join("qps.jsonl");
    let io_err = |source| Error::Output {
        path: path.clone(),
        source,
    };
    let file = std::fs::File::create(&path).map_err(io_err)?;
    let mut w = std::io::BufWriter::new(file);
    let mut failed: Option<std::io::Error> = None;
    let mut written = 0usize;
    let mut observer = |form: &mca::Formulation,
                        input: &mca_codegen::StepInput,
                        plan: &[f64],
                        time_us: f64,
                        iterations: u32| {
        if failed.is_some() {
            return;
        }
        let rec = mca::export::record(form, input, plan, time_us, iterations);
        let line = serde_json::to_string(&rec).map_err(std::io::Error::other);
        match line.and_then(|l| writeln!(w, "{l}")) {
            Ok(()) => written += 1,
            Err(e) => failed = Some(e),
        }
    };
    simulate::simulate_observed(&drive, &cfg, &mut observer).map_err(|e| Error::Usage(e.0))?;
    if let Some(e) = failed {
        return Err(io_err(e));
    }
    w.flush().map_err(io_err)?;
    println!(
        "{} {} N={} {}: wrote {} QPs to {}",
        drive.name,
        cfg.algorithm.as_str(),
        cfg.horizon,
        cfg.solver.as_str(),
        written,
        path.display()
    );
    Ok(())
}

/// `mca simulate`: the closed-loop run, as `summary.json` and `trace.csv`.
pub(crate) fn simulate_cmd(a: &RunArgs) -> Result<(), Error> {
    let (cfg, drive) = config(a, SolverKind::Reference)?;
    let result = simulate::simulate(&drive, &cfg).map_err(|e| Error::Usage(e.0))?;
    create_out(&a.out)?;
    let out = |name: &str| a.out.join(name);
    trace::write_trace(&out("trace.csv"), &result.trace).map_err(|source| Error::Output {
        path: out("trace.csv"),
        source,
    })?;
    trace::write_summary(&out("summary.json"), &result.summary).map_err(|source| {
        Error::Output {
            path: out("summary.json"),
            source,
        }
    })?;
    let s = &result.summary;
    println!(
        "{} {} N={} k={}: rmse long {:.4} lat {:.4} total {:.4} m/s²; hard-limit violations {}; tilt-rate exceedance {} steps; failures {}; solve median {:.0} µs; wrote {}",
        s.scenario,
        s.algorithm,
        s.horizon,
        s.scale,
        s.rmse_long,
        s.rmse_lat,
        s.rmse_total,
        s.constraint_violations,
        s.tilt_rate_exceedance_steps,
        s.solver_failures,
        s.solve_time_median_us,
        a.out.display()
    );
    if s.input_faults.any() {
        eprintln!(
            "warning: {}: input faults: {} (summary.json: input_faults)",
            s.scenario,
            s.input_faults.describe()
        );
    }
    Ok(())
}

pub(crate) struct BenchArgs<'a> {
    pub(crate) scenarios: &'a [String],
    pub(crate) horizons: &'a [usize],
    pub(crate) algorithms: &'a [AlgorithmArg],
    pub(crate) max_steps: Option<usize>,
    pub(crate) tuning: Option<&'a Path>,
    pub(crate) out: Option<&'a Path>,
    pub(crate) repeats: usize,
    pub(crate) tilt_rate: &'a [TiltRateArg],
}

/// `mca bench`: the solvers on the same steps, timed and scored the same way.
pub(crate) fn bench_cmd(a: BenchArgs) -> Result<(), Error> {
    let tuning = load_tuning(a.tuning)?;
    let mut algorithms = Vec::new();
    for arg in a.algorithms {
        let algorithm = match arg.split() {
            (Cueing::Mpc, algorithm) => algorithm,
            (Cueing::Classical, _) => {
                return Err(Error::Usage(
                    "--algorithm classical: mca bench compares the MPC's solvers; the classical washout has none (run it with mca simulate)".into(),
                ))
            }
        };
        for &n in a.horizons {
            if !mca::generated::GENERATED.contains(&(algorithm.as_str(), n)) {
                return Err(Error::Usage(format!(
                    "--horizon {n}: not generated (this build has {:?})",
                    mca::generated::HORIZONS
                )));
            }
        }
        algorithms.push(algorithm);
    }
    if a.max_steps == Some(0) {
        return Err(Error::Usage("--max-steps 0: must be at least 1".into()));
    }
    if a.repeats == 0 {
        return Err(Error::Usage(
            "--timing-repeats 0: must be at least 1".into(),
        ));
    }
    let drives = a
        .scenarios
        .iter()
        .map(|s| scenario::load(s, tuning.dt))
        .collect::<Result<Vec<_>, _>>()?;
    let started = std::time::Instant::now();
    let settings = mca::bench::BenchSettings {
        algorithms,
        horizons: a.horizons.to_vec(),
        max_steps: a.max_steps,
        repeats: a.repeats,
        soft: a
            .tilt_rate
            .iter()
            .map(|t| *t == TiltRateArg::Soft)
            .collect(),
    };
    let rows = mca::bench::run(&tuning, &drives, &settings, |what| {
        eprintln!(
            "mca bench: {what} ({:.0} s)",
            started.elapsed().as_secs_f64()
        )
    });
    let table = mca::bench::table(&rows);
    println!("{table}");
    if let Some(dir) = a.out {
        create_out(dir)?;
        let write = |name: &str, text: String| {
            let path = dir.join(name);
            std::fs::write(&path, text).map_err(|source| Error::Output { path, source })
        };
        write("bench.md", table)?;
        write(
            "bench.json",
            serde_json::to_string_pretty(&rows).unwrap_or_default(),
        )?;
    }
    Ok(())
}

/// `mca tables check`: true when every trainable table is fresh.
pub(crate) fn tables_check(tuning: Option<&Path>, dir: &Path) -> Result<bool, Error> {
    use mca_codegen::table::{self, Freshness};
    let tuning = load_tuning(tuning)?;
    let list = table::expected(&tuning, dir).map_err(|e| Error::Usage(e.to_string()))?;
    let mut fresh = true;
    for (e, _) in &list {
        let state = table::freshness(e);
        let word = match state {
            Freshness::Fresh => "fresh",
            Freshness::Stale => "stale",
            Freshness::Missing => "missing",
            Freshness::Untrainable => "no table (horizon not trainable)",
        };
        fresh &= matches!(state, Freshness::Fresh | Freshness::Untrainable);
        println!("{}  {word}", e.path.display());
    }
    Ok(fresh)
}

/// `mca tables regenerate`: trains the stale and missing tables into `dir`.
pub(crate) fn tables_regenerate(tuning: Option<&Path>, dir: &Path) -> Result<(), Error> {
    use mca_codegen::table::{self, Freshness};
    use mca_codegen::training::TrainingSettings;
    use std::io::IsTerminal;
    let tuning = load_tuning(tuning)?;
    create_out(dir)?;
    let list = table::expected(&tuning, dir).map_err(|e| Error::Usage(e.to_string()))?;
    let bar = indicatif::ProgressBar::new(list.len() as u64);
    if !std::io::stderr().is_terminal() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} tables {msg} ({elapsed})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let started = std::time::Instant::now();
    let done = table::prepare(
        &tuning,
        dir,
        dir,
        &TrainingSettings::default(),
        threads,
        &|e| {
            bar.set_message(table::file_name(e.n, e.algorithm));
            bar.inc(1);
        },
    )
    .map_err(|e| Error::Output {
        path: dir.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    })?;
    bar.finish_and_clear();
    let mut trained = 0;
    for (p, _, _) in &done {
        if matches!(p.before, Freshness::Stale | Freshness::Missing) && p.used.is_some() {
            trained += 1;
            println!("{}  regenerated", p.expected.path.display());
        }
    }
    println!(
        "{trained} of {} tables regenerated in {:.0} s",
        done.len(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// `mca recommend-scale`: the paper's scaling-factor recommendation for a drive, per axis.
pub(crate) fn recommend_cmd(spec: &str, tuning: Option<&Path>) -> Result<(), Error> {
    let tuning = load_tuning(tuning)?;
    let drive = scenario::load(spec, tuning.dt)?;
    let [long, lat, both] = scale::recommend_drive(&drive, &tuning.limits);
    println!(
        "scenario {} ({} s at dt = {} s)",
        drive.name,
        drive.duration(),
        drive.dt
    );
    println!(
        "{:<6} {:>10} {:>12} {:>8} {:>8} {:>10}",
        "axis", "max|f|", "max|df/dt|", "k_theta", "k_omega", "suggested"
    );
    for (name, r) in [("long", long), ("lat", lat), ("both", both)] {
        println!(
            "{:<6} {:>10.4} {:>12.4} {:>8.4} {:>8.4} {:>10.4}",
            name, r.max_f, r.max_df, r.k_theta, r.k_omega, r.suggested
        );
    }
    println!(
        "suggested scale k = {:.4} (the smaller of k_theta and k_omega over both axes)",
        both.suggested
    );
    Ok(())
}

/// `mca reproduce`: the paper's study and its extensions, as a report with figures.
pub(crate) fn reproduce_cmd(
    out: &Path,
    quick: bool,
    solver: SolverArg,
    tuning: Option<&Path>,
) -> Result<(), Error> {
    use mca::report::{self, ReportError, StudySettings};
    use std::io::IsTerminal;
    let settings = StudySettings {
        out: out.to_path_buf(),
        quick,
        solver: match solver {
            SolverArg::Generated => SolverKind::Generated,
            SolverArg::Reference => SolverKind::Reference,
        },
        tuning: load_tuning(tuning)?,
        progress: std::io::stderr().is_terminal(),
    };
    create_out(out)?;
    let done = report::reproduce(&settings).map_err(|e| match e {
        ReportError::NotAvailable(n) => Error::Usage(n.0),
        ReportError::Io { path, source } => Error::Output { path, source },
        other => Error::Output {
            path: out.to_path_buf(),
            source: std::io::Error::other(other.to_string()),
        },
    })?;
    println!(
        "{} runs, {} figures in {:.0} s; wrote {}",
        done.runs,
        done.figures.len(),
        done.elapsed_s,
        done.report.display()
    );
    Ok(())
}
