//! How a solve ended, in the manner of Clarabel's `SolverStatus`: the model's own solvers (the
//! step's, the normal forces') and the Clarabel reference report alike, so tests compare them.

/// How an iterative solve ended, as Clarabel reports a `SolverStatus`: whether its convergence
/// test passed, after how many iterations, and what that test measured at the end (a relative
/// quantity, dimensionless). A closed-form solve is [`SolveStatus::Solved`] after one iteration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SolveStatus {
    /// The convergence test passed; a closed form is solved after one iteration with residual 0.
    Solved { iterations: u32, residual: f64 },
    /// The iteration limit came before the convergence test passed.
    MaxIterations { iterations: u32, residual: f64 },
    /// The solve stopped short of its test: no step made progress (a stall at rounding, a step
    /// it could not compute) or the answer fell short of a bound it must meet.
    InsufficientProgress { iterations: u32, residual: f64 },
    /// No answer: the problem was not finite, or its answer overflowed (no iterations, an
    /// infinite residual).
    NumericalError,
}

impl SolveStatus {
    /// A closed form's answer.
    pub const EXACT: SolveStatus = SolveStatus::Solved { iterations: 1, residual: 0.0 };

    /// Whether the convergence test passed.
    pub fn converged(&self) -> bool {
        matches!(self, SolveStatus::Solved { .. })
    }

    /// How many iterations the solve took (none for a numerical error).
    pub fn iterations(&self) -> u32 {
        match self {
            SolveStatus::Solved { iterations, .. }
            | SolveStatus::MaxIterations { iterations, .. }
            | SolveStatus::InsufficientProgress { iterations, .. } => *iterations,
            SolveStatus::NumericalError => 0,
        }
    }

    /// What the convergence test measured at the end (infinite for a numerical error).
    pub fn residual(&self) -> f64 {
        match self {
            SolveStatus::Solved { residual, .. }
            | SolveStatus::MaxIterations { residual, .. }
            | SolveStatus::InsufficientProgress { residual, .. } => *residual,
            SolveStatus::NumericalError => f64::INFINITY,
        }
    }
}
