//! The solver in f32 (as on a Cortex-M4F) keeps the closed-loop specific-force RMSE within
//! 2 % of the f64 solver, on the full step and multisine drives on the host.

use mca::plant::{ModelPlant, Plant};
use mca::scenario;
use mca::split;
use mca_codegen::{kkt::KktSettings, ProblemData};
use mca_codegen::{Algorithm, Formulation, Tuning};
use mca_runtime::solver::{References, Settings, Solver};
use mca_runtime::Real;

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
