//! Fault drives: what a real input does wrong, fed to every algorithm with and without a
//! known drive. A sensor that freezes for 2 s, one sample of 100 m/s², a drive that ends in
//! the middle of a manoeuvre, and a 10 Hz recording with jittered timestamps. Whatever the
//! input, no hard limit and no tilt-rate threshold is exceeded on the model plant, every step
//! returns a command, the solver never reports numerical trouble, and `summary.json`'s
//! `input_faults` names the drive's fault.

use mca::preview::Preview;
use mca::scenario::{self, Drive};
use mca::simulate::{self, Cueing, SimConfig, SolverKind};
use mca_codegen::Algorithm;

const DT: f64 = 0.01;

/// The held-out city drive's first 60 s at the tuning's rate.
fn city() -> Drive {
    let d = scenario::load("tests/data/drives/city.csv", DT).unwrap();
    let n = (60.0 / DT) as usize;
    Drive {
        a_long: d.a_long[..n].to_vec(),
        a_lat: d.a_lat[..n].to_vec(),
        ..d
    }
}

fn named(d: Drive, name: &str) -> Drive {
    Drive {
        name: name.into(),
        ..d
    }
}

/// One sample held for 2 s from 20 s (a frozen sensor).
fn frozen() -> Drive {
    let mut d = city();
    let (from, to) = ((20.0 / DT) as usize, (22.0 / DT) as usize);
    let (long, lat) = (d.a_long[from], d.a_lat[from]);
    d.a_long[from..to].fill(long);
    d.a_lat[from..to].fill(lat);
    named(d, "frozen sensor")
}

/// One sample of 100 m/s² on both axes at 30 s.
fn spike() -> Drive {
    let mut d = city();
    let i = (30.0 / DT) as usize;
    d.a_long[i] = 100.0;
    d.a_lat[i] = -100.0;
    named(d, "spike")
}

/// The paper's step cut 1 s into its braking, where the cue is strongest.
fn cut_short() -> Drive {
    let d = scenario::builtin("step", DT).unwrap();
    let onset = d
        .a_long
        .iter()
        .position(|a| a.abs() > 0.5 * d.a_long.iter().fold(0.0f64, |m, v| m.max(v.abs())))
        .unwrap();
    let n = onset + (1.0 / DT) as usize;
    Drive {
        a_long: d.a_long[..n].to_vec(),
        a_lat: d.a_lat[..n].to_vec(),
        default_scale: 1.0,
        ..named(d, "cut short")
    }
}

/// A 10 Hz recording with timestamps jittered by up to ±30 ms: braking and cornering at
/// 0.1–0.3 Hz, up to 4 m/s², read and resampled as any drive file.
fn jittered(dir: &std::path::Path) -> Drive {
    let mut csv = String::from("t,a_long,a_lat\n");
    // A fixed pseudo-random jitter (a linear congruential sequence): the test is repeatable.
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut jitter = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.06
    };
    for i in 0..600 {
        let t = i as f64 * 0.1 + if i == 0 { 0.0 } else { jitter() };
        let w = std::f64::consts::TAU;
        let long = 4.0 * (w * 0.1 * t).sin().powi(3);
        let lat = 3.0 * (w * 0.27 * t).sin();
        csv.push_str(&format!("{t:.4},{long:.4},{lat:.4}\n"));
    }
    let path = dir.join("jittered.csv");
    std::fs::write(&path, csv).unwrap();
    named(
        scenario::load(path.to_str().unwrap(), DT).unwrap(),
        "jittered 10 Hz",
    )
}

#[test]
fn no_fault_drive_breaks_a_limit_or_the_solver() {
    let dir = tempfile::tempdir().unwrap();
    let drives = [frozen(), spike(), cut_short(), jittered(dir.path())];
    let mut runs = Vec::new();
    for d in &drives {
        for (cueing, algorithm) in [
            (Cueing::Mpc, Algorithm::FrequencySplitting),
            (Cueing::Mpc, Algorithm::Benchmark),
            (Cueing::Classical, Algorithm::FrequencySplitting),
        ] {
            for preview in [Preview::Known, Preview::None] {
                let cfg = SimConfig {
                    cueing,
                    solver: SolverKind::Generated,
                    preview,
                    // At k = 1 the drives ask for far more than the platform has.
                    scale: Some(1.0),
                    ..SimConfig::reference(algorithm, 40)
                };
                runs.push((d.clone(), cfg));
            }
        }
    }
    for ((d, cfg), result) in runs.iter().zip(simulate::simulate_all(&runs)) {
        let run = result.unwrap();
        let s = &run.summary;
        let what = format!("{} {} preview {}", d.name, s.algorithm, s.preview);
        assert_eq!(s.steps, d.len(), "{what}: a command every step");
        assert_eq!(s.constraint_violations, 0, "{what}: {:?}", s.margins);
        assert_eq!(s.tilt_rate_exceedance_steps, 0, "{what}: {:?}", s.margins);
        assert!(
            run.trace
                .iter()
                .all(|r| r.input.iter().flatten().all(|u| u.is_finite())),
            "{what}: a non-finite command"
        );
        assert!(
            !s.status_counts.contains_key("numerical_trouble"),
            "{what}: {:?}",
            s.status_counts
        );
        if cfg.cueing == Cueing::Classical {
            assert_eq!(s.solver_failures, 0, "{what}: {:?}", s.status_counts);
        }
        // Every fault is flagged: the held run and the spike only where they were made (the
        // clean drives have neither, the test below), the cut; the jitter is visible in the
        // timing. (The 60 s cuts of the city drive end accelerating too, and say so.)
        let f = &s.input_faults;
        assert_eq!(
            f.held_runs,
            (d.name == "frozen sensor") as usize,
            "{what}: {f:?}"
        );
        assert_eq!(f.spikes, (d.name == "spike") as usize, "{what}: {f:?}");
        if d.name == "cut short" {
            assert!(f.ends_accelerating && f.any(), "{what}: {f:?}");
        }
        if d.name == "frozen sensor" {
            assert!((f.held_longest_s - 1.99).abs() < 1e-9, "{what}: {f:?}");
        }
        if d.name == "jittered 10 Hz" {
            let t = f.timing.expect("a file's timing");
            assert!(t.irregular_intervals > 100, "{what}: {t:?}");
            // Each time is off by up to 30 ms, so an interval by up to 60 ms; no gap.
            assert!(
                t.max_interval_error_s <= 0.0601 && t.gaps == 0,
                "{what}: {t:?}"
            );
        }
    }
}

#[test]
fn the_held_out_drives_show_no_input_fault() {
    // The control of the test above: the clean recordings it starts from are not flagged.
    for path in [
        "tests/data/drives/city.csv",
        "tests/data/drives/highway.csv",
    ] {
        let d = scenario::load(path, DT).unwrap();
        let f = mca::drive::faults::check(&d, &Default::default());
        assert!(!f.any(), "{path}: {f:?}");
        assert!(f.timing.is_some(), "{path}: a file's timing is recorded");
    }
    for name in scenario::BUILTIN {
        let d = scenario::builtin(name, DT).unwrap();
        let f = mca::drive::faults::check(&d, &Default::default());
        assert!(!f.any(), "{name}: {f:?}");
    }
}
