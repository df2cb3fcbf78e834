//! Experiment: train one table, then run scenarios with it and count hits.
use mca::plant::{ModelPlant, Plant};
use mca::{scenario, split};
use mca_codegen::kkt::{KktSettings, ProblemData};
use mca_codegen::training::TrainingSettings;
use mca_codegen::{Algorithm, Formulation, StepInput, Tuning};
use mca_runtime::solver::{References, Settings, Solver};

const N: usize = 40;

fn main() {
    let tuning = Tuning::default();
    let alg = Algorithm::FrequencySplitting;
    let form = Formulation::new(&tuning, alg, N);
    let data: &'static ProblemData = Box::leak(Box::new(
        ProblemData::build(&form, &KktSettings::default()).unwrap(),
    ));
    let max_points: usize = std::env::var("POINTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2048);
    let settings = TrainingSettings {
        max_points,
        ..TrainingSettings::default()
    };
    let t0 = std::time::Instant::now();
    let file = mca_codegen::table::train(data, alg, &tuning, &settings).unwrap();
    println!(
        "trained in {:.1} s: {:?}",
        t0.elapsed().as_secs_f64(),
        file.header
    );
    println!("bytes {}", file.to_bytes().len());
    let d = Box::leak(Box::new(file.data));
    let points: &'static Vec<[f64; mca_runtime::table::FEATURES]> = Box::leak(Box::new(
        d.points
            .iter()
            .map(|p| core::array::from_fn(|j| p[j]))
            .collect(),
    ));
    let table = mca_runtime::table::Table {
        n: N,
        scale: core::array::from_fn(|j| d.scale[j]),
        points,
        split: &d.split,
        set_of: &d.set_of,
        set_start: &d.set_start,
        runs: &d.runs,
    };
    for name in ["step", "multisine", "slalom"] {
        for with in [false, true] {
            let drive = scenario::builtin(name, tuning.dt).unwrap();
            let refs = split::references(&drive, drive.default_scale, &tuning.filter);
            let mut solver =
                Box::new(Solver::<f64, N>::new(data.problem(), Settings::default()).unwrap());
            if with {
                *solver = (*solver).clone().with_table(table).unwrap();
            }
            let mut r = Box::new(References::<f64, N>::default());
            let mut plant = ModelPlant::new(tuning.dt);
            let (mut tried, mut hits, mut shifted, mut solves) = (0, 0, 0, 0);
            let mut all = vec![];
            for i in 0..drive.len() {
                let out = plant.output();
                let input = StepInput {
                    x0: [out[0].state(), out[1].state()],
                    preview: [refs[0].preview(i, N), refs[1].preview(i, N)],
                };
                for ax in 0..2 {
                    for k in 0..N {
                        r.f[ax][k] = input.preview[ax].f[k];
                        r.a[ax][k] = input.preview[ax].a[k];
                        r.g[ax][k] = input.preview[ax].g[k];
                    }
                }
                if std::env::var("COLD").is_ok() {
                    solver.reset();
                }
                let s = solver.step(&input.x0, &r);
                tried += s.stats.table_tried as usize;
                hits += s.stats.table_hit as usize;
                shifted += s.stats.shifted_hit as usize;
                solves += s.stats.refine.solves as usize;
                all.push(s.stats.refine.solves);
                plant.step(s.command);
            }
            all.sort();
            println!("{name} table={with}: shifted hits {shifted}, table tried {tried} hits {hits}; solves total {solves} p99 {} max {}", all[all.len()*99/100], all[all.len()-1]);
        }
    }
}
