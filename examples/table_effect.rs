//! What the explicit table adds over the shifted warm start, counted in the budget's work
//! units and plan solves (deterministic, unlike wall-clock time), along closed loops at N = 40
//! (frequency splitting, model plant):
//!
//! - *warm*: every step warm-started from the previous one, without the table, with it on cold
//!   steps only (the default) and with it on every step whose shifted set is not optimal;
//! - *cold*: every step solved from nothing (as after a reset or a fault), without and with
//!   the table.
//!
//! `cargo run --release --example table_effect -- [SCENARIO ...] [--steps K]`
use mca::online;
use mca::plant::{ModelPlant, Plant};
use mca::solver::StepSolver;
use mca::{scenario, split};
use mca_codegen::{Algorithm, Formulation, StepInput, Tuning};
use mca_runtime::solver::{Settings, TableUse};

const N: usize = 40;

/// Work per step and table use of one closed loop.
#[derive(Default)]
struct Tally {
    work: Vec<u32>,
    solves: u64,
    tried: usize,
    hits: usize,
    unsolved: usize,
}

impl Tally {
    fn row(mut self, drive: &str, how: &str) {
        self.work.sort_unstable();
        let q = |p: f64| self.work[((self.work.len() - 1) as f64 * p) as usize];
        println!(
            "| {drive} | {how} | {} | {} | {} | {} | {} | {} / {} | {} | {} |",
            self.work.len(),
            self.work.iter().map(|&w| w as u64).sum::<u64>(),
            q(0.5),
            q(0.99),
            q(1.0),
            self.tried,
            self.hits,
            self.solves,
            self.unsolved
        );
    }
}

fn run(inputs: &[StepInput], mut solver: Box<dyn StepSolver>, cold: bool) -> Tally {
    let mut t = Tally::default();
    for input in inputs {
        if cold {
            solver.reset();
        }
        let s = solver.step(input);
        let stats = s.stats.unwrap_or_default();
        t.work.push(stats.work);
        t.solves += stats.refine.solves as u64;
        t.tried += stats.table_tried as usize;
        t.hits += stats.table_hit as usize;
        t.unsolved += (!s.status.is_solved()) as usize;
    }
    t
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let steps = args
        .iter()
        .position(|a| a == "--steps")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse::<usize>().ok());
    let names: Vec<&String> = args
        .iter()
        .enumerate()
        .filter(|(i, a)| !a.starts_with("--") && (*i == 0 || args[i - 1] != "--steps"))
        .map(|(_, a)| a)
        .collect();
    let tuning = Tuning::default();
    let form = Formulation::new(&tuning, Algorithm::FrequencySplitting, N);
    let no_table = || {
        online::for_problem(
            online::hand_built(&form).unwrap(),
            None,
            Settings::default(),
        )
        .unwrap()
    };
    let with_table = |warm: bool| {
        let s = Settings {
            table: if warm {
                TableUse::Always
            } else {
                TableUse::ColdSteps
            },
            ..Settings::default()
        };
        online::generated("fs", N, s).expect("n40_fs generated")
    };
    println!("| drive | solver | steps | work units total | median | p99 | max | table tried / optimal as is | plan solves | unsolved |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for name in names {
        let drive = scenario::load(name, tuning.dt).expect("drive");
        let refs = split::references(&drive, drive.default_scale, &tuning.filter);
        // The closed loop of the default solver gives the sequence every variant solves.
        let mut plant = ModelPlant::new(tuning.dt);
        let mut solver = no_table();
        let count = steps.map_or(drive.len(), |s| s.min(drive.len()));
        let mut inputs = Vec::with_capacity(count);
        for i in 0..count {
            let o = plant.output();
            let input = StepInput {
                x0: [o[0].state(), o[1].state()],
                preview: [refs[0].preview(i, N), refs[1].preview(i, N)],
            };
            plant.step(solver.step(&input).command);
            inputs.push(input);
        }
        run(&inputs, no_table(), false).row(&drive.name, "warm, no table");
        run(&inputs, with_table(false), false).row(&drive.name, "warm, table on cold steps");
        run(&inputs, with_table(true), false).row(&drive.name, "warm, table on every step");
        run(&inputs, no_table(), true).row(&drive.name, "cold, no table");
        run(&inputs, with_table(false), true).row(&drive.name, "cold, table");
    }
}
