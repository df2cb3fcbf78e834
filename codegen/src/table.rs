//! Explicit tables as files: the table of one (horizon, algorithm), its header, and the
//! staleness rule.
//!
//! A table file (`tables/n{N}_{alg}.postcard`) is a [`TableFile`] in `postcard`: a header
//! (format version, the hash of the problem it was computed for, horizon, algorithm,
//! dimensions, the training it came from) and the [`TableData`] the runtime's
//! `mca_runtime::table::Table` views. A table is stale when the hash of the problem the
//! tuning now poses differs from its header's ([`problem_hash`]): build.rs then regenerates
//! it into `OUT_DIR` with a warning, and `mca tables check` lists it.

use crate::data::ProblemData;
use crate::formulation::Algorithm;
use crate::tuning::Filter;
use mca_runtime::table::FEATURES;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Version of the file layout; a file of another version is stale.
pub const FORMAT_VERSION: u32 = 1;

/// What a table file says about itself.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TableHeader {
    /// [`FORMAT_VERSION`] at writing.
    pub format: u32,
    /// [`problem_hash`] of the problem the table was computed for.
    pub problem_hash: u64,
    /// Horizon N.
    pub horizon: u32,
    /// Algorithm (`fs`, `benchmark`).
    pub algorithm: String,
    /// Feature dimension (`mca_runtime::table::FEATURES`).
    pub features: u32,
    /// Training points stored.
    pub points: u32,
    /// Distinct working sets stored.
    pub sets: u32,
    /// Runs stored.
    pub runs: u32,
    /// The training it came from (drives, steps, seed), for the reader.
    pub training: String,
}

/// The table itself, in f64 (the emitter writes it in the target's float type).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TableData {
    /// [`problem_hash`] of its problem (repeated from the header for the emitter).
    pub problem_hash: u64,
    /// Per-feature scale of the distance.
    pub scale: Vec<f64>,
    /// Points in k-d tree order (each [`FEATURES`] values; f32 is plenty for a lookup).
    pub points: Vec<[f32; FEATURES]>,
    /// Split dimension per node.
    pub split: Vec<u8>,
    /// Working set of each point.
    pub set_of: Vec<u16>,
    /// Start of each working set's runs (one more entry than sets).
    pub set_start: Vec<u32>,
    /// The runs.
    pub runs: Vec<u32>,
}

/// A table file: header and data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TableFile {
    /// The header.
    pub header: TableHeader,
    /// The data.
    pub data: TableData,
}

/// Why a table file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The file is not a table of this format.
    #[error("{path}: not a table file of format {FORMAT_VERSION}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// The file name of the table of `(n, algorithm)`.
pub fn file_name(n: usize, algorithm: Algorithm) -> String {
    format!("n{n}_{}.postcard", algorithm.as_str())
}

/// A stable hash of what a table depends on: the generated problem's data (the QP itself:
/// model, rows and limits, outputs and weights, washout, slack weight; not ADMM's ρ levels or
/// factors) and the filter that makes the training references. FNV-1a over the values' bits.
pub fn problem_hash(data: &ProblemData, filter: &Filter) -> u64 {
    let data = data.problem();
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |x: f64| {
        for b in x.to_bits().to_le_bytes() {
            h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    eat(data.n as f64);
    eat(data.dt);
    for r in &data.rows {
        eat(r.chain.index() as f64);
        r.c.iter().for_each(|v| eat(*v));
        eat(r.bound);
    }
    for o in &data.outputs {
        o.c.iter().for_each(|v| eat(*v));
        eat(o.weight);
        eat(o.target as u8 as f64);
    }
    data.input_weight.iter().for_each(|v| eat(*v));
    let w = &data.washout;
    [w.k1, w.k2, w.k3, w.delta, w.s_0, w.theta_0]
        .iter()
        .for_each(|v| eat(*v));
    eat(data.stage_scale);
    eat(data.w_delta);
    eat(filter.cutoff_hz);
    eat(filter.order as f64);
    eat(filter.zero_phase as u8 as f64);
    eat(FORMAT_VERSION as f64);
    h
}

impl TableFile {
    /// Serialises to postcard bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        // A Vec-backed serialiser cannot fail for these plain types.
        postcard::to_allocvec(self).unwrap_or_default()
    }

    /// Reads a table file.
    pub fn read(path: &Path) -> Result<Self, TableError> {
        let bytes = std::fs::read(path).map_err(|source| TableError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let file: TableFile = postcard::from_bytes(&bytes).map_err(|e| TableError::Format {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        if file.header.format != FORMAT_VERSION || file.header.features as usize != FEATURES {
            return Err(TableError::Format {
                path: path.to_path_buf(),
                message: format!(
                    "format {} with {} features",
                    file.header.format, file.header.features
                ),
            });
        }
        Ok(file)
    }

    /// Writes the file (only if its bytes change, so unchanged tables keep their time stamp).
    pub fn write(&self, path: &Path) -> Result<bool, TableError> {
        let bytes = self.to_bytes();
        if std::fs::read(path).ok().as_deref() == Some(&bytes[..]) {
            return Ok(false);
        }
        std::fs::write(path, &bytes).map_err(|source| TableError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(true)
    }

    /// Whether the table was computed for the problem with hash `hash`.
    pub fn is_fresh(&self, hash: u64) -> bool {
        self.header.problem_hash == hash && self.data.problem_hash == hash
    }
}

/// Horizons a table can be trained for (the runtime solver is sized at compile time, so
/// training instantiates it for each of these). A tuning's horizon outside the list gets no
/// table; its generated solver then has the shifted candidate only.
pub const TRAINABLE_HORIZONS: [usize; 16] = [
    5, 10, 15, 20, 25, 30, 35, 40, 50, 60, 75, 80, 100, 120, 150, 200,
];

/// Builds a table from training samples: distinct working sets, the points evenly
/// subsampled to `max_points`, per-feature scales 1/(standard deviation), and the k-d tree
/// (median split on the feature of widest scaled spread).
pub fn build(
    samples: &[crate::training::Sample],
    max_points: usize,
    problem_hash: u64,
) -> TableData {
    use std::collections::HashMap;
    let stride = samples.len().div_ceil(max_points.max(1)).max(1);
    let kept: Vec<&crate::training::Sample> = samples.iter().step_by(stride).collect();
    let mut set_index: HashMap<&[u32], u16> = HashMap::new();
    let mut set_start = vec![0u32];
    let mut runs = Vec::new();
    let mut points: Vec<(Vec<f64>, u16)> = Vec::with_capacity(kept.len());
    for s in &kept {
        let next = set_index.len();
        if next >= u16::MAX as usize && !set_index.contains_key(&s.runs[..]) {
            continue;
        }
        let id = *set_index.entry(&s.runs[..]).or_insert_with(|| {
            runs.extend_from_slice(&s.runs);
            set_start.push(runs.len() as u32);
            next as u16
        });
        points.push((s.feature.to_vec(), id));
    }
    let count = points.len().max(1) as f64;
    let scale: Vec<f64> = (0..FEATURES)
        .map(|j| {
            let mean = points.iter().map(|p| p.0[j]).sum::<f64>() / count;
            let var = points.iter().map(|p| (p.0[j] - mean).powi(2)).sum::<f64>() / count;
            1.0 / var.sqrt().max(1e-3)
        })
        .collect();
    let mut split = vec![0u8; points.len()];
    fn tree(p: &mut [(Vec<f64>, u16)], s: &mut [u8], scale: &[f64]) {
        if p.is_empty() {
            return;
        }
        let spread = |j: usize| {
            let (lo, hi) = p.iter().fold((f64::MAX, f64::MIN), |(l, h), q| {
                (l.min(q.0[j]), h.max(q.0[j]))
            });
            (hi - lo) * scale[j]
        };
        let dim = (0..FEATURES)
            .max_by(|&a, &b| spread(a).total_cmp(&spread(b)))
            .unwrap_or(0);
        p.sort_by(|a, b| a.0[dim].total_cmp(&b.0[dim]));
        let mid = p.len() / 2;
        s[mid] = dim as u8;
        let (l, r) = p.split_at_mut(mid);
        let (sl, sr) = s.split_at_mut(mid);
        tree(l, sl, scale);
        tree(&mut r[1..], &mut sr[1..], scale);
    }
    tree(&mut points, &mut split, &scale);
    TableData {
        problem_hash,
        scale,
        set_of: points.iter().map(|p| p.1).collect(),
        points: points
            .into_iter()
            .map(|p| core::array::from_fn(|j| p.0[j] as f32))
            .collect(),
        split,
        set_start,
        runs,
    }
}

/// Trains the table of one generated problem (`None` if its horizon is not in
/// [`TRAINABLE_HORIZONS`]).
pub fn train(
    data: &ProblemData,
    algorithm: Algorithm,
    tuning: &crate::tuning::Tuning,
    settings: &crate::training::TrainingSettings,
) -> Option<TableFile> {
    let hash = problem_hash(data, &tuning.filter);
    macro_rules! horizons {
        ($($n:literal),*) => {
            match data.problem().n {
                $($n => crate::training::samples::<$n>(data, tuning, settings),)*
                _ => return None,
            }
        };
    }
    let samples = horizons!(5, 10, 15, 20, 25, 30, 35, 40, 50, 60, 75, 80, 100, 120, 150, 200);
    let table = build(&samples, settings.max_points, hash);
    Some(TableFile {
        header: TableHeader {
            format: FORMAT_VERSION,
            problem_hash: hash,
            horizon: data.problem().n as u32,
            algorithm: algorithm.as_str().to_string(),
            features: FEATURES as u32,
            points: table.points.len() as u32,
            sets: table.set_start.len().saturating_sub(1) as u32,
            runs: table.runs.len() as u32,
            training: format!("{} ({} exact steps)", settings.describe(), samples.len()),
        },
        data: table,
    })
}

/// What a tuning expects in a table folder: per (horizon, algorithm) its file and the hash
/// of its problem.
#[derive(Clone, Debug, PartialEq)]
pub struct Expected {
    /// Horizon N.
    pub n: usize,
    /// Algorithm.
    pub algorithm: Algorithm,
    /// The file in the folder.
    pub path: PathBuf,
    /// The hash the file must carry.
    pub hash: u64,
}

/// The state of one expected table.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Freshness {
    /// Present, and computed for the problem the tuning poses.
    Fresh,
    /// Present but computed for another problem (or another format).
    Stale,
    /// Not there.
    Missing,
    /// The horizon cannot be trained (not in [`TRAINABLE_HORIZONS`]).
    Untrainable,
}

/// The tables a tuning expects in `dir`, with their problems' data.
pub fn expected(
    tuning: &crate::tuning::Tuning,
    dir: &Path,
) -> Result<Vec<(Expected, ProblemData)>, crate::kkt::KktError> {
    let mut out = Vec::new();
    for &n in &tuning.horizons {
        for algorithm in [Algorithm::FrequencySplitting, Algorithm::Benchmark] {
            let form = crate::formulation::Formulation::new(tuning, algorithm, n);
            let data = ProblemData::build(&form, &crate::kkt::KktSettings::default())?;
            out.push((
                Expected {
                    n,
                    algorithm,
                    path: dir.join(file_name(n, algorithm)),
                    hash: problem_hash(&data, &tuning.filter),
                },
                data,
            ));
        }
    }
    Ok(out)
}

/// Whether the table `e` names is fresh in its folder.
pub fn freshness(e: &Expected) -> Freshness {
    if !TRAINABLE_HORIZONS.contains(&e.n) {
        return Freshness::Untrainable;
    }
    if !e.path.exists() {
        return Freshness::Missing;
    }
    match TableFile::read(&e.path) {
        Ok(f) if f.is_fresh(e.hash) && f.header.horizon as usize == e.n => Freshness::Fresh,
        _ => Freshness::Stale,
    }
}

/// Stack of a training thread, bytes.
const STACK_BYTES: usize = 64 << 20;

/// What [`prepare`] did with one table.
#[derive(Clone, Debug, PartialEq)]
pub struct Prepared {
    /// The table.
    pub expected: Expected,
    /// Its state in the table folder before.
    pub before: Freshness,
    /// Where the table used now lives (the folder's, a regenerated one, or none).
    pub used: Option<PathBuf>,
}

/// The tables of a tuning for a build: each fresh table of `dir` is used as it is; a stale
/// or missing one is trained anew and written to `out` (the folder itself when `out` is
/// `dir`, as `mca tables regenerate` does), in parallel on `threads` threads; `done` is
/// called after each table. Returns what happened to each table and the data of each.
pub fn prepare(
    tuning: &crate::tuning::Tuning,
    dir: &Path,
    out: &Path,
    settings: &crate::training::TrainingSettings,
    threads: usize,
    done: &(dyn Fn(&Expected) + Sync),
) -> Result<Vec<(Prepared, ProblemData, Option<TableFile>)>, TableError> {
    let list = expected(tuning, dir).map_err(|e| TableError::Format {
        path: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    let jobs: Vec<_> = list
        .into_iter()
        .map(|(e, data)| {
            let before = freshness(&e);
            (e, data, before)
        })
        .collect();
    let next = std::sync::atomic::AtomicUsize::new(0);
    type Slot = std::sync::Mutex<Option<Result<(Option<PathBuf>, Option<TableFile>), TableError>>>;
    let slots: Vec<Slot> = jobs.iter().map(|_| std::sync::Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, jobs.len().max(1)) {
            // A solver's workspace is built on the stack before it is boxed: room for N = 200.
            let builder = std::thread::Builder::new().stack_size(STACK_BYTES);
            let spawned = builder.spawn_scoped(scope, || loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some((e, data, before)) = jobs.get(i) else {
                    break;
                };
                let result = match before {
                    Freshness::Fresh => {
                        TableFile::read(&e.path).map(|f| (Some(e.path.clone()), Some(f)))
                    }
                    Freshness::Untrainable => Ok((None, None)),
                    Freshness::Stale | Freshness::Missing => {
                        match train(data, e.algorithm, tuning, settings) {
                            Some(file) => {
                                let path = out.join(file_name(e.n, e.algorithm));
                                file.write(&path).map(|_| (Some(path), Some(file)))
                            }
                            None => Ok((None, None)),
                        }
                    }
                };
                if let Ok(mut slot) = slots[i].lock() {
                    *slot = Some(result);
                }
                done(e);
            });
            if spawned.is_err() {
                break;
            }
        }
    });
    let mut result = Vec::with_capacity(jobs.len());
    for ((expected, data, before), slot) in jobs.into_iter().zip(slots) {
        let done = slot
            .into_inner()
            .ok()
            .flatten()
            .unwrap_or_else(|| Ok((None, None)))?;
        result.push((
            Prepared {
                expected,
                before,
                used: done.0,
            },
            data,
            done.1,
        ));
    }
    Ok(result)
}
