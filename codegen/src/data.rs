//! The data of one generated problem, owned: the runtime's [`Problem`] of a tuning, algorithm
//! and horizon with its slices held here. What the emitter writes as `static`s, and what host
//! tools and tests hand to a solver built at run time.

use crate::formulation::{Algorithm, Formulation};
use crate::kkt::{KktError, KktFactors, KktSettings};
use crate::model::{Quantity, NX, ROW_QUANTITIES};
use mca_runtime::problem::{
    ChainId, OutputSpec, Problem, RowSpec, Target, WashoutSpec, OUTPUTS, ROWS,
};
use mca_runtime::{Chain, GRAVITY};

/// The data of one generated problem in float type `T` (`f64` as built, `f32` rounded from
/// it): the runtime's [`Problem`], whose ρ levels, ρ scales and factors are owned here.
#[derive(Clone, Debug)]
pub struct ProblemData<T: 'static = f64> {
    /// Everything but the slices, which are empty here ([`Self::problem`] lends them).
    fixed: Problem<'static, T>,
    rho_levels: Vec<T>,
    rho_scale: Vec<[T; ROWS]>,
    factors: Vec<T>,
}

impl<T: Copy> ProblemData<T> {
    /// The runtime's view of the data.
    pub fn problem(&self) -> Problem<'_, T> {
        Problem {
            rho_levels: &self.rho_levels,
            rho_scale: &self.rho_scale,
            factors: &self.factors,
            ..self.fixed
        }
    }
}

/// Splits a state functional into the chain it reads and its part on that chain.
fn split3(c: &[f64; NX]) -> (ChainId, [f64; 3]) {
    if c[3..].iter().all(|&v| v == 0.0) {
        (ChainId::Translation, [c[0], c[1], c[2]])
    } else {
        (ChainId::Tilt, [c[3], c[4], c[5]])
    }
}

/// The constrained rows of `formulation`, in the runtime's row order: each quantity's
/// functional on its chain and its limit (the disc's radius for the braking point).
fn row_specs(formulation: &Formulation) -> [RowSpec<f64>; ROWS] {
    let t = &formulation.tuning;
    let limits = formulation.box_limits();
    let bound_of = |q: Quantity| {
        if q == Quantity::SBrk {
            t.braking.radius
        } else {
            limits
                .iter()
                .find(|(l, _)| *l == q)
                .map(|(_, b)| *b)
                .unwrap_or(f64::INFINITY)
        }
    };
    ROW_QUANTITIES.map(|q| {
        let (chain, c) = split3(&q.functional(t));
        let bound = bound_of(q);
        RowSpec { chain, c, bound }
    })
}

/// The tracked outputs f, G, a of `formulation`, their weights times `stage_scale` (the
/// frequency-splitting terms G and a weigh 0 in the benchmark algorithm).
fn tracked_outputs(formulation: &Formulation, stage_scale: f64) -> [OutputSpec<f64>; OUTPUTS] {
    let fs = formulation.algorithm == Algorithm::FrequencySplitting;
    let w = &formulation.tuning.weights;
    let g = GRAVITY;
    [
        OutputSpec {
            c: [0.0, 0.0, 1.0, g, 0.0, 0.0],
            weight: stage_scale * w.w_f,
            target: Target::F,
        },
        OutputSpec {
            c: [0.0, 0.0, 0.0, g, 0.0, 0.0],
            weight: if fs { stage_scale * w.w_g } else { 0.0 },
            target: Target::G,
        },
        OutputSpec {
            c: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
            weight: if fs { stage_scale * w.w_a } else { 0.0 },
            target: Target::A,
        },
    ]
}

impl ProblemData<f64> {
    /// Builds the data of `formulation` (its soft tilt-rate flag is a runtime setting and
    /// does not enter the data), with ADMM's factorizations as `settings` ask.
    pub fn build(formulation: &Formulation, settings: &KktSettings) -> Result<Self, KktError> {
        let t = &formulation.tuning;
        let stage_scale = 2.0 / formulation.n as f64;
        let chain = Chain::new(t.dt);
        let wo = &t.washout;
        let mut fixed = Problem {
            n: formulation.n,
            dt: t.dt,
            chain_a: chain.a,
            chain_b: chain.b,
            rows: row_specs(formulation),
            outputs: tracked_outputs(formulation, stage_scale),
            input_weight: [
                stage_scale * t.weights.w_j,
                stage_scale * t.weights.w_alpha_j,
            ],
            washout: WashoutSpec {
                k1: wo.k1,
                k2: wo.k2,
                k3: wo.k3,
                delta: wo.delta,
                s_0: wo.s_0,
                theta_0: wo.theta_0_deg.to_radians(),
            },
            stage_scale,
            w_delta: t.soft_tilt_rate.w_delta,
            sigma: 0.0,
            rho_levels: &[],
            rho_scale: &[],
            factors: &[],
        };
        let kkt = KktFactors::build(formulation, &fixed, settings)?;
        fixed.sigma = kkt.sigma;
        Ok(Self {
            fixed,
            rho_levels: kkt.rho_levels,
            rho_scale: kkt.rho_scale,
            factors: kkt.factors,
        })
    }

    /// The data rounded to nearest `f32` (what the emitter writes for a single-precision
    /// target), for host runs of the f32 solver.
    pub fn to_f32(&self) -> ProblemData<f32> {
        let p = &self.fixed;
        let c = |x: f64| x as f32;
        let fixed = Problem::<'static, f32> {
            n: p.n,
            dt: c(p.dt),
            chain_a: p.chain_a.map(|r| r.map(c)),
            chain_b: p.chain_b.map(c),
            rows: p.rows.map(|r| RowSpec {
                chain: r.chain,
                c: r.c.map(c),
                bound: c(r.bound),
            }),
            outputs: p.outputs.map(|o| OutputSpec {
                c: o.c.map(c),
                weight: c(o.weight),
                target: o.target,
            }),
            input_weight: p.input_weight.map(c),
            washout: WashoutSpec {
                k1: c(p.washout.k1),
                k2: c(p.washout.k2),
                k3: c(p.washout.k3),
                delta: c(p.washout.delta),
                s_0: c(p.washout.s_0),
                theta_0: c(p.washout.theta_0),
            },
            stage_scale: c(p.stage_scale),
            w_delta: c(p.w_delta),
            sigma: c(p.sigma),
            rho_levels: &[],
            rho_scale: &[],
            factors: &[],
        };
        ProblemData {
            fixed,
            rho_levels: self.rho_levels.iter().map(|&x| c(x)).collect(),
            rho_scale: self.rho_scale.iter().map(|r| r.map(c)).collect(),
            factors: self.factors.iter().map(|&x| c(x)).collect(),
        }
    }
}
