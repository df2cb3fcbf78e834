//! The reference path: every step's problem solved exactly by Clarabel, an interior-point
//! solver for cone programs, with the displacement disc as a true second-order cone; and
//! [`ClarabelReference`], the reference as a [`StepSolver`].

use super::held_plan::HeldPlan;
use super::{SolverStep, StepSolver};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use mca_codegen::tuning::ReferenceSolver as Settings;
use mca_codegen::{ConeQp, Formulation, StepInput};
use mca_runtime::StepStatus;

/// A solved QP.
#[derive(Clone, Debug, PartialEq)]
pub struct QpSolution {
    /// The solution (all variables of the form solved).
    pub z: Vec<f64>,
    /// How the solve ended.
    pub status: StepStatus,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Objective value, the QP's constant included.
    pub objective: f64,
}

pub use mca_codegen::qp::INFINITE_BOUND;

/// Solves `qp` with Clarabel.
pub fn solve_qp(qp: &ConeQp, settings: &Settings) -> QpSolution {
    let n = qp.n;
    if !qp.is_well_formed() {
        // Clarabel panics on out-of-range indices; a malformed problem is numerical trouble.
        return QpSolution {
            z: vec![0.0; n],
            status: StepStatus::NumericalTrouble,
            iterations: 0,
            objective: f64::NAN,
        };
    }
    let (mut ri, mut ci, mut vi) = (vec![], vec![], vec![]);
    for &(i, j, v) in &qp.p_upper {
        // Clarabel reads the upper triangle only.
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        ri.push(i);
        ci.push(j);
        vi.push(v);
    }
    let p = CscMatrix::new_from_triplets(n, n, ri, ci, vi);

    // Rows: A z + s = b, s in the cone.
    let (mut ar, mut ac, mut av, mut b) = (vec![], vec![], vec![], vec![]);
    let mut row = 0;
    let mut push_row = |coeffs: &[(usize, f64)], sign: f64, rhs: f64, b: &mut Vec<f64>| {
        for &(j, c) in coeffs {
            ar.push(row);
            ac.push(j);
            av.push(sign * c);
        }
        b.push(rhs);
        row += 1;
    };
    for (r, e) in &qp.eq {
        push_row(r, 1.0, *e, &mut b);
    }
    let mut n_ineq = 0;
    for bx in &qp.boxes {
        if bx.hi < INFINITE_BOUND {
            push_row(&bx.row, 1.0, bx.hi, &mut b);
            n_ineq += 1;
        }
        if bx.lo > -INFINITE_BOUND {
            push_row(&bx.row, -1.0, -bx.lo, &mut b);
            n_ineq += 1;
        }
    }
    for d in &qp.discs {
        // s = (r, g₀z + h₀, g₁z + h₁) ∈ SOC: A rows are (0, −g₀, −g₁), b = (r, h₀, h₁).
        push_row(&[], 1.0, d.radius, &mut b);
        push_row(&d.rows[0], -1.0, d.offset[0], &mut b);
        push_row(&d.rows[1], -1.0, d.offset[1], &mut b);
    }
    let m = b.len();
    let a = CscMatrix::new_from_triplets(m, n, ar, ac, av);
    let mut cones = vec![SupportedConeT::ZeroConeT(qp.eq.len())];
    if n_ineq > 0 {
        cones.push(SupportedConeT::NonnegativeConeT(n_ineq));
    }
    cones.extend(qp.discs.iter().map(|_| SupportedConeT::SecondOrderConeT(3)));
    cones.retain(|c| !matches!(c, SupportedConeT::ZeroConeT(0)));

    let cs = DefaultSettings {
        verbose: false,
        max_iter: settings.max_iter,
        tol_gap_abs: settings.eps,
        tol_gap_rel: settings.eps,
        tol_feas: settings.eps,
        ..DefaultSettings::default()
    };
    let mut solver = match DefaultSolver::new(&p, &qp.q, &a, &b, &cones, cs) {
        Ok(s) => s,
        Err(_) => {
            return QpSolution {
                z: vec![0.0; n],
                status: StepStatus::NumericalTrouble,
                iterations: 0,
                objective: f64::NAN,
            }
        }
    };
    solver.solve();
    let sol = &solver.solution;
    let status = match sol.status {
        SolverStatus::Solved => StepStatus::Solved,
        SolverStatus::AlmostSolved => StepStatus::SolvedInaccurate,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            StepStatus::Infeasible
        }
        SolverStatus::MaxIterations | SolverStatus::MaxTime => StepStatus::IterationCap,
        _ => StepStatus::NumericalTrouble,
    };
    QpSolution {
        objective: qp.objective(&sol.x),
        z: sol.x.clone(),
        status,
        iterations: sol.iterations,
    }
}

/// One MPC step's result on the reference path.
#[derive(Clone, Debug, PartialEq)]
pub struct StepSolution {
    /// The inputs of both axes over the horizon (the condensed variables).
    pub inputs: Vec<f64>,
    /// How the step ended.
    pub status: StepStatus,
    /// Interior-point iterations (both solves, when the step was relaxed).
    pub iterations: u32,
    /// Objective value.
    pub objective: f64,
    /// Largest tilt-rate slack δ used, rad/s (0 when the bound is hard or not needed).
    pub max_slack: f64,
}

fn solve_form(form: &Formulation, input: &StepInput, settings: &Settings) -> (QpSolution, f64) {
    let qp = if settings.sparse {
        form.sparse(input)
    } else {
        form.condensed(input)
    };
    let sol = solve_qp(&qp, settings);
    let slack = form.max_slack(&sol.z, settings.sparse);
    (sol, slack)
}

/// Solves one MPC step on the reference path.
///
/// If the problem with a hard tilt-rate bound is infeasible from the measured state (a plant
/// other than the MPC's model can put it there), the step is solved again with the bound soft
/// and reports [`StepStatus::Relaxed`].
pub fn solve_step(form: &Formulation, input: &StepInput, settings: &Settings) -> StepSolution {
    let (mut sol, mut slack) = solve_form(form, input, settings);
    let mut iterations = sol.iterations;
    if sol.status == StepStatus::Infeasible && !form.soft_tilt_rate {
        let soft = form.clone().with_soft_tilt_rate(true);
        let (relaxed, s) = solve_form(&soft, input, settings);
        iterations += relaxed.iterations;
        if relaxed.status.is_solved() {
            sol = QpSolution {
                status: StepStatus::Relaxed,
                ..relaxed
            };
            slack = s;
        }
    }
    sol.z.truncate(form.n_inputs());
    StepSolution {
        inputs: sol.z,
        status: sol.status,
        iterations,
        objective: sol.objective,
        max_slack: slack,
    }
}

/// The Clarabel reference as a [`StepSolver`]: every step solved by [`solve_step`], its
/// fallback the [`HeldPlan`]; with its last solution.
pub struct ClarabelReference {
    form: Formulation,
    settings: Settings,
    held: HeldPlan,
    /// The last step's solution (its inputs), solved or not.
    last: Vec<f64>,
    /// The tilt-rate slack δ of the last solution, rad/s.
    last_slack: f64,
}

impl ClarabelReference {
    /// The reference for `form` with Clarabel's `settings`.
    pub fn new(form: Formulation, settings: Settings) -> Self {
        Self {
            held: HeldPlan::new(&form),
            last: vec![0.0; form.n_inputs()],
            last_slack: 0.0,
            form,
            settings,
        }
    }
}

impl StepSolver for ClarabelReference {
    fn step_repeated(&mut self, input: &StepInput, repeats: usize) -> SolverStep {
        let (sol, best) =
            super::timing::least_time(repeats, || solve_step(&self.form, input, &self.settings));
        // A relaxed step solved with the tilt-rate bound soft: its command is limited so too.
        let soft = self.form.soft_tilt_rate || sol.status == StepStatus::Relaxed;
        let solved = sol.status.is_solved().then_some(sol.inputs.as_slice());
        let (command, feasible) = self.held.command(&self.form, &input.x0, solved, soft);
        self.last = sol.inputs;
        self.last_slack = sol.max_slack;
        SolverStep {
            command,
            status: if feasible {
                sol.status
            } else {
                StepStatus::Infeasible
            },
            iterations: sol.iterations,
            stats: None,
            solve_time_us: best,
        }
    }

    fn plan(&self) -> &[f64] {
        &self.last
    }

    fn planned_slack(&self, _form: &Formulation, _input: &StepInput) -> f64 {
        self.last_slack
    }

    fn reset(&mut self) {
        self.held.forget();
    }
}
