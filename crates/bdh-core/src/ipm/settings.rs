//! The settings of the interior-point back end: iteration cap, tolerances, cancellation, the
//! clarabel fallback and which structure to exploit.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use crate::conic::{Clarabel, Cone, ConicProblem};

/// The interior-point back end.
#[derive(Debug, Clone)]
pub struct Ipm {
    pub max_iter: u32,
    /// Absolute and relative duality gap tolerance.
    pub tol_gap: f64,
    /// Relative primal and dual residual tolerance.
    pub tol_feas: f64,
    /// Tolerance of the infeasibility certificates.
    pub tol_infeas: f64,
    /// When raised, the solve stops at the next iteration with `Cancelled`.
    pub cancel: Option<Arc<AtomicBool>>,
    /// Print residuals and step lengths of every iteration to stderr.
    pub trace: bool,
    /// Used for problems with zero cones (equality rows), which this method does not handle,
    /// and (when `fallback_on_failure`) for problems it ends without a solution or a
    /// certificate of infeasibility on (`MaxIterations`, `NumericalError`).
    pub fallback: Clarabel,
    pub fallback_on_failure: bool,
    /// Eliminate the local variables per sample cluster (`ipm::clusters`) where the problem has
    /// that structure; `false` forces the general sparse path (for comparisons).
    pub local_elimination: bool,
    /// Solve the Lψ LP (28) by the warm-started simplex of [`crate::piecewise_linear`]
    /// ([`crate::conic::ConicSolver::vertex_lp`]); this IPM is its fallback.
    pub simplex_lp: bool,
}

impl Default for Ipm {
    fn default() -> Self {
        Self {
            max_iter: 100,
            tol_gap: 1e-8,
            tol_feas: 1e-8,
            tol_infeas: 1e-8,
            cancel: None,
            trace: false,
            fallback: Clarabel::default(),
            fallback_on_failure: true,
            local_elimination: true,
            simplex_lp: true,
        }
    }
}

/// The gap (absolute or relative) and relative residual tolerance of [`Ipm::interactive`],
/// against the default 1e-8 (clarabel's): the last iterations of a solve take the gap from
/// about 1e-6 to 1e-8 and need the most refinement, while the optimum moves by less than the
/// certificate's 1e-4 tolerance resolves (docs/tuning.md).
pub const INTERACTIVE_TOL: f64 = 1e-6;

impl Ipm {
    /// These settings with the interactive tolerances ([`INTERACTIVE_TOL`], also the
    /// fallback's): the editor's projections and the drag benches.
    pub fn interactive(mut self) -> Self {
        self.tol_gap = INTERACTIVE_TOL;
        self.tol_feas = INTERACTIVE_TOL;
        self.fallback.tol_gap = INTERACTIVE_TOL;
        self.fallback.tol_feas = INTERACTIVE_TOL;
        self
    }

    /// The same settings cancelled by `flag` (for this solver and its fallback).
    pub fn with_cancel(flag: Arc<AtomicBool>) -> Self {
        Self {
            cancel: Some(flag.clone()),
            fallback: Clarabel {
                cancel: Some(flag),
                ..Default::default()
            },
            ..Default::default()
        }
    }

    /// Whether the problem's cones are all handled here (otherwise the fallback solves it).
    pub fn handles(problem: &ConicProblem) -> bool {
        problem.cones.iter().all(|c| {
            matches!(
                c,
                Cone::Nonnegative(_) | Cone::SecondOrder(_) | Cone::Exponential
            )
        })
    }
}
