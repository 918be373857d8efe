//! Chen & Weber 2015, "Bounded distortion harmonic mappings in the plane": the harmonic maps
//! `f = Φ + conj(Ψ)` of the same Cauchy basis as the spaces (`Φ = Σ C_j φ_j`, `Ψ = Σ C_j ψ_j`),
//! with Lipman's convexified constraints at the boundary samples A around local frames
//! `e^{iθ_i}`,
//!
//! `|Ψ'| ≤ k Re(Φ' e^{−iθ})`, `Re(Φ' e^{−iθ}) − |Ψ'| ≥ σ`, `|Φ'| + |Ψ'| ≤ Σ`,
//!
//! minimising the energy (32) of Levi & Weber's Section 7 over the interior samples B (each
//! weighted by its triangle's area) plus the positional constraints. The frames start at the
//! identity (θ = 0) and follow the arguments of the result's `Φ'`, for the paper's iteration
//! count ([`Method::max_iterations`]) or until the map stops changing.

use std::time::Instant;

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use super::{BaselineInput, BaselineResult, BaselineStatus, Method};
use crate::conic::{Cone, ConicProblem, ConicSolver, Triplets};
use crate::reference::ReferenceMap;
use crate::spaces::Discretization;

/// Weight of the positional constraints (and of the anchor) per unit of the shape's area.
const CONSTRAINT_WEIGHT: f64 = 1e3;

/// The map has settled when no mesh vertex moved by more than this fraction of the mesh's
/// diameter in an iteration.
pub const TOLERANCE: f64 = 1e-5;

/// The real form `[Re w; Im w] = R [Re c; Im c]` of `w = Σ_j m_j c_j` for a row `m` of a
/// complex matrix: `R = [Re m, −Im m; Im m, Re m]`.
fn real_rows(m: &DMatrix<Complex64>, i: usize) -> (Vec<f64>, Vec<f64>) {
    let n = m.ncols();
    let mut re = vec![0.0; 2 * n];
    let mut im = vec![0.0; 2 * n];
    for j in 0..n {
        let v = m[(i, j)];
        re[j] = v.re;
        re[n + j] = -v.im;
        im[j] = v.im;
        im[n + j] = v.re;
    }
    (re, im)
}

/// Runs the method on `disc` (its mesh, samples and Cauchy matrices) for the reference `g`;
/// `input` holds the same mesh, the reference at its vertices, the handles and the bounds.
pub fn project(
    disc: &Discretization,
    g: &dyn ReferenceMap,
    input: &BaselineInput<'_>,
    solver: &dyn ConicSolver,
    mesh_tolerance: f64,
) -> BaselineResult {
    let start = Instant::now();
    let n = disc.cage_len();
    let energy = Energy::new(disc, g, input);
    let mut frames = vec![0.0; disc.a.len()];
    let mut u = input.reference.to_vec();
    let diameter = disc.polygon.diameter();
    let mut status = BaselineStatus::IterationLimit;
    let mut iterations = 0;
    let mut map = None;
    for _ in 0..Method::Chen15.max_iterations() {
        let problem = socp(disc, &energy, input, &frames);
        let solution = solver.solve(&problem);
        iterations += 1;
        if !solution.status.is_usable() {
            status = BaselineStatus::Infeasible;
            break;
        }
        let x = &solution.x;
        let coefficients = |offset: usize| -> DVector<Complex64> {
            DVector::from_fn(n, |j, _| Complex64::new(x[offset + j], x[offset + n + j]))
        };
        let (phi, psi) = (coefficients(0), coefficients(2 * n));
        let c = &*disc.c_vertices;
        let next: Vec<Complex64> = (c * &phi)
            .iter()
            .zip((c * &psi).iter())
            .map(|(a, b)| a + b.conj())
            .collect();
        let moved = super::largest_move(&next, &u);
        u = next;
        frames = (&disc.d_a * &phi).iter().map(|z| z.arg()).collect();
        map = Some(crate::harmonic_map::HarmonicMap {
            cage: disc.cage.vertices().to_vec(),
            phi: phi.iter().copied().collect(),
            psi: psi.iter().copied().collect(),
        });
        if iterations > 1 && moved <= TOLERANCE * diameter {
            status = BaselineStatus::Converged;
            break;
        }
    }
    BaselineResult::measured(
        Method::Chen15,
        status,
        &disc.mesh,
        u,
        map,
        iterations,
        start,
        input.bounds,
        mesh_tolerance,
    )
}

/// The quadratic part of the SOCP in the real variables `[Re φ, Im φ, Re ψ, Im ψ]`:
/// `½xᵀPx + qᵀx`, the same in every iteration.
struct Energy {
    p: DMatrix<f64>,
    q: DVector<f64>,
}

impl Energy {
    fn new(disc: &Discretization, g: &dyn ReferenceMap, input: &BaselineInput<'_>) -> Self {
        let n = disc.cage_len();
        let areas = disc.mesh.areas();
        let total: f64 = areas.iter().sum();
        let d = crate::cauchy::matrix(disc.cage.vertices(), &disc.b, crate::cauchy::Order::First);
        let reference = g.derivatives_many(&disc.b);
        let mut p = DMatrix::<f64>::zeros(4 * n, 4 * n);
        let mut q = DVector::<f64>::zeros(4 * n);
        // Σ_b a_b (|Φ'(b) − g_z(b)|² + |Ψ'(b) − conj(g_z̄(b))|²): the same rows for φ and ψ.
        let mut rows = DMatrix::<f64>::zeros(2 * disc.b.len(), 2 * n);
        let mut targets = DMatrix::<f64>::zeros(2 * disc.b.len(), 2);
        for (i, w) in reference.iter().enumerate() {
            let s = areas[i].sqrt();
            let (re, im) = real_rows(&d, i);
            for j in 0..2 * n {
                rows[(2 * i, j)] = s * re[j];
                rows[(2 * i + 1, j)] = s * im[j];
            }
            let zbar = w.fzbar.conj();
            targets[(2 * i, 0)] = s * w.fz.re;
            targets[(2 * i + 1, 0)] = s * w.fz.im;
            targets[(2 * i, 1)] = s * zbar.re;
            targets[(2 * i + 1, 1)] = s * zbar.im;
        }
        let gram = rows.transpose() * &rows;
        let cross = rows.transpose() * &targets;
        for (block, column) in [(0, 0), (2 * n, 1)] {
            p.view_mut((block, block), (2 * n, 2 * n))
                .copy_from(&(2.0 * &gram));
            for j in 0..2 * n {
                q[block + j] = -2.0 * cross[(j, column)];
            }
        }
        // λ |f(c) − target|² with f = C φ + conj(C ψ): Re f = Re(Cφ) + Re(Cψ), Im f = Im(Cφ) − Im(Cψ).
        let weight = CONSTRAINT_WEIGHT * total;
        for (v, target) in input.pinned() {
            let (re, im) = real_rows(&disc.c_vertices, v);
            let mut row_re = DVector::<f64>::zeros(4 * n);
            let mut row_im = DVector::<f64>::zeros(4 * n);
            for j in 0..2 * n {
                row_re[j] = re[j];
                row_re[2 * n + j] = re[j];
                row_im[j] = im[j];
                row_im[2 * n + j] = -im[j];
            }
            p += 2.0 * weight * (&row_re * row_re.transpose() + &row_im * row_im.transpose());
            q -= 2.0 * weight * (target.re * &row_re + target.im * &row_im);
        }
        Self { p, q }
    }
}

/// The SOCP of one iteration. Variables `[Re φ, Im φ, Re ψ, Im ψ, t (|A|)]`, with the split
/// `|Φ'| ≤ t`, `|Ψ'| ≤ Σ − t` of the Σ bound at each sample.
fn socp(
    disc: &Discretization,
    energy: &Energy,
    input: &BaselineInput<'_>,
    frames: &[f64],
) -> ConicProblem {
    let n = disc.cage_len();
    let na = disc.a.len();
    let nv = 4 * n + na;
    let mut p = Triplets::new(nv, nv);
    for j in 0..4 * n {
        for i in 0..=j {
            p.push(i, j, energy.p[(i, j)]);
        }
    }
    let mut q = vec![0.0; nv];
    q[..4 * n].copy_from_slice(energy.q.as_slice());
    let b = input.bounds;
    let rows = 12 * na;
    let mut g = Triplets::new(rows, nv);
    let mut h = vec![0.0; rows];
    // Row `row` of `s = h − Gx` as `scale · Re(c · Σ_j D_j coef_j)` for the coefficients of Φ
    // (offset 0) or Ψ (offset 2n) at sample i.
    let form = |g: &mut Triplets, row: usize, i: usize, offset: usize, scale: f64, c: Complex64| {
        for j in 0..n {
            let v = c * disc.d_a[(i, j)];
            g.push(row, offset + j, -scale * v.re);
            g.push(row, offset + n + j, scale * v.im);
        }
    };
    let one = Complex64::new(1.0, 0.0);
    let minus_i = Complex64::new(0.0, -1.0);
    for (i, &theta) in frames.iter().enumerate() {
        let frame = Complex64::from_polar(1.0, -theta);
        let r0 = 12 * i;
        // |Ψ'| ≤ k Re(Φ' e^{−iθ}).
        form(&mut g, r0, i, 0, b.k, frame);
        form(&mut g, r0 + 1, i, 2 * n, 1.0, one);
        form(&mut g, r0 + 2, i, 2 * n, 1.0, minus_i);
        // Re(Φ' e^{−iθ}) − σ ≥ |Ψ'|.
        form(&mut g, r0 + 3, i, 0, 1.0, frame);
        h[r0 + 3] = -b.sigma;
        form(&mut g, r0 + 4, i, 2 * n, 1.0, one);
        form(&mut g, r0 + 5, i, 2 * n, 1.0, minus_i);
        // |Φ'| ≤ t_i.
        g.push(r0 + 6, 4 * n + i, -1.0);
        form(&mut g, r0 + 7, i, 0, 1.0, one);
        form(&mut g, r0 + 8, i, 0, 1.0, minus_i);
        // |Ψ'| ≤ Σ − t_i.
        h[r0 + 9] = b.big_sigma;
        g.push(r0 + 9, 4 * n + i, 1.0);
        form(&mut g, r0 + 10, i, 2 * n, 1.0, one);
        form(&mut g, r0 + 11, i, 2 * n, 1.0, minus_i);
    }
    ConicProblem {
        p,
        q,
        g,
        h,
        cones: vec![Cone::SecondOrder(3); 4 * na],
    }
}
