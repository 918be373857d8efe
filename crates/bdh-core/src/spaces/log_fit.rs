//! The bounded log fit (15) of H: `Re l` fitted to `ln |g_z|` within the conformal bounds.

use nalgebra::DVector;
use num_complex::Complex64;

use super::*;
use crate::conic::{Cone, ConicProblem, ConicSolver, SolveStatus, Triplets};
use crate::distortion::Bounds;

/// Eq. (15), with the bounds kept: `min Σ_A (Re l(p_i) - ln r_i)²` subject to
/// `ln σ <= Re l(p_i) <= ln Σ` (so that `r_i = e^{Re l(p_i)}` admits the constraints of the
/// ψ step) and `Im l(z0) = θ`. Without active bounds this is (15) exactly, solved in closed form
/// on the orthonormal basis; otherwise a small QP, from the restart point and with the analysis
/// its last solve left in `carried` (a drag changes only its linear term).
pub(crate) fn fit_log(
    disc: &Discretization,
    ln_r: &[f64],
    theta: f64,
    bounds: &Bounds,
    carried: &mut working_set::Carried,
    solver: &dyn ConicSolver,
    records: &mut Vec<SolveRecord>,
) -> Result<Vec<Complex64>, SolveStatus> {
    let u = &disc.log_basis().u;
    let rho = DVector::from_column_slice(ln_r);
    let mut xi = u.tr_mul(&rho);
    let (lo, hi) = (bounds.sigma.ln(), bounds.big_sigma.ln());
    let fitted = u * &xi;
    if fitted.iter().any(|&v| v < lo || v > hi) {
        let (m, k) = u.shape();
        let mut p = Triplets::new(k, k);
        for j in 0..k {
            p.push(j, j, 2.0);
        }
        let q: Vec<f64> = (-2.0 * &xi).iter().copied().collect();
        let mut g = Triplets::new(2 * m, k);
        let mut h = Vec::with_capacity(2 * m);
        for i in 0..m {
            for j in 0..k {
                g.push(2 * i, j, -u[(i, j)]);
                g.push(2 * i + 1, j, u[(i, j)]);
            }
            h.push(-lo);
            h.push(hi);
        }
        let prob = ConicProblem {
            p,
            q,
            g,
            h,
            cones: vec![Cone::Nonnegative(2 * m)],
        };
        let all: Vec<usize> = (0..m).collect();
        let sol = working_set::solve_restarted(
            "log_fit",
            solver,
            &prob,
            &all,
            &mut carried.restart,
            &carried.prepared,
            records,
        );
        if !sol.status.is_usable() {
            return Err(sol.status);
        }
        xi = DVector::from_column_slice(&sol.x);
    }
    let mut l = to_complex(&(&disc.log_basis().w * xi));
    disc.anchor_l(&mut l, theta);
    Ok(l)
}
