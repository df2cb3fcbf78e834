//! Explicit tables as files: the table of one (horizon, algorithm), its header, and the
//! staleness rule.
//!
//! A table file (`tables/n{N}_{alg}.postcard`) is a [`TableFile`] in `postcard`: a header
//! (format version, the hash of the problem it was computed for, horizon, algorithm,
//! dimensions, the training it came from) and the [`TableData`] the runtime's
//! `mca_runtime::table::Table` views. A table is stale when the hash of the problem the
//! tuning now poses differs from its header's ([`problem_hash`]): build.rs then regenerates
//! it into `OUT_DIR` with a warning, and `mca tables check` lists it.

use crate::kkt::ProblemData;
use crate::problem::Algorithm;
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
    /// Points in k-d tree order (each [`FEATURES`] values).
    pub points: Vec<Vec<f64>>,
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
