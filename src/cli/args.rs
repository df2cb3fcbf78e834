//! The command line: its commands and their options (clap).

use clap::{Parser, Subcommand, ValueEnum};
use mca::simulate::Cueing;
use mca::Algorithm;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "mca",
    version,
    about = "MPC motion cueing for driving-simulator motion platforms"
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum AlgorithmArg {
    /// Frequency splitting (tracks f̂, â and Ĝ).
    Fs,
    /// The benchmark MPC (tracks f̂ only).
    Benchmark,
    /// The classical washout filter (the tuning's `[classical]`), no MPC.
    Classical,
}

impl AlgorithmArg {
    /// The cueing and, for the MPC, its formulation (the classical washout's is unused).
    pub(crate) fn split(self) -> (Cueing, Algorithm) {
        match self {
            AlgorithmArg::Fs => (Cueing::Mpc, Algorithm::FrequencySplitting),
            AlgorithmArg::Benchmark => (Cueing::Mpc, Algorithm::Benchmark),
            AlgorithmArg::Classical => (Cueing::Classical, Algorithm::FrequencySplitting),
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum SolverArg {
    /// The generated horizon-specific solver.
    Generated,
    /// Clarabel on every step.
    Reference,
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum PlantArg {
    /// The MPC's own triple-integrator model (exact g·sin θ).
    Model,
    /// The hexapod emulator.
    Emulator,
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum CompensationArg {
    /// A Smith predictor over the emulator's known delay and lag: the MPC plans from its
    /// command, corrected by what the platform model misses.
    Smith,
    /// The measured position and rate and the commanded acceleration, as they are.
    None,
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum SoftArg {
    /// The tuning's `soft_tilt_rate.mode` (by default: soft on the emulator, hard otherwise).
    Auto,
    /// Soft.
    On,
    /// Hard.
    Off,
}

#[derive(clap::Args)]
pub(crate) struct RunArgs {
    /// step, multisine, slalom, or the path of a drive CSV (t,a_long,a_lat).
    #[arg(long)]
    pub(crate) scenario: String,
    /// Algorithm.
    #[arg(long, value_enum, default_value = "fs")]
    pub(crate) algorithm: AlgorithmArg,
    /// Prediction horizon N, steps of dt.
    #[arg(long, default_value_t = 40)]
    pub(crate) horizon: usize,
    /// Solver for every step [default: reference for simulate, generated for export-qp].
    #[arg(long, value_enum)]
    pub(crate) solver: Option<SolverArg>,
    /// Plant of the closed loop.
    #[arg(long, value_enum, default_value = "model")]
    pub(crate) plant: PlantArg,
    /// The state the MPC is given on the emulator (the model plant has no lag).
    #[arg(long, value_enum, default_value = "smith")]
    pub(crate) compensation: CompensationArg,
    /// Tilt-rate bound: soft (slack δ, weight w_δ) or hard; auto = soft on the emulator only.
    #[arg(long, value_enum, default_value = "auto")]
    pub(crate) soft_tilt_rate: SoftArg,
    /// Scaling factor k (default: the tuning's, else the scenario's).
    #[arg(long)]
    pub(crate) scale: Option<f64>,
    /// Tuning file (default: mca.toml if present, else the paper's tuning).
    #[arg(long)]
    pub(crate) tuning: Option<PathBuf>,
    /// Cut-off of the frequency split, Hz, or `auto`: the frequency that splits the scaled
    /// reference's power equally between tilt and translation [default: the tuning's].
    #[arg(long)]
    pub(crate) cutoff: Option<String>,
    /// `known`: the drive is previewed over the horizon (the paper's setting); `none`: causal
    /// split, references held at their present value, running scale unless --scale is given.
    #[arg(long, value_enum, default_value = "known")]
    pub(crate) preview: PreviewArg,
    /// Solve each step R times from the same state; the least time is the step's (the first
    /// solve's result is used).
    #[arg(long, default_value_t = 1)]
    pub(crate) timing_repeats: usize,
    /// Output directory.
    #[arg(long)]
    pub(crate) out: PathBuf,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum TiltRateArg {
    /// The tilt-rate bound as a hard limit.
    Hard,
    /// The soft bound (slack weight w_δ), as with the emulator.
    Soft,
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum PreviewArg {
    /// The drive is known in advance.
    Known,
    /// Not known: hold prediction, causal filtering, running scale.
    None,
}

#[derive(Subcommand)]
pub(crate) enum Command {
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
        /// Algorithms, comma-separated: fs, benchmark.
        #[arg(long, value_enum, value_delimiter = ',', default_value = "fs")]
        algorithm: Vec<AlgorithmArg>,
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
pub(crate) enum InputArg {
    /// MCA1 (DESIGN.md).
    Mca1,
    /// BeamNG.drive's MotionSim packet (BNG1).
    Beamng,
    /// Live for Speed's OutSim packet (OutSim Opts 0).
    Outsim,
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum ResampleArg {
    /// The newest sample, held (no added delay).
    Hold,
    /// Linear between the two newest samples, one input period late.
    Linear,
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum AxisArg {
    /// Longitudinal.
    Long,
    /// Lateral.
    Lat,
}

#[derive(clap::Args)]
pub(crate) struct ServeArgs {
    /// Address to receive telemetry on (port 0: any free port; the address is printed).
    #[arg(long)]
    pub(crate) listen: std::net::SocketAddr,
    /// Address to send the MCP1 commands to.
    #[arg(long)]
    pub(crate) send: std::net::SocketAddr,
    /// Prediction horizon N (a generated one).
    #[arg(long, default_value_t = 40)]
    pub(crate) horizon: usize,
    /// Algorithm.
    #[arg(long, value_enum, default_value = "fs")]
    pub(crate) algorithm: AlgorithmArg,
    /// Scaling factor k [default: the tuning's, else the running scale].
    #[arg(long)]
    pub(crate) scale: Option<f64>,
    /// Tuning file (default: mca.toml if present).
    #[arg(long)]
    pub(crate) tuning: Option<PathBuf>,
    /// Run this long, s, then wash out to neutral and exit [default: until SIGINT/SIGTERM].
    #[arg(long)]
    pub(crate) duration: Option<f64>,
    /// Output directory for summary.json and trace.csv.
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Input packet format.
    #[arg(long, value_enum, default_value = "mca1")]
    pub(crate) input: InputArg,
    /// How samples are brought onto the controller's clock.
    #[arg(long, value_enum, default_value = "hold")]
    pub(crate) resample: ResampleArg,
    /// Input silence after which the platform washes out to neutral, ms.
    #[arg(long, default_value_t = 100.0)]
    pub(crate) watchdog_ms: f64,
    /// Time the cue fades back in over when the input returns, s.
    #[arg(long, default_value_t = 0.5)]
    pub(crate) resume_s: f64,
    /// Time constant of the return to neutral on input loss and at shutdown, s.
    #[arg(long, default_value_t = mca_runtime::solver::neutral::RETURN_TIME_S)]
    pub(crate) return_time_s: f64,
    /// Axes whose input sign is reversed, comma-separated: long, lat.
    #[arg(long, value_delimiter = ',')]
    pub(crate) flip: Vec<AxisArg>,
}

#[derive(Subcommand)]
pub(crate) enum TablesAction {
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
