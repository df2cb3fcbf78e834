//! The solver in f32 (as on a Cortex-M4F) keeps the closed-loop specific-force RMSE within
//! 2 % of the f64 solver, on the full step and multisine drives on the host, and its solved
//! plans are within the f32 tolerances of Clarabel's optimum on the same QPs.

use mca::plant::{ModelPlant, Plant};
use mca::reference_solver;
use mca::scenario;
use mca::split;
use mca_codegen::{kkt::KktSettings, ProblemData};
use mca_codegen::{Algorithm, Formulation, StepInput, Tuning};
use mca_runtime::solver::{References, Settings, Solver};
use mca_runtime::{Real, StepStatus};

const N: usize = 40;

/// Closed loop on the model plant (f64) with the solver in `T`; per-axis RMSE and how many
/// steps did not solve.
fn run<T: Real>(solver: &mut Solver<'_, T, N>, name: &str, tuning: &Tuning) -> (f64, usize) {
    let drive = scenario::builtin(name, tuning.dt).unwrap();
    let refs = split::references(&drive, drive.default_scale, &tuning.filter);
    let mut plant = ModelPlant::new(tuning.dt);
    let mut r = Box::new(References::<T, N>::default());
    let (mut se, mut unsolved) = (0.0, 0);
    for i in 0..drive.len() {
        let out = plant.output();
        let x0 = [out[0].state(), out[1].state()].map(|x| x.map(T::of));
        for ax in 0..2 {
            let p = refs[ax].preview(i, N);
            for k in 0..N {
                r.f[ax][k] = T::of(p.f[k]);
                r.a[ax][k] = T::of(p.a[k]);
                r.g[ax][k] = T::of(p.g[k]);
            }
            se += (out[ax].f - refs[ax].f[i]).powi(2);
        }
        let o = solver.step(&x0, &r);
        if !o.status.is_solved() {
            unsolved += 1;
        }
        plant.step(o.command.map(|u| u.map(|v| v.to_f64())));
    }
    ((se / (2.0 * drive.len() as f64)).sqrt(), unsolved)
}

#[test]
fn f32_tracks_within_two_percent_of_f64() {
    let tuning = Tuning::from_file(std::path::Path::new("mca.toml")).unwrap();
    let form = Formulation::new(&tuning, Algorithm::FrequencySplitting, N);
    let data = ProblemData::build(&form, &KktSettings::default()).unwrap();
    let d32 = data.to_f32();
    for name in ["step", "multisine"] {
        let mut s64 = Box::new(Solver::<f64, N>::new(data.problem(), Settings::default()).unwrap());
        let mut s32 = Box::new(Solver::<f32, N>::new(d32.problem(), Settings::default()).unwrap());
        let (r64, u64_) = run(&mut s64, name, &tuning);
        let (r32, u32_) = run(&mut s32, name, &tuning);
        assert_eq!(u64_, 0, "{name}: f64 steps not solved");
        assert_eq!(u32_, 0, "{name}: f32 steps not solved");
        assert!(
            (r32 - r64).abs() <= 0.02 * r64,
            "{name}: f32 {r32} vs f64 {r64}"
        );
    }
}

/// What the f32 KKT tolerances let a solved plan cross a limit by: 2e-5 of the limit
/// (`KktTolerances::primal`) or 2e-5 in its unit (`certified_violation`), whichever is
/// larger; here as a fraction of max(1, the limit).
const F32_VIOLATION: f64 = 2e-5;
/// The f32 rounding of the predicted rows that measured it, on top (the measured worst,
/// re-evaluated in f64, is within 0.5 % of the tolerance).
const F32_ROUNDING: f64 = 0.1;
/// What the f32 promise allows the objective above the optimum (`certified_gap`), relative.
const F32_GAP: f64 = 1e-5;

/// The worst excess of `z` over the QP's limits, each as a fraction of max(1, its limit):
/// the boxes' half-width (symmetric limits) and the disc's radius.
fn worst_relative_excess(qp: &mca_codegen::ConeQp, z: &[f64]) -> f64 {
    let dot = |row: &[(usize, f64)]| row.iter().map(|&(j, c)| c * z[j]).sum::<f64>();
    let boxes = qp.boxes.iter().map(|b| {
        let v = dot(&b.row);
        (b.lo - v).max(v - b.hi).max(0.0) / (0.5 * (b.hi - b.lo)).max(1.0)
    });
    let discs = qp.discs.iter().map(|d| {
        let x = dot(&d.rows[0]) + d.offset[0];
        let y = dot(&d.rows[1]) + d.offset[1];
        (x.hypot(y) - d.radius).max(0.0) / d.radius.max(1.0)
    });
    boxes.chain(discs).fold(0.0, f64::max)
}

/// The f32 claim against Clarabel on the multisine, where f32 plans are most often certified
/// (accepted within `KktTolerances`' certified violation rather than on the complete check):
/// on every certified step and every 20th other one, the f32 plan's inputs, evaluated in f64
/// on the QP of the f32-rounded state and references, cross no limit by more than
/// `F32_VIOLATION` (and its rounding) and cost at most `F32_GAP` relative above Clarabel's
/// optimum.
#[test]
fn f32_plans_hold_their_claim_against_clarabel() {
    let tuning = Tuning::from_file(std::path::Path::new("mca.toml")).unwrap();
    let alg = Algorithm::FrequencySplitting;
    let form = Formulation::new(&tuning, alg, N);
    let data = ProblemData::build(&form, &KktSettings::default()).unwrap();
    let d32 = data.to_f32();
    let mut solver = Box::new(Solver::<f32, N>::new(d32.problem(), Settings::default()).unwrap());
    let drive = scenario::builtin("multisine", tuning.dt).unwrap();
    let refs = split::references(&drive, drive.default_scale, &tuning.filter);
    let mut plant = ModelPlant::new(tuning.dt);
    let mut r = Box::new(References::<f32, N>::default());
    let (mut certified, mut checked) = (0, 0);
    let (mut worst_violation, mut worst_gap) = (0.0f64, 0.0f64);
    for i in 0..drive.len() {
        let out = plant.output();
        let x0 = [out[0].state(), out[1].state()].map(|x| x.map(|v| v as f32));
        let mut preview = [refs[0].preview(i, N), refs[1].preview(i, N)];
        for ax in 0..2 {
            let p = &mut preview[ax];
            for k in 0..N {
                r.f[ax][k] = p.f[k] as f32;
                r.a[ax][k] = p.a[k] as f32;
                r.g[ax][k] = p.g[k] as f32;
                // The QP the f32 solver was given: its rounded references.
                p.f[k] = r.f[ax][k] as f64;
                p.a[k] = r.a[ax][k] as f64;
                p.g[k] = r.g[ax][k] as f64;
            }
        }
        let o = solver.step(&x0, &r);
        let was_certified = o.stats.refine.certified;
        if o.status == StepStatus::Solved && (was_certified || i % 20 == 0) {
            let input = StepInput {
                x0: x0.map(|x| x.map(|v| v as f64)),
                preview,
            };
            let qp = form.condensed(&input);
            let reference = reference_solver::solve_qp(&qp, &tuning.reference_solver);
            assert!(
                reference.status.is_solved(),
                "step {i}: {:?}",
                reference.status
            );
            let z: Vec<f64> = solver
                .inputs()
                .iter()
                .flat_map(|ax| ax.iter().flatten())
                .map(|&v| v as f64)
                .collect();
            let violation = worst_relative_excess(&qp, &z);
            let gap =
                (qp.objective(&z) - reference.objective) / reference.objective.abs().max(1e-9);
            assert!(
                violation <= F32_VIOLATION * (1.0 + F32_ROUNDING),
                "step {i}: f32 plan crosses a limit by {violation:e} of it"
            );
            assert!(
                gap <= F32_GAP,
                "step {i}: f32 objective {gap:e} above Clarabel's"
            );
            worst_violation = worst_violation.max(violation);
            worst_gap = worst_gap.max(gap);
            certified += was_certified as usize;
            checked += 1;
        }
        plant.step(o.command.map(|u| u.map(|v| v as f64)));
    }
    println!(
        "f32 multisine: {checked} steps checked, {certified} certified; worst excess \
         {worst_violation:.2e} of a limit, objective at most {worst_gap:.2e} above Clarabel's"
    );
    assert!(certified > 0, "no certified step");
}
