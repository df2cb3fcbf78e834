//! The step's problem in stage form, as the active-set solve and the KKT check read it.
//!
//! Per axis, with the state `x_{k+1} = [s, v, a, θ, ω, α]` after input `u_k = [j, j_ang]`:
//!
//! ```text
//! stage cost   ½ Σ_o W_o (c_o·x_{k+1} − r_{o,k})² + ½ w_s s² + ½ w_θ θ² + ½ uᵀR u
//!              + ½ w_δ max(0, |ω| − ω_th)²                          (soft tilt-rate mode)
//! rows         y_r = c_r·x_{k+1},  |y_r| ≤ b_r,   ‖(s_brk,long, s_brk,lat)‖ ≤ R
//! ```
//!
//! with the weights as the generator stores them (already times 2/N) and the washout
//! weights of this step, evaluated once from the measured state.

use crate::problem::{Problem, Row, Target, AXES, NU, NX, OUTPUTS, ROWS};
use crate::real::Real;
use crate::solver::References;

/// Column of the braking row.
pub const DISC: usize = Row::SBrk as usize;
/// Column of the tilt-rate row.
pub const OMEGA: usize = Row::Omega as usize;

/// One step's data: the generated problem, the measured state, the references and this
/// step's washout weights.
#[derive(Clone, Copy)]
pub struct StageProblem<'s, 'p, T, const N: usize> {
    /// The generated problem.
    pub p: &'s Problem<'p, T>,
    /// Measured state per axis.
    pub x0: &'s [[T; NX]; AXES],
    /// References over the horizon.
    pub refs: &'s References<T, N>,
    /// `(2/N·w_s, 2/N·w_θ)` per axis.
    pub washout: [(T, T); AXES],
    /// Whether the tilt-rate bound is soft.
    pub soft: bool,
    /// The tracking terms of the stage cost ([`TrackingTerms::of`] the problem).
    pub tracking: &'s TrackingTerms<T>,
}

/// One tracked output with a nonzero weight, its functional `c` kept as its nonzero entries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SparseOutput<T> {
    /// `2 w / N`.
    pub weight: T,
    /// The reference followed.
    pub target: Target,
    /// The state indices where `c` is nonzero (first `len`).
    pub index: [u8; NX],
    /// `c` at those indices.
    pub c: [T; NX],
    /// How many there are.
    pub len: usize,
}

/// The tracking part of the stage cost, `½ Σ_o W_o (c_o·x − r_o)²`, in the sparse form the
/// stage loops read: the functionals have one or two nonzero entries of six (a
/// specific force is `a + g θ`), so dense loops over them were mostly multiplications by
/// zero. Terms dropped are exact zeros, so every sum is the dense one bit for bit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackingTerms<T> {
    /// The outputs with a nonzero weight (first `outputs`).
    pub output: [SparseOutput<T>; OUTPUTS],
    /// How many there are.
    pub outputs: usize,
    /// The nonzero entries `(i, j, H_ij)` of the upper triangle (j ≥ i) of the Hessian
    /// `H = Σ_o W_o c_o c_oᵀ`, row by row (first `entries`): the backward pass reads no other.
    pub hessian: [(u8, u8, T); NX * NX],
    /// How many there are.
    pub entries: usize,
}

impl<T: Real> TrackingTerms<T> {
    /// The terms of a problem.
    pub fn of(p: &Problem<'_, T>) -> Self {
        let mut terms = Self {
            output: [SparseOutput {
                weight: T::ZERO,
                target: Target::F,
                index: [0; NX],
                c: [T::ZERO; NX],
                len: 0,
            }; OUTPUTS],
            outputs: 0,
            hessian: [(0, 0, T::ZERO); NX * NX],
            entries: 0,
        };
        let mut h = [[T::ZERO; NX]; NX];
        for o in p.outputs.iter().filter(|o| o.weight != T::ZERO) {
            let s = &mut terms.output[terms.outputs];
            (s.weight, s.target) = (o.weight, o.target);
            for (i, &ci) in o.c.iter().enumerate().filter(|(_, c)| **c != T::ZERO) {
                (s.index[s.len], s.c[s.len]) = (i as u8, ci);
                s.len += 1;
            }
            terms.outputs += 1;
            for (hi, &ci) in h.iter_mut().zip(&o.c) {
                for (hij, &cj) in hi.iter_mut().zip(&o.c) {
                    *hij += o.weight * ci * cj;
                }
            }
        }
        for (i, row) in h.iter().enumerate() {
            for (j, &v) in row
                .iter()
                .enumerate()
                .skip(i)
                .filter(|(_, v)| **v != T::ZERO)
            {
                terms.hessian[terms.entries] = (i as u8, j as u8, v);
                terms.entries += 1;
            }
        }
        terms
    }

    /// The outputs with a nonzero weight.
    pub fn outputs(&self) -> &[SparseOutput<T>] {
        &self.output[..self.outputs]
    }
}

impl<T: Real> SparseOutput<T> {
    /// `c·x`.
    #[inline(always)]
    fn value(&self, x: &[T; NX]) -> T {
        let mut v = T::ZERO;
        for (&i, &c) in self.index.iter().zip(&self.c).take(self.len) {
            v += c * x[i as usize];
        }
        v
    }
}

/// The washout weights `(2/N·w_s, 2/N·w_θ)` per axis at the measured state.
pub fn washout_weights<T: Real>(p: &Problem<'_, T>, x0: &[[T; NX]; AXES]) -> [(T, T); AXES] {
    core::array::from_fn(|ax| {
        let (w_s, w_t) = p.washout.weights(x0[ax][0], x0[ax][3]);
        (p.stage_scale * w_s, p.stage_scale * w_t)
    })
}

impl<T: Real, const N: usize> StageProblem<'_, '_, T, N> {
    /// Row r's functional on the axis state `[s, v, a, θ, ω, α]`.
    #[inline(always)]
    pub fn row_vector(&self, r: usize) -> [T; NX] {
        let spec = &self.p.rows[r];
        let o = 3 * spec.chain.index();
        let mut c = [T::ZERO; NX];
        c[o..o + 3].copy_from_slice(&spec.c);
        c
    }

    /// The slack weight `2/N·w_δ`.
    #[inline(always)]
    pub fn w_delta(&self) -> T {
        self.p.stage_scale * self.p.w_delta
    }

    /// The band around soft row r's threshold within which its penalty may be on or off
    /// (the KKT check's relative primal tolerance times the threshold).
    #[inline(always)]
    pub fn soft_band(&self, r: usize, primal_tol: T) -> T {
        self.p.rows[r].bound * primal_tol
    }

    /// Whether row r is a hard limit in this step (every box row but a soft ω; not the disc).
    #[inline(always)]
    pub fn is_hard_box(&self, r: usize) -> bool {
        r != DISC && !(self.soft && r == OMEGA)
    }

    /// The reference of output o's target at stage k.
    #[inline(always)]
    fn reference(&self, ax: usize, target: Target, k: usize) -> T {
        match target {
            Target::F => self.refs.f[ax][k],
            Target::A => self.refs.a[ax][k],
            Target::G => self.refs.g[ax][k],
        }
    }

    /// Adds the smooth stage cost of x_{k+1} of axis `ax` (tracking and washout, and the
    /// soft tilt-rate penalty on `soft_side`) to the block matrices at state offset `o`: to
    /// the upper triangle (j ≥ i) of `q`, the only part the backward pass reads.
    pub fn add_stage_cost<const S: usize>(
        &self,
        ax: usize,
        k: usize,
        soft_side: i8,
        o: usize,
        q: &mut [[T; S]; S],
        l: &mut [T; S],
    ) {
        let t = self.tracking;
        for &(i, j, h) in &t.hessian[..t.entries] {
            q[o + i as usize][o + j as usize] += h;
        }
        let (w_s, w_t) = self.washout[ax];
        q[o][o] += w_s;
        q[o + 3][o + 3] += w_t;
        if self.soft && soft_side != 0 {
            let c = self.row_vector(OMEGA);
            let w = self.w_delta();
            for i in 0..NX {
                for j in i..NX {
                    q[o + i][o + j] += w * c[i] * c[j];
                }
            }
        }
        self.add_stage_linear(ax, k, soft_side, o, l);
    }

    /// Adds to `l` (axis `ax` at state offset `o`) the gradient at the state `x` of the
    /// change from the washout weights `held` to this step's: `(w_s − w_s,held) s` and
    /// `(w_θ − w_θ,held) θ`, the term that lets factors built with `held` solve this step's
    /// problem by chord steps (exactly, where `x` is the solution).
    pub fn add_washout_change<const S: usize>(
        &self,
        ax: usize,
        held: (T, T),
        o: usize,
        x: &[T; NX],
        l: &mut [T; S],
    ) {
        let (w_s, w_t) = self.washout[ax];
        l[o] += (w_s - held.0) * x[0];
        l[o + 3] += (w_t - held.1) * x[3];
    }

    /// Adds the linear part alone of [`Self::add_stage_cost`] to `l`.
    pub fn add_stage_linear<const S: usize>(
        &self,
        ax: usize,
        k: usize,
        soft_side: i8,
        o: usize,
        l: &mut [T; S],
    ) {
        for out in self.tracking.outputs() {
            let wr = out.weight * self.reference(ax, out.target, k);
            for (&i, &c) in out.index.iter().zip(&out.c).take(out.len) {
                l[o + i as usize] -= wr * c;
            }
        }
        if self.soft && soft_side != 0 {
            // ½ w_δ (ω − σ ω_th)² on the side the excess is on.
            let c = self.row_vector(OMEGA);
            let w = self.w_delta();
            let target = if soft_side > 0 {
                self.p.rows[OMEGA].bound
            } else {
                -self.p.rows[OMEGA].bound
            };
            for i in 0..NX {
                l[o + i] -= w * target * c[i];
            }
        }
    }

    /// The gradient of the true stage cost (no working set) at the state `x` of stage k,
    /// and the sum of its terms' magnitudes (for error-aware residual tests).
    pub fn stage_gradient_and_magnitude(
        &self,
        ax: usize,
        k: usize,
        x: &[T; NX],
    ) -> ([T; NX], [T; NX]) {
        let mut g = [T::ZERO; NX];
        let mut m = [T::ZERO; NX];
        for out in self.tracking.outputs() {
            let entries = || out.index.iter().zip(&out.c).take(out.len);
            let mut cx_abs = T::ZERO;
            for (&i, &c) in entries() {
                cx_abs += (c * x[i as usize]).abs();
            }
            let r = self.reference(ax, out.target, k);
            let we = out.weight * (out.value(x) - r);
            let we_abs = (out.weight * (cx_abs + r.abs())).abs();
            for (&i, &c) in entries() {
                g[i as usize] += we * c;
                m[i as usize] += we_abs * c.abs();
            }
        }
        let (w_s, w_t) = self.washout[ax];
        g[0] += w_s * x[0];
        g[3] += w_t * x[3];
        m[0] += (w_s * x[0]).abs();
        m[3] += (w_t * x[3]).abs();
        if self.soft {
            let c = self.row_vector(OMEGA);
            let w = dot6(&c, x);
            let b = self.p.rows[OMEGA].bound;
            let excess = w.abs() - b;
            if excess > T::ZERO {
                let s = if w > T::ZERO { excess } else { -excess };
                let wd = self.w_delta();
                for i in 0..NX {
                    g[i] += wd * s * c[i];
                    m[i] += (wd * (w.abs() + b) * c[i]).abs();
                }
            }
        }
        (g, m)
    }

    /// The true objective of a plan (states `x_{k+1}` and inputs per axis), constant terms
    /// included: comparable between plans of the same step.
    pub fn objective(&self, u: &[[[T; NU]; N]; AXES], x: &[[[T; NX]; N]; AXES]) -> T {
        let half = T::of(0.5);
        let mut j = T::ZERO;
        for ax in 0..AXES {
            let (w_s, w_t) = self.washout[ax];
            for k in 0..N {
                let xk = &x[ax][k];
                for out in self.tracking.outputs() {
                    let e = out.value(xk) - self.reference(ax, out.target, k);
                    j += half * out.weight * e * e;
                }
                j += half * (w_s * xk[0] * xk[0] + w_t * xk[3] * xk[3]);
                for i in 0..NU {
                    j += half * self.p.input_weight[i] * u[ax][k][i] * u[ax][k][i];
                }
                if self.soft {
                    let excess = dot6(&self.row_vector(OMEGA), xk).abs() - self.p.rows[OMEGA].bound;
                    if excess > T::ZERO {
                        j += half * self.w_delta() * excess * excess;
                    }
                }
            }
        }
        j
    }

    /// The row values of a state.
    pub fn rows_of(&self, x: &[T; NX]) -> [T; ROWS] {
        let mut y = [T::ZERO; ROWS];
        for (yr, spec) in y.iter_mut().zip(&self.p.rows) {
            let o = 3 * spec.chain.index();
            *yr = spec.c[0] * x[o] + spec.c[1] * x[o + 1] + spec.c[2] * x[o + 2];
        }
        y
    }
}

/// `a·b` for axis states.
#[inline]
pub fn dot6<T: Real>(a: &[T; NX], b: &[T; NX]) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]
}
