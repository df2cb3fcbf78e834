//! `mca reproduce`: the paper's study, and the steps past it that its "limitations and future
//! work" point to, as one command that writes a report with figures.
//!
//! What it runs (all closed loops at dt = 0.01 s; the solver is the generated one unless
//! asked otherwise):
//!
//! 1. the three scenarios × two algorithms at N = 40 on the model plant, with the paper's
//!    RMSEs beside ours, one figure per scenario and axis in the paper's style;
//! 2. the prediction-horizon study on the real-drive stand-in (the synthetic slalom) at
//!    k = 0.15 for N = 25 … 150, RMSE and computation time, the paper's ACADO figures beside;
//! 3. the perceived-motion metrics of the vestibular model (crate::vestibular) for 1;
//! 4. the same six runs on the hexapod emulator;
//! 5. the cut-off chosen by power spectrum (crate::spectrum) against 0.5 Hz;
//! 6. operation without a known drive (crate::preview), at the scenario's scale and with the
//!    running scale;
//! 7. the adaptive washout weight curves and the scale recommendation of each scenario;
//! 8. the classical washout filter (crate::classical) against both MPCs, on both plants.
//!
//! Output: `report.md`, `figures/*.png` each with the `.csv` of its plotted numbers,
//! `tables/*.csv` (one per table of the report), `runs/<group>/<run>/{summary.json,trace.csv}`
//! and `summaries.json`. `quick` cuts every drive to its first [`QUICK_STEPS`] steps, which
//! is for checking the pipeline, not for reading the numbers.

mod classical;
mod cutoff;
mod emulator;
mod horizon;
mod paper;
pub mod plot;
mod preview;
mod scale_recommendation;
mod washout_weights;

use crate::preview::Preview;
use crate::scale;
use crate::scenario::{self, Drive};
use crate::simulate::{self, Cueing, NotAvailable, PlantKind, SimConfig, SimResult, SolverKind};
use crate::vestibular::Otolith;
use crate::{spectrum, trace};
use mca_codegen::{washout, Algorithm, Tuning};
use plot::{colors, Panel, PlotError, Series};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use cutoff::cutoff_section;
use emulator::emulator_section;
use horizon::horizon_section;
use paper::{paper_section, perceived_section, perceived_series, series_of};
use preview::preview_section;
use scale_recommendation::scale_section;
use washout_weights::washout_section;

/// Steps each drive is cut to with `quick` (10 s).
pub const QUICK_STEPS: usize = 1000;
/// Horizons of the paper's study, steps.
pub const HORIZONS: [usize; 7] = [25, 30, 35, 40, 50, 100, 150];
/// Scale of the paper's horizon study.
pub const HORIZON_SCALE: f64 = 0.15;
/// Horizon of the rest of the study.
pub const MAIN_HORIZON: usize = 40;

/// The paper's RMSE of specific force at N = 40 (benchmark, frequency splitting), m/s²; per
/// axis for the step and the multisine, total for the real drive.
pub const PAPER_RMSE: [(&str, f64, f64); 3] = [
    ("step", 0.0657, 0.0557),
    ("multisine", 0.0882, 0.0085),
    ("slalom", 0.2165, 0.2031),
];

/// A row of the paper's horizon table (its real drive at k = 0.15, ACADO): N, then for the
/// benchmark and for frequency splitting RMSE long, lat, total (m/s²) and the computation
/// time of the 50 s drive (s).
#[derive(Clone, Copy, Debug)]
pub struct PaperHorizonRow {
    /// Horizon, steps.
    pub n: usize,
    /// Benchmark: RMSE long, lat, total, time.
    pub benchmark: [f64; 4],
    /// Frequency splitting: RMSE long, lat, total, time.
    pub fs: [f64; 4],
}

/// The paper's horizon table.
pub const PAPER_HORIZON: [PaperHorizonRow; 7] = [
    PaperHorizonRow {
        n: 25,
        benchmark: [0.0295, 0.1037, 0.1078, 18.2],
        fs: [0.0186, 0.0599, 0.0627, 18.5],
    },
    PaperHorizonRow {
        n: 30,
        benchmark: [0.0096, 0.0619, 0.0626, 30.7],
        fs: [0.0179, 0.0575, 0.0602, 28.3],
    },
    PaperHorizonRow {
        n: 35,
        benchmark: [0.0075, 0.0526, 0.0531, 48.6],
        fs: [0.0174, 0.0432, 0.0466, 39.2],
    },
    PaperHorizonRow {
        n: 40,
        benchmark: [0.0075, 0.0540, 0.0545, 67.0],
        fs: [0.0170, 0.0426, 0.0459, 48.0],
    },
    PaperHorizonRow {
        n: 50,
        benchmark: [0.0067, 0.0465, 0.0470, 128.6],
        fs: [0.0152, 0.0404, 0.0432, 68.0],
    },
    PaperHorizonRow {
        n: 100,
        benchmark: [0.0064, 0.0298, 0.0305, 1495.8],
        fs: [0.0073, 0.0263, 0.0273, 1106.7],
    },
    PaperHorizonRow {
        n: 150,
        benchmark: [0.0064, 0.0147, 0.0160, 4690.0],
        fs: [0.0062, 0.0168, 0.0179, 2885.9],
    },
];

/// What `mca reproduce` is asked to do.
#[derive(Clone, Debug)]
pub struct StudySettings {
    /// Output directory.
    pub out: PathBuf,
    /// Cut every drive to [`QUICK_STEPS`] steps (a pipeline check for CI).
    pub quick: bool,
    /// Solver of every run.
    pub solver: SolverKind,
    /// Tuning.
    pub tuning: Tuning,
    /// Draw a progress bar on stderr (the CLI sets it when stderr is a terminal).
    pub progress: bool,
}

/// A failure of the study.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A run could not be set up (e.g. a horizon that is not generated).
    #[error(transparent)]
    NotAvailable(#[from] NotAvailable),
    /// A figure failed.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// A file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
}

/// What the study wrote.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// `report.md`.
    pub report: PathBuf,
    /// Every figure (PNG).
    pub figures: Vec<PathBuf>,
    /// Closed-loop runs made.
    pub runs: usize,
    /// Wall-clock time of the study, s.
    pub elapsed_s: f64,
}

/// One closed-loop run of the study.
struct Job {
    group: &'static str,
    id: String,
    drive: Drive,
    cfg: SimConfig,
}

/// A finished run.
struct Done {
    group: &'static str,
    id: String,
    result: SimResult,
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.into(),
        source,
    }
}

fn write(path: &Path, text: &str) -> Result<(), ReportError> {
    std::fs::write(path, text).map_err(io_err(path))
}

fn mkdir(path: &Path) -> Result<(), ReportError> {
    std::fs::create_dir_all(path).map_err(io_err(path))
}

/// Writes rows as CSV (the first row is the header).
fn write_csv(path: &Path, rows: &[Vec<String>]) -> Result<(), ReportError> {
    let mut w = csv::Writer::from_path(path).map_err(|e| io_err(path)(e.into()))?;
    for r in rows {
        w.write_record(r).map_err(|e| io_err(path)(e.into()))?;
    }
    w.flush().map_err(io_err(path))
}

/// A Markdown table from the same rows.
fn markdown(rows: &[Vec<String>]) -> String {
    let mut s = String::new();
    for (i, r) in rows.iter().enumerate() {
        let _ = writeln!(s, "| {} |", r.join(" | "));
        if i == 0 {
            let _ = writeln!(s, "|{}", "---|".repeat(r.len()));
        }
    }
    s
}

fn alg_name(a: Algorithm) -> &'static str {
    match a {
        Algorithm::Benchmark => "benchmark",
        Algorithm::FrequencySplitting => "fs",
    }
}

const ALGORITHMS: [Algorithm; 2] = [Algorithm::Benchmark, Algorithm::FrequencySplitting];

/// The study's runs: those that may run side by side (the paper's scenarios on both plants,
/// the classical washout, the cut-off by spectrum, operation without preview), and the
/// horizon study, run one at a time for its timing.
fn study_jobs(
    drives: &[Drive],
    base: &dyn Fn(Algorithm, usize) -> SimConfig,
    dt: f64,
) -> Result<(Vec<Job>, Vec<Job>), ReportError> {
    let mut parallel: Vec<Job> = Vec::new();
    let mut sequential: Vec<Job> = Vec::new();
    for d in drives {
        for a in ALGORITHMS {
            parallel.push(Job {
                group: "paper",
                id: format!("{}_{}", d.name, alg_name(a)),
                drive: d.clone(),
                cfg: base(a, MAIN_HORIZON),
            });
            parallel.push(Job {
                group: "emulator",
                id: format!("{}_{}", d.name, alg_name(a)),
                drive: d.clone(),
                cfg: SimConfig {
                    plant: PlantKind::Emulator,
                    ..base(a, MAIN_HORIZON)
                },
            });
        }
        for plant in [PlantKind::Model, PlantKind::Emulator] {
            parallel.push(Job {
                group: "classical",
                id: format!("{}_{}", d.name, plant.as_str()),
                drive: d.clone(),
                cfg: SimConfig {
                    cueing: Cueing::Classical,
                    plant,
                    ..base(Algorithm::FrequencySplitting, MAIN_HORIZON)
                },
            });
        }
        let fs = base(Algorithm::FrequencySplitting, MAIN_HORIZON);
        if let Some(fc) = spectrum::drive_cutoff(d).filter(|f| *f < 0.5 / dt) {
            let mut tuning = fs.tuning.clone();
            tuning.filter.cutoff_hz = fc;
            parallel.push(Job {
                group: "cutoff",
                id: format!("{}_fs_auto", d.name),
                drive: d.clone(),
                cfg: SimConfig {
                    tuning,
                    ..fs.clone()
                },
            });
        }
        for (variant, scale) in [("fixed", Some(d.default_scale)), ("running", None)] {
            parallel.push(Job {
                group: "preview",
                id: format!("{}_fs_none_{variant}", d.name),
                drive: d.clone(),
                cfg: SimConfig {
                    preview: Preview::None,
                    scale,
                    ..fs.clone()
                },
            });
        }
    }
    let slalom = drives
        .iter()
        .find(|d| d.name == "slalom")
        .cloned()
        .ok_or_else(|| NotAvailable("the slalom scenario is missing".into()))?;
    for n in HORIZONS {
        for a in ALGORITHMS {
            sequential.push(Job {
                group: "horizon",
                id: format!("slalom_{}_n{n}", alg_name(a)),
                drive: slalom.clone(),
                cfg: SimConfig {
                    scale: Some(HORIZON_SCALE),
                    ..base(a, n)
                },
            });
        }
    }

    Ok((parallel, sequential))
}

/// The study's progress bar over `total` runs, hidden unless `show`.
fn progress_bar(total: u64, show: bool) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(total);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{bar:40}] {pos}/{len} runs {msg}",
    ) {
        b.set_style(style.progress_chars("=> "));
    }
    b
}

/// Each run's `trace.csv` and `summary.json` under `out/runs/GROUP/ID`, and all summaries in
/// `out/summaries.json`.
fn write_runs(out: &Path, done: &[Done]) -> Result<(), ReportError> {
    for sub in ["figures", "tables", "runs"] {
        mkdir(&out.join(sub))?;
    }
    for d in done {
        let dir = out.join("runs").join(d.group).join(&d.id);
        mkdir(&dir)?;
        trace::write_trace(&dir.join("trace.csv"), &d.result.trace).map_err(|e| io_err(&dir)(e))?;
        trace::write_summary(&dir.join("summary.json"), &d.result.summary)
            .map_err(|e| io_err(&dir)(e))?;
    }
    let all: Vec<serde_json::Value> = done
        .iter()
        .map(|d| serde_json::json!({"group": d.group, "id": d.id, "summary": d.result.summary}))
        .collect();
    write(
        &out.join("summaries.json"),
        &serde_json::to_string_pretty(&all).unwrap_or_default(),
    )
}

/// Runs the study and writes the report.
pub fn reproduce(s: &StudySettings) -> Result<Outcome, ReportError> {
    let started = Instant::now();
    let dt = s.tuning.dt;
    let drives: Vec<Drive> = scenario::BUILTIN
        .iter()
        .filter_map(|n| scenario::builtin(n, dt))
        .collect();
    let base = |algorithm: Algorithm, n: usize| SimConfig {
        tuning: s.tuning.clone(),
        solver: s.solver,
        max_steps: s.quick.then_some(QUICK_STEPS),
        ..SimConfig::reference(algorithm, n)
    };
    // Fail early, before an hour of runs, if the generated solver cannot serve a horizon.
    if s.solver == SolverKind::Generated {
        for n in HORIZONS {
            for a in ALGORITHMS {
                simulate::generated_solver(&base(a, n))?;
            }
        }
    }

    let (parallel, sequential) = study_jobs(&drives, &base, dt)?;
    let total = (parallel.len() + sequential.len()) as u64;
    let bar = progress_bar(total, s.progress);
    let tick = || bar.inc(1);
    let mut done: Vec<Done> = Vec::new();
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    bar.set_message("scenarios, emulator, cut-off, preview");
    run_jobs(parallel, threads, &tick, &mut done)?;
    // One at a time, so each run's computation time is its own.
    bar.set_message("horizon study (one run at a time, for its timing)");
    run_jobs(sequential, 1, &tick, &mut done)?;
    bar.finish_and_clear();

    let out = &s.out;
    write_runs(out, &done)?;

    let find = |group: &str, id: &str| {
        done.iter()
            .find(|d| d.group == group && d.id == id)
            .map(|d| &d.result)
    };
    let mut md = String::new();
    let mut figures = Vec::new();
    let elapsed_runs = started.elapsed().as_secs_f64();
    header(&mut md, s, done.len(), elapsed_runs);
    paper_section(&mut md, out, &drives, &find, &mut figures, &s.tuning)?;
    perceived_section(&mut md, out, &drives, &find)?;
    horizon_section(&mut md, out, &find, &mut figures, s.quick)?;
    emulator_section(&mut md, out, &drives, &find)?;
    cutoff_section(&mut md, out, &drives, &find)?;
    preview_section(&mut md, out, &drives, &find, &mut figures)?;
    washout_section(&mut md, out, &s.tuning, &mut figures)?;
    scale_section(&mut md, out, &drives, &s.tuning)?;
    classical::section(&mut md, out, &drives, &find, &mut figures, &s.tuning)?;
    files_section(&mut md);
    let report = out.join("report.md");
    write(&report, &md)?;
    Ok(Outcome {
        report,
        figures,
        runs: done.len(),
        elapsed_s: started.elapsed().as_secs_f64(),
    })
}

fn run_jobs(
    jobs: Vec<Job>,
    threads: usize,
    tick: &(dyn Fn() + Sync),
    done: &mut Vec<Done>,
) -> Result<(), ReportError> {
    let runs: Vec<(Drive, SimConfig)> = jobs
        .iter()
        .map(|j| (j.drive.clone(), j.cfg.clone()))
        .collect();
    let results = simulate::simulate_all_with(&runs, threads, tick);
    for (job, r) in jobs.into_iter().zip(results) {
        done.push(Done {
            group: job.group,
            id: job.id,
            result: r?,
        });
    }
    Ok(())
}

type Find<'a> = dyn Fn(&str, &str) -> Option<&'a SimResult> + 'a;

fn f4(v: f64) -> String {
    format!("{v:.4}")
}

fn header(md: &mut String, s: &StudySettings, runs: usize, secs: f64) {
    let _ = writeln!(md, "# mca reproduce: the frequency-splitting MCA study\n");
    let _ = writeln!(
        md,
        "Made by `mca reproduce{}` (mca {}), {} closed-loop runs in {:.0} s on this machine, \
         solver `{}`.{}\n",
        if s.quick { " --quick" } else { "" },
        env!("CARGO_PKG_VERSION"),
        runs,
        secs,
        s.solver.as_str(),
        if s.quick {
            format!(
                " **Quick mode: every drive is cut to its first {} s, so the numbers are a \
                 pipeline check, not the study.**",
                QUICK_STEPS as f64 * s.tuning.dt
            )
        } else {
            String::new()
        }
    );
    let _ = writeln!(
        md,
        "The paper is Jain et al., *Frequency-splitting MPC motion cueing* (arXiv \
         2309.01689). Its real drive is a recording that is not public; here the slalom is a \
         documented synthetic stand-in (`mca::scenario::slalom`), so its numbers are not \
         expected to match the paper's. Every number in this report comes from this run; the \
         paper's are in columns labelled *paper*.\n"
    );
}

fn files_section(md: &mut String) {
    let _ = writeln!(
        md,
        "## Files\n\n- `figures/*.png`, each with `figures/*.csv` (panel, series, x, y: the \
         plotted numbers)\n- `tables/*.csv`: every table above\n- \
         `runs/<group>/<run>/summary.json` and `trace.csv`: every run (DESIGN.md's formats); \
         groups `paper`, `horizon`, `emulator`, `cutoff`, `preview`, `classical`\n- `summaries.json`: all \
         summaries in one file"
    );
}
