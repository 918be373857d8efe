//! Projection via the logarithmic space Lψ (Section 6.2, Algorithm 3), with soft positional
//! constraints.
//!
//! 1. Evaluate `g_z`, `conj(g_z̄)` on A and B; `θ_i` by argument extraction (Algorithm 4).
//! 2. Solve the linear program (28): `min E_l` (Eq. (23), L1) s.t. `ln σ <= Re l(p_i) <= ln Σ`
//!    on A, for `l = Σ C_j l_j` on the orthonormal value basis, with the bounds pulled in by
//!    [`super::conformal_bounds`] so that step 4 has room for `Ψ'` wherever (28) rests on a
//!    bound.
//! 3. `Φ = ∫ e^{l}` with `Φ(c_1) = f_1` (the first positional constraint; without constraints,
//!    `Φ(z0) = g(z0)`).
//! 4. With `r_i = e^{Re l(p_i)}` fixed, the SOCP (29):
//!    `min Σ_B |Ψ' - conj(g_z̄)|² + λ_p2p Σ_{i>=2} |conj(f(c_i)) - conj(f_i)|²` s.t. `Ψ(c_1) = 0`,
//!    `|Ψ'| <= k r_i`, `|Ψ'| <= Σ - r_i`, `|Ψ'| <= r_i - σ` on A, λ_p2p = 1000. Since
//!    `conj(f(c_i)) = conj(Φ(c_i)) + Ψ(c_i)` and Φ is fixed, the positional term is
//!    `|Ψ(c_i) - Ψ(c_1) - conj(f_i - Φ(c_i))|²`, quadratic in ψ; `Ψ(c_1) = 0` is met by Ψ's
//!    additive constant.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use super::working_set::WarmStart;
use super::{
    Discretization, Projection, QuadraticTerm, ReferenceSamples, SolveRecord, Solved, Space,
    project_log_space, push_l1_fit, solve_psi_given_r, timed_solve,
};
use crate::argument::ArgumentExtraction;
use crate::conic::{Cone, ConicProblem, ConicSolver, SolveStatus, Triplets};
use crate::distortion::Bounds;
use crate::harmonic_map::{Antiholomorphic, LogHarmonicMap};
use crate::piecewise_linear::{Kink, PiecewiseLinear, PiecewiseLinearError};
use crate::reference::ReferenceMap;

/// λ_p2p of Eq. (29).
pub const LAMBDA_P2P: f64 = 1000.0;

/// A positional constraint on the mesh: vertex `c_i` should map to `f_i`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionalConstraint {
    pub vertex: u32,
    pub target: Complex64,
}

/// `ln |g_z|`, kept finite where `g_z` vanishes on the boundary.
pub(crate) fn log_modulus(gz: &[Complex64]) -> Vec<f64> {
    let scale = gz.iter().map(|z| z.norm()).fold(0.0, f64::max).max(1e-300);
    gz.iter()
        .map(|z| z.norm().max(1e-12 * scale).ln())
        .collect()
}

/// The LP (28) on the current samples: variables `[ξ_l, u, v]`.
pub fn log_lp(
    disc: &Discretization,
    ln_gz: &[f64],
    theta: &[f64],
    bounds: &Bounds,
) -> ConicProblem {
    let basis = disc.l_basis();
    let (na, m) = (disc.a.len(), basis.dim());
    let nv = m + 2 * na;
    let mut q = vec![0.0; nv];
    for v in &mut q[m..] {
        *v = 1.0;
    }
    let mut g = Triplets::new(6 * na, nv);
    let mut h = vec![0.0; 6 * na];
    push_l1_fit(&mut g, &mut h, 0, (0, m, m + na), basis, ln_gz, theta);
    let (lo, hi) = (bounds.sigma.ln(), bounds.big_sigma.ln());
    for i in 0..na {
        let r = 4 * na + 2 * i;
        for j in 0..m {
            g.push(r, j, basis.re[(i, j)]);
            g.push(r + 1, j, -basis.re[(i, j)]);
        }
        h[r] = hi;
        h[r + 1] = -lo;
    }
    ConicProblem {
        p: Triplets::new(nv, nv),
        q,
        g,
        h,
        cones: vec![Cone::Nonnegative(6 * na)],
    }
}

/// Labels of the kinks of (28) as a piecewise-linear problem.
const DATA: u8 = 0;
const LOWER: u8 = 1;
const UPPER: u8 = 2;

/// The LP (28) as `min Σ_A φ_i(Re l(p_i)) + |Im l(p_i) - θ_i|` with
/// `φ_i(t) = |t - a_i| + M (max(0, t - ln Σ) + max(0, ln σ - t))`: the bounds as an exact
/// penalty of weight `M` (exact once `M` exceeds their multipliers; the Lψ projection grows `M`
/// until they hold). The rows are the discretization's precomputed `l_rows`, borrowed.
pub fn log_lp_piecewise<'a>(
    disc: &'a Discretization,
    ln_gz: &[f64],
    theta: &[f64],
    bounds: &Bounds,
    penalty: f64,
) -> PiecewiseLinear<'a> {
    let na = ln_gz.len();
    let (lo, hi) = (bounds.sigma.ln(), bounds.big_sigma.ln());
    let mut kinks = Vec::with_capacity(4 * na);
    let mut start = Vec::with_capacity(2 * na + 1);
    let mut base = Vec::with_capacity(2 * na);
    let data = |at| Kink {
        at,
        jump: 2.0,
        label: DATA,
    };
    for &a in ln_gz {
        start.push(kinks.len());
        base.push(-1.0 - penalty);
        kinks.push(data(a));
        for (at, label) in [(lo, LOWER), (hi, UPPER)] {
            kinks.push(Kink {
                at,
                jump: penalty,
                label,
            });
        }
    }
    for &t in theta {
        start.push(kinks.len());
        base.push(-1.0);
        kinks.push(data(t));
    }
    start.push(kinks.len());
    PiecewiseLinear {
        g: std::borrow::Cow::Borrowed(disc.l_rows()),
        base,
        kinks,
        start,
    }
}

/// The simplex's pivots from a vertex near the interior-point method's optimum of (28): such a
/// start takes a few pivots (0-9 on the corpus); one that takes many is cycling on a degenerate
/// vertex, and the conic optimum, optimal to the solver's tolerance, is used instead
/// (docs/tuning.md).
const NEAR_OPTIMUM_PIVOTS: u32 = 500;

/// The LP (28) by the simplex of [`crate::piecewise_linear`], from the last optimal vertex in
/// `warm` when there is one, else from the vertex of the rows nearest their kinks at `near`
/// (an approximate optimum) or at the least-squares fit to the clamped data; the penalty weight
/// grows ×100 until the bounds hold (to 1e-9). Returns ξ_l and the pivots taken.
fn vertex_log_fit(
    disc: &Discretization,
    ln_gz: &[f64],
    theta: &[f64],
    bounds: &Bounds,
    warm: &mut WarmStart,
    near: Option<DVector<f64>>,
) -> Result<(Vec<f64>, u32), PiecewiseLinearError> {
    let basis = disc.l_basis();
    let na = ln_gz.len();
    let (lo, hi) = (bounds.sigma.ln(), bounds.big_sigma.ln());
    let from_optimum = warm.lp_vertex.is_none() && near.is_some();
    let start = near.unwrap_or_else(|| {
        let clamped: Vec<f64> = ln_gz.iter().map(|a| a.clamp(lo, hi)).collect();
        (basis.re.tr_mul(&DVector::from_column_slice(&clamped))
            + basis.im.tr_mul(&DVector::from_column_slice(theta)))
            / na as f64
    });
    let mut penalty = if warm.lp_penalty > 0.0 {
        warm.lp_penalty
    } else {
        1e3
    };
    let mut pivots = 0;
    loop {
        let problem = log_lp_piecewise(disc, ln_gz, theta, bounds, penalty);
        let max_pivots = if from_optimum {
            NEAR_OPTIMUM_PIVOTS
        } else {
            20 * problem.g.nrows() as u32 + 1000
        };
        let sol = problem.minimise(warm.lp_vertex.as_ref(), &start, max_pivots);
        let sol = match sol {
            Ok(sol) => sol,
            Err(e) => {
                warm.lp_vertex = None;
                return Err(e);
            }
        };
        pivots += sol.pivots;
        warm.lp_vertex = Some(sol.vertex);
        let re = &basis.re * &sol.x;
        let tol = 1e-9 * (1.0 + lo.abs().max(hi.abs()));
        if re.iter().all(|&t| t >= lo - tol && t <= hi + tol) {
            warm.lp_penalty = penalty;
            return Ok((sol.x.as_slice().to_vec(), pivots));
        }
        if penalty >= 1e9 {
            return Err(PiecewiseLinearError::PivotLimit(pivots));
        }
        penalty *= 100.0;
    }
}

/// Solves (28): by the warm-started simplex when the solver allows it (falling back to the
/// solver), else as the conic LP [`log_lp`]. Without a vertex to start from, the solver's
/// optimum of the conic LP places the simplex's first vertex (from nothing the simplex takes
/// many more pivots than the interior-point method takes time).
fn solve_log_lp(
    disc: &Discretization,
    ln_gz: &[f64],
    theta: &[f64],
    bounds: &Bounds,
    warm: &mut WarmStart,
    solver: &dyn ConicSolver,
    records: &mut Vec<SolveRecord>,
) -> Result<Vec<f64>, SolveStatus> {
    let m = disc.l_basis().dim();
    let conic = |records: &mut Vec<SolveRecord>| {
        let sol = timed_solve(
            "lpsi_lp",
            solver,
            &log_lp(disc, ln_gz, theta, bounds),
            records,
        );
        if sol.status.is_usable() {
            Ok(sol.x[..m].to_vec())
        } else {
            Err(sol.status)
        }
    };
    if solver.vertex_lp() {
        let near = match warm.lp_vertex {
            Some(_) => None,
            None => Some(conic(records)?),
        };
        let start = std::time::Instant::now();
        let fit = vertex_log_fit(
            disc,
            ln_gz,
            theta,
            bounds,
            warm,
            near.clone().map(DVector::from_vec),
        );
        let ms = start.elapsed().as_secs_f64() * 1e3;
        if let Ok((x, pivots)) = fit {
            records.push(SolveRecord {
                name: "lpsi_lp",
                status: SolveStatus::Solved,
                iterations: pivots,
                ms,
                backend: "simplex",
            });
            return Ok(x);
        }
        // The simplex failed: the conic optimum, if there is one already.
        if let Some(x) = near {
            return Ok(x);
        }
    }
    conic(records)
}

#[allow(clippy::too_many_arguments)] // one round's inputs
fn solve_once(
    disc: &Discretization,
    refs: &ReferenceSamples,
    arg: &ArgumentExtraction,
    handles: &[PositionalConstraint],
    bounds: &Bounds,
    warm: &mut WarmStart,
    solver: &dyn ConicSolver,
    records: &mut Vec<SolveRecord>,
) -> Result<Solved, SolveStatus> {
    let ln_gz = log_modulus(&refs.gz_a);
    let conformal = super::conformal_bounds(bounds);
    let xi = solve_log_lp(disc, &ln_gz, &arg.theta, &conformal, warm, solver, records)?;
    let l = disc.l_basis().coefficients(&xi);
    let (pin_vertex, pin_value) = match handles.first() {
        Some(h) => (h.vertex, h.target),
        None => (disc.tree.root, refs.g_anchor),
    };
    let l_map = LogHarmonicMap {
        cage: disc.cage.vertices().to_vec(),
        l: l.clone(),
        anti: Antiholomorphic::Psi(vec![]),
    };
    // Φ at the handles only matters with a second handle (the positional term below).
    let phi = if handles.len() > 1 {
        disc.integrate_phi(&l_map, pin_vertex, pin_value)
    } else {
        Vec::new()
    };
    let r: Vec<f64> = disc.l_at_a(&l).iter().map(|l| l.re.exp()).collect();

    // The positional term in ξ_ψ: rows of Ψ(c_i) - Ψ(c_1) and targets conj(f_i - Φ(c_i)).
    let n = disc.cage_len();
    let row_of =
        |v: u32| -> Vec<Complex64> { disc.c_vertices.row(v as usize).iter().copied().collect() };
    let c1 = row_of(pin_vertex);
    let term = (handles.len() > 1).then(|| {
        let k = handles.len() - 1;
        let mut diff = DMatrix::<Complex64>::zeros(k, n);
        let mut target = DVector::zeros(2 * k);
        for (i, hnd) in handles[1..].iter().enumerate() {
            let ci = row_of(hnd.vertex);
            for j in 0..n {
                diff[(i, j)] = ci[j] - c1[j];
            }
            let d = (hnd.target - phi[hnd.vertex as usize]).conj();
            target[i] = d.re;
            target[k + i] = d.im;
        }
        let (re, im) = super::real_rows(&diff);
        let t = &disc.psi_basis.t;
        let mut rows = DMatrix::zeros(2 * k, t.ncols());
        rows.rows_mut(0, k).copy_from(&(&re * t));
        rows.rows_mut(k, k).copy_from(&(&im * t));
        QuadraticTerm {
            rows,
            target,
            weight: LAMBDA_P2P,
        }
    });
    let xi = solve_psi_given_r(
        disc,
        &r,
        &refs.conj_gzbar_b,
        bounds,
        term.as_ref(),
        &mut warm.psi_active,
        solver,
        records,
    )?;
    let mut psi = super::to_complex(&(&disc.psi_basis.t * xi));
    Discretization::anchor_psi_at(&c1, &mut psi);
    Ok(Solved {
        map: LogHarmonicMap {
            cage: disc.cage.vertices().to_vec(),
            l,
            anti: Antiholomorphic::Psi(psi),
        },
        phi_vertex: pin_vertex,
        phi_value: pin_value,
        diagnostics: super::Diagnostics {
            zeros: arg.zeros.clone(),
            winding: Some(arg.winding),
            winding_at_samples: Some(arg.winding_at_samples),
            argument_adjusted: arg.adjusted,
            ..Default::default()
        },
    })
}

/// Algorithm 3 with the certificate and resampling rounds; `handles` are the positional
/// constraints `c_i -> f_i` (mesh vertices). `warm` as in [`super::h::project`].
pub fn project(
    disc: &mut Discretization,
    warm: &mut WarmStart,
    g: &dyn ReferenceMap,
    handles: &[PositionalConstraint],
    bounds: &Bounds,
    solver: &dyn ConicSolver,
) -> Projection {
    project_log_space(
        disc,
        warm,
        g,
        bounds,
        Space::Lpsi,
        |disc, refs, arg, imposed, warm, records| {
            solve_once(disc, refs, arg, handles, imposed, warm, solver, records)
        },
    )
    .0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conic::Clarabel;
    use crate::spaces::test_bend::bent;

    /// `E_l` of (23) at ξ_l, and the largest violation of `ln σ <= Re l <= ln Σ` on A.
    fn energy_and_violation(
        disc: &Discretization,
        xi: &[f64],
        ln_gz: &[f64],
        theta: &[f64],
        bounds: &Bounds,
    ) -> (f64, f64) {
        let basis = disc.l_basis();
        let x = DVector::from_column_slice(xi);
        let (re, im) = (&basis.re * &x, &basis.im * &x);
        let (lo, hi) = (bounds.sigma.ln(), bounds.big_sigma.ln());
        let energy = (0..re.len())
            .map(|i| (re[i] - ln_gz[i]).abs() + (im[i] - theta[i]).abs())
            .sum();
        let violation = re
            .iter()
            .map(|&t| (t - hi).max(lo - t))
            .fold(f64::MIN, f64::max);
        (energy, violation)
    }

    /// The simplex's optimum of (28) equals clarabel's, cold and warm-started after a drag, with
    /// bounds tight enough that the penalty is active on many samples.
    #[test]
    fn simplex_solves_the_lp_as_clarabel_does() {
        let bounds = Bounds {
            sigma: 0.6,
            big_sigma: 1.5,
            k: 0.5,
        };
        let mut warm = WarmStart::default();
        for degrees in [300.0, 302.0, 90.0] {
            let (disc, g) = bent(degrees);
            let refs = ReferenceSamples::new(&disc, &g);
            let ln_gz = log_modulus(&refs.gz_a);
            let theta: Vec<f64> = refs.gz_a.iter().map(|z| z.arg()).collect();
            let (xi, pivots) = vertex_log_fit(&disc, &ln_gz, &theta, &bounds, &mut warm, None)
                .expect("the simplex solves (28)");
            let lp = Clarabel::default().solve(&log_lp(&disc, &ln_gz, &theta, &bounds));
            assert_eq!(lp.status, SolveStatus::Solved);
            let m = disc.l_basis().dim();
            let (ours, violation) = energy_and_violation(&disc, &xi, &ln_gz, &theta, &bounds);
            let (theirs, _) = energy_and_violation(&disc, &lp.x[..m], &ln_gz, &theta, &bounds);
            assert!(
                violation < 1e-9,
                "{degrees}°: bounds violated by {violation}"
            );
            assert!(
                (ours - theirs).abs() <= 1e-6 * theirs,
                "{degrees}°: E_l {ours} vs clarabel {theirs} ({pivots} pivots)"
            );
        }
    }
}
