//! Writing `trace.csv` and `summary.json` (DESIGN.md's interfaces).

use super::step_record::TraceRow;
use crate::metrics::Summary;
use std::io::Write;
use std::path::Path;

/// Column names of `trace.csv`: time, then per axis (`long`, `lat`) the references, the
/// plant's specific force and states (angles in degrees), the inputs, then the solve.
pub fn header() -> Vec<String> {
    let mut h = vec!["t".to_string()];
    for ax in ["long", "lat"] {
        for c in [
            "f_ref",
            "a_ref",
            "G_ref",
            "f",
            "a",
            "G",
            "s",
            "v",
            "theta_deg",
            "omega_deg_s",
            "j",
            "j_ang_deg_s3",
        ] {
            h.push(format!("{c}_{ax}"));
        }
    }
    h.extend(["solve_time_us", "iterations", "status"].map(String::from));
    h
}

/// Writes the trace as CSV.
pub fn write_trace(path: &Path, rows: &[TraceRow]) -> std::io::Result<()> {
    write_trace_with(path, rows, &[], |_| Vec::new())
}

/// Writes the trace as CSV with further columns `extra` after DESIGN.md's, row i's values
/// given by `values(i)`.
pub fn write_trace_with(
    path: &Path,
    rows: &[TraceRow],
    extra: &[&str],
    values: impl Fn(usize) -> Vec<String>,
) -> std::io::Result<()> {
    let mut w = csv::Writer::from_path(path)?;
    let mut h = header();
    h.extend(extra.iter().map(|c| c.to_string()));
    w.write_record(h)?;
    for (i, r) in rows.iter().enumerate() {
        let mut rec = vec![format!("{:.4}", r.t)];
        for ax in 0..2 {
            let (f, a, g) = r.reference[ax];
            let p = &r.plant[ax];
            let [j, ja] = r.input[ax];
            for v in [
                f,
                a,
                g,
                p.f,
                p.trans.a,
                p.g,
                p.trans.p,
                p.trans.v,
                p.tilt.p.to_degrees(),
                p.tilt.v.to_degrees(),
                j,
                ja.to_degrees(),
            ] {
                rec.push(format!("{v:.9e}"));
            }
        }
        rec.push(format!("{:.2}", r.solve_time_us));
        rec.push(r.iterations.to_string());
        rec.push(r.status.as_str().to_string());
        rec.extend(values(i));
        w.write_record(&rec)?;
    }
    w.flush()
}

/// Writes the summary as pretty JSON.
pub fn write_summary(path: &Path, s: &Summary) -> std::io::Result<()> {
    let mut f = std::fs::File::create(path)?;
    serde_json::to_writer_pretty(&mut f, s)?;
    writeln!(f)
}
