//! The fallback of a solver that has none of its own (the Clarabel reference), by the
//! runtime's policy: the last solved plan, shifted by one sample per step since (zero jerk
//! once it is used up), and every command limited to the next state's limits by the
//! runtime's safe command, which is exact one sample ahead.

use mca_codegen::{Algorithm, Formulation, Tuning};
use mca_runtime::problem::Problem;
use mca_runtime::solver::safe_command;

/// The hard limits of `tuning` as the runtime's safe command reads them: the rows of a
/// problem, which do not depend on the horizon (a horizon of 2 is built).
pub fn limits_problem(tuning: &Tuning) -> Option<Problem<'static, f64>> {
    let form = Formulation::new(tuning, Algorithm::FrequencySplitting, 2);
    crate::online::hand_built(&form)
}

/// The last solved plan, the samples since, and the limits every command is held to.
#[derive(Clone, Debug)]
pub struct HeldPlan {
    plan: Vec<f64>,
    age: usize,
    limits: Option<Problem<'static, f64>>,
}

impl HeldPlan {
    /// No plan yet (zero jerk until the first step solves), with the limits of `form`.
    pub fn new(form: &Formulation) -> Self {
        Self {
            plan: vec![0.0; form.n_inputs()],
            age: 0,
            limits: limits_problem(&form.tuning),
        }
    }

    /// The command of a step from `x0` that returned `solved` (its plan, if it solved):
    /// that plan's first move, else the held plan's move one sample later; limited to the
    /// next state's limits (the tilt rate not among them with `soft`). Also whether every
    /// limit could be met.
    pub fn command(
        &mut self,
        form: &Formulation,
        x0: &[[f64; 6]; 2],
        solved: Option<&[f64]>,
        soft: bool,
    ) -> ([[f64; 2]; 2], bool) {
        let u = match solved {
            Some(plan) => {
                self.plan.clear();
                self.plan.extend_from_slice(plan);
                self.age = 0;
                form.first_move(&self.plan)
            }
            None => {
                self.age += 1;
                form.move_at(&self.plan, self.age)
            }
        };
        match &self.limits {
            Some(p) => safe_command::limit(p, x0, u, soft),
            None => (u, true),
        }
    }

    /// Forgets the plan: zero jerk until a step solves.
    pub fn forget(&mut self) {
        self.plan.iter_mut().for_each(|v| *v = 0.0);
        self.age = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mca_codegen::condense::simulate_axis;

    fn form() -> Formulation {
        Formulation::new(&Tuning::default(), Algorithm::FrequencySplitting, 10)
    }

    #[test]
    fn an_unsolved_step_applies_the_held_plan_one_sample_on() {
        let form = form();
        let mut held = HeldPlan::new(&form);
        // Small jerks from rest stay far inside every limit, so the limiter leaves them.
        let plan: Vec<f64> = (0..form.n_inputs())
            .map(|i| 1e-3 * (i as f64 + 1.0))
            .collect();
        let rest = [[0.0; 6]; 2];
        let (first, ok) = held.command(&form, &rest, Some(&plan), false);
        assert!(ok);
        assert_eq!(first, form.first_move(&plan));
        for age in 1..=2 {
            let (u, ok) = held.command(&form, &rest, None, false);
            assert!(ok);
            assert_eq!(u, form.move_at(&plan, age), "age {age}");
        }
        held.forget();
        assert_eq!(held.command(&form, &rest, None, false).0, [[0.0; 2]; 2]);
    }

    #[test]
    fn every_command_is_limited_to_the_next_state_limits() {
        let form = form();
        let t = &form.tuning;
        let mut held = HeldPlan::new(&form);
        // At the tilt-rate threshold and accelerating outward: zero jerk would cross it.
        let mut x0 = [[0.0; 6]; 2];
        x0[0][4] = t.limits.omega();
        x0[0][5] = 0.05;
        let zero = vec![0.0; form.n_inputs()];
        let (u, ok) = held.command(&form, &x0, Some(&zero), false);
        assert!(ok);
        assert!(u[0][1] < -1.0, "the tilt jerk brakes the tilt rate: {u:?}");
        let next = simulate_axis(&x0[0], &u[0], t.dt)[0];
        assert!(next[4] <= t.limits.omega() * (1.0 + 1e-12), "{next:?}");
        let crossed = simulate_axis(&x0[0], &[0.0, 0.0], t.dt)[0];
        assert!(crossed[4] > t.limits.omega());
        // With the bound soft the threshold is no limit, and the plan's move goes out as it is.
        let (u, ok) = held.command(&form, &x0, Some(&zero), true);
        assert!(ok);
        assert_eq!(u, [[0.0; 2]; 2]);
    }
}
