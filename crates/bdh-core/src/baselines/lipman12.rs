//! Lipman 2012, "Bounded distortion mapping spaces for triangular meshes": the convexification
//! of the bounded-distortion constraints of each triangle around a local frame `e^{iθ}`,
//!
//! `|f_z̄| ≤ k Re(f_z e^{−iθ})`, `Re(f_z e^{−iθ}) − |f_z̄| ≥ σ`, `|f_z| + |f_z̄| ≤ Σ`
//!
//! (the last is convex as it is), with the energy (32) of Levi & Weber's Section 7,
//! `Σ_j a_j (|f_z − g_z|² + |f_z̄ − g_z̄|²) + λ Σ_i |f(c_i) − f_i|²` over piecewise-linear maps.
//! Each iteration is one SOCP; the frames of the next are the arguments of the result's `f_z`.
//! Lipman's frames start from the identity (θ = 0: always feasible when σ ≤ 1 ≤ Σ), for the
//! paper's iteration count ([`Method::max_iterations`]); [`super::aigerman13`] runs the same iteration from the reference's frames.

use std::collections::BTreeMap;
use std::time::Instant;

use num_complex::Complex64;

use super::{BaselineInput, BaselineResult, BaselineStatus, Method, PlWirtinger};
use crate::conic::{Cone, ConicProblem, ConicSolver, Triplets};

/// Weight of the positional constraints (and of the anchor) per unit of the shape's area.
const CONSTRAINT_WEIGHT: f64 = 1e3;

/// The frames have settled when no vertex moved by more than this fraction of the mesh's
/// diameter in an iteration.
pub const TOLERANCE: f64 = 1e-5;

/// Runs the method on `input` with `solver` for each SOCP.
pub fn project(
    input: &BaselineInput<'_>,
    solver: &dyn ConicSolver,
    mesh_tolerance: f64,
) -> BaselineResult {
    iterate(Method::Lipman12, input, solver, mesh_tolerance)
}

/// The frame iteration of `method`: from the identity's frames for Lipman12, from the
/// reference's for Aigerman13, at most [`Method::max_iterations`] SOCPs.
pub(crate) fn iterate(
    method: Method,
    input: &BaselineInput<'_>,
    solver: &dyn ConicSolver,
    mesh_tolerance: f64,
) -> BaselineResult {
    let start = Instant::now();
    let mesh = input.mesh;
    let w = PlWirtinger::new(mesh);
    let reference: Vec<(Complex64, Complex64)> = (0..mesh.triangles().len())
        .map(|j| w.at(mesh, j, input.reference))
        .collect();
    let mut frames: Vec<f64> = match method {
        Method::Aigerman13 => reference.iter().map(|(a, _)| a.arg()).collect(),
        _ => vec![0.0; reference.len()],
    };
    let diameter = crate::polygon::bounding_box(mesh.vertices());
    let diameter = (diameter.1 - diameter.0).norm();
    // Until a program is solved, the result is the reference (a first program without a
    // solution leaves the input as it was).
    let mut u = input.reference.to_vec();
    let mut status = BaselineStatus::IterationLimit;
    let mut iterations = 0;
    for _ in 0..method.max_iterations() {
        let problem = socp(input, &w, &reference, &frames);
        let solution = solver.solve(&problem);
        iterations += 1;
        if !solution.status.is_usable() {
            status = BaselineStatus::Infeasible;
            break;
        }
        let n = mesh.vertices().len();
        let next: Vec<Complex64> = (0..n)
            .map(|i| Complex64::new(solution.x[i], solution.x[n + i]))
            .collect();
        let moved = super::largest_move(&next, &u);
        u = next;
        frames = (0..frames.len())
            .map(|j| w.at(mesh, j, &u).0.arg())
            .collect();
        if iterations > 1 && moved <= TOLERANCE * diameter {
            status = BaselineStatus::Converged;
            break;
        }
    }
    BaselineResult::measured(
        method,
        status,
        mesh,
        u,
        None,
        iterations,
        start,
        input.bounds,
        mesh_tolerance,
    )
}

/// The SOCP of one iteration. Variables `[X (n), Y (n), t (T)]`: the vertex positions
/// `u = X + iY` and, per triangle, the split `|f_z| ≤ t`, `|f_z̄| ≤ Σ − t` of the Σ bound.
fn socp(
    input: &BaselineInput<'_>,
    w: &PlWirtinger,
    reference: &[(Complex64, Complex64)],
    frames: &[f64],
) -> ConicProblem {
    let mesh = input.mesh;
    let (n, nt) = (mesh.vertices().len(), mesh.triangles().len());
    let nv = 2 * n + nt;
    let total_area: f64 = w.area.iter().sum();
    let weight = CONSTRAINT_WEIGHT * total_area;
    // ½xᵀPx + qᵀx = uᴴNu − 2 Re(uᴴr) with N = Σ_j a_j (conj α_k α_l + α_k conj α_l) on X and
    // on Y, and r_k = Σ_j a_j (conj α_k g_z + α_k g_z̄).
    let mut p: BTreeMap<(usize, usize), f64> = BTreeMap::new();
    for (i, j, v) in w.fit_matrix(mesh) {
        if i <= j {
            *p.entry((i, j)).or_default() += 2.0 * v;
            *p.entry((n + i, n + j)).or_default() += 2.0 * v;
        }
    }
    let r = w.fit_vector(mesh, reference);
    let mut q = vec![0.0; nv];
    for (v, r) in r.iter().enumerate() {
        q[v] = -2.0 * r.re;
        q[n + v] = -2.0 * r.im;
    }
    let pinned = input.pinned();
    for &(v, target) in &pinned {
        *p.entry((v, v)).or_default() += 2.0 * weight;
        *p.entry((n + v, n + v)).or_default() += 2.0 * weight;
        q[v] -= 2.0 * weight * target.re;
        q[n + v] -= 2.0 * weight * target.im;
    }
    let mut pt = Triplets::new(nv, nv);
    for ((i, j), v) in p {
        pt.push(i, j, v);
    }
    let b = input.bounds;
    let rows = 12 * nt;
    let mut g = Triplets::new(rows, nv);
    let mut h = vec![0.0; rows];
    let mut cones = Vec::with_capacity(4 * nt);
    for (j, t) in mesh.triangles().iter().enumerate() {
        let frame = Complex64::from_polar(1.0, -frames[j]);
        let r0 = 12 * j;
        let alpha = &w.alpha[j];
        let re_a_frame = |a: Complex64| a * frame;
        let re_b = |a: Complex64| a.conj();
        let im_b = |a: Complex64| -Complex64::i() * a.conj();
        let re_a = |a: Complex64| a;
        let im_a = |a: Complex64| -Complex64::i() * a;
        let form =
            |g: &mut Triplets, row: usize, scale: f64, coef: &dyn Fn(Complex64) -> Complex64| {
                real_linear_form(g, row, scale, t, alpha, n, coef)
            };
        // |f_z̄| ≤ k Re(f_z e^{−iθ}).
        form(&mut g, r0, b.k, &re_a_frame);
        form(&mut g, r0 + 1, 1.0, &re_b);
        form(&mut g, r0 + 2, 1.0, &im_b);
        // Re(f_z e^{−iθ}) − σ ≥ |f_z̄|.
        form(&mut g, r0 + 3, 1.0, &re_a_frame);
        h[r0 + 3] = -b.sigma;
        form(&mut g, r0 + 4, 1.0, &re_b);
        form(&mut g, r0 + 5, 1.0, &im_b);
        // |f_z| ≤ t_j.
        g.push(r0 + 6, 2 * n + j, -1.0);
        form(&mut g, r0 + 7, 1.0, &re_a);
        form(&mut g, r0 + 8, 1.0, &im_a);
        // |f_z̄| ≤ Σ − t_j.
        h[r0 + 9] = b.big_sigma;
        g.push(r0 + 9, 2 * n + j, 1.0);
        form(&mut g, r0 + 10, 1.0, &re_b);
        form(&mut g, r0 + 11, 1.0, &im_b);
        cones.extend([Cone::SecondOrder(3); 4]);
    }
    ConicProblem {
        p: pt,
        q,
        g,
        h,
        cones,
    }
}

/// Row `row` of `s = h − Gx` as `scale · Re(Σ_k c_k u_k)` over the corners `t` of a triangle,
/// with `c_k = coef(α_k)` and `u = X + iY` (X in columns `0..n`, Y in `n..2n`).
fn real_linear_form(
    g: &mut Triplets,
    row: usize,
    scale: f64,
    t: &[u32; 3],
    alpha: &[Complex64; 3],
    n: usize,
    coef: &dyn Fn(Complex64) -> Complex64,
) {
    for k in 0..3 {
        let c = coef(alpha[k]);
        let v = t[k] as usize;
        g.push(row, v, -scale * c.re);
        g.push(row, n + v, scale * c.im);
    }
}
