//! The generated solver on an emulated Cortex-M4F.
//!
//! Runs the closed loop of [`mca_runtime::demo`] (the paper's step, the model plant on the
//! device too) at N = 25 and N = 40 in f32 and prints, per step, the command, the status, the
//! iterations, the SysTick ticks the step took and the work units it charged, over
//! semihosting; then N = 40 again under a work budget of [`STEP_INSTRUCTIONS`]. The test
//! `tests/firmware.rs` compares the commands with the host's f32 run of the same loops.
#![no_std]
#![no_main]

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use mca_runtime::demo::{self, DemoConfig};
use mca_runtime::problem::Problem;
use mca_runtime::solver::{References, Settings, Solver};

#[allow(dead_code)]
mod generated {
    include!(concat!(env!("OUT_DIR"), "/solvers.rs"));
}

/// Steps of the loop: from 4.5 s, through the step's onset at 5 s and 2.5 s of tilt.
const STEPS: usize = 300;

/// The instructions a step may take on this target: the budgeted run's bound (1.5 M, 8.9 ms
/// of a 10 ms step at 168 MHz and one instruction per cycle).
const STEP_INSTRUCTIONS: u32 = 1_500_000;

/// The most instructions one work unit takes on this target, which the budget assumes;
/// `tests/firmware.rs` checks it against every step of the unbudgeted runs.
const UNIT_INSTRUCTIONS: u32 = 1_500;

/// Runs the loop at horizon N with `settings`, each step's line led by `tag`.
fn run<const N: usize>(
    problem: Option<Problem<'static, f32>>,
    settings: Settings<f32>,
    tag: &str,
    syst: &mut cortex_m::peripheral::SYST,
) {
    let Some(problem) = problem else {
        hprintln!("error N={} problem unreadable", N);
        return;
    };
    let Ok(mut solver) = Solver::<f32, N>::new(problem, settings) else {
        hprintln!("error N={} problem rejected", N);
        return;
    };
    let mut refs = References::<f32, N>::default();
    let cfg = DemoConfig {
        scale: 1.0f32,
        cutoff_hz: 0.5,
        t0: 4.5,
        steps: STEPS,
    };
    hprintln!(
        "solver N={} bytes {}",
        N,
        core::mem::size_of::<Solver<'static, f32, N>>()
    );
    let dt = problem.dt;
    // SysTick counts down from its reload at the core clock; the closure reads it after a
    // step, `demo::run` calls the solver just before. Reset it before every step.
    let mut last = 0x00ff_ffffu32;
    syst.clear_current();
    demo::run(&mut solver, &mut refs, &cfg, dt, |s| {
        let now = cortex_m::peripheral::SYST::get_current();
        let ticks = last.wrapping_sub(now) & 0x00ff_ffff;
        let c = s.output.command;
        hprintln!(
            "{} N={} {} {:e} {:e} {:e} {:e} {} {} {} {}",
            tag,
            N,
            s.index,
            c[0][0],
            c[0][1],
            c[1][0],
            c[1][1],
            s.output.status.as_str(),
            s.output.stats.refine.solves + s.output.stats.admm_iterations,
            ticks,
            s.output.stats.work
        );
        syst.clear_current();
        last = 0x00ff_ffff;
    });
}

/// SysTick ticks for a loop of exactly `2·LOOPS + 1` instructions: with QEMU's `-icount`
/// every instruction takes the same virtual time, so this converts ticks to instructions.
fn calibrate(syst: &mut cortex_m::peripheral::SYST) {
    const LOOPS: u32 = 1_000_000;
    syst.clear_current();
    let start = cortex_m::peripheral::SYST::get_current();
    // SAFETY: a register-only countdown loop; it touches no memory.
    unsafe {
        core::arch::asm!(
            "2:",
            "subs {r}, {r}, #1",
            "bne 2b",
            r = inout(reg) LOOPS => _,
            options(nomem, nostack),
        );
    }
    let end = cortex_m::peripheral::SYST::get_current();
    let ticks = start.wrapping_sub(end) & 0x00ff_ffff;
    hprintln!("calibration instructions {} ticks {}", 2 * LOOPS + 1, ticks);
}

#[entry]
fn main() -> ! {
    let mut p = cortex_m::Peripherals::take().expect("first take");
    p.SYST.set_clock_source(SystClkSource::Core);
    p.SYST.set_reload(0x00ff_ffff);
    p.SYST.clear_current();
    p.SYST.enable_counter();
    calibrate(&mut p.SYST);
    let unbudgeted = Settings::default();
    run::<25>(
        generated::n25_fs::problem(),
        unbudgeted,
        "step",
        &mut p.SYST,
    );
    run::<40>(
        generated::n40_fs::problem(),
        unbudgeted,
        "step",
        &mut p.SYST,
    );
    let units = STEP_INSTRUCTIONS / UNIT_INSTRUCTIONS;
    hprintln!(
        "budget N=40 units {} instructions {} per_unit {}",
        units,
        STEP_INSTRUCTIONS,
        UNIT_INSTRUCTIONS
    );
    let budgeted = Settings {
        work_budget: units,
        ..Settings::default()
    };
    run::<40>(
        generated::n40_fs::problem(),
        budgeted,
        "budgeted",
        &mut p.SYST,
    );
    hprintln!("done");
    debug::exit(debug::EXIT_SUCCESS);
    loop {}
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {}
}
