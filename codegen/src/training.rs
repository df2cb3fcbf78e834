//! Training of the explicit tables: generated excitation, solved exactly in closed loop.
//!
//! The drives are generated from a seed, never taken from the drives the project is tested
//! on (the paper's scenarios and the recorded files): random steps, chirps, slaloms, braking
//! and acceleration events, and multisines of random frequencies, each on both axes and at a
//! scale from [`SCALES`]. Each drive is split by the tuning's filter into its references and
//! run in closed loop on the MPC's own model (the exact triple integrators) with the
//! runtime's hybrid solver in f64, which verifies every plan by the complete KKT check; every
//! step that ends exactly contributes its feature (`mca_runtime::table::feature`) and its
//! optimal working set.

use crate::data::ProblemData;
use crate::filter::complementary_split;
use crate::tuning::Tuning;
use mca_runtime::problem::{AXES, NX};
use mca_runtime::solver::stage_problem::{washout_weights, StageProblem, TrackingTerms};
use mca_runtime::solver::working_set::WorkingSet;
use mca_runtime::solver::{References, Settings, Solver};
use mca_runtime::table::{self, FEATURES};
use mca_runtime::StepStatus;

/// The scales the training drives are run at, in turn.
pub const SCALES: [f64; 5] = [0.1, 0.2, 0.35, 0.6, 1.0];

/// How much training, with documented defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainingSettings {
    /// Seed of the drive generator. Default 0x6d63_6131 ("mca1").
    pub seed: u64,
    /// Number of drives. Default 10 (two of each kind).
    pub drives: usize,
    /// Length of each drive, s. Default 30.
    pub seconds: f64,
    /// Training points kept in the table at most (evenly subsampled). Default 1024.
    pub max_points: usize,
}

impl Default for TrainingSettings {
    fn default() -> Self {
        Self {
            seed: 0x6d63_6131,
            drives: 10,
            seconds: 30.0,
            max_points: 1024,
        }
    }
}

impl TrainingSettings {
    /// A one-line description for a table header.
    pub fn describe(&self) -> String {
        format!(
            "{} generated drives of {} s (seed {:#x}; steps, chirps, slaloms, braking, multisines at scales {:?}), at most {} points",
            self.drives, self.seconds, self.seed, SCALES, self.max_points
        )
    }
}

/// A generated drive: vehicle accelerations per axis at the MPC rate, and its scale.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainingDrive {
    /// Kind and index, for reading.
    pub name: String,
    /// Longitudinal acceleration, m/s².
    pub a_long: Vec<f64>,
    /// Lateral acceleration, m/s².
    pub a_lat: Vec<f64>,
    /// Scale k applied to both.
    pub scale: f64,
}

/// SplitMix64: a small, well-mixed generator for reproducible drives.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Piecewise-constant levels with random durations (s) and magnitudes up to `amp`.
fn steps(rng: &mut Rng, n: usize, dt: f64, amp: f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let len = (rng.uniform(0.5, 5.0) / dt) as usize;
        let level = if rng.uniform(0.0, 1.0) < 0.3 {
            0.0
        } else {
            rng.uniform(-amp, amp)
        };
        out.extend(std::iter::repeat_n(level, len.max(1)));
    }
    out.truncate(n);
    out
}

/// A sine sweep from `f0` to `f1` Hz over the drive, amplitude `amp`.
fn chirp(n: usize, dt: f64, f0: f64, f1: f64, amp: f64, phase: f64) -> Vec<f64> {
    let total = n as f64 * dt;
    (0..n)
        .map(|i| {
            let t = i as f64 * dt;
            let arg = 2.0 * std::f64::consts::PI * (f0 * t + 0.5 * (f1 - f0) * t * t / total);
            amp * (arg + phase).sin()
        })
        .collect()
}

/// Smooth bumps `A sin²(π (t − t₀)/T)` of random sign, length and spacing.
fn events(rng: &mut Rng, n: usize, dt: f64, lo: f64, hi: f64) -> Vec<f64> {
    let mut out = vec![0.0; n];
    let mut i = (rng.uniform(0.5, 2.0) / dt) as usize;
    while i < n {
        let len = ((rng.uniform(1.0, 4.0) / dt) as usize).max(2);
        let amp = rng.uniform(lo, hi);
        for j in 0..len.min(n - i) {
            let s = (std::f64::consts::PI * j as f64 / len as f64).sin();
            out[i + j] = amp * s * s;
        }
        i += len + (rng.uniform(0.5, 3.0) / dt) as usize;
    }
    out
}

/// A sum of three sines of random frequency (0.05–0.8 Hz), amplitude and phase.
// The phase is drawn from [0, 6.28), not [0, 2π): the checked-in tables were trained on it.
#[allow(clippy::approx_constant)]
fn multisine(rng: &mut Rng, n: usize, dt: f64, amp: f64) -> Vec<f64> {
    let parts: Vec<(f64, f64, f64)> = (0..3)
        .map(|_| {
            (
                rng.uniform(0.05, 0.8),
                rng.uniform(0.2, amp),
                rng.uniform(0.0, 6.28),
            )
        })
        .collect();
    (0..n)
        .map(|i| {
            let t = i as f64 * dt;
            parts
                .iter()
                .map(|(f, a, p)| a * (2.0 * std::f64::consts::PI * f * t + p).sin())
                .sum()
        })
        .collect()
}

/// The training drives of `settings` at sample time `dt`.
pub fn drives(settings: &TrainingSettings, dt: f64) -> Vec<TrainingDrive> {
    let mut rng = Rng(settings.seed);
    let n = (settings.seconds / dt).round() as usize;
    (0..settings.drives)
        .map(|i| {
            let kind = i % 5;
            let (name, a_long, a_lat) = match kind {
                0 => (
                    "steps",
                    steps(&mut rng, n, dt, 4.0),
                    steps(&mut rng, n, dt, 4.0),
                ),
                1 => {
                    let (f1, a1) = (rng.uniform(0.4, 1.2), rng.uniform(1.0, 4.0));
                    let (f2, a2) = (rng.uniform(0.3, 1.0), rng.uniform(0.5, 3.0));
                    (
                        "chirp",
                        chirp(n, dt, 0.05, f2, a2, 1.0),
                        chirp(n, dt, 0.05, f1, a1, 0.0),
                    )
                }
                2 => {
                    let (f, amp) = (rng.uniform(0.1, 0.4), rng.uniform(2.0, 5.0));
                    let lat: Vec<f64> = (0..n)
                        .map(|j| {
                            let t = j as f64 * dt;
                            let env =
                                (t / 3.0).min(1.0) * ((settings.seconds - t) / 3.0).clamp(0.0, 1.0);
                            amp * env * (2.0 * std::f64::consts::PI * f * t).sin()
                        })
                        .collect();
                    let brake = events(&mut rng, n, dt, -4.0, 2.0);
                    let long = lat
                        .iter()
                        .zip(&brake)
                        .map(|(a, b)| -0.1 * a * a / 4.0 + b)
                        .collect();
                    ("slalom", long, lat)
                }
                3 => (
                    "braking",
                    events(&mut rng, n, dt, -8.0, 3.0),
                    events(&mut rng, n, dt, -2.0, 2.0),
                ),
                _ => (
                    "multisine",
                    multisine(&mut rng, n, dt, 2.0),
                    multisine(&mut rng, n, dt, 3.0),
                ),
            };
            TrainingDrive {
                name: format!("{name}{i}"),
                a_long,
                a_lat,
                scale: SCALES[i % SCALES.len()],
            }
        })
        .collect()
}

/// One training point: the step's feature and its optimal working set (run-length encoded).
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// The feature.
    pub feature: [f64; FEATURES],
    /// The working set's runs.
    pub runs: Vec<u32>,
}

/// Runs every training drive in closed loop with the exact hybrid at horizon N and returns
/// the exactly solved steps' samples. Never inlined: the solver's workspace (hundreds of kB
/// at long horizons) lives in this frame only.
#[inline(never)]
pub fn samples<const N: usize>(
    data: &ProblemData,
    tuning: &Tuning,
    settings: &TrainingSettings,
) -> Vec<Sample> {
    let problem = data.problem();
    let Ok(solver) = Solver::<f64, N>::new(problem, Settings::default()) else {
        return Vec::new();
    };
    let mut solver = Box::new(solver);
    let mut refs = Box::new(References::<f64, N>::default());
    let tracking = TrackingTerms::of(&problem);
    let dt = tuning.dt;
    let chain = mca_runtime::Chain::new(dt);
    let mut out = Vec::new();
    for drive in drives(settings, dt) {
        solver.reset();
        let split = |a: &[f64]| {
            let f: Vec<f64> = a.iter().map(|v| drive.scale * v).collect();
            let (ah, g) = complementary_split(&f, &tuning.filter, dt);
            (f, ah, g)
        };
        let axes = [split(&drive.a_long), split(&drive.a_lat)];
        let len = drive.a_long.len();
        let mut x = [[0.0f64; NX]; AXES];
        for i in 0..len {
            for (ax, (f, a, g)) in axes.iter().enumerate() {
                for k in 0..N {
                    let j = (i + 1 + k).min(len - 1);
                    refs.f[ax][k] = f[j];
                    refs.a[ax][k] = a[j];
                    refs.g[ax][k] = g[j];
                }
            }
            let step = solver.step(&x, &refs);
            if step.status == StepStatus::Solved {
                let sp = StageProblem {
                    p: &problem,
                    x0: &x,
                    refs: &refs,
                    washout: washout_weights(&problem, &x),
                    soft: false,
                    tracking: &tracking,
                };
                let mut runs = Vec::new();
                table::encode(solver.working_set(), |r| runs.push(r));
                out.push(Sample {
                    feature: table::feature(&sp),
                    runs,
                });
            }
            for (ax, xa) in x.iter_mut().enumerate() {
                let [j, j_ang] = step.command[ax];
                let t = chain.step(
                    mca_runtime::ChainState::from_array([xa[0], xa[1], xa[2]]),
                    j,
                );
                let r = chain.step(
                    mca_runtime::ChainState::from_array([xa[3], xa[4], xa[5]]),
                    j_ang,
                );
                *xa = [t.p, t.v, t.a, r.p, r.v, r.a];
            }
        }
    }
    out
}

/// The working set a sample's runs describe (for checks).
pub fn working_set<const N: usize>(runs: &[u32]) -> WorkingSet<N> {
    let points = [[0.0f64; FEATURES]];
    let t = table::Table {
        n: N,
        scale: [1.0; FEATURES],
        points: &points,
        split: &[0],
        set_of: &[0],
        set_start: &[0, runs.len() as u32],
        runs,
    };
    let mut ws = WorkingSet::empty();
    let mut lin = mca_runtime::solver::disc_linearization::DiscLinearization::default();
    t.decode(
        0,
        &mut ws,
        &mut lin,
        &mca_runtime::solver::plan::Plan::default(),
    );
    ws
}
