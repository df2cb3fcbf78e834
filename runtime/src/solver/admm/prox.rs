//! ADMM's proximal step: the row functions' closed-form proximal operators (box limits,
//! washout quadratics, the soft tilt-rate penalty) and the braking disc's exact projection,
//! fused with the dual update.

use super::RowValues;
use crate::problem::{Problem, Row, AXES, ROWS};
use crate::real::Real;

/// The row functions' proximal operators at one ρ.
pub(super) struct Prox<'a, T, const N: usize> {
    /// The problem (bounds, weights).
    pub(super) p: &'a Problem<'a, T>,
    /// ρ per stage and row.
    pub(super) rho: &'a [[T; ROWS]; N],
    /// 1/ρ per stage and row.
    pub(super) rho_inv: &'a [[T; ROWS]; N],
    /// Whether the tilt-rate bound is a penalty (soft) or a limit.
    pub(super) soft: bool,
    /// `2/N · w_s` and `2/N · w_θ` per axis.
    pub(super) washout: [(T, T); AXES],
}

impl<T: Real, const N: usize> Prox<'_, T, N> {
    /// The proximal step, stage by stage over both axes (the disc couples them), fused with
    /// the dual update and the next row weights.
    pub(super) fn apply(
        &self,
        z: &mut RowValues<T, N>,
        yt: &RowValues<T, N>,
        lam: &mut RowValues<T, N>,
        w: &mut RowValues<T, N>,
        b_free: &RowValues<T, N>,
    ) {
        let p = self.p;
        let w_delta = p.stage_scale * p.w_delta;
        let b = |r: Row| p.rows[r as usize].bound;
        let (b_omega, b_theta, b_tbrk, b_v, b_a, b_s) = (
            b(Row::Omega),
            b(Row::Theta),
            b(Row::ThetaBrk),
            b(Row::V),
            b(Row::A),
            b(Row::S),
        );
        let radius = b(Row::SBrk);
        let (io, it, is, id) = (
            Row::Omega as usize,
            Row::Theta as usize,
            Row::S as usize,
            Row::SBrk as usize,
        );
        for k in 0..N {
            let rho = &self.rho[k];
            let inv = &self.rho_inv[k];
            let ko = rho[io] / (rho[io] + w_delta);
            let mut disc = [T::ZERO; AXES];
            for ax in 0..AXES {
                let (w_s, w_t) = self.washout[ax];
                let (kt, ks) = (rho[it] / (rho[it] + w_t), rho[is] / (rho[is] + w_s));
                let (yk, lk) = (&yt[ax][k], &lam[ax][k]);
                let v: [T; ROWS] = core::array::from_fn(|r| yk[r] + lk[r] * inv[r]);
                let zk = &mut z[ax][k];
                let vo = v[io];
                zk[io] = if self.soft {
                    // Penalty w_δ·max(0, |ω| − ω_th)²: shrink the excess only.
                    let excess = vo.abs() - b_omega;
                    if excess <= T::ZERO {
                        vo
                    } else if vo < T::ZERO {
                        -(b_omega + ko * excess)
                    } else {
                        b_omega + ko * excess
                    }
                } else {
                    vo.clamp_to(-b_omega, b_omega)
                };
                // Washout: ½w·y² plus the box, minimised with ½ρ(y − v)²: shrink, then clamp.
                zk[it] = (kt * v[it]).clamp_to(-b_theta, b_theta);
                zk[Row::ThetaBrk as usize] = v[Row::ThetaBrk as usize].clamp_to(-b_tbrk, b_tbrk);
                zk[Row::V as usize] = v[Row::V as usize].clamp_to(-b_v, b_v);
                zk[Row::A as usize] = v[Row::A as usize].clamp_to(-b_a, b_a);
                zk[is] = (ks * v[is]).clamp_to(-b_s, b_s);
                disc[ax] = v[id];
            }
            // Braking disc over both axes: the exact Euclidean projection (both rows carry
            // the same ρ, so it is the exact proximal step).
            let norm = (disc[0] * disc[0] + disc[1] * disc[1]).sqrt();
            let scale = if norm > radius { radius / norm } else { T::ONE };
            for ax in 0..AXES {
                z[ax][k][id] = disc[ax] * scale;
                let (zk, yk, lk, wk, bk) = (
                    &z[ax][k],
                    &yt[ax][k],
                    &mut lam[ax][k],
                    &mut w[ax][k],
                    &b_free[ax][k],
                );
                for r in 0..ROWS {
                    lk[r] += rho[r] * (yk[r] - zk[r]);
                    wk[r] = rho[r] * (zk[r] - bk[r]) - lk[r];
                }
            }
        }
    }
}
