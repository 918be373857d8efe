//! A primal-dual interior-point method for the conic problems of the spaces, built around their
//! structure: `min ½xᵀPx + qᵀx  s.t.  Gx + s = h,  s ∈ K` with `K` a product of nonnegative
//! orthants, second-order cones and exponential cones; equality rows are passed to clarabel,
//! see [`Ipm::fallback`].
//!
//! Method (Vandenberghe 2010, "The CVXOPT linear and quadratic cone program solvers"):
//! Nesterov-Todd scaling `W` with `W z = W⁻¹ s = λ` (`cones`; the exponential cone by the
//! nonsymmetric primal-dual scaling of Dahl & Andersen, `exponential`), Mehrotra
//! predictor-corrector (`iteration`), and each Newton step by the normal equations
//! `(P + Gᵀ W⁻² G) dx = r` refined on the whole KKT system (`newton`). With a linear objective
//! and symmetric cones only, the primal `(x, s)` and the dual `z` step apart.
//!
//! The structure (`structure`, `normal`): in every space a few columns of G are dense (the
//! coefficients ξ of the basis, which every boundary sample sees) and the rest are local (the
//! `r_i`, `t_i` of one sample). Where each local column belongs to the rows of one sample,
//! `clusters` eliminates them per sample and the normal equations reduce to one dense product
//! `RᵀR` and one dense Cholesky on ξ (`cholesky`). Otherwise the normal matrix is a sparse local
//! block, factored by faer's supernodal Cholesky with an ordering computed once per problem,
//! and a dense Schur complement.
//!
//! Between solves: the analysis of `G` is kept in a [`Prepared`] and reused when the next
//! problem has the same sizes, cones, `P`, pattern of `G` and values on the dense columns; new
//! values on local columns are written in where the problem has sample clusters. For an
//! [`EditableProblem`] of the lineage the kept analysis was made for, only its editable entries
//! are read.
//!
//! Restarts (`restart`): a solve can start from the *restart point* of the previous solve of a
//! problem of the same shape ([`ConicSolver::solve_from`]). A restarted solve skips the default
//! initial point and its first step only centres (σ = 1); the iterate after that step, a point
//! of its own problem at the start's μ, is the next restart point, so that restart points follow
//! a drag instead of ageing. Where that iterate is still far from its own problem's feasible set,
//! the first later iterate within relative residuals of 1e-3 replaces it, down to a relative
//! gap of 1e-5. A restart whose first three steps include one shorter than 0.01 (1e-3 where it
//! starts within a relative residual of 0.02) is abandoned and retried from its point shifted
//! into the cones' interior, which is held to the 1e-3 threshold; then the default start, then
//! clarabel. Problems with exponential cones keep no restart point.
//!
//! Infeasibility without a homogeneous embedding: at each iterate, `z` with `‖Gᵀz‖ ≤ ε |hᵀz|`,
//! `hᵀz < 0` certifies primal infeasibility, and `x` with `‖Px‖, ‖Gx + s‖ ≤ ε |qᵀx|`, `qᵀx < 0`
//! dual infeasibility (unboundedness); the iterates of an infeasible-start method diverge along
//! these certificates.
//!
//! Files: `settings` (the [`Ipm`] settings), `cones`, `structure`, `normal`, `cholesky`,
//! `clusters`, `exponential`, `newton`, `iteration`, `restart`; the experiments behind the
//! constants are in docs/tuning.md.

use std::time::Instant;

use crate::conic::{
    ConicProblem, ConicSolution, ConicSolver, EditableProblem, Prepared, SolveStatus, StartPoint,
};

mod cholesky;
mod clusters;
mod cones;
mod exponential;
mod iteration;
mod newton;
mod normal;
mod restart;
mod settings;
mod structure;
#[cfg(test)]
mod tests;

pub use settings::{INTERACTIVE_TOL, Ipm};

use iteration::{Solution, iterate};
use restart::{fits, shifted};
use structure::Structure;

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm_inf(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, x| m.max(x.abs()))
}

impl ConicSolver for Ipm {
    fn vertex_lp(&self) -> bool {
        self.simplex_lp
    }

    fn solve(&self, problem: &ConicProblem) -> ConicSolution {
        self.solve_from(problem, None)
    }

    fn solve_from(&self, problem: &ConicProblem, start: Option<&StartPoint>) -> ConicSolution {
        self.solve_prepared(problem, start, &Prepared::default())
    }

    fn solve_prepared(
        &self,
        problem: &ConicProblem,
        start: Option<&StartPoint>,
        prepared: &Prepared,
    ) -> ConicSolution {
        self.solve_kept(problem, None, start, prepared)
    }

    /// A kept problem of the lineage the kept structure was last made for is read only at its
    /// editable entries.
    fn solve_editable(
        &self,
        problem: &EditableProblem,
        start: Option<&StartPoint>,
        prepared: &Prepared,
    ) -> ConicSolution {
        self.solve_kept(problem.problem(), Some(problem), start, prepared)
    }
}

impl Ipm {
    /// The structure kept in `prepared` where it applies: rewritten at the editable entries for
    /// a problem of its lineage (`editable`), else refreshed against the whole of `G`; `None`
    /// where it does not apply.
    fn kept_structure(
        &self,
        problem: &ConicProblem,
        editable: Option<&EditableProblem>,
        prepared: &Prepared,
    ) -> Option<Structure> {
        let mut st = *prepared.take()?.downcast::<Structure>().ok()?;
        if st.local_elimination != self.local_elimination {
            return None;
        }
        match editable {
            Some(e) if st.lineage == Some(e.lineage()) => st.rewrite(e),
            _ if !st.refresh(problem) => return None,
            _ => {}
        }
        Some(st)
    }

    /// A solve with the structure kept in `prepared` where it applies ([`Self::kept_structure`]),
    /// else a new one. A restart that fails is retried from its point moved into the cones'
    /// interior ([`shifted`]), then from the default start, before the fallback.
    fn solve_kept(
        &self,
        problem: &ConicProblem,
        editable: Option<&EditableProblem>,
        start: Option<&StartPoint>,
        prepared: &Prepared,
    ) -> ConicSolution {
        if !Ipm::handles(problem) {
            return self.fallback.solve(problem);
        }
        // On the crate's threads (see `parallel`).
        crate::parallel::install(|| {
            let _flush = crate::denormals::FlushDenormals::new();
            let clock = Instant::now();
            let n = problem.num_vars();
            let fail = |status, iterations| ConicSolution {
                status,
                x: vec![0.0; n],
                z: vec![],
                s: vec![],
                iterations,
                objective: f64::NAN,
                seconds: clock.elapsed().as_secs_f64(),
                backend: "ipm",
                restart: None,
                restarted: false,
            };
            let mut st = match self.kept_structure(problem, editable, prepared) {
                Some(st) => st,
                None => match Structure::new(problem, self.local_elimination) {
                    Ok(s) => s,
                    Err(_) => return fail(SolveStatus::NumericalError, 0),
                },
            };
            if let Some(e) = editable
                && st.lineage != Some(e.lineage())
            {
                st.adopt(e);
            }
            let start = start.filter(|p| fits(&st, p));
            // Iterations are counted from `first` (a failed restart's).
            let run = |start: Option<&StartPoint>, first: u32, from_shifted: bool| match iterate(
                self,
                problem,
                &st,
                start,
                from_shifted,
            ) {
                Ok(Solution {
                    status,
                    point,
                    iterations,
                    restart,
                }) => ConicSolution {
                    status,
                    objective: problem.objective(&point.x),
                    x: point.x,
                    z: point.z,
                    s: point.s,
                    iterations: first + iterations,
                    seconds: clock.elapsed().as_secs_f64(),
                    backend: "ipm",
                    restart,
                    restarted: start.is_some(),
                },
                Err(breakdown) => fail(SolveStatus::NumericalError, first + breakdown.iterations()),
            };
            let failed = |s: &ConicSolution| {
                matches!(
                    s.status,
                    SolveStatus::MaxIterations | SolveStatus::NumericalError
                )
            };
            let mut own = run(start, 0, false);
            if let Some(p) = start.filter(|_| failed(&own)) {
                own = run(Some(&shifted(&st, p)), own.iterations, true);
            }
            if start.is_some() && failed(&own) {
                own = run(None, own.iterations, false);
            }
            prepared.put(Box::new(st));
            if self.fallback_on_failure && failed(&own) {
                let mut sol = self.fallback.solve(problem);
                sol.iterations += own.iterations;
                sol.seconds = clock.elapsed().as_secs_f64();
                sol.backend = "ipm+clarabel";
                return sol;
            }
            own
        })
    }
}
