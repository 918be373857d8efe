//! Projection via the logarithmic space Lψ (Section 6.2, Algorithm 3), with soft positional
//! constraints.
//!
//! 1. Evaluate `g_z`, `conj(g_z̄)` on A and B; `θ_i` by argument extraction (Algorithm 4).
//! 2. Solve the linear program (28): `min E_l` (Eq. (23), L1) s.t. `ln σ <= Re l(p_i) <= ln Σ`
//!    on A, for `l = Σ C_j l_j` on the orthonormal value basis.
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
    Discretization, Projection, QuadraticTerm, ReferenceSamples, ReferenceZeros, SolveRecord,
    Solved, Space, project_with_resampling, push_l1_fit, solve_psi_given_r, timed_solve,
};
use crate::argument::ArgumentExtraction;
use crate::conic::{Cone, ConicProblem, ConicSolver, SolveStatus, Triplets};
use crate::distortion::Bounds;
use crate::harmonic_map::{Antiholomorphic, LogHarmonicMap};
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
    let sol = timed_solve(
        "lpsi_lp",
        solver,
        &log_lp(disc, &ln_gz, &arg.theta, bounds),
        records,
    );
    if !sol.status.is_usable() {
        return Err(sol.status);
    }
    let basis = disc.l_basis();
    let m = basis.dim();
    let l = basis.coefficients(&sol.x[..m]);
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
/// constraints `c_i -> f_i` (mesh vertices).
pub fn project(
    disc: &mut Discretization,
    g: &dyn ReferenceMap,
    handles: &[PositionalConstraint],
    bounds: &Bounds,
    solver: &dyn ConicSolver,
) -> Projection {
    let zeros = ReferenceZeros::new(disc, g);
    let mut p = project_with_resampling(
        disc,
        g,
        bounds,
        Space::Lpsi,
        |disc, refs, imposed, warm, records| {
            solve_once(
                disc,
                refs,
                &zeros.branch(disc, refs),
                handles,
                imposed,
                warm,
                solver,
                records,
            )
        },
    );
    p.diagnostics.argument_ms = Some(zeros.ms);
    if let Some(r) = &p.result {
        p.diagnostics.handle_errors = handles
            .iter()
            .map(|h| (r.vertices[h.vertex as usize] - h.target).norm())
            .collect();
    }
    p
}
