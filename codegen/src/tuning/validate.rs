//! The allowed range of every tuning value, checked section by section; an error names the
//! key, the value and what it must be.

use super::{Tuning, TuningError};
use std::path::Path;

/// Builds the range errors of one file.
struct Check<'a> {
    path: &'a Path,
}

impl Check<'_> {
    fn err(&self, key: &str, value: String, requirement: &str) -> TuningError {
        TuningError::OutOfRange {
            path: self.path.to_path_buf(),
            key: key.to_string(),
            value,
            requirement: requirement.to_string(),
        }
    }

    fn positive(&self, key: &str, v: f64) -> Result<(), TuningError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.err(key, v.to_string(), "must be a finite number > 0"))
        }
    }

    fn non_negative(&self, key: &str, v: f64) -> Result<(), TuningError> {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(self.err(key, v.to_string(), "must be a finite number ≥ 0"))
        }
    }
}

impl Tuning {
    /// Checks every value against its allowed range.
    pub fn validate(&self, path: &Path) -> Result<(), TuningError> {
        let chk = Check { path };
        sampling(self, &chk)?;
        problem(self, &chk)?;
        solvers(self, &chk)?;
        classical(self, &chk)
    }
}

/// The sample time, the deadline and the horizons.
fn sampling(t: &Tuning, chk: &Check) -> Result<(), TuningError> {
    chk.positive("dt", t.dt)?;
    if let Some(d) = t.deadline_us {
        chk.positive("deadline_us", d)?;
    }
    if t.dt > 0.1 {
        return Err(chk.err("dt", t.dt.to_string(), "must be at most 0.1 s"));
    }
    if t.horizons.is_empty() {
        return Err(chk.err("horizons", "[]".into(), "must list at least one horizon"));
    }
    for (i, &n) in t.horizons.iter().enumerate() {
        if !(2..=1000).contains(&n) {
            return Err(chk.err(
                &format!("horizons[{i}]"),
                n.to_string(),
                "must be between 2 and 1000 steps",
            ));
        }
    }
    Ok(())
}

/// What poses the QP: weights, washout, limits, braking, filter, scaling, soft bound.
fn problem(t: &Tuning, chk: &Check) -> Result<(), TuningError> {
    let w = &t.weights;
    chk.positive("weights.w_f", w.w_f)?;
    chk.non_negative("weights.w_G", w.w_g)?;
    chk.non_negative("weights.w_a", w.w_a)?;
    chk.positive("weights.w_j", w.w_j)?;
    chk.positive("weights.w_alpha_j", w.w_alpha_j)?;
    let wo = &t.washout;
    chk.non_negative("washout.k1", wo.k1)?;
    chk.non_negative("washout.k2", wo.k2)?;
    chk.non_negative("washout.k3", wo.k3)?;
    chk.positive("washout.delta", wo.delta)?;
    chk.positive("washout.s_0", wo.s_0)?;
    chk.positive("washout.theta_0_deg", wo.theta_0_deg)?;
    let l = &t.limits;
    chk.positive("limits.omega_deg_s", l.omega_deg_s)?;
    chk.positive("limits.theta_deg", l.theta_deg)?;
    if l.theta_deg >= 90.0 {
        return Err(chk.err(
            "limits.theta_deg",
            l.theta_deg.to_string(),
            "must be below 90 degrees",
        ));
    }
    chk.positive("limits.v", l.v)?;
    chk.positive("limits.a", l.a)?;
    chk.positive("limits.s", l.s)?;
    let b = &t.braking;
    chk.non_negative("braking.c_v", b.c_v)?;
    chk.non_negative("braking.c_omega", b.c_omega)?;
    chk.non_negative("braking.c_u", b.c_u)?;
    chk.non_negative("braking.t_s", b.t_s)?;
    chk.non_negative("braking.t_theta", b.t_theta)?;
    chk.positive("braking.radius", b.radius)?;
    chk.positive("braking.theta_deg", b.theta_deg)?;
    let f = &t.filter;
    chk.positive("filter.cutoff_hz", f.cutoff_hz)?;
    if f.cutoff_hz >= 0.5 / t.dt {
        return Err(chk.err(
            "filter.cutoff_hz",
            f.cutoff_hz.to_string(),
            "must be below the Nyquist frequency 0.5/dt",
        ));
    }
    if !(1..=8).contains(&f.order) {
        return Err(chk.err(
            "filter.order",
            f.order.to_string(),
            "must be between 1 and 8",
        ));
    }
    if let Some(k) = t.scaling.k {
        chk.positive("scaling.k", k)?;
    }
    chk.positive("scaling.running_floor_f", t.scaling.running_floor_f)?;
    chk.positive("scaling.running_floor_df", t.scaling.running_floor_df)?;
    chk.positive("soft_tilt_rate.w_delta", t.soft_tilt_rate.w_delta)?;
    Ok(())
}

/// The reference solver's and the generated solver's settings.
fn solvers(t: &Tuning, chk: &Check) -> Result<(), TuningError> {
    let r = &t.reference_solver;
    if !(r.eps.is_finite() && r.eps > 0.0 && r.eps < 1e-2) {
        return Err(chk.err(
            "reference_solver.eps",
            r.eps.to_string(),
            "must be in (0, 1e-2)",
        ));
    }
    if r.max_iter == 0 {
        return Err(chk.err(
            "reference_solver.max_iter",
            "0".into(),
            "must be at least 1",
        ));
    }
    let g = &t.generated_solver;
    chk.positive("generated_solver.eps_prim", g.eps_prim)?;
    chk.positive("generated_solver.eps_dual_abs", g.eps_dual_abs)?;
    chk.positive("generated_solver.eps_dual_rel", g.eps_dual_rel)?;
    if g.max_iter == 0 {
        return Err(chk.err(
            "generated_solver.max_iter",
            "0".into(),
            "must be at least 1",
        ));
    }
    if g.check_every == 0 {
        return Err(chk.err(
            "generated_solver.check_every",
            "0".into(),
            "must be at least 1",
        ));
    }
    if g.rounds == 0 {
        return Err(chk.err("generated_solver.rounds", "0".into(), "must be at least 1"));
    }
    if !(g.budget_share > 0.0 && g.budget_share <= 1.0) {
        return Err(chk.err(
            "generated_solver.budget_share",
            g.budget_share.to_string(),
            "must be in (0, 1]",
        ));
    }
    chk.positive("generated_solver.units_per_us", g.units_per_us)?;
    if !(g.alpha > 0.0 && g.alpha < 2.0) {
        return Err(chk.err(
            "generated_solver.alpha",
            g.alpha.to_string(),
            "must be in (0, 2)",
        ));
    }
    Ok(())
}

/// The classical washout's parameters, each well below Nyquist.
fn classical(t: &Tuning, chk: &Check) -> Result<(), TuningError> {
    let c = &t.classical;
    chk.positive("classical.gain", c.gain)?;
    chk.positive("classical.hp_omega", c.hp_omega)?;
    chk.positive("classical.hp_zeta", c.hp_zeta)?;
    chk.positive("classical.hp_omega_b", c.hp_omega_b)?;
    chk.positive("classical.lp_omega", c.lp_omega)?;
    chk.positive("classical.lp_zeta", c.lp_zeta)?;
    chk.positive("classical.track_omega", c.track_omega)?;
    // The filters are discretised at dt: their frequencies must lie well below Nyquist.
    for (key, w) in [
        ("classical.hp_omega", c.hp_omega),
        ("classical.hp_omega_b", c.hp_omega_b),
        ("classical.lp_omega", c.lp_omega),
        ("classical.track_omega", c.track_omega),
    ] {
        if w * t.dt > 0.5 {
            return Err(chk.err(key, w.to_string(), "must be at most 0.5/dt rad/s"));
        }
    }
    Ok(())
}
