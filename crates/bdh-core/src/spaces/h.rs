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
//!    `ln σ <= Re l <= ln Σ` on A.
//! 4. (15) only fits `ln r`: `e^{Re l}` differs from `r`, and with the ψ of step 2 the returned
//!    map could break the bounds at the very samples where (13) imposed them. So ψ is solved
//!    again with `r_i = e^{Re l(p_i)}` fixed (an SOCP of the form of (29)); the bounds then hold
//!    for the returned map at A by construction.
//! 5. `Φ = ∫ e^{l}` along the spanning tree from `Φ(z0) = g(z0)`; `f = Φ + conj(Ψ)`.
//!
//! The certificate then checks the result between the samples; violated dense samples are added
//! to A and the problem solved again, a bounded number of rounds.

use std::time::Instant;

use num_complex::Complex64;

use super::{
    Discretization, Projection, ReferenceSamples, SolveRecord, Solved, Space, Timings, fit_log,
    solve_psi_given_r, timed_solve, worse,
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
    let basis = &disc.psi_basis;
    let (na, m) = (disc.a.len(), basis.dim());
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
    for i in 0..na {
        p.push(r0 + i, r0 + i, 2.0);
        q[r0 + i] = -2.0 * refs.gz_a[i].norm();
    }
    let mut g = Triplets::new(6 * na, nv);
    let mut h = vec![0.0; 6 * na];
    for i in 0..na {
        // t_i - k r_i <= 0, t_i + r_i <= Σ, t_i - r_i <= -σ.
        g.push(3 * i, t0 + i, 1.0);
        g.push(3 * i, r0 + i, -bounds.k);
        g.push(3 * i + 1, t0 + i, 1.0);
        g.push(3 * i + 1, r0 + i, 1.0);
        h[3 * i + 1] = bounds.big_sigma;
        g.push(3 * i + 2, t0 + i, 1.0);
        g.push(3 * i + 2, r0 + i, -1.0);
        h[3 * i + 2] = -bounds.sigma;
        // (t_i, Re Ψ'(p_i), Im Ψ'(p_i)) in the second-order cone.
        let base = 3 * na + 3 * i;
        g.push(base, t0 + i, -1.0);
        for j in 0..m {
            g.push(base + 1, j, -basis.e_re[(i, j)]);
            g.push(base + 2, j, -basis.e_im[(i, j)]);
        }
    }
    let mut cones = vec![Cone::Nonnegative(3 * na)];
    cones.extend(std::iter::repeat_n(Cone::SecondOrder(3), na));
    ConicProblem { p, q, g, h, cones }
}

/// Steps 2-4 on the current samples: the map, or the status of the solve that failed.
fn solve_once(
    disc: &Discretization,
    refs: &ReferenceSamples,
    bounds: &Bounds,
    solver: &dyn ConicSolver,
    records: &mut Vec<SolveRecord>,
) -> Result<Solved, SolveStatus> {
    let (na, m) = (disc.a.len(), disc.psi_basis.dim());
    let sol = timed_solve("h_socp", solver, &socp_problem(disc, refs, bounds), records);
    if !sol.status.is_usable() {
        return Err(sol.status);
    }
    let ln_r: Vec<f64> = sol.x[m..m + na]
        .iter()
        .map(|&r| r.max(bounds.sigma * (1.0 - 1e-9)).ln())
        .collect();
    let theta = refs.gz_anchor.arg();
    let l = fit_log(disc, &ln_r, theta, bounds, solver, records)?;
    let r_fixed: Vec<f64> = disc.l_at_a(&l).iter().map(|l| l.re.exp()).collect();
    let xi = solve_psi_given_r(
        disc,
        &r_fixed,
        &refs.conj_gzbar_b,
        bounds,
        None,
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

/// A projected map with its deformed mesh (`Φ(vertex) = value`) and certificate.
pub(crate) fn finish(
    disc: &Discretization,
    map: LogHarmonicMap,
    vertex: u32,
    value: Complex64,
    bounds: &Bounds,
    timings: &mut Timings,
) -> super::ProjectedMap {
    let t = Instant::now();
    let vertices = disc.integrate(&map, vertex, value);
    timings.integrate += t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    let certificate = disc.certify(&map, &vertices, bounds);
    timings.certificate += t.elapsed().as_secs_f64() * 1e3;
    super::ProjectedMap {
        map,
        vertices,
        certificate,
    }
}

/// Algorithm 1 with the certificate and resampling rounds. `disc` keeps the samples added to A.
pub fn project(
    disc: &mut Discretization,
    g: &dyn ReferenceMap,
    bounds: &Bounds,
    solver: &dyn ConicSolver,
) -> Projection {
    super::project_with_resampling(disc, g, bounds, Space::H, |disc, refs, imposed, records| {
        solve_once(disc, refs, imposed, solver, records)
    })
}

/// The worst of the statuses of `records`.
pub(crate) fn overall_status(records: &[SolveRecord]) -> SolveStatus {
    records
        .iter()
        .fold(SolveStatus::Solved, |acc, r| worse(acc, r.status))
}
