//! The ψ step (29): `Ψ'` given `r_i = |f_z|` at the samples, within the bounds' cones, as close to
//! the reference's `g_z̄` as the energy asks.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use super::*;
use crate::conic::{Cone, ConicProblem, ConicSolver, SolveStatus, Triplets};
use crate::distortion::Bounds;

/// A quadratic term `weight · ‖rows ξ - target‖²` added to a ψ solve.
pub(crate) struct QuadraticTerm {
    pub rows: DMatrix<f64>,
    pub target: DVector<f64>,
    pub weight: f64,
}

/// The ψ step with `r_i` fixed (the form of Eq. (29)): `min λ Σ_B |Ψ' - β|² + extra(ξ)` subject
/// to `|Ψ'(p_i)| <= ρ_i = min(k r_i, Σ - r_i, r_i - σ)` at A. Feasible for any `r` with
/// `σ <= r_i <= Σ` (ξ = 0). Solved on a working set of the samples (see [`working_set`]),
/// starting from `hint` (the previous projection's active samples), which is updated. Returns ξ.
#[allow(clippy::too_many_arguments)] // the step's data, its warm start, the solver and the log
pub(crate) fn solve_psi_given_r(
    disc: &Discretization,
    r: &[f64],
    beta: &[Complex64],
    bounds: &Bounds,
    extra: Option<&QuadraticTerm>,
    hint: &mut working_set::Carried,
    solver: &dyn ConicSolver,
    records: &mut Vec<SolveRecord>,
) -> Result<DVector<f64>, SolveStatus> {
    let basis = &disc.psi_basis;
    let (na, m) = (disc.a.len(), basis.dim());
    let lambda = disc.settings.lambda;
    let lin = disc.b_linear_term(beta);
    let mut pm = &basis.p_b * (2.0 * lambda);
    let mut q: Vec<f64> = lin.iter().map(|v| -2.0 * lambda * v).collect();
    if let Some(term) = extra {
        pm += term.rows.transpose() * &term.rows * (2.0 * term.weight);
        let lin2 = term.rows.transpose() * &term.target * (2.0 * term.weight);
        for (qj, l) in q.iter_mut().zip(lin2.iter()) {
            *qj -= l;
        }
    }
    // A radius of exactly zero (r_i on a bound, where (15) put Re l) leaves the cone without
    // interior, and interior-point methods crawl or fail. The floor, a quarter of the
    // certificate's tolerance on k (`tol · max(k, 1e-3)`) times σ, moves σ_f and Σ_f by at most
    // that relative and k_f by at most that (|f_z| >= σ), within the certificate's tolerance.
    let floor = 0.25 * disc.settings.tolerance * bounds.k_scale() * bounds.sigma;
    let radius: Vec<f64> = r
        .iter()
        .map(|&ri| {
            (bounds.k * ri)
                .min(bounds.big_sigma - ri)
                .min(ri - bounds.sigma)
                .max(floor)
        })
        .collect();
    let free = unconstrained_minimiser(&pm, &q);
    let mut start = working_set::initial_set(&basis.abs_at_a(&free), &radius, &hint.active);
    working_set::adopt_restart_set(&mut start, hint.restart.as_ref().map(|(s, _)| s.as_slice()));
    let (restart, prepared) = (&mut hint.restart, &hint.prepared);
    let solved = working_set::solve_on_working_set(
        na,
        start,
        |set| {
            if set.is_empty() {
                return Ok(free.clone());
            }
            let mut p = Triplets::new(m, m);
            for j in 0..m {
                for i in 0..=j {
                    p.push(i, j, pm[(i, j)]);
                }
            }
            let mut g = Triplets::new(3 * set.len(), m);
            let mut h = vec![0.0; 3 * set.len()];
            for (k, &i) in set.iter().enumerate() {
                h[3 * k] = radius[i];
                for j in 0..m {
                    g.push(3 * k + 1, j, -basis.e_re[(i, j)]);
                }
                for j in 0..m {
                    g.push(3 * k + 2, j, -basis.e_im[(i, j)]);
                }
            }
            let prob = ConicProblem {
                p,
                q: q.clone(),
                g,
                h,
                cones: vec![Cone::SecondOrder(3); set.len()],
            };
            let sol = working_set::solve_restarted(
                "psi_socp", solver, &prob, set, restart, prepared, records,
            );
            if !sol.status.is_usable() {
                return Err(sol.status);
            }
            Ok(DVector::from_column_slice(&sol.x))
        },
        |xi, set| working_set::violations(&basis.abs_at_a(xi), &radius, set, bounds.sigma),
    )?;
    hint.active = working_set::active(&basis.abs_at_a(&solved.value), &radius, &solved.working_set);
    hint.set = solved.working_set.clone();
    Ok(solved.value)
}
