//! Projection via the logarithmic space Lν (Section 6.1, Algorithm 2).
//!
//! Variables: `l = Σ C_j l_j = log f_z` and the second complex dilatation
//! `ν = Σ C_j ν_j = conj(f_z̄) / f_z`, each on an orthonormal value basis. The convex problem (22):
//! `min E_l + λ_ν E_ν` with `E_l` the L1 energy (23) against `ln|g_z|` and the extracted
//! argument `θ`, and `E_ν = Σ |ν - ν_g|` (24), subject at every `p_i ∈ A` to (20):
//! `|ν| <= k`, `|ν| <= ln Σ - Re l` (the convexification (19) of the Σ bound), and
//! `σ e^{-Re l} + |ν| <= 1`. The last is an exponential cone: with `t_i >= |ν(p_i)|` and
//! `(ln σ - Re l(p_i), 1, e_i) ∈ K_exp` (i.e. `σ e^{-Re l} <= e_i`), `e_i + t_i <= 1`.
//!
//! `E_ν` over all |B| ≈ 10k interior samples makes the problem huge; it is taken over a
//! farthest-point subsample S of at most 500 interior samples, each weighted |B|/|S| so the
//! energy keeps its scale (measured on a bar: +0.3-2.6% on the full objective).
//!
//! Then `f_z = e^{l}`, `conj(f_z̄) = ν e^{l}`; Φ and Ψ by Gauss-Legendre integration along the
//! spanning tree with `Φ(z0) = g(z0)`, `Ψ(z0) = 0`.

use super::{
    Discretization, Projection, ReferenceSamples, ReferenceZeros, SolveRecord, Solved, Space,
    project_with_resampling, push_l1_fit, timed_solve,
};
use crate::argument::ArgumentExtraction;
use crate::conic::{Cone, ConicProblem, ConicSolver, SolveStatus, Triplets};
use crate::distortion::Bounds;
use crate::harmonic_map::{Antiholomorphic, LogHarmonicMap};
use crate::reference::ReferenceMap;
use crate::spaces::l_psi::log_modulus;

/// λ_ν of Eq. (22).
pub const LAMBDA_NU: f64 = 1.0;

/// Column offsets of the variable blocks of (22).
struct Layout {
    l: usize,
    nu: usize,
    u: usize,
    v: usize,
    t: usize,
    e: usize,
    w: usize,
    total: usize,
}

fn layout(ml: usize, mn: usize, na: usize, ns: usize) -> Layout {
    let l = 0;
    let nu = ml;
    let u = nu + mn;
    let v = u + na;
    let t = v + na;
    let e = t + na;
    let w = e + na;
    Layout {
        l,
        nu,
        u,
        v,
        t,
        e,
        w,
        total: w + ns,
    }
}

/// The problem (22) on the current samples.
pub fn problem(
    disc: &Discretization,
    refs: &ReferenceSamples,
    theta: &[f64],
    bounds: &Bounds,
) -> ConicProblem {
    let lb = disc.l_basis();
    let (nb, s_re, s_im) = disc.nu_basis();
    let s_idx = &disc.interior_subsample;
    let (na, ns) = (disc.a.len(), s_idx.len());
    let lay = layout(lb.dim(), nb.dim(), na, ns);
    let ln_gz = log_modulus(&refs.gz_a);
    let weight = LAMBDA_NU * disc.b.len() as f64 / ns.max(1) as f64;

    let mut q = vec![0.0; lay.total];
    for v in &mut q[lay.u..lay.t] {
        *v = 1.0;
    }
    for v in &mut q[lay.w..] {
        *v = weight;
    }
    // Rows: 7|A| nonnegative, 3|A| SOC (t, ν), 3|S| SOC (w, ν - ν_g), 3|A| exponential.
    let (soc_a, soc_s, exp0) = (7 * na, 10 * na, 10 * na + 3 * ns);
    let rows = exp0 + 3 * na;
    let mut g = Triplets::new(rows, lay.total);
    let mut h = vec![0.0; rows];
    push_l1_fit(&mut g, &mut h, 0, (lay.l, lay.u, lay.v), lb, &ln_gz, theta);
    let ln_big = bounds.big_sigma.ln();
    for i in 0..na {
        let r = 4 * na + 3 * i;
        // t_i <= k
        g.push(r, lay.t + i, 1.0);
        h[r] = bounds.k;
        // t_i + Re l_i <= ln Σ
        g.push(r + 1, lay.t + i, 1.0);
        for j in 0..lb.dim() {
            g.push(r + 1, lay.l + j, lb.re[(i, j)]);
        }
        h[r + 1] = ln_big;
        // e_i + t_i <= 1
        g.push(r + 2, lay.e + i, 1.0);
        g.push(r + 2, lay.t + i, 1.0);
        h[r + 2] = 1.0;
        // (t_i, Re ν_i, Im ν_i) ∈ Q³
        let s = soc_a + 3 * i;
        g.push(s, lay.t + i, -1.0);
        for j in 0..nb.dim() {
            g.push(s + 1, lay.nu + j, -nb.re[(i, j)]);
            g.push(s + 2, lay.nu + j, -nb.im[(i, j)]);
        }
        // (ln σ - Re l_i, 1, e_i) ∈ K_exp
        let x = exp0 + 3 * i;
        for j in 0..lb.dim() {
            g.push(x, lay.l + j, lb.re[(i, j)]);
        }
        h[x] = bounds.sigma.ln();
        h[x + 1] = 1.0;
        g.push(x + 2, lay.e + i, -1.0);
    }
    for (k, &b) in s_idx.iter().enumerate() {
        let gz = refs.gz_b[b];
        let nu_g = if gz.norm() > 0.0 {
            refs.conj_gzbar_b[b] / gz
        } else {
            Default::default()
        };
        let nu_g = if nu_g.norm() > 1.0 {
            nu_g / nu_g.norm()
        } else {
            nu_g
        };
        let s = soc_s + 3 * k;
        g.push(s, lay.w + k, -1.0);
        for j in 0..nb.dim() {
            g.push(s + 1, lay.nu + j, -s_re[(k, j)]);
            g.push(s + 2, lay.nu + j, -s_im[(k, j)]);
        }
        h[s + 1] = -nu_g.re;
        h[s + 2] = -nu_g.im;
    }
    let mut cones = vec![Cone::Nonnegative(7 * na)];
    cones.extend(std::iter::repeat_n(Cone::SecondOrder(3), na + ns));
    cones.extend(std::iter::repeat_n(Cone::Exponential, na));
    ConicProblem {
        p: Triplets::new(lay.total, lay.total),
        q,
        g,
        h,
        cones,
    }
}

/// `ν_j` from a solution `x` of [`problem`].
pub fn nu_coefficients(disc: &Discretization, x: &[f64]) -> Vec<num_complex::Complex64> {
    let (nb, _, _) = disc.nu_basis();
    let lay = layout(
        disc.l_basis().dim(),
        nb.dim(),
        disc.a.len(),
        disc.interior_subsample.len(),
    );
    nb.coefficients(&x[lay.nu..lay.nu + nb.dim()])
}

fn solve_once(
    disc: &Discretization,
    refs: &ReferenceSamples,
    arg: &ArgumentExtraction,
    bounds: &Bounds,
    solver: &dyn ConicSolver,
    records: &mut Vec<SolveRecord>,
) -> Result<Solved, SolveStatus> {
    let prob = problem(disc, refs, &arg.theta, bounds);
    let sol = timed_solve("lnu_socp", solver, &prob, records);
    if !sol.status.is_usable() {
        return Err(sol.status);
    }
    let lb = disc.l_basis();
    let (nb, _, _) = disc.nu_basis();
    let lay = layout(
        lb.dim(),
        nb.dim(),
        disc.a.len(),
        disc.interior_subsample.len(),
    );
    let l = lb.coefficients(&sol.x[lay.l..lay.l + lb.dim()]);
    let nu = nb.coefficients(&sol.x[lay.nu..lay.nu + nb.dim()]);
    // How often the convexified Σ bound (19) is active: |ν| = ln Σ - Re l up to 1e-6.
    let ln_big = bounds.big_sigma.ln();
    let active = (0..disc.a.len())
        .filter(|&i| {
            let re_l: f64 = (0..lb.dim())
                .map(|j| lb.re[(i, j)] * sol.x[lay.l + j])
                .sum();
            let nu_re: f64 = (0..nb.dim())
                .map(|j| nb.re[(i, j)] * sol.x[lay.nu + j])
                .sum();
            let nu_im: f64 = (0..nb.dim())
                .map(|j| nb.im[(i, j)] * sol.x[lay.nu + j])
                .sum();
            nu_re.hypot(nu_im) >= ln_big - re_l - 1e-6
        })
        .count();
    Ok(Solved {
        map: LogHarmonicMap {
            cage: disc.cage.vertices().to_vec(),
            l,
            anti: Antiholomorphic::Nu(nu),
        },
        phi_vertex: disc.tree.root,
        phi_value: refs.g_anchor,
        diagnostics: super::Diagnostics {
            zeros: arg.zeros.clone(),
            winding: Some(arg.winding),
            winding_at_samples: Some(arg.winding_at_samples),
            argument_adjusted: arg.adjusted,
            sigma_max_active: Some(active),
            ..Default::default()
        },
    })
}

/// Algorithm 2 with the certificate and resampling rounds.
pub fn project(
    disc: &mut Discretization,
    g: &dyn ReferenceMap,
    bounds: &Bounds,
    solver: &dyn ConicSolver,
) -> Projection {
    let zeros = ReferenceZeros::new(disc, g);
    let mut p = project_with_resampling(
        disc,
        g,
        bounds,
        Space::Lnu,
        |disc, refs, imposed, _warm, records| {
            solve_once(
                disc,
                refs,
                &zeros.branch(disc, refs),
                imposed,
                solver,
                records,
            )
        },
    );
    p.diagnostics.argument_ms = Some(zeros.ms);
    p
}
