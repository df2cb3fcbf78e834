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
pub mod plot;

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

/// The (t, value) points of a trace quantity.
/// `(t, pick(row))` over a run's trace.
pub(super) fn series_of(
    r: &SimResult,
    pick: impl Fn(&simulate::TraceRow) -> f64,
) -> Vec<(f64, f64)> {
    r.trace.iter().map(|row| (row.t, pick(row))).collect()
}

/// `(t, perceived)`: `pick` over a run's trace through the otolith model `oto`.
pub(super) fn perceived_series(
    oto: &crate::vestibular::Discrete,
    r: &SimResult,
    pick: &dyn Fn(&simulate::TraceRow) -> f64,
) -> Vec<(f64, f64)> {
    let x: Vec<f64> = r.trace.iter().map(pick).collect();
    r.trace
        .iter()
        .zip(oto.apply(&x))
        .map(|(row, v)| (row.t, v))
        .collect()
}

/// The two MPCs' labels in the figures' legends.
const MPCS: [&str; 2] = ["benchmark", "frequency splitting"];

/// The specific force on axis `ax` and its two parts, each against its reference: the
/// benchmark's run `b` and frequency splitting's `f`.
fn force_panels(ax: usize, b: &SimResult, f: &SimResult) -> Vec<Panel> {
    let (tilt, trans) = if ax == 0 {
        ("pitch", "surge")
    } else {
        ("roll", "sway")
    };
    let of = |pick: &dyn Fn(&simulate::TraceRow) -> f64| [series_of(b, pick), series_of(f, pick)];
    let reference = |label: &str, pick: &dyn Fn(&simulate::TraceRow) -> f64| {
        Some(Series::dashed(label, colors::REFERENCE, series_of(f, pick)))
    };
    let t = "t [s]";
    vec![
        Panel::new(
            "Specific force f",
            t,
            "m/s²",
            both(
                reference("reference f_ref = k·a_veh", &|r| r.reference[ax].0),
                MPCS,
                of(&|r| r.plant[ax].f),
            ),
        ),
        Panel::new(
            &format!("Tilt part G = g·sin θ ({tilt})"),
            t,
            "m/s²",
            both(
                reference("Ĝ (low-pass)", &|r| r.reference[ax].2),
                MPCS,
                of(&|r| r.plant[ax].g),
            ),
        ),
        Panel::new(
            &format!("Translational part a ({trans})"),
            t,
            "m/s²",
            both(
                reference("â (high-pass)", &|r| r.reference[ax].1),
                MPCS,
                of(&|r| r.plant[ax].trans.a),
            ),
        ),
    ]
}

/// The benchmark's and frequency splitting's series of one quantity (`labels`, in their
/// colours), behind the dashed `reference` where it has one.
fn both(reference: Option<Series>, labels: [&str; 2], [b, f]: [Vec<(f64, f64)>; 2]) -> Vec<Series> {
    reference
        .into_iter()
        .chain([
            Series::line(labels[0], colors::BENCHMARK, b),
            Series::line(labels[1], colors::FS, f),
        ])
        .collect()
}

/// A scenario's figure on one axis: the benchmark and frequency splitting against the
/// references, the tilt and its rate against the threshold, the translation, and what the
/// otolith perceives.
fn scenario_figure(
    path: &Path,
    name: &str,
    ax: usize,
    b: &SimResult,
    f: &SimResult,
    tuning: &Tuning,
) -> Result<(), PlotError> {
    let dt = tuning.dt;
    let axis = ["longitudinal", "lateral"][ax];
    // The tuning's tilt-rate threshold, °/s (the paper's 3 by default).
    let omega_lim = tuning.limits.omega_deg_s;
    let omega_title = format!("Tilt rate ω and its {omega_lim} °/s limit");
    let omega_band = format!("±{omega_lim} °/s");
    let limit = |r: &SimResult, v: f64| vec![(r.trace[0].t, v), (r.trace[r.trace.len() - 1].t, v)];
    let oto = Otolith::default().transfer_function().tustin(dt);
    let perceived =
        |r: &SimResult, pick: &dyn Fn(&simulate::TraceRow) -> f64| perceived_series(&oto, r, pick);
    let t = "t [s]";
    let of = |pick: &dyn Fn(&simulate::TraceRow) -> f64| [series_of(b, pick), series_of(f, pick)];
    let mut omega = both(
        None,
        ["ω_b", "ω_f-s"],
        of(&|r| r.plant[ax].tilt.v.to_degrees()),
    );
    omega.push(Series::dashed(
        &omega_band,
        colors::LIMIT,
        limit(f, omega_lim),
    ));
    omega.push(Series::dashed("", colors::LIMIT, limit(f, -omega_lim)));
    let mut panels = force_panels(ax, b, f);
    panels.extend([
        Panel::new(
            "Tilt θ",
            t,
            "°",
            both(
                None,
                ["θ_b", "θ_f-s"],
                of(&|r| r.plant[ax].tilt.p.to_degrees()),
            ),
        ),
        Panel::new(&omega_title, t, "°/s", omega),
        Panel::new(
            "Displacement s",
            t,
            "m",
            both(None, ["s_b", "s_f-s"], of(&|r| r.plant[ax].trans.p)),
        ),
        Panel::new(
            "Velocity v",
            t,
            "m/s",
            both(None, ["v_b", "v_f-s"], of(&|r| r.plant[ax].trans.v)),
        ),
        Panel::new(
            "Perceived specific force (otolith model)",
            t,
            "m/s²",
            both(
                Some(Series::dashed(
                    "vehicle (f_ref)",
                    colors::REFERENCE,
                    perceived(f, &|r| r.reference[ax].0),
                )),
                MPCS,
                [
                    perceived(b, &|r| r.plant[ax].f),
                    perceived(f, &|r| r.plant[ax].f),
                ],
            ),
        ),
    ]);
    plot::figure(
        path,
        &format!(
            "{name}, {axis} axis, N = {MAIN_HORIZON}, k = {}",
            f.summary.scale
        ),
        &panels,
        2,
        1400,
    )
}

fn paper_section(
    md: &mut String,
    out: &Path,
    drives: &[Drive],
    find: &Find,
    figures: &mut Vec<PathBuf>,
    tuning: &Tuning,
) -> Result<(), ReportError> {
    let _ = writeln!(md, "## 1. The three scenarios at N = {MAIN_HORIZON}\n");
    let _ = writeln!(
        md,
        "RMSE of specific force against the scaled reference f̂, model plant. The paper gives \
         one number per scenario: per axis for the step and the multisine (both axes carry the \
         same signal), the total for the real drive. Table: `tables/rmse.csv`.\n"
    );
    let mut rows = vec![[
        "scenario",
        "k",
        "axis compared",
        "benchmark",
        "fs",
        "fs vs benchmark",
        "benchmark (paper)",
        "fs (paper)",
        "fs vs benchmark (paper)",
        "RMSE total b / fs",
        "violations",
        "failures",
        "median solve µs b / fs",
    ]
    .map(String::from)
    .to_vec()];
    for (name, pb, pf) in PAPER_RMSE {
        let (Some(b), Some(f)) = (
            find("paper", &format!("{name}_benchmark")),
            find("paper", &format!("{name}_fs")),
        ) else {
            continue;
        };
        let (b, f) = (&b.summary, &f.summary);
        let (ob, of, which) = if name == "slalom" {
            (b.rmse_total, f.rmse_total, "total")
        } else {
            (b.rmse_long, f.rmse_long, "long")
        };
        rows.push(vec![
            name.into(),
            format!("{}", f.scale),
            which.into(),
            f4(ob),
            f4(of),
            format!("{:+.0} %", 100.0 * (of - ob) / ob),
            format!("{pb}"),
            format!("{pf}"),
            format!("{:+.0} %", 100.0 * (pf - pb) / pb),
            format!("{} / {}", f4(b.rmse_total), f4(f.rmse_total)),
            format!("{}", b.constraint_violations + f.constraint_violations),
            format!("{}", b.solver_failures + f.solver_failures),
            format!(
                "{:.0} / {:.0}",
                b.solve_time_median_us, f.solve_time_median_us
            ),
        ]);
    }
    write_csv(&out.join("tables/rmse.csv"), &rows)?;
    md.push_str(&markdown(&rows));
    md.push('\n');
    let _ = writeln!(
        md,
        "Why the numbers differ from the paper's (the README has the detail): the multisine as \
         the paper gives it needs about 6 °/s of tilt rate at k = 0.3, twice the limit, so the \
         tilt-rate bound is active on long stretches; the step on both axes shares the braking \
         disc between them; the slalom is synthetic.\n"
    );
    for d in drives {
        let (Some(b), Some(f)) = (
            find("paper", &format!("{}_benchmark", d.name)),
            find("paper", &format!("{}_fs", d.name)),
        ) else {
            continue;
        };
        for (ax, axis) in ["long", "lat"].iter().enumerate() {
            let path = out.join(format!("figures/{}_{axis}.png", d.name));
            scenario_figure(&path, &d.name, ax, b, f, tuning)?;
            let _ = writeln!(md, "![{} {axis}](figures/{}_{axis}.png)\n", d.name, d.name);
            figures.push(path);
        }
    }
    Ok(())
}

fn perceived_section(
    md: &mut String,
    out: &Path,
    drives: &[Drive],
    find: &Find,
) -> Result<(), ReportError> {
    let _ = writeln!(md, "## 2. Perceived motion\n");
    let _ = writeln!(
        md,
        "The vestibular model of Telban and Cardullo (NASA CR-2005-213747, 2005): otolith \
         `0.4 (13.2 s + 1) / ((5.33 s + 1)(0.66 s + 1))` on specific force, semicircular canal \
         `80·5.73 s² / ((80 s + 1)(5.73 s + 1)(0.005 s + 1))` on tilt rate, Tustin at 0.01 s, \
         from rest (`mca::vestibular`). The vehicle side is f̂ and no rotation. False cues: time \
         with perceived rotation above 3 °/s, and time with |f| > 0.17 m/s² (Reid and Nahon \
         1985) against the sign of f̂. The canal perceives *changes* of ω, so a tilt rate that \
         reverses at its ±3 °/s limit is perceived above 3 °/s for a moment. Table: \
         `tables/perceived.csv`.\n"
    );
    let mut rows = vec![[
        "scenario",
        "algorithm",
        "RMSE f total (raw)",
        "perceived RMSE f total",
        "false rotation s (long / lat)",
        "max perceived rotation °/s",
        "wrong-sign f s (long / lat)",
    ]
    .map(String::from)
    .to_vec()];
    for d in drives {
        for a in ALGORITHMS {
            let Some(r) = find("paper", &format!("{}_{}", d.name, alg_name(a))) else {
                continue;
            };
            let (s, p) = (&r.summary, &r.summary.perceived);
            rows.push(vec![
                d.name.clone(),
                alg_name(a).into(),
                f4(s.rmse_total),
                f4(p.rmse_f_total),
                format!(
                    "{:.2} / {:.2}",
                    p.false_rotation_s[0], p.false_rotation_s[1]
                ),
                format!(
                    "{:.2}",
                    p.max_perceived_rotation_deg_s[0].max(p.max_perceived_rotation_deg_s[1])
                ),
                format!("{:.2} / {:.2}", p.wrong_sign_s[0], p.wrong_sign_s[1]),
            ]);
        }
    }
    write_csv(&out.join("tables/perceived.csv"), &rows)?;
    md.push_str(&markdown(&rows));
    md.push('\n');
    Ok(())
}

fn horizon_section(
    md: &mut String,
    out: &Path,
    find: &Find,
    figures: &mut Vec<PathBuf>,
    quick: bool,
) -> Result<(), ReportError> {
    let _ = writeln!(
        md,
        "## 3. Prediction horizon (real-drive stand-in, k = {HORIZON_SCALE})\n"
    );
    let _ = writeln!(
        md,
        "Each run alone on one core, so its computation time (the sum of its per-step solve \
         times over the {} drive) is its own. The paper's times are ACADO's on its machine; \
         ours are this run's solver's on this one. Steps not solved ended without a solved \
         status (each run's `summary.json` has the counts by status). Table: \
         `tables/horizon.csv`.\n",
        if quick { "cut" } else { "50 s" }
    );
    let mut rows = vec![[
        "N",
        "b long",
        "b lat",
        "b total",
        "b time s",
        "fs long",
        "fs lat",
        "fs total",
        "fs time s",
        "b total (paper)",
        "b time s (paper)",
        "fs total (paper)",
        "fs time s (paper)",
        "speed-up vs paper b / fs",
        "steps not solved b / fs",
    ]
    .map(String::from)
    .to_vec()];
    let mut pts: [Vec<(f64, f64)>; 8] = Default::default();
    for p in PAPER_HORIZON {
        let (Some(b), Some(f)) = (
            find("horizon", &format!("slalom_benchmark_n{}", p.n)),
            find("horizon", &format!("slalom_fs_n{}", p.n)),
        ) else {
            continue;
        };
        let (b, f) = (&b.summary, &f.summary);
        let x = p.n as f64;
        pts[0].push((x, b.rmse_total));
        pts[1].push((x, f.rmse_total));
        pts[2].push((x, p.benchmark[2]));
        pts[3].push((x, p.fs[2]));
        pts[4].push((x, b.solve_time_total_s));
        pts[5].push((x, f.solve_time_total_s));
        pts[6].push((x, p.benchmark[3]));
        pts[7].push((x, p.fs[3]));
        rows.push(vec![
            p.n.to_string(),
            f4(b.rmse_long),
            f4(b.rmse_lat),
            f4(b.rmse_total),
            format!("{:.2}", b.solve_time_total_s),
            f4(f.rmse_long),
            f4(f.rmse_lat),
            f4(f.rmse_total),
            format!("{:.2}", f.solve_time_total_s),
            format!("{}", p.benchmark[2]),
            format!("{}", p.benchmark[3]),
            format!("{}", p.fs[2]),
            format!("{}", p.fs[3]),
            format!(
                "{:.0}× / {:.0}×",
                p.benchmark[3] / b.solve_time_total_s.max(1e-9),
                p.fs[3] / f.solve_time_total_s.max(1e-9)
            ),
            format!("{} / {}", b.solver_failures, f.solver_failures),
        ]);
    }
    write_csv(&out.join("tables/horizon.csv"), &rows)?;
    md.push_str(&markdown(&rows));
    md.push('\n');
    let [b, f, pb, pf, tb, tf, ptb, ptf] = pts;
    let n_span = vec![(25.0, 50.0), (150.0, 50.0)];
    let panels = vec![
        Panel::new(
            "Total specific-force RMSE",
            "horizon N [steps]",
            "m/s²",
            vec![
                Series::line("benchmark", colors::BENCHMARK, b),
                Series::line("frequency splitting", colors::FS, f),
                Series::dashed("benchmark (paper, its recording)", colors::BENCHMARK, pb),
                Series::dashed("frequency splitting (paper)", colors::FS, pf),
            ],
        ),
        Panel {
            log_y: true,
            ..Panel::new(
                "Computation time of the 50 s drive",
                "horizon N [steps]",
                "s (log)",
                vec![
                    Series::line("benchmark (generated)", colors::BENCHMARK, tb),
                    Series::line("frequency splitting (generated)", colors::FS, tf),
                    Series::dashed("benchmark (paper, ACADO)", colors::BENCHMARK, ptb),
                    Series::dashed("frequency splitting (paper, ACADO)", colors::FS, ptf),
                    Series::dashed("real time (50 s)", colors::LIMIT, n_span),
                ],
            )
        },
    ];
    let path = out.join("figures/horizon.png");
    plot::figure(
        &path,
        "Prediction-horizon study, slalom stand-in, k = 0.15",
        &panels,
        2,
        1400,
    )?;
    let _ = writeln!(md, "![horizon study](figures/horizon.png)\n");
    figures.push(path);
    Ok(())
}

fn emulator_section(
    md: &mut String,
    out: &Path,
    drives: &[Drive],
    find: &Find,
) -> Result<(), ReportError> {
    let _ = writeln!(md, "## 4. On the hexapod emulator\n");
    let _ = writeln!(
        md,
        "The same six runs with the emulator as plant (`mca::emulator`: a 6-6 hexapod with \
         servo-driven legs; tilt-rate bound soft with w_δ = 1e5, as the paper does there), \
         the MPC's state formed by the Smith predictor over the platform's known delay and \
         lag (`--compensation smith`). Table: `tables/emulator.csv`.\n"
    );
    let mut rows = vec![[
        "scenario",
        "algorithm",
        "RMSE total, model",
        "RMSE total, emulator",
        "max ω °/s",
        "hard-limit violations",
        "tilt-rate exceedance steps",
        "failures",
        "stroke used",
        "max leg speed m/s",
    ]
    .map(String::from)
    .to_vec()];
    for d in drives {
        for a in ALGORITHMS {
            let id = format!("{}_{}", d.name, alg_name(a));
            let (Some(m), Some(e)) = (find("paper", &id), find("emulator", &id)) else {
                continue;
            };
            let act = e.summary.actuator.unwrap_or_default();
            rows.push(vec![
                d.name.clone(),
                alg_name(a).into(),
                f4(m.summary.rmse_total),
                f4(e.summary.rmse_total),
                format!("{:.3}", e.summary.max_abs_omega_deg_s),
                e.summary.constraint_violations.to_string(),
                e.summary.tilt_rate_exceedance_steps.to_string(),
                e.summary.solver_failures.to_string(),
                format!("{:.0} %", 100.0 * act.stroke_fraction),
                format!("{:.3}", act.max_velocity),
            ]);
        }
    }
    write_csv(&out.join("tables/emulator.csv"), &rows)?;
    md.push_str(&markdown(&rows));
    let _ = writeln!(
        md,
        "\nHard-limit violations count the steps with a limit of the platform (s, v, a, θ, \
         θ_brk, the braking disc) exceeded on the plant by more than 1e-6; tilt-rate \
         exceedance the steps with the measured tilt rate above the perception threshold \
         (soft here: by the slack the plans chose, and the position loop's overshoot of the \
         command). Both are judged on the achieved state; the braking disc, held on the \
         command, is passed by the loop's overshoot. Failures are steps that did not end solved (the status says \
         which; `runs/emulator/*/summary.json` has the counts): the runtime then applies its \
         clamped command.\n"
    );
    Ok(())
}

fn cutoff_section(
    md: &mut String,
    out: &Path,
    drives: &[Drive],
    find: &Find,
) -> Result<(), ReportError> {
    let _ = writeln!(md, "## 5. Cut-off chosen by power spectrum\n");
    let _ = writeln!(
        md,
        "`--cutoff auto`: the frequency below which half of the scaled reference's power lies \
         (Hann-windowed periodogram, both axes, DC counted as tilt; `mca::spectrum`), against \
         the paper's 0.5 Hz, frequency splitting at N = {MAIN_HORIZON}. Table: \
         `tables/cutoff.csv`.\n"
    );
    let mut rows = vec![[
        "scenario",
        "auto cut-off Hz",
        "RMSE total, tuning's cut-off",
        "RMSE total at auto",
        "change",
        "perceived RMSE tuning's / auto",
    ]
    .map(String::from)
    .to_vec()];
    for d in drives {
        let (Some(fixed), Some(auto)) = (
            find("paper", &format!("{}_fs", d.name)),
            find("cutoff", &format!("{}_fs_auto", d.name)),
        ) else {
            continue;
        };
        let (x, y) = (&fixed.summary, &auto.summary);
        rows.push(vec![
            d.name.clone(),
            format!("{:.3}", y.cutoff_hz),
            f4(x.rmse_total),
            f4(y.rmse_total),
            format!(
                "{:+.0} %",
                100.0 * (y.rmse_total - x.rmse_total) / x.rmse_total
            ),
            format!(
                "{} / {}",
                f4(x.perceived.rmse_f_total),
                f4(y.perceived.rmse_f_total)
            ),
        ]);
    }
    write_csv(&out.join("tables/cutoff.csv"), &rows)?;
    md.push_str(&markdown(&rows));
    let changes: Vec<(f64, f64)> = rows[1..]
        .iter()
        .filter_map(|r| {
            Some((
                r[1].parse().ok()?,
                r[3].parse::<f64>().ok()? / r[2].parse::<f64>().ok()?,
            ))
        })
        .collect();
    if !changes.is_empty() {
        let (lo_f, hi_f) = changes
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), c| (l.min(c.0), h.max(c.0)));
        let (lo_c, hi_c) = changes
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), c| (l.min(c.1), h.max(c.1)));
        let _ = writeln!(
            md,
            "\nThe equal-power frequencies of these drives are {lo_f:.3} to {hi_f:.3} Hz. A lower \
             cut-off gives the tilt channel less of the signal and translation more; the total \
             RMSE changes by {:+.0} % to {:+.0} % against the fixed cut-off.\n",
            100.0 * (lo_c - 1.0),
            100.0 * (hi_c - 1.0)
        );
    }
    Ok(())
}

/// RMSE total relative to the RMS of the run's own reference f̂ (both axes).
fn relative_rmse(r: &SimResult) -> f64 {
    let ref_rms = crate::metrics::rms(
        r.trace
            .iter()
            .flat_map(|row| [row.reference[0].0, row.reference[1].0]),
    ) * std::f64::consts::SQRT_2;
    r.summary.rmse_total / ref_rms.max(1e-12)
}

fn preview_section(
    md: &mut String,
    out: &Path,
    drives: &[Drive],
    find: &Find,
    figures: &mut Vec<PathBuf>,
) -> Result<(), ReportError> {
    let _ = writeln!(md, "## 6. Without a known drive\n");
    let _ = writeln!(
        md,
        "`--preview none` (`mca::preview`): causal split, references held at their present \
         value over the horizon, and the scale either the scenario's (*fixed*) or the \
         paper's recommendation on the drive so far (*running*, floors 1 m/s² and 1 m/s³ on \
         the running maxima of |a_veh| and of the rate of its low-pass part). Frequency \
         splitting, N = {MAIN_HORIZON}. RMSE is against each run's own f̂; the relative RMSE \
         divides by the RMS of that f̂, so runs at different scales compare. Table: \
         `tables/preview.csv`.\n"
    );
    let mut rows = vec![[
        "scenario",
        "preview",
        "k (end)",
        "RMSE total",
        "relative RMSE",
        "cost vs known",
        "perceived RMSE",
        "violations",
    ]
    .map(String::from)
    .to_vec()];
    for d in drives {
        let Some(known) = find("paper", &format!("{}_fs", d.name)) else {
            continue;
        };
        let base = known.summary.rmse_total;
        for (label, r) in [
            ("known", Some(known)),
            (
                "none, fixed k",
                find("preview", &format!("{}_fs_none_fixed", d.name)),
            ),
            (
                "none, running k",
                find("preview", &format!("{}_fs_none_running", d.name)),
            ),
        ] {
            let Some(r) = r else { continue };
            let s = &r.summary;
            rows.push(vec![
                d.name.clone(),
                label.into(),
                format!("{:.3}", s.scale),
                f4(s.rmse_total),
                format!("{:.3}", relative_rmse(r)),
                format!("{:+.0} %", 100.0 * (s.rmse_total - base) / base),
                f4(s.perceived.rmse_f_total),
                s.constraint_violations.to_string(),
            ]);
        }
    }
    write_csv(&out.join("tables/preview.csv"), &rows)?;
    md.push_str(&markdown(&rows));
    md.push('\n');
    if let (Some(k), Some(n)) = (
        find("paper", "slalom_fs"),
        find("preview", "slalom_fs_none_fixed"),
    ) {
        let panels = vec![
            Panel::new(
                "Lateral specific force, slalom, k = 0.2",
                "t [s]",
                "m/s²",
                vec![
                    Series::dashed(
                        "reference f_ref = k·a_veh",
                        colors::REFERENCE,
                        series_of(k, |r| r.reference[1].0),
                    ),
                    Series::line(
                        "previewed drive",
                        colors::FS,
                        series_of(k, |r| r.plant[1].f),
                    ),
                    Series::line(
                        "no preview (hold)",
                        colors::EXTRA2,
                        series_of(n, |r| r.plant[1].f),
                    ),
                ],
            ),
            Panel::new(
                "Roll rate ω",
                "t [s]",
                "°/s",
                vec![
                    Series::line(
                        "previewed drive",
                        colors::FS,
                        series_of(k, |r| r.plant[1].tilt.v.to_degrees()),
                    ),
                    Series::line(
                        "no preview (hold)",
                        colors::EXTRA2,
                        series_of(n, |r| r.plant[1].tilt.v.to_degrees()),
                    ),
                ],
            ),
        ];
        let path = out.join("figures/preview.png");
        plot::figure(
            &path,
            "Known drive vs no preview, frequency splitting, N = 40",
            &panels,
            1,
            1400,
        )?;
        let _ = writeln!(md, "![preview](figures/preview.png)\n");
        figures.push(path);
    }
    Ok(())
}

fn washout_section(
    md: &mut String,
    out: &Path,
    tuning: &Tuning,
    figures: &mut Vec<PathBuf>,
) -> Result<(), ReportError> {
    let _ = writeln!(md, "## 7. Adaptive washout\n");
    let w = &tuning.washout;
    let _ = writeln!(
        md,
        "`w_s = k1 / (k2 (|s| − {s0})² + Δ)`, `w_θ = k3 / (k2 (|θ| − {th0}°)² + Δ)` with k1 = \
         {}, k2 = {}, k3 = {}, Δ = {}: small near neutral, steep towards the limits. Evaluated \
         from the measured state each step and held over the horizon.\n",
        w.k1,
        w.k2,
        w.k3,
        w.delta,
        s0 = w.s_0,
        th0 = w.theta_0_deg
    );
    let s_lim = tuning.limits.s;
    let th_lim = tuning.limits.theta_deg;
    let ws: Vec<(f64, f64)> = (0..=200)
        .map(|i| {
            let s = -s_lim + 2.0 * s_lim * i as f64 / 200.0;
            (s, washout::weights(s, 0.0, w).w_s)
        })
        .collect();
    let wt: Vec<(f64, f64)> = (0..=200)
        .map(|i| {
            let th = -th_lim + 2.0 * th_lim * i as f64 / 200.0;
            (th, washout::weights(0.0, th.to_radians(), w).w_theta)
        })
        .collect();
    let panels = vec![
        Panel {
            log_y: true,
            ..Panel::new(
                "Displacement washout w_s",
                "s [m]",
                "w_s [1/m²] (log)",
                vec![Series::line("w_s", colors::FS, ws)],
            )
        },
        Panel {
            log_y: true,
            ..Panel::new(
                "Tilt washout w_θ",
                "θ [°]",
                "w_θ [1/rad²] (log)",
                vec![Series::line("w_θ", colors::EXTRA, wt)],
            )
        },
    ];
    let path = out.join("figures/washout.png");
    plot::figure(&path, "Adaptive washout weights", &panels, 2, 1200)?;
    let _ = writeln!(md, "![washout](figures/washout.png)\n");
    figures.push(path);
    Ok(())
}

fn scale_section(
    md: &mut String,
    out: &Path,
    drives: &[Drive],
    tuning: &Tuning,
) -> Result<(), ReportError> {
    let _ = writeln!(md, "## 8. Scale recommendation\n");
    let _ = writeln!(
        md,
        "The paper's formula on the whole drive: `k_θ = g sin 30° / max|f|`, `k_ω = (π/60) g \
         cos 30° / max|ḟ|` (ḟ by finite difference at 0.01 s), the smaller suggested. Table: \
         `tables/scale.csv`.\n"
    );
    let mut rows = vec![[
        "scenario",
        "peak abs(a_veh) m/s²",
        "peak abs(ȧ_veh) m/s³",
        "k_θ",
        "k_ω",
        "suggested",
        "used (paper)",
    ]
    .map(String::from)
    .to_vec()];
    for d in drives {
        let [_, _, both] = scale::recommend_drive(d, &tuning.limits);
        rows.push(vec![
            d.name.clone(),
            format!("{:.3}", both.max_f),
            format!("{:.3}", both.max_df),
            format!("{:.3}", both.k_theta),
            format!("{:.3}", both.k_omega),
            format!("{:.3}", both.suggested),
            format!("{}", d.default_scale),
        ]);
    }
    write_csv(&out.join("tables/scale.csv"), &rows)?;
    md.push_str(&markdown(&rows));
    let _ = writeln!(
        md,
        "\nA finite difference sees every edge of a drive: the step's jump of 0.8 m/s² in one \
         sample is what makes its k_ω tiny; the paper uses k = 1 there regardless, and \
         `--preview none` takes the rate of the low-pass part instead.\n"
    );
    Ok(())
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
