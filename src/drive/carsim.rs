//! CarSim text exports: the time histories CarSim (Mechanical Simulation) writes from a run
//! as delimited text, one column per output variable.
//!
//! Accepted layout: a header line of variable names; optionally a second line of units; then
//! one sample per line. Columns are separated by commas, tabs or spaces (the header's
//! separator is used for the whole file), and names and units may be in double quotes. The
//! columns read are CarSim's `Time` (s), `Ax` (longitudinal acceleration of the sprung mass,
//! forward positive) and `Ay` (lateral, leftward positive), matched without regard to case;
//! the others are ignored. CarSim writes accelerations in g unless configured otherwise, so
//! without a units line `Ax` and `Ay` are taken as g; a units line may say `g`, `m/s2`,
//! `m/s^2`, `m/s²` or `ft/s2` for them and `s` or `sec` for `Time`.

use super::{read_text, DriveError, DriveSamples};
use std::path::Path;

/// Standard gravity, m/s² per g (the unit CarSim's `Ax`, `Ay` are in by default).
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// Whether `first_line` is a CarSim header: it names `Time`, `Ax` and `Ay`.
pub fn is_header(first_line: &str) -> bool {
    let names: Vec<String> = split(first_line, separator(first_line))
        .map(|c| c.to_ascii_lowercase())
        .collect();
    ["time", "ax", "ay"]
        .iter()
        .all(|n| names.iter().any(|c| c == n))
}

/// Reads a CarSim text export.
pub fn read(path: &Path) -> Result<DriveSamples, DriveError> {
    parse(&read_text(path)?, path)
}

/// Parses the text of a CarSim export; `path` names it in messages.
pub fn parse(text: &str, path: &Path) -> Result<DriveSamples, DriveError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i as u64 + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(DriveError::Empty {
            path: path.into(),
            message: "empty file".into(),
        });
    };
    let sep = separator(header);
    let names: Vec<String> = split(header, sep).map(str::to_string).collect();
    let find = |want: &str| {
        names
            .iter()
            .position(|n| n.eq_ignore_ascii_case(want))
            .ok_or_else(|| DriveError::MissingColumn {
                path: path.into(),
                column: want.into(),
                found: names.join(","),
            })
    };
    let cols = [find("Time")?, find("Ax")?, find("Ay")?];
    let mut factor = [1.0, STANDARD_GRAVITY, STANDARD_GRAVITY];
    let mut out = DriveSamples {
        t: vec![],
        a_long: vec![],
        a_lat: vec![],
    };
    let mut first_data = true;
    for (line_no, line) in lines {
        let cells: Vec<&str> = split(line, sep).collect();
        if first_data {
            first_data = false;
            // A units line: the cell under `Time` is not a number.
            let under_time = cells.get(cols[0]).copied().unwrap_or("");
            if under_time.parse::<f64>().is_err() {
                for (k, &col) in cols.iter().enumerate() {
                    let unit = cells.get(col).copied().unwrap_or("");
                    factor[k] = unit_factor(k == 0, unit).ok_or_else(|| DriveError::Cell {
                        path: path.into(),
                        line: line_no,
                        column: col + 1,
                        name: LABELS[k].into(),
                        message: format!(
                            "unit `{unit}` not understood (time: s; accelerations: g, m/s2, ft/s2)"
                        ),
                    })?;
                }
                continue;
            }
        }
        let vals = row_values(&cells, &cols, &factor, path, line_no)?;
        if let Some(&prev) = out.t.last() {
            if vals[0] <= prev {
                return Err(DriveError::Cell {
                    path: path.into(),
                    line: line_no,
                    column: cols[0] + 1,
                    name: "Time".into(),
                    message: format!("time {} does not increase (previous {prev})", vals[0]),
                });
            }
        }
        out.t.push(vals[0]);
        out.a_long.push(vals[1]);
        out.a_lat.push(vals[2]);
    }
    if out.t.len() < 2 {
        return Err(DriveError::Empty {
            path: path.into(),
            message: "a drive needs at least two data rows".into(),
        });
    }
    Ok(out)
}

/// The columns read: time, then the longitudinal and lateral accelerations.
const LABELS: [&str; 3] = ["Time", "Ax", "Ay"];

/// One data row's time (s) and accelerations (m/s²): the cells under `cols`, times their
/// unit `factor`s; every value finite, the accelerations plausible.
fn row_values(
    cells: &[&str],
    cols: &[usize; 3],
    factor: &[f64; 3],
    path: &Path,
    line_no: u64,
) -> Result<[f64; 3], DriveError> {
    let mut vals = [0.0; 3];
    for (k, &col) in cols.iter().enumerate() {
        let cell = |message: String| DriveError::Cell {
            path: path.into(),
            line: line_no,
            column: col + 1,
            name: LABELS[k].into(),
            message,
        };
        let text = cells
            .get(col)
            .copied()
            .ok_or_else(|| cell("missing value".into()))?;
        let x: f64 = text
            .parse()
            .map_err(|_| cell(format!("`{text}` is not a number")))?;
        if !x.is_finite() {
            return Err(cell(format!("`{text}` is not a finite number")));
        }
        vals[k] = x * factor[k];
        if let Some(message) = super::implausible(vals[k]).filter(|_| k > 0) {
            return Err(cell(message));
        }
    }
    Ok(vals)
}

/// The separator of a line: comma or tab if present, else runs of spaces.
fn separator(line: &str) -> Option<char> {
    [',', '\t', ';'].into_iter().find(|&c| line.contains(c))
}

/// The cells of a line, trimmed and unquoted; `None` splits on whitespace.
fn split(line: &str, sep: Option<char>) -> Box<dyn Iterator<Item = &str> + '_> {
    fn clean(c: &str) -> &str {
        c.trim().trim_matches('"').trim()
    }
    match sep {
        Some(s) => Box::new(line.split(s).map(clean)),
        None => Box::new(line.split_whitespace().map(clean)),
    }
}

/// SI factor of a unit: time (s) or acceleration (m/s²).
fn unit_factor(time: bool, unit: &str) -> Option<f64> {
    let u = unit.to_ascii_lowercase().replace(' ', "");
    if time {
        return matches!(u.as_str(), "s" | "sec" | "secs" | "seconds").then_some(1.0);
    }
    match u.as_str() {
        "g" | "g's" => Some(STANDARD_GRAVITY),
        "m/s2" | "m/s^2" | "m/s²" | "m/s/s" => Some(1.0),
        "ft/s2" | "ft/s^2" | "ft/s²" => Some(0.3048),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headers_and_units() {
        assert!(is_header("\"Time\",\"Ax\",\"Ay\",\"Vx\""));
        assert!(is_header("Time\tAx\tAy"));
        assert!(is_header("TIME  AX  AY"));
        assert!(!is_header("t,a_long,a_lat"));
        assert_eq!(unit_factor(false, "m/s^2"), Some(1.0));
        assert_eq!(unit_factor(false, "G"), Some(STANDARD_GRAVITY));
        assert_eq!(unit_factor(true, "sec"), Some(1.0));
        assert_eq!(unit_factor(false, "km/h"), None);
    }
}
