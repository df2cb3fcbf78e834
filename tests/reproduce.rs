//! `mca reproduce --quick`: the report, every figure it names (a real PNG, with the CSV of its
//! numbers), every table, and the horizon table's numbers taken from the runs themselves.

use std::path::Path;
use std::process::Command;

fn csv_rows(path: &Path) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    r.records()
        .map(|x| x.unwrap().iter().map(String::from).collect())
        .collect()
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn quick_study_writes_the_report_with_every_figure_and_table() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("study");
    let o = Command::new(env!("CARGO_BIN_EXE_mca"))
        .args(["reproduce", "--quick", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    // Not a terminal: no progress bar drawn.
    assert!(stderr.is_empty(), "{stderr}");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("Quick mode"));

    check_figures(&report, &out);
    check_tables(&report, &out);
    check_horizon_table(&report, &out);
    check_rmse_and_classical_tables(&report, &out);
    check_runs_within_limits(&out);
}

/// Every figure the report names exists, is a PNG of real size, and has its numbers beside.
fn check_figures(report: &str, out: &Path) {
    let figures: Vec<&str> = report
        .lines()
        .filter_map(|l| l.strip_prefix("![")?.split_once("](")?.1.strip_suffix(')'))
        .collect();
    assert_eq!(figures.len(), 3 * 2 + 3, "{figures:?}");
    for f in &figures {
        let png = std::fs::read(out.join(f)).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{f}");
        assert!(png.len() > 20_000, "{f}: {} bytes", png.len());
        let data = csv_rows(&out.join(f).with_extension("csv"));
        assert!(data.len() > 10, "{f}");
    }
}

/// Every table is in the report and on disk.
fn check_tables(report: &str, out: &Path) {
    for t in [
        "rmse",
        "perceived",
        "horizon",
        "emulator",
        "cutoff",
        "preview",
        "scale",
        "classical",
    ] {
        assert!(report.contains(&format!("tables/{t}.csv")), "{t}");
        assert!(
            csv_rows(&out.join(format!("tables/{t}.csv"))).len() >= 3,
            "{t}"
        );
    }
}

/// The horizon table is the runs' own numbers; the paper's sit beside them, labelled.
fn check_horizon_table(report: &str, out: &Path) {
    let rows = csv_rows(&out.join("tables/horizon.csv"));
    assert_eq!(rows.len(), 7);
    for row in &rows {
        let n = &row[0];
        let b = summary(&out.join(format!("runs/horizon/slalom_benchmark_n{n}")));
        let f = summary(&out.join(format!("runs/horizon/slalom_fs_n{n}")));
        assert_eq!(b["horizon"].as_u64().unwrap().to_string(), *n);
        assert_eq!(row[3], format!("{:.4}", b["rmse_total"].as_f64().unwrap()));
        assert_eq!(row[7], format!("{:.4}", f["rmse_total"].as_f64().unwrap()));
        assert_eq!(
            row[8],
            format!("{:.2}", f["solve_time_total_s"].as_f64().unwrap())
        );
        assert_eq!(f["scale"].as_f64().unwrap(), 0.15);
        assert_eq!(f["steps"].as_u64().unwrap(), 1000);
    }
    assert!(report.contains("b total (paper)") && report.contains("fs time s (paper)"));
    assert!(report.contains("| 40 |") && report.contains("| 48 |"));
}

/// The RMSE table against the runs of the paper group; the classical table against its runs
/// and the paper group's.
fn check_rmse_and_classical_tables(report: &str, out: &Path) {
    // The RMSE table against the runs of the paper group.
    let rmse = csv_rows(&out.join("tables/rmse.csv"));
    let step_fs = summary(&out.join("runs/paper/step_fs"));
    assert_eq!(
        rmse[0][4],
        format!("{:.4}", step_fs["rmse_long"].as_f64().unwrap())
    );
    // The classical table against its runs and the paper group's: 3 scenarios × 2 plants ×
    // 3 algorithms.
    let classical = csv_rows(&out.join("tables/classical.csv"));
    assert_eq!(classical.len(), 18);
    for row in &classical {
        let run = match row[2].as_str() {
            "classical" => format!("runs/classical/{}_{}", row[0], row[1]),
            alg if row[1] == "model" => format!("runs/paper/{}_{alg}", row[0]),
            alg => format!("runs/emulator/{}_{alg}", row[0]),
        };
        let s = summary(&out.join(&run));
        assert_eq!(
            row[3],
            format!("{:.4}", s["rmse_total"].as_f64().unwrap()),
            "{run}"
        );
        assert_eq!(s["plant"], row[1].as_str(), "{run}");
        assert_eq!(row[12], s["constraint_violations"].to_string(), "{run}");
        assert_eq!(
            row[13],
            s["tilt_rate_exceedance_steps"].to_string(),
            "{run}"
        );
    }
    assert!(report.contains("figures/classical_*.png"));
    for d in ["step", "multisine", "slalom"] {
        assert!(
            out.join(format!("figures/classical_{d}.png")).exists(),
            "{d}"
        );
    }
}

/// Every run is within the platform's limits.
fn check_runs_within_limits(out: &Path) {
    let all: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summaries.json")).unwrap()).unwrap();
    let all = all.as_array().unwrap();
    assert_eq!(all.len(), 41);
    for r in all {
        let s = &r["summary"];
        let counts = s["status_counts"].as_object().unwrap();
        // A step may end on the work budget (the runtime then applies the best feasible plan,
        // `suboptimal`, or its limited iterate, `iteration_cap`, and the report counts it);
        // never numerical trouble.
        assert!(
            counts
                .keys()
                .all(|k| k == "solved" || k == "suboptimal" || k == "iteration_cap"),
            "{}: {counts:?}",
            r["id"]
        );
        // Up to N = 50 the budget suffices (at most 2 steps end on it); at N = 100 and 150
        // it does not on the hard slalom steps (README: the long horizons), and this bounds
        // the share: 45 % of the steps of any run.
        let failures = s["solver_failures"].as_u64().unwrap();
        let bound = if s["horizon"].as_u64().unwrap() <= 50 {
            2
        } else {
            s["steps"].as_u64().unwrap() * 45 / 100
        };
        assert!(failures <= bound, "{}: {counts:?}", r["id"]);
        // On the model plant the limits hold on every step, cap or not (on the emulator the
        // tilt rate is soft).
        if s["plant"] != "emulator" {
            assert_eq!(s["constraint_violations"], 0, "{}", r["id"]);
            assert_eq!(s["tilt_rate_exceedance_steps"], 0, "{}", r["id"]);
        }
    }
}

#[test]
fn reproduce_refuses_a_tuning_the_solvers_were_not_generated_for() {
    let tmp = tempfile::tempdir().unwrap();
    let tuning = tmp.path().join("t.toml");
    std::fs::write(&tuning, "[weights]\nw_f = 4.0\n").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_mca"))
        .args(["reproduce", "--quick", "--tuning", tuning.to_str().unwrap()])
        .args(["--out", tmp.path().join("o").to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--solver generated") && err.contains("use --solver reference"),
        "{err}"
    );
}
