//! The tilt-rate slack δ a plan uses under the soft bound: `max(0, |ω_k| − ω_th)` over its
//! stages, read off the plan by simulating its inputs from the step's state.

use mca_codegen::{Formulation, StepInput};

/// The tilt-rate slack `plan` uses under the soft bound (0 with the bound hard).
pub fn planned_slack(form: &Formulation, input: &StepInput, plan: &[f64]) -> f64 {
    if form.soft_tilt_rate {
        tilt_rate_excess(form, input, plan)
    } else {
        0.0
    }
}

/// The largest tilt-rate excess `max(0, |ω_k| − ω_th)` of a plan: the slack δ it uses.
pub fn tilt_rate_excess(form: &Formulation, input: &StepInput, plan: &[f64]) -> f64 {
    let limit = form.tuning.limits.omega();
    let nu = mca_codegen::model::NU * form.n;
    let mut worst: f64 = 0.0;
    for (ax, x0) in input.x0.iter().enumerate() {
        let Some(u) = plan.get(ax * nu..(ax + 1) * nu) else {
            continue;
        };
        for x in mca_codegen::condense::simulate_axis(x0, u, form.tuning.dt) {
            worst = worst.max(x[4].abs() - limit);
        }
    }
    worst
}
