//! `mca`: the command-line front end. Every failure ends in one line on stderr; bad input
//! (files, keys, values, names) exits with status 2, other failures with 1.

use clap::{Parser, Subcommand, ValueEnum};
use mca::preview::Preview;
use mca::scenario::{self, ScenarioError};
use mca::simulate::{self, Compensation, Cueing, PlantKind, SimConfig, SolverKind};
use mca::{scale, trace, Algorithm, Tuning};
use mca_codegen::TuningError;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "mca",
    version,
    about = "MPC motion cueing for driving-simulator motion platforms"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum AlgorithmArg {
    /// Frequency splitting (tracks f̂, â and Ĝ).
    Fs,
    /// The benchmark MPC (tracks f̂ only).
    Benchmark,
    /// The classical washout filter (the tuning's `[classical]`), no MPC.
    Classical,
}

impl AlgorithmArg {
    /// The cueing and, for the MPC, its formulation (the classical washout's is unused).
    fn split(self) -> (Cueing, Algorithm) {
        match self {
            AlgorithmArg::Fs => (Cueing::Mpc, Algorithm::FrequencySplitting),
            AlgorithmArg::Benchmark => (Cueing::Mpc, Algorithm::Benchmark),
            AlgorithmArg::Classical => (Cueing::Classical, Algorithm::FrequencySplitting),
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum SolverArg {
    /// The generated horizon-specific solver.
    Generated,
    /// Clarabel on every step.
    Reference,
}

#[derive(Clone, Copy, ValueEnum)]
enum PlantArg {
    /// The MPC's own triple-integrator model (exact g·sin θ).
    Model,
    /// The hexapod emulator.
    Emulator,
}

#[derive(Clone, Copy, ValueEnum)]
enum CompensationArg {
    /// A Smith predictor over the emulator's known delay and lag: the MPC plans from its
    /// command, corrected by what the platform model misses.
    Smith,
    /// The measured position and rate and the commanded acceleration, as they are.
    None,
}

#[derive(Clone, Copy, ValueEnum)]
enum SoftArg {
    /// The tuning's `soft_tilt_rate.mode` (by default: soft on the emulator, hard otherwise).
    Auto,
    /// Soft.
    On,
    /// Hard.
    Off,
}

#[derive(clap::Args)]
struct RunArgs {
    /// step, multisine, slalom, or the path of a drive CSV (t,a_long,a_lat).
    #[arg(long)]
    scenario: String,
    /// Algorithm.
    #[arg(long, value_enum, default_value = "fs")]
    algorithm: AlgorithmArg,
    /// Prediction horizon N, steps of dt.
    #[arg(long, default_value_t = 40)]
    horizon: usize,
    /// Solver for every step [default: reference for simulate, generated for export-qp].
    #[arg(long, value_enum)]
    solver: Option<SolverArg>,
    /// Plant of the closed loop.
    #[arg(long, value_enum, default_value = "model")]
    plant: PlantArg,
    /// The state the MPC is given on the emulator (the model plant has no lag).
    #[arg(long, value_enum, default_value = "smith")]
    compensation: CompensationArg,
    /// Tilt-rate bound: soft (slack δ, weight w_δ) or hard; auto = soft on the emulator only.
    #[arg(long, value_enum, default_value = "auto")]
    soft_tilt_rate: SoftArg,
    /// Scaling factor k (default: the tuning's, else the scenario's).
    #[arg(long)]
    scale: Option<f64>,
    /// Tuning file (default: mca.toml if present, else the paper's tuning).
    #[arg(long)]
    tuning: Option<PathBuf>,
    /// Cut-off of the frequency split, Hz, or `auto`: the frequency that splits the scaled
    /// reference's power equally between tilt and translation [default: the tuning's].
    #[arg(long)]
    cutoff: Option<String>,
    /// `known`: the drive is previewed over the horizon (the paper's setting); `none`: causal
    /// split, references held at their present value, running scale unless --scale is given.
    #[arg(long, value_enum, default_value = "known")]
    preview: PreviewArg,
    /// Solve each step R times from the same state; the least time is the step's (the first
    /// solve's result is used).
    #[arg(long, default_value_t = 1)]
    timing_repeats: usize,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum TiltRateArg {
    /// The tilt-rate bound as a hard limit.
    Hard,
    /// The soft bound (slack weight w_δ), as with the emulator.
    Soft,
}

#[derive(Clone, Copy, ValueEnum)]
enum PreviewArg {
    /// The drive is known in advance.
    Known,
    /// Not known: hold prediction, causal filtering, running scale.
    None,
}

#[derive(Subcommand)]
enum Command {
    /// Closed-loop simulation; writes OUT/summary.json and OUT/trace.csv.
    Simulate(RunArgs),
    /// The first K step QPs of a closed-loop run with their solutions; writes OUT/qps.jsonl.
    ExportQp {
        #[command(flatten)]
        run: RunArgs,
        /// Number of steps to export (from the start of the drive).
        #[arg(long, default_value_t = 10)]
        steps: usize,
    },
    /// Per-step solve times of the generated solver, Clarabel and (built with the `osqp`
    /// feature) OSQP on the same QP sequences, with accuracy and ratios; prints a Markdown
    /// table.
    Bench {
        /// Scenarios (step, multisine, slalom or drive CSVs), comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "step,multisine,slalom")]
        scenario: Vec<String>,
        /// Horizons, comma-separated (each must be generated).
        #[arg(long, value_delimiter = ',', default_value = "25,40,150")]
        horizon: Vec<usize>,
        /// Algorithm.
        #[arg(long, value_enum, default_value = "fs")]
        algorithm: AlgorithmArg,
        /// Only the first K steps of every drive.
        #[arg(long)]
        max_steps: Option<usize>,
        /// Tuning file (default: mca.toml if present).
        #[arg(long)]
        tuning: Option<PathBuf>,
        /// Also write OUT/bench.json and OUT/bench.md.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Solve each step R times from the same state; the least time is the step's.
        #[arg(long, default_value_t = 1)]
        timing_repeats: usize,
        /// Tilt-rate modes, comma-separated: hard, soft.
        #[arg(long, value_delimiter = ',', default_value = "hard")]
        tilt_rate: Vec<TiltRateArg>,
    },
    /// The paper's study and the steps past it as a report: OUT/report.md with PNG figures,
    /// the CSV behind every figure and table, and every run's summary and trace.
    Reproduce {
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Cut every drive to its first 10 s (a check of the pipeline, under a minute).
        #[arg(long)]
        quick: bool,
        /// Solver of every run.
        #[arg(long, value_enum, default_value = "generated")]
        solver: SolverArg,
        /// Tuning file (default: mca.toml if present).
        #[arg(long)]
        tuning: Option<PathBuf>,
    },
    /// The explicit tables in DIR (default tables/): check them against the tuning, or
    /// regenerate the stale ones.
    Tables {
        #[command(subcommand)]
        action: TablesAction,
    },
    /// The controller live: telemetry in over UDP, one MCP1 platform command out per step on
    /// a fixed clock; on exit (--duration, SIGINT, SIGTERM) washes out to neutral and writes
    /// OUT/summary.json and OUT/trace.csv.
    Serve(ServeArgs),
    /// Streams a drive (file or built-in scenario) as MCA1 packets in real time.
    Replay {
        /// Drive file (CSV, CarSim export, KITTI folder) or step, multisine, slalom.
        drive: String,
        /// Where to send the packets.
        #[arg(long)]
        to: std::net::SocketAddr,
        /// Resample to this rate, Hz [default: the file's own samples; 100 Hz for a
        /// built-in scenario].
        #[arg(long)]
        rate: Option<f64>,
        /// Playback speed (2 = twice real time).
        #[arg(long, default_value_t = 1.0)]
        speed: f64,
    },
    /// Prints the paper's scaling-factor recommendation for a scenario.
    RecommendScale {
        /// step, multisine, slalom, or a drive CSV.
        #[arg(long)]
        scenario: String,
        /// Tuning file (its limits enter the formula).
        #[arg(long)]
        tuning: Option<PathBuf>,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum InputArg {
    /// MCA1 (DESIGN.md).
    Mca1,
    /// BeamNG.drive's MotionSim packet (BNG1).
    Beamng,
    /// Live for Speed's OutSim packet (OutSim Opts 0).
    Outsim,
}

#[derive(Clone, Copy, ValueEnum)]
enum ResampleArg {
    /// The newest sample, held (no added delay).
    Hold,
    /// Linear between the two newest samples, one input period late.
    Linear,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum AxisArg {
    /// Longitudinal.
    Long,
    /// Lateral.
    Lat,
}

#[derive(clap::Args)]
struct ServeArgs {
    /// Address to receive telemetry on (port 0: any free port; the address is printed).
    #[arg(long)]
    listen: std::net::SocketAddr,
    /// Address to send the MCP1 commands to.
    #[arg(long)]
    send: std::net::SocketAddr,
    /// Prediction horizon N (a generated one).
    #[arg(long, default_value_t = 40)]
    horizon: usize,
    /// Algorithm.
    #[arg(long, value_enum, default_value = "fs")]
    algorithm: AlgorithmArg,
    /// Scaling factor k [default: the tuning's, else the running scale].
    #[arg(long)]
    scale: Option<f64>,
    /// Tuning file (default: mca.toml if present).
    #[arg(long)]
    tuning: Option<PathBuf>,
    /// Run this long, s, then wash out to neutral and exit [default: until SIGINT/SIGTERM].
    #[arg(long)]
    duration: Option<f64>,
    /// Output directory for summary.json and trace.csv.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Input packet format.
    #[arg(long, value_enum, default_value = "mca1")]
    input: InputArg,
    /// How samples are brought onto the controller's clock.
    #[arg(long, value_enum, default_value = "hold")]
    resample: ResampleArg,
    /// Input silence after which the platform washes out to neutral, ms.
    #[arg(long, default_value_t = 100.0)]
    watchdog_ms: f64,
    /// Time the cue fades back in over when the input returns, s.
    #[arg(long, default_value_t = 0.5)]
    resume_s: f64,
    /// Time constant of the return to neutral on input loss and at shutdown, s.
    #[arg(long, default_value_t = 0.5)]
    return_time_s: f64,
    /// Axes whose input sign is reversed, comma-separated: long, lat.
    #[arg(long, value_delimiter = ',')]
    flip: Vec<AxisArg>,
}

#[derive(Subcommand)]
enum TablesAction {
    /// Lists every table the tuning expects and whether it is fresh (computed for the problem
    /// the tuning poses); exits with status 1 if any is stale or missing.
    Check {
        /// Tuning file (default: mca.toml if present).
        #[arg(long)]
        tuning: Option<PathBuf>,
        /// Table folder.
        #[arg(long, default_value = "tables")]
        dir: PathBuf,
    },
    /// Trains the stale and missing tables anew into DIR, in parallel over horizons and
    /// algorithms, with a progress bar; fresh tables are left as they are.
    Regenerate {
        /// Tuning file (default: mca.toml if present).
        #[arg(long)]
        tuning: Option<PathBuf>,
        /// Table folder.
        #[arg(long, default_value = "tables")]
        dir: PathBuf,
    },
}

/// A failure, with the exit status it maps to.
#[derive(Debug, thiserror::Error)]
enum Error {
    #[error(transparent)]
    Tuning(#[from] TuningError),
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error("{0}")]
    Usage(String),
    #[error("{path}: {source}")]
    Output {
        path: PathBuf,
        source: std::io::Error,
    },
}

impl Error {
    fn exit_code(&self) -> u8 {
        match self {
            Error::Output { .. } => 1,
            _ => 2,
        }
    }
}

fn load_tuning(path: Option<&Path>) -> Result<Tuning, Error> {
    match path {
        Some(p) => Ok(Tuning::from_file(p)?),
        None if Path::new("mca.toml").exists() => Ok(Tuning::from_file(Path::new("mca.toml"))?),
        None => Ok(Tuning::default()),
    }
}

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

fn create_out(dir: &Path) -> Result<(), Error> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Output {
        path: dir.to_path_buf(),
        source,
    })
}

fn export_cmd(a: &RunArgs, steps: usize) -> Result<(), Error> {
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

fn simulate_cmd(a: &RunArgs) -> Result<(), Error> {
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

struct BenchArgs<'a> {
    scenarios: &'a [String],
    horizons: &'a [usize],
    algorithm: AlgorithmArg,
    max_steps: Option<usize>,
    tuning: Option<&'a Path>,
    out: Option<&'a Path>,
    repeats: usize,
    tilt_rate: &'a [TiltRateArg],
}

fn bench_cmd(a: BenchArgs) -> Result<(), Error> {
    let tuning = load_tuning(a.tuning)?;
    let algorithm = match a.algorithm.split() {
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
        algorithm,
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
fn tables_check(tuning: Option<&Path>, dir: &Path) -> Result<bool, Error> {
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
fn tables_regenerate(tuning: Option<&Path>, dir: &Path) -> Result<(), Error> {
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

fn recommend_cmd(spec: &str, tuning: Option<&Path>) -> Result<(), Error> {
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

fn reproduce_cmd(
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

fn serve_cmd(a: &ServeArgs) -> Result<(), Error> {
    use mca::live::serve::{self, Endpoints};
    use mca::live::{InputFormat, LiveController};
    use std::sync::atomic::AtomicBool;
    use std::sync::Arc;
    let tuning = load_tuning(a.tuning.as_deref())?;
    check_serve_args(a)?;
    let (cueing, algorithm) = a.algorithm.split();
    let cfg = SimConfig {
        cueing,
        algorithm,
        horizon: a.horizon,
        solver: SolverKind::Generated,
        scale: a.scale,
        preview: Preview::None,
        ..SimConfig::reference(Algorithm::FrequencySplitting, a.horizon)
    };
    let cfg = SimConfig { tuning, ..cfg };
    let format = match a.input {
        InputArg::Mca1 => InputFormat::Mca1,
        InputArg::Beamng => InputFormat::BeamNg,
        InputArg::Outsim => InputFormat::OutSim,
    };
    let ends = Endpoints {
        listen: a.listen,
        send: a.send,
        format,
        duration: a.duration,
    };
    let stop = Arc::new(AtomicBool::new(false));
    stop_on_signals(&stop)?;
    let controller = LiveController::new(&cfg, live_settings(a)).map_err(|e| Error::Usage(e.0))?;
    let socket = serve::bind(a.listen).map_err(|e| Error::Usage(e.to_string()))?;
    let listened = socket.local_addr().map_or(a.listen, |l| l);
    println!(
        "mca serve: listening on {listened} ({}), sending MCP1 to {} every {} s",
        format.as_str(),
        a.send,
        cfg.tuning.dt
    );
    let _ = std::io::stdout().flush();
    let run =
        serve::serve(socket, &ends, controller, stop).map_err(|e| Error::Usage(e.to_string()))?;
    let name = format!("live {} {listened}", format.as_str());
    let summary = mca::live::summary::LiveSummary::new(&run, &cfg, format, &name);
    if let Some(dir) = &a.out {
        write_live_run(dir, &run, &summary)?;
    }
    let s = &summary;
    println!(
        "mca serve: {} steps, {} packets in ({} lost, {} invalid), {} watchdog events, {} deadline misses; latency median {:.0} µs, p99 {:.0} µs; rmse total {:.4} m/s²; hard-limit violations {}; tilt-rate exceedance {} steps; ended {}",
        s.run.steps,
        s.packets_in,
        s.packets_lost,
        s.packets_invalid,
        s.watchdog_events,
        s.run.deadline_misses,
        s.latency_us_median,
        s.latency_us_p99,
        s.run.rmse_total,
        s.run.constraint_violations,
        s.run.tilt_rate_exceedance_steps,
        s.final_status
    );
    Ok(())
}

/// `mca serve`'s numeric options, each finite and in its range.
fn check_serve_args(a: &ServeArgs) -> Result<(), Error> {
    if let Some(k) = a.scale {
        if !(k.is_finite() && k > 0.0) {
            return Err(Error::Usage(format!(
                "--scale {k}: must be a finite number > 0"
            )));
        }
    }
    if let Some(d) = a.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(Error::Usage(format!(
                "--duration {d}: must be a finite number of seconds > 0"
            )));
        }
    }
    if !(a.watchdog_ms.is_finite() && a.watchdog_ms > 0.0) {
        return Err(Error::Usage(format!(
            "--watchdog-ms {}: must be a finite number > 0",
            a.watchdog_ms
        )));
    }
    if !(a.resume_s.is_finite() && a.resume_s >= 0.0) {
        return Err(Error::Usage(format!(
            "--resume-s {}: must be a finite number ≥ 0",
            a.resume_s
        )));
    }
    if !(a.return_time_s.is_finite() && a.return_time_s > 0.0) {
        return Err(Error::Usage(format!(
            "--return-time-s {}: must be a finite number > 0",
            a.return_time_s
        )));
    }
    Ok(())
}

/// The live controller's settings from `mca serve`'s options.
fn live_settings(a: &ServeArgs) -> mca::live::LiveSettings {
    use mca::live::{LiveSettings, Resample};
    LiveSettings {
        watchdog_s: a.watchdog_ms * 1e-3,
        resume_s: a.resume_s,
        return_time_s: a.return_time_s,
        resample: match a.resample {
            ResampleArg::Hold => Resample::Hold,
            ResampleArg::Linear => Resample::Linear,
        },
        flip: [
            a.flip.contains(&AxisArg::Long),
            a.flip.contains(&AxisArg::Lat),
        ],
        ..LiveSettings::default()
    }
}

/// SIGINT and SIGTERM set `stop` (the platform then washes out to neutral); a second signal
/// while it washes out ends the process at once.
fn stop_on_signals(stop: &std::sync::Arc<std::sync::atomic::AtomicBool>) -> Result<(), Error> {
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let registered = signal_hook::flag::register_conditional_shutdown(sig, 130, stop.clone())
            .and_then(|_| signal_hook::flag::register(sig, stop.clone()));
        if let Err(e) = registered {
            return Err(Error::Output {
                path: PathBuf::from("signal handler"),
                source: e,
            });
        }
    }
    Ok(())
}

/// Writes a live run's `trace.csv` (with the live status, gain and scale per step) and
/// `summary.json` into `dir`.
fn write_live_run(
    dir: &Path,
    run: &mca::live::serve::LiveRun,
    summary: &mca::live::summary::LiveSummary,
) -> Result<(), Error> {
    create_out(dir)?;
    let path = dir.join("trace.csv");
    let steps = &run.steps;
    trace::write_trace_with(&path, &run.rows(), &["live_status", "gain", "scale"], |i| {
        vec![
            steps[i].command.status.as_str().to_string(),
            format!("{:.6}", steps[i].gain),
            format!("{:.6}", steps[i].scale),
        ]
    })
    .map_err(|source| Error::Output {
        path: path.clone(),
        source,
    })?;
    let path = dir.join("summary.json");
    let text = serde_json::to_string_pretty(summary).map_err(std::io::Error::other);
    text.and_then(|t| std::fs::write(&path, t + "\n"))
        .map_err(|source| Error::Output { path, source })
}

fn replay_cmd(
    drive: &str,
    to: std::net::SocketAddr,
    rate: Option<f64>,
    speed: f64,
) -> Result<(), Error> {
    use std::sync::atomic::AtomicBool;
    if let Some(r) = rate {
        if !(r.is_finite() && r > 0.0 && r <= 10_000.0) {
            return Err(Error::Usage(format!(
                "--rate {r}: must be a rate in Hz in (0, 10000]"
            )));
        }
    }
    if !(speed.is_finite() && speed > 0.0) {
        return Err(Error::Usage(format!(
            "--speed {speed}: must be a finite number > 0"
        )));
    }
    let samples = mca::live::replay::samples(drive, rate)?;
    let stop = AtomicBool::new(false);
    let sent =
        mca::live::replay::replay(&samples, to, speed, &stop).map_err(|source| Error::Output {
            path: PathBuf::from(format!("--to {to}")),
            source,
        })?;
    println!("mca replay: sent {sent} MCA1 packets of {drive} to {to}");
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Simulate(a) => simulate_cmd(a),
        Command::ExportQp { run, steps } => export_cmd(run, *steps),
        Command::Bench {
            scenario,
            horizon,
            algorithm,
            max_steps,
            tuning,
            out,
            timing_repeats,
            tilt_rate,
        } => bench_cmd(BenchArgs {
            scenarios: scenario,
            horizons: horizon,
            algorithm: *algorithm,
            max_steps: *max_steps,
            tuning: tuning.as_deref(),
            out: out.as_deref(),
            repeats: *timing_repeats,
            tilt_rate,
        }),
        Command::Serve(a) => serve_cmd(a),
        Command::Replay {
            drive,
            to,
            rate,
            speed,
        } => replay_cmd(drive, *to, *rate, *speed),
        Command::RecommendScale { scenario, tuning } => recommend_cmd(scenario, tuning.as_deref()),
        Command::Tables {
            action: TablesAction::Check { tuning, dir },
        } => match tables_check(tuning.as_deref(), dir) {
            Ok(true) => Ok(()),
            Ok(false) => return ExitCode::from(1),
            Err(e) => Err(e),
        },
        Command::Tables {
            action: TablesAction::Regenerate { tuning, dir },
        } => tables_regenerate(tuning.as_deref(), dir),
        Command::Reproduce {
            out,
            quick,
            solver,
            tuning,
        } => reproduce_cmd(out, *quick, *solver, tuning.as_deref()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("mca: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
