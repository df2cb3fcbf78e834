//! `mca simulate` writes the files of DESIGN.md; drive files at other rates are resampled.

use std::process::Command;

#[test]
fn simulate_writes_summary_and_trace_with_the_contract_keys() {
    let dir = tempfile::tempdir().unwrap();
    // A 6 s drive at 50 Hz with an extra column, columns out of order.
    let mut csv = String::from("a_lat,speed,t,a_long\n");
    for i in 0..=300 {
        let t = i as f64 * 0.02;
        let a = if t > 1.0 { 0.5 } else { 0.0 };
        csv.push_str(&format!("{},{},{t},{}\n", -a, 20.0, a));
    }
    let drive = dir.path().join("d.csv");
    std::fs::write(&drive, csv).unwrap();
    let out = dir.path().join("run");
    let status = Command::new(env!("CARGO_BIN_EXE_mca"))
        .args([
            "simulate",
            "--scenario",
            drive.to_str().unwrap(),
            "--algorithm",
            "benchmark",
            "--horizon",
            "30",
            "--solver",
            "reference",
            "--plant",
            "model",
            "--scale",
            "0.5",
            "--out",
            out.to_str().unwrap(),
        ])
        .status()
        .unwrap();
    assert!(status.success());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in [
        "scenario",
        "algorithm",
        "horizon",
        "solver",
        "plant",
        "steps",
        "rmse_long",
        "rmse_lat",
        "rmse_total",
        "max_abs_s",
        "max_abs_theta_deg",
        "max_abs_omega_deg_s",
        "max_disp_radius",
        "constraint_violations",
        "tilt_rate_exceedance_steps",
        "max_tilt_rate_excess_deg_s",
        "deadline_misses",
        "solve_time_total_s",
        "solve_time_median_us",
        "solve_time_p99_us",
        "solve_time_max_us",
        "iterations_median",
        "iterations_max",
        "table_hits",
        "solver_failures",
    ] {
        assert!(summary.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(summary["steps"], 601); // 6 s resampled to 0.01 s
    assert_eq!(summary["algorithm"], "benchmark");
    assert_eq!(summary["horizon"], 30);
    assert_eq!(summary["scale"], 0.5);
    assert_eq!(summary["constraint_violations"], 0);
    assert_eq!(summary["tilt_rate_exceedance_steps"], 0);
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let mut lines = trace.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header, mca::trace::header());
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 601);
    // Scaled reference at t = 3 s: 0.5 · 0.5 on the longitudinal axis, the opposite lateral.
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let r = &rows[300];
    assert!((r[col("f_ref_long")].parse::<f64>().unwrap() - 0.25).abs() < 1e-12);
    assert!((r[col("f_ref_lat")].parse::<f64>().unwrap() + 0.25).abs() < 1e-12);
}

#[test]
fn recommend_scale_prints_the_papers_factors() {
    let out = Command::new(env!("CARGO_BIN_EXE_mca"))
        .args(["recommend-scale", "--scenario", "multisine"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    // k_ω = (π/60) g cos 30° / max|ḟ|; the multisine's max|ḟ| is 2π Σ Aᵢfᵢ = 2π·0.54 at t = 0.
    let k_omega = (std::f64::consts::PI / 60.0) * 9.81 * 30f64.to_radians().cos()
        / (2.0 * std::f64::consts::PI * 0.54);
    assert!(
        text.contains(&format!("suggested scale k = {k_omega:.4}")),
        "{text}"
    );
}

/// The QP `½zᵀPz + qᵀz` subject to `l ≤ Az ≤ u` in the solver-neutral form.
fn box_qp(p: &[Vec<f64>], q: &[f64], a: &[Vec<f64>], l: &[f64], u: &[f64]) -> mca_codegen::ConeQp {
    let n = q.len();
    mca_codegen::ConeQp {
        n,
        p_upper: (0..n)
            .flat_map(|i| (i..n).map(move |j| (i, j)))
            .map(|(i, j)| (i, j, p[i][j]))
            .filter(|e| e.2 != 0.0)
            .collect(),
        q: q.to_vec(),
        boxes: a
            .iter()
            .zip(l)
            .zip(u)
            .map(|((row, &lo), &hi)| mca_codegen::qp::BoxRow {
                row: row
                    .iter()
                    .enumerate()
                    .filter(|e| *e.1 != 0.0)
                    .map(|(j, c)| (j, *c))
                    .collect(),
                lo,
                hi,
            })
            .collect(),
        ..Default::default()
    }
}

#[test]
fn export_qp_writes_qps_whose_solution_an_outside_solver_confirms() {
    let dir = tempfile::tempdir().unwrap();
    let status = Command::new(env!("CARGO_BIN_EXE_mca"))
        .args([
            "export-qp",
            "--scenario",
            "multisine",
            "--horizon",
            "25",
            "--steps",
            "4",
            "--out",
            dir.path().to_str().unwrap(),
        ])
        .status()
        .unwrap();
    assert!(status.success());
    let text = std::fs::read_to_string(dir.path().join("qps.jsonl")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 4);
    for line in lines {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let vec = |k: &str| -> Vec<f64> {
            v[k].as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        let mat = |k: &str| -> Vec<Vec<f64>> {
            v[k].as_array()
                .unwrap()
                .iter()
                .map(|r| {
                    r.as_array()
                        .unwrap()
                        .iter()
                        .map(|x| x.as_f64().unwrap())
                        .collect()
                })
                .collect()
        };
        let (n, m) = (
            v["n"].as_u64().unwrap() as usize,
            v["m"].as_u64().unwrap() as usize,
        );
        let (p, a) = (mat("P"), mat("A"));
        let (q, l, u, x) = (vec("q"), vec("l"), vec("u"), vec("x"));
        assert_eq!((n, p.len(), q.len(), x.len()), (100, 100, 100, 100));
        assert_eq!((a.len(), l.len(), u.len()), (m, m, m));
        for i in 0..n {
            for j in 0..n {
                assert_eq!(p[i][j], p[j][i]);
            }
        }
        // x is feasible for the exported rows.
        for ((row, lo), hi) in a.iter().zip(&l).zip(&u) {
            let ax: f64 = row.iter().zip(&x).map(|(a, b)| a * b).sum();
            assert!(ax >= lo - 1e-5 && ax <= hi + 1e-5, "{lo} ≤ {ax} ≤ {hi}");
        }
        let obj = |z: &[f64]| {
            let quad: f64 = (0..n)
                .map(|i| z[i] * (0..n).map(|j| p[i][j] * z[j]).sum::<f64>())
                .sum();
            0.5 * quad + q.iter().zip(z).map(|(a, b)| a * b).sum::<f64>()
        };
        assert!((obj(&x) - v["objective"].as_f64().unwrap()).abs() < 1e-9);
        // Clarabel on the exported QP finds nothing better.
        let qp = box_qp(&p, &q, &a, &l, &u);
        let r = mca::reference_solver::solve_qp(&qp, &Default::default());
        assert!(r.status.is_solved());
        let scale = r.objective.abs().max(1e-6);
        assert!(
            obj(&x) - r.objective <= 1e-4 * scale,
            "{} vs {}",
            obj(&x),
            r.objective
        );
    }
}

#[test]
fn simulate_runs_the_classical_washout_with_the_same_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = Command::new(env!("CARGO_BIN_EXE_mca"))
        .args(["simulate", "--scenario", "step", "--algorithm", "classical"])
        .args(["--plant", "emulator", "--timing-repeats", "3"])
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["algorithm"], "classical");
    assert_eq!(summary["solver"], "none");
    assert_eq!(summary["plant"], "emulator");
    assert_eq!(summary["solver_failures"], 0);
    assert!(summary["limited_steps"].as_u64().is_some());
    assert!(summary["rmse_total"].as_f64().unwrap() > 0.0);
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    assert_eq!(
        trace.lines().count(),
        1 + summary["steps"].as_u64().unwrap() as usize
    );
}

#[test]
fn bench_compares_every_solver_it_was_built_with() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_mca"))
        .args([
            "bench",
            "--scenario",
            "step",
            "--horizon",
            "25",
            "--max-steps",
            "20",
            "--algorithm",
            "fs,benchmark",
        ])
        .args(["--out", dir.path().to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8(out.stdout).unwrap();
    for solver in ["hybrid", "admm+refine", "admm", "clarabel"] {
        assert!(
            table.contains(&format!("| {solver} |")),
            "no {solver} row:\n{table}"
        );
    }
    // OSQP's rows exactly when the binary has the `osqp` feature (scripts/test.sh enables it).
    assert_eq!(
        table.contains("| osqp |"),
        cfg!(feature = "osqp"),
        "{table}"
    );
    let md = std::fs::read_to_string(dir.path().join("bench.md")).unwrap();
    assert!(md.contains("| hybrid |"));
    // One row per algorithm; every step is scored, and the hybrid is exact to the claim on
    // each (against Clarabel's optimum of the same problem).
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("bench.json")).unwrap())
            .unwrap();
    let rows = json.as_array().unwrap();
    let algorithms: Vec<_> = rows.iter().map(|r| r["algorithm"].clone()).collect();
    assert_eq!(algorithms, ["fs", "benchmark"], "{json}");
    for row in rows {
        let hybrid = row["solvers"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["solver"] == "hybrid")
            .unwrap();
        assert_eq!(hybrid["scored"], 20, "{hybrid}");
        assert_eq!(hybrid["exact"], 20, "{hybrid}");
    }
}
