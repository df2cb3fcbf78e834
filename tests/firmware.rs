//! The generated solver on an emulated Cortex-M4F against the host.
//!
//! `scripts/firmware.sh` builds `firmware/` for thumbv7em-none-eabihf with the f32 solvers
//! generated from mca.toml (N = 25, 40; written by [`mca_codegen::device::source`] here), runs it on `qemu-system-arm -machine mps2-an386` and
//! records what it printed. This test runs that script, replays the same loop
//! ([`mca_runtime::demo`]) on the host in f32 with the same data, and compares every step;
//! then it compares f32 with f64 on the host, and reports sizes and work per step. The
//! firmware's N = 40 loop under its work budget is replayed and compared the same way, and
//! every one of its steps must end within the firmware's instruction bound.
//!
//! Tolerances: the device and the host execute the same IEEE-754 single-precision operations
//! (Rust does not contract to FMA, `sqrtf` is correctly rounded on both), so the commands must
//! agree to 1e-5 of the largest command magnitude (in practice they are bit-identical).

use mca_codegen::{kkt::KktSettings, ProblemData};
use mca_codegen::{Algorithm, Formulation, Tuning};
use mca_runtime::demo::{self, DemoConfig};
use mca_runtime::solver::{References, Settings, Solver};
use std::process::Command;

#[derive(Debug, Clone, PartialEq)]
struct Line {
    /// Whether the step ran under the firmware's work budget.
    budgeted: bool,
    n: usize,
    index: usize,
    command: [f64; 4],
    status: String,
    iterations: u32,
    ticks: u64,
    /// Work units the step charged ([`mca_runtime::solver::StepStats::work`]).
    work: u32,
}

/// The firmware's work budget: units per step, the instructions a step may take and the
/// instructions per unit it assumes.
#[derive(Debug, Clone, Copy, Default)]
struct DeviceBudget {
    units: u32,
    instructions: f64,
    per_unit: f64,
}

/// What the firmware printed: its steps, instructions per SysTick tick, solver sizes per
/// horizon and its work budget.
struct Output {
    lines: Vec<Line>,
    per_tick: f64,
    sizes: Vec<(usize, usize)>,
    budget: DeviceBudget,
}

fn parse(text: &str) -> Output {
    let mut lines = Vec::new();
    let mut per_tick = f64::NAN;
    let mut sizes = Vec::new();
    let mut budget = DeviceBudget::default();
    for l in text.lines() {
        let f: Vec<&str> = l.split_whitespace().collect();
        match f.first() {
            Some(&tag @ ("step" | "budgeted")) => {
                let num = |i: usize| f[i].parse::<f64>().unwrap();
                lines.push(Line {
                    budgeted: tag == "budgeted",
                    n: f[1].trim_start_matches("N=").parse().unwrap(),
                    index: f[2].parse().unwrap(),
                    command: [num(3), num(4), num(5), num(6)],
                    status: f[7].to_string(),
                    iterations: f[8].parse().unwrap(),
                    ticks: f[9].parse().unwrap(),
                    work: f[10].parse().unwrap(),
                });
            }
            Some(&"calibration") => {
                let ins: f64 = f[2].parse().unwrap();
                let ticks: f64 = f[4].parse().unwrap();
                per_tick = ins / ticks;
            }
            Some(&"budget") => {
                budget = DeviceBudget {
                    units: f[3].parse().unwrap(),
                    instructions: f[5].parse().unwrap(),
                    per_unit: f[7].parse().unwrap(),
                };
            }
            Some(&"solver") => {
                sizes.push((
                    f[1].trim_start_matches("N=").parse().unwrap(),
                    f[3].parse().unwrap(),
                ));
            }
            _ => {}
        }
    }
    Output {
        lines,
        per_tick,
        sizes,
        budget,
    }
}

fn cfg<T: mca_runtime::Real>() -> DemoConfig<T> {
    DemoConfig {
        scale: T::ONE,
        cutoff_hz: T::of(0.5),
        t0: T::of(4.5),
        steps: 300,
    }
}

/// The host's run of the firmware's loop with a work budget of `work_budget` units:
/// commands and the specific-force error per step.
fn host_f32<const N: usize>(data: &ProblemData, work_budget: u32) -> Vec<([f64; 4], f64)> {
    let d32 = data.to_f32();
    let settings = Settings {
        work_budget,
        ..Settings::default()
    };
    let mut solver = Box::new(Solver::<f32, N>::new(d32.problem(), settings).unwrap());
    let mut refs = Box::new(References::<f32, N>::default());
    let mut out = Vec::new();
    demo::run(
        &mut solver,
        &mut refs,
        &cfg(),
        data.problem().dt as f32,
        |s| {
            let c = s.output.command;
            let e = (0..2)
                .map(|a| (s.f[a] - s.f_ref[a]) as f64)
                .map(|e| e * e)
                .sum::<f64>();
            out.push(([c[0][0], c[0][1], c[1][0], c[1][1]].map(|v| v as f64), e));
        },
    );
    out
}

fn host_f64<const N: usize>(data: &ProblemData) -> Vec<([f64; 4], f64)> {
    let mut solver = Box::new(Solver::<f64, N>::new(data.problem(), Settings::default()).unwrap());
    let mut refs = Box::new(References::<f64, N>::default());
    let mut out = Vec::new();
    demo::run(&mut solver, &mut refs, &cfg(), data.problem().dt, |s| {
        let c = s.output.command;
        let e = (0..2)
            .map(|a| s.f[a] - s.f_ref[a])
            .map(|e| e * e)
            .sum::<f64>();
        out.push(([c[0][0], c[0][1], c[1][0], c[1][1]], e));
    });
    out
}

fn rmse(run: &[([f64; 4], f64)]) -> f64 {
    (run.iter().map(|r| r.1).sum::<f64>() / (2.0 * run.len() as f64)).sqrt()
}

/// Builds the firmware at N = 25 and 40 and runs it on QEMU (`scripts/firmware.sh`): its
/// output.
fn run_firmware(root: &std::path::Path) -> String {
    // The solver source is written here, by the generator this test already links, so the
    // firmware's build does not compile the generator again for its build script.
    let out = root.join("target/firmware");
    std::fs::create_dir_all(out.join("tables")).unwrap();
    let source = mca_codegen::device::source(
        &root.join("mca.toml"),
        &root.join("tables"),
        &out.join("tables"),
        &[25, 40],
        "firmware",
    )
    .unwrap();
    std::fs::write(out.join("solvers.rs"), source.code).unwrap();
    let status = Command::new("bash")
        .arg(root.join("scripts/firmware.sh"))
        .env("MCA_FIRMWARE_SOLVERS", out.join("solvers.rs"))
        .status()
        .expect("bash runs scripts/firmware.sh");
    assert!(status.success(), "scripts/firmware.sh failed");
    std::fs::read_to_string(out.join("output.txt")).unwrap()
}

#[test]
fn firmware_on_qemu_matches_the_host_f32_run() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = run_firmware(root);
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/target/firmware");
    let Output {
        lines,
        per_tick,
        sizes,
        budget,
    } = parse(&text);
    assert!(
        (per_tick - 40.0).abs() < 1.0,
        "calibration: {per_tick} instructions per tick"
    );

    let tuning = Tuning::from_file(std::path::Path::new("mca.toml")).unwrap();
    let data = |n| {
        let form = Formulation::new(&tuning, Algorithm::FrequencySplitting, n);
        ProblemData::build(&form, &KktSettings::default()).unwrap()
    };
    let (d25, d40) = (data(25), data(40));
    let runs = [
        (25, host_f32::<25>(&d25, u32::MAX), host_f64::<25>(&d25)),
        (40, host_f32::<40>(&d40, u32::MAX), host_f64::<40>(&d40)),
    ];
    let size = std::fs::read_to_string(format!("{dir}/size.txt")).unwrap();
    println!("{size}");
    println!("| N | solver RAM (B) | iterations median / max | instructions per step median / max | instructions per work unit median / max | f32 vs f64 RMSE |");
    println!("| --- | --- | --- | --- | --- | --- |");
    for (n, f32_run, f64_run) in &runs {
        let device: Vec<&Line> = lines.iter().filter(|l| l.n == *n && !l.budgeted).collect();
        assert_eq!(device.len(), f32_run.len(), "N={n}: steps");
        let scale = f32_run
            .iter()
            .flat_map(|r| r.0)
            .fold(1e-6f64, |m, v| m.max(v.abs()));
        let mut worst = 0.0f64;
        for (d, h) in device.iter().zip(f32_run) {
            assert!(d.status == "solved", "N={n} step {}: {}", d.index, d.status);
            for (a, b) in d.command.iter().zip(&h.0) {
                worst = worst.max((a - b).abs());
            }
        }
        assert!(
            worst <= 1e-5 * scale,
            "N={n}: device vs host f32 differ by {worst:e}"
        );
        // f32 tracks as well as f64 (the issue asks 2 %).
        let (r32, r64) = (rmse(f32_run), rmse(f64_run));
        assert!(
            (r32 - r64).abs() <= 0.02 * r64,
            "N={n}: f32 {r32} vs f64 {r64}"
        );
        let mut ins: Vec<f64> = device.iter().map(|l| l.ticks as f64 * per_tick).collect();
        ins.sort_by(f64::total_cmp);
        let mut it: Vec<u32> = device.iter().map(|l| l.iterations).collect();
        it.sort();
        // What a work unit costs on the device: the ratio a budget in units must assume
        // (its largest) to bound a step's instructions.
        assert!(
            device.iter().all(|l| l.work > 0),
            "N={n}: a step charged no work"
        );
        let mut per_unit: Vec<f64> = device
            .iter()
            .map(|l| l.ticks as f64 * per_tick / l.work as f64)
            .collect();
        per_unit.sort_by(f64::total_cmp);
        // The budget's prices are fitted so that a unit costs about the same whatever a step
        // spends it on (README, "The price of a work unit"): the dearest step's unit within
        // a quarter of the median's, on the device as on the host.
        let (median_unit, dearest_unit) =
            (per_unit[per_unit.len() / 2], per_unit[per_unit.len() - 1]);
        assert!(
            dearest_unit <= 1.25 * median_unit,
            "N={n}: a work unit cost {dearest_unit:.0} instructions, the median {median_unit:.0}"
        );
        assert!(
            dearest_unit <= budget.per_unit,
            "N={n}: a work unit cost {dearest_unit:.0} instructions, more than the {} the firmware's budget assumes",
            budget.per_unit
        );
        let bytes = sizes.iter().find(|s| s.0 == *n).map_or(0, |s| s.1);
        println!(
            "| {n} | {bytes} | {} / {} | {:.0} / {:.0} | {:.0} / {:.0} | {r32:.5} vs {r64:.5} (device = host to {worst:.1e}) |",
            it[it.len() / 2],
            it[it.len() - 1],
            ins[ins.len() / 2],
            ins[ins.len() - 1],
            per_unit[per_unit.len() / 2],
            per_unit[per_unit.len() - 1],
        );
    }

    // The N = 40 loop under the firmware's work budget: the host's budgeted f32 run step for
    // step, and every step on time, with a plan that holds every limit (solved, or
    // suboptimal where the budget ended the refinement).
    let device: Vec<&Line> = lines.iter().filter(|l| l.budgeted).collect();
    let host = host_f32::<40>(&d40, budget.units);
    assert_eq!(device.len(), host.len(), "budgeted: steps");
    let scale = host
        .iter()
        .flat_map(|r| r.0)
        .fold(1e-6f64, |m, v| m.max(v.abs()));
    let mut worst = 0.0f64;
    for (d, h) in device.iter().zip(&host) {
        assert!(
            d.status == "solved" || d.status == "suboptimal",
            "budgeted step {}: {}",
            d.index,
            d.status
        );
        assert!(
            d.work <= budget.units,
            "budgeted step {}: {} units",
            d.index,
            d.work
        );
        for (a, b) in d.command.iter().zip(&h.0) {
            worst = worst.max((a - b).abs());
        }
    }
    assert!(
        worst <= 1e-5 * scale,
        "budgeted: device vs host f32 differ by {worst:e}"
    );
    let mut ins: Vec<f64> = device.iter().map(|l| l.ticks as f64 * per_tick).collect();
    ins.sort_by(f64::total_cmp);
    let max = ins[ins.len() - 1];
    assert!(
        max <= budget.instructions,
        "budgeted: a step took {max:.0} instructions, over {}",
        budget.instructions
    );
    let on_budget = device.iter().filter(|l| l.status != "solved").count();
    let unbudgeted = rmse(&runs[1].1);
    println!(
        "N = 40 under a budget of {} units ({} instructions at {} per unit): instructions per step median / max {:.0} / {max:.0}; {on_budget} of {} steps suboptimal (ended by the budget); RMSE {:.5} vs {unbudgeted:.5} without it (device = host to {worst:.1e})",
        budget.units,
        budget.instructions,
        budget.per_unit,
        ins[ins.len() / 2],
        device.len(),
        rmse(&host),
    );
}
