//! Projection via the convex space H (Section 5, Algorithm 1).
//!
//! 1. Evaluate `|g_z|` on A and `conj(g_z̄)` on B.
//! 2. Solve the SOCP (13) with the energy (14):
//!    `min Σ_A (r_i - |g_z(p_i)|)² + λ_H Σ_B |Ψ'(p_i) - conj(g_z̄(p_i))|²`
//!    s.t. `Ψ(z0) = 0` and, at every `p_i ∈ A`, `|Ψ'(p_i)| <= k r_i`, `|Ψ'(p_i)| <= Σ - r_i`,
//!    `|Ψ'(p_i)| <= r_i - σ`. Posed on the reduced basis `x = Tξ` (see [`super`]) with one
//!    auxiliary `t_i >= |Ψ'(p_i)|` per sample: a 3-dimensional second-order cone on the dense rows
//!    and three sparse linear rows `t_i <= k r_i`, `t_i <= Σ - r_i`, `t_i <= r_i - σ`. The B term is
//!    compressed exactly into `ξᵀ P_B ξ - 2 linᵀ ξ`. `Ψ(z0) = 0` is met by the additive constant
//!    of Ψ, invisible to `Ψ'`.
//! 3. Solve (15) for `l = Σ C_j l_j` with `Im l(z0) = Arg g_z(z0)`, keeping
//!    `ln σ <= Re l <= ln Σ` on A (pulled in by [`super::conformal_bounds`], so that step 4's
//!    cones keep an interior).
//! 4. (15) only fits `ln r`: `e^{Re l}` differs from `r`, and with the ψ of step 2 the returned
//!    map could break the bounds at the very samples where (13) imposed them. So ψ is solved
//!    again with `r_i = e^{Re l(p_i)}` fixed (an SOCP of the form of (29)); the bounds then hold
//!    for the returned map at A by construction.
//! 5. `Φ = ∫ e^{l}` along the spanning tree from `Φ(z0) = g(z0)`; `f = Φ + conj(Ψ)`.
//!
//! The certificate then checks the result between the samples; violated dense samples are added
//! to A and the problem solved again, a bounded number of rounds.

use nalgebra::DVector;

use super::working_set::{self, WarmStart};
use super::{
    Discretization, Projection, ReferenceSamples, SolveRecord, Solved, Space, fit_log,
    solve_psi_given_r,
};
use crate::conic::{Cone, ConicProblem, ConicSolver, SolveStatus, Triplets};
use crate::distortion::Bounds;
use crate::harmonic_map::{Antiholomorphic, LogHarmonicMap};
use crate::reference::ReferenceMap;

/// The SOCP (13) on the current samples. Variables `[ξ (m), r (|A|), t (|A|)]`.
pub fn socp_problem(
    disc: &Discretization,
    refs: &ReferenceSamples,
    bounds: &Bounds,
) -> ConicProblem {
    let all: Vec<usize> = (0..disc.a.len()).collect();
    socp_problem_on(disc, refs, bounds, &all)
}

/// The SOCP (13) with the bounds imposed at the samples `set` of A (sorted). Variables
/// `[ξ (m), r (|set|), t (|set|)]`; at the other samples `r_i = |g_z(p_i)|` (their term of the
/// energy is then zero) and `Ψ'` is only fitted.
fn socp_problem_on(
    disc: &Discretization,
    refs: &ReferenceSamples,
    bounds: &Bounds,
    set: &[usize],
) -> ConicProblem {
    let basis = &disc.psi_basis;
    let (na, m) = (set.len(), basis.dim());
    let lambda = disc.settings.lambda;
    let nv = m + 2 * na;
    let (r0, t0) = (m, m + na);
    let lin = disc.b_linear_term(&refs.conj_gzbar_b);
    let mut p = Triplets::new(nv, nv);
    let mut q = vec![0.0; nv];
    for j in 0..m {
        for i in 0..=j {
            p.push(i, j, 2.0 * lambda * basis.p_b[(i, j)]);
        }
        q[j] = -2.0 * lambda * lin[j];
    }
    for (k, &i) in set.iter().enumerate() {
        p.push(r0 + k, r0 + k, 2.0);
        q[r0 + k] = -2.0 * refs.gz_a[i].norm();
    }
    let mut g = Triplets::new(6 * na, nv);
    let mut h = vec![0.0; 6 * na];
    for (k, &i) in set.iter().enumerate() {
        // t_i - k r_i <= 0, t_i + r_i <= Σ, t_i - r_i <= -σ.
        g.push(3 * k, r0 + k, -bounds.k);
        g.push(3 * k, t0 + k, 1.0);
        g.push(3 * k + 1, r0 + k, 1.0);
        g.push(3 * k + 1, t0 + k, 1.0);
        h[3 * k + 1] = bounds.big_sigma;
        g.push(3 * k + 2, r0 + k, -1.0);
        g.push(3 * k + 2, t0 + k, 1.0);
        h[3 * k + 2] = -bounds.sigma;
        // (t_i, Re Ψ'(p_i), Im Ψ'(p_i)) in the second-order cone.
        let base = 3 * na + 3 * k;
        g.push(base, t0 + k, -1.0);
        for j in 0..m {
            g.push(base + 1, j, -basis.e_re[(i, j)]);
        }
        for j in 0..m {
            g.push(base + 2, j, -basis.e_im[(i, j)]);
        }
    }
    let mut cones = vec![Cone::Nonnegative(3 * na)];
    cones.extend(std::iter::repeat_n(Cone::SecondOrder(3), na));
    ConicProblem { p, q, g, h, cones }
}

/// `min(k r, Σ - r, r - σ)`: the largest `|Ψ'|` the bounds of (13) allow with `|Φ'| = r`.
fn radius(bounds: &Bounds, r: f64) -> f64 {
    (bounds.k * r)
        .min(bounds.big_sigma - r)
        .min(r - bounds.sigma)
}

/// The SOCP (13) on a working set of A (see [`super::working_set`]), starting from `hint`,
/// which is updated. Returns ξ and `r` at every sample of A.
fn solve_socp(
    disc: &Discretization,
    refs: &ReferenceSamples,
    bounds: &Bounds,
    hint: &mut working_set::Carried,
    solver: &dyn ConicSolver,
    records: &mut Vec<SolveRecord>,
) -> Result<(DVector<f64>, Vec<f64>), SolveStatus> {
    let basis = &disc.psi_basis;
    let m = basis.dim();
    let gz_abs: Vec<f64> = refs.gz_a.iter().map(|z| z.norm()).collect();
    // Outside the set r_i = |g_z(p_i)|, so the radius there is fixed.
    let outside_radius: Vec<f64> = gz_abs.iter().map(|&r| radius(bounds, r)).collect();
    let lin = disc.b_linear_term(&refs.conj_gzbar_b);
    let pm = &basis.p_b * (2.0 * disc.settings.lambda);
    let q: Vec<f64> = lin
        .iter()
        .map(|v| -2.0 * disc.settings.lambda * v)
        .collect();
    let free = super::unconstrained_minimiser(&pm, &q);
    let mut start = working_set::initial_set(&basis.abs_at_a(&free), &outside_radius, &hint.active);
    working_set::adopt_restart_set(&mut start, hint.restart.as_ref().map(|(s, _)| s.as_slice()));
    let (restart, prepared) = (&mut hint.restart, &hint.prepared);
    let solved = working_set::solve_on_working_set(
        disc.a.len(),
        start,
        |set| {
            if set.is_empty() {
                return Ok((free.clone(), gz_abs.clone()));
            }
            let sol = working_set::solve_restarted(
                "h_socp",
                solver,
                &socp_problem_on(disc, refs, bounds, set),
                set,
                restart,
                prepared,
                records,
            );
            if !sol.status.is_usable() {
                return Err(sol.status);
            }
            let mut r = gz_abs.clone();
            for (k, &i) in set.iter().enumerate() {
                r[i] = sol.x[m + k];
            }
            Ok((DVector::from_column_slice(&sol.x[..m]), r))
        },
        |(xi, _), set| {
            working_set::violations(&basis.abs_at_a(xi), &outside_radius, set, bounds.sigma)
        },
    )?;
    let (xi, r) = solved.value;
    let radii: Vec<f64> = r.iter().map(|&ri| radius(bounds, ri)).collect();
    hint.active = working_set::active(&basis.abs_at_a(&xi), &radii, &solved.working_set);
    hint.set = solved.working_set.clone();
    Ok((xi, r))
}

/// Steps 2-4 on the current samples: the map, or the status of the solve that failed.
fn solve_once(
    disc: &Discretization,
    refs: &ReferenceSamples,
    bounds: &Bounds,
    warm: &mut WarmStart,
    solver: &dyn ConicSolver,
    records: &mut Vec<SolveRecord>,
) -> Result<Solved, SolveStatus> {
    let (_, r) = solve_socp(disc, refs, bounds, &mut warm.h_active, solver, records)?;
    let ln_r: Vec<f64> = r
        .iter()
        .map(|&r| r.max(bounds.sigma * (1.0 - 1e-9)).ln())
        .collect();
    let theta = refs.gz_anchor.arg();
    let l = fit_log(
        disc,
        &ln_r,
        theta,
        &super::conformal_bounds(bounds),
        &mut warm.log_fit,
        solver,
        records,
    )?;
    let r_fixed: Vec<f64> = disc.l_at_a(&l).iter().map(|l| l.re.exp()).collect();
    let xi = solve_psi_given_r(
        disc,
        &r_fixed,
        &refs.conj_gzbar_b,
        bounds,
        None,
        &mut warm.psi_active,
        solver,
        records,
    )?;
    Ok(Solved {
        map: LogHarmonicMap {
            cage: disc.cage.vertices().to_vec(),
            l,
            anti: Antiholomorphic::Psi(disc.psi_from(&xi)),
        },
        phi_vertex: disc.tree.root,
        phi_value: refs.g_anchor,
        diagnostics: Default::default(),
    })
}

/// Algorithm 1 with the certificate and resampling rounds, starting from what `warm` carries
/// (a drag's last projection) and leaving there what the next may start from. `disc` keeps the
/// samples added to A.
pub fn project(
    disc: &mut Discretization,
    warm: &mut WarmStart,
    g: &dyn ReferenceMap,
    bounds: &Bounds,
    solver: &dyn ConicSolver,
) -> Projection {
    super::project_with_resampling(
        disc,
        warm,
        g,
        bounds,
        Space::H,
        |disc, refs, imposed, warm, records| solve_once(disc, refs, imposed, warm, solver, records),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conic::Clarabel;
    use crate::ipm::Ipm;
    use crate::spaces::test_bend::bent;

    const BOUNDS: Bounds = Bounds {
        sigma: 0.2,
        big_sigma: 5.0,
        k: 0.7,
    };

    #[test]
    fn the_working_set_solution_is_the_optimum_of_the_whole_socp() {
        let solvers: [&dyn ConicSolver; 2] = [&Ipm::default(), &Clarabel::default()];
        for solver in solvers {
            for degrees in [60.0, 200.0, 330.0] {
                let (disc, g) = bent(degrees);
                let refs = ReferenceSamples::new(&disc, &g);
                let full = socp_problem(&disc, &refs, &BOUNDS);
                let whole = solver.solve(&full);
                assert!(whole.status.is_usable());
                let mut hint = working_set::Carried::default();
                let mut records = Vec::new();
                for pass in 0..2 {
                    let (xi, r) =
                        solve_socp(&disc, &refs, &BOUNDS, &mut hint, solver, &mut records).unwrap();
                    // The full problem's variables: t_i = |Ψ'(p_i)| is feasible where the
                    // constraints hold.
                    let t = disc.psi_basis.abs_at_a(&xi);
                    let x: Vec<f64> = xi.iter().chain(&r).chain(&t).copied().collect();
                    let rel = (full.objective(&x) - whole.objective).abs()
                        / whole.objective.abs().max(1.0);
                    assert!(rel < 1e-6, "{degrees}° pass {pass}: {rel:e}");
                    let mut s = full.h.clone();
                    for &(i, j, v) in &full.g.entries {
                        s[i] -= v * x[j];
                    }
                    let z = vec![0.0; s.len()];
                    let violation = full.kkt_residuals(&x, &s, &z).cone;
                    assert!(violation < 1e-7, "{degrees}° pass {pass}: {violation:e}");
                }
                // A mild bend needs no conic solve at all.
                if degrees == 60.0 {
                    assert!(records.is_empty(), "{records:?}");
                }
            }
        }
    }

    #[test]
    fn the_psi_step_on_a_working_set_matches_the_whole_step() {
        for degrees in [200.0, 330.0] {
            let (disc, g) = bent(degrees);
            let refs = ReferenceSamples::new(&disc, &g);
            let r: Vec<f64> = refs
                .gz_a
                .iter()
                .map(|z| z.norm().clamp(BOUNDS.sigma, BOUNDS.big_sigma))
                .collect();
            let solver = Ipm::default();
            let mut records = Vec::new();
            let mut all = working_set::Carried {
                active: (0..disc.a.len()).collect(),
                ..Default::default()
            };
            let whole = solve_psi_given_r(
                &disc,
                &r,
                &refs.conj_gzbar_b,
                &BOUNDS,
                None,
                &mut all,
                &solver,
                &mut records,
            )
            .unwrap();
            let whole_solves = records.len();
            let mut hint = working_set::Carried::default();
            let ws = solve_psi_given_r(
                &disc,
                &r,
                &refs.conj_gzbar_b,
                &BOUNDS,
                None,
                &mut hint,
                &solver,
                &mut records,
            )
            .unwrap();
            // Objective λ(ξᵀP_Bξ - 2 linᵀξ) agrees; the bounds hold at every sample.
            let lin = disc.b_linear_term(&refs.conj_gzbar_b);
            let obj = |xi: &DVector<f64>| {
                (xi.transpose() * &disc.psi_basis.p_b * xi)[0] - 2.0 * lin.dot(xi)
            };
            let rel = (obj(&ws) - obj(&whole)).abs() / obj(&whole).abs().max(1.0);
            assert!(rel < 1e-6, "{degrees}°: {rel:e}");
            let abs = disc.psi_basis.abs_at_a(&ws);
            for (i, &a) in abs.iter().enumerate() {
                let rad = radius(&BOUNDS, r[i]).max(1e-6 * BOUNDS.sigma);
                assert!(a <= rad + 1e-7, "{degrees}° sample {i}: {a} > {rad}");
            }
            assert_eq!(whole_solves, 1);
            assert!(
                !hint.active.is_empty(),
                "{degrees}°: the active samples are kept"
            );
        }
    }
}
