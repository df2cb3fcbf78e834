//! The C API on the Cortex-M4F from C: `scripts/c_firmware.sh` builds `examples/c/firmware`
//! (the step loop of `examples/c/demo_loop.h`, f32, no C library) with arm-none-eabi-gcc
//! against `libmca_capi.a` for thumbv7em-none-eabihf, and runs it on QEMU's mps2-an386. This
//! test replays the loop on the host in f32 with the runtime's solver and the same settings
//! (the tuning's, without a work budget), and compares every step.
//!
//! Tolerance: device and host execute the same single-precision operations (neither C with
//! -ffp-contract=off nor Rust contracts to FMA), so the commands must agree to 1e-5 of the
//! largest command (as the Rust firmware's test); the test also reports how many are
//! bit-identical, and requires the same status on every step.

use mca_codegen::{kkt::KktSettings, ProblemData};
use mca_codegen::{Algorithm, Formulation, Tuning};
use mca_runtime::demo::{self, DemoConfig};
use mca_runtime::solver::admm::AdmmSettings;
use mca_runtime::solver::{References, Settings, Solver};
use std::process::Command;

/// A step as the firmware printed it: horizon, index, commands, status, work units.
struct Line {
    n: usize,
    command: [f32; 4],
    status: String,
}

fn parse(text: &str) -> (Vec<Line>, Vec<(usize, usize)>) {
    let mut steps = Vec::new();
    let mut sizes = Vec::new();
    for l in text.lines() {
        let f: Vec<&str> = l.split_whitespace().collect();
        match f.first() {
            Some(&"step") => {
                let bits = |i: usize| f32::from_bits(u32::from_str_radix(f[i], 16).unwrap());
                steps.push(Line {
                    n: f[1].parse().unwrap(),
                    command: [bits(3), bits(4), bits(5), bits(6)],
                    status: f[7].to_string(),
                });
            }
            Some(&"solver") => sizes.push((f[1].parse().unwrap(), f[2].parse().unwrap())),
            _ => {}
        }
    }
    (steps, sizes)
}

/// The tuning's online settings in f32, without a work budget (as the firmware sets them).
fn settings(tuning: &Tuning) -> Settings<f32> {
    let t = tuning.generated_solver.settings(tuning.deadline_us());
    Settings {
        mode: t.mode,
        rounds: t.rounds,
        table: t.table,
        work_budget: u32::MAX,
        soft_tilt_rate: t.soft_tilt_rate,
        refine_admm: t.refine_admm,
        admm: AdmmSettings {
            eps_prim: t.admm.eps_prim as f32,
            eps_dual_abs: t.admm.eps_dual_abs as f32,
            eps_dual_rel: t.admm.eps_dual_rel as f32,
            max_iter: t.admm.max_iter,
            check_every: t.admm.check_every,
            alpha: t.admm.alpha as f32,
            adapt_rho: t.admm.adapt_rho,
        },
        ..Settings::default()
    }
}

/// The host's f32 run of the firmware's loop: commands and status names.
fn host<const N: usize>(tuning: &Tuning) -> Vec<([f32; 4], &'static str)> {
    let form = Formulation::new(tuning, Algorithm::FrequencySplitting, N);
    let data = ProblemData::build(&form, &KktSettings::default())
        .unwrap()
        .to_f32();
    let mut solver = Box::new(Solver::<f32, N>::new(data.problem(), settings(tuning)).unwrap());
    let mut refs = Box::new(References::<f32, N>::default());
    let cfg = DemoConfig {
        scale: 1.0f32,
        cutoff_hz: 0.5,
        t0: 4.5,
        steps: 300,
    };
    let mut out = Vec::new();
    demo::run(&mut solver, &mut refs, &cfg, tuning.dt as f32, |s| {
        let c = s.output.command;
        out.push((
            [c[0][0], c[0][1], c[1][0], c[1][1]],
            s.output.status.as_str(),
        ));
    });
    out
}

#[test]
fn c_firmware_on_qemu_matches_the_host_f32_run() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let status = Command::new("bash")
        .arg(root.join("scripts/c_firmware.sh"))
        .status()
        .expect("bash runs scripts/c_firmware.sh");
    assert!(status.success(), "scripts/c_firmware.sh failed");
    let text = std::fs::read_to_string(root.join("target/c-firmware/output.txt")).unwrap();
    assert_eq!(text.lines().last(), Some("done"));
    let (steps, sizes) = parse(&text);
    let tuning = Tuning::from_file(&root.join("mca.toml")).unwrap();
    let runs = [(25, host::<25>(&tuning)), (40, host::<40>(&tuning))];
    for (n, run) in &runs {
        let device: Vec<&Line> = steps.iter().filter(|l| l.n == *n).collect();
        assert_eq!(device.len(), run.len(), "N = {n}: steps");
        let scale = run
            .iter()
            .flat_map(|(c, _)| c.iter().map(|v| v.abs()))
            .fold(0.0f32, f32::max);
        let (mut worst, mut identical) = (0.0f32, 0);
        for (i, (d, (h, status))) in device.iter().zip(run).enumerate() {
            assert_eq!(d.status, *status, "N = {n}, step {i}: status");
            let diff = d
                .command
                .iter()
                .zip(h)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            worst = worst.max(diff);
            identical += usize::from(d.command.map(f32::to_bits) == h.map(f32::to_bits));
        }
        assert!(
            worst <= 1e-5 * scale,
            "N = {n}: device and host differ by {worst:e} (largest command {scale:e})"
        );
        let bytes = sizes.iter().find(|s| s.0 == *n).map_or(0, |s| s.1);
        println!(
            "C firmware N = {n}: {} steps, {identical} bit-identical to the host's f32 run, \
             worst difference {worst:e} of {scale:e}; workspace {bytes} B",
            run.len()
        );
    }
    let size = std::fs::read_to_string(root.join("target/c-firmware/size.txt")).unwrap();
    println!("{size}");
}
