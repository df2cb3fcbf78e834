//! Drive files: recorded or designed vehicle accelerations, the CSV contract of DESIGN.md.
//!
//! Header required, columns `t,a_long,a_lat` (s, m/s², m/s²) in any order, extra columns
//! ignored, `t` strictly increasing. Any sample rate is accepted and resampled (linear
//! interpolation) to the MPC's sample time.
//!
//! Recorded drives in two other formats are read as well: KITTI raw OXTS folders
//! ([`kitti`]) and CarSim text exports ([`carsim`]); [`read_any`] tells them apart. What a
//! drive's samples show of a faulty recording is [`faults`]'s.

pub mod carsim;
pub mod faults;
pub mod kitti;
pub mod text;

use faults::SampleTiming;
use std::path::{Path, PathBuf};

/// A drive on the MPC's time grid: vehicle accelerations per axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Drive {
    /// Scenario name (built-in name or file path).
    pub name: String,
    /// Time of the first sample, s.
    pub t0: f64,
    /// Sample time, s.
    pub dt: f64,
    /// Longitudinal vehicle acceleration a_veh,long, m/s².
    pub a_long: Vec<f64>,
    /// Lateral vehicle acceleration a_veh,lat, m/s².
    pub a_lat: Vec<f64>,
    /// The paper's scaling factor for this scenario (1 for drive files).
    pub default_scale: f64,
    /// How the recording was sampled before resampling: drives read from a file only
    /// (`None` for the built-in scenarios and generated drives).
    pub timing: Option<SampleTiming>,
}

impl Drive {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.a_long.len()
    }
    /// True when the drive has no samples.
    pub fn is_empty(&self) -> bool {
        self.a_long.is_empty()
    }
    /// Duration, s.
    pub fn duration(&self) -> f64 {
        self.len().saturating_sub(1) as f64 * self.dt
    }
}

/// Error reading a drive file. Every variant names the file; cell errors name line and column.
#[derive(Debug, thiserror::Error)]
pub enum DriveError {
    /// The file could not be read.
    #[error("{path}: cannot read drive file: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A required column is missing from the header.
    #[error("{path}:1: header has no column `{column}` (need t,a_long,a_lat; found {found})")]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The missing column's name.
        column: String,
        /// The header as found.
        found: String,
    },
    /// A cell is missing, not a number, not finite, or out of order.
    #[error("{path}:{line}:{column}: column `{name}`: {message}")]
    Cell {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// 1-based column.
        column: usize,
        /// The column's name.
        name: String,
        /// What is wrong.
        message: String,
    },
    /// The CSV layer failed (e.g. invalid UTF-8).
    #[error("{path}:{line}: {message}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// What is wrong.
        message: String,
    },
    /// The file is binary, not text (a NUL byte or invalid UTF-8).
    #[error("{path}:{line}: not text: binary data at byte {byte}")]
    NotText {
        /// The file.
        path: PathBuf,
        /// 1-based line where the binary data starts.
        line: u64,
        /// 0-based byte offset where it starts.
        byte: usize,
    },
    /// An empty file, no data (or a single sample: a drive needs a duration).
    #[error("{path}: {message}")]
    Empty {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// A drive as read from a file: the samples as given.
#[derive(Clone, Debug, PartialEq)]
pub struct DriveSamples {
    /// Time, s.
    pub t: Vec<f64>,
    /// Longitudinal vehicle acceleration, m/s².
    pub a_long: Vec<f64>,
    /// Lateral vehicle acceleration, m/s².
    pub a_lat: Vec<f64>,
}

/// The largest vehicle acceleration a drive file may hold, m/s² (about 100 g): a recorded
/// value beyond it is corrupt data, and squaring it would overflow the metrics.
pub const MAX_ACCELERATION: f64 = 1000.0;

/// The message for an acceleration beyond [`MAX_ACCELERATION`], if `x` is one.
pub(crate) fn implausible(x: f64) -> Option<String> {
    (x.abs() > MAX_ACCELERATION).then(|| {
        format!("{x} m/s² is beyond any vehicle's acceleration (at most {MAX_ACCELERATION})")
    })
}

/// Reads a drive in any supported format: a folder is a KITTI drive, a file whose header
/// names CarSim's `Time`, `Ax` and `Ay` is a CarSim export, anything else the CSV contract.
pub fn read_any(path: &Path) -> Result<DriveSamples, DriveError> {
    if path.is_dir() {
        return kitti::read(path);
    }
    let text = std::fs::read(path).map_err(|source| DriveError::Io {
        path: path.into(),
        source,
    })?;
    text::check(&text, path)?;
    let first = text
        .split(|&b| b == b'\n')
        .find(|l| !l.iter().all(u8::is_ascii_whitespace))
        .unwrap_or(&[]);
    if carsim::is_header(&String::from_utf8_lossy(first)) {
        return carsim::read(path);
    }
    parse(&text, path)
}

/// Reads a text file of a drive format (KITTI, CarSim): I/O and UTF-8 errors name the file.
fn read_text(path: &Path) -> Result<String, DriveError> {
    let bytes = std::fs::read(path).map_err(|source| DriveError::Io {
        path: path.into(),
        source,
    })?;
    text::not_binary(&bytes, path)?;
    String::from_utf8(bytes).map_err(|e| DriveError::Csv {
        path: path.into(),
        line: 1,
        message: format!("not UTF-8 text: {e}"),
    })
}

/// Reads a drive file (the CSV contract).
pub fn read(path: &Path) -> Result<DriveSamples, DriveError> {
    let text = std::fs::read(path).map_err(|source| DriveError::Io {
        path: path.into(),
        source,
    })?;
    parse(&text, path)
}

/// Parses drive CSV bytes; `path` names the source in messages.
pub fn parse(bytes: &[u8], path: &Path) -> Result<DriveSamples, DriveError> {
    text::check(bytes, path)?;
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let csv_err = |e: csv::Error| DriveError::Csv {
        path: path.into(),
        line: e.position().map_or(1, |p| p.line()),
        message: e.to_string(),
    };
    let header = rdr.headers().map_err(csv_err)?.clone();
    let found = header.iter().collect::<Vec<_>>().join(",");
    let names = ["t", "a_long", "a_lat"];
    let mut idx = [0usize; 3];
    for (slot, name) in idx.iter_mut().zip(names) {
        *slot = header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| DriveError::MissingColumn {
                path: path.into(),
                column: name.into(),
                found: if found.is_empty() {
                    "nothing".into()
                } else {
                    found.clone()
                },
            })?;
    }
    let mut out = DriveSamples {
        t: vec![],
        a_long: vec![],
        a_lat: vec![],
    };
    for rec in rdr.records() {
        let rec = rec.map_err(csv_err)?;
        let line = rec.position().map_or(0, |p| p.line());
        if rec.iter().all(|c| c.is_empty()) {
            continue; // blank line
        }
        let mut vals = [0.0; 3];
        for ((v, &col), name) in vals.iter_mut().zip(&idx).zip(names) {
            let cell = |message: String| DriveError::Cell {
                path: path.into(),
                line,
                column: col + 1,
                name: name.into(),
                message,
            };
            let text = rec.get(col).ok_or_else(|| cell("missing value".into()))?;
            if text.is_empty() {
                return Err(cell("empty cell".into()));
            }
            let x: f64 = text
                .parse()
                .map_err(|_| cell(format!("`{text}` is not a number")))?;
            if !x.is_finite() {
                return Err(cell(format!("`{text}` is not a finite number")));
            }
            if let Some(message) = implausible(x).filter(|_| name != "t") {
                return Err(cell(message));
            }
            *v = x;
        }
        if let Some(&prev) = out.t.last() {
            if vals[0] <= prev {
                return Err(DriveError::Cell {
                    path: path.into(),
                    line,
                    column: idx[0] + 1,
                    name: "t".into(),
                    message: format!("time {} does not increase (previous {prev})", vals[0]),
                });
            }
        }
        out.t.push(vals[0]);
        out.a_long.push(vals[1]);
        out.a_lat.push(vals[2]);
    }
    match out.t.len() {
        0 => Err(DriveError::Empty {
            path: path.into(),
            message: "no data rows after the header".into(),
        }),
        1 => Err(DriveError::Empty {
            path: path.into(),
            message: "a single data row: a drive needs at least two samples".into(),
        }),
        _ => Ok(out),
    }
}

impl DriveSamples {
    /// Resamples to a uniform grid `t_0 + i·dt` up to the last sample, by linear interpolation.
    /// Returns `(t_0, a_long, a_lat)`; fewer than two samples (which [`parse`] rejects) are
    /// returned as they are.
    pub fn resample(&self, dt: f64) -> (f64, Vec<f64>, Vec<f64>) {
        if self.t.len() < 2 || !dt.is_finite() || dt <= 0.0 {
            let t0 = self.t.first().copied().unwrap_or(0.0);
            return (t0, self.a_long.clone(), self.a_lat.clone());
        }
        let t0 = self.t[0];
        let span = self.t[self.t.len() - 1] - t0;
        let count = (span / dt + 1e-9).floor() as usize + 1;
        let mut long = Vec::with_capacity(count);
        let mut lat = Vec::with_capacity(count);
        let mut seg = 0;
        for i in 0..count {
            let t = t0 + i as f64 * dt;
            while seg + 2 < self.t.len() && self.t[seg + 1] < t {
                seg += 1;
            }
            let (ta, tb) = (self.t[seg], self.t[seg + 1]);
            let w = ((t - ta) / (tb - ta)).clamp(0.0, 1.0);
            long.push(self.a_long[seg] + w * (self.a_long[seg + 1] - self.a_long[seg]));
            lat.push(self.a_lat[seg] + w * (self.a_lat[seg + 1] - self.a_lat[seg]));
        }
        (t0, long, lat)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resample_interpolates_and_keeps_short_drives_as_they_are() {
        let d = DriveSamples {
            t: vec![0.0, 0.02, 0.04],
            a_long: vec![0.0, 1.0, 0.0],
            a_lat: vec![2.0; 3],
        };
        let (t0, long, lat) = d.resample(0.01);
        assert_eq!(t0, 0.0);
        assert_eq!(long.len(), 5);
        assert!((long[1] - 0.5).abs() < 1e-12 && (long[3] - 0.5).abs() < 1e-12);
        assert!(lat.iter().all(|v| (v - 2.0).abs() < 1e-12));
        let empty = DriveSamples {
            t: vec![],
            a_long: vec![],
            a_lat: vec![],
        };
        assert_eq!(empty.resample(0.01), (0.0, vec![], vec![]));
    }
}
