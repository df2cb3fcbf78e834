//! The runtime's structure-exploiting kernels against the generator's dense condensed matrices:
//! the forward simulation is `A u + b`, the adjoint sweep is `Aᵀ w`.

use mca_codegen::kkt::{KktSettings, ROW_QUANTITIES};
use mca_codegen::{Algorithm, Formulation, Tuning};
use mca_runtime::predict::{adjoint_rows, simulate_rows};
use mca_runtime::problem::ROWS;
use proptest::prelude::*;

const N: usize = 12;

fn setup() -> (Formulation, mca_codegen::kkt::ProblemData) {
    let form = Formulation::new(&Tuning::default(), Algorithm::FrequencySplitting, N);
    let data = mca_codegen::kkt::ProblemData::build(&form, &KktSettings::default()).unwrap();
    (form, data)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn simulation_equals_the_condensed_rows(
        x0 in prop::array::uniform6(-1.0f64..1.0),
        u in prop::collection::vec(-50.0f64..50.0, 2 * N),
    ) {
        let (form, data) = setup();
        let p = data.problem();
        let mut inputs = [[0.0; 2]; N];
        for (k, uk) in inputs.iter_mut().enumerate() {
            *uk = [u[2 * k], u[2 * k + 1]];
        }
        let mut rows = [[0.0; ROWS]; N];
        simulate_rows(&p, &x0, &inputs, &mut rows);
        let uv = nalgebra::DVector::from_column_slice(&u);
        let xv = nalgebra::DVector::from_column_slice(&x0);
        for (r, q) in ROW_QUANTITIES.iter().enumerate() {
            let map = form.map(*q);
            let dense = &map.m * &uv + &map.f * &xv;
            for k in 0..N {
                let tol = 1e-10 * (1.0 + dense[k].abs());
                prop_assert!((rows[k][r] - dense[k]).abs() <= tol, "{q:?} k={k}");
            }
        }
    }

    #[test]
    fn adjoint_is_the_transpose(
        w in prop::collection::vec(-10.0f64..10.0, ROWS * N),
    ) {
        let (form, data) = setup();
        let p = data.problem();
        let mut out = [[0.0; 2]; N];
        adjoint_rows(&p, |k, r| w[k * ROWS + r], &mut out);
        let mut dense = nalgebra::DVector::<f64>::zeros(2 * N);
        for (r, q) in ROW_QUANTITIES.iter().enumerate() {
            let wr = nalgebra::DVector::from_iterator(N, (0..N).map(|k| w[k * ROWS + r]));
            dense += form.map(*q).m.transpose() * wr;
        }
        for k in 0..N {
            for i in 0..2 {
                let d = dense[2 * k + i];
                prop_assert!((out[k][i] - d).abs() <= 1e-10 * (1.0 + d.abs()));
            }
        }
    }
}

#[test]
fn factor_solves_the_kkt_matrix() {
    // L Lᵀ from the generated data reproduces K = P₀ + σI + Aᵀ diag(ρ) A on a vector.
    let (form, data) = setup();
    let p = data.problem();
    let dim = 2 * N;
    let v: Vec<f64> = (0..dim).map(|i| ((i * 7 % 5) as f64 - 2.0) * 0.3).collect();
    for level in 0..p.rho_levels.len() {
        let mut x = v.clone();
        assert!(mca_runtime::cholesky::solve_in_place(
            p.factor(level).unwrap(),
            &mut x
        ));
        // K x with K assembled densely from the formulation.
        let xv = nalgebra::DVector::from_column_slice(&x);
        let mut kx = xv.clone() * p.sigma;
        for o in &p.outputs {
            let q = match o.target {
                mca_runtime::problem::Target::F => mca_codegen::model::Quantity::F,
                mca_runtime::problem::Target::G => mca_codegen::model::Quantity::G,
                mca_runtime::problem::Target::A => mca_codegen::model::Quantity::A,
            };
            let m = &form.map(q).m;
            kx += m.transpose() * (m * &xv) * o.weight;
        }
        for k in 0..N {
            for i in 0..2 {
                kx[2 * k + i] += p.input_weight[i] * x[2 * k + i];
            }
        }
        for (r, q) in ROW_QUANTITIES.iter().enumerate() {
            let m = &form.map(*q).m;
            let mut y = m * &xv;
            for k in 0..N {
                y[k] *= p.rho_levels[level] * p.rho_scale[k][r];
            }
            kx += m.transpose() * y;
        }
        for i in 0..dim {
            assert!(
                (kx[i] - v[i]).abs() <= 1e-8 * (1.0 + v[i].abs()),
                "level {level} i {i}"
            );
        }
    }
}
