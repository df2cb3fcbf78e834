//! The equal-power cut-off (`--cutoff auto`) on signals whose answer is known, and its CLI.

use mca::spectrum::{equal_power_cutoff, power_spectrum};
use std::f64::consts::PI;
use std::process::Command;

fn sines(lines: &[(f64, f64)], secs: f64, dt: f64) -> Vec<f64> {
    (0..(secs / dt) as usize)
        .map(|i| {
            let t = i as f64 * dt;
            lines
                .iter()
                .map(|(f, a)| a * (2.0 * PI * f * t).sin())
                .sum()
        })
        .collect()
}

#[test]
fn three_equal_lines_split_at_the_middle_one() {
    // Equal power at 0.1, 0.3 and 0.9 Hz: half the power lies below the middle line's centre.
    let x = sines(&[(0.1, 1.0), (0.3, 1.0), (0.9, 1.0)], 100.0, 0.01);
    let fc = equal_power_cutoff(&[&x], 0.01).unwrap();
    assert!((fc - 0.3).abs() < 0.01, "{fc}");
    // Scaling the signal (the motion scale k) does not move it; a second axis adds power.
    let scaled: Vec<f64> = x.iter().map(|v| 0.2 * v).collect();
    assert!((equal_power_cutoff(&[&scaled], 0.01).unwrap() - fc).abs() < 1e-12);
    let y = sines(&[(0.9, 2.0)], 100.0, 0.01);
    let both = equal_power_cutoff(&[&x, &y], 0.01).unwrap();
    assert!((both - 0.9).abs() < 0.01, "{both}");
}

#[test]
fn unequal_lines_split_inside_the_dominant_one_and_silence_has_no_cutoff() {
    // 4 : 1 power at 0.2 and 2 Hz: the half-power point falls within the 0.2 Hz line.
    let x = sines(&[(0.2, 2.0), (2.0, 1.0)], 50.0, 0.01);
    let fc = equal_power_cutoff(&[&x], 0.01).unwrap();
    assert!((fc - 0.2).abs() < 0.03, "{fc}");
    assert_eq!(equal_power_cutoff(&[&vec![0.0; 500]], 0.01), None);
    let (f, p) = power_spectrum(&x, 0.01);
    assert_eq!(f.len(), p.len());
    assert!((f[1] - 0.02).abs() < 1e-12);
}

#[test]
fn cli_cutoff_values() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let run = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_mca"))
            .args([
                "simulate",
                "--scenario",
                "multisine",
                "--solver",
                "generated",
            ])
            .args(["--out", out.to_str().unwrap()])
            .args(extra)
            .output()
            .unwrap()
    };
    let ok = run(&["--cutoff", "auto"]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let fc = s["cutoff_hz"].as_f64().unwrap();
    // The multisine's power is mostly in its 0.1 and 0.15 Hz lines (1 and 0.8 m/s²).
    assert!(fc > 0.1 && fc < 0.15, "{fc}");
    for (args, expect) in [
        (
            &["--cutoff", "fast"][..],
            "--cutoff fast: must be `auto` or a frequency",
        ),
        (&["--cutoff", "60"][..], "in (0, 50)"),
        (
            &["--cutoff", "auto", "--preview", "none"][..],
            "--preview none does not know",
        ),
    ] {
        let o = run(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(expect), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    }
}
