//! The classical washout (`--algorithm classical`): its parameters are what the documented
//! procedure gives, and on the paper's scenarios and the held-out drives it exceeds no hard
//! limit on the model plant, and none but the braking disc, by the overshoot of the
//! emulator's position loop, on the emulator (where the MPC, planning within R/‖h‖₁, holds it).

use mca::closed_loop::compensation::{Observed, PlatformLag};
use mca::scenario;
use mca::simulate::{self, Cueing, PlantKind, SimConfig};
use mca::study::classical_tuning;
use mca::Tuning;
use mca_codegen::Algorithm;
use std::path::Path;

fn file_tuning() -> Tuning {
    Tuning::from_file(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/mca.toml"))).unwrap()
}

fn config(tuning: &Tuning, plant: PlantKind, scale: Option<f64>) -> SimConfig {
    SimConfig {
        tuning: tuning.clone(),
        cueing: Cueing::Classical,
        plant,
        scale,
        ..SimConfig::reference(Algorithm::FrequencySplitting, 40)
    }
}

#[test]
fn the_parameters_in_the_tuning_file_are_the_procedures() {
    let tuning = file_tuning();
    let tuned = classical_tuning::tune(&tuning);
    assert_eq!(
        tuning.classical, tuned.params,
        "rerun the procedure: {tuned:?}"
    );
    assert_eq!(
        Tuning::default().classical,
        tuned.params,
        "the default is the file's"
    );
    // Inside the workspace without the limiter's help, and a larger gain would not be.
    let drives: Vec<_> = scenario::BUILTIN
        .iter()
        .map(|n| scenario::builtin(n, tuning.dt).unwrap())
        .collect();
    let fits = |p: &mca_codegen::tuning::Classical| {
        drives.iter().all(|d| {
            let mut plant = Observed::as_measured(mca::plant::ModelPlant::new(tuning.dt));
            let run = classical_tuning::unlimited_run(&tuning, p, d, d.default_scale, &mut plant);
            run.within_workspace && run.within_tilt_rate
        })
    };
    assert!(fits(&tuned.params));
    let more = mca_codegen::tuning::Classical {
        gain: tuned.params.gain + 0.02,
        ..tuned.params.clone()
    };
    assert!(tuned.params.gain >= 1.0 || !fits(&more));
}

/// The braking disc's excess on the emulator that its position loop allows (m): the limiter
/// (and the MPC) hold the disc on the command, and the platform follows the command through
/// a loop that can amplify it by up to its peak gain ‖h‖₁.
fn emulator_disc_excess(tuning: &Tuning) -> f64 {
    let p = mca::emulator::EmulatorParams::default();
    let lag = PlatformLag::of(&p.actuator, p.substeps);
    (lag.peak_gain() - 1.0) * tuning.braking.radius
}

#[test]
fn no_hard_limit_is_exceeded_on_the_scenarios_and_drives_on_either_plant() {
    let tuning = file_tuning();
    let mut runs = Vec::new();
    for name in scenario::BUILTIN {
        let d = scenario::builtin(name, tuning.dt).unwrap();
        for plant in [PlantKind::Model, PlantKind::Emulator] {
            runs.push((d.clone(), config(&tuning, plant, None)));
        }
    }
    for file in [
        "tests/data/drives/city.csv",
        "tests/data/drives/highway.csv",
    ] {
        let d = scenario::load(file, tuning.dt).unwrap();
        for k in [0.5, 1.0] {
            for plant in [PlantKind::Model, PlantKind::Emulator] {
                runs.push((d.clone(), config(&tuning, plant, Some(k))));
            }
        }
    }
    let tol = 1e-6;
    let mut worst_disc: f64 = 0.0;
    for ((d, cfg), result) in runs.iter().zip(simulate::simulate_all(&runs)) {
        let s = result.unwrap().summary;
        let m = &s.margins;
        let what = format!("{} k={} on {}: {m:?}", d.name, s.scale, s.plant);
        let builtin = scenario::BUILTIN.contains(&d.name.as_str());
        assert_eq!(s.algorithm, "classical");
        assert_eq!(s.solver_failures, 0, "{what}");
        assert!(m.s >= -tol && m.v >= -tol && m.a >= -tol, "{what}");
        assert!(m.theta_deg >= -tol && m.theta_brk_deg >= -tol, "{what}");
        match cfg.plant {
            PlantKind::Model => {
                // Every limit, the tilt rate included, holds.
                assert_eq!(s.constraint_violations, 0, "{what}");
                assert_eq!(s.tilt_rate_exceedance_steps, 0, "{what}");
                assert!(m.s_brk_radius >= -tol && m.omega_deg_s >= -tol, "{what}");
                if builtin {
                    assert_eq!(s.limited_steps, Some(0), "{what}: the tuning fits it");
                }
            }
            PlantKind::Emulator => {
                if builtin {
                    // The procedure chose the tracker so that the scenarios fit here too.
                    assert!(m.s_brk_radius >= -tol, "{what}");
                    assert_eq!(s.limited_steps, Some(0), "{what}");
                } else {
                    assert!(m.s_brk_radius >= -emulator_disc_excess(&tuning), "{what}");
                }
                worst_disc = worst_disc.max(-m.s_brk_radius);
            }
        }
    }
    // The MPC on the same emulator run plans with the disc shrunk by the loop's peak gain
    // (R/‖h‖₁), so the platform's braking point stays within R where the filter's limiter,
    // which holds R on the command, lets the loop carry it past.
    let d = scenario::load("tests/data/drives/city.csv", tuning.dt).unwrap();
    let mpc = SimConfig {
        tuning: tuning.clone(),
        plant: PlantKind::Emulator,
        scale: Some(1.0),
        solver: simulate::SolverKind::Generated,
        ..SimConfig::reference(Algorithm::FrequencySplitting, 40)
    };
    let s = simulate::simulate(&d, &mpc).unwrap().summary;
    let mpc_disc = -s.margins.s_brk_radius;
    assert!(
        mpc_disc <= 0.0 && worst_disc > 0.0,
        "MPC {mpc_disc} (classical at most {worst_disc})"
    );
}
