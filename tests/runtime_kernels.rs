//! The runtime's structure-exploiting kernels against the generator's dense condensed matrices:
//! the forward simulation is `A u + b`, the adjoint sweep is `Aᵀ w`.

use mca_codegen::{kkt::KktSettings, model::ROW_QUANTITIES};
use mca_codegen::{Algorithm, Formulation, Tuning};
use mca_runtime::predict::{adjoint_rows, rows_of, simulate};
use mca_runtime::problem::ROWS;
use proptest::prelude::*;

const N: usize = 12;

fn setup() -> (Formulation, mca_codegen::ProblemData) {
    let form = Formulation::new(&Tuning::default(), Algorithm::FrequencySplitting, N);
    let data = mca_codegen::ProblemData::build(&form, &KktSettings::default()).unwrap();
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
        let mut states = [[0.0; 6]; N];
        simulate(&p, &x0, &inputs, &mut states);
        let mut rows = [[0.0; ROWS]; N];
        rows_of(&p, &states, &mut rows);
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
fn riccati_sweeps_solve_the_kkt_matrix() {
    // For state costs ℓ_k and input costs s_k, the sweeps give u with
    // K u = −s − Σ_k (∂x_k/∂u)ᵀ ℓ_k, K = P₀ + σI + Aᵀ diag(ρ) A assembled densely.
    use mca_codegen::model::Quantity;
    let (form, data) = setup();
    let p = data.problem();
    let dim = 2 * N;
    let ell = |ax: usize, k: usize| -> [f64; 6] {
        core::array::from_fn(|j| ((k * 7 + j * 3 + ax) % 11) as f64 * 0.1 - 0.5)
    };
    let s = |ax: usize, k: usize| -> [f64; 2] { [((k + ax) % 3) as f64 * 1e-3, -2e-3] };
    let states = [
        Quantity::S,
        Quantity::V,
        Quantity::A,
        Quantity::Theta,
        Quantity::Omega,
        Quantity::Alpha,
    ];
    for level in 0..p.rho_levels.len() {
        let factor = p.factor(level).unwrap();
        let mut d = [[[0.0; 2]; N]; 2];
        assert!(mca_runtime::riccati::backward(&p, factor, ell, s, &mut d));
        let mut both = [vec![0.0; dim], vec![0.0; dim]];
        assert!(mca_runtime::riccati::forward(
            &p,
            factor,
            &d,
            |ax, k, uk, _, _| {
                both[ax][2 * k] = uk[0];
                both[ax][2 * k + 1] = uk[1];
            }
        ));
        for (ax, u) in both.iter().enumerate() {
            let xv = nalgebra::DVector::from_column_slice(u);
            let mut kx = xv.clone() * p.sigma;
            for o in &p.outputs {
                let q = match o.target {
                    mca_runtime::problem::Target::F => Quantity::F,
                    mca_runtime::problem::Target::G => Quantity::G,
                    mca_runtime::problem::Target::A => Quantity::A,
                };
                let m = &form.map(q).m;
                kx += m.transpose() * (m * &xv) * o.weight;
            }
            for k in 0..N {
                for i in 0..2 {
                    kx[2 * k + i] += p.input_weight[i] * u[2 * k + i];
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
            let mut rhs = nalgebra::DVector::<f64>::zeros(dim);
            for k in 0..N {
                let sk = s(ax, k);
                rhs[2 * k] -= sk[0];
                rhs[2 * k + 1] -= sk[1];
            }
            for (j, q) in states.iter().enumerate() {
                let map = mca_codegen::condense::PredictionMap::new(
                    &q.functional(&form.tuning),
                    N,
                    form.tuning.dt,
                );
                let m = &map.m;
                let l = nalgebra::DVector::from_iterator(N, (0..N).map(|k| ell(ax, k)[j]));
                rhs -= m.transpose() * l;
            }
            let scale = rhs.amax();
            for i in 0..dim {
                assert!(
                    (kx[i] - rhs[i]).abs() <= 1e-9 * scale,
                    "level {level} axis {ax} i {i}: {} vs {}",
                    kx[i],
                    rhs[i]
                );
            }
        }
    }
}
