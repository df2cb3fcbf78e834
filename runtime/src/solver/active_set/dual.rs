//! The refinement's dual active-set steps (Goldfarb and Idnani 1983): the rounds that
//! follow the primal-dual ones when those stall, each adding the most crossed limit (a soft
//! tilt-rate side included).

use super::*;

impl<T: Real, const N: usize> Refinement<T, N> {
    /// Dual active-set steps (Goldfarb and Idnani 1983) from working set `ws`: first every
    /// wrong-signed limit is dropped until the plan is dual feasible; then the most crossed
    /// free limit is added and the plan moves along the segment to the plan that holds it,
    /// as far as every other held multiplier keeps its sign; a limit whose multiplier reaches
    /// zero first is dropped and the step goes on. A soft ω side is one more limit here, on
    /// the excess that its penalty weighs ([`kkt::signed_multiplier`]), so the sides too
    /// change one at a time. The dual objective rises at every step, so no working set
    /// recurs. When nothing is crossed, the disc's half-planes are turned (Newton) and the
    /// steps resume; a turn can undo that rise, so a full solve whose working set and
    /// half-planes recur (its plan, and so every later move, repeats) ends the steps as
    /// stalled, for the fallback. `resolve`: the current plan is not `ws`'s and must be
    /// solved first.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn dual_steps(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        chain: &ChainModel<T>,
        ws: &mut WorkingSet<N>,
        lin: &mut DiscLinearization<T, N>,
        tol: &KktTolerances<T>,
        budget: &mut Budget,
        rounds: u32,
        counts: &mut RefineCounts,
        mut resolve: bool,
    ) -> Outcome {
        self.chord_from = None;
        let mut pending: Option<Limit> = None;
        let mut used = 0;
        // Whether the next re-solve is a turn alone, on kept factors.
        let mut chord = false;
        // Whether the current plan is new since the last certificate's chance.
        let mut fresh = false;
        // The working sets and half-planes of the last full solves that became the plan.
        let mut seen = Recurrence::default();
        while used < rounds {
            if resolve {
                used += 1;
                let solved = if chord {
                    self.resolve_into_free(sp, chain, ws, lin, tol, budget, counts, false)
                } else {
                    self.solve_into_free(sp, chain, ws, lin, tol, budget, counts)
                };
                let full = !chord;
                chord = false;
                let (slot, kkt) = match solved {
                    Ok(r) => r,
                    Err(e) => return e,
                };
                self.current = slot;
                self.kkt = kkt;
                self.record(ws, false, true);
                resolve = false;
                pending = None;
                fresh = true;
                if full && seen.recurs(ws, lin) && !self.kkt.holds(tol) {
                    return Outcome::Stalled;
                }
            }
            if self.kkt.holds(tol) && pending.is_none() {
                return Outcome::Optimal;
            }
            if fresh && pending.is_none() {
                fresh = false;
                match self.certifies(sp, chain, ws, tol, budget, counts) {
                    Ok(true) => return self.certified(sp, ws, lin, tol),
                    Ok(false) => {}
                    Err(e) => return e,
                }
            }
            if pending.is_none() {
                match self.next_dual_move(sp, ws, lin, tol, counts) {
                    DualMove::Add(limit) => pending = Some(limit),
                    DualMove::Resolve { chord: on_kept } => {
                        chord = on_kept;
                        resolve = true;
                        continue;
                    }
                    DualMove::Stalled => return Outcome::Stalled,
                }
            }
            // The plan that holds the pending limit, and the step towards it.
            used += 1;
            let (full, kkt_full) =
                match self.solve_into_free(sp, chain, ws, lin, tol, budget, counts) {
                    Ok(r) => r,
                    Err(e) => return e,
                };
            let Some(added) = pending else {
                return Outcome::Stalled;
            };
            match self.step_toward(sp, ws, added, full, kkt_full, tol, counts) {
                Ok(true) => {
                    pending = None;
                    fresh = true;
                    if seen.recurs(ws, lin) && !self.kkt.holds(tol) {
                        return Outcome::Stalled;
                    }
                }
                Ok(false) => {}
                Err(e) => return e,
            }
        }
        Outcome::Stalled
    }

    /// The dual steps' next move from the current plan (of `ws`), nothing pending: drop every
    /// wrong-signed limit until the plan is dual feasible (a soft ω side whose penalty is on
    /// under the threshold is one), else add the most crossed free limit (a soft side whose
    /// penalty is off over it is one), else (nothing crossed, yet not optimal: the disc's
    /// linearisation is off) turn the half-planes.
    fn next_dual_move(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        ws: &mut WorkingSet<N>,
        lin: &mut DiscLinearization<T, N>,
        tol: &KktTolerances<T>,
        counts: &mut RefineCounts,
    ) -> DualMove {
        let plan = &self.plans[self.current];
        if kkt::update(sp, ws, plan, &self.kkt, tol, StepSize::Drops).any() {
            counts.working_set_steps += 1;
            return DualMove::Resolve { chord: false };
        }
        if self.kkt.dual > tol.dual {
            return DualMove::Stalled;
        }
        match kkt::worst_crossed(sp, ws, plan, tol) {
            Some(limit) => {
                match limit {
                    Limit::Row { ax, k, r, side } => ws.side[ax][k][r] = side,
                    Limit::Disc { k } => {
                        ws.disc[k] = true;
                        lin.take_at(k, plan.braking_point(k), T::ZERO);
                    }
                }
                counts.working_set_steps += 1;
                DualMove::Add(limit)
            }
            None => {
                if !turn(ws, lin, plan, tol, N) {
                    return DualMove::Stalled;
                }
                DualMove::Resolve {
                    chord: self.solver.can_resolve(ws, lin),
                }
            }
        }
    }

    /// The step from the current plan toward `full` (the plan of `ws` with the `added` limit
    /// held, its residuals `kkt_full`), as far as every other held multiplier keeps its sign.
    /// `Ok(true)`: the whole way (`full` is the current plan); `Ok(false)`: to where a
    /// multiplier reaches zero, whose limit is dropped (the added one stays pending);
    /// `Err(Stalled)` if the added limit's own multiplier comes out wrong-signed.
    #[allow(clippy::too_many_arguments)]
    fn step_toward(
        &mut self,
        sp: &StageProblem<'_, '_, T, N>,
        ws: &mut WorkingSet<N>,
        added: Limit,
        full: usize,
        kkt_full: Kkt<T>,
        tol: &KktTolerances<T>,
        counts: &mut RefineCounts,
    ) -> Result<bool, Outcome> {
        let (mut t, mut blocking) = (T::ONE, None);
        let (cur, next) = (&self.plans[self.current], &self.plans[full]);
        // How far a multiplier may be wrong-signed: the KKT check's tolerances (a soft side's
        // is its band around the threshold).
        let hard_floor = tol.dual * kkt_full.mu_scale.max(self.kkt.mu_scale);
        let floor = |limit: Limit| match limit {
            Limit::Row { r, .. } if !sp.is_hard_box(r) => {
                sp.w_delta() * sp.soft_band(r, tol.primal)
            }
            _ => hard_floor,
        };
        // Holding a crossed limit gives it a positive multiplier (its violation over its
        // curvature in the held set's projected Hessian); a wrong sign means that
        // curvature is lost to rounding (the limit nearly depends on the held ones), and
        // the steps would only cycle between holding and dropping it.
        if signed_multiplier(sp, ws, next, added) < -floor(added) {
            return Err(Outcome::Stalled);
        }
        for_each_held(ws, |limit| {
            if limit == added {
                return;
            }
            let (a, b) = (
                signed_multiplier(sp, ws, cur, limit),
                signed_multiplier(sp, ws, next, limit),
            );
            if b < -floor(limit) && a > b {
                let ti = a.max(T::ZERO) / (a - b);
                if ti < t {
                    t = ti;
                    blocking = Some(limit);
                }
            }
        });
        let Some(limit) = blocking else {
            self.current = full;
            self.kkt = kkt_full;
            self.record(ws, false, true);
            return Ok(true);
        };
        // Partial step: move to the sign change, drop the limit, keep the added one pending
        // (its target not reached yet).
        if self.best.is_some_and(|(b, _)| b == self.current) {
            let f = (0..3)
                .find(|&i| i != self.current && i != full)
                .unwrap_or(0);
            self.plans[f] = self.plans[self.current];
            self.current = f;
        }
        let next = self.plans[full];
        self.plans[self.current].blend(&next, t);
        match limit {
            Limit::Row { ax, k, r, .. } => {
                ws.side[ax][k][r] = 0;
                self.plans[self.current].mu[ax][k][r] = T::ZERO;
            }
            Limit::Disc { k } => {
                ws.disc[k] = false;
                self.plans[self.current].nu[k] = T::ZERO;
            }
        }
        counts.working_set_steps += 1;
        Ok(false)
    }
}

/// The dual steps' next move when nothing is pending.
enum DualMove {
    /// Hold this crossed limit (pending until the plan reaches it).
    Add(Limit),
    /// The working set (or the half-planes) changed: solve again, on the kept factors where
    /// `chord`.
    Resolve {
        /// Whether only the half-planes turned and the kept factors can re-solve the turn.
        chord: bool,
    },
    /// Nothing to change, yet not optimal.
    Stalled,
}

/// The last [`HISTORY`] states (working set and half-planes) the dual steps' full solves
/// made the plan. A full solve's plan is a function of that state, and each move of the
/// dual steps a function of the plan and the state, so a recurring state is a cycle.
#[derive(Default)]
struct Recurrence {
    fingerprints: [u64; HISTORY],
    len: usize,
}

impl Recurrence {
    /// Whether the state of `ws` and `lin` was seen before; remembers it.
    fn recurs<T: Real, const N: usize>(
        &mut self,
        ws: &WorkingSet<N>,
        lin: &DiscLinearization<T, N>,
    ) -> bool {
        let f = state_fingerprint(ws, lin);
        let seen = self.fingerprints[..self.len.min(HISTORY)].contains(&f);
        self.fingerprints[self.len % HISTORY] = f;
        self.len += 1;
        seen
    }
}

/// The working set's fingerprint continued over the bits of the half-planes (normals and
/// curvature weights) of its held disc stages.
fn state_fingerprint<T: Real, const N: usize>(
    ws: &WorkingSet<N>,
    lin: &DiscLinearization<T, N>,
) -> u64 {
    let held = (0..N).filter(|&k| ws.disc[k]);
    ws.fingerprint_with(held.flat_map(|k| {
        [lin.normal[k][0], lin.normal[k][1], lin.kappa[k]].map(|v| v.to_f64().to_bits())
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_recurs_only_with_the_same_working_set_and_half_planes() {
        let mut seen = Recurrence::default();
        let mut ws = WorkingSet::<4>::empty();
        ws.disc[2] = true;
        let mut lin = DiscLinearization::<f64, 4>::default();
        lin.normal[2] = [0.6, 0.8];
        lin.kappa[2] = 0.5;
        assert!(!seen.recurs(&ws, &lin));
        assert!(seen.recurs(&ws, &lin), "the same state again");
        // A turned half-plane is another state; so is another working set.
        lin.normal[2] = [0.8, 0.6];
        assert!(!seen.recurs(&ws, &lin));
        ws.disc[1] = true;
        assert!(!seen.recurs(&ws, &lin));
        // A free stage's half-plane is not part of the state.
        lin.normal[3] = [0.0, 1.0];
        assert!(seen.recurs(&ws, &lin));
        // Forgotten after HISTORY others.
        for k in 0..HISTORY {
            lin.kappa[2] = k as f64;
            seen.recurs(&ws, &lin);
        }
        lin.kappa[2] = 0.5;
        lin.normal[2] = [0.6, 0.8];
        ws.disc[1] = false;
        assert!(!seen.recurs(&ws, &lin));
    }
}
