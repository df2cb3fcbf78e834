//! `mca`: the command-line front end. Every failure ends in one line on stderr; bad input
//! (files, keys, values, names) exits with status 2, other failures with 1.

mod cli;

use clap::Parser;
use cli::args::{Cli, Command, TablesAction};
use cli::live::{replay_cmd, serve_cmd};
use cli::offline::{
    bench_cmd, export_cmd, recommend_cmd, reproduce_cmd, simulate_cmd, tables_check,
    tables_regenerate, BenchArgs,
};
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Simulate(a) => simulate_cmd(a),
        Command::ExportQp { run, steps } => export_cmd(run, *steps),
        Command::Bench {
            scenario,
            horizon,
            algorithm,
            max_steps,
            tuning,
            out,
            timing_repeats,
            tilt_rate,
        } => bench_cmd(BenchArgs {
            scenarios: scenario,
            horizons: horizon,
            algorithms: algorithm,
            max_steps: *max_steps,
            tuning: tuning.as_deref(),
            out: out.as_deref(),
            repeats: *timing_repeats,
            tilt_rate,
        }),
        Command::Serve(a) => serve_cmd(a),
        Command::Replay {
            drive,
            to,
            rate,
            speed,
        } => replay_cmd(drive, *to, *rate, *speed),
        Command::RecommendScale { scenario, tuning } => recommend_cmd(scenario, tuning.as_deref()),
        Command::Tables {
            action: TablesAction::Check { tuning, dir },
        } => match tables_check(tuning.as_deref(), dir) {
            Ok(true) => Ok(()),
            Ok(false) => return ExitCode::from(1),
            Err(e) => Err(e),
        },
        Command::Tables {
            action: TablesAction::Regenerate { tuning, dir },
        } => tables_regenerate(tuning.as_deref(), dir),
        Command::Reproduce {
            out,
            quick,
            solver,
            tuning,
        } => reproduce_cmd(out, *quick, *solver, tuning.as_deref()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("mca: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
